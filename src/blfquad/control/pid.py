"""Cascaded PID baseline (``pid``): a position loop that commands accelerations, the paper's extraction
(eqs. 49-51), and an attitude loop, on the same pipeline as the proposed controller (control/common.py).

Position, per axis j in (x, y, z), with e = Xi_d - Xi:
    u_j = Xi_d'' + kp_j e + kd_j e' + ki_j int(e),   plus g on z (the known gravity term of f_3).
Attitude, per angle (phi, theta, psi), with the filtered references of control/common.py:
    u_{j+3} = Xi_d'' + kp e + kd e' + ki int(e).
Integrators are clamped at +/- ``i_limit`` (anti-windup). Gains are in ``pid_params``' defaults, chosen as
second-order poles: position wn = 2.5 rad/s, attitude wn = 16 rad/s, damping ~0.9, small integral action
(docs/baselines.md).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from blfquad.control.common import (
    H_DT,
    H_G,
    H_SIZE,
    H_TILT,
    H_U3MIN,
    OUT_ATT,
    OUT_UQ,
    OUT_URAW,
    OUT_Z1,
    S_SIZE,
    attitude_reference,
    finish,
    init_common_state,
    monitor_constraints,
    quantize_channel,
)
from blfquad.control.extraction import extract_attitude

C_KP = H_SIZE  # 6 proportional gains (x, y, z, phi, theta, psi)
C_KI = C_KP + 6
C_KD = C_KI + 6
C_ILIM = C_KD + 6  # integrator clamp
CP_SIZE = C_ILIM + 1

C_INT = S_SIZE  # 6 integrators
CS_SIZE = C_INT + 6

DEFAULT_GAINS = {
    "kp": [6.25, 6.25, 6.25, 256.0, 256.0, 100.0],
    "ki": [1.0, 1.0, 1.5, 20.0, 20.0, 10.0],
    "kd": [4.5, 4.5, 4.5, 28.8, 28.8, 18.0],
    "i_limit": 2.0,
}


def pack_pid(header: np.ndarray, kp, ki, kd, i_limit: float) -> np.ndarray:
    """The full parameter vector: common header then the gains."""
    cp = np.zeros(CP_SIZE)
    cp[:H_SIZE] = header
    cp[C_KP : C_KP + 6] = kp
    cp[C_KI : C_KI + 6] = ki
    cp[C_KD : C_KD + 6] = kd
    cp[C_ILIM] = i_limit
    return cp


def init_pid(cp: np.ndarray) -> np.ndarray:
    """A fresh controller state (integrators at zero)."""
    return init_common_state(cp, CS_SIZE)


@njit(cache=True)
def pid_axis(j: int, e: float, ed: float, ff: float, cp: np.ndarray, cs: np.ndarray) -> float:
    """One PID channel with feed-forward ``ff``; integrates e over the control step."""
    lim = cp[C_ILIM]
    cs[C_INT + j] = min(max(cs[C_INT + j] + e * cp[H_DT], -lim), lim)
    return ff + cp[C_KP + j] * e + cp[C_KD + j] * ed + cp[C_KI + j] * cs[C_INT + j]


@njit(cache=True)
def pid_step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One control sample of the cascaded PID (see the module docstring)."""
    e1 = out[OUT_Z1 : OUT_Z1 + 6]
    ux = pid_axis(0, ref[0] - meas[0], ref[3] - meas[6], ref[6], cp, cs)
    uy = pid_axis(1, ref[1] - meas[1], ref[4] - meas[7], ref[7], cp, cs)
    uz = pid_axis(2, ref[2] - meas[2], ref[5] - meas[8], ref[8], cp, cs) + cp[H_G]
    out[OUT_URAW], out[OUT_URAW + 1], out[OUT_URAW + 2] = ux, uy, uz
    qx = quantize_channel(0, ux, cp, cs)
    qy = quantize_channel(1, uy, cp, cs)
    qz = quantize_channel(2, uz, cp, cs)
    out[OUT_UQ], out[OUT_UQ + 1], out[OUT_UQ + 2] = qx, qy, qz
    phi_raw, theta_raw, u1 = extract_attitude(qx, qy, qz, ref[9], cp[H_U3MIN], cp[H_TILT])
    phd, thd, phdd, thdd, phddd, thddd = attitude_reference(phi_raw, theta_raw, cp, cs)
    out[OUT_ATT], out[OUT_ATT + 1], out[OUT_ATT + 2], out[OUT_ATT + 3] = phd, thd, phdd, thdd
    u4 = pid_axis(3, phd - meas[3], phdd - meas[9], phddd, cp, cs)
    u5 = pid_axis(4, thd - meas[4], thdd - meas[10], thddd, cp, cs)
    u6 = pid_axis(5, ref[9] - meas[5], ref[10] - meas[11], ref[11], cp, cs)
    out[OUT_URAW + 3], out[OUT_URAW + 4], out[OUT_URAW + 5] = u4, u5, u6
    q4 = quantize_channel(3, u4, cp, cs)
    q5 = quantize_channel(4, u5, cp, cs)
    q6 = quantize_channel(5, u6, cp, cs)
    out[OUT_UQ + 3], out[OUT_UQ + 4], out[OUT_UQ + 5] = q4, q5, q6
    finish(u1, q4, q5, q6, cp, cs, out)
    e1[0], e1[1], e1[2] = meas[0] - ref[0], meas[1] - ref[1], meas[2] - ref[2]
    e1[3], e1[4], e1[5] = meas[3] - phd, meas[4] - thd, meas[5] - ref[9]
    monitor_constraints(t, e1, cp, cs, out)
