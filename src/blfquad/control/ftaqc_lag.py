"""``ftaqc-lag``: the proposed scheme with the actuator and the sensing delay inside the design.

The paper's scheme (control/ftaqc.py) assumes that the rotors deliver the quantized input at once and that the
state is measured without delay. Real rotors are a first-order lag of 12-72 ms and motion capture is late by
10-30 ms; docs/actuator-lag.md shows why eq. 37's high effective gain then breaks the barrier, and derives each
addition below. Everything of ``ftaqc`` is kept and reused (its channel law, boundaries, RBF, filters,
compensation, quantizer and eqs. 49-51); ``ftaqc-lag`` adds:

1. **A third backstepping step on the actuator** (thrust U_1 and the attitude inputs u_4..u_6). The output v of
   eq. 37 (or of eq. 51 for the thrust) passes through a command filter of the eq. 19 form, (xi_3, xi_3-dot). An
   internal first-order model of the delivered input, ``tau_n a' = Q(u) - a`` with the assumed lag ``tau_n``
   (``nominal.motor_tau_s``), gives the error ``z_3 = a - xi_3``, and the lead law

       u = a + tau_n (xi_3-dot - k_3 z_3)

   makes ``z_3' = -k_3 z_3 + (Q(u) - u) / tau_n`` for the model. The model is driven by what is transmitted (after
   the quantizer and the thrust clamp) and, optionally, clipped to the nominal rotor limits, so that it stays the
   delivered input.
2. **Compensation in the eq. 25 pattern** for the new filter: ``q_2' = -k_2 q_2 + (xi_3 - v)`` on the attitude
   channels, so that the filter's lag does not enter z_2 (the constraint monitor checks the raw e_2 as well).
3. **A predictor for the known sensing delay** D (``nominal.sensing_delay_s``) on the position channels: the
   measured position and velocity are carried forward over D with the accelerations the vehicle was commanded
   (the delivered-thrust model along the measured body axis, minus gravity) during the last D seconds.
4. **delta_i sized from the loop gain**: ``delta_i = min(Delta_i^2 / ((1 - kappa) omega_i Phi_{i,2}^2),
   delta_max)`` makes eq. 37's slope at eta = 0 a rate loop of bandwidth omega_i (``rate_bandwidth``), where
   eq. 37 with a constant delta_i has Delta^2 / ((1 - kappa) delta Phi^2), thousands of 1/s in a transient and
   almost nothing when |Delta| is small (the persistent yaw error). The Lyapunov residual is delta_max.
5. **Phi_{i,2} sized for the lag**: per-channel factors ``phi2_scale`` on Phi_{i,2} (docs/actuator-lag.md gives
   the rule and its figures).
6. **A start-up governor** (``governor_accel`` = a_g > 0): the position channels track x_d(t) + o(t), where the
   quintic o(t) starts at the vehicle's offset from the reference (position, velocity, acceleration) and is zero
   with its first two derivatives from T_g on (T_g sized so that o'' stays within a_g), so the errors start at
   zero and the velocity barrier is feasible
   from rest behind a moving reference. Eq. 8 adjusts Phi_{i,1} on |z_{i,1}| + |o_i|, so that the boundary
   stays above the error from the true reference, which the constraint monitor checks.

The actuation redesign (docs/actuation.md: what a vehicle would accept; each item measured, and switched off
alone, there):

7. **A sampled-data floor on delta_i** (``kh_max`` > 0): eq. 37's largest slope K in z_2, held over the control
   step h, gives the sampled pole 1 - K h; delta_i is floored so that K h <= kh_max (:func:`sampled_floor`).
   Measured: it halves the rotors' total variation on `paper` but costs z accuracy (off in the presets).
8. **Rotor allocation within the limits** (``rotor_allocation``): U_1..U_4 are made feasible for the nominal
   rotors before they are sent, roll and pitch first, the thrust shifted into the room they leave, yaw last
   (control/allocation.py, PX4's mixer's priorities), and
   what was not delivered enters q_2 as item 2's difference does. No rotor is asked for less than f_min or
   more than f_max. On in the presets.
9. **A certainty-equivalent eq. 37** (``certainty`` per channel, with a bias estimate ``bias_gain``):
   u = -(Delta + b) + kappa u_37; eq. 37 itself dominates Delta, a relay of amplitude |Delta| / (1 - kappa)
   that carries gravity. Measured: it removes the relay but loses eq. 37's robustness to a lighter vehicle
   (off in the presets).
10. **A floor on the barrier denominators** (``barrier_floor``): (Phi^2 - z^2) / Phi^2 >= floor inside the
    laws, so that past a breach the gains grow at most 1 / floor times and the flight goes on violated instead
    of overflowing (ftaqc keeps its 1e-9). On in the presets (0.05).

11. **The tilt against the model's vertical acceleration** (``tilt_on_model``): u_1, u_2 are scaled by
    r = min(1, u_3 / (g + z_d'')) (optionally low-passed, ``mass_ratio_s``) before eqs. 49-50. On a vehicle
    lighter than the model the z loop settles at u_3 = (g + z_d'') m / m_n, and eq. 49's tilt arctan(u_1 / u_3)
    then delivers m_n / m times the horizontal acceleration the x, y channels asked for: their loop gain grows
    with the mass mismatch, which is where every Monte Carlo divergence was. With r the tilt is arctan(u_1 /
    (g + z_d'')) there, and the cap r <= 1 keeps it never steeper than eq. 49's (a climb's u_3 > g + z_d''
    leaves eq. 49 as it is). On in the presets (docs/actuation.md).
12. **Farrell's command filter on the actuator** (``actuator_limits``): the actuator filter of item 1 limited in
    magnitude (the nominal rotors' range) and in rate (the range in tau_n), xi'' = 2 zeta w (S_R(w / (2 zeta)
    (S_M(v) - xi)) - xi'), with xi - v compensated in q_2 as item 2 does (command-filtered backstepping,
    Farrell, Polycarpou, Sharma and Dong, IEEE TAC 2009). Measured in docs/actuation.md (off in the presets).

The presets also lower the actuator filter (150 -> 60 rad/s: the lead's high-frequency gain tau_n w_f from 6.75
to 2.7) and the x, y rate loops (10 -> 5 rad/s), docs/actuation.md.

With ``tau_n = 0`` item 1 is the identity (u = v), with D = 0 item 3 is, and with a_g = 0 item 6 is; with all
of them off, ``eps = 0`` and unit scales, ``ftaqc-lag`` is ``ftaqc`` exactly (a test checks it).
"""

