"""Every registered sensor model (plant/sensors.py) meets the contract, as every controller meets its own
(tests/test_controller_contract.py): exactly one model serves a config; its block has the sensor block's size and
its code; its auxiliary state is the size it says; its compiled ``measure`` writes only ``meas`` and ``aux``,
gives finite values near the truth, and is what the compiled dispatch (plant/sensing.py ``measure``) runs for its
code, bit for bit; a seeded flight is bit-reproducible; and a short closed-loop flight on it is ``ok``."""

from __future__ import annotations

import numpy as np
import pytest

import blfquad
from blfquad.plant import sensing as sn
from blfquad.plant import sensors
from blfquad.plant.params import P_SENS
from blfquad.scenarios.loader import build_config
from blfquad.simulation import build

# a config each model serves (a model added to the registry needs one here: the first test says so)
CONFIGS = {
    "ideal": ("paper", []),
    "mocap": ("mocap", []),
    "mocap-kalman": ("flight-stack", []),
}


def cfg_of(name: str):
    preset, sets = CONFIGS[name]
    return build_config(preset, [*sets, "duration_s=1"])


def truth(n: int, h: float) -> np.ndarray:
    """A smooth true trajectory: a climbing circle with a gentle tilt and yaw (12 states per row)."""
    t = np.arange(n) * h
    x = np.zeros((n, 12))
    x[:, 0], x[:, 1], x[:, 2] = np.cos(t), np.sin(t), 1.0 + 0.1 * t
    x[:, 6], x[:, 7], x[:, 8] = -np.sin(t), np.cos(t), 0.1
    x[:, 3], x[:, 4], x[:, 5] = 0.05 * np.sin(2 * t), 0.05 * np.cos(2 * t), 0.2 * t
    x[:, 9], x[:, 10], x[:, 11] = 0.1 * np.cos(2 * t), -0.1 * np.sin(2 * t), 0.2
    return x


def test_every_registered_model_has_a_config_here_and_each_config_one_model():
    assert set(sensors.MODELS) == set(CONFIGS)
    for name in sensors.MODELS:
        assert sensors.model_for(cfg_of(name)).name == name
    codes = [m.code for m in sensors.MODELS.values()]
    assert len(set(codes)) == len(codes)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_a_model_packs_its_block_and_sizes_its_state(name):
    model = sensors.MODELS[name]
    cfg = cfg_of(name)
    sp = model.pack(cfg)
    assert sp.shape == (sn.SP_SIZE,) and sp[sn.SP_KIND] == model.code and np.isfinite(sp).all()
    np.testing.assert_array_equal(build.plant_vector(cfg)[P_SENS : P_SENS + sn.SP_SIZE], sp)
    aux = build.initial_aux(cfg)
    assert aux.shape == (model.aux_size(cfg),) and aux.shape[0] >= sn.AUX_RING


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_a_models_measure_writes_only_meas_and_aux_and_is_what_the_dispatch_runs(name):
    model = sensors.MODELS[name]
    cfg = cfg_of(name)
    h = cfg.control_dt_s
    xs = truth(600, h)
    runs = []
    for fn in (model.measure, sn.measure):
        sp = model.pack(cfg)
        sp_before = sp.copy()
        aux = build.initial_aux(cfg)
        meas = np.full(12, np.nan)
        sn.seed_sensor(sp)
        out = np.empty((xs.shape[0], 12))
        for k in range(xs.shape[0]):
            x = xs[k].copy()
            fn(k, k * h, h, x, meas, sp, aux)
            np.testing.assert_array_equal(x, xs[k])  # the truth is left alone
            out[k] = meas
        np.testing.assert_array_equal(sp, sp_before)  # so are the parameters
        assert np.isfinite(out).all() and np.isfinite(aux).all()
        runs.append(out)
    np.testing.assert_array_equal(runs[0], runs[1])  # the dispatch routes the code to this model, bit for bit
    err = np.abs(runs[0] - xs)
    assert err[:, 0:3].max() < 0.05 and err[:, 3:6].max() < 0.05  # near the truth: m, rad
    assert err[:, 6:9].max() < 1.0 and err[:, 9:12].max() < 0.2  # m/s, rad/s
    if not model.draws_noise:
        assert err.max() == 0.0


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_a_flight_on_each_model_is_ok_and_bit_reproducible(name):
    preset, sets = CONFIGS[name]
    a = blfquad.simulate(preset, controller="pid", sets=[*sets, "duration_s=2"])
    b = blfquad.simulate(preset, controller="pid", sets=[*sets, "duration_s=2"])
    assert a.status == "ok"
    np.testing.assert_array_equal(a.log, b.log)
    if not sensors.MODELS[name].draws_noise:
        assert max(a.estimation.values()) == 0.0
    else:
        assert 0.0 < a.estimation["x"] < 0.01


def test_a_model_name_or_code_taken_is_refused():
    m = sensors.MODELS["ideal"]
    with pytest.raises(ValueError, match="taken"):
        sensors.register(m)
