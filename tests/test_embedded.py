"""The C twins of the controllers (src/blfquad/embedded): built with the host compiler, flown software-in-the-loop
against the numba engine (docs/flying-it.md). float64: the same flight to 1e-9 (bit for bit here, with the same C
library's exp/log/sin/cos/atan/pow); float32: the barriers kept; the export's bad inputs; the generated headers
against the scenario; the SIL result's schema; the cross-build when arm-none-eabi-gcc is there."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blfquad.control import common as cm
from blfquad.control.registry import SPECS
from blfquad.embedded import export as ex
from blfquad.embedded.sil import compiler, simulate_sil
from blfquad.simulation import engine as en
from blfquad.simulation.runner import resolve, simulate

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None, reason="no C compiler")

C_CONTROLLERS = tuple(ex.C_SOURCES)
AXES = ("x", "y", "z", "phi", "theta", "psi")


@pytest.fixture(autouse=True)
def _cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("BLFQUAD_C_CACHE", str(tmp_path_factory.getbasetemp() / "c-cache"))


def metrics(res) -> np.ndarray:
    return np.array([res.metrics[a][k] for a in AXES for k in ("mvte", "rmsvte")])


def assert_close(a: np.ndarray, b: np.ndarray, rel: float, what: str) -> None:
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    scale = np.maximum(np.abs(a), np.abs(b))
    with np.errstate(invalid="ignore"):
        bad = ~same & ~(np.abs(a - b) <= rel * scale)
    assert not bad.any(), f"{what}: {bad.sum()} entries differ beyond {rel:g} (first at {np.argwhere(bad)[0]})"


@pytest.mark.parametrize("controller", C_CONTROLLERS)
def test_float64_sil_is_the_engine(controller):
    """60 s of `paper`: every logged output (rotor commands, U, u, Q(u), z, Phi, references, xi) within 1e-9
    relative of the engine's, the metrics and the link figures equal to 1e-9."""
    ref = simulate("paper", controller)
    sil = simulate_sil("paper", controller, "float64")
    assert sil.samples == ref.samples == 60000
    out = slice(en.L_OUT, en.L_OUT + cm.OUT_SIZE)
    assert_close(ref.log[:, out], sil.log[:, out], 1e-9, "logged outputs")
    assert_close(ref.log, sil.log, 1e-9, "the whole log (state, reference, clipped commands)")
    assert_close(metrics(ref), metrics(sil), 1e-9, "metrics")
    assert sil.status == ref.status == "ok"
    assert sil.transmissions == ref.transmissions
    assert sil.extra["implementation"]["precision"] == "float64"


OPTIONS = [  # what the presets leave off, switched on: every branch of the twins flies
    'boundary.kind="exponential"', "boundary2.adapt=true", 'quantizer.placement="commands"',
    'quantizer.trigger="relative"', "quantizer.trigger_threshold=0.05", "controller.ftaqc-lag.mass_ratio_s=0.5",
    "controller.ftaqc-lag.actuator_limits=true", "controller.ftaqc-lag.kh_max=0.5",
    "controller.ftaqc-lag.governor_accel=2.0", "controller.ftaqc-lag.rate_bandwidth=[5, 5, 5, 20, 20, 10]",
    "controller.ftaqc-lag.certainty=[true, true, true, false, false, false]",
    "controller.ftaqc-lag.bias_gain=[1, 1, 1, 0, 0, 0]", "initial.position=[0.1, 1.4, 2.1]", "duration_s=10",
]


@pytest.mark.parametrize("options", [OPTIONS[:2] + OPTIONS[-2:], OPTIONS[2:5] + OPTIONS[-1:], OPTIONS[5:]],
                         ids=["boundaries", "link", "ftaqc-lag items"])
def test_float64_sil_is_the_engine_with_the_options_on(options):
    """The branches the presets leave off (the exponential boundary, Phi_{i,2} adjusted, the quantizer at the
    commands with an event trigger, ftaqc-lag's items 4, 6, 7, 9, 11, 12): the C twin is still the engine."""
    controller = "ftaqc-lag"
    ref = simulate("hardware-like", controller, sets=options)
    sil = simulate_sil("hardware-like", controller, "float64", options)
    assert_close(ref.log, sil.log, 1e-9, "the whole log")
    assert_close(metrics(ref), metrics(sil), 1e-9, "metrics")


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_the_compiled_and_the_python_loop_fly_the_same(precision):
    """On the native plant SIL flies in the compiled loop (embedded/compiled_loop.py); the Python closed loop,
    which flies RotorPy's plant, gives the same flight bit for bit (10 s of `hardware-like`: sensor noise, lag)."""
    sets = ["duration_s=10"]
    a = simulate_sil("hardware-like", "ftaqc-lag", precision, sets)
    b = simulate_sil("hardware-like", "ftaqc-lag", precision, sets, loop="python")
    assert a.extra["implementation"]["loop"].startswith("compiled")
    assert b.extra["implementation"]["loop"].startswith("python")
    assert np.array_equal(a.log, b.log) and np.array_equal(a.summary, b.summary)