from __future__ import annotations

import math

import numpy as np

from blfquad.compiled import hot
from blfquad.control import ftaqc as ft
from blfquad.control.allocation import allocate
from blfquad.control.command_filter import (
    FP_DAMPING,
    FP_SIZE,
    FP_WN,
    FS_SIZE,
    filter_advance_at,
    filter_output_at,
    filter_params,
)
from blfquad.control.common import (
    H_BSCALE2,
    H_DT,
    H_G,
    H_U1MAX,
    H_U1MIN,
    H_U3MIN,
    H_VEH,
    OUT_F,
    OUT_U,
    OUT_Z2,
    attitude_stage,
    init_common_state,
    position_stage,
)
from blfquad.control.ftaqc_lag_gains import FtaqcLagGains
from blfquad.control.limited_filter import limited_filter_step, rate_decay, rotor_input_limits
from blfquad.control.spec import ControllerSpec, Start
from blfquad.errors import ConfigError
from blfquad.layout import Layout
from blfquad.plant.mixing import inputs_of_forces
from blfquad.plant.params import P_B, P_FMAX, P_FMIN, P_JXX, P_JYY, P_JZZ, P_K, P_L, P_M, P_SIZE
from blfquad.vectors import (
    REF_AX,
    REF_AZ,
    REF_PSI,
    REF_PSI_DOT,
    REF_VX,
    REF_VY,
    REF_VZ,
    REF_X,
    REF_Y,
    REF_Z,
    X_PHI,
    X_PHI_DOT,
    X_PSI,
    X_PSI_DOT,
    X_THETA,
    X_THETA_DOT,
    X_VX,
    X_X,
)

MAX_DELAY_STEPS = 200  # predictor ring length (control steps)
GOV_KP = 5.7735026894  # peak |o''| T^2 / |o0| of the governor's position part (10 / sqrt(3))
GOV_KV = 3.9402339530  # peak |o''| T / |o0'| of its velocity part

