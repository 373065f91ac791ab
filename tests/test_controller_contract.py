"""The contract every registered controller meets (control/spec.py), and a new controller in one file.

For each spec in the registry: its gains model validates its own defaults, ``pack`` puts the common header first,
``init`` sizes a state with the common header, the parameter and state vectors have the sizes of the spec's
layouts, one compiled step from the start writes finite rotor commands, a step writes nothing but ``out`` and
``cs`` (and nothing outside them), and a short flight of the paper preset ends ``ok`` with finite metrics.
Then ``examples/pd_controller.py``, a controller defined in one file and registered with one line, flies
through ``simulate`` like a built-in one, quantized and scored the same (in a subprocess, so that the registry
of this process stays the built-ins')."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blfquad
from blfquad.control import common as cm
from blfquad.control import registry
from blfquad.control.spec import ControllerSpec
from blfquad.plant.dynamics import N_STATE
from blfquad.scenarios.reference import REF_SIZE, reference
from blfquad.simulation import engine as en
from blfquad.simulation.build import pack
from blfquad.simulation.runner import resolve

ROOT = Path(__file__).resolve().parents[1]
NAMES = sorted(registry.SPECS)


def test_the_registry_holds_the_five_built_ins_in_their_id_order():
    assert list(registry.SPECS) == ["pid", "ftaqc", "fls-pid", "se3", "ftaqc-lag"]
    assert registry.IDS == {n: i for i, n in enumerate(registry.SPECS)} == en.CONTROLLER_IDS
    assert {v: k for k, v in registry.IDS.items()} == registry.NAMES == en.CONTROLLER_NAMES


@pytest.mark.parametrize("name", NAMES)
def test_spec_fields(name):
    spec = registry.get(name)
    assert isinstance(spec, ControllerSpec) and spec.name == name and spec.summary
    assert spec.gains().model_dump() == spec.gains.model_validate(spec.gains().model_dump()).model_dump()
    assert {"att_ref_wn", "att_ref_damping"} <= set(spec.gains.model_fields)  # the common header reads them
    assert spec.colour.startswith("tab:") and spec.cache  # built-ins: cached (the cache key is the sources)
    assert (spec.preflight is not None) == spec.barrier  # a barrier controller checks its start
    assert hasattr(spec.step, "py_func")  # a numba dispatcher


@pytest.mark.parametrize("name", NAMES)
def test_pack_init_and_one_step_from_the_start(name):
    cfg, gains = resolve("paper", name)
    p = pack(cfg, name, gains)
    assert p.cp.dtype == np.float64 and p.cp.ndim == 1 and p.cp.size > cm.H_SIZE
    assert p.cs.dtype == np.float64 and p.cs.ndim == 1 and p.cs.size >= cm.S_SIZE
    assert np.isfinite(p.cp).all()
    ref = np.empty(REF_SIZE)
    reference(0.0, p.rp, ref)
    out = np.zeros(cm.OUT_SIZE)
    en.controller_step(en.CONTROLLER_IDS[name], 0.0, p.x0.copy(), ref, p.cp, p.cs, out)
    forces = out[cm.OUT_F : cm.OUT_F + 4]
    assert np.isfinite(forces).all() and (forces > 0).all(), forces
    assert np.isfinite(out[cm.OUT_U : cm.OUT_U + 4]).all()
    assert p.x0.shape == (N_STATE,)


@pytest.mark.parametrize("name", NAMES)
def test_the_parameter_and_state_sizes_are_those_of_the_specs_layouts(name):
    spec = registry.get(name)
    assert spec.params is not None and spec.state is not None  # every built-in declares them
    cfg, gains = resolve("paper", name)
    p = pack(cfg, name, gains)
    assert p.cp.size == spec.params.end and spec.params.start >= cm.H_SIZE
    assert p.cs.size == spec.state.end
    assert spec.state is cm.STATE_HEADER or spec.state.start >= cm.S_SIZE
    assert (spec.state is cm.STATE_HEADER) == (p.cs.size == cm.S_SIZE)  # only se3 has no state of its own
    # the state holds no bench bookkeeping (issue 25): the common header is the link and the monitor
    assert cm.S_SIZE < 400 and not any(n.startswith(("TX", "HIST", "TRANS")) for n in cm.STATE_HEADER.names)


SENTINEL = 64  # doubles of a known pattern on either side of every array a step is given


def _guarded(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(buffer, view): ``a`` copied into the middle of a buffer whose ends hold a sentinel pattern."""
    buf = np.full(a.size + 2 * SENTINEL, -1.2345e300)
    view = buf[SENTINEL : SENTINEL + a.size]
    view[:] = a
    return buf, view