def test_a_drift_fails_the_equivalence(tmp_path, monkeypatch):
    """The equivalence can fail: one gain changed in the C's parameters (a twin that drifted) moves the flight."""
    from blfquad.embedded import sil as sl

    cfg, gains = resolve("paper", "ftaqc", ["duration_s=2"])
    sc = ex.scenario_of(cfg, "ftaqc", gains)
    sc.cp[ex.ftaqc.F_K1] *= 1.0 + 1e-6
    lib = sl.build(sc, "float64")
    from blfquad.simulation.build import pack

    p = pack(cfg, "ftaqc", gains)
    with pytest.raises(ex.ConfigError, match="compiled-in parameters differ"):
        sl.sil_law(lib, p.cp, p.cs)
    law, _ = sl.sil_law(lib, sc.cp, p.cs)  # flown with the drifted parameters: not the engine's flight
    from blfquad.plant.native import NativePlant
    from blfquad.simulation.loop import fly

    _, log, _, _ = fly(NativePlant(p.pp, p.dp, p.n_sub, p.plant_dt), law, p, True)
    ref = simulate("paper", "ftaqc", sets=["duration_s=2"])
    with pytest.raises(AssertionError):
        assert_close(ref.log, log, 1e-9, "drifted")


@pytest.mark.parametrize(
    "controller, scenario",
    [(c, s) for c in C_CONTROLLERS for s in ("paper", "hardware-like")] + [("ftaqc-lag", "crazyflie")],
)
def test_float32_keeps_the_barriers(controller, scenario):
    """Single precision: status ok, no violation of the compensated or the raw errors, and the metrics within 5 %
    of float64's (60 s)."""
    s64 = simulate_sil(scenario, controller, "float64", log=False)
    s32 = simulate_sil(scenario, controller, "float32", log=False)
    c = s32.constraints
    assert (s32.status, c["violations"], c["violations_raw"]) == ("ok", 0, 0)
    assert c["min_margin"] > 0.05 and c["min_margin_raw"] > 0.05
    m64, m32 = metrics(s64), metrics(s32)
    assert np.all(np.abs(m32 - m64) <= 0.05 * m64), (m64, m32)
    assert not np.array_equal(m32, m64)  # it is single precision: not the same numbers
    assert s32.extra["implementation"]["precision"] == "float32"


