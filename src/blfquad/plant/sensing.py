"""What the controller sees: the true state (``ideal``) or motion-capture-like sensing (``mocap``).

``mocap`` (the paper's setup: OptiTrack position, an IMU on the QDrone):

* position: sampled at ``position_rate_hz`` (whenever t reaches the next sample time, so the average rate is
  exact and each sample is aligned to a control step), delayed by ``position_latency_s`` (rounded to whole
  control steps, a ring buffer of true positions), plus white Gaussian noise of std ``position_noise_m``; held
  between samples;
* velocity: the difference of consecutive position samples over their time interval, through a first-order
  low-pass of cutoff ``velocity_cutoff_hz``;
* attitude and Euler-angle rates: the true values plus white Gaussian noise (``attitude_noise_rad``,
  ``rate_noise_rad_s``) at every control step.

The noise comes from numba's generator seeded with the run's seed at the start of the flight, so a run is
bit-reproducible (and independent of other runs flown in parallel threads).

Parameters live in the plant parameter vector (``P_SENS`` block); the sensor state follows the four rotor
forces in the plant's auxiliary state vector ``aux`` (``AUX_*``).
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout
from blfquad.vectors import N_STATE, X_PHI, X_PHI_DOT, X_VX, X_X

KIND_IDEAL = 0.0
KIND_MOCAP = 1.0

PARAMS = Layout(
    "SP_",
    0,
    [
        ("KIND", 1, "KIND_IDEAL (0) or KIND_MOCAP (1) [1]"),
        ("PERIOD", 1, "position sample period [s] (1 / sensor.position_rate_hz)"),
        ("POS_NOISE", 1, "position noise std [m] (sensor.position_noise_m)"),
        ("LATENCY", 1, "position latency [control steps] (a whole number)"),
        ("VEL_CUTOFF", 1, "velocity low-pass cutoff [Hz]"),
        ("ATT_NOISE", 1, "attitude noise std [rad]"),
        ("RATE_NOISE", 1, "Euler-rate noise std [rad/s]"),
        ("SEED", 1, "the run's seed of numba's generator [1]"),
    ],
    size="SP_SIZE",
)
(
    SP_KIND, SP_PERIOD, SP_POS_NOISE, SP_LATENCY, SP_VEL_CUTOFF, SP_ATT_NOISE, SP_RATE_NOISE, SP_SEED, SP_SIZE
) = PARAMS.offsets()
PARAMS.check(globals())

# auxiliary state: rotor forces, then the sensor state; from AUX_RING on, 3 * (latency + 1) true positions [m]
# by control step (a ring of aux_size's length)
AUX = Layout(
    "AUX_",
    0,
    [
        ("F", 4, "4 rotor forces as delivered [N]"),
        ("NEXT_T", 1, "time of the next position sample [s]"),
        ("PREV_T", 1, "time of the previous position sample [s] (-1: none yet)"),
        ("POS", 3, "the held position measurement [m]"),
        ("VEL", 3, "the filtered velocity estimate [m/s]"),
    ],
    size="AUX_RING",
)
(AUX_F, AUX_NEXT_T, AUX_PREV_T, AUX_POS, AUX_VEL, AUX_RING) = AUX.offsets()
AUX.check(globals())


def aux_size(latency_steps: int) -> int:
    """Length of the auxiliary state for a given latency."""
    return AUX_RING + 3 * (latency_steps + 1)


@hot()
def seed_sensor(sp: np.ndarray) -> None:
    """Seed numba's generator for this flight (only when the sensor draws noise)."""
    if sp[SP_KIND] == KIND_MOCAP:
        np.random.seed(int(sp[SP_SEED]))


@hot(forceinline=True)
def measure(k: int, t: float, h: float, x: np.ndarray, meas: np.ndarray, sp: np.ndarray, aux: np.ndarray) -> None:
    """The measurement at control sample k (time t, control step h) of the true state x into meas (both laid
    out as blfquad/vectors.py ``STATE``)."""
    if sp[SP_KIND] != KIND_MOCAP:
        for j in range(N_STATE):
            meas[j] = x[j]
        return
    lat = int(sp[SP_LATENCY])
    n_ring = lat + 1
    slot = k % n_ring
    for j in range(3):
        aux[AUX_RING + 3 * slot + j] = x[X_X + j]
    if k == 0:
        for j in range(3):
            aux[AUX_POS + j] = x[X_X + j]
            aux[AUX_VEL + j] = x[X_VX + j]
        aux[AUX_NEXT_T] = 0.0
        aux[AUX_PREV_T] = -1.0
    if t >= aux[AUX_NEXT_T] - 1e-12:
        old = (k - lat) % n_ring if k >= lat else 0  # before the buffer fills: the initial position
        src = AUX_RING + 3 * old
        sigma = sp[SP_POS_NOISE]
        prev_t = aux[AUX_PREV_T]
        for j in range(3):
            p_new = aux[src + j] + sigma * np.random.standard_normal()
            if prev_t >= 0.0:
                dt = t - prev_t
                v_raw = (p_new - aux[AUX_POS + j]) / dt
                a = 1.0 - np.exp(-2.0 * np.pi * sp[SP_VEL_CUTOFF] * dt)
                aux[AUX_VEL + j] += a * (v_raw - aux[AUX_VEL + j])
            aux[AUX_POS + j] = p_new
        aux[AUX_PREV_T] = t
        aux[AUX_NEXT_T] += sp[SP_PERIOD]
    for j in range(3):
        meas[X_X + j] = aux[AUX_POS + j]
        meas[X_VX + j] = aux[AUX_VEL + j]
        meas[X_PHI + j] = x[X_PHI + j] + sp[SP_ATT_NOISE] * np.random.standard_normal()
        meas[X_PHI_DOT + j] = x[X_PHI_DOT + j] + sp[SP_RATE_NOISE] * np.random.standard_normal()
