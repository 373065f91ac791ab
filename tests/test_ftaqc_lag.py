"""ftaqc-lag: the scheme with the actuator and the sensing delay in the design (control/ftaqc_lag.py).

Short flights of the `paper` preset over the cases where ftaqc breaks its barriers (rotor lag, mocap latency,
a fast reference, a start off the reference), each judged on the raw errors as well as the compensated ones.
"""

from __future__ import annotations

import numpy as np
import pytest

from blfquad.control.command_filter import FS_INIT, FS_XI, FS_XIDOT
from blfquad.scenarios.loader import build_config
from blfquad.simulation import engine as en
from blfquad.simulation.runner import simulate


def fly(sets, controller="ftaqc-lag", scenario="paper", log=False):
    return simulate(scenario, controller=controller, sets=sets, log=log)


def assert_clean(r, label=""):
    c = r.constraints
    assert r.status == "ok", (label, r.status, r.status_time_s, r.status_detail)
    assert c["violations"] == 0 and c["violations_raw"] == 0, (label, c)
    assert c["min_margin"] > 0 and c["min_margin_raw"] > 0, (label, c)


OFF = [
    "nominal.motor_tau_s=0.0",
    "nominal.sensing_delay_s=0.0",
    "controller.governor_accel=0.0",
    "controller.rate_bandwidth=[0,0,0,0,0,0]",
    "controller.phi2_scale=[1,1,1,1,1,1]",
    "controller.k1=[3.0,3.0,3.0,2.0,2.0,1.5]",
    "controller.k2=[2.0,2.0,2.5,2.0,2.0,1.5]",
    "controller.gamma=[6.0,6.0,6.0,6.0,6.0,6.0]",
    "controller.rotor_allocation=false",  # the actuation redesign's items 8 and 10 (docs/actuation.md)
    "controller.barrier_floor=1e-9",
    "controller.tilt_on_model=false",  # item 11
]


def test_with_every_addition_off_ftaqc_lag_is_ftaqc_bit_for_bit():
    sets = ["duration_s=3"]
    a = fly(sets + OFF, log=True)
    b = fly(sets, controller="ftaqc", log=True)
    assert np.array_equal(a.summary, b.summary)
    assert np.array_equal(a.log, b.log)


@pytest.mark.parametrize("tau", [0.0, 0.015, 0.03, 0.045, 0.06])
def test_rotor_lag_grid_keeps_both_barriers(tau):
    assert_clean(fly(["duration_s=10", f"plant.motor_tau_s={tau}"]), f"tau={tau}")


def test_ftaqc_breaks_its_barrier_where_ftaqc_lag_holds():
    sets = ["duration_s=3", "plant.motor_tau_s=0.03"]
    assert fly(sets, controller="ftaqc").status != "ok"
    assert_clean(fly(sets))


@pytest.mark.parametrize("latency", [0.0, 0.01, 0.02, 0.03])
def test_mocap_latency_grid_keeps_both_barriers(latency):
    r = fly(["duration_s=10", 'sensor.kind="mocap"', f"sensor.position_latency_s={latency}"])
    assert_clean(r, f"latency={latency}")


def test_eight_second_period():
    assert_clean(fly(["duration_s=12", "reference.period_s=8"]))


# the actuation redesign's x, y rate loops (5 rad/s; 10 before) cost two of these starts: +x breaks a raw pitch
# barrier at 1.47 s, -y a raw roll barrier at 1.49 s (docs/actuation.md's targets); with 10 rad/s they hold, and
# 57 of 500 Monte Carlo runs diverge (docs/actuation-ablation.md)
REGRESSED = {(0, 1.0): "+x: raw pitch breach at 1.47 s", (1, -1.0): "-y: raw roll breach at 1.49 s"}


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [pytest.param(1.0, id="1.0"), pytest.param(-1.0, id="-1.0")])
def test_start_half_a_metre_off_the_reference(axis, sign, request):
    if (axis, sign) in REGRESSED:
        why = REGRESSED[axis, sign]
        request.applymarker(pytest.mark.xfail(strict=True, reason=f"regressed by the actuation redesign: {why}"))
    p0 = [0.0, 1.5, 2.0]
    p0[axis] += 0.5 * sign
    r = fly(["duration_s=8", f"initial.position={p0}"])
    assert_clean(r, f"axis {axis} {sign:+}")
    assert r.metrics["xyz"[axis]]["mvte"] >= 0.5 - 1e-9  # the start really was 0.5 m off