@pytest.mark.parametrize("name", NAMES)
def test_a_step_writes_only_out_and_cs_and_within_them(name):
    """200 steps along a short flight's states: meas, ref and cp come back bit for bit, and nothing is written
    outside out and cs (the sentinels around every array stay)."""
    cfg, gains = resolve("paper", name, ["duration_s=0.2"])
    p = pack(cfg, name, gains)
    flight = blfquad.simulate("paper", name, sets=["duration_s=0.2"])
    x_of = flight.log[:, en.L_X : en.L_X + N_STATE]
    ref_of = flight.log[:, en.L_REF : en.L_REF + REF_SIZE]
    cid = en.CONTROLLER_IDS[name]
    cp_buf, cp = _guarded(p.cp)
    cs_buf, cs = _guarded(p.cs)
    out_buf, out = _guarded(np.zeros(cm.OUT_SIZE))
    cp_before, changed = cp_buf.copy(), np.zeros(p.cs.size, dtype=bool)
    for k in range(x_of.shape[0]):
        meas_buf, meas = _guarded(x_of[k])
        ref_buf, ref = _guarded(ref_of[k])
        meas_before, ref_before, cs_before = meas_buf.copy(), ref_buf.copy(), cs.copy()
        en.controller_step(cid, k * cfg.control_dt_s, meas, ref, cp, cs, out)
        assert meas_buf.tobytes() == meas_before.tobytes() and ref_buf.tobytes() == ref_before.tobytes()
        changed |= cs != cs_before
    assert cp_buf.tobytes() == cp_before.tobytes()
    for buf in (cs_buf, out_buf):
        assert (buf[:SENTINEL] == -1.2345e300).all() and (buf[-SENTINEL:] == -1.2345e300).all()
    assert np.isfinite(out[cm.OUT_F : cm.OUT_F + 4]).all() and changed.any()


@pytest.mark.parametrize("name", NAMES)
def test_a_short_flight_ends_ok_with_finite_metrics(name):
    res = blfquad.simulate("paper", name, sets=["duration_s=0.5"])
    assert res.status == "ok", (name, res.status, res.status_detail)
    assert res.samples == 500
    assert all(math.isfinite(v) for m in res.metrics.values() for v in m.values())


def test_an_unknown_controller_is_refused_with_the_choices_and_the_closest():
    with pytest.raises(blfquad.ConfigError, match=r"--controller 'ftqc': unknown; choose one of .*mean 'ftaqc'"):
        registry.get("ftqc")


def test_register_refuses_a_taken_name_and_a_bad_one():
    spec = registry.get("pid")
    assert registry.register(spec) is spec  # the same spec again: no-op
    with pytest.raises(ValueError, match="already registered"):
        registry.register(ControllerSpec("pid", "x", spec.gains, spec.pack, spec.init, spec.step))
    with pytest.raises(ValueError, match="must match"):
        registry.register(ControllerSpec("Bad Name", "x", spec.gains, spec.pack, spec.init, spec.step))
    with pytest.raises(ValueError, match="clashes"):
        registry.register(ControllerSpec("fls_pid", "x", spec.gains, spec.pack, spec.init, spec.step))
    assert list(registry.SPECS) == ["pid", "ftaqc", "fls-pid", "se3", "ftaqc-lag"]


ONE_FILE = """
import json, sys
sys.path.insert(0, {examples!r})
import blfquad
import pd_controller  # the one line that registers "pd" is in the file itself
from blfquad.control import registry
res = blfquad.simulate("paper", controller="pd", sets=["duration_s=3"])
pid = blfquad.simulate("paper", controller="pid", sets=["duration_s=3", "controller.pid.ki=[0,0,0,0,0,0]"])
print(json.dumps({{
    "listed": "pd" in registry.SPECS,
    "status": res.status,
    "transmissions": res.transmissions,
    "z_rms": res.metrics["z"]["rmsvte"],
    "pid_no_i_z_rms": pid.metrics["z"]["rmsvte"],
    "gains": res.config["controller"],
}}))
"""


def test_a_controller_defined_in_one_file_and_registered_with_one_line_flies_like_a_built_in():
    code = ONE_FILE.format(examples=str(ROOT / "examples"))
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["listed"] and got["status"] == "ok"
    assert got["transmissions"] > 0  # quantized like the built-ins (the paper preset's quantizer is on)
    assert got["gains"]["name"] == "pd" and got["gains"]["kp"][0] == 6.25
    # the PD is pid without its integrators: the same cascade, so the same errors to rounding
    assert got["z_rms"] == pytest.approx(got["pid_no_i_z_rms"], rel=1e-9)