# ---- parameters after ftaqc's --------------------------------------------------------------------------------------
PARAMS = Layout(
    "A_",
    ft.CP_SIZE,
    [
        ("TAUN", 1, "assumed rotor lag tau_n [s] (0: no actuator step)"),
        ("EA", 1, "exp(-h / tau_n): exact update of the actuator model over a step [1]"),
        ("K3", 1, "k_3 [1/s]"),
        ("Q2C", 1, "1: compensate the actuator filter in q_2 (eq. 25 pattern) [1]"),
        ("SATM", 1, "1: clip the actuator model to the nominal rotor limits [1]"),
        ("ND", 1, "predictor horizon in control steps (0: none) [control steps]"),
        ("AG", 1, "start-up governor's acceleration budget a_g [m/s^2] (0: no governor)"),
        ("TMIN", 1, "its shortest duration [s]"),
        ("TMAX", 1, "its longest duration [s] (Phi_{i,1} shrinks meanwhile; eq. 8 decides on |z_1| + |o|)"),
        ("FP", 4 * FP_SIZE, "4 actuator command filters (U_1, u_4, u_5, u_6), FP_SIZE each [FP_* units]"),
        ("WRATE", 6, "6 x rate-loop bandwidth omega_i of item 4's delta_i rule [rad/s] (0: eq. 37's delta_i)"),
        ("DMAX", 6, "6 caps of that delta_i (the residual of eq. 41) [1]"),
        ("KHMAX", 1, "item 7: the largest slope K of eq. 37 times the control step, K h [1] (0: no floor)"),
        ("ALLOC", 1, "item 8: 1 to allocate U_1..U_4 within the nominal rotor limits (roll, pitch first) [flag]"),
        ("LAW", 6, "item 9, per channel: 0 eq. 37 as printed, 1 u = -Delta - b_i + kappa u_37 [flag]"),
        ("BGAIN", 6, "item 9: the bias estimate's gain gamma_b in b_i' = gamma_b eta_i [1/s]"),
        ("BMAX", 6, "item 9: its bound |b_i| <= b_max (projection) [channel units: m/s^2, rad/s^2]"),
        ("MRATIO_ON", 1, "item 11: 1 to tilt against the model's vertical acceleration (0: eqs. 49-50 on u_3) [flag]"),
        ("MRATIO_A", 1, "item 11: the ratio's low-pass update factor 1 - exp(-h / T_m), 1 for T_m = 0 [1]"),
        ("FLIM", 1, "item 12: 1 for the magnitude- and rate-limited actuator filter (Farrell et al. 2009) [flag]"),
        ("FLO", 4, "item 12: lower magnitude limits of U_1, u_4, u_5, u_6 [m/s^2, then rad/s^2]"),
        ("FHI", 4, "item 12: the upper limits [m/s^2, then rad/s^2]"),
        ("FRATE", 4, "item 12: the rate limits [m/s^3, then rad/s^3]"),
        ("FDEC", 1, "item 12: exp(-2 zeta w_f h), the exact update of the limited filter's rate state [1]"),
    ],
    size="A_SIZE",
)
(
    A_TAUN, A_EA, A_K3, A_Q2C, A_SATM, A_ND, A_AG, A_TMIN, A_TMAX, A_FP, A_WRATE, A_DMAX, A_KHMAX, A_ALLOC, A_LAW,
    A_BGAIN, A_BMAX, A_MRATIO_ON, A_MRATIO_A, A_FLIM, A_FLO, A_FHI, A_FRATE, A_FDEC, A_SIZE
) = PARAMS.offsets()
PARAMS.check(globals())

# ---- state after ftaqc's -------------------------------------------------------------------------------------------
STATE = Layout(
    "B_",
    ft.CS_SIZE,
    [
        ("A", 4, "4 actuator models a (U_1, U_2, U_3, U_4 as delivered) [m/s^2, then rad/s^2]"),
        ("FS", 4 * FS_SIZE, "4 actuator filter states [FS_* units]"),
        ("INIT", 1, "0 until the first sample [1]"),
        ("RING", 3 * MAX_DELAY_STEPS, "MAX_DELAY_STEPS x 3 commanded accelerations [m/s^2]"),
        ("HEAD", 1, "next ring slot [1]"),
        ("PM_POS", 3, "scratch: the predicted position [m]"),
        ("PM_VEL", 3, "scratch: the predicted velocity [m/s]"),
        ("GOV", 18, "3 x 6 coefficients of the governor's offset polynomial o_j(s), s = t / T_g [m]"),
        ("TG", 1, "the governor's duration T_g, sized at the first sample [s]"),
        ("BIAS", 6, "item 9: the bias estimates b_i [channel units]"),
        ("RHAT", 1, "item 11: the estimate of the true-to-nominal mass ratio m / m_n [1]"),
    ],
    size="BS_SIZE",
)
(B_A, B_FS, B_INIT, B_RING, B_HEAD, B_PM_POS, B_PM_VEL, B_GOV, B_TG, B_BIAS, B_RHAT, BS_SIZE) = STATE.offsets()
STATE.check(globals())


