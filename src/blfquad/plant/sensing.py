"""What the controller sees: the true state (``ideal``) or motion-capture-like sensing (``mocap``).

``mocap`` with ``sensor.estimator = "difference"`` (the default; the paper's setup as this bench had it):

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

``mocap`` with ``sensor.estimator = "kalman"``: the same motion-capture samples (position and orientation,
delayed), an IMU at every control step and the flight stack's estimator fusing them (plant/estimation.py).

Parameters live in the plant parameter vector (``P_SENS`` block); the sensor state follows the four rotor
forces in the plant's auxiliary state vector ``aux`` (``AUX_*``).
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout
from blfquad.plant import estimation as es
from blfquad.vectors import N_STATE, X_PHI, X_PHI_DOT, X_VX, X_X

# the sensor model's code in SP_KIND (plant/sensors.py registers each model with its code)
KIND_IDEAL = 0.0
KIND_MOCAP = 1.0  # mocap, sensor.estimator = "difference"
KIND_KALMAN = 2.0  # mocap, sensor.estimator = "kalman"

PARAMS = Layout(
    "SP_",
    0,
    [
        ("KIND", 1, "the sensor model: KIND_IDEAL (0), KIND_MOCAP (1: difference) or KIND_KALMAN (2) [1]"),
        ("PERIOD", 1, "position sample period [s] (1 / sensor.position_rate_hz)"),
        ("POS_NOISE", 1, "position noise std [m] (sensor.position_noise_m)"),
        ("LATENCY", 1, "position latency [control steps] (a whole number)"),
        ("VEL_CUTOFF", 1, "velocity low-pass cutoff [Hz]"),
        ("ATT_NOISE", 1, "attitude noise std [rad]"),
        ("RATE_NOISE", 1, "Euler-rate noise std [rad/s]"),
        ("SEED", 1, "the run's seed of numba's generator [1]"),
        ("EST", es.EP_SIZE, "the IMU's and the estimator's parameters (plant/estimation.py EP_*) [EP_* units]"),
    ],
    size="SP_SIZE",
)
(
    SP_KIND, SP_PERIOD, SP_POS_NOISE, SP_LATENCY, SP_VEL_CUTOFF, SP_ATT_NOISE, SP_RATE_NOISE, SP_SEED, SP_EST,
    SP_SIZE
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


def aux_size(latency_steps: int, kalman: bool = False) -> int:
    """Length of the auxiliary state for a given latency (and the estimator's state after the ring, with
    ``kalman``)."""
    return AUX_RING + 3 * (latency_steps + 1) + (es.size(latency_steps) if kalman else 0)


@hot()
def seed_sensor(sp: np.ndarray) -> None:
    """Seed numba's generator for this flight (only when the sensor draws noise: every model but the ideal)."""
    if sp[SP_KIND] != KIND_IDEAL:
        np.random.seed(int(sp[SP_SEED]))


@hot(forceinline=True)
def measure(k: int, t: float, h: float, x: np.ndarray, meas: np.ndarray, sp: np.ndarray, aux: np.ndarray) -> None:
    """The measurement at control sample k (time t, control step h) of the true state x into meas (both laid
    out as blfquad/vectors.py ``STATE``), by the sensor model of ``sp[SP_KIND]`` (plant/sensors.py): one line a
    model, each with this signature."""
    code = sp[SP_KIND]
    if code == KIND_MOCAP:
        measure_difference(k, t, h, x, meas, sp, aux)
    elif code == KIND_KALMAN:
        measure_kalman(k, t, h, x, meas, sp, aux)
    else:
        measure_ideal(k, t, h, x, meas, sp, aux)


@hot(forceinline=True)
def measure_ideal(k: int, t: float, h: float, x: np.ndarray, meas: np.ndarray, sp: np.ndarray, aux: np.ndarray) -> None:
    """``ideal``: the true state."""
    for j in range(N_STATE):
        meas[j] = x[j]


@hot(forceinline=True)
def measure_difference(
    k: int, t: float, h: float, x: np.ndarray, meas: np.ndarray, sp: np.ndarray, aux: np.ndarray
) -> None:
    """``mocap`` with ``sensor.estimator = "difference"`` (the module docstring): the held, delayed, noisy
    position; its filtered difference; attitude and rates as the truth with white noise."""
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


