"""Time-varying barrier boundary ``Phi(t)`` of the BLF (paper section 2.3, eqs. 7-9).

Three kinds share one parameter vector and one state vector (plain ``float64`` arrays, so the
functions can be called from other ``numba.njit`` code):

* ``adjustable`` -- eq. 7 with the online adjustment law of eq. 8. Branch ``k`` is
  ``Phi(t) = (mu0(k) - t/Tc) exp(1 - Tc/(Tc - t)) + mue(k)`` for ``t < Tc`` (absolute time ``t``) and
  ``Phi = mue(m)`` for ``t >= Tc`` (Remark 3). An adjustment started at ``t_k`` blends the old branch into
  the new one over ``[t_k, t_k + dt_k)`` with the polynomial of eq. 7's middle line (Remark 1): a quintic
  (``n = 2``, ``2n + 2 = 6`` coefficients) in the local time ``s = (t - t_k)/dt_k`` that Hermite-matches
  value, first and second derivative of both branches, so ``Phi``, ``Phi_dot`` and ``Phi_ddot`` are
  continuous (``Phi_dot`` enters the control laws, eqs. 24 and 31, and the command-filter input, so
  ``n = 2`` keeps the signal the controller differentiates ``C^1``).
* ``exponential`` -- eq. 9, ``F(t) = (mu0(0) + mue(0) - mue(m)) exp(-alpha t) + mue(m)``, with ``mue(m)``
  given as ``BP_EXPFINAL``.
* ``constant`` -- ``Phi = mu0(0) + mue(0)``.

Every returned value (``Phi`` and its derivatives) is multiplied by ``BP_SCALE`` last. ``mu_star`` and all
``mu`` values are in the unscaled units.

Strengthenings of eq. 8 (documented in ``docs/boundary.md``): an adjustment is accepted only if, besides
the printed conditions, (i) ``t > 0`` (eq. 7 states ``t_k > 0``), (ii) the new branch stays above ``mu_star``
everywhere, ``mue' - dip_bound(mu0') > mu_star``, and (iii) a rigorous lower bound of the transition
quintic over ``s in [0, 1]`` (Bernstein coefficients on 16 sub-intervals) is ``> mu_star``. Hence
``Phi >= boundary_floor(bp)`` for all ``t``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout

PARAMS = Layout(
    "BP_",
    0,
    [
        ("KIND", 1, "0.0 adjustable (eqs. 7-8), 1.0 exponential (eq. 9), 2.0 constant [1]"),
        ("TC", 1, "settling time T_c [s]"),
        ("MU0", 1, "mu_0(0) [the channel's unit, unscaled]"),
        ("MUE", 1, "mu_e(0) [the channel's unit, unscaled]"),
        ("L", 1, "l_i > 1, trigger l |z| < Phi(t)  (eq. 8) [1]"),
        ("LMU0", 1, "l_mu0 in (0, 1)  (eq. 8) [1]"),
        ("LMUE", 1, "l_mue in (0, 1)  (eq. 8) [1]"),
        ("A", 1, "a > 1: adjust only if t_k + a dt_k < T_c  (eq. 8) [1]"),
        ("DT", 1, "dt_k > 0, transition duration [s]  (eq. 7)"),
        ("MUSTAR", 1, "mu* > 0, floor of mu_e  (eq. 8) [the channel's unit, unscaled]"),
        ("ADAPT", 1, "1.0 adjust online per eq. 8; 0.0 never adjust [1]"),
        ("ALPHA", 1, "alpha of eq. 9 [1/s]"),
        ("EXPFINAL", 1, "mu_e(m) used by eq. 9 [the channel's unit, unscaled]"),
        ("SCALE", 1, "multiplies Phi, Phi_dot, Phi_ddot [1]"),
    ],
    size="BP_SIZE",
)
(
    BP_KIND, BP_TC, BP_MU0, BP_MUE, BP_L, BP_LMU0, BP_LMUE, BP_A, BP_DT, BP_MUSTAR, BP_ADAPT, BP_ALPHA, BP_EXPFINAL,
    BP_SCALE, BP_SIZE
) = PARAMS.offsets()
PARAMS.check(globals())

KIND_ADJUSTABLE = 0.0
KIND_EXPONENTIAL = 1.0
KIND_CONSTANT = 2.0
_KINDS = {"adjustable": KIND_ADJUSTABLE, "exponential": KIND_EXPONENTIAL, "constant": KIND_CONSTANT}

STATE = Layout(
    "BS_",
    0,
    [
        ("MU0", 1, "current mu_0(k) (the branch being entered while in a transition) [the channel's unit, unscaled]"),
        ("MUE", 1, "current mu_e(k) [the channel's unit, unscaled]"),
        ("M", 1, "number of adjustments started so far, m [1]"),
        ("INTRANS", 1, "1.0 while t_k <= t < t_k + dt_k of the latest adjustment (cleared by boundary_step) [1]"),
        ("TK", 1, "start time t_k of the latest adjustment [s]"),
        ("C0", 6, "BS_C0 .. BS_C0 + 5: quintic coefficients c_0..c_5 in s = (t - t_k)/dt_k (unscaled) [the channel's "
         "unit, unscaled]"),
        ("MU0_OLD", 1, "mu_0(k-1), the branch being left [the channel's unit, unscaled]"),
        ("MUE_OLD", 1, "mu_e(k-1) [the channel's unit, unscaled]"),
        ("DTK", 1, "dt_k used by the latest transition [s]"),
        ("NREFUSED", 1, "count of steps where eq. 8 as printed would adjust but the floor strengthening refused "
         "[samples]"),
        ("SCRATCH", 12, "12 scratch slots (candidate coefficients, Bernstein work) so the hot path never allocates "
         "[mixed]"),
    ],
    size="BS_SIZE",
)
(
    BS_MU0, BS_MUE, BS_M, BS_INTRANS, BS_TK, BS_C0, BS_MU0_OLD, BS_MUE_OLD, BS_DTK, BS_NREFUSED, BS_SCRATCH, BS_SIZE
) = STATE.offsets()
STATE.check(globals())

TRANSITION_DEGREE = 5  # 2n + 1 with n = 2
_NPIECES = 16  # sub-intervals for the Bernstein lower bound of the transition quintic


def boundary_params(
    *,
    kind: str = "adjustable",
    Tc: float = 3.0,
    mu0: float = 0.8,
    mue: float = 0.7,
    l: float = 1.1,
    l_mu0: float = 0.8,
    l_mue: float = 0.8,
    a: float = 2.0,
    dt_k: float = 0.3,
    mu_star: float = 0.1,
    adapt: bool = True,
    alpha: float = 1.5,
    exp_final: float = 0.25,
    scale: float = 1.0,
) -> np.ndarray:
    """Pack the boundary parameters of eqs. 7-9 into a ``float64`` vector of length ``BP_SIZE``.

    Defaults: ``Tc, mu0, mue, l, l_mu0, l_mue`` from Table 2; ``a = 2``, ``dt_k = 0.3 s``, ``mu_star = 0.1``
    (eq. 8 leaves them open; 0.3 s worked in a trial where 0.1 s diverged); ``alpha = 1.5`` and
    ``exp_final = 0.25`` for eq. 9 (Figure 2 gives no values). Only basic checks are made.
    """
    if kind not in _KINDS:
        raise ValueError(f"kind must be one of {sorted(_KINDS)}, got {kind!r}")
    if not Tc > 0.0:
        raise ValueError("Tc must be > 0")
    if not dt_k > 0.0:
        raise ValueError("dt_k must be > 0")
    if not scale > 0.0:
        raise ValueError("scale must be > 0")
    bp = np.zeros(BP_SIZE, dtype=np.float64)
    bp[BP_KIND] = _KINDS[kind]
    bp[BP_TC] = Tc
    bp[BP_MU0] = mu0
    bp[BP_MUE] = mue
    bp[BP_L] = l
    bp[BP_LMU0] = l_mu0
    bp[BP_LMUE] = l_mue
    bp[BP_A] = a
    bp[BP_DT] = dt_k
    bp[BP_MUSTAR] = mu_star
    bp[BP_ADAPT] = 1.0 if adapt else 0.0
    bp[BP_ALPHA] = alpha
    bp[BP_EXPFINAL] = exp_final
    bp[BP_SCALE] = scale
    return bp


@numba.njit(cache=True, error_model="numpy")
def boundary_init(bp: np.ndarray) -> np.ndarray:
    """Fresh state vector (length ``BS_SIZE``): branch 0 of eq. 7, ``m = 0``, no transition."""
    bs = np.zeros(BS_SIZE, dtype=np.float64)
    bs[BS_MU0] = bp[BP_MU0]
    bs[BS_MUE] = bp[BP_MUE]
    bs[BS_MU0_OLD] = bp[BP_MU0]
    bs[BS_MUE_OLD] = bp[BP_MUE]
    bs[BS_DTK] = bp[BP_DT]
    return bs


@hot()
def branch_eval(t: float, mu0: float, mue: float, Tc: float) -> tuple[float, float, float]:
    """One branch of eq. 7 and its exact first and second time derivatives (unscaled).

    ``Phi = h E + mue`` with ``h = mu0 - t/Tc``, ``E = exp(1 - Tc/(Tc - t))``; with ``g' = -Tc/(Tc - t)^2``
    and ``g'' = -2 Tc/(Tc - t)^3``: ``Phi' = -E/Tc + h E g'``, ``Phi'' = -2 E g'/Tc + h E (g'^2 + g'')``.
    For ``t >= Tc`` (Remark 3) and wherever ``E`` underflows to 0 (``Tc - t < Tc/745``, long before
    ``g''`` could overflow) the exact limits ``(mue, 0, 0)`` are returned.
    """
    if t >= Tc:
        return mue, 0.0, 0.0
    w = Tc - t
    E = math.exp(1.0 - Tc / w)
    if E == 0.0:
        return mue, 0.0, 0.0
    h = mu0 - t / Tc
    g1 = -Tc / (w * w)
    g2 = -2.0 * Tc / (w * w * w)
    phi = h * E + mue
    phid = -E / Tc + h * E * g1
    phidd = -2.0 * E * g1 / Tc + h * E * (g1 * g1 + g2)
    return phi, phid, phidd


@hot()
def dip_bound(mu0: float) -> float:
    """Largest dip of an eq. 7 branch below its ``mue``: ``max_{u in [0,1)} (u - mu0) exp(1 - 1/(1 - u))``.

    With ``w = 1 - u`` and ``c = 1 - mu0`` the function is ``(c - w) exp(1 - 1/w)``; stationarity gives
    ``w^2 + w - c = 0``, so ``w* = (-1 + sqrt(1 + 4c))/2`` and the dip is ``w*^2 exp(1 - 1/w*)``. For
    ``mu0 >= 1`` the factor is never positive on the domain and the dip is 0.
    """
    c = 1.0 - mu0
    if c <= 0.0:
        return 0.0
    w = 0.5 * (-1.0 + math.sqrt(1.0 + 4.0 * c))
    return w * w * math.exp(1.0 - 1.0 / w)


@hot()
def transition_coeffs_into(
    y0: float, y0d: float, y0dd: float, y1: float, y1d: float, y1dd: float, dt: float, c: np.ndarray
) -> None:
    """Coefficients ``c_0..c_5`` of the eq. 7 transition quintic in ``s = (t - t_k)/dt`` (Remark 1).

    Hermite conditions (``n = 2``): ``P(0) = y0, P'(0) = dt y0d, P''(0) = dt^2 y0dd`` (old branch at ``t_k``)
    and ``P(1) = y1, P'(1) = dt y1d, P''(1) = dt^2 y1dd`` (new branch at ``t_k + dt``); time derivatives are
    ``P'(s)/dt`` and ``P''(s)/dt^2``. Written into ``c[0:6]`` (no allocation).
    """
    c[0] = y0
    c[1] = dt * y0d
    c[2] = 0.5 * dt * dt * y0dd
    r0 = y1 - (c[0] + c[1] + c[2])
    r1 = dt * y1d - (c[1] + 2.0 * c[2])
    r2 = dt * dt * y1dd - 2.0 * c[2]
    c[3] = 10.0 * r0 - 4.0 * r1 + 0.5 * r2
    c[4] = -15.0 * r0 + 7.0 * r1 - r2
    c[5] = 6.0 * r0 - 3.0 * r1 + 0.5 * r2


@numba.njit(cache=True, error_model="numpy")
def transition_coeffs(y0: float, y0d: float, y0dd: float, y1: float, y1d: float, y1dd: float, dt: float) -> np.ndarray:
    """Coefficients ``c_0..c_5`` of the eq. 7 transition quintic (see :func:`transition_coeffs_into`)."""
    c = np.zeros(6, dtype=np.float64)
    transition_coeffs_into(y0, y0d, y0dd, y1, y1d, y1dd, dt, c)
    return c


@hot()
def _quintic_eval(c: np.ndarray, s: float) -> tuple[float, float, float]:
    """``P(s), P'(s), P''(s)`` of ``sum c_j s^j`` (Horner)."""
    p = c[5]
    dp = 5.0 * c[5]
    ddp = 20.0 * c[5]
    p = p * s + c[4]
    dp = dp * s + 4.0 * c[4]
    ddp = ddp * s + 12.0 * c[4]
    p = p * s + c[3]
    dp = dp * s + 3.0 * c[3]
    ddp = ddp * s + 6.0 * c[3]
    p = p * s + c[2]
    dp = dp * s + 2.0 * c[2]
    ddp = ddp * s + 2.0 * c[2]
    p = p * s + c[1]
    dp = dp * s + c[1]
    p = p * s + c[0]
    return p, dp, ddp


