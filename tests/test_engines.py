"""One compiled engine per controller (engine.closed_loop, batch.chunk_kernel): the regression figures of the paper
preset to their tolerance, the same bits as the Python loop and the batch kernel (two live paths, one process),
packed parameters independent of the CPU dispatch, and the line on stderr while an engine compiles."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import blfquad
from blfquad.compiled import counts_references
from blfquad.control.registry import SPECS as REGISTRY
from blfquad.plant.native import NativePlant
from blfquad.simulation import batch as bt
from blfquad.simulation import engine as en
from blfquad.simulation.build import pack
from blfquad.simulation.loop import compiled_law, fly
from blfquad.simulation.runner import resolve

GOLDEN = json.loads((Path(__file__).parent / "data" / "paper-golden.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize("controller", sorted(GOLDEN["figures"]))
def test_the_paper_preset_gives_the_recorded_figures_to_their_tolerance(controller):
    """Regression figures (scripts/golden_figures.py), compared to a stated tolerance, not bit for bit: another CPU
    or C library may round a transcendental function differently in the last bit. A start one ulp off moves these
    figures by under 1e-13 relative (measured: docs/reproducibility.md), so rtol 1e-7 covers any such machine and
    still catches every change of the code meant to move them; the status and violations are exact."""
    want, rtol, tx_rtol = GOLDEN["figures"][controller], GOLDEN["rtol"], GOLDEN["transmissions_rtol"]
    res = blfquad.simulate("paper", controller, log=False)
    k = res.constraints
    assert (res.status, k["violations"]) == (want["status"], want["violations"])
    assert res.transmissions == pytest.approx(want["transmissions"], rel=tx_rtol)
    got = {"min_margin": k["min_margin"], "min_margin_raw": k["min_margin_raw"]}
    got |= {f"{a}_{m}": res.metrics[a][m] for a in ("x", "y", "z", "phi", "theta", "psi") for m in ("mvte", "rmsvte")}
    assert got == pytest.approx({key: want[key] for key in got}, rel=rtol)


@pytest.mark.parametrize("controller", sorted(REGISTRY))
def test_the_engine_and_the_python_loop_fly_the_paper_preset_bit_for_bit(controller):
    """Two live code paths in one process and one install: the controller's compiled engine and the Python closed
    loop over the native plant (simulation/loop.py), 10 s of the paper preset, summary, log and final state bit
    for bit (tests/test_loop.py does the same on hardware-like for three of them)."""
    cfg, gains = resolve("paper", controller, ["duration_s=10"])
    a, b = pack(cfg, controller, gains), pack(cfg, controller, gains)
    log_a, res_a = np.zeros((a.n_ctrl, en.L_SIZE)), en.new_summary()
    x, f = a.x0.copy(), a.f0.copy()
    en.run_closed_loop(a.cid, *a.args(x, f), log_a, res_a)
    plant = NativePlant(b.pp, b.dp, b.n_sub, b.plant_dt)
    res_b, log_b, _, _ = fly(plant, compiled_law(b.cid, b.cp, b.cs), b, log=True)
    assert [v.hex() for v in res_a] == [v.hex() for v in res_b]
    assert np.array_equal(log_a.view(np.int64), np.ascontiguousarray(log_b).view(np.int64))  # NaN == NaN by bits
    assert np.array_equal(a.cs, b.cs) and np.array_equal(plant.x, x)


_PACK_ALL = """
import hashlib, sys
from blfquad.control.registry import SPECS
from blfquad.plant.native import NativePlant
from blfquad.simulation.build import pack
from blfquad.simulation.loop import compiled_law, fly
from blfquad.simulation.runner import resolve
for c in sorted(SPECS):
    for preset in ("paper", "hardware-like"):
        cfg, gains = resolve(preset, c, None)
        p = pack(cfg, c, gains)
        h = hashlib.sha256()
        for a in (p.cp, p.cs, p.pp, p.dp, p.rp, p.x0, p.f0):
            h.update(a.tobytes())
        print(c, preset, h.hexdigest())
"""


def test_the_packed_vectors_do_not_depend_on_the_cpu_dispatch_of_numpy_or_openblas():
    """The parameters every flight starts from are the same bits whichever kernels numpy and OpenBLAS dispatch to
    (their CPU-dependent paths made a Xeon and an EPYC fly other bits, docs/reproducibility.md): packed in a
    process with numpy's dispatched features and another OpenBLAS kernel family switched off, they equal this
    machine's default."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
    import bits_across_cpus as bits

    def packed(extra: dict[str, str]) -> str:
        env = {**os.environ, **extra}
        return subprocess.run([sys.executable, "-c", _PACK_ALL], env=env, capture_output=True, text=True,
                              check=True).stdout  # fmt: skip

    default = packed({})
    assert len(default.splitlines()) == 2 * len(REGISTRY)
    variants = bits.variants()
    for name in ("numpy-baseline", "openblas-other"):
        assert packed(variants[name]) == default, name