def pack_ftaqc_lag(header: np.ndarray, g, cfg) -> np.ndarray:
    """Parameter vector of ``ftaqc-lag``: ftaqc's, then the actuator step and the predictor."""
    from blfquad.scenarios.schema import assumed_delay, assumed_lag

    h = header[H_DT]
    scaled = header.copy()
    scaled[H_BSCALE2 : H_BSCALE2 + 6] *= np.asarray(g.phi2_scale)
    cp = np.zeros(A_SIZE)
    cp[: ft.CP_SIZE] = ft.pack_ftaqc(scaled, g, cfg)
    tau_n = assumed_lag(cfg)
    cp[A_TAUN] = tau_n
    cp[A_EA] = math.exp(-h / tau_n) if tau_n > 0.0 else 0.0  # the C library's exp (docs/reproducibility.md)
    cp[A_K3] = g.k3
    cp[A_Q2C] = 1.0 if g.actuator_compensation else 0.0
    cp[A_SATM] = 1.0 if g.actuator_saturation_model else 0.0
    cp[A_ND] = delay_steps(assumed_delay(cfg), h) if g.predictor else 0
    cp[A_AG] = g.governor_accel
    cp[A_TMIN] = g.governor_min_s
    cp[A_TMAX] = max(g.governor_max_s, g.governor_min_s)
    cp[A_KHMAX] = g.kh_max
    cp[A_ALLOC] = 1.0 if g.rotor_allocation else 0.0
    cp[A_LAW : A_LAW + 6] = [1.0 if on else 0.0 for on in g.certainty]
    cp[A_BGAIN : A_BGAIN + 6] = g.bias_gain
    cp[A_BMAX : A_BMAX + 6] = g.bias_max
    cp[ft.F_BEPS] = g.barrier_floor
    cp[A_MRATIO_ON] = 1.0 if g.tilt_on_model else 0.0
    if g.actuator_limits and tau_n > 0.0:  # item 12 (control/limited_filter.py)
        lo, hi, rate = rotor_input_limits(cp[H_VEH : H_VEH + P_SIZE], cp[H_G], tau_n)
        cp[A_FLIM] = 1.0
        cp[A_FLO : A_FLO + 4], cp[A_FHI : A_FHI + 4], cp[A_FRATE : A_FRATE + 4] = lo, hi, rate
        cp[A_FDEC] = rate_decay(g.actuator_filter_wn, g.actuator_filter_damping, h)
    cp[A_MRATIO_A] = 1.0 - math.exp(-h / g.mass_ratio_s) if g.mass_ratio_s > 0.0 else 1.0
    if g.kh_max >= 1.0:
        raise ConfigError(f"controller.ftaqc-lag.kh_max: must be in [0, 1) (the sampled pole 1 - K h), got {g.kh_max}")
    for k in range(4):
        cp[A_FP + k * FP_SIZE : A_FP + (k + 1) * FP_SIZE] = filter_params(
            g.actuator_filter_wn, g.actuator_filter_damping, h
        )
    cp[A_WRATE : A_WRATE + 6] = g.rate_bandwidth
    cp[A_DMAX : A_DMAX + 6] = g.delta_max
    return cp


LEAD_NOISE_GAIN = 2.7  # the actuator lead's high-frequency gain tau_n w_f the presets allow (docs/actuation.md)
FILTER_KH = 0.3  # and the filter's w_f h at most


def actuator_filter_bandwidth(
    tau_n: float, h: float, noise_gain: float = LEAD_NOISE_GAIN, kh: float = FILTER_KH
) -> float:
    """The actuator step's filter bandwidth w_f [rad/s] for an assumed lag tau_n [s] at the control step h [s].

    The lead u = a + tau_n (xi_3-dot - k_3 z_3) passes v through its filter (xi_3, xi_3-dot): above 1 / tau_n
    it multiplies what v carries at frequency w by about tau_n min(w, w_f), the quantizer's steps and the
    sensor noise included, so its high-frequency gain is tau_n w_f. The rule keeps that gain at ``noise_gain``
    and the sampled filter well inside its step (w_f h <= ``kh``): w_f = min(noise_gain / tau_n, kh / h). With
    the presets' tau_n = 45 ms and h = 1 ms: 60 rad/s (it was 150: a gain of 6.75, the 50-Hz chatter)."""
    if tau_n <= 0.0:
        return kh / h
    return min(noise_gain / tau_n, kh / h)


def delay_steps(delay_s: float, h: float) -> int:
    """The predictor horizon in whole control steps; ConfigError past the ring."""
    n = int(round(delay_s / h))
    if n > MAX_DELAY_STEPS:
        raise ConfigError(
            f"nominal.sensing_delay_s: at most {MAX_DELAY_STEPS} control steps ({MAX_DELAY_STEPS * h:g} s), "
            f"got {delay_s}"
        )
    return n


def init_ftaqc_lag(cp: np.ndarray) -> np.ndarray:
    """Fresh state: ftaqc's, then the actuator models (set at the first sample) and an empty predictor ring."""
    return init_common_state(cp, BS_SIZE)


@hot(inline="always")
def sized_delta(big_delta: float, w: float, phi2: float, kappa: float, delta_max: float) -> float:
    """Item 4: delta_i = min(Delta^2 / ((1 - kappa) w Phi_2^2), delta_max): eq. 37's slope at eta = 0 is then
    du/dz_2 = w, a rate loop of bandwidth w [rad/s] whatever |Delta| (docs/actuator-lag.md); floored at 1e-12."""
    d = big_delta * big_delta / ((1.0 - kappa) * w * phi2 * phi2)
    return max(min(d, delta_max), 1e-12)