_BINOM = np.array(
    [
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [1.0, 2.0, 1.0, 0.0, 0.0, 0.0],
        [1.0, 3.0, 3.0, 1.0, 0.0, 0.0],
        [1.0, 4.0, 6.0, 4.0, 1.0, 0.0],
        [1.0, 5.0, 10.0, 10.0, 5.0, 1.0],
    ]
)


@numba.njit(cache=True, error_model="numpy")
def transition_min_bound(c: np.ndarray) -> float:
    """Rigorous lower bound of the quintic ``sum c_j s^j`` over ``s in [0, 1]`` (see
    :func:`transition_min_bound_into`)."""
    return transition_min_bound_into(c, np.zeros(6))


@hot()
def transition_min_bound_into(c: np.ndarray, q: np.ndarray) -> float:
    """Rigorous lower bound of the quintic ``sum c_j s^j`` over ``s in [0, 1]``.

    On each of 16 equal sub-intervals the polynomial is re-expanded in the Bernstein basis; by the convex
    hull property its values there are ``>=`` the smallest Bernstein coefficient. The bound is exact at the
    sub-interval ends and is below the true minimum by ``O(16^-2 max|P''|)``. ``q`` is a 6-slot scratch.
    """
    binom = _BINOM
    h = 1.0 / _NPIECES
    lo = np.inf
    for piece in range(_NPIECES):
        a0 = piece * h
        # Taylor coefficients at a0, scaled to the piece: q_i = h^i sum_{k>=i} C(k,i) c_k a0^(k-i)
        hi = 1.0
        for i in range(6):
            acc = 0.0
            ap = 1.0
            for k in range(i, 6):
                acc += binom[k, i] * c[k] * ap
                ap *= a0
            q[i] = acc * hi
            hi *= h
        # Bernstein coefficients b_r = sum_{i<=r} C(r,i)/C(5,i) q_i
        for r in range(6):
            b = 0.0
            for i in range(r + 1):
                b += binom[r, i] / binom[5, i] * q[i]
            if b < lo:
                lo = b
    return lo


