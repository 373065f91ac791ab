"""The flight stack's sensing (``sensor.estimator = "kalman"``): an IMU and the estimator that fuses it with the
delayed motion-capture samples. Compiled, seeded, bit-reproducible; docs/sensing.md says what is modelled and why.

**The IMU** (every control step, the numbers of a Bosch BMI088, docs/sensing.md):

* the accelerometer measures the specific force in the body frame, R^T (a + g e_3), with a the vehicle's mean
  acceleration over the control interval just flown (the difference of the true velocities over h: what a
  delta-velocity output gives), plus white noise (std ``EP_ACC_SIGMA``, the noise density over sqrt(h)) and a
  random-walk bias (an initial draw of std ``EP_ACC_BIAS0``, then a step of std ``EP_ACC_WALK`` at every mocap
  sample: the random walk of the density, sampled at the mocap rate; a bias moves over seconds);
* the gyro measures the body rates W(phi, theta) eta_dot (eta the Euler angles), plus white noise and a
  random-walk bias, alike.

**Attitude**: the gyro, corrected by the motion-capture orientation at its rate (a complementary filter with an
integral term, Mahony's form on Euler angles): between samples the attitude integrates W^-1 (gyro - b_g) (the
trapezoid of two consecutive gyro samples); at each
sample the error between the (delayed) mocap orientation and the estimate *of the same instant* (a ring of the
estimates) corrects the attitude by ``EP_ATT_GAIN`` and the gyro bias by ``EP_BIAS_GAIN``, and the correction is
carried into the ring so that the next sample does not count it twice. The Euler rates given to the controller
are W^-1 (gyro - b_g) through a second-order Butterworth low-pass (``EP_LPF``, the Crazyflie firmware's
80 Hz by default).

**Position, velocity and accelerometer bias**: a linear Kalman filter on (p, v, b_a) (9 states), driven by the
accelerometer rotated by the attitude estimate: p' = p + h v + h^2/2 (R (f - b_a) - g e_3), v' = v + h (R (f -
b_a) - g e_3), b_a' = b_a. The position samples arrive ``SP_LATENCY`` control steps late. **The filter runs at the
delayed fusion horizon** (as PX4's EKF2 does): it is predicted up to the instant a sample measured and updated
with it there, exactly; the estimate given to the controller is the horizon's mean re-propagated to now with the
buffered accelerometer samples (a buffer and re-propagation of the mean; the covariance is needed at the horizon
only). Between samples the re-propagated estimate advances one step per step, which is the same linear map;
after an update it is re-propagated from the horizon over the buffer. The result is the Kalman filter that a
re-run over the measurements at their true instants gives, propagated to now (tests/test_estimation.py checks it
against filterpy to 1e-9). State augmentation would carry lat x 3 extra states through every covariance step;
the horizon costs one 9-state prediction a step and a re-propagation of 9 means at 120 Hz.

All of it lives in the plant's auxiliary state after the position ring (:data:`KF`, then a ring of
``latency + 1`` slots of :data:`SLOT` doubles), allocated once a flight. Nothing allocates; only ``math``'s
scalar functions are called (docs/reproducibility.md).
"""

from __future__ import annotations

import math

import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout

NX = 9  # the filter's states: p (3), v (3), b_a (3)

