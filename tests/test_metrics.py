"""Table 3's metrics (MVTE = max |e|, RMSVTE = sqrt(mean e^2)), the constraint bookkeeping, and result.json
(docs/result-schema.md), computed by the engine's own per-sample accumulation (engine.finish_sample)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import blfquad
from blfquad.control import common as cm
from blfquad.plant.dynamics import N_STATE
from blfquad.plant.params import Vehicle
from blfquad.scenarios.disturbance import pack_disturbance
from blfquad.scenarios.reference import REF_SIZE
from blfquad.simulation import engine as en
from blfquad.simulation.result import AXES, Result

G = 9.81
DT = 1e-3


def make_result(summary: np.ndarray, log: np.ndarray | None = None) -> Result:
    cfg = {"control_dt_s": DT, "plant_dt_s": DT, "duration_s": 1.0, "seed": 0}
    return Result(
        scenario="synthetic", controller="none", config=cfg, summary=summary,
        log=np.zeros((0, en.L_SIZE)) if log is None else log, transmissions=0, wall_time_s=0.0, version="t",
    )  # fmt: skip


class Bench:
    """Drive engine.finish_sample sample by sample with chosen errors, z and Phi (the state is reset before
    each sample, so the plant step in between does not matter)."""

    def __init__(self):
        veh = Vehicle()
        self.pp = veh.pack()
        self.dp = pack_disturbance("none")
        self.hover = veh.hover_thrust_per_rotor
        self.res = en.new_summary()
        self.work = np.empty((5, N_STATE))
        self.u, self.f_cmd, self.e = np.empty(4), np.empty(4), np.empty(6)
        self.row = np.empty(0)  # no log

    def sample(self, k, x, ref, att=(0.0, 0.0), z1=None, phi1=None):
        out = np.zeros(cm.OUT_SIZE)
        out[cm.OUT_F : cm.OUT_F + 4] = self.hover
        out[cm.OUT_ATT : cm.OUT_ATT + 2] = att
        out[cm.OUT_PHI1 : cm.OUT_PHI1 + 6] = np.inf if phi1 is None else phi1
        out[cm.OUT_PHI2 : cm.OUT_PHI2 + 6] = np.inf
        if z1 is not None:
            out[cm.OUT_Z1 : cm.OUT_Z1 + 6] = z1
        f = np.full(4, self.hover)
        plant = (self.pp, self.dp, np.array(x, dtype=np.float64), f)
        run = (np.empty(0), 0, 1, DT, 50.0)  # the reference table and the samples: unused here
        ref = np.array(ref, dtype=np.float64)
        scratch = (ref, out, np.empty(N_STATE), self.f_cmd, self.e, self.u, self.work, self.row, np.empty(0))
        stop = en.finish_sample(k, plant, run, scratch, self.res, self.row)
        assert not stop


def test_sine_errors_give_mvte_equal_amplitude_and_rmsvte_amplitude_over_root_two():
    """e_i = A_i sin (or cos) over 4 whole periods of 100 samples: max |e| = A, sqrt(mean e^2) = A / sqrt 2."""
    bench = Bench()
    amp = np.array([0.3, 0.2, 0.1, 0.05, 0.04, 0.02])
    ref = np.zeros(REF_SIZE)
    ref[:3] = [1.0, -2.0, 1.5]
    ref[9] = 0.3  # psi_d
    att = (0.01, -0.02)  # phi_d, theta_d: roll and pitch errors are measured against these
    n = 400
    for k in range(n):
        s, c = math.sin(2 * math.pi * k / 100), math.cos(2 * math.pi * k / 100)
        x = np.zeros(N_STATE)
        x[0] = ref[0] + amp[0] * s
        x[1] = ref[1] + amp[1] * c
        x[2] = ref[2] - amp[2] * s
        x[3] = att[0] + amp[3] * s
        x[4] = att[1] + amp[4] * c
        x[5] = ref[9] + amp[5] * s
        bench.sample(k, x, ref, att)
    res = make_result(bench.res)
    assert res.samples == n
    for i, a in enumerate(AXES):
        assert res.metrics[a]["mvte"] == pytest.approx(amp[i], rel=1e-12), a
        assert res.metrics[a]["rmsvte"] == pytest.approx(amp[i] / math.sqrt(2.0), rel=1e-12), a


def test_constant_error_gives_equal_mvte_and_rmsvte():
    bench = Bench()
    ref = np.zeros(REF_SIZE)
    x = np.zeros(N_STATE)
    x[0] = -0.25
    for k in range(37):
        bench.sample(k, x, ref)
    m = make_result(bench.res).metrics
    assert m["x"] == pytest.approx({"mvte": 0.25, "rmsvte": 0.25}, rel=1e-14)
    assert m["y"] == {"mvte": 0.0, "rmsvte": 0.0}


def test_metrics_property_maps_max_and_sum_of_squares_per_axis():
    summary = en.new_summary()
    summary[en.R_SAMPLES] = 4.0
    summary[en.R_MSAMPLES] = 4.0  # the samples the metric window counted
    for i in range(6):
        summary[en.R_MAXE + i] = 0.1 * (i + 1)
        summary[en.R_SSE + i] = 4.0 * (0.01 * (i + 1)) ** 2  # so that RMSVTE = 0.01 (i + 1)
    m = make_result(summary).metrics
    assert list(m) == ["x", "y", "z", "phi", "theta", "psi"]
    for i, a in enumerate(AXES):
        assert m[a]["mvte"] == pytest.approx(0.1 * (i + 1), rel=1e-14)
        assert m[a]["rmsvte"] == pytest.approx(0.01 * (i + 1), rel=1e-14)


def test_barrier_violations_are_counted_per_sample_with_first_time_channel_and_min_margin():
    bench = Bench()
    ref = np.zeros(REF_SIZE)
    x = np.zeros(N_STATE)
    phi1 = np.full(6, 0.5)
    for k in range(40):
        z1 = np.full(6, 0.25)
        if 10 <= k < 15:
            z1[2] = -0.6  # |z| >= Phi on channel z for 5 samples
            z1[4] = 0.55  # a second channel in the same samples: still one violating sample each
        bench.sample(k, x, ref, z1=z1, phi1=phi1)
    c = make_result(bench.res).constraints
    assert c["violations"] == 5
    assert c["first_violation_time_s"] == pytest.approx(10 * DT)
    assert c["first_violation_channel"] == "z"
    assert c["min_margin"] == pytest.approx((0.5 - 0.6) / 0.5)


def test_no_barrier_inside_bounds_gives_no_violation_and_the_smallest_margin():
    bench = Bench()
    x = np.zeros(N_STATE)
    for k, z in enumerate([0.1, 0.3, 0.2]):
        bench.sample(k, x, np.zeros(REF_SIZE), z1=np.full(6, z), phi1=np.full(6, 0.4))
    c = make_result(bench.res).constraints
    assert c["violations"] == 0 and c["first_violation_time_s"] is None and c["first_violation_channel"] is None
    assert c["min_margin"] == pytest.approx(0.25)


# ---- flown runs ------------------------------------------------------------------------------------------------
class Hold:
    """A Python controller that commands exactly the hover inputs."""

    def reset(self):
        pass

    def update(self, t, state, reference):
        return [G, 0.0, 0.0, 0.0]


class Tip:
    """Hover thrust plus a constant roll acceleration of 50 rad/s^2: phi reaches 90 degrees near 0.25 s."""

    def reset(self):
        pass

    def update(self, t, state, reference):
        return [G, 50.0, 0.0, 0.0]


HOVER_SETS = [
    "duration_s=2", "control_dt_s=0.01", "reference.kind='hover'", "reference.altitude_m=0.5",
    "disturbance.kind='none'", "initial.position=[0.3, -0.2, 0.5]", "quantizer.enabled=false",
]  # fmt: skip
# (a Python controller's commands are quantized like the built-ins': exact hover needs the quantizer off)


def test_hovering_off_the_reference_gives_the_offset_as_both_metrics():
    res = blfquad.simulate("paper", Hold(), sets=HOVER_SETS)
    assert res.samples == 200
    m = res.metrics
    assert m["x"]["mvte"] == pytest.approx(0.3, abs=1e-9) and m["x"]["rmsvte"] == pytest.approx(0.3, abs=1e-9)
    assert m["y"]["mvte"] == pytest.approx(0.2, abs=1e-9) and m["y"]["rmsvte"] == pytest.approx(0.2, abs=1e-9)
    for a in ("z", "phi", "theta", "psi"):
        assert m[a]["mvte"] < 1e-9 and m[a]["rmsvte"] < 1e-9


def test_a_run_that_tips_over_reports_diverged_with_its_time():
    res = blfquad.simulate("paper", Tip(), sets=HOVER_SETS)
    d = res.to_dict()
    assert d["status"] == "diverged"
    assert d["status_detail"] == "tilt beyond 90 degrees"
    assert d["status_time_s"] == pytest.approx(math.sqrt(math.pi / 50.0), abs=0.02)
    assert res.samples < 200
    assert all(math.isfinite(v) for axis in d["metrics"].values() for v in axis.values())


@pytest.fixture(scope="module")
def pid_run() -> Result:
    return blfquad.simulate("paper", "pid", sets=["duration_s=2"])


def test_compiled_run_metrics_equal_max_and_rms_of_the_logged_errors(pid_run):
    r = pid_run
    assert r.samples == 2000 == r.log.shape[0]
    errors = {
        "x": r.column("x") - r.column("x_ref"),
        "y": r.column("y") - r.column("y_ref"),
        "z": r.column("z") - r.column("z_ref"),
        "phi": r.column("phi") - r.column("phi_d"),
        "theta": r.column("theta") - r.column("theta_d"),
        "psi": r.column("psi") - r.column("psi_ref"),
    }
    for a, e in errors.items():
        assert r.metrics[a]["mvte"] == pytest.approx(np.max(np.abs(e)), rel=1e-12), a
        assert r.metrics[a]["rmsvte"] == pytest.approx(np.sqrt(np.mean(e**2)), rel=1e-9), a
    assert r.metrics["x"]["mvte"] > 0.0  # the helix is not tracked perfectly, so the check above has teeth


def test_result_dict_has_every_field_of_the_result_json_contract(pid_run):
    d = pid_run.to_dict()
    assert d["version"] == blfquad.__version__
    assert d["scenario"] == "paper" and d["controller"] == "pid"
    assert isinstance(d["seed"], int) and not isinstance(d["seed"], bool)
    assert d["duration_s"] == 2.0 and d["plant_dt_s"] == 0.001 and d["control_dt_s"] == 0.001
    assert d["status"] in ("ok", "diverged", "constraint_violated")
    assert d["status"] == "ok" and d["status_time_s"] is None
    assert set(d["metrics"]) == {"x", "y", "z", "phi", "theta", "psi"}
    for axis in d["metrics"].values():
        assert set(axis) == {"mvte", "rmsvte"}
        assert all(isinstance(v, float) and math.isfinite(v) for v in axis.values())
        assert axis["rmsvte"] <= axis["mvte"]
    assert isinstance(d["constraints"]["violations"], int)
    assert isinstance(d["constraints"]["min_margin"], float)
    assert isinstance(d["quantizer"]["transmissions"], int) and d["quantizer"]["transmissions"] >= 0
    assert isinstance(d["wall_time_s"], float) and d["wall_time_s"] >= 0.0
    cfg = d["config"]
    assert cfg["duration_s"] == 2.0 and cfg["plant"]["mass"] == 1.2 and cfg["controller"]["name"] == "pid"
    assert "kp" in cfg["controller"] and cfg["reference"]["kind"] == "paper-helix"
    json.dumps(d, allow_nan=False)  # strict JSON: no NaN or Infinity anywhere