@hot()
def _adjustable_eval(t: float, bp: np.ndarray, bs: np.ndarray) -> tuple[float, float, float]:
    """Unscaled eq. 7 at ``t`` from the state (old branch before ``t_k``, quintic, then current branch)."""
    Tc = bp[BP_TC]
    if bs[BS_INTRANS] != 0.0:
        tk = bs[BS_TK]
        dtk = bs[BS_DTK]
        if t < tk:
            return branch_eval(t, bs[BS_MU0_OLD], bs[BS_MUE_OLD], Tc)
        if t < tk + dtk:
            s = (t - tk) / dtk
            p, dp, ddp = _quintic_eval(bs[BS_C0 : BS_C0 + 6], s)
            return p, dp / dtk, ddp / (dtk * dtk)
    return branch_eval(t, bs[BS_MU0], bs[BS_MUE], Tc)


@hot()
def boundary_eval(t: float, bp: np.ndarray, bs: np.ndarray) -> tuple[float, float, float]:
    """``(Phi, Phi_dot, Phi_ddot)`` at ``t`` for the current state; never adjusts (eqs. 7, 9, constant)."""
    kind = bp[BP_KIND]
    scale = bp[BP_SCALE]
    if kind == KIND_ADJUSTABLE:
        phi, phid, phidd = _adjustable_eval(t, bp, bs)
    elif kind == KIND_EXPONENTIAL:
        alpha = bp[BP_ALPHA]
        fin = bp[BP_EXPFINAL]
        amp = (bp[BP_MU0] + bp[BP_MUE] - fin) * math.exp(-alpha * t)
        phi = amp + fin
        phid = -alpha * amp
        phidd = alpha * alpha * amp
    else:
        phi = bp[BP_MU0] + bp[BP_MUE]
        phid = 0.0
        phidd = 0.0
    return scale * phi, scale * phid, scale * phidd