@hot(forceinline=True)
def start_kalman(x: np.ndarray, sp: np.ndarray, aux: np.ndarray, kf: int) -> None:
    """The estimator at the first sample: the vehicle on its pad, its state known (the filter's mean and attitude
    the true ones, its covariance the initial variances), the IMU's biases drawn."""
    o = SP_EST
    aux[AUX_NEXT_T] = 0.0
    aux[AUX_PREV_T] = -1.0
    for j in range(3):
        aux[AUX_POS + j] = x[X_X + j]
        aux[AUX_VEL + j] = x[X_VX + j]
        aux[kf + es.KF_VPREV + j] = x[X_VX + j]
        aux[kf + es.KF_ABIAS + j] = sp[o + es.EP_ACC_BIAS0] * np.random.standard_normal()
    for j in range(3):
        aux[kf + es.KF_GBIAS + j] = sp[o + es.EP_GYR_BIAS0] * np.random.standard_normal()
    aux[kf + es.KF_HK] = 0.0
    for j in range(es.NX * es.NX):
        aux[kf + es.KF_PH + j] = 0.0
    for j in range(3):
        aux[kf + es.KF_XH + j] = x[X_X + j]
        aux[kf + es.KF_XH + 3 + j] = x[X_VX + j]
        aux[kf + es.KF_XH + 6 + j] = 0.0
        aux[kf + es.KF_PH + j * (es.NX + 1)] = sp[o + es.EP_P0_POS]
        aux[kf + es.KF_PH + (3 + j) * (es.NX + 1)] = sp[o + es.EP_P0_VEL]
        aux[kf + es.KF_PH + (6 + j) * (es.NX + 1)] = sp[o + es.EP_P0_BIAS]
        aux[kf + es.KF_ATT + j] = x[X_PHI + j]
        aux[kf + es.KF_GBEST + j] = 0.0
    for j in range(es.NX):
        aux[kf + es.KF_XO + j] = aux[kf + es.KF_XH + j]
    es.trig(x[X_PHI], x[X_PHI + 1], x[X_PHI + 2], aux, kf + es.KF_TRIG)
    es.body_rates_of(aux, kf + es.KF_TRIG, x, X_PHI_DOT, aux, kf + es.KF_IMU + 3)
    for j in range(3):  # the rate low-pass at rest on the initial rates
        w = aux[kf + es.KF_IMU + 3 + j]
        aux[kf + es.KF_LPF + 2 * j] = w * (1.0 - sp[o + es.EP_LPF])
        aux[kf + es.KF_LPF + 2 * j + 1] = w * (sp[o + es.EP_LPF + 2] - sp[o + es.EP_LPF + 4])


@hot(forceinline=True)
def read_imu(k: int, h: float, x: np.ndarray, sp: np.ndarray, aux: np.ndarray, kf: int) -> None:
    """The IMU's sample k into aux[kf + KF_IMU:]: the accelerometer (the specific force over the interval just
    flown, in the body frame) and the gyro (the body rates), each with its bias and white noise."""
    o = SP_EST
    g = sp[o + es.EP_G_PLANT]
    scr = kf + es.KF_SCR
    es.trig(x[X_PHI], x[X_PHI + 1], x[X_PHI + 2], aux, scr)
    es.rotation_of(aux, scr, aux, scr + 6)
    inv_h = 1.0 / h
    r = scr + 6
    if k > 0:
        a0 = (x[X_VX] - aux[kf + es.KF_VPREV]) * inv_h
        a1 = (x[X_VX + 1] - aux[kf + es.KF_VPREV + 1]) * inv_h
        a2 = (x[X_VX + 2] - aux[kf + es.KF_VPREV + 2]) * inv_h + g  # a + g e3 [m/s^2], the world frame
    else:
        a0, a1, a2 = 0.0, 0.0, g
    for j in range(3):
        aux[kf + es.KF_VPREV + j] = x[X_VX + j]
    for j in range(3):  # R^T (a + g e3), then the bias and the noise
        f = aux[r + j] * a0 + aux[r + 3 + j] * a1 + aux[r + 6 + j] * a2
        aux[kf + es.KF_IMU + j] = f + aux[kf + es.KF_ABIAS + j] + sp[o + es.EP_ACC_SIGMA] * np.random.standard_normal()
    es.body_rates_of(aux, scr, x, X_PHI_DOT, aux, scr + 15)
    for j in range(3):
        aux[kf + es.KF_IMU + 3 + j] = (
            aux[scr + 15 + j] + aux[kf + es.KF_GBIAS + j] + sp[o + es.EP_GYR_SIGMA] * np.random.standard_normal()
        )


@hot(forceinline=True)
def walk_biases(sp: np.ndarray, aux: np.ndarray, kf: int) -> None:
    """One step of the IMU's bias random walks (at each mocap sample: a step of std density sqrt(period))."""
    o = SP_EST
    for j in range(3):
        aux[kf + es.KF_ABIAS + j] += sp[o + es.EP_ACC_WALK] * np.random.standard_normal()
    for j in range(3):
        aux[kf + es.KF_GBIAS + j] += sp[o + es.EP_GYR_WALK] * np.random.standard_normal()


