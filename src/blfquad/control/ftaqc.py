"""The proposed controller ``ftaqc``: finite-time adaptive quantized control with the adjustable barrier.

Per channel i = 1..6 (x, y, z, phi, theta, psi), with x_{i,1} the position or angle and x_{i,2} its rate, one
control sample does (Section 3; every departure from the printed equations is in docs/derivation.md):

1. e_{i,1} = x_{i,1} - Xi_{i,d}; z_{i,1} = e_{i,1} - q_{i,1}                               (eqs. 18, 20)
2. Phi_{i,1}, Phi_{i,1}-dot from the adjustable boundary, adjusted online on |z_{i,1}|       (eqs. 7-8)
3. alpha_{i,1} = -k_{i,1} e_{i,1} + Xi_{i,d}-dot + z_{i,1} Phi_{i,1}-dot / Phi_{i,1}           (eq. 24)
4. xi_i, xi_i-dot: the command filter's output and rate for the input alpha_{i,1}            (eq. 19)
5. e_{i,2} = x_{i,2} - xi_i; z_{i,2} = e_{i,2} - q_{i,2}; Phi_{i,2} (not adjusted by default) (eqs. 18, 20)
6. eta_i = z_{i,2} / (Phi_{i,2}^2 - z_{i,2}^2)                                               (eq. 38)
7. Delta_i = k_{i,2} e_{i,2} + (Phi_{i,2}^2 - z_{i,2}^2) z_{i,1} / (Phi_{i,1}^2 - z_{i,1}^2) + k_{i,d} eta_i
             + W_i^T phi(X_i) + f_i^known - z_{i,2} Phi_{i,2}-dot / Phi_{i,2} - xi_i-dot          (eq. 31)
   with the cross term's sign corrected (+, not the printed -) and f^known = -g on the z channel (the known
   part of f_3 in eq. 3) when ``gravity_ff`` is on;
8. u_i = -eta_i Delta_i^2 / ((1 - kappa) sqrt(eta_i^2 Delta_i^2 + delta_i^2))                   (eq. 37)
9. W_i adapted by the exact discrete solution of eq. 32; q_{i,1} by eq. 25 (exact for its linear part);
   q_{i,2}-dot = -k_{i,2} q_{i,2} (eq. 33 as resolved: q_{i,2} stays 0 from q_{i,2}(0) = 0).

The position channels' u_1..u_3 go through the quantizer and eqs. 49-51 to (phi_d, theta_d, U_1); the attitude
channels track the filtered phi_d, theta_d (control/common.py). Ablation flags switch the compensation, the
RBF term and the gravity feed-forward off; the boundary kind and the quantizer are config switches.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from blfquad.compiled import hot
from blfquad.control.boundary import BS_SIZE, boundary_eval, boundary_init, boundary_step_at, boundary_step_shared
from blfquad.control.command_filter import FP_SIZE, FS_SIZE, filter_advance_at, filter_output_at, filter_params
from blfquad.control.common import (
    H_BND1,
    H_BND2,
    H_BSCALE1,
    H_BSCALE2,
    H_DT,
    H_G,
    H_SIZE,
    OUT_PHI1,
    OUT_PHI2,
    OUT_XI,
    OUT_Z1,
    OUT_Z2,
    S_BND1,
    S_BND2,
    S_BND2_MEMO,
    S_SIZE,
    attitude_stage,
    init_common_state,
    position_stage,
)
from blfquad.control.rbf import POW_SIZE, lattice, rbf_fused
from blfquad.control.spec import ControllerSpec, Start
from blfquad.errors import ConfigError
from blfquad.layout import Layout
from blfquad.scenarios.fields import PosFloat, PosVec6, Strict
from blfquad.vectors import (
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
    X_VY,
    X_VZ,
    X_X,
    X_Y,
    X_Z,
)

MAX_NODES = 32


class FtaqcGains(Strict):
    """The proposed controller (this module). Defaults: Table 2 verbatim; the paper preset changes a few
    (docs/derivation.md)."""

    k1: PosVec6 = Field([3.0, 3.0, 3.0, 2.0, 2.0, 1.5], description="k_{i,1} (Table 2)")
    k2: PosVec6 = Field([2.0, 2.0, 2.5, 2.0, 2.0, 1.5], description="k_{i,2} (Table 2)")
    kd: PosVec6 = Field([1.0] * 6, description="k_{i,d} (Table 2)")
    delta: PosVec6 = Field([0.1] * 6, description="delta_i of eq. 37 (Table 2)")
    filter_wn: PosVec6 = Field([1.0] * 6, description="rad/s, zeta_i of eq. 19 (Table 2)")
    filter_damping: PosVec6 = Field([0.5] * 6, description="p_i of eq. 19 (Table 2)")
    chi: PosVec6 = Field([1400.0] * 6, description="chi_i of eq. 32 (Table 2)")
    gamma: PosVec6 = Field([6.0] * 6, description="gamma_i of eq. 32 (Table 2)")
    rbf_centres: Annotated[list[float], Field(min_length=1, max_length=32)] = Field(
        [-10.0, -6.0, -2.0, 0.0, 2.0, 6.0, 10.0], description="A_i (Table 2)"
    )
    rbf_width: PosFloat = Field(3.0, description="B_i (Table 2)")
    att_ref_wn: PosFloat = Field(40.0, description="rad/s, filter differentiating phi_d, theta_d")
    att_ref_damping: PosFloat = Field(0.8, description="its damping")
    gravity_ff: bool = Field(True, description="feed the known -g of f_3 forward")
    compensation: bool = Field(True, description="filter compensation signals q (eqs. 20, 25, 33)")
    rbf: bool = Field(True, description="RBF network term (eqs. 28, 32)")
    cross_term_sign: Literal[1, -1] = Field(1, description="+1: corrected eq. 31; -1: as printed")


# ---- parameters after the common header ----------------------------------------------------------------------------
PARAMS = Layout(
    "F_",
    H_SIZE,
    [
        ("K1", 6, "k_{i,1} of eqs. 24-25 (Table 2) [1/s]"),
        ("K2", 6, "k_{i,2} of eqs. 31, 33 (Table 2) [1/s]"),
        ("KD", 6, "k_{i,d} of eq. 31 (Table 2) [channel unit^2/s^3]"),
        ("DELTA", 6, "delta_i of eq. 37 (Table 2) [1/s]"),
        ("CHI", 6, "chi_i of eq. 32 (Table 2) [1 (chi gamma: 1/s)]"),
        ("GAMMA", 6, "gamma_i of eq. 32 (Table 2) [1/s over chi (chi gamma: 1/s)]"),
        ("FP", 6 * FP_SIZE, "6 command filters, FP_SIZE each [FP_* units]"),
        ("KAPPA", 1, "the quantizer's delta = (1 - rho)/(1 + rho) (the paper's kappa) [1]"),
        ("NRBF", 1, "number of RBF centres in use (at most MAX_NODES) [1]"),
        ("WIDTH", 1, "B_i, the RBF width (Table 2) [X_i's units]"),
        ("CENTRES", MAX_NODES, "A_i, the RBF centres (Table 2) [X_i's units]"),
        ("GRAV", 1, "1: feed the known -g of f_3 forward [1]"),
        ("COMP", 1, "1: the compensation signals q of eqs. 20, 25, 33 [1]"),
        ("RBF", 1, "1: the RBF term of eqs. 28, 32 [1]"),
        ("SIGN", 1, "sign of eq. 31's cross term: +1 corrected, -1 printed [1]"),
        ("EK1", 6, "6 x exp(-k1 h): exact update of eq. 25's linear part [1]"),
        ("EK2", 6, "6 x exp(-k2 h): q2 of eq. 33 as resolved [1]"),
        ("EW", 6, "6 x exp(-chi gamma h): exact update of eq. 32 [1]"),
        ("RSTEP", 1, "lattice step of the RBF centres (0: none), control/rbf.py rbf_basis_2d [X_i's units]"),
        ("RMULT", MAX_NODES, "MAX_NODES lattice multiples [1]"),
        ("RCONST", MAX_NODES, "MAX_NODES x exp(-A_j^2/B^2) [1]"),
        ("RMMAX", 1, "the largest |lattice multiple| (the powers rbf_fused makes) [1]"),
        ("BEPS", 1, "floor on (Phi^2 - z^2) / Phi^2 (BARRIER_EPS; a numerical guard, not the paper's) [1]"),
    ],
    size="CP_SIZE",
)
(
    F_K1, F_K2, F_KD, F_DELTA, F_CHI, F_GAMMA, F_FP, F_KAPPA, F_NRBF, F_WIDTH, F_CENTRES, F_GRAV, F_COMP, F_RBF,
    F_SIGN, F_EK1, F_EK2, F_EW, F_RSTEP, F_RMULT, F_RCONST, F_RMMAX, F_BEPS, CP_SIZE
) = PARAMS.offsets()
PARAMS.check(globals())

# ---- state after the common header ---------------------------------------------------------------------------------
STATE = Layout(
    "G_",
    S_SIZE,
    [
        ("FS", 6 * FS_SIZE, "6 command filter states [FS_* units: the channel's rate, its rate's rate]"),
        ("Q1", 6, "q_{i,1}, eq. 25 [m, then rad]"),
        ("Q2", 6, "q_{i,2}, eq. 33 [m/s, then rad/s]"),
        ("W", 6 * MAX_NODES, "6 x MAX_NODES weights [m/s^2, then rad/s^2]"),
        ("POW", POW_SIZE, "scratch: the lattice's powers r^m of the RBF block (control/rbf.py rbf_fused) [1]"),
    ],
    size="CS_SIZE",
)
(G_FS, G_Q1, G_Q2, G_W, G_POW, CS_SIZE) = STATE.offsets()
STATE.check(globals())

BARRIER_EPS = 1e-9  # floor on Phi^2 - z^2 relative to Phi^2, so a violated barrier stays finite (and is counted)


def pack_ftaqc(header: np.ndarray, g, cfg) -> np.ndarray:
    """Parameter vector of ``ftaqc`` from the common header and the gains (FtaqcGains)."""
    cp = np.zeros(CP_SIZE)
    cp[:H_SIZE] = header
    cp[F_K1 : F_K1 + 6] = g.k1
    cp[F_K2 : F_K2 + 6] = g.k2
    cp[F_KD : F_KD + 6] = g.kd
    cp[F_DELTA : F_DELTA + 6] = g.delta
    cp[F_CHI : F_CHI + 6] = g.chi
    cp[F_GAMMA : F_GAMMA + 6] = g.gamma
    for i in range(6):
        cp[F_FP + i * FP_SIZE : F_FP + (i + 1) * FP_SIZE] = filter_params(
            g.filter_wn[i], g.filter_damping[i], header[H_DT]
        )
    rho = cfg.quantizer.rho
    cp[F_KAPPA] = (1.0 - rho) / (1.0 + rho)
    cp[F_NRBF] = len(g.rbf_centres)
    cp[F_WIDTH] = g.rbf_width
    cp[F_CENTRES : F_CENTRES + len(g.rbf_centres)] = g.rbf_centres
    cp[F_GRAV] = 1.0 if g.gravity_ff else 0.0
    cp[F_COMP] = 1.0 if g.compensation else 0.0
    cp[F_RBF] = 1.0 if g.rbf else 0.0
    cp[F_SIGN] = float(g.cross_term_sign)
    h = header[H_DT]
    # math.exp (the C library's, as the compiled code's), not numpy's: numpy dispatches its own exp kernels by
    # CPU (AVX-512), which round differently in the last bit (docs/reproducibility.md)
    cp[F_EK1 : F_EK1 + 6] = [math.exp(-k * h) for k in g.k1]
    cp[F_EK2 : F_EK2 + 6] = [math.exp(-k * h) for k in g.k2]
    cp[F_EW : F_EW + 6] = [math.exp(-c * gm * h) for c, gm in zip(g.chi, g.gamma, strict=True)]
    step, mult = lattice(g.rbf_centres)
    cp[F_RSTEP] = step
    cp[F_RMULT : F_RMULT + len(mult)] = mult
    cp[F_RMMAX] = float(np.max(np.abs(mult))) if len(mult) else 0.0
    cent = np.asarray(g.rbf_centres, dtype=np.float64)
    cp[F_RCONST : F_RCONST + len(cent)] = [math.exp(-c * c / (g.rbf_width * g.rbf_width)) for c in cent]
    cp[F_BEPS] = BARRIER_EPS
    return cp


def init_ftaqc(cp: np.ndarray) -> np.ndarray:
    """Fresh state: filters uninitialized (they start at alpha(0)), q = 0, W = 0, boundaries at t = 0."""
    return init_common_state(cp, CS_SIZE)


@hot(inline="always")
def smoothed_control(eta: float, delta_i: float, big_delta: float, kappa: float) -> float:
    """Eq. 37: u = -eta Delta^2 / ((1 - kappa) sqrt(eta^2 Delta^2 + delta^2)); eta u <= 0 always."""
    ed = eta * big_delta
    return -eta * big_delta * big_delta / ((1.0 - kappa) * np.sqrt(ed * ed + delta_i * delta_i))


@hot(forceinline=True)
def first_barrier(
    i: int, t: float, e1: float, z1: float, z1_margin: float, cp: np.ndarray, cs: np.ndarray
) -> tuple[float, float]:
    """Step 2: (Phi_{i,1}, Phi_{i,1}-dot) of the adjustable boundary (eqs. 7-8), scaled per channel. Eq. 8
    decides on an adjustment on |z_{i,1}| + ``z1_margin`` (ftaqc: 0; a caller that tracks an offset reference
    passes the offset, so that the boundary never shrinks below the error from the true reference)."""
    sc1 = cp[H_BSCALE1 + i]
    phi1, phi1d = boundary_step_at(t, (abs(z1) + z1_margin) / sc1, cp, H_BND1, cs, S_BND1 + i * BS_SIZE)
    return phi1 * sc1, phi1d * sc1


@hot(forceinline=True)
def second_barrier(i: int, t: float, z2: float, cp: np.ndarray, cs: np.ndarray) -> tuple[float, float]:
    """Step 5's (Phi_{i,2}, Phi_{i,2}-dot), scaled per channel (shared by the channels while it never adjusts)."""
    sc2 = cp[H_BSCALE2 + i]
    phi2, phi2d = boundary_step_shared(t, abs(z2) / sc2, cp, H_BND2, cs, S_BND2 + i * BS_SIZE, S_BND2_MEMO)
    return phi2 * sc2, phi2d * sc2