@hot(inline="always")
def boundary_step(t: float, z_abs: float, bp: np.ndarray, bs: np.ndarray) -> tuple[float, float]:
    """``(Phi, Phi_dot)`` at ``t``, then the adjustment law of eq. 8 (``bs`` updated in place).

    After ``T_c`` with no transition running, ``Phi = mu_e(m)`` and no adjustment is possible (Remark 3, and
    ``t_k + a dt_k < T_c`` fails); that case and the constant and exponential kinds return at once, inlined
    into the caller; everything else is :func:`boundary_update`.
    """
    return boundary_step_at(t, z_abs, bp, 0, bs, 0)


@hot(inline="always")
def boundary_step_at(t: float, z_abs: float, p: np.ndarray, o_bp: int, s: np.ndarray, o_bs: int) -> tuple[float, float]:
    """:func:`boundary_step` with the parameters at ``p[o_bp:]`` and the state at ``s[o_bs:]`` (the hot loop keeps
    every channel's boundary in one array and reads it in place; slices are made only for an adjustment)."""
    kind = p[o_bp + BP_KIND]
    scale = p[o_bp + BP_SCALE]
    if kind == KIND_ADJUSTABLE and s[o_bs + BS_INTRANS] == 0.0 and t >= p[o_bp + BP_TC]:
        return scale * s[o_bs + BS_MUE], 0.0
    if kind == KIND_CONSTANT:  # as boundary_eval, inlined
        return scale * (p[o_bp + BP_MU0] + p[o_bp + BP_MUE]), scale * 0.0
    if kind == KIND_EXPONENTIAL:
        fin = p[o_bp + BP_EXPFINAL]
        alpha = p[o_bp + BP_ALPHA]
        amp = (p[o_bp + BP_MU0] + p[o_bp + BP_MUE] - fin) * math.exp(-alpha * t)
        return scale * (amp + fin), scale * (-alpha * amp)
    return boundary_update(t, z_abs, p[o_bp : o_bp + BP_SIZE], s[o_bs : o_bs + BS_SIZE])