@hot(forceinline=True)
def measure_kalman(
    k: int, t: float, h: float, x: np.ndarray, meas: np.ndarray, sp: np.ndarray, aux: np.ndarray
) -> None:
    """``mocap`` with the flight stack's estimator (plant/estimation.py): the IMU's sample, the attitude from
    the gyro corrected by the (delayed) mocap orientation, the filter at the fusion horizon updated with the
    (delayed) mocap position, its mean re-propagated to now; the estimate into meas."""
    o = SP_EST
    lat = int(sp[SP_LATENCY])
    n_ring = lat + 1
    slot = k % n_ring
    kf = AUX_RING + 3 * n_ring
    ring = kf + es.KF_RING
    cur = ring + es.SL_SIZE * slot
    for j in range(3):
        aux[AUX_RING + 3 * slot + j] = x[X_X + j]
    if k == 0:
        start_kalman(x, sp, aux, kf)
    read_imu(k, h, x, sp, aux, kf)
    # attitude: integrate the gyro less its bias estimate (the Euler rates at the last sample's attitude; the
    # trapezoid of two samples), then its sines and cosines for this sample's rotation and rates
    att = kf + es.KF_ATT
    imu = kf + es.KF_IMU
    scr = kf + es.KF_SCR
    tr = kf + es.KF_TRIG
    p = aux[imu + 3] - aux[kf + es.KF_GBEST]
    q = aux[imu + 4] - aux[kf + es.KF_GBEST + 1]
    r = aux[imu + 5] - aux[kf + es.KF_GBEST + 2]
    es.euler_rates_of(aux, tr, p, q, r, aux, scr)
    for j in range(3):
        if k > 0:
            aux[att + j] += 0.5 * h * (aux[kf + es.KF_ETA_DOT + j] + aux[scr + j])
        aux[kf + es.KF_ETA_DOT + j] = aux[scr + j]
    es.trig(aux[att], aux[att + 1], aux[att + 2], aux, tr)
    pf = es.lowpass(sp, o + es.EP_LPF, aux, kf + es.KF_LPF, p)
    qf = es.lowpass(sp, o + es.EP_LPF, aux, kf + es.KF_LPF + 2, q)
    rf = es.lowpass(sp, o + es.EP_LPF, aux, kf + es.KF_LPF + 4, r)
    es.euler_rates_of(aux, tr, pf, qf, rf, meas, X_PHI_DOT)
    # this sample's slot: the attitude estimate, the truth, the rotation, the accelerometer in the world frame
    for j in range(3):
        aux[cur + es.SL_ATT + j] = aux[att + j]
        aux[cur + es.SL_TRUE_ATT + j] = x[X_PHI + j]
    es.rotation_of(aux, tr, aux, cur + es.SL_R)
    f0, f1, f2 = aux[imu], aux[imu + 1], aux[imu + 2]
    for j in range(3):
        rr = cur + es.SL_R + 3 * j
        aux[cur + es.SL_AW + j] = aux[rr] * f0 + aux[rr + 1] * f1 + aux[rr + 2] * f2
    # the filter at the fusion horizon: predicted up to the instant the newest mocap sample measures
    hk = int(aux[kf + es.KF_HK])
    target = k - lat if k >= lat else 0
    q_tuple = (h, sp[o + es.EP_G], sp[o + es.EP_Q_ACC], sp[o + es.EP_Q_BIAS])
    while hk < target:
        hk += 1
        es.predict(aux, kf + es.KF_XH, aux, kf + es.KF_PH, aux, ring + es.SL_SIZE * (hk % n_ring), q_tuple, aux, scr)
    aux[kf + es.KF_HK] = hk
    fused = False
    if t >= aux[AUX_NEXT_T] - 1e-12:
        old = (k - lat) % n_ring if k >= lat else 0  # before the buffer fills: the initial position
        src = AUX_RING + 3 * old
        sigma = sp[SP_POS_NOISE]
        for j in range(3):
            aux[AUX_POS + j] = aux[src + j] + sigma * np.random.standard_normal()
        es.update(aux, kf + es.KF_XH, aux, kf + es.KF_PH, aux, AUX_POS, sp[o + es.EP_R_POS], aux, scr)
        fused = True
        # the mocap orientation of the same instant corrects the attitude and the gyro bias
        sl = ring + es.SL_SIZE * old
        for j in range(3):
            e = aux[sl + es.SL_TRUE_ATT + j] + sp[SP_ATT_NOISE] * np.random.standard_normal() - aux[sl + es.SL_ATT + j]
            aux[scr + j] = e
        es.body_rates_of(aux, tr, aux, scr, aux, scr + 3)
        for j in range(3):
            d = sp[o + es.EP_ATT_GAIN] * aux[scr + j]
            aux[att + j] += d
            for s in range(n_ring):
                aux[ring + es.SL_SIZE * s + es.SL_ATT + j] += d
            aux[kf + es.KF_GBEST + j] -= sp[o + es.EP_BIAS_GAIN] * aux[scr + 3 + j]
        walk_biases(sp, aux, kf)
        aux[AUX_PREV_T] = t
        aux[AUX_NEXT_T] += sp[SP_PERIOD]
    xo = kf + es.KF_XO
    if fused:
        for j in range(es.NX):
            aux[xo + j] = aux[kf + es.KF_XH + j]
        for i in range(hk + 1, k + 1):
            es.propagate_mean(aux, xo, aux, ring + es.SL_SIZE * (i % n_ring), h, sp[o + es.EP_G])
    elif k > 0:
        es.propagate_mean(aux, xo, aux, cur, h, sp[o + es.EP_G])
    for j in range(3):
        meas[X_X + j] = aux[xo + j]
        meas[X_VX + j] = aux[xo + 3 + j]
        meas[X_PHI + j] = aux[att + j]