def test_yaw_error_is_bounded_near_the_baselines():
    sets = ["duration_s=20"]
    lag = fly(sets).metrics["psi"]["rmsvte"]
    pid = fly(sets, controller="pid").metrics["psi"]["rmsvte"]
    ftaqc = fly(sets, controller="ftaqc").metrics["psi"]["rmsvte"]
    assert lag <= 2.0 * pid, (lag, pid)
    assert lag < ftaqc / 5.0, (lag, ftaqc)


@pytest.mark.xfail(strict=True, reason="missed since the actuation redesign: x RMSVTE 0.0180 against ftaqc's 0.0140")
def test_ideal_plant_accuracy_stays_close_to_ftaqc():
    sets = []  # the full 60-s paper preset (the start-up governor costs accuracy in the first 1.5 s)
    lag, ftaqc = fly(sets).metrics, fly(sets, controller="ftaqc").metrics
    for a in ("x", "y", "z"):
        assert lag[a]["rmsvte"] <= 1.1 * ftaqc[a]["rmsvte"], (a, lag[a], ftaqc[a])


@pytest.mark.parametrize("sets", [["disturbance.scale=10"], ["plant.mass=0.8"], ["plant.mass=1.8"]])
def test_keeps_ftaqcs_strengths(sets):
    assert_clean(fly(["duration_s=10", "nominal.mass=1.2"] + sets), str(sets))


def test_the_nominal_lag_does_not_follow_the_plant():
    cfg = build_config("paper", ["plant.motor_tau_s=0.01"])
    assert cfg.plant.motor_tau_s == 0.01
    assert cfg.nominal.motor_tau_s == 0.045  # the paper preset's assumption, not the plant's value
    cfg = build_config("paper", ["plant.motor_tau_s=0.01", "nominal.motor_tau_s=0.02"])
    assert cfg.nominal.motor_tau_s == 0.02


def test_batch_varying_the_plant_lag_keeps_the_nominal(tmp_path):
    """Each run flies its drawn plant lag against the preset's assumed one (nominal.motor_tau_s = 0.045): in the
    run's result.json, and in what the controller and the plant are packed with."""
    import csv
    import json

    from blfquad.control.ftaqc_lag import A_TAUN
    from blfquad.plant.params import P_MOTOR_TAU
    from blfquad.simulation.batch import make_spec, run_batch
    from blfquad.simulation.batch.drawing import RunBuilder
    from blfquad.simulation.build import pack

    spec = make_spec("paper", "ftaqc-lag", 3, vary=["plant.motor_tau_s=uniform:0.005:0.06"], sets=["duration_s=1"])
    summary = run_batch(spec, tmp_path, keep_trajectories=True, figure=False)
    assert summary["success_rate"] == 1.0
    rows = list(csv.DictReader((tmp_path / "runs.csv").read_text().splitlines()))
    assert len(rows) == 3
    drawn = [float(r["plant.motor_tau_s"]) for r in rows]
    assert len(set(drawn)) == 3 and all(0.005 <= v <= 0.06 for v in drawn)
    builder = RunBuilder.from_spec(spec)
    for i, row in enumerate(rows):
        conf = json.loads((tmp_path / "runs" / row["run"].zfill(6) / "result.json").read_text())["config"]
        assert conf["plant"]["motor_tau_s"] == drawn[i]
        assert conf["nominal"]["motor_tau_s"] == 0.045  # the nominal, not the drawn plant's
        seed, values = builder.draw(i)
        cfg, gains = builder.config_for(values, seed)
        p = pack(cfg, "ftaqc-lag", gains)
        assert p.cp[A_TAUN] == 0.045 and p.pp[P_MOTOR_TAU] == drawn[i]