KF = Layout(
    "KF_",
    0,
    [
        ("VPREV", 3, "the true velocity at the previous sample [m/s]"),
        ("ABIAS", 3, "the true accelerometer bias [m/s^2]"),
        ("GBIAS", 3, "the true gyro bias [rad/s]"),
        ("HK", 1, "the control sample of the fusion horizon [control samples]"),
        ("XH", NX, "the filter's mean at the horizon: p, v, b_a [m, m/s, m/s^2]"),
        ("PH", NX * NX, "its covariance, row-major [SI units squared]"),
        ("XO", NX, "the mean re-propagated to now [m, m/s, m/s^2]"),
        ("ATT", 3, "the attitude estimate phi, theta, psi [rad]"),
        ("GBEST", 3, "the gyro bias estimate [rad/s]"),
        ("ETA_DOT", 3, "the Euler rates of the previous sample's gyro, less the bias estimate [rad/s]"),
        ("TRIG", 6, "cos and sin of the attitude estimate's phi, theta, psi at the last sample [1]"),
        ("LPF", 6, "the rate low-pass's state, two per axis (transposed direct form II) [rad/s]"),
        ("IMU", 6, "this sample's accelerometer [m/s^2] and gyro [rad/s] readings"),
        ("SCR", NX * NX, "scratch: F P; or the gain K, S^-1 and H P [SI units]"),
    ],
    size="KF_RING",
)
(
    KF_VPREV, KF_ABIAS, KF_GBIAS, KF_HK, KF_XH, KF_PH, KF_XO, KF_ATT, KF_GBEST, KF_ETA_DOT, KF_TRIG, KF_LPF, KF_IMU,
    KF_SCR, KF_RING
) = KF.offsets()
KF.check(globals())

# one slot of the ring, by control sample: the accelerometer rotated into the world, the rotation used, the
# attitude estimate, the true attitude (what the mocap orientation of that instant measures)
SLOT = Layout(
    "SL_",
    0,
    [
        ("AW", 3, "R f, the accelerometer rotated by the attitude estimate [m/s^2]"),
        ("R", 9, "that rotation, row-major [1]"),
        ("ATT", 3, "the attitude estimate at that sample [rad]"),
        ("TRUE_ATT", 3, "the true attitude at that sample [rad]"),
    ],
    size="SL_SIZE",
)
(SL_AW, SL_R, SL_ATT, SL_TRUE_ATT, SL_SIZE) = SLOT.offsets()
SLOT.check(globals())


# the estimator's parameters: a block of the sensor's (plant/sensing.py SP_EST), packed by simulation/build.py
EST_PARAMS = Layout(
    "EP_",
    0,
    [
        ("ACC_SIGMA", 1, "accelerometer white noise per sample, density / sqrt(h) [m/s^2]"),
        ("ACC_WALK", 1, "accelerometer bias random-walk step per mocap sample, density sqrt(period) [m/s^2]"),
        ("ACC_BIAS0", 1, "std of the initial accelerometer bias, per axis [m/s^2]"),
        ("GYR_SIGMA", 1, "gyro white noise per sample [rad/s]"),
        ("GYR_WALK", 1, "gyro bias random-walk step per mocap sample [rad/s]"),
        ("GYR_BIAS0", 1, "std of the initial gyro bias, per axis [rad/s]"),
        ("LPF", 5, "the rate low-pass, b0 b1 b2 a1 a2 (butterworth2) [1]"),
        ("ATT_GAIN", 1, "the attitude correction per mocap sample, 2 w_c T (a fraction) [1]"),
        ("BIAS_GAIN", 1, "the gyro-bias correction per mocap sample, w_c^2 T [1/s]"),
        ("Q_ACC", 1, "the filter's accelerometer noise variance per sample [m^2/s^4]"),
        ("Q_BIAS", 1, "the filter's accelerometer-bias random-walk variance per step [m^2/s^4]"),
        ("R_POS", 1, "the filter's position measurement variance per axis [m^2]"),
        ("P0_POS", 1, "the initial position variance [m^2]"),
        ("P0_VEL", 1, "the initial velocity variance [m^2/s^2]"),
        ("P0_BIAS", 1, "the initial accelerometer-bias variance [m^2/s^4]"),
        ("G", 1, "gravity, as the flight stack knows it [m/s^2]"),
        ("G_PLANT", 1, "gravity, as the plant has it (what the accelerometer feels) [m/s^2]"),
    ],
    size="EP_SIZE",
)
(
    EP_ACC_SIGMA, EP_ACC_WALK, EP_ACC_BIAS0, EP_GYR_SIGMA, EP_GYR_WALK, EP_GYR_BIAS0, EP_LPF, EP_ATT_GAIN,
    EP_BIAS_GAIN, EP_Q_ACC, EP_Q_BIAS, EP_R_POS, EP_P0_POS, EP_P0_VEL, EP_P0_BIAS, EP_G, EP_G_PLANT, EP_SIZE
) = EST_PARAMS.offsets()
EST_PARAMS.check(globals())