@hot(forceinline=True)
def rbf_estimate(i: int, e1: float, x2: float, eta: float, cp: np.ndarray, cs: np.ndarray) -> float:
    """W_i^T phi(X_i), the RBF estimate of f_i + d_i (eqs. 14-15, 28) at X_i = (e_{i,1}, x_{i,2}), and the eq. 32
    update of W_i (exact discrete solution) in one pass (the weights before the update); 0 with the term off."""
    if cp[F_RBF] == 0.0:
        return 0.0
    n = int(cp[F_NRBF])
    o_w = G_W + i * MAX_NODES
    width, step, decay, gamma = cp[F_WIDTH], cp[F_RSTEP], cp[F_EW + i], cp[F_GAMMA + i]
    return rbf_fused(
        cp, cs, n, e1, x2, F_CENTRES, width, step, F_RMULT, F_RCONST, o_w, eta, decay, gamma, int(cp[F_RMMAX]), G_POW
    )


@hot(forceinline=True)
def channel_law(
    i: int, t: float, track: tuple[float, float, float, float, float], cp: np.ndarray, cs: np.ndarray,
    out: np.ndarray, z1_margin: float,
) -> tuple[float, float, float, float, float, float, float]:
    """Steps 1-7 of the module docstring on channel i, ``track = (x_{i,1}, x_{i,2}, Xi_{i,d}, Xi_{i,d}-dot,
    f_i^known)``: logs z, Phi and xi into ``out`` and adapts W_i (eq. 32). Returns (eta_i, Delta_i, Phi_{i,2},
    alpha_{i,1}, xi_i, q_{i,1}, q_{i,2}) for eq. 37 and :func:`channel_update`. ``z1_margin``:
    :func:`first_barrier`."""
    x1, x2, xd, xd_dot, f_known = track
    q1, q2 = cs[G_Q1 + i], cs[G_Q2 + i]
    e1 = x1 - xd  # step 1 (eqs. 18, 20)
    z1 = e1 - q1
    phi1, phi1d = first_barrier(i, t, e1, z1, z1_margin, cp, cs)  # step 2
    alpha = -cp[F_K1 + i] * e1 + xd_dot + z1 * phi1d / phi1  # step 3 (eq. 24)
    xi, xi_dot = filter_output_at(alpha, cs, G_FS + i * FS_SIZE)  # step 4 (eq. 19)
    e2 = x2 - xi  # step 5
    z2 = e2 - q2
    phi2, phi2d = second_barrier(i, t, z2, cp, cs)
    d1 = max(phi1 * phi1 - z1 * z1, cp[F_BEPS] * phi1 * phi1)
    d2 = max(phi2 * phi2 - z2 * z2, cp[F_BEPS] * phi2 * phi2)
    eta = z2 / d2  # step 6 (eq. 38)
    west = rbf_estimate(i, e1, x2, eta, cp, cs)
    # step 7: intermediate law (eq. 31, corrected cross term)
    k2, kd = cp[F_K2 + i], cp[F_KD + i]
    big_delta = k2 * e2 + cp[F_SIGN] * d2 * z1 / d1 + kd * eta + west + f_known - z2 * phi2d / phi2 - xi_dot
    out[OUT_Z1 + i] = z1
    out[OUT_Z2 + i] = z2
    out[OUT_XI + i] = xi
    out[OUT_PHI1 + i] = phi1
    out[OUT_PHI2 + i] = phi2
    return eta, big_delta, phi2, alpha, xi, q1, q2


