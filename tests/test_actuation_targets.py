"""The actuation issue's targets that a test can hold (docs/actuation.md; the figures: docs/actuation-targets.md,
scripts/actuation_targets.py). A target the redesign misses today is marked ``xfail(strict=True)`` with the figure
that misses it: the test still states the target, and it fails loudly the day the target is met (then drop the
mark)."""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import pytest

import blfquad

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
from actuation_targets import BEFORE  # noqa: E402  (the design before: today's ftaqc-lag with its changes undone)


@functools.cache
def fly(scenario: str, controller: str, sets: tuple[str, ...] = (), log: bool = False):
    return blfquad.simulate(scenario, controller, sets=list(sets), log=log)


def test_on_paper_u1_varies_within_one_and_a_half_times_ftaqcs():
    lag, ft = fly("paper", "ftaqc-lag").actuation, fly("paper", "ftaqc").actuation
    assert lag["u1_std"] <= 1.5 * ft["u1_std"]


@pytest.mark.xfail(strict=True, reason="missed: 7.0 N/s against se3's 3.3 (2.1x), docs/actuation-targets.md")
def test_on_paper_the_rotor_commands_vary_within_twice_se3s():
    lag, se3 = fly("paper", "ftaqc-lag").actuation, fly("paper", "se3").actuation
    assert lag["rotor_tv_rate_n_per_s"] <= 2.0 * se3["rotor_tv_rate_n_per_s"]


def test_on_paper_ftaqc_lag_sends_no_more_than_ftaqc():
    assert fly("paper", "ftaqc-lag").transmissions <= fly("paper", "ftaqc").transmissions


def test_on_hardware_like_no_rotor_saturates_and_none_is_asked_for_less_than_0_n():
    a = fly("hardware-like", "ftaqc-lag").actuation
    assert a["saturated_samples"] == 0 and a["commands_outside_limits"] == 0
    before = fly("hardware-like", "ftaqc-lag", tuple(BEFORE)).actuation  # the design before: it did saturate
    assert before["saturated_samples"] > 100 and before["commands_outside_limits"] > 100


@pytest.mark.xfail(strict=True, reason="missed: U1 std 0.85 against se3's 0.29 (2.9x), docs/actuation-targets.md")
def test_on_hardware_like_u1_varies_within_twice_se3s():
    lag, se3 = fly("hardware-like", "ftaqc-lag").actuation, fly("hardware-like", "se3").actuation
    assert lag["u1_std"] <= 2.0 * se3["u1_std"]


@pytest.mark.xfail(strict=True, reason="missed: 135,000 against ftaqc's 120,000, docs/actuation-targets.md")
def test_on_hardware_like_ftaqc_lag_sends_no_more_than_ftaqc():
    assert fly("hardware-like", "ftaqc-lag").transmissions <= fly("hardware-like", "ftaqc").transmissions


LIGHT = ("duration_s=20", "plant.mass=1.0", "sensor.position_latency_s=0.02")


def test_a_light_vehicle_with_sensing_latency_flies_where_the_design_before_diverged():
    """1.0 kg against the model's 1.2, 20 ms of motion-capture latency: the pattern of every divergence of the
    design before (docs/actuation.md)."""
    assert fly("mocap", "ftaqc-lag", LIGHT).status == "ok"
    assert fly("mocap", "ftaqc-lag", (*LIGHT, *BEFORE)).status == "diverged"


# the grids' extremes where se3 stays airborne (20-s flights in docs/actuation-targets.md; shorter here: every
# divergence measured there, before and during the redesign, came within 12 s): ftaqc-lag must not diverge (where
# it cannot keep a barrier, the flight is constraint_violated and stays airborne); a case it misses gets a reason
EXTREMES = {
    "lag 120 ms": ("paper", ("plant.motor_tau_s=0.12",), None),
    "lag 150 ms": ("paper", ("plant.motor_tau_s=0.15",), None),
    "disturbance x20": ("paper", ("disturbance.scale=20",), None),
    "latency 40 ms": ("mocap", ("sensor.position_latency_s=0.04",), None),
    "latency 60 ms": ("mocap", ("sensor.position_latency_s=0.06",), None),
    "latency 80 ms": ("mocap", ("sensor.position_latency_s=0.08",), None),
    "period 5 s": ("paper", ("reference.period_s=5",), None),
    # the lag x latency grid's corner (docs/actuation-targets.md, noise seed 0 diverges at 10.3 s)
    "lag 90 ms, latency 40 ms": ("mocap", ("plant.motor_tau_s=0.09", "sensor.position_latency_s=0.04", "seed=0"),
                                 "missed: diverges at 10.3 s (2 of 3 noise seeds), se3 ok in all 3"),  # fmt: skip
}


@pytest.mark.parametrize(
    "case",
    [pytest.param(k, marks=pytest.mark.xfail(strict=True, reason=v[2])) if v[2] else k for k, v in EXTREMES.items()],
)
def test_ftaqc_lag_does_not_diverge_where_se3_stays_airborne(case):
    scenario, sets, _ = EXTREMES[case]
    sets = (*sets, "duration_s=12")
    assert fly(scenario, "se3", sets).status != "diverged"
    assert fly(scenario, "ftaqc-lag", sets).status != "diverged"


def test_the_presets_actuator_filter_is_the_rule_s():
    """docs/actuation.md: w_f = min(2.7 / tau_n, 0.3 / h), 60 rad/s at the presets' 45 ms and 1 ms."""
    from blfquad.control.ftaqc_lag import actuator_filter_bandwidth
    from blfquad.simulation.runner import resolve

    cfg, gains = resolve("paper", "ftaqc-lag", None)
    rule = actuator_filter_bandwidth(cfg.nominal.motor_tau_s, cfg.control_dt_s)
    assert gains.actuator_filter_wn == pytest.approx(rule)
    assert gains.actuator_filter_wn == pytest.approx(60.0)


def test_the_raw_margin_holds_while_the_rotor_limits_act():
    """A 1.8-kg vehicle on the preset: the allocation holds rotor commands at f_max (the limit acts: without the
    allocation the plant clips 114 samples), and the raw errors stay inside the barrier all the same."""
    import numpy as np

    from blfquad.simulation.runner import simulate

    sets = ["plant.mass=1.8", "duration_s=20"]
    r = simulate("paper", "ftaqc-lag", sets=sets)
    f = r.to_pandas()[["f1_cmd", "f2_cmd", "f3_cmd", "f4_cmd"]].to_numpy()
    at_limit = np.isclose(f, 6.0, rtol=0.0, atol=1e-9).any(axis=1).sum()
    assert at_limit > 50 and f.max() <= 6.0 and f.min() >= 0.0
    assert r.actuation["saturated_samples"] == 0
    assert r.constraints["violations_raw"] == 0 and r.constraints["min_margin_raw"] > 0.1
    clipped = simulate("paper", "ftaqc-lag", sets=[*sets, "controller.ftaqc-lag.rotor_allocation=false"], log=False)
    assert clipped.actuation["saturated_samples"] > 50
