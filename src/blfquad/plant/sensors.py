"""A sensor model is one entry behind one interface, as a controller is one spec (control/spec.py).

A :class:`SensorModel` names a model and holds what the rest of the bench needs of it: which configs it serves
(``selects``), its parameters packed into the plant's sensor block (``pack``: the ``SP_*`` block of
plant/sensing.py, the common head and its own), the length of its auxiliary state (``aux_size``), and its compiled
``measure(k, t, h, x, meas, sp, aux)``, which writes the state the controller is given into ``meas`` and touches
nothing but ``meas`` and ``aux``. :data:`MODELS` registers the three of today, one entry each; simulation/build.py
packs a flight from :func:`model_for` alone; the compiled dispatch (plant/sensing.py ``measure``) has one line a
model, by its ``code``; `tests/test_sensor_contract.py` checks every registered model against the contract.

What a new model takes: its compiled measure (and layouts), its entry here, its line in the dispatch, and its keys
in ``[sensor]`` (scenarios/schema.py, with the effect rule's ``applies``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from blfquad.plant import estimation as es
from blfquad.plant import sensing as sn

if TYPE_CHECKING:
    from blfquad.scenarios.schema import Config


@dataclass(frozen=True)
class SensorModel:
    """One sensor model (module docstring)."""

    name: str
    summary: str
    code: float  # its sp[SP_KIND]
    selects: Callable[[Config], bool]
    pack: Callable[[Config], np.ndarray]  # the whole sensor block, SP_SIZE doubles
    aux_size: Callable[[Config], int]  # the auxiliary state's length, the 4 rotor forces included
    measure: Any  # the compiled measure(k, t, h, x, meas, sp, aux)
    draws_noise: bool  # whether it draws from the seeded generator


def latency_steps(cfg: Config) -> int:
    """The position latency in whole control steps (0 for the ideal sensor)."""
    if cfg.sensor.kind != "mocap":
        return 0
    return int(round(cfg.sensor.position_latency_s / cfg.control_dt_s))


def pack_mocap(cfg: Config, code: float) -> np.ndarray:
    """The common head of the sensor block (``SP_KIND`` .. ``SP_SEED``) for the model of ``code``."""
    se = cfg.sensor
    sp = np.zeros(sn.SP_SIZE)
    sp[sn.SP_KIND] = code
    sp[sn.SP_PERIOD] = 1.0 / se.position_rate_hz
    sp[sn.SP_POS_NOISE] = se.position_noise_m
    sp[sn.SP_LATENCY] = latency_steps(cfg)
    sp[sn.SP_VEL_CUTOFF] = se.velocity_cutoff_hz
    sp[sn.SP_ATT_NOISE] = se.attitude_noise_rad
    sp[sn.SP_RATE_NOISE] = se.rate_noise_rad_s
    sp[sn.SP_SEED] = cfg.seed
    return sp


def pack_ideal(cfg: Config) -> np.ndarray:
    """The ideal sensor's block: as the mocap head (its values act nowhere), the code 0."""
    return pack_mocap(cfg, sn.KIND_IDEAL)


def pack_kalman(cfg: Config) -> np.ndarray:
    """The flight stack's block: the mocap head, then the IMU's and the estimator's (:func:`estimator_params`)."""
    sp = pack_mocap(cfg, sn.KIND_KALMAN)
    sp[sn.SP_EST : sn.SP_EST + es.EP_SIZE] = estimator_params(cfg)
    return sp


