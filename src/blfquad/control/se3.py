"""The SE(3) geometric tracking controller ``se3`` (Lee, Leok and McClamroch, "Geometric tracking control of a
quadrotor UAV on SE(3)", CDC 2010), in the form RotorPy's ``SE3Control`` implements it, on blfquad's compiled
path as a baseline.

One control sample, with e_x = x - x_d, e_v = v - v_d and the gains of :class:`Se3Gains` (per axis):

1. a_des = -k_x e_x - k_v e_v + x_d-ddot + g e_3 (desired acceleration, Lee's eq. 12 over m); its three
   components are the position channels' inputs u_1..u_3 and go through the quantizer when its placement is
   "channels" (as for every controller, docs/derivation.md);
2. F = m a_des; collective thrust f = F . R e_3 [N];
3. b_3d = F/|F|, c_1d = (cos psi_d, sin psi_d, 0), b_2d = b_3d x c_1d / |.|, b_1d = b_2d x b_3d, R_d = [b_1d b_2d b_3d];
4. e_R = vee(R_d^T R - R^T R_d)/2, e_W = W - (0, 0, psi_d-dot) (RotorPy's simplification of Lee's
   e_W = W - R^T R_d W_d: the desired body rate is taken as the yaw rate alone);
5. alpha = -k_R e_R - k_W e_W (the attitude channels' inputs u_4..u_6, quantized like u_1..u_3);
   M = J alpha + W x J W [N m];
6. U_1 = f/m, U_2..U_4 = M/J (eq. 2's units) -> control/common.py's ``finish`` (thrust clamp, inverse eq. 2).

The state arrives as eq. 1's ZYX Euler angles and Euler rates; R and W are rebuilt exactly from them
(plant/attitude.py). Logged: phi_d, theta_d are the ZYX roll and pitch of R_d (their rates are logged as 0:
the law uses none); the constraint monitor runs the Phi_{i,1} boundary on the errors like the PID baselines.
Limits: nominal inertia diagonal (all vehicle sets here have zero products of inertia); singular where eq. 1
is (theta = +/- 90 degrees) and where the desired thrust is horizontal and along c_1d.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydantic import Field

from blfquad.control.common import (
    ATT_PHI,
    ATT_PHI_DOT,
    ATT_THETA,
    ATT_THETA_DOT,
    H_G,
    H_SIZE,
    H_VEH,
    OUT_ATT,
    OUT_UQ,
    OUT_URAW,
    OUT_Z1,
    S_SIZE,
    STATE_HEADER,
    finish,
    init_common_state,
    monitor_constraints,
    quantize_channel,
    tracking_error_e1,
)
from blfquad.control.spec import ControllerSpec
from blfquad.layout import Layout
from blfquad.plant.attitude import body_rates
from blfquad.plant.params import P_JXX, P_JYY, P_JZZ, P_M
from blfquad.scenarios.effect import never
from blfquad.scenarios.fields import PosFloat, PosVec3, Strict
from blfquad.vectors import (
    REF_AX,
    REF_PSI,
    REF_PSI_DOT,
    REF_VX,
    REF_X,
    X_PHI,
    X_PHI_DOT,
    X_PSI,
    X_PSI_DOT,
    X_THETA,
    X_THETA_DOT,
    X_VX,
    X_X,
)

# ---- parameters after the common header ----------------------------------------------------------------------------
PARAMS = Layout(
    "E_",
    H_SIZE,
    [
        ("KX", 3, "3 position gains k_x [1/s^2] (x, y, z)"),
        ("KV", 3, "3 velocity gains k_v [1/s]"),
        ("KR", 3, "3 attitude gains k_R [1/s^2] (body x, y, z)"),
        ("KW", 3, "3 body-rate gains k_W [1/s]"),
    ],
    size="CP_SIZE",
)
(E_KX, E_KV, E_KR, E_KW, CP_SIZE) = PARAMS.offsets()
PARAMS.check(globals())

CS_SIZE = S_SIZE  # the common header only: the law itself is static


_NO_FILTER = "se3 filters no attitude reference (its attitude error is e_R, not phi_d, theta_d)"


class Se3Gains(Strict):
    """SE(3) geometric controller (this module; Lee, Leok and McClamroch 2010, in RotorPy's SE3Control form).
    Defaults: RotorPy SE3Control's own gains. Position gains per world axis (x, y, z), attitude gains per body
    axis; all are mass- and inertia-normalized."""

    kp_pos: PosVec3 = Field([6.5, 6.5, 15.0], description="1/s^2, k_x on the position error")
    kd_pos: PosVec3 = Field([4.0, 4.0, 9.0], description="1/s, k_v on the velocity error")
    kp_att: PosVec3 = Field([310.0, 310.0, 310.0], description="1/s^2, k_R on the attitude error e_R")
    kd_att: PosVec3 = Field([57.0, 57.0, 57.0], description="1/s, k_W on the body-rate error")
    att_ref_wn: PosFloat = Field(40.0, description="rad/s, common header only", json_schema_extra=never(_NO_FILTER))
    att_ref_damping: PosFloat = Field(0.8, description="common header only", json_schema_extra=never(_NO_FILTER))


def pack_se3(header: np.ndarray, gains, cfg) -> np.ndarray:
    """Parameter vector of ``se3`` from the common header and the gains (Se3Gains)."""
    cp = np.zeros(CP_SIZE)
    cp[:H_SIZE] = header
    cp[E_KX : E_KX + 3] = gains.kp_pos
    cp[E_KV : E_KV + 3] = gains.kd_pos
    cp[E_KR : E_KR + 3] = gains.kp_att
    cp[E_KW : E_KW + 3] = gains.kd_att
    return cp


def init_se3(cp: np.ndarray) -> np.ndarray:
    """A fresh controller state (quantizers and the constraint monitor's boundaries)."""
    return init_common_state(cp, CS_SIZE)


@njit(cache=True, _nrt=False)  # no reference counting, as @hot (blfquad/compiled.py); Python's error model
def se3_step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One control sample of the SE(3) controller (steps 1-6 of the module docstring)."""
    m = cp[H_VEH + P_M]
    jx, jy, jz = cp[H_VEH + P_JXX], cp[H_VEH + P_JYY], cp[H_VEH + P_JZZ]
    # 1. desired acceleration, quantized per channel
    for j in range(3):
        ep, ev = meas[X_X + j] - ref[REF_X + j], meas[X_VX + j] - ref[REF_VX + j]
        a = -cp[E_KX + j] * ep - cp[E_KV + j] * ev + ref[REF_AX + j]
        if j == 2:
            a += cp[H_G]
        out[OUT_URAW + j] = a
        out[OUT_UQ + j] = quantize_channel(j, a, cp, cs)
    fx, fy, fz = m * out[OUT_UQ], m * out[OUT_UQ + 1], m * out[OUT_UQ + 2]
    # 2. the attitude R (body to world) from eq. 1's ZYX angles, and the collective thrust
    phi, theta, psi = meas[X_PHI], meas[X_THETA], meas[X_PSI]
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp_, sp_ = np.cos(psi), np.sin(psi)
    r00, r01, r02 = cp_ * ct, cp_ * st * sf - sp_ * cf, cp_ * st * cf + sp_ * sf
    r10, r11, r12 = sp_ * ct, sp_ * st * sf + cp_ * cf, sp_ * st * cf - cp_ * sf
    r20, r21, r22 = -st, ct * sf, ct * cf
    thrust = fx * r02 + fy * r12 + fz * r22
    # 3. the desired attitude R_d = [b1 b2 b3]
    nf = np.sqrt(fx * fx + fy * fy + fz * fz)
    if nf > 1e-12:
        b3x, b3y, b3z = fx / nf, fy / nf, fz / nf
    else:
        b3x, b3y, b3z = 0.0, 0.0, 1.0
    c1x, c1y = np.cos(ref[REF_PSI]), np.sin(ref[REF_PSI])
    b2x, b2y, b2z = -b3z * c1y, b3z * c1x, b3x * c1y - b3y * c1x  # b3 x c1 (c1 has no z component)
    n2 = np.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
    if n2 > 1e-12:
        b2x, b2y, b2z = b2x / n2, b2y / n2, b2z / n2
    else:
        b2x, b2y, b2z = -c1y, c1x, 0.0
    b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    # 4. attitude error e_R = vee(R_d^T R - R^T R_d) / 2, with N = R_d^T R, e_R = (N21 - N12, N02 - N20, N10 - N01)/2
    n01 = b1x * r01 + b1y * r11 + b1z * r21
    n02 = b1x * r02 + b1y * r12 + b1z * r22
    n10 = b2x * r00 + b2y * r10 + b2z * r20
    n12 = b2x * r02 + b2y * r12 + b2z * r22
    n20 = b3x * r00 + b3y * r10 + b3z * r20
    n21 = b3x * r01 + b3y * r11 + b3z * r21
    erx, ery, erz = 0.5 * (n21 - n12), 0.5 * (n02 - n20), 0.5 * (n10 - n01)
    p, q, r = body_rates(phi, theta, meas[X_PHI_DOT], meas[X_THETA_DOT], meas[X_PSI_DOT])
    ewx, ewy, ewz = p, q, r - ref[REF_PSI_DOT]
    # 5. angular acceleration commands, quantized, and the moment with the gyroscopic compensation
    alpha = (
        -cp[E_KR] * erx - cp[E_KW] * ewx,
        -cp[E_KR + 1] * ery - cp[E_KW + 1] * ewy,
        -cp[E_KR + 2] * erz - cp[E_KW + 2] * ewz,
    )
    for j in range(3):
        out[OUT_URAW + 3 + j] = alpha[j]
        out[OUT_UQ + 3 + j] = quantize_channel(3 + j, alpha[j], cp, cs)
    mx = jx * out[OUT_UQ + 3] + (jz - jy) * q * r
    my = jy * out[OUT_UQ + 4] + (jx - jz) * r * p
    mz = jz * out[OUT_UQ + 5] + (jy - jx) * p * q
    # 6. eq. 2's inputs and the rotor forces
    finish(thrust / m, mx / jx, my / jy, mz / jz, cp, cs, out)
    phi_d = np.arctan2(b2z, b3z)  # ZYX roll and pitch of R_d: atan2(R_d[2, 1], R_d[2, 2]), asin(-R_d[2, 0])
    theta_d = np.arcsin(min(max(-b1z, -1.0), 1.0))
    out[OUT_ATT + ATT_PHI], out[OUT_ATT + ATT_THETA] = phi_d, theta_d
    out[OUT_ATT + ATT_PHI_DOT], out[OUT_ATT + ATT_THETA_DOT] = 0.0, 0.0
    e1 = out[OUT_Z1 : OUT_Z1 + 6]
    tracking_error_e1(meas, ref, phi_d, theta_d, e1)
    monitor_constraints(t, e1, cp, cs, out)


SPEC = ControllerSpec(
    name="se3",
    summary="SE(3) geometric tracking controller baseline (Lee, Leok, McClamroch 2010; RotorPy's SE3Control form)",
    gains=Se3Gains,
    pack=pack_se3,
    init=init_se3,
    step=se3_step,
    colour="tab:orange",
    compile_s=26,
    cache=True,
    params=PARAMS,
    state=STATE_HEADER,  # the common header only: the law itself is static
)