@pytest.mark.parametrize("controller", sorted(REGISTRY))
def test_the_batch_kernel_of_each_controller_flies_as_its_run_engine(controller):
    """Three 2-s runs (different seeds and masses) in one chunk: the summaries and controller states equal
    those of the per-run engine, exactly."""
    packs = []
    for seed, mass in ((1, 1.1), (2, 1.2), (3, 1.3)):
        cfg, gains = resolve("paper", controller, ["duration_s=2", f"plant.mass={mass}"], seed)
        packs.append(pack(cfg, controller, gains))
    stack = {name: np.stack([getattr(p, name) for p in packs]) for name in ("cp", "cs", "pp", "dp", "rp", "x0", "f0")}
    res = np.tile(en.new_summary(), (len(packs), 1))
    cs = stack["cs"].copy()
    run = (stack["rp"], np.array([p.n_ctrl for p in packs]), np.array([p.n_sub for p in packs]),
           np.array([p.plant_dt for p in packs]), np.array([p.box for p in packs]))  # fmt: skip
    plant = (stack["pp"], stack["dp"], stack["x0"], stack["f0"])
    bt.fly_chunk(en.CONTROLLER_IDS[controller], (stack["cp"], cs), plant, run, res)
    for i, p in enumerate(packs):
        x, f, s, r = p.x0.copy(), p.f0.copy(), p.cs.copy(), en.new_summary()
        en.run_closed_loop(p.cid, *p.args(x, f, s), np.zeros((0, en.L_SIZE)), r)
        assert [v.hex() for v in res[i]] == [v.hex() for v in r]
        assert np.array_equal(cs[i], s)


def test_each_controller_has_its_own_engine_and_batch_kernel_bound_to_its_own_step():
    engines = {cid: en.closed_loop(cid) for cid in en.CONTROLLER_NAMES}
    kernels = {cid: bt.chunk_kernel(cid) for cid in en.CONTROLLER_NAMES}
    assert len({id(e) for e in engines.values()}) == len({id(k) for k in kernels.values()}) == len(REGISTRY)
    for name, spec in REGISTRY.items():
        cid = en.CONTROLLER_IDS[name]
        engine, kernel = engines[cid], kernels[cid]
        assert engine is en.closed_loop(cid) and kernel is bt.chunk_kernel(cid)  # made once
        loop = engine.py_func.__globals__["_fly"]
        assert loop.py_func.__globals__["_step"] is en.STEPS[cid] is spec.step
        assert loop.py_func.__qualname__ == f"fly_{name.replace('-', '_')}"
        # the built-in steps and so their loops count no references (blfquad/compiled.py)
        assert not counts_references(spec.step) and not counts_references(loop)
        assert kernel.py_func.__globals__["_run_loop"] is engine
        suffix = name.replace("-", "_")
        assert engine.py_func.__qualname__ == f"run_closed_loop_{suffix}"  # numba's cache file is named after it
        assert kernel.py_func.__qualname__ == f"fly_chunk_{suffix}"
    # the templates themselves are untouched: their placeholders still stand in their modules
    assert en._fly.__globals__["_step"] is en._step and en._closed_loop.__globals__["_fly"] is en._fly
    assert bt._fly_chunk.__globals__["_run_loop"] is bt._run_loop


def test_a_compiling_kernel_says_so_once_on_stderr_and_a_compiled_one_says_nothing(capsys):
    @numba.njit
    def kernel(x):
        return x + 1.0

    with en.announce_compile(kernel, "pid engine", 12):
        assert kernel(1.0) == 2.0
        assert kernel(2.0) == 3.0
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err == "blfquad: compiling the pid engine (first run only, about 12 s)\n"
    with en.announce_compile(kernel, "pid engine", 12):
        kernel(3.0)
    assert capsys.readouterr() == ("", "")


CACHED = """
import numba
from blfquad.simulation import engine as en
@numba.njit(cache=True)
def kernel(x):
    return x + 1.0
with en.announce_compile(kernel, "pid engine", 12):
    print(kernel(1.0))
"""


def test_a_kernel_loaded_from_numbas_cache_says_nothing(tmp_path):
    """First process compiles (one line on stderr), the second loads the cached kernel (nothing on stderr)."""
    script = tmp_path / "kernel_mod.py"
    script.write_text(CACHED)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    first = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, check=True)
    second = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=env, check=True)
    assert first.stdout == second.stdout == "2.0\n"
    assert "blfquad: compiling the pid engine" in first.stderr
    assert "compiling" not in second.stderr, second.stderr


def test_a_warm_run_prints_no_compile_line():
    """The engines of this process are compiled by now (or cached): a run prints nothing on stderr."""
    blfquad.simulate("paper", "pid", sets=["duration_s=0.1"], log=False)
    proc = subprocess.run(
        [sys.executable, "-c", "import blfquad; blfquad.simulate('paper', 'pid', sets=['duration_s=0.1'])"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert "compiling" not in proc.stderr, proc.stderr


@settings(max_examples=3000, deadline=None)
@given(
    phi=st.floats(1e-300, 1e300),
    frac=st.floats(-2.0, 2.0),
    m=st.floats(-1e3, 1e3),
    wiggle=st.integers(-8, 8),
)
def test_the_margin_division_is_skipped_only_where_it_cannot_lower_the_minimum(phi, frac, m, wiggle):
    """record_sample's shortcut (engine.new_minimum_possible): when it says no new minimum, the margin (phi -
    |z|)/phi is >= the running minimum, so skipping the division keeps the minimum bit for bit. The cases sit at
    the edge: d within a few ulps of m phi."""
    d = float(np.nextafter(m * phi, np.inf if wiggle > 0 else -np.inf)) if wiggle else frac * phi
    for _ in range(abs(wiggle)):
        d = float(np.nextafter(d, np.inf if wiggle > 0 else -np.inf))
    if not en.new_minimum_possible(d, phi, m):
        assert d / phi >= m