@hot(inline="always")
def sampled_floor(big_delta: float, z2: float, phi2: float, kappa: float, h: float, kh_max: float) -> float:
    """Item 7: the smallest delta_i for which eq. 37 is a stable sampled-data loop at the control step h.

    Eq. 37's slope in z_2 is largest at eta = 0, where du/dz_2 = -Delta^2 / ((1 - kappa) delta) * deta/dz_2, and
    eta = z_2 / (Phi_2^2 - z_2^2) has deta/dz_2 = (Phi_2^2 + z_2^2) / (Phi_2^2 - z_2^2)^2. Held over a step, z_2
    then moves by -K h z_2 with K that slope: the sampled pole is 1 - K h, a relay (negative pole, period two
    samples) once K h > 1 and unstable once K h > 2. Flooring delta_i at
    Delta^2 h (Phi_2^2 + z_2^2) / ((1 - kappa) kh_max (Phi_2^2 - z_2^2)^2) keeps K h <= kh_max < 1 whatever
    |Delta| and however near the barrier z_2 is. The price is in eq. 41's residual: eta u <= -|eta Delta| + delta_i
    (docs/actuation.md)."""
    d2 = max(phi2 * phi2 - z2 * z2, ft.BARRIER_EPS * phi2 * phi2)  # the smallest floor: the largest slope
    slope = (phi2 * phi2 + z2 * z2) / (d2 * d2)
    return big_delta * big_delta * h * slope / ((1.0 - kappa) * kh_max)


@hot(inline="always")
def certainty_control(big_delta: float, u37: float, kappa: float) -> float:
    """Item 9: u = -Delta + kappa u_37, with u_37 eq. 37's value.

    Eq. 37 dominates Delta: for |eta Delta| >> delta it gives u = -sgn(eta) |Delta| / (1 - kappa), so u jumps by
    2 |Delta| / (1 - kappa) when z_2 changes sign; Delta carries the feed-forward (gravity on z, xi-dot), and the
    thrust swings by twice gravity across a sign change of the velocity error: a relay. Cancelling Delta and
    dominating only what the quantizer adds keeps the inequality eq. 41 needs: with Q(u) = u + e_q, |e_q| <= kappa
    |u| + u_min (the sector bound), eta (Q(u) + Delta) <= kappa delta / (1 - kappa) + u_min |eta| (derivation in
    docs/actuation.md), a smaller residual than eq. 37's delta, and eq. 37's slope in z_2 is multiplied by kappa
    (0.053 for Table 2's rho = 0.9)."""
    return -big_delta + kappa * u37


@hot(forceinline=True)
def lag_channel(
    i: int, t: float, track: tuple[float, float, float, float, float], cp: np.ndarray, cs: np.ndarray,
    out: np.ndarray, z1_margin: float,
) -> float:
    """ftaqc's channel (control/ftaqc.py :func:`~blfquad.control.ftaqc.channel_law`, ``z1_margin`` the offset of
    the start-up governor, item 6) with eq. 37's delta_i sized by item 4 where ``rate_bandwidth`` is set;
    returns v_i, the output of eq. 37 before the actuator step."""
    eta, big_delta, phi2, alpha, xi, q1, q2 = ft.channel_law(i, t, track, cp, cs, out, z1_margin)
    delta_i = cp[ft.F_DELTA + i]
    w = cp[A_WRATE + i]
    if w > 0.0:
        delta_i = sized_delta(big_delta, w, phi2, cp[ft.F_KAPPA], cp[A_DMAX + i])
    if cp[A_KHMAX] > 0.0:
        delta_i = max(delta_i, sampled_floor(big_delta, out[OUT_Z2 + i], phi2, cp[ft.F_KAPPA], cp[H_DT], cp[A_KHMAX]))
    kappa = cp[ft.F_KAPPA]
    u = ft.smoothed_control(eta, delta_i, big_delta, kappa)
    if cp[A_LAW + i] != 0.0:
        b = cs[B_BIAS + i]
        u = certainty_control(big_delta + b, u, kappa)
        b += cp[H_DT] * cp[A_BGAIN + i] * eta
        cs[B_BIAS + i] = min(max(b, -cp[A_BMAX + i]), cp[A_BMAX + i])
    ft.channel_update(i, alpha, xi, q1, q2, cp, cs)
    return u


@hot(forceinline=True)
def predict(meas: np.ndarray, cp: np.ndarray, cs: np.ndarray) -> None:
    """Item 3: position and velocity carried over the assumed delay with the commanded accelerations of the
    last n_D samples (oldest first, trapezoidal in position), into cs[B_PM_POS:] and cs[B_PM_VEL:]."""
    for j in range(3):
        cs[B_PM_POS + j] = meas[X_X + j]
        cs[B_PM_VEL + j] = meas[X_VX + j]
    n = int(cp[A_ND])
    if n == 0:
        return
    head = int(cs[B_HEAD])
    h = cp[H_DT]
    for m in range(n, 0, -1):  # sample k - m, m = n (oldest) .. 1
        o = B_RING + 3 * ((head - m) % MAX_DELAY_STEPS)
        for j in range(3):
            a = cs[o + j]
            cs[B_PM_POS + j] += h * (cs[B_PM_VEL + j] + 0.5 * h * a)
            cs[B_PM_VEL + j] += h * a