def size(latency_steps: int) -> int:
    """Doubles the estimator needs in the auxiliary state for a latency of ``latency_steps`` control steps."""
    return KF_RING + SL_SIZE * (latency_steps + 1)


def butterworth2(cutoff_hz: float, h: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of a second-order Butterworth low-pass at ``cutoff_hz`` sampled every ``h`` s (the
    bilinear transform, prewarped); computed once, in Python."""
    k = math.tan(math.pi * cutoff_hz * h)
    norm = 1.0 / (1.0 + math.sqrt(2.0) * k + k * k)
    b0 = k * k * norm
    return b0, 2.0 * b0, b0, 2.0 * (k * k - 1.0) * norm, (1.0 - math.sqrt(2.0) * k + k * k) * norm


# ---- the filter's two steps, on flat arrays (tests/test_estimation.py runs them against filterpy) --------------
@hot(inline="always")
def trig(phi: float, theta: float, psi: float, c: np.ndarray, o: int) -> None:
    """cos phi, sin phi, cos theta, sin theta, cos psi, sin psi into c[o : o + 6] (six scalar calls, shared by
    the rotation and the rate conversions of a sample)."""
    c[o] = math.cos(phi)
    c[o + 1] = math.sin(phi)
    c[o + 2] = math.cos(theta)
    c[o + 3] = math.sin(theta)
    c[o + 4] = math.cos(psi)
    c[o + 5] = math.sin(psi)


@hot(inline="always")
def rotation_of(c: np.ndarray, co: int, r: np.ndarray, o: int) -> None:
    """The body-to-world rotation R = Rz(psi) Ry(theta) Rx(phi) (plant/attitude.py ``rotation_zyx``; eq. 1's thrust
    direction is its third column), row-major into r[o : o + 9], from the attitude's :func:`trig` c[co:]."""
    cf, sf, ct, st, cp, sp = c[co], c[co + 1], c[co + 2], c[co + 3], c[co + 4], c[co + 5]
    r[o + 0] = cp * ct
    r[o + 1] = cp * st * sf - sp * cf
    r[o + 2] = cp * st * cf + sp * sf
    r[o + 3] = sp * ct
    r[o + 4] = sp * st * sf + cp * cf
    r[o + 5] = sp * st * cf - cp * sf
    r[o + 6] = -st
    r[o + 7] = ct * sf
    r[o + 8] = ct * cf


@hot(inline="always")
def body_rates_of(c: np.ndarray, co: int, eta_dot: np.ndarray, eo: int, w: np.ndarray, wo: int) -> None:
    """Body rates w = W(phi, theta) eta_dot into w[wo:], the attitude's :func:`trig` c[co:]."""
    cf, sf, ct, st = c[co], c[co + 1], c[co + 2], c[co + 3]
    pd, td, yd = eta_dot[eo], eta_dot[eo + 1], eta_dot[eo + 2]
    w[wo] = pd - st * yd
    w[wo + 1] = cf * td + sf * ct * yd
    w[wo + 2] = -sf * td + cf * ct * yd


@hot(inline="always")
def euler_rates_of(c: np.ndarray, co: int, p: float, q: float, r: float, out: np.ndarray, oo: int) -> None:
    """Euler-angle rates W^-1(phi, theta) (p, q, r) into out[oo : oo + 3], the attitude's :func:`trig` c[co:]."""
    cf, sf, ct, st = c[co], c[co + 1], c[co + 2], c[co + 3]
    u = q * sf + r * cf
    out[oo] = p + u * st / ct
    out[oo + 1] = q * cf - r * sf
    out[oo + 2] = u / ct


@hot(inline="always")
def propagate_mean(x: np.ndarray, o: int, ring: np.ndarray, s: int, h: float, g: float) -> None:
    """The mean x[o : o + 9] one step on with ring slot ``s`` (offset into ``ring``): the accelerometer R f and
    the rotation R of that sample, gravity g."""
    b0, b1, b2 = x[o + 6], x[o + 7], x[o + 8]
    r = s + SL_R
    a0 = ring[s + SL_AW] - (ring[r] * b0 + ring[r + 1] * b1 + ring[r + 2] * b2)
    a1 = ring[s + SL_AW + 1] - (ring[r + 3] * b0 + ring[r + 4] * b1 + ring[r + 5] * b2)
    a2 = ring[s + SL_AW + 2] - g - (ring[r + 6] * b0 + ring[r + 7] * b1 + ring[r + 8] * b2)
    hh = 0.5 * h * h
    v0, v1, v2 = x[o + 3], x[o + 4], x[o + 5]
    x[o] += h * v0 + hh * a0
    x[o + 1] += h * v1 + hh * a1
    x[o + 2] += h * v2 + hh * a2
    x[o + 3] = v0 + h * a0
    x[o + 4] = v1 + h * a1
    x[o + 5] = v2 + h * a2


@hot(inline="always")
def predict(
    x: np.ndarray, xo: int, p: np.ndarray, po: int, ring: np.ndarray, s: int, q: tuple, scr: np.ndarray, so: int
) -> None:
    """One prediction of the filter (mean x[xo:], covariance p[po:], row-major 9 x 9) with ring slot ``s``:
    x' = F x + B u, P' = F P F^T + Q, F = [[I, hI, -h^2/2 R], [0, I, -hR], [0, 0, I]]; ``q = (h, g, q_acc,
    q_bias)``: the step, gravity, the accelerometer's noise variance per sample and the bias's random-walk
    variance per step (Q: q_acc [h^4/4, h^3/2; h^3/2, h^2] per axis, q_bias on the bias). ``scr[so:]`` 81
    doubles of scratch."""
    h, g, q_acc, q_bias = q
    propagate_mean(x, xo, ring, s, h, g)
    c2 = -0.5 * h * h
    # R into locals: the arrays may be one (the auxiliary state), so nothing read twice is left to memory
    o = s + SL_R
    r00, r01, r02 = ring[o], ring[o + 1], ring[o + 2]
    r10, r11, r12 = ring[o + 3], ring[o + 4], ring[o + 5]
    r20, r21, r22 = ring[o + 6], ring[o + 7], ring[o + 8]
    # M = F P, rows 0..5 into scr (rows 6..8 are P's): M_p = P_p + h P_v + c2 R P_b, M_v = P_v - h R P_b
    for c in range(NX):
        b0, b1, b2 = p[po + 6 * NX + c], p[po + 7 * NX + c], p[po + 8 * NX + c]
        rb0 = r00 * b0 + r01 * b1 + r02 * b2
        rb1 = r10 * b0 + r11 * b1 + r12 * b2
        rb2 = r20 * b0 + r21 * b1 + r22 * b2
        v0, v1, v2 = p[po + 3 * NX + c], p[po + 4 * NX + c], p[po + 5 * NX + c]
        scr[so + c] = p[po + c] + h * v0 + c2 * rb0
        scr[so + NX + c] = p[po + NX + c] + h * v1 + c2 * rb1
        scr[so + 2 * NX + c] = p[po + 2 * NX + c] + h * v2 + c2 * rb2
        scr[so + 3 * NX + c] = v0 - h * rb0
        scr[so + 4 * NX + c] = v1 - h * rb1
        scr[so + 5 * NX + c] = v2 - h * rb2
    # P' = M F^T + Q, row by row (a row of M read whole before its row of P' is written)
    for r_ in range(NX):
        mo = so + r_ * NX if r_ < 6 else po + r_ * NX
        src = scr if r_ < 6 else p
        m0, m1, m2 = src[mo], src[mo + 1], src[mo + 2]
        m3, m4, m5 = src[mo + 3], src[mo + 4], src[mo + 5]
        m6, m7, m8 = src[mo + 6], src[mo + 7], src[mo + 8]
        mb0 = m6 * r00 + m7 * r01 + m8 * r02
        mb1 = m6 * r10 + m7 * r11 + m8 * r12
        mb2 = m6 * r20 + m7 * r21 + m8 * r22
        d = po + r_ * NX
        p[d] = m0 + h * m3 + c2 * mb0
        p[d + 1] = m1 + h * m4 + c2 * mb1
        p[d + 2] = m2 + h * m5 + c2 * mb2
        p[d + 3] = m3 - h * mb0
        p[d + 4] = m4 - h * mb1
        p[d + 5] = m5 - h * mb2
        p[d + 6] = m6
        p[d + 7] = m7
        p[d + 8] = m8
    for j in range(3):
        p[po + j * NX + j] += 0.25 * h * h * h * h * q_acc
        p[po + j * NX + 3 + j] += 0.5 * h * h * h * q_acc
        p[po + (3 + j) * NX + j] += 0.5 * h * h * h * q_acc
        p[po + (3 + j) * NX + 3 + j] += h * h * q_acc
        p[po + (6 + j) * NX + 6 + j] += q_bias


@hot(inline="always")
def update(
    x: np.ndarray, xo: int, p: np.ndarray, po: int, z: np.ndarray, zo: int, r_pos: float, scr: np.ndarray, so: int
) -> None:
    """The update of the filter with a position measurement z[zo : zo + 3] of variance ``r_pos`` per axis (H =
    [I 0 0]): S = P_pp + r I, K = P H^T S^-1, x += K (z - p), P -= K S K^T (= K H P). ``scr[so:]`` 63 doubles
    (K, 27, S^-1, 9, H P, 27)."""
    ko = so
    io = so + NX * 3
    a, b, c = p[po + 0] + r_pos, p[po + 1], p[po + 2]
    d, e, f = p[po + NX], p[po + NX + 1] + r_pos, p[po + NX + 2]
    gg, hh, ii = p[po + 2 * NX], p[po + 2 * NX + 1], p[po + 2 * NX + 2] + r_pos
    c00 = e * ii - f * hh
    c01 = c * hh - b * ii
    c02 = b * f - c * e
    det = a * c00 + d * c01 + gg * c02
    inv = 1.0 / det
    scr[io + 0] = c00 * inv
    scr[io + 1] = c01 * inv
    scr[io + 2] = c02 * inv
    scr[io + 3] = (f * gg - d * ii) * inv
    scr[io + 4] = (a * ii - c * gg) * inv
    scr[io + 5] = (c * d - a * f) * inv
    scr[io + 6] = (d * hh - e * gg) * inv
    scr[io + 7] = (b * gg - a * hh) * inv
    scr[io + 8] = (a * e - b * d) * inv
    for r_ in range(NX):
        for j in range(3):
            k = 0.0
            for m in range(3):
                k += p[po + r_ * NX + m] * scr[io + 3 * m + j]
            scr[ko + 3 * r_ + j] = k
    y0 = z[zo + 0] - x[xo + 0]
    y1 = z[zo + 1] - x[xo + 1]
    y2 = z[zo + 2] - x[xo + 2]
    for r_ in range(NX):
        x[xo + r_] += scr[ko + 3 * r_] * y0 + scr[ko + 3 * r_ + 1] * y1 + scr[ko + 3 * r_ + 2] * y2
    # P -= K (H P), H P (the first three rows of P) copied first
    ho = io + 9
    for m in range(3):
        for c in range(NX):
            scr[ho + m * NX + c] = p[po + m * NX + c]
    for r_ in range(NX):
        for c in range(NX):
            p[po + r_ * NX + c] -= (
                scr[ko + 3 * r_] * scr[ho + c]
                + scr[ko + 3 * r_ + 1] * scr[ho + NX + c]
                + scr[ko + 3 * r_ + 2] * scr[ho + 2 * NX + c]
            )


@hot(inline="always")
def lowpass(ep: np.ndarray, eo: int, z: np.ndarray, zo: int, u: float) -> float:
    """One sample of the rate low-pass (ep[eo:] its b0 b1 b2 a1 a2, z[zo : zo + 2] its state) on input u."""
    y = ep[eo] * u + z[zo]
    z[zo] = ep[eo + 1] * u - ep[eo + 3] * y + z[zo + 1]
    z[zo + 1] = ep[eo + 2] * u - ep[eo + 4] * y
    return y