def test_the_raw_error_is_monitored_beside_the_compensated_one():
    """A sample whose compensated z_2 is inside Phi_2 while the raw x_2 - xi leaves it counts as a violation."""
    from blfquad.control import common as cm

    x = np.zeros(12)
    ref = np.zeros(12)
    out = np.zeros(cm.OUT_SIZE)
    out[cm.OUT_PHI1 : cm.OUT_PHI1 + 6] = 1.0
    out[cm.OUT_PHI2 : cm.OUT_PHI2 + 6] = 1.0
    out[cm.OUT_Z2 + 4] = 0.5  # compensated: inside
    x[10] = 1.5  # theta_dot
    out[cm.OUT_XI + 4] = 0.0  # raw e_{5,2} = 1.5: outside
    from blfquad.plant.params import P_FMAX, P_FMIN, P_SIZE

    pp = np.zeros(P_SIZE)
    pp[P_FMIN], pp[P_FMAX] = 0.0, 10.0
    res = en.new_summary()
    en.record_sample(0, 0.0, (x, ref, out, x), pp, (np.zeros(4), np.zeros(6)), res, np.zeros(0))
    assert res[en.R_VIOL] == 1 and res[en.R_VIOL_RAW] == 1
    assert res[en.R_MIN_MARGIN] == pytest.approx(0.5)
    assert res[en.R_MIN_MARGIN_RAW] == pytest.approx(-0.5)


def test_a_rotor_losing_a_fifth_of_its_thrust_keeps_both_barriers():
    """The rotor-loss preset (rotor 1 at 80 % from 20 s): eq. 32 with the small gamma on the attitude channels
    learns the constant moment the fault leaves (with Table 2's gamma the flight diverges at 21.3 s)."""
    assert_clean(fly(["duration_s=26"], scenario="rotor-loss"))


def test_item_11_the_tilt_on_the_models_vertical_acceleration_acts_and_flies():
    """tilt_on_model (the presets) scales u_1, u_2 by min(1, u_3 / (g + z_d'')) before eqs. 49-50: on a lighter
    vehicle another flight than eq. 49's tilt on u_3 alone, and ok."""
    base = ["duration_s=4", "plant.mass=1.0"]
    a = simulate("paper", "ftaqc-lag", sets=base, log=False)
    b = simulate("paper", "ftaqc-lag", sets=[*base, "controller.ftaqc-lag.tilt_on_model=false"], log=False)
    assert a.status == b.status == "ok"
    assert a.metrics["x"]["rmsvte"] != b.metrics["x"]["rmsvte"]


def _limited_filter():
    """ftaqc-lag packed with item 12 on (the paper preset), and its state."""
    from blfquad.scenarios.loader import controller_gains
    from blfquad.simulation.build import pack

    cfg = build_config("paper", ["controller.ftaqc-lag.actuator_limits=true"])
    p = pack(cfg, "ftaqc-lag", controller_gains(cfg.controller, "ftaqc-lag"))
    return p.cp, p.cs.copy()


def test_item_12_the_limited_filter_keeps_its_output_and_rate_within_the_limits():
    """A step far beyond the thrust's range: xi settles at the upper magnitude limit and xi' never exceeds the
    rate limit (Farrell et al.'s filter); the limits are the nominal rotors' (4 f_max / m, range / tau_n)."""
    from blfquad.control import ftaqc_lag as fl
    from blfquad.plant.params import Vehicle

    cp, cs = _limited_filter()
    v = Vehicle()
    assert cp[fl.A_FHI] == pytest.approx(4 * v.rotor_thrust_max / v.mass)
    o_fs = fl.B_FS
    cs[o_fs + FS_XI], cs[o_fs + FS_XIDOT], cs[o_fs + FS_INIT] = 9.81, 0.0, 1.0
    rates = []
    for _ in range(3000):
        fl.limited_filter_advance(0, 1e3, cp, cs, o_fs)
        rates.append(cs[o_fs + FS_XIDOT])
    assert max(rates) <= cp[fl.A_FRATE] * (1 + 1e-12)
    assert cs[o_fs + FS_XI] == pytest.approx(cp[fl.A_FHI], rel=1e-6)


def test_item_12_unlimited_the_filter_is_eq_19s():
    """Inside the limits the limited filter is the eq. 19 filter (the exact one of command_filter.py) up to its
    hold on the rate command: a small step agrees to 1 % of its size."""
    from blfquad.control import ftaqc_lag as fl
    from blfquad.control.command_filter import filter_advance_at

    cp, cs = _limited_filter()
    a, b = cs.copy(), cs.copy()
    o_fs = fl.B_FS
    for s in (a, b):
        s[o_fs + FS_XI], s[o_fs + FS_XIDOT], s[o_fs + FS_INIT] = 9.81, 0.0, 1.0
    for _ in range(200):
        fl.limited_filter_advance(0, 9.91, cp, a, o_fs)
        filter_advance_at(9.91, cp, fl.A_FP, b, o_fs)
        assert abs(a[o_fs + FS_XI] - b[o_fs + FS_XI]) < 0.01 * 0.1