MEMO = Layout(  # the shared evaluation of a boundary that never adjusts (boundary_step_shared)
    "MEMO_",
    0,
    [
        ("T", 1, "the time it was evaluated at [s] (-inf: none yet)"),
        ("PHI", 1, "Phi there, unscaled [the channel's unit / its scale]"),
        ("PHI_DOT", 1, "Phi_dot there, unscaled [the same / s]"),
    ],
    size="MEMO_SIZE",
)
(MEMO_T, MEMO_PHI, MEMO_PHI_DOT, MEMO_SIZE) = MEMO.offsets()
MEMO.check(globals())


@hot(inline="always")
def boundary_step_shared(
    t: float, z_abs: float, p: np.ndarray, o_bp: int, s: np.ndarray, o_bs: int, o_memo: int
) -> tuple[float, float]:
    """:func:`boundary_step_at` for one of several channels that share the parameters at ``p[o_bp:]``. A boundary
    that never adjusts (``BP_ADAPT = 0``) has, on every channel, the state it started with, so ``(Phi,
    Phi_dot)`` depend on t alone: the first channel to ask at t evaluates them, the others read them back from
    the memo ``s[o_memo:o_memo + MEMO_SIZE]`` (the same values, bit for bit). A boundary that adjusts is each
    channel's own."""
    if p[o_bp + BP_ADAPT] != 0.0:
        return boundary_step_at(t, z_abs, p, o_bp, s, o_bs)
    if s[o_memo + MEMO_T] == t:
        return s[o_memo + MEMO_PHI], s[o_memo + MEMO_PHI_DOT]
    phi, phid = boundary_step_at(t, z_abs, p, o_bp, s, o_bs)
    s[o_memo + MEMO_T] = t
    s[o_memo + MEMO_PHI] = phi
    s[o_memo + MEMO_PHI_DOT] = phid
    return phi, phid