@hot(forceinline=True)
def push_acceleration(bx: float, by: float, bz: float, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """Store this sample's commanded acceleration for the predictor: the delivered-thrust model along the
    measured body z axis (bx, by, bz; eq. 1's translational rows), minus gravity."""
    if cp[A_ND] == 0.0:
        return
    u1 = cs[B_A] if cp[A_TAUN] != 0.0 else out[OUT_U]
    head = int(cs[B_HEAD])
    o = B_RING + 3 * head
    cs[o] = u1 * bx
    cs[o + 1] = u1 * by
    cs[o + 2] = u1 * bz - cp[H_G]
    cs[B_HEAD] = (head + 1) % MAX_DELAY_STEPS


@hot(forceinline=True)
def actuator_lead(k: int, v: float, cp: np.ndarray, cs: np.ndarray) -> tuple[float, float]:
    """Item 1 on input k (0: U_1, 1..3: u_4..u_6): (u, xi_3 - v). Advances the actuator filter."""
    if cp[A_TAUN] == 0.0:
        return v, 0.0
    o_fs = B_FS + k * FS_SIZE
    xi3, xi3_dot = filter_output_at(v, cs, o_fs)
    z3 = cs[B_A + k] - xi3
    u = cs[B_A + k] + cp[A_TAUN] * (xi3_dot - cp[A_K3] * z3)
    if cp[A_FLIM] != 0.0:
        limited_filter_advance(k, v, cp, cs, o_fs)
    else:
        filter_advance_at(v, cp, A_FP + k * FP_SIZE, cs, o_fs)
    return u, xi3 - v


@hot(inline="always")
def limited_filter_advance(k: int, v: float, cp: np.ndarray, cs: np.ndarray, o_fs: int) -> None:
    """Item 12 on input k: one step of Farrell et al.'s limited filter (control/limited_filter.py)."""
    o = A_FP + k * FP_SIZE
    limits = (cp[A_FLO + k], cp[A_FHI + k], cp[A_FRATE + k])
    limited_filter_step(v, limits, (cp[o + FP_WN], cp[o + FP_DAMPING], cp[A_FDEC], cp[H_DT]), cs, o_fs)


@hot(forceinline=True)
def update_actuator_model(cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """Advance the models a of the delivered inputs one step towards what was transmitted (out[OUT_U:], after the
    quantizer and the thrust clamp), optionally clipped rotor by rotor to the nominal limits (eq. 2's inverse,
    then eq. 2 itself, plant/mixing.py ``inputs_of_forces``, with the nominal vehicle; exact ZOH of the
    first-order model). The inverse stays written here: it divides J_zz U_4 by b/k where the plant's
    ``inputs_to_forces`` multiplies by k and divides by b, which rounds differently, and sharing it would change
    ftaqc-lag's flights (not bit-identical)."""
    if cp[A_TAUN] == 0.0:
        return
    u1, u2, u3, u4 = out[OUT_U], out[OUT_U + 1], out[OUT_U + 2], out[OUT_U + 3]
    if cp[A_SATM] != 0.0:
        v = H_VEH
        m, arm, jx, jy, jz = cp[v + P_M], cp[v + P_L], cp[v + P_JXX], cp[v + P_JYY], cp[v + P_JZZ]
        ratio = cp[v + P_B] / cp[v + P_K]
        s, a, b, c = m * u1, jx * u2 / arm, jy * u3 / arm, jz * u4 / ratio
        fmin, fmax = cp[v + P_FMIN], cp[v + P_FMAX]
        f1 = min(max(0.25 * (s + a + b + c), fmin), fmax)
        f2 = min(max(0.25 * (s + a - b - c), fmin), fmax)
        f3 = min(max(0.25 * (s - a - b + c), fmin), fmax)
        f4 = min(max(0.25 * (s - a + b - c), fmin), fmax)
        u1, u2, u3, u4 = inputs_of_forces(f1, f2, f3, f4, cp, v)
    ea = cp[A_EA]
    cs[B_A] = u1 + (cs[B_A] - u1) * ea
    cs[B_A + 1] = u2 + (cs[B_A + 1] - u2) * ea
    cs[B_A + 2] = u3 + (cs[B_A + 2] - u3) * ea
    cs[B_A + 3] = u4 + (cs[B_A + 3] - u4) * ea


@hot(forceinline=True)
def allocate_sent(bx: float, by: float, bz: float, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """Item 8: the sent U_1..U_4 (out[OUT_U:]) made feasible for the nominal rotors (control/allocation.py: the
    roll and pitch first, the thrust shifted, yaw last), the rotor commands out[OUT_F:] with them; what was not
    delivered, U' - U, enters q_2 as the actuator filter's difference does (item 2), the thrust's along the
    measured body z axis."""
    u1, u2, u3, u4 = out[OUT_U], out[OUT_U + 1], out[OUT_U + 2], out[OUT_U + 3]
    n1, n2, n3, n4 = allocate(u1, u2, u3, u4, cp, H_VEH, out, OUT_F)
    out[OUT_U], out[OUT_U + 1], out[OUT_U + 2], out[OUT_U + 3] = n1, n2, n3, n4
    d1 = n1 - u1
    compensate_q2(0, d1 * bx, cp, cs)
    compensate_q2(1, d1 * by, cp, cs)
    compensate_q2(2, d1 * bz, cp, cs)
    compensate_q2(3, n2 - u2, cp, cs)
    compensate_q2(4, n3 - u3, cp, cs)
    compensate_q2(5, n4 - u4, cp, cs)


@hot(forceinline=True)
def compensate_q2(i: int, dq: float, cp: np.ndarray, cs: np.ndarray) -> None:
    """Item 2: add the input (xi_3 - v) to q_{i,2}' = -k_2 q_2 + (xi_3 - v); ftaqc's channel_update has already applied
    the decay exp(-k_2 h), so the exact ZOH update adds (1 - exp(-k_2 h)) / k_2 times the input."""
    if cp[A_Q2C] != 0.0 and cp[ft.F_COMP] != 0.0:
        cs[ft.G_Q2 + i] += (1.0 - cp[ft.F_EK2 + i]) / cp[ft.F_K2 + i] * dq


@hot(forceinline=True)
def governor_init(cs: np.ndarray, ref: np.ndarray, cp: np.ndarray) -> None:
    """Item 6 at the first sample: the offsets of the vehicle from the reference, o(0) = p - p_d,
    o'(0) = v - v_d, o''(0) = -a_d (the vehicle starts unaccelerated), as the quintic
    o(s) = (1 - s)^3 [o0 (1 + 3 s + 6 s^2) + o0' T (s + 3 s^2) + o0'' T^2 s^2 / 2], expanded in powers of s.
    T_g is the shortest duration in [``governor_min_s``, ``governor_max_s``] whose position and velocity parts
    keep the offset's acceleration within a_g on every axis: their peaks are 5.774 |o0| / T^2 and
    3.940 |o0'| / T."""
    ag = cp[A_AG]
    tg = cp[A_TMIN]
    for j in range(3):
        dp, dv = cs[B_PM_POS + j] - ref[REF_X + j], cs[B_PM_VEL + j] - ref[REF_VX + j]
        tg = max(tg, GOV_KV * abs(dv) / ag, np.sqrt(GOV_KP * abs(dp) / ag))
    tg = min(tg, cp[A_TMAX])
    cs[B_TG] = tg
    for j in range(3):
        a0 = cs[B_PM_POS + j] - ref[REF_X + j]
        dv = cs[B_PM_VEL + j] - ref[REF_VX + j]
        a1 = 3.0 * a0 + dv * tg
        a2 = 6.0 * a0 + 3.0 * dv * tg - 0.5 * ref[REF_AX + j] * tg * tg
        # (1 - s)^3 (a0 + a1 s + a2 s^2), (1 - s)^3 = 1 - 3 s + 3 s^2 - s^3
        o = B_GOV + 6 * j
        cs[o] = a0
        cs[o + 1] = a1 - 3.0 * a0
        cs[o + 2] = a2 - 3.0 * a1 + 3.0 * a0
        cs[o + 3] = -3.0 * a2 + 3.0 * a1 - a0
        cs[o + 4] = 3.0 * a2 - a1
        cs[o + 5] = -a2


@hot(forceinline=True)
def governor_offset(j: int, t: float, cp: np.ndarray, cs: np.ndarray) -> tuple[float, float]:
    """(o_j(t), o_j'(t)) of the start-up governor; zero from T_g on."""
    tg = cs[B_TG]
    if t >= tg:
        return 0.0, 0.0
    s = t / tg
    o = B_GOV + 6 * j
    val = cs[o + 5]
    der = 5.0 * cs[o + 5]
    for k in range(4, -1, -1):
        val = val * s + cs[o + k]
        if k >= 1:
            der = der * s + k * cs[o + k]
    return val, der / tg


@hot(forceinline=True)
def body_z(meas: np.ndarray) -> tuple[float, float, float]:
    """The body z axis in the world frame from the measured ZYX angles (eq. 1's translational rows)."""
    phi, theta, psi = meas[X_PHI], meas[X_THETA], meas[X_PSI]
    cf, sf, ct, st, cps, sps = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    return cf * st * cps + sf * sps, cf * st * sps - sf * cps, cf * ct


@hot()
def ftaqc_lag_step(
    t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray
) -> None:
    """One control sample of ``ftaqc-lag`` (items 1-6 of the module docstring around ftaqc's channel law)."""
    if cs[B_INIT] == 0.0:  # the thrust model starts at hover, as the plant does
        cs[B_A] = cp[H_G]
        cs[B_RHAT] = 1.0  # item 11: the nominal mass until u_3 says otherwise
        cs[B_INIT] = 1.0
    predict(meas, cp, cs)
    if cp[A_AG] > 0.0 and t == 0.0:
        governor_init(cs, ref, cp)
    g_ff = -cp[H_G] if cp[ft.F_GRAV] != 0.0 else 0.0
    ox, oxd, oy, oyd, oz, ozd = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if cp[A_AG] > 0.0:
        ox, oxd = governor_offset(0, t, cp, cs)
        oy, oyd = governor_offset(1, t, cp, cs)
        oz, ozd = governor_offset(2, t, cp, cs)
    px, py, pz = cs[B_PM_POS], cs[B_PM_POS + 1], cs[B_PM_POS + 2]  # the predicted position and velocity
    vx, vy, vz = cs[B_PM_VEL], cs[B_PM_VEL + 1], cs[B_PM_VEL + 2]
    ux = lag_channel(np.int64(0), t, (px, vx, ref[REF_X] + ox, ref[REF_VX] + oxd, 0.0), cp, cs, out, abs(ox))
    uy = lag_channel(np.int64(1), t, (py, vy, ref[REF_Y] + oy, ref[REF_VY] + oyd, 0.0), cp, cs, out, abs(oy))
    uz = lag_channel(np.int64(2), t, (pz, vz, ref[REF_Z] + oz, ref[REF_VZ] + ozd, g_ff), cp, cs, out, abs(oz))
    if cp[A_MRATIO_ON] != 0.0:  # item 11: u_1, u_2 scaled by r = min(1, u_3 / (g + z_d'')) before eqs. 49-50
        r = max(uz, cp[H_U3MIN]) / max(cp[H_G] + ref[REF_AZ], cp[H_U3MIN])
        cs[B_RHAT] += cp[A_MRATIO_A] * (min(max(r, 0.5), 1.0) - cs[B_RHAT])  # never above eq. 49-50's tilt
        ux, uy = ux * cs[B_RHAT], uy * cs[B_RHAT]
    v1, phi_d, theta_d, phi_d_dot, theta_d_dot, _, _ = position_stage(ux, uy, uz, ref[REF_PSI], cp, cs, out)
    roll = (meas[X_PHI], meas[X_PHI_DOT], phi_d, phi_d_dot, 0.0)
    pitch = (meas[X_THETA], meas[X_THETA_DOT], theta_d, theta_d_dot, 0.0)
    yaw = (meas[X_PSI], meas[X_PSI_DOT], ref[REF_PSI], ref[REF_PSI_DOT], 0.0)
    v4 = lag_channel(np.int64(3), t, roll, cp, cs, out, 0.0)
    v5 = lag_channel(np.int64(4), t, pitch, cp, cs, out, 0.0)
    v6 = lag_channel(np.int64(5), t, yaw, cp, cs, out, 0.0)
    u1, d1 = actuator_lead(0, v1, cp, cs)
    u1 = min(max(u1, cp[H_U1MIN]), cp[H_U1MAX])
    u4, d4 = actuator_lead(1, v4, cp, cs)
    u5, d5 = actuator_lead(2, v5, cp, cs)
    u6, d6 = actuator_lead(3, v6, cp, cs)
    bx, by, bz = body_z(meas)
    compensate_q2(0, d1 * bx, cp, cs)  # the thrust filter acts on x, y, z along the body z axis
    compensate_q2(1, d1 * by, cp, cs)
    compensate_q2(2, d1 * bz, cp, cs)
    compensate_q2(3, d4, cp, cs)
    compensate_q2(4, d5, cp, cs)
    compensate_q2(5, d6, cp, cs)
    attitude_stage(u1, u4, u5, u6, cp, cs, out)
    if cp[A_ALLOC] != 0.0:
        allocate_sent(bx, by, bz, cp, cs, out)
    push_acceleration(bx, by, bz, cp, cs, out)
    update_actuator_model(cp, cs, out)


def check_initial_barrier(cfg: object, gains: FtaqcLagGains, start: Start) -> None:
    """The preflight of ``ftaqc-lag``: ftaqc's (control/ftaqc.py :func:`~blfquad.control.ftaqc.check_start`)
    with Phi_{i,2} widened by ``phi2_scale`` (item 5); with the start-up governor (item 6) the position
    channels' z starts at zero, so only the yaw rate is checked."""
    rates = (5,) if gains.governor_accel > 0.0 else (0, 1, 2, 5)
    ft.check_start(start, gains.k1, np.asarray(gains.phi2_scale, dtype=np.float64), rates)


SPEC = ControllerSpec(
    name="ftaqc-lag",
    summary="ftaqc with the rotor lag and the sensing delay in the design: an actuator step, a predictor "
    "(docs/actuator-lag.md)",
    gains=FtaqcLagGains,
    pack=pack_ftaqc_lag,
    init=init_ftaqc_lag,
    step=ftaqc_lag_step,
    preflight=check_initial_barrier,
    colour="tab:purple",
    barrier=True,
    compile_s=40,
    cache=True,
    params=PARAMS,
    state=STATE,
)
