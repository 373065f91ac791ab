"""One compiled engine per controller (engine.closed_loop, batch.chunk_kernel): the same numbers as the single
engine that dispatched every controller, and the line on stderr while an engine compiles."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import blfquad
from blfquad.compiled import counts_references
from blfquad.control.registry import SPECS as REGISTRY
from blfquad.simulation import batch as bt
from blfquad.simulation import engine as en
from blfquad.simulation.build import pack
from blfquad.simulation.runner import resolve

# The paper preset (60 s, logged) flown by each controller through the engine before the split (one compiled
# loop, engine.controller_step's `elif cid ==` chain, commit b3bb771): the summary vector as float.hex, the
# transmission count and the sha256 of the log's bytes. Exact on this project's machine (x86-64, glibc's libm,
# numba 0.68.1); a platform whose libm rounds exp/sin/atan differently in the last bit would differ everywhere
# and should regenerate these from the old engine, not loosen the comparison.
EXPECTED = {
    "pid": (
        (
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x0.0p+0", "-0x1.0000000000000p+0",
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x1.84d65ddb12639p-1", "0x1.d4c0000000000p+15",
            "0x0.0p+0", "0x1.36b4a04e30db4p-4", "0x1.a059d69d16400p-6", "0x1.c402424b76960p-5",
            "0x1.5eef7abb0e272p-11", "0x1.311dbc8d4e502p-3", "0x1.0960e3643d86bp-7", "0x1.0ca17055b539bp+4",
            "0x1.67498d6119585p+3", "0x1.fec71c0162db3p+4", "0x1.0934e8ce9bd9cp-9", "0x1.a34b86a936a46p+0",
            "0x1.2de8cc9262648p-5", "-0x1.0000000000000p+0", "-0x1.0000000000000p+0", "0x1.84d65ddb12639p-1",
            "0x0.0p+0",
        ),
        64753,
        "52ec252111e2b79210914add8e1b07332f99283e2254ad24a1163de53b1ae9f7",
    ),
    "ftaqc": (
        (
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x0.0p+0", "-0x1.0000000000000p+0",
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x1.529dcd70f1088p-1", "0x1.d4c0000000000p+15",
            "0x0.0p+0", "0x1.1f3ce9002a3dep-4", "0x1.87d0a926d6380p-6", "0x1.52cc3729b1480p-7",
            "0x1.bb0ca843f9ffep-5", "0x1.91801ff63c786p-3", "0x1.62e4dec8d1fddp-5", "0x1.765e92e8abeebp+3",
            "0x1.2da572a3b62b3p+3", "0x1.abf61e2b82885p+0", "0x1.af70b6bf98a84p+1", "0x1.58f556a19f9bdp+3",
            "0x1.d25616e421fbdp+4", "-0x1.0000000000000p+0", "-0x1.0000000000000p+0", "0x1.3d009a6eed1edp-1",
            "0x0.0p+0",
        ),
        55940,
        "c3b666d07bf39ed9041bfe088a301d4d7a91a07e1f459419062d305e372b1c75",
    ),
    "fls-pid": (
        (
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x0.0p+0", "-0x1.0000000000000p+0",
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x1.8edd77f4c870fp-1", "0x1.d4c0000000000p+15",
            "0x0.0p+0", "0x1.32d80bb1efda2p-4", "0x1.aff9622185e80p-6", "0x1.9f34f426bde90p-5",
            "0x1.9574e8b8e7ffep-11", "0x1.12fd650319ec1p-3", "0x1.14884a39cb7a5p-7", "0x1.0e66a9bba42c1p+4",
            "0x1.782f69dd6e322p+3", "0x1.8983d248472afp+4", "0x1.158413fb91808p-9", "0x1.38b583699e243p+0",
            "0x1.351d69403bd1bp-5", "-0x1.0000000000000p+0", "-0x1.0000000000000p+0", "0x1.8edd77f4c870fp-1",
            "0x0.0p+0",
        ),
        63783,
        "371e350d2b8530287cb34cb394c2c0db3d0f8f4e2c6c29200328fae53cc66532",
    ),
    "se3": (
        (
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x0.0p+0", "-0x1.0000000000000p+0",
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x1.c15d141433402p-1", "0x1.d4c0000000000p+15",
            "0x0.0p+0", "0x1.7019802a05db4p-4", "0x1.98fea9996fc70p-6", "0x1.ca801d5001b00p-6",
            "0x1.e19f7452c743bp-7", "0x1.12fd650319ec1p-3", "0x1.84f08ad6d5b76p-9", "0x1.f4995426707f9p+3",
            "0x1.7692a167265b2p+3", "0x1.d53ee0c77d17dp+2", "0x1.ae534357ee491p-1", "0x1.b383afede77bap+1",
            "0x1.e27c6478fd331p-8", "-0x1.0000000000000p+0", "-0x1.0000000000000p+0", "0x1.c15d141433402p-1",
            "0x0.0p+0",
        ),
        51391,
        "b85a38aabb9a62ad7fad2946308e063ea7778d0825c4e1d1aeaf1f132ee4ca82",
    ),
    "ftaqc-lag": (
        (
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x0.0p+0", "-0x1.0000000000000p+0",
            "0x0.0p+0", "-0x1.0000000000000p+0", "0x1.a3942d7470158p-1", "0x1.d4c0000000000p+15",
            "0x0.0p+0", "0x1.18ff55b43ebc6p-3", "0x1.654eaed5a8c00p-7", "0x1.7c7994a49bd00p-7",
            "0x1.af41b461702f9p-6", "0x1.da6609f816a72p-5", "0x1.2c145522a726cp-8", "0x1.8c376e6c4c1b2p+3",
            "0x1.42fff11f0bf92p+1", "0x1.e8458e1582794p+0", "0x1.6daac418f390bp-1", "0x1.4c3951e65013cp+0",
            "0x1.1ee87ee1ab7dbp-8", "-0x1.0000000000000p+0", "-0x1.0000000000000p+0", "0x1.95eea02114106p-1",
            "0x0.0p+0",
        ),
        80352,
        "4df7ce0fcdb34c814c213c1e6c8e64340beb3ea9cac73c498d4810e40b1cf47b",
    ),
}


@pytest.mark.parametrize("controller", sorted(EXPECTED))
def test_paper_preset_flies_bit_identical_to_the_single_dispatching_engine(controller):
    hexes, transmissions, digest = EXPECTED[controller]
    res = blfquad.simulate("paper", controller)
    # the slots the engine had then (the metric window and the link's figures were appended after them, issue 15)
    assert [float(v).hex() for v in res.summary[: len(hexes)]] == list(hexes)
    assert res.summary[en.R_MSAMPLES] == res.samples and res.summary[en.R_FROM_K] == 0.0
    assert res.transmissions == transmissions
    assert hashlib.sha256(np.ascontiguousarray(res.log).tobytes()).hexdigest() == digest


@pytest.mark.parametrize("controller", sorted(EXPECTED))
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