def run_cli(*args: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blfquad", *args], capture_output=True, text=True, cwd=cwd)


def test_export_bad_inputs(tmp_path):
    """An unknown controller, one with no C twin, a bad --set, an existing non-empty --out: exit 2 with one line
    naming it; --force writes into it."""
    r = run_cli("export", "c", "paper", "--controller", "nope", "--out", str(tmp_path / "a"))
    assert r.returncode == 2 and "'nope'" in r.stderr and "unknown" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("export", "c", "paper", "--controller", "pid", "--out", str(tmp_path / "a"))
    assert r.returncode == 2 and "'pid'" in r.stderr and "no C implementation" in r.stderr
    assert not (tmp_path / "a").exists()
    r = run_cli("export", "c", "paper", "--set", "quantizer.rho=2", "--out", str(tmp_path / "a"))
    assert r.returncode == 2 and "quantizer.rho" in r.stderr
    full = tmp_path / "full"
    full.mkdir()
    (full / "mine.txt").write_text("keep")
    r = run_cli("export", "c", "paper", "--out", str(full))
    assert r.returncode == 2 and "not empty" in r.stderr and "--force" in r.stderr
    assert sorted(p.name for p in full.iterdir()) == ["mine.txt"]
    r = run_cli("export", "c", "paper", "--out", str(full), "--force")
    assert r.returncode == 0, r.stderr
    assert (full / "Makefile").is_file() and (full / "mine.txt").read_text() == "keep"
    assert len(r.stderr.strip().splitlines()) == 0
    r = run_cli("sil", "paper", "--controller", "se3", "--out", str(tmp_path / "s"))
    assert r.returncode == 2 and "'se3'" in r.stderr
    r = run_cli("sil", "paper", "--precision", "float16", "--out", str(tmp_path / "s"))
    assert r.returncode == 2 and "--precision" in r.stderr


@pytest.mark.parametrize("controller", C_CONTROLLERS)
def test_generated_headers_are_the_scenario(controller):
    """blfq_scenario.h holds the packed cp and the fresh cs exactly (every value read back to the bit), each named
    after its layout field; blfq_layout.h every offset of the layouts; a --set moves the header with it."""
    cfg, gains = resolve("hardware-like", controller, ["controller.ftaqc.k1=[3.5, 3, 3, 2, 2, 1.5]"]
                         if controller == "ftaqc" else [])
    sc = ex.scenario_of(cfg, controller, gains)
    text = ex.scenario_header(sc)
    spec = SPECS[controller]
    from blfquad.simulation.build import pack

    p = pack(cfg, controller, gains)
    cp, cs = ex.parse_array(text, "BLFQ_CP"), ex.parse_array(text, "BLFQ_CS0")
    assert len(cp) == spec.params.end and len(cs) == spec.state.end
    assert np.array_equal(cp, p.cp, equal_nan=True) and np.array_equal(cs, p.cs, equal_nan=True)
    assert f"/* [{ex.ftaqc.F_K1}] F_K1+0: " in text and f"[{cm.H_BND1 + 1}] H_BND1.BP_TC" in text
    assert f"[{cm.H_QTAB + 5}] H_QTAB.QT_LEVELS+0" in text
    if controller == "ftaqc":
        assert p.cp[ex.ftaqc.F_K1] == 3.5
    layout = dict(re.findall(r"#define (\w+) (\d+)\n", ex.layout_header()))
    for lay in ex.LAYOUTS:
        for name in lay.names:
            assert int(layout[lay.prefix + name]) == lay.starts[name]


def test_sil_result_schema(tmp_path):
    """`blfquad sil` writes result.json and the trajectory as `run` does, with the implementation block; a second
    flight of the same content reuses the built library."""
    a, b = tmp_path / "sil", tmp_path / "run"
    args = ["paper", "--set", "duration_s=1"]
    r = run_cli("sil", *args, "--precision", "float32", "--out", str(a))
    assert r.returncode == 0, r.stderr
    assert run_cli("run", *args, "--out", str(b)).returncode == 0
    doc, ref = json.loads((a / "result.json").read_text()), json.loads((b / "result.json").read_text())
    assert set(ref) - {"wall_time_s"} <= set(doc)
    assert set(doc) - set(ref) == {"implementation"}
    imp = doc["implementation"]
    assert imp["language"] == "C99" and imp["precision"] == "float32"
    assert "-DBLFQ_FLOAT32" in imp["flags"] and "-ffp-contract=off" in imp["flags"] and imp["compiler"]
    assert re.fullmatch(r"[0-9a-f]{64}", imp["source_hash"])
    assert sorted(p.name for p in a.iterdir()) == sorted(p.name for p in b.iterdir())
    again = run_cli("sil", *args, "--precision", "float32", "--out", str(tmp_path / "again"))
    doc2 = json.loads((tmp_path / "again" / "result.json").read_text())
    assert again.returncode == 0 and doc2["implementation"]["build"] == "cached"
    assert doc2["implementation"]["source_hash"] == imp["source_hash"]
    assert doc2["metrics"] == doc["metrics"]


def test_host_build_is_clean(tmp_path):
    """The exported sources compile with -Wall -Wextra -pedantic -Werror in both precisions, and use nothing but
    <math.h> (no malloc, no other header, no mutable global)."""
    cfg, gains = resolve("paper", "ftaqc-lag")
    files = ex.export_files(ex.scenario_of(cfg, "ftaqc-lag", gains))
    ex.write_export(tmp_path, files, force=False)
    for prec in ("float64", "float32"):
        done = subprocess.run(["make", "-s", f"PRECISION={prec}", f"CC={compiler()[0]}",
                               "CFLAGS=" + ex.CFLAGS + " -Werror -Iinclude"],
                              cwd=tmp_path, capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
    for name, text in files.items():
        if name.endswith((".c", ".h")):
            includes = set(re.findall(r'#include [<"]([^>"]+)[>"]', text))
            assert includes <= {"math.h", "blfq.h", "blfq_layout.h", "blfq_scenario.h", "blfq_blocks.h",
                                "blfq_ftaqc.c"}, (name, includes)
            assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", text), name
            assert not re.search(r"^static (?!const)[a-z_]+ +\w+(\[[^]]*\])* *(=|;)", text, re.M), name


ARM = shutil.which("arm-none-eabi-gcc")


@pytest.mark.skipif(ARM is None, reason="arm-none-eabi-gcc not installed (apt-get install gcc-arm-none-eabi)")
def test_cross_build(tmp_path):
    """`make arm` builds the float32 core for a Cortex-M4F (hard float); its objects hold single-precision VFP code
    and no double-precision arithmetic helpers."""
    cfg, gains = resolve("paper", "ftaqc")
    ex.write_export(tmp_path, ex.export_files(ex.scenario_of(cfg, "ftaqc", gains)), force=False)
    done = subprocess.run(["make", "-s", "arm"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "TOTALS" in done.stdout
    nm = subprocess.run(["arm-none-eabi-nm", str(tmp_path / "build/arm/blfq_ftaqc.o")], capture_output=True,
                        text=True).stdout
    assert "blfq_ftaqc_step" in nm
    assert not re.search(r"__aeabi_d(add|sub|mul|div)", nm), "double-precision soft-float helpers linked"
    dump = subprocess.run(["arm-none-eabi-objdump", "-d", str(tmp_path / "build/arm/blfq_ftaqc.o")],
                          capture_output=True, text=True).stdout
    assert "vmul.f32" in dump and ".f64" not in dump


CONVERT_TEST = r"""
#include "blfq_cf_convert.h"
void convert(const float *quat, const float *gyro, const float *pos, const float *vel, double *meas,
             const float *spos, const float *svel, const float *sacc, float yaw, float yaw_rate, double *ref)
{
    blfq_cf_measure(quat, gyro, pos, vel, meas);
    blfq_cf_reference(spos, svel, sacc, yaw, yaw_rate, ref);
}
"""


def test_crazyflie_conversions(tmp_path):
    """The adapter's conversions (host build, float64): the attitude quaternion and the gyro's deg/s to the ZYX
    angles and their rates, as blfquad's own plant/attitude.py computes them; the setpoint to the reference."""
    import ctypes

    from blfquad.plant.attitude import euler_rates, euler_to_quat

    (tmp_path / "blfq_layout.h").write_text(ex.layout_header())
    (tmp_path / "t.c").write_text(CONVERT_TEST)
    inc = [f"-I{ex.c_dir() / 'include'}", f"-I{ex.c_dir() / 'crazyflie'}", f"-I{tmp_path}"]
    done = subprocess.run([compiler()[0], *ex.CFLAGS.split(), *inc, "-fPIC", "-shared", "-o", str(tmp_path / "t.so"),
                           str(tmp_path / "t.c"), "-lm"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lib = ctypes.CDLL(str(tmp_path / "t.so"))
    f = np.ctypeslib.ndpointer(np.float32, flags="C")
    d = np.ctypeslib.ndpointer(np.float64, flags="C")
    lib.convert.argtypes = [f, f, f, f, d, f, f, f, ctypes.c_float, ctypes.c_float, d]
    rng = np.random.default_rng(3)
    for _ in range(50):
        phi, theta, psi = rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), rng.uniform(-3.0, 3.0)
        pqr = rng.uniform(-3.0, 3.0, 3)
        quat = np.array(euler_to_quat(phi, theta, psi), np.float32)
        gyro = (np.degrees(pqr)).astype(np.float32)
        pos, vel, spos, svel, sacc = (rng.normal(size=3).astype(np.float32) for _ in range(5))
        meas, ref = np.zeros(12), np.zeros(12)
        lib.convert(quat, gyro, pos, vel, meas, spos, svel, sacc, 30.0, -10.0, ref)
        assert np.allclose(meas[3:6], [phi, theta, psi], atol=2e-6)
        rates = euler_rates(float(meas[3]), float(meas[4]), *np.radians(gyro.astype(np.float64)))
        assert np.allclose(meas[9:12], rates, rtol=1e-9, atol=1e-9)
        assert np.array_equal(meas[0:3], pos) and np.array_equal(meas[6:9], vel)
        assert np.array_equal(ref[0:9], np.concatenate([spos, svel, sacc]))
        assert np.allclose(ref[9:12], [np.radians(30.0), np.radians(-10.0), 0.0])


FIRMWARE = os.environ.get("CRAZYFLIE_FIRMWARE")


@pytest.mark.skipif(not FIRMWARE or ARM is None, reason="set CRAZYFLIE_FIRMWARE to a crazyflie-firmware checkout "
                    "(and install arm-none-eabi-gcc) to compile the adapter against its headers")
def test_crazyflie_adapter_compiles_against_the_firmware(tmp_path):
    done = subprocess.run([sys.executable, "scripts/crazyflie_app.py", "--firmware", FIRMWARE, "--out",
                           str(tmp_path / "app")], capture_output=True, text=True,
                          cwd=str(Path(__file__).resolve().parents[1]))
    assert done.returncode == 0, done.stderr
    assert "controllerOutOfTree" in done.stdout