@hot(forceinline=True)
def channel_update(i: int, alpha: float, xi: float, q1: float, q2: float, cp: np.ndarray, cs: np.ndarray) -> None:
    """Step 9 for the next sample: q_{i,1} by eq. 25 (exact for its linear part), q_{i,2} by eq. 33 as resolved
    (with the compensation on), and the command filter advanced with alpha_{i,1} held (eq. 19)."""
    if cp[F_COMP] != 0.0:
        a1, k1 = cp[F_EK1 + i], cp[F_K1 + i]
        cs[G_Q1 + i] = a1 * q1 + (1.0 - a1) / k1 * (q2 + xi - alpha)
        cs[G_Q2 + i] = cp[F_EK2 + i] * q2
    filter_advance_at(alpha, cp, F_FP + i * FP_SIZE, cs, G_FS + i * FS_SIZE)


@hot(forceinline=True)
def ftaqc_channel(
    i: int, t: float, track: tuple[float, float, float, float, float], cp: np.ndarray, cs: np.ndarray,
    out: np.ndarray,
) -> float:
    """One channel of the scheme (steps 1-9 of the module docstring, ``track`` as :func:`channel_law`'s);
    returns u_i (eq. 37 with the constant delta_i of Table 2) before quantization."""
    eta, big_delta, _, alpha, xi, q1, q2 = channel_law(i, t, track, cp, cs, out, 0.0)
    u = smoothed_control(eta, cp[F_DELTA + i], big_delta, cp[F_KAPPA])  # step 8 (eqs. 37-38)
    channel_update(i, alpha, xi, q1, q2, cp, cs)
    return u