# out of line on purpose (the slow path): forceinline=False is explicit, else a forceinline caller that
# compiles it first would hand it its flag (numba inherits unset flags from the caller being compiled)
@hot(forceinline=False)
def boundary_update(t: float, z_abs: float, bp: np.ndarray, bs: np.ndarray) -> tuple[float, float]:
    """``(Phi, Phi_dot)`` at ``t``, then the adjustment law of eq. 8 (``bs`` updated in place).

    A finished transition (``t >= t_k + dt_k``) is closed first. Then, for the adjustable kind with adaptation
    on and no transition in progress, a new adjustment starts at ``t_k = t`` when (eq. 8) ``l |z| < Phi(t)``,
    ``t + a dt_k < Tc`` and ``mu0' > mue' > mu_star`` with ``mu0' = l_mu0 mu0``, ``mue' = l_mue mue``, and
    (strengthenings) ``t > 0``, ``mue' - dip_bound(mu0') > mu_star`` and ``transition_min_bound > mu_star``.
    The trigger is level-sensitive: it may fire again as soon as the previous transition has ended. The
    returned values are those before the update; the quintic reproduces them at ``s = 0``.
    """
    if bs[BS_INTRANS] != 0.0 and t >= bs[BS_TK] + bs[BS_DTK]:
        bs[BS_INTRANS] = 0.0
    phi, phid, _ = boundary_eval(t, bp, bs)
    if bp[BP_KIND] != KIND_ADJUSTABLE or bp[BP_ADAPT] == 0.0 or bs[BS_INTRANS] != 0.0:
        return phi, phid
    Tc = bp[BP_TC]
    dtk = bp[BP_DT]
    mu_star = bp[BP_MUSTAR]
    if not (t > 0.0 and bp[BP_L] * z_abs < phi and t + bp[BP_A] * dtk < Tc):
        return phi, phid
    mu0 = bs[BS_MU0]
    mue = bs[BS_MUE]
    mu0n = bp[BP_LMU0] * mu0
    muen = bp[BP_LMUE] * mue
    if not (mu0n > muen and muen > mu_star):
        return phi, phid
    if not (muen - dip_bound(mu0n) > mu_star):
        bs[BS_NREFUSED] += 1.0
        return phi, phid
    y0, y0d, y0dd = branch_eval(t, mu0, mue, Tc)
    y1, y1d, y1dd = branch_eval(t + dtk, mu0n, muen, Tc)
    c = bs[BS_SCRATCH : BS_SCRATCH + 6]
    transition_coeffs_into(y0, y0d, y0dd, y1, y1d, y1dd, dtk, c)
    if not (transition_min_bound_into(c, bs[BS_SCRATCH + 6 : BS_SCRATCH + 12]) > mu_star):
        bs[BS_NREFUSED] += 1.0
        return phi, phid
    bs[BS_MU0_OLD] = mu0
    bs[BS_MUE_OLD] = mue
    bs[BS_MU0] = mu0n
    bs[BS_MUE] = muen
    bs[BS_TK] = t
    bs[BS_DTK] = dtk
    for j in range(6):
        bs[BS_C0 + j] = c[j]
    bs[BS_INTRANS] = 1.0
    bs[BS_M] += 1.0
    return phi, phid


def boundary_floor(bp: np.ndarray) -> float:
    """Lower bound of ``Phi(t)`` over all ``t >= 0`` allowed by ``bp`` (tests check it numerically).

    * adjustable: first branch ``>= mue(0) - dip_bound(mu0(0))`` (its ``t >= Tc`` value ``mue(0)`` too);
      with adaptation on, every later branch, transition and final value is ``> mu_star`` by the floor
      strengthening of eq. 8, so the bound is ``min(mue(0) - dip_bound(mu0(0)), mu_star)``.
    * exponential (eq. 9): monotone between ``mu0 + mue`` and ``exp_final`` (``alpha >= 0``).
    * constant: ``mu0 + mue``.

    Multiplied by ``BP_SCALE``. It is not guaranteed positive: bad parameters give a non-positive floor.
    """
    kind = bp[BP_KIND]
    scale = float(bp[BP_SCALE])
    start = float(bp[BP_MU0] + bp[BP_MUE])
    if kind == KIND_ADJUSTABLE:
        lo = float(bp[BP_MUE]) - float(dip_bound(float(bp[BP_MU0])))
        if bp[BP_ADAPT] != 0.0:
            lo = min(lo, float(bp[BP_MUSTAR]))
        return scale * lo
    if kind == KIND_EXPONENTIAL:
        return scale * min(start, float(bp[BP_EXPFINAL]))
    return scale * start