def estimator_params(cfg: Config) -> np.ndarray:
    """The IMU's and the estimator's parameters (plant/estimation.py ``EP_*``) from ``[sensor]``: per-sample
    figures from the densities at the control step h (a white noise: density / sqrt(h)); the biases step at the
    mocap samples (density sqrt(period)); the filter's noise is the IMU's unless the ``kalman_*`` keys say
    otherwise; the complementary gains 2 w_c T and w_c^2 T at the mocap period T (critically damped, w_c = 2 pi
    attitude_crossover_hz)."""
    se = cfg.sensor
    h = cfg.control_dt_s
    period = 1.0 / se.position_rate_hz
    ep = np.zeros(es.EP_SIZE)
    ep[es.EP_ACC_SIGMA] = se.accel_noise_density / np.sqrt(h)
    ep[es.EP_ACC_WALK] = se.accel_bias_walk * np.sqrt(period)  # the biases walk at the mocap samples
    ep[es.EP_ACC_BIAS0] = se.accel_bias_m_s2
    ep[es.EP_GYR_SIGMA] = se.gyro_noise_density / np.sqrt(h)
    ep[es.EP_GYR_WALK] = se.gyro_bias_walk * np.sqrt(period)
    ep[es.EP_GYR_BIAS0] = se.gyro_bias_rad_s
    ep[es.EP_LPF : es.EP_LPF + 5] = es.butterworth2(se.gyro_cutoff_hz, h)
    wc = 2.0 * np.pi * se.attitude_crossover_hz
    ep[es.EP_ATT_GAIN] = min(2.0 * wc * period, 1.0)
    ep[es.EP_BIAS_GAIN] = wc * wc * period
    acc = se.accel_noise_density if se.kalman_accel_noise_density is None else se.kalman_accel_noise_density
    walk = se.accel_bias_walk if se.kalman_accel_bias_walk is None else se.kalman_accel_bias_walk
    pos = se.position_noise_m if se.kalman_position_noise_m is None else se.kalman_position_noise_m
    ep[es.EP_Q_ACC] = acc * acc / h
    ep[es.EP_Q_BIAS] = walk * walk * h
    ep[es.EP_R_POS] = max(pos * pos, 1e-12)  # a floor: the innovation's covariance stays invertible
    ep[es.EP_P0_POS] = ep[es.EP_R_POS]
    ep[es.EP_P0_VEL] = 1e-4  # (0.01 m/s)^2: the vehicle starts on its pad, its velocity known
    ep[es.EP_P0_BIAS] = max(se.accel_bias_m_s2**2, 1e-8)
    ep[es.EP_G] = cfg.nominal.gravity
    ep[es.EP_G_PLANT] = cfg.plant.gravity
    return ep


MODELS: dict[str, SensorModel] = {}


def register(model: SensorModel) -> SensorModel:
    """Add a model to :data:`MODELS` (its name and code unique)."""
    if model.name in MODELS or any(m.code == model.code for m in MODELS.values()):
        raise ValueError(f"sensor model {model.name!r} (code {model.code:g}): name or code taken")
    MODELS[model.name] = model
    return model


register(SensorModel(
    name="ideal",
    summary="the true state",
    code=sn.KIND_IDEAL,
    selects=lambda cfg: cfg.sensor.kind == "ideal",
    pack=pack_ideal,
    aux_size=lambda cfg: sn.aux_size(0),
    measure=sn.measure_ideal,
    draws_noise=False,
))  # fmt: skip
register(SensorModel(
    name="mocap",
    summary="motion capture held and differenced, attitude and rates as the truth with noise (difference)",
    code=sn.KIND_MOCAP,
    selects=lambda cfg: cfg.sensor.kind == "mocap" and cfg.sensor.estimator == "difference",
    pack=lambda cfg: pack_mocap(cfg, sn.KIND_MOCAP),
    aux_size=lambda cfg: sn.aux_size(latency_steps(cfg)),
    measure=sn.measure_difference,
    draws_noise=True,
))  # fmt: skip
register(SensorModel(
    name="mocap-kalman",
    summary="motion capture with an IMU and the flight stack's Kalman filter (kalman)",
    code=sn.KIND_KALMAN,
    selects=lambda cfg: cfg.sensor.kind == "mocap" and cfg.sensor.estimator == "kalman",
    pack=pack_kalman,
    aux_size=lambda cfg: sn.aux_size(latency_steps(cfg), kalman=True),
    measure=sn.measure_kalman,
    draws_noise=True,
))  # fmt: skip


def model_for(cfg: Config) -> SensorModel:
    """The one registered model that serves ``cfg``."""
    found = [m for m in MODELS.values() if m.selects(cfg)]
    if len(found) != 1:
        raise ValueError(f"sensor: {len(found)} models serve this config ({[m.name for m in found]}), need one")
    return found[0]
