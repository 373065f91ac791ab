"""Cascaded PID baseline (``pid``) and its fuzzy self-tuning variant (``fls-pid``).

A position loop that commands accelerations, the paper's extraction
(eqs. 49-51), and an attitude loop, on the same pipeline as the proposed controller (control/common.py).

Position, per axis j in (x, y, z), with e = Xi_d - Xi:
    u_j = Xi_d'' + kp_j e + kd_j e' + ki_j int(e),   plus g on z (the known gravity term of f_3).
Attitude, per angle (phi, theta, psi), with the filtered references of control/common.py:
    u_{j+3} = Xi_d'' + kp e + kd e' + ki int(e).
Integrators are clamped at +/- ``i_limit`` (anti-windup). The default gains (:class:`PidGains`) are chosen as
second-order poles: position wn = 2.5 rad/s, attitude wn = 16 rad/s, damping ~0.9, small integral action.

The cascade is shared with ``fls-pid`` (control/fls_pid.py), which corrects every gain online; its parameter
block (``FZ_KPS``...) follows this one.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import Field

from blfquad.compiled import hot
from blfquad.control.common import (
    H_DT,
    H_G,
    H_SIZE,
    OUT_Z1,
    S_SIZE,
    attitude_stage,
    init_common_state,
    monitor_constraints,
    position_stage,
    tracking_error_e1,
)
from blfquad.control.fuzzy import SCRATCH_SIZE, fuzzy_gains_into
from blfquad.control.spec import ControllerSpec
from blfquad.layout import Layout
from blfquad.scenarios.fields import NonNeg, PosFloat, PosVec6, Strict
from blfquad.vectors import (
    REF_AX,
    REF_AY,
    REF_AZ,
    REF_PSI,
    REF_PSI_DDOT,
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
    X_VY,
    X_VZ,
    X_X,
    X_Y,
    X_Z,
)

# ---- parameters after the common header ----------------------------------------------------------------------------
PARAMS = Layout(
    "C_",
    H_SIZE,
    [
        ("KP", 6, "6 proportional gains (x, y, z, phi, theta, psi) [1/s^2]"),
        ("KI", 6, "6 integral gains [1/s^3]"),
        ("KD", 6, "6 derivative gains [1/s]"),
        ("ILIM", 1, "integrator clamp [m s, or rad s]"),
    ],
    size="CP_SIZE",
)
(C_KP, C_KI, C_KD, C_ILIM, CP_SIZE) = PARAMS.offsets()
PARAMS.check(globals())
# ---- fls-pid's fuzzy self-tuning extension (control/fls_pid.py): K = K0 + K_scale * dK -----------------------------
FUZZY_PARAMS = Layout(
    "FZ_",
    CP_SIZE,
    [
        ("KPS", 6, "6 scales of the fuzzy correction of kp [kp's unit]"),
        ("KIS", 6, "of ki [ki's unit]"),
        ("KDS", 6, "of kd [kd's unit]"),
        ("ES", 6, "quantization factor of e into the universe [-3, 3]"),
        ("ECS", 6, "quantization factor of e-dot [s per channel unit]"),
    ],
    size="CP_SIZE_FUZZY",
)
(FZ_KPS, FZ_KIS, FZ_KDS, FZ_ES, FZ_ECS, CP_SIZE_FUZZY) = FUZZY_PARAMS.offsets()
FUZZY_PARAMS.check(globals())

# ---- state after the common header ---------------------------------------------------------------------------------
STATE = Layout(
    "I_",
    S_SIZE,
    [
        ("INT", 6, "6 integrators of e [m s, then rad s]"),
        ("DK", 3, "scratch for the fuzzy gain corrections [1]"),
        ("FW", SCRATCH_SIZE, "scratch of the fuzzy inference [1]"),
    ],
    size="CS_SIZE",
)
(I_INT, I_DK, I_FW, CS_SIZE) = STATE.offsets()
STATE.check(globals())


class PidGains(Strict):
    """Cascaded PID (this module). Order of every 6-vector: x, y, z, phi, theta, psi."""

    kp: PosVec6 = [6.25, 6.25, 6.25, 256.0, 256.0, 100.0]
    ki: Annotated[list[NonNeg], Field(min_length=6, max_length=6)] = [1.0, 1.0, 1.5, 20.0, 20.0, 10.0]
    kd: PosVec6 = [4.5, 4.5, 4.5, 28.8, 28.8, 18.0]
    i_limit: PosFloat = Field(2.0, description="integrator clamp")
    att_ref_wn: PosFloat = Field(40.0, description="rad/s, attitude reference filter")
    att_ref_damping: PosFloat = Field(0.8, description="attitude reference filter damping")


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


@hot(forceinline=True)
def pid_axis(j: int, e: float, ed: float, ff: float, cp: np.ndarray, cs: np.ndarray, fuzzy: bool) -> float:
    """One PID channel with feed-forward ``ff``; integrates e over the control step. With ``fuzzy`` the
    gains are K = K0 + K_scale * dK, dK from the fuzzy rule base on the scaled (e, e-dot)."""
    lim = cp[C_ILIM]
    cs[I_INT + j] = min(max(cs[I_INT + j] + e * cp[H_DT], -lim), lim)
    kp, ki, kd = cp[C_KP + j], cp[C_KI + j], cp[C_KD + j]
    if fuzzy:
        dk = cs[I_DK : I_DK + 3]
        fuzzy_gains_into(e * cp[FZ_ES + j], ed * cp[FZ_ECS + j], dk, cs[I_FW : I_FW + SCRATCH_SIZE])
        kp = max(kp + cp[FZ_KPS + j] * dk[0], 0.0)
        ki = max(ki + cp[FZ_KIS + j] * dk[1], 0.0)
        kd = max(kd + cp[FZ_KDS + j] * dk[2], 0.0)
    return ff + kp * e + kd * ed + ki * cs[I_INT + j]


@hot()
def pid_step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One control sample of the cascaded PID (see the module docstring)."""
    cascade_step(t, meas, ref, cp, cs, out, False)