@hot()
def ftaqc_step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One control sample of ``ftaqc``: position channels, extraction, attitude channels, rotor commands."""
    # the channel index as an int64, not a literal: numba would compile the channel once per literal value
    g_ff = -cp[H_G] if cp[F_GRAV] != 0.0 else 0.0
    ux = ftaqc_channel(np.int64(0), t, (meas[X_X], meas[X_VX], ref[REF_X], ref[REF_VX], 0.0), cp, cs, out)
    uy = ftaqc_channel(np.int64(1), t, (meas[X_Y], meas[X_VY], ref[REF_Y], ref[REF_VY], 0.0), cp, cs, out)
    uz = ftaqc_channel(np.int64(2), t, (meas[X_Z], meas[X_VZ], ref[REF_Z], ref[REF_VZ], g_ff), cp, cs, out)
    u1, phi_d, theta_d, phi_d_dot, theta_d_dot, _, _ = position_stage(ux, uy, uz, ref[REF_PSI], cp, cs, out)
    u4 = ftaqc_channel(np.int64(3), t, (meas[X_PHI], meas[X_PHI_DOT], phi_d, phi_d_dot, 0.0), cp, cs, out)
    u5 = ftaqc_channel(np.int64(4), t, (meas[X_THETA], meas[X_THETA_DOT], theta_d, theta_d_dot, 0.0), cp, cs, out)
    psi = (meas[X_PSI], meas[X_PSI_DOT], ref[REF_PSI], ref[REF_PSI_DOT], 0.0)
    u6 = ftaqc_channel(np.int64(5), t, psi, cp, cs, out)
    attitude_stage(u1, u4, u5, u6, cp, cs, out)


# the channels whose reference is known before the flight: channel -> (axis, state index, rate index, ref index,
# ref-rate index, unit), from the named vectors (blfquad/vectors.py)
_KNOWN = {
    0: ("x", X_X, X_VX, REF_X, REF_VX, "m"),
    1: ("y", X_Y, X_VY, REF_Y, REF_VY, "m"),
    2: ("z", X_Z, X_VZ, REF_Z, REF_VZ, "m"),
    5: ("psi", X_PSI, X_PSI_DOT, REF_PSI, REF_PSI_DOT, "rad"),
}


def check_initial_barrier(cfg: object, gains: FtaqcGains, start: Start) -> None:
    """The preflight of ``ftaqc``: :func:`check_start` with Table 2's k_{i,1}, the packed Phi_{i,2} and every
    known channel's rate."""
    check_start(start, gains.k1, np.ones(6), tuple(_KNOWN))


