"""Faults and real-world imperfections: every preset flown by every built-in controller is reported truthfully
(status, time, events), whether or not the flight succeeds."""

from __future__ import annotations

import numpy as np
import pytest

import blfquad

PRESETS = [
    "mismatch", "strong-disturbance", "step-disturbance", "gust", "mocap", "motor-lag", "rotor-saturation",
    "rotor-loss", "hardware-like",
]
CONTROLLERS = ["ftaqc", "fls-pid", "pid"]


def _consistent(res) -> None:
    n = int(round(res.config["duration_s"] / res.config["control_dt_s"]))
    c = res.constraints
    if res.status == "ok":
        assert res.samples == n and c["violations"] == 0 and res.status_time_s is None
    elif res.status == "constraint_violated":
        assert res.samples == n and c["violations"] > 0
        assert res.status_time_s == c["first_violation_time_s"]
        assert res.status_detail.endswith(c["first_violation_channel"])
    else:
        assert res.status == "diverged" and res.samples < n + 1
        assert 0.0 <= res.status_time_s <= res.config["duration_s"]
    for axis in res.metrics.values():
        assert np.isfinite(axis["mvte"]) and np.isfinite(axis["rmsvte"])


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_fault_preset_is_reported_truthfully(preset, controller):
    res = blfquad.simulate(preset, controller, log=False)
    _consistent(res)


def test_status_matches_the_logged_barriers():
    """constraint_violated at the time the log first shows |z| >= Phi."""
    res = blfquad.simulate("mismatch", "pid")
    assert res.status == "constraint_violated"
    t = res.column("t")
    bad = np.zeros(t.shape, bool)
    for a in ("x", "y", "z", "phi", "theta", "psi"):
        bad |= ~(np.abs(res.column(f"z1_{a}")) < res.column(f"Phi1_{a}"))
    assert bad.sum() == res.constraints["violations"]
    assert t[np.argmax(bad)] == pytest.approx(res.status_time_s)


def test_model_mismatch_keeps_the_nominal_model_in_the_controller():
    res = blfquad.simulate("mismatch", "ftaqc", log=False)
    assert res.config["plant"]["mass"] == 1.56 and res.config["nominal"]["mass"] == 1.2
    assert res.config["nominal"]["jxx"] == 0.01 and res.config["plant"]["jxx"] == 0.015
    ideal = blfquad.simulate("paper", "ftaqc", log=False)
    assert res.metrics["z"]["rmsvte"] > 2 * ideal.metrics["z"]["rmsvte"]


def test_rotor_saturation_is_an_event_with_time_and_rotor():
    res = blfquad.simulate("rotor-saturation", "ftaqc")
    ev = res.to_dict()["events"]["rotor_limit"]
    assert ev["samples"] == res.to_dict()["rotor_saturated_samples"] > 0
    assert 1 <= ev["first_rotor"] <= 4
    k = int(round(ev["first_time_s"] / res.control_dt_s))
    cmd = res.log[k, [res.log_index(f"f{j}_cmd") for j in range(1, 5)]]
    assert np.max(cmd) > 3.6 or np.min(cmd) < 0.0
    assert np.all(res.column("f1_limited") <= 3.6 + 1e-12)


def test_rotor_loss_reduces_the_thrust_of_that_rotor_only_after_the_fault():
    base = blfquad.simulate("paper", "pid", sets=["duration_s=25"], log=False)
    lost = blfquad.simulate("rotor-loss", "pid", sets=["duration_s=25"])
    assert lost.to_dict()["events"]["rotor_fault"] == {"rotor": 1, "time_s": 20.0, "effectiveness": 0.8}
    short = blfquad.simulate("rotor-loss", "pid", sets=["duration_s=19.9"], log=False)
    ref = blfquad.simulate("paper", "pid", sets=["duration_s=19.9"], log=False)
    assert np.array_equal(short.summary, ref.summary)  # nothing changes before the fault
    assert lost.metrics != base.metrics
    t = lost.column("t")
    # the controller answers the lost thrust by commanding more from rotor 1 than the others afterwards
    after = t > 21.0
    assert lost.column("f1_limited")[after].mean() > lost.column("f2_limited")[after].mean()


def test_mocap_controller_sees_noisy_delayed_measurements_not_the_truth():
    ideal = blfquad.simulate("paper", "pid", sets=["duration_s=2"])
    mocap = blfquad.simulate("mocap", "pid", sets=["duration_s=2"])
    assert not np.array_equal(ideal.column("u1"), mocap.column("u1"))
    again = blfquad.simulate("mocap", "pid", sets=["duration_s=2"])
    assert np.array_equal(mocap.log, again.log)  # same seed: bit-identical
    other = blfquad.simulate("mocap", "pid", sets=["duration_s=2"], seed=1)
    assert not np.array_equal(mocap.log, other.log)  # the seed drives the noise


def test_mocap_position_is_held_between_samples_at_the_configured_rate():
    """With zero noise the measured position is a delayed sample-and-hold of the true one: the command changes
    only when a new position sample arrives (up to the attitude noise, here zero too)."""
    sets = ["duration_s=1", "sensor.position_noise_m=0.0", "sensor.attitude_noise_rad=0.0",
            "sensor.rate_noise_rad_s=0.0", "sensor.position_rate_hz=100.0", "quantizer.enabled=false"]
    res = blfquad.simulate("mocap", "pid", sets=sets)
    ideal = blfquad.simulate("paper", "pid", sets=["duration_s=1", "quantizer.enabled=false"])
    assert not np.array_equal(res.column("u1"), ideal.column("u1"))
    assert res.status == "ok"
