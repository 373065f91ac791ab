"""What every built-in cascade controller shares: the parameter/state headers, the quantizer placement, the
attitude-reference filter, the thrust clamp, the mapping to rotor commands and the constraint monitor.

Every built-in controller has the compiled signature ``step(t, meas, ref, cp, cs, out)``:

* ``meas[N_STATE]``: the measured state (layout ``STATE`` of :mod:`blfquad.vectors`: ``X_*``);
* ``ref[REF_SIZE]``: the reference (layout ``REFERENCE`` of :mod:`blfquad.vectors`: ``REF_*``);
* ``cp``: float64 parameters, a common header (``H_*``) followed by the controller's own block;
* ``cs``: float64 state, a common header (``S_*``) followed by the controller's own block (updated in place);
* ``out[OUT_SIZE]``: rotor force commands and the signals the log keeps (``OUT_*``).

The pipeline is the paper's (Section 3): position channels give u_1..u_3 (eqs. 46-48) -> quantizer
(eqs. 4-5, placement "channels") -> attitude and thrust extraction (eqs. 49-51) -> attitude reference filter
(phi_d, theta_d and their rates for eq. 24) -> attitude channels give u_4..u_6 -> quantizer -> U_1..U_4
(placement "commands" quantizes these four instead) -> thrust clamp -> rotor forces by the inverse of eq. 2
with the controller's nominal vehicle.
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.control.boundary import BP_SIZE, BS_SIZE, MEMO_SIZE, MEMO_T, boundary_init, boundary_step_at
from blfquad.control.command_filter import FP_SIZE, FS_SIZE, filter_accel_at, filter_advance_at, filter_output_at
from blfquad.control.extraction import extract_attitude
from blfquad.control.quantizer import QS_CODE, QS_OUT, QS_SIZE, QT_SIZE, quantizer_init, quantizer_step_tab
from blfquad.layout import Layout
from blfquad.plant.mixing import inputs_to_forces
from blfquad.plant.params import P_SIZE
from blfquad.vectors import REF_PSI, REF_X, REF_Y, REF_Z, X_PHI, X_PSI, X_THETA, X_X, X_Y, X_Z

# ---- parameter header: every controller's cp starts with it --------------------------------------------------------
HEADER = Layout(
    "H_",
    0,
    [
        ("DT", 1, "control step [s]"),
        ("QON", 1, "quantizer enabled (1/0) [1]"),
        ("QPLACE", 1, "0: the six channel inputs u_1..u_6 (eq. 3), 1: the four commands U_1..U_4 [1]"),
        ("RHO", 1, "quantizer ratio (the paper's lambda, Table 2: 0.9) [1]"),
        ("UMIN", 1, "quantizer dead zone u_min (Table 2: 0.1) [the quantized signal's unit]"),
        ("U3MIN", 1, "floor on u_3 [m/s^2] before eq. 51"),
        ("TILT", 1, "clip of phi_d, theta_d [rad]"),
        ("U1MAX", 1, "thrust clamp on U_1 [m/s^2]"),
        ("U1MIN", 1, "its lower clamp [m/s^2]"),
        ("G", 1, "nominal gravity [m/s^2]"),
        ("ATTF", FP_SIZE, "attitude reference filter discretization (FP_SIZE) [FP_* units]"),
        ("VEH", P_SIZE, "nominal vehicle, packed (P_SIZE) [P_* units]"),
        ("BND1", BP_SIZE, "boundary Phi_{i,1} parameters (BP_SIZE), all channels [BP_* units]"),
        ("BND2", BP_SIZE, "boundary Phi_{i,2} parameters [BP_* units]"),
        ("BSCALE1", 6, "6 per-channel scale factors of Phi_{i,1} (boundary.scale) [1]"),
        ("BSCALE2", 6, "6 of Phi_{i,2} (boundary2.scale) [1]"),
        ("TRIG", 1, "event trigger of the link (TRIGGERS): 0 none (send on change), 1 relative, 2 fixed [1]"),
        ("TRIG_REL", 1, "relative rule: delta_t of |Q(u) - v| >= delta_t |v| + m; fixed rule: unused [1]"),
        ("TRIG_ABS", 1, "relative rule: m; fixed rule: the threshold m of |Q(u) - v| >= m [the slot's unit]"),
        ("FROM_K", 1, "first control sample the running metrics count (metrics.from_s) [control samples]"),
        ("QTAB", QT_SIZE, "the quantizer's level table for RHO and UMIN (control/quantizer.py quantizer_table) [QT_* "
         "units]"),
    ],
    size="H_SIZE",
)
(
    H_DT, H_QON, H_QPLACE, H_RHO, H_UMIN, H_U3MIN, H_TILT, H_U1MAX, H_U1MIN, H_G, H_ATTF, H_VEH, H_BND1, H_BND2,
    H_BSCALE1, H_BSCALE2, H_TRIG, H_TRIG_REL, H_TRIG_ABS, H_FROM_K, H_QTAB, H_SIZE
) = HEADER.offsets()
HEADER.check(globals())

# ---- state header: every controller's cs starts with it ------------------------------------------------------------
STATE_HEADER = Layout(
    "S_",
    0,
    [
        ("Q", 6 * QS_SIZE, "6 quantizer states [QS_* units]"),
        ("ATTF_PHI", FS_SIZE, "the attitude reference filter of phi_d (FS_SIZE) [FS_* units: rad, rad/s]"),
        ("ATTF_THETA", FS_SIZE, "that of theta_d [FS_* units: rad, rad/s]"),
        ("BND1", 6 * BS_SIZE, "6 boundary states for Phi_{i,1} [BS_* units]"),
        ("BND2", 6 * BS_SIZE, "6 boundary states for Phi_{i,2} [BS_* units]"),
        ("BND2_MEMO", MEMO_SIZE, "Phi_{i,2} shared by the channels while it never adjusts (boundary_step_shared) "
         "[MEMO_* units]"),
        ("HELD", 6, "6 values the vehicle holds (the last ones sent; with a trigger only) [the slot's unit]"),
        ("SENT", 6, "what each quantizer slot sent since the engine last booked it (simulation/engine.py "
         "book_link, which clears it): 0 nothing, else +-(1 + its code), the sign of the level (sent_code) [1]"),
    ],
    size="S_SIZE",
)
(
    S_Q, S_ATTF_PHI, S_ATTF_THETA, S_BND1, S_BND2, S_BND2_MEMO, S_HELD, S_SENT, S_SIZE
) = STATE_HEADER.offsets()
STATE_HEADER.check(globals())

# ---- the attitude references within the output (out[OUT_ATT + ATT_*]) -------------------------------------------
ATT_REF = Layout(
    "ATT_",
    0,
    [
        ("PHI", 1, "phi_d [rad], filtered (eqs. 49, 19)"),
        ("THETA", 1, "theta_d [rad], filtered (eqs. 50, 19)"),
        ("PHI_DOT", 1, "phi_d_dot [rad/s], the filter's rate (eq. 24's Xi_d-dot of the roll channel)"),
        ("THETA_DOT", 1, "theta_d_dot [rad/s]"),
    ],
    size="ATT_SIZE",
)
(ATT_PHI, ATT_THETA, ATT_PHI_DOT, ATT_THETA_DOT, ATT_SIZE) = ATT_REF.offsets()
ATT_REF.check(globals())

# ---- output vector: what a step writes -----------------------------------------------------------------------------
OUTPUT = Layout(
    "OUT_",
    0,
    [
        ("F", 4, "4 rotor force commands [N]"),
        ("U", 4, "U_1..U_4 as transmitted (after quantization and clamp) [m/s^2, then rad/s^2]"),
        ("URAW", 6, "u_1..u_6 before quantization [m/s^2 for x, y, z; rad/s^2 for phi, theta, psi]"),
        ("UQ", 6, "u_1..u_6 after quantization [m/s^2, then rad/s^2]"),
        ("Z1", 6, "z_{i,1} (baselines: e_{i,1}) [m for x, y, z; rad for phi, theta, psi]"),
        ("Z2", 6, "z_{i,2} (baselines: 0) [m/s, then rad/s]"),
        ("PHI1", 6, "Phi_{i,1} [m, then rad]"),
        ("PHI2", 6, "Phi_{i,2} (baselines: inf) [m/s, then rad/s]"),
        ("ATT", ATT_SIZE, "the attitude references the attitude channels track, laid out as ATT_REF (ATT_*) [ATT_* "
         "units]"),
        ("XI", 6, "xi_i, the filtered virtual control x_{i,2} tracks (raw e_{i,2} = x_{i,2} - xi_i; baselines: 0) "
         "[m/s, then rad/s]"),
    ],
    size="OUT_SIZE",
)
(
    OUT_F, OUT_U, OUT_URAW, OUT_UQ, OUT_Z1, OUT_Z2, OUT_PHI1, OUT_PHI2, OUT_ATT, OUT_XI, OUT_SIZE
) = OUTPUT.offsets()
OUTPUT.check(globals())


def init_common_state(cp: np.ndarray, size: int) -> np.ndarray:
    """A fresh state vector of ``size`` (>= S_SIZE) with the common header initialized."""
    cs = np.zeros(size)
    q0 = quantizer_init()
    b1 = boundary_init(cp[H_BND1 : H_BND1 + BP_SIZE])  # every channel starts on the same branch
    b2 = boundary_init(cp[H_BND2 : H_BND2 + BP_SIZE])
    for i in range(6):
        cs[S_Q + i * QS_SIZE : S_Q + (i + 1) * QS_SIZE] = q0
        cs[S_BND1 + i * BS_SIZE : S_BND1 + (i + 1) * BS_SIZE] = b1
        cs[S_BND2 + i * BS_SIZE : S_BND2 + (i + 1) * BS_SIZE] = b2
    cs[S_BND2_MEMO + MEMO_T] = -np.inf  # no time yet (a flight starts at t = 0)
    return cs


TRIGGERS = {"none": 0.0, "relative": 1.0, "fixed": 2.0}  # quantizer.trigger -> cp[H_TRIG]
TRIG_RELATIVE = 1.0


def pack_link_header(h: np.ndarray, cfg: object) -> None:
    """The appended header slots of a config (issue 15): the link's trigger (``[quantizer]``) and the first
    control sample the running metrics count (``metrics.from_s``: the first sample at or after it)."""
    q = cfg.quantizer
    h[H_TRIG] = TRIGGERS[getattr(q, "trigger", "none")]
    h[H_TRIG_REL] = getattr(q, "trigger_threshold", 0.0) if h[H_TRIG] == TRIG_RELATIVE else 0.0
    h[H_TRIG_ABS] = getattr(q, "trigger_offset", 0.0) if h[H_TRIG] == TRIG_RELATIVE else getattr(
        q, "trigger_threshold", 0.0
    )
    m = getattr(cfg, "metrics", None)
    from_s = float(getattr(m, "from_s", 0.0)) if m is not None else 0.0
    ratio = from_s / cfg.control_dt_s
    h[H_FROM_K] = float(round(ratio)) if abs(ratio - round(ratio)) < 1e-9 * max(1.0, ratio) else float(np.ceil(ratio))


@hot(inline="always")
def sent_code(q: float, code: float) -> float:
    """What ``cs[S_SENT + i]`` holds for a transmission of ``q`` at the quantizer's ``code`` (>= 0): 1 + code,
    negative unless q > 0 (so 0 means nothing sent, and a dead-zone 0 is -1)."""
    return code + 1.0 if q > 0.0 else -(code + 1.0)


# out of line on purpose (only with a trigger); forceinline=False as for the quantizer's slow path
@hot(forceinline=False)
def trigger_send(i: int, q: float, cp: np.ndarray, cs: np.ndarray, o: int) -> float:
    """The event trigger on slot i: the vehicle holds v (the last value sent); the quantized ``q`` is sent when it
    differs from v by at least the threshold, ``delta_t |v| + m`` (relative rule) or ``m`` (fixed rule). Returns
    the value the vehicle holds after this sample. A non-finite ``q`` is always sent (the engine sees it)."""
    held = cs[S_HELD + i]
    gap = abs(q - held)
    thr = cp[H_TRIG_ABS]
    if cp[H_TRIG] == TRIG_RELATIVE:
        thr += cp[H_TRIG_REL] * abs(held)
    if q != held and not gap < thr:
        cs[S_HELD + i] = q
        cs[S_SENT + i] = sent_code(q, cs[o + QS_CODE])
        return q
    return held


@hot(inline="always")
def quantize(i: int, u: float, cp: np.ndarray, cs: np.ndarray) -> float:
    """Q(u) of eqs. 4-5 on quantizer slot i (0..5), noting a transmission (a change of the quantized value) in
    ``cs[S_SENT + i]`` for the engine to book; identity when disabled. With a trigger (``quantizer.trigger``)
    the quantizer still steps every sample, and the value returned is the one the vehicle holds
    (:func:`trigger_send`). A step quantizes each slot once a sample."""
    if cp[H_QON] == 0.0:
        return u
    o = S_Q + i * QS_SIZE
    before = cs[o + QS_OUT]
    q = quantizer_step_tab(u, cp[H_RHO], cp[H_UMIN], cs, o, cp, H_QTAB)
    if cp[H_TRIG] != 0.0:
        return trigger_send(i, q, cp, cs, o)
    if q != before:
        cs[S_SENT + i] = sent_code(q, cs[o + QS_CODE])
    return q


@hot(inline="always")
def quantize_channel(i: int, u: float, cp: np.ndarray, cs: np.ndarray) -> float:
    """Quantizer on channel input u_{i+1} when the placement is "channels" (eq. 3), else identity."""
    if cp[H_QPLACE] == 0.0:
        return quantize(i, u, cp, cs)
    return u


@hot(inline="always")
def attitude_reference(
    phi_raw: float, theta_raw: float, cp: np.ndarray, cs: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """Filtered (phi_d, theta_d), their rates and accelerations (eq. 19 filter on the output of eqs. 49-50).

    Also advances the two filters with the raw inputs for the next sample.
    """
    o_phi, o_th = S_ATTF_PHI, S_ATTF_THETA
    phi_d, phi_d_dot = filter_output_at(phi_raw, cs, o_phi)
    theta_d, theta_d_dot = filter_output_at(theta_raw, cs, o_th)
    phi_d_ddot = filter_accel_at(phi_raw, cp, H_ATTF, cs, o_phi)
    theta_d_ddot = filter_accel_at(theta_raw, cp, H_ATTF, cs, o_th)
    filter_advance_at(phi_raw, cp, H_ATTF, cs, o_phi)
    filter_advance_at(theta_raw, cp, H_ATTF, cs, o_th)
    return phi_d, theta_d, phi_d_dot, theta_d_dot, phi_d_ddot, theta_d_ddot


@hot(forceinline=True)
def position_stage(
    ux: float, uy: float, uz: float, psi_d: float, cp: np.ndarray, cs: np.ndarray, out: np.ndarray
) -> tuple[float, float, float, float, float, float, float]:
    """From the position channels' u_1..u_3 (eqs. 46-48) to the attitude loop's references: quantize
    (placement "channels"), extract phi_d, theta_d, U_1 (eqs. 49-51) and filter the angles. Logs u, Q(u) and
    the references; returns (U_1, phi_d, theta_d, phi_d', theta_d', phi_d'', theta_d'')."""
    out[OUT_URAW], out[OUT_URAW + 1], out[OUT_URAW + 2] = ux, uy, uz
    qx = quantize_channel(0, ux, cp, cs)
    qy = quantize_channel(1, uy, cp, cs)
    qz = quantize_channel(2, uz, cp, cs)
    out[OUT_UQ], out[OUT_UQ + 1], out[OUT_UQ + 2] = qx, qy, qz
    phi_raw, theta_raw, u1 = extract_attitude(qx, qy, qz, psi_d, cp[H_U3MIN], cp[H_TILT])
    phi_d, theta_d, phi_d_dot, theta_d_dot, phi_d_ddot, theta_d_ddot = attitude_reference(phi_raw, theta_raw, cp, cs)
    out[OUT_ATT + ATT_PHI], out[OUT_ATT + ATT_THETA] = phi_d, theta_d
    out[OUT_ATT + ATT_PHI_DOT], out[OUT_ATT + ATT_THETA_DOT] = phi_d_dot, theta_d_dot
    return u1, phi_d, theta_d, phi_d_dot, theta_d_dot, phi_d_ddot, theta_d_ddot


@hot(forceinline=True)
def attitude_stage(u1: float, u4: float, u5: float, u6: float, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """From the attitude channels' u_4..u_6 to rotor commands: quantize (placement "channels"), log, and
    :func:`finish`."""
    out[OUT_URAW + 3], out[OUT_URAW + 4], out[OUT_URAW + 5] = u4, u5, u6
    q4 = quantize_channel(3, u4, cp, cs)
    q5 = quantize_channel(4, u5, cp, cs)
    q6 = quantize_channel(5, u6, cp, cs)
    out[OUT_UQ + 3], out[OUT_UQ + 4], out[OUT_UQ + 5] = q4, q5, q6
    finish(u1, q4, q5, q6, cp, cs, out)


@hot(inline="always")
def finish(u1: float, u2: float, u3: float, u4: float, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """Quantize U_1..U_4 (placement "commands"), clamp the thrust, and map to rotor forces (inverse eq. 2)."""
    uu = out[OUT_U : OUT_U + 4]
    uu[0], uu[1], uu[2], uu[3] = u1, u2, u3, u4
    if cp[H_QPLACE] == 1.0:
        for k in range(4):
            uu[k] = quantize(k, uu[k], cp, cs)
    uu[0] = min(max(uu[0], cp[H_U1MIN]), cp[H_U1MAX])
    inputs_to_forces(uu, cp[H_VEH : H_VEH + P_SIZE], out[OUT_F : OUT_F + 4])


@hot(inline="always")
def tracking_error_e1(x: np.ndarray, ref: np.ndarray, phi_d: float, theta_d: float, e1: np.ndarray) -> None:
    """e_{i,1} of the six channels (eq. 18) into ``e1``: the position and the yaw of the state ``x`` against the
    reference, roll and pitch against the attitude references phi_d, theta_d (eqs. 49-50), as in Figures 8-9."""
    e1[0] = x[X_X] - ref[REF_X]
    e1[1] = x[X_Y] - ref[REF_Y]
    e1[2] = x[X_Z] - ref[REF_Z]
    e1[3] = x[X_PHI] - phi_d
    e1[4] = x[X_THETA] - theta_d
    e1[5] = x[X_PSI] - ref[REF_PSI]


@hot(forceinline=True)
def monitor_constraints(t: float, e1: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """For a controller without barriers: run the Phi_{i,1} boundary on its own errors, so that constraint
    violations are measured against the boundary the proposed controller would have used (docs/result-schema.md)."""
    for i in range(6):
        sc = cp[H_BSCALE1 + i]
        phi, _ = boundary_step_at(t, abs(e1[i]) / sc, cp, H_BND1, cs, S_BND1 + i * BS_SIZE)
        out[OUT_Z1 + i] = e1[i]
        out[OUT_PHI1 + i] = sc * phi
        out[OUT_Z2 + i] = 0.0
        out[OUT_PHI2 + i] = np.inf