def check_start(start: Start, k1: Sequence[float], phi2_factor: np.ndarray, rate_channels: Sequence[int]) -> None:
    """The initial errors must be inside the initial barriers, |z_{i,1}(0)| < Phi_{i,1}(0) and |z_{i,2}(0)| <
    Phi_{i,2}(0) (q(0) = 0, so z = e; the filter starts at xi(0) = alpha(0), eq. 19), for the channels whose
    reference is known before the flight (x, y, z, psi); the rate errors on ``rate_channels`` only, against
    Phi_{i,2}(0) times ``phi2_factor[i]``. Raises ConfigError naming the key: eqs. 22 and 29 are undefined
    outside."""
    header, x0, ref = start.header, start.x0, start.ref0
    bp1 = header[H_BND1:H_BND2]
    bp2 = header[H_BND2:H_BSCALE1]
    phi1_0, phi1d_0, _ = boundary_eval(0.0, bp1, boundary_init(bp1))
    phi2_0, _, _ = boundary_eval(0.0, bp2, boundary_init(bp2))
    for i, (axis, ix, iv, ir, ird, unit) in _KNOWN.items():
        sc1 = header[H_BSCALE1 + i]
        phi1, phi1d = sc1 * phi1_0, sc1 * phi1d_0
        phi2 = header[H_BSCALE2 + i] * phi2_factor[i] * phi2_0
        e1 = x0[ix] - ref[ir]
        key = "initial.euler" if axis == "psi" else "initial.position"
        if not abs(e1) < phi1:
            raise ConfigError(
                f"{key}: the initial {axis} error {e1:+.4g} {unit} must be inside the initial barrier "
                f"Phi_{{{i + 1},1}}(0) = {phi1:.4g} {unit} (ftaqc; eq. 22 is undefined outside)"
            )
        if i not in rate_channels:
            continue
        alpha0 = -k1[i] * e1 + ref[ird] + e1 * phi1d / phi1
        z2 = x0[iv] - alpha0
        key = "initial.euler_rates" if axis == "psi" else "initial.velocity"
        if not abs(z2) < phi2:
            gain = abs(k1[i] - phi1d / phi1)  # moving at the reference's rate: |z2| = gain |e1|
            if gain * abs(e1) >= phi2:  # the position is the cause: no start at the reference's rate passes
                pos = "initial.euler" if axis == "psi" else "initial.position"
                raise ConfigError(
                    f"{pos}: the initial {axis} error {e1:+.4g} {unit} is inside Phi_{{{i + 1},1}}(0) = {phi1:.4g} "
                    f"{unit} but asks for the rate alpha_{{{i + 1}}}(0) = {alpha0:+.4g} {unit}/s (eq. 19), and a "
                    f"start at the reference's rate is then outside Phi_{{{i + 1},2}}(0) = {phi2:.4g} {unit}/s: start "
                    f"within {phi2 / gain:.3g} {unit} of the reference (ftaqc; eq. 29 is undefined outside)"
                )
            raise ConfigError(
                f"{key}: the initial {axis} rate error z_{{{i + 1},2}}(0) = {z2:+.4g} {unit}/s must be inside "
                f"Phi_{{{i + 1},2}}(0) = {phi2:.4g} {unit}/s (ftaqc; eq. 29 is undefined outside)"
            )


SPEC = ControllerSpec(
    name="ftaqc",
    summary="the proposed finite-time adaptive quantized BLF controller (Section 3)",
    gains=FtaqcGains,
    pack=pack_ftaqc,
    init=init_ftaqc,
    step=ftaqc_step,
    preflight=check_initial_barrier,
    colour="tab:red",
    barrier=True,
    compile_s=34,
    cache=True,
    params=PARAMS,
    state=STATE,
)
