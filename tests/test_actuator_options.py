"""Actuators unlike the controllers' model (plant options, docs/actuation.md): a slower spin-down, the lag on the
rotor speed with thrust k Omega^2 instead of on the thrust, and a transport delay of the commands; native-plant
options under the effect rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blfquad
from blfquad.errors import ConfigError
from blfquad.plant.dynamics import N_STATE
from blfquad.plant.native import NativePlant, advance_plant
from blfquad.plant.params import P_K, P_LAG_SPEED, P_MOTOR_TAU, P_MOTOR_TAU_DOWN, Vehicle
from blfquad.scenarios.disturbance import pack_terms
from blfquad.simulation import build
from blfquad.simulation.runner import resolve


def _rotor_after(f0: float, cmd: float, tau: float, tau_down: float = 0.0, speed: bool = False, t: float = 0.01):
    pp = Vehicle().pack()
    pp[P_MOTOR_TAU], pp[P_MOTOR_TAU_DOWN], pp[P_LAG_SPEED] = tau, tau_down, 1.0 if speed else 0.0
    x = np.zeros(N_STATE)
    x[2] = 10.0
    f, f_cmd = np.full(4, f0), np.full(4, cmd)
    dt = 1e-4
    advance_plant(0.0, x, f, f_cmd, pp, pack_terms([]), (int(round(t / dt)), dt), (np.empty((5, N_STATE)), np.empty(4)))
    return f[0], pp[P_K]


def test_the_thrust_lag_is_first_order_and_the_spin_down_has_its_own_time_constant():
    up, _ = _rotor_after(2.0, 4.0, tau=0.0125)
    assert up == pytest.approx(4.0 - 2.0 * math.exp(-0.01 / 0.0125), rel=1e-9)
    down, _ = _rotor_after(4.0, 2.0, tau=0.0125, tau_down=0.025)
    assert down == pytest.approx(2.0 + 2.0 * math.exp(-0.01 / 0.025), rel=1e-9)
    same, _ = _rotor_after(4.0, 2.0, tau=0.0125)  # 0: the same both ways
    assert same == pytest.approx(2.0 + 2.0 * math.exp(-0.01 / 0.0125), rel=1e-9)


def test_the_lag_on_the_rotor_speed_is_first_order_in_omega():
    f, k = _rotor_after(2.0, 4.0, tau=0.0125, speed=True)
    w0, w1 = math.sqrt(2.0 / k), math.sqrt(4.0 / k)
    w = w1 + (w0 - w1) * math.exp(-0.01 / 0.0125)
    assert f == pytest.approx(k * w * w, rel=1e-9)
    assert f != pytest.approx(_rotor_after(2.0, 4.0, tau=0.0125)[0], rel=1e-6)  # not the thrust lag


def test_the_options_fly_and_change_the_flight():
    base = ["duration_s=2", "plant.motor_tau_s=0.0125"]
    a = blfquad.simulate("paper", "se3", sets=base, log=False)
    b = blfquad.simulate("paper", "se3", sets=[*base, "plant.motor_tau_down_s=0.025"], log=False)
    c = blfquad.simulate("paper", "se3", sets=[*base, 'plant.motor_lag_on="speed"'], log=False)
    assert a.status == b.status == c.status == "ok"
    assert a.metrics["z"]["rmsvte"] != b.metrics["z"]["rmsvte"] != c.metrics["z"]["rmsvte"]


@pytest.mark.parametrize(
    "sets",
    [
        ["plant.motor_tau_down_s=0.025"],  # no lag to shape
        ['plant.motor_lag_on="speed"'],
        ['plant.backend="rotorpy"', "plant.motor_tau_s=0.02", "plant.motor_tau_down_s=0.03"],  # RotorPy's own motors
    ],
)
def test_an_option_without_effect_is_refused(sets):
    with pytest.raises(ConfigError, match="motor_"):
        blfquad.simulate("paper", "se3", sets=["duration_s=0.1", *sets], log=False)


@pytest.mark.parametrize("delay_ms", [1, 3, 7])
def test_the_transport_delay_hands_the_rotors_the_command_sent_d_periods_before(delay_ms):
    """Ideal rotors (no lag): after each control interval the rotor forces are the command of d intervals
    before, and hover (the ring's initial content) for the first d."""
    cfg, _ = resolve("paper", None, sets=["plant.motor_tau_s=0", f"plant.command_delay_s={delay_ms / 1000}"])
    pp, aux0 = build.plant_vector(cfg), build.initial_aux(cfg)
    plant = NativePlant(pp, pack_terms([]), 1, cfg.control_dt_s)
    x0 = np.zeros(N_STATE)
    x0[2] = 10.0
    plant.reset(x0, aux0)
    hover = aux0[0]
    rng = np.random.default_rng(3)
    sent = [rng.uniform(0.5, 5.0, 4) for _ in range(20)]
    for k, f_cmd in enumerate(sent):
        plant.advance(k, k * cfg.control_dt_s, f_cmd.copy())
        expected = sent[k - delay_ms] if k >= delay_ms else np.full(4, hover)
        assert np.array_equal(plant.aux[:4], expected), k


def test_the_transport_delay_flies_and_costs_tracking():
    base = ["duration_s=3"]
    a = blfquad.simulate("hardware-like", "se3", sets=base, log=False)
    b = blfquad.simulate("hardware-like", "se3", sets=[*base, "plant.command_delay_s=0.02"], log=False)
    assert a.status == b.status == "ok"
    assert b.metrics["z"]["rmsvte"] > a.metrics["z"]["rmsvte"]


@pytest.mark.parametrize(
    ("sets", "match"),
    [
        (["plant.command_delay_s=0.0015"], "whole multiple of control_dt_s"),
        (["plant.command_delay_s=0.5"], "command_delay_s"),
        (["plant.command_delay_s=-0.01"], "command_delay_s"),
        (['plant.backend="rotorpy"', "plant.command_delay_s=0.01"], "command_delay_s"),
    ],
)
def test_a_bad_transport_delay_is_refused_naming_the_key(sets, match):
    with pytest.raises(ConfigError, match=match):
        blfquad.simulate("paper", "se3", sets=["duration_s=0.1", *sets], log=False)