@hot(inline="always")
def cascade_step(
    t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray, fuzzy: bool
) -> None:
    """The cascade shared by ``pid`` and ``fls-pid``."""
    # the axis index as an int64, not a literal: numba would compile pid_axis once per literal value
    e1 = out[OUT_Z1 : OUT_Z1 + 6]
    ux = pid_axis(np.int64(0), ref[REF_X] - meas[X_X], ref[REF_VX] - meas[X_VX], ref[REF_AX], cp, cs, fuzzy)
    uy = pid_axis(np.int64(1), ref[REF_Y] - meas[X_Y], ref[REF_VY] - meas[X_VY], ref[REF_AY], cp, cs, fuzzy)
    uz = pid_axis(np.int64(2), ref[REF_Z] - meas[X_Z], ref[REF_VZ] - meas[X_VZ], ref[REF_AZ], cp, cs, fuzzy) + cp[H_G]
    u1, phi_d, theta_d, phi_d_dot, theta_d_dot, phi_d_ddot, theta_d_ddot = position_stage(
        ux, uy, uz, ref[REF_PSI], cp, cs, out
    )
    u4 = pid_axis(np.int64(3), phi_d - meas[X_PHI], phi_d_dot - meas[X_PHI_DOT], phi_d_ddot, cp, cs, fuzzy)
    u5 = pid_axis(np.int64(4), theta_d - meas[X_THETA], theta_d_dot - meas[X_THETA_DOT], theta_d_ddot, cp, cs, fuzzy)
    e_psi, e_psi_dot = ref[REF_PSI] - meas[X_PSI], ref[REF_PSI_DOT] - meas[X_PSI_DOT]
    u6 = pid_axis(np.int64(5), e_psi, e_psi_dot, ref[REF_PSI_DDOT], cp, cs, fuzzy)
    attitude_stage(u1, u4, u5, u6, cp, cs, out)
    tracking_error_e1(meas, ref, phi_d, theta_d, e1)
    monitor_constraints(t, e1, cp, cs, out)


def pack(header: np.ndarray, g: PidGains, cfg: object) -> np.ndarray:
    """``pid``'s parameter vector from its gains (the spec's ``pack``)."""
    return pack_pid(header, g.kp, g.ki, g.kd, g.i_limit)


SPEC = ControllerSpec(
    name="pid",
    summary="cascaded PID baseline (position -> attitude)",
    gains=PidGains,
    pack=pack,
    init=init_pid,
    step=pid_step,
    colour="tab:green",
    compile_s=31,
    cache=True,
    params=PARAMS,
    state=STATE,
)
