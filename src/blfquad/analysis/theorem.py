"""Theorem 1 in numbers: the Lyapunov function along an ``ftaqc`` flight and the constants of eqs. 52-58.

Theorem 1 concludes semi-global practical finite-time stability from V-dot <= -c V^beta + Y (eq. 55), with
c = min{2 k_{i,1}, 2 k_{i,2}, gamma_i} (eq. 56), Y = delta_i + u_min^2/(4 k_{i,d}) + gamma_i W*^T W*/2
+ (k_{i,1} + k_{i,2} + gamma_i/2) lambda_1 lambda_3 (eq. 57) and the settling time T_r of eq. 58 (Lemma 1,
eq. 11). Per channel i the Lyapunov function is eq. 29 (with eq. 22), in the corrected barrier form of
docs/derivation.md:

    V_i = 1/2 log Phi_{i,1}^2/(Phi_{i,1}^2 - z_{i,1}^2) + 1/2 log Phi_{i,2}^2/(Phi_{i,2}^2 - z_{i,2}^2)
          + W~_i^T W~_i / (2 chi_i),      W~_i = W*_i - W^_i.

The compensation signals q_{i,1}, q_{i,2} have no term of their own in eq. 29: the proof puts them into V through
the compensated errors z = e - q of eq. 20, and so does this module. W* (eq. 17) is unknown; a stated proxy
stands in for it (:data:`WSTAR_PROXIES`). The weights are not in the engine's log: :func:`fly_with_weights`
flies the Python loop (bit for bit the compiled engine, tests/test_loop.py) and reads W^ from the controller's
state before each sample. docs/theorem1.md says what the numbers mean.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from blfquad.channels import AXES
from blfquad.control import common as cm
from blfquad.control import ftaqc as F

BETAS = tuple(round(0.1 * k, 1) for k in range(1, 10))  # the grid of beta and Gamma in (0, 1)
GAMMAS = BETAS
BETA, GAMMA = 0.5, 0.5  # the paper gives neither; the reading of Table 2 takes both 0.5
WSTAR_PROXIES = ("late-mean", "zero", "largest")
WSTAR_MEANING = {
    "late-mean": "the mean of W^ over the second half of the flight",
    "zero": "W* = 0 (the weight terms of eq. 57 ignored)",
    "largest": "the W^ of the sample where the norm of W^ is largest in the flight",
}
SUPPORTED = ("ftaqc",)
FIG_EVERY = 20  # the comparison system is drawn on every 20th sample


# ---- the constants (pure functions) --------------------------------------------------------------------------------
def lemma3_constant(beta: float) -> float:
    """lambda_1 lambda_3 of eqs. 52-54 as printed: lambda_1 = 1 - beta, lambda_3 = beta^(1 - beta)."""
    return (1.0 - beta) * beta ** (1.0 - beta)


def lemma3_sup(beta: float) -> float:
    """The smallest constant C with x^beta <= C + x for every x >= 0: max_x (x^beta - x) =
    (1 - beta) beta^(beta/(1 - beta)), at x = beta^(1/(1 - beta)). Eq. 52 holds as printed iff
    :func:`lemma3_constant` >= this, i.e. beta >= (3 - sqrt 5)/2 = 0.382."""
    return (1.0 - beta) * beta ** (beta / (1.0 - beta))


def rate_c(k1: Sequence[float], k2: Sequence[float], gamma: Sequence[float]) -> np.ndarray:
    """Eq. 56 as printed, per channel: c_i = min{2 k_{i,1}, 2 k_{i,2}, gamma_i} [1/s]."""
    return np.minimum(np.minimum(2.0 * np.asarray(k1), 2.0 * np.asarray(k2)), np.asarray(gamma, dtype=float))


def rate_c_rederived(
    k1: Sequence[float], k2: Sequence[float], gamma: Sequence[float], chi: Sequence[float], beta: float
) -> np.ndarray:
    """The rate eq. 55's first line gives with eq. 29's own factors: k (log ...)^beta = 2^beta k (1/2 log ...)^beta,
    (gamma/2)(W~^T W~)^beta = (gamma/2)(2 chi)^beta (W~^T W~/(2 chi))^beta, and (a + b + c)^beta <= a^beta + b^beta
    + c^beta, so c_i = min{2^beta k_{i,1}, 2^beta k_{i,2}, (gamma_i/2)(2 chi_i)^beta} (docs/derivation.md: eq. 56
    should involve chi gamma)."""
    s = 2.0**beta
    w = 0.5 * np.asarray(gamma, dtype=float) * (2.0 * np.asarray(chi, dtype=float)) ** beta
    return np.minimum(np.minimum(s * np.asarray(k1), s * np.asarray(k2)), w)


def offset_y(
    delta: Sequence[float],
    u_min: float,
    kd: Sequence[float],
    gamma: Sequence[float],
    k1: Sequence[float],
    k2: Sequence[float],
    wstar_sq: Sequence[float],
    beta: float,
) -> np.ndarray:
    """Eq. 57 per channel: Y_i = delta_i + u_min^2/(4 k_{i,d}) + gamma_i W*_i^T W*_i / 2 + (k_{i,1} + k_{i,2} +
    gamma_i/2) lambda_1 lambda_3 (``wstar_sq`` = W*_i^T W*_i; lambda_1 lambda_3 of :func:`lemma3_constant`)."""
    g = np.asarray(gamma, dtype=float)
    return (
        np.asarray(delta, dtype=float)
        + u_min**2 / (4.0 * np.asarray(kd, dtype=float))
        + 0.5 * g * np.asarray(wstar_sq, dtype=float)
        + (np.asarray(k1) + np.asarray(k2) + 0.5 * g) * lemma3_constant(beta)
    )


def offset_y_linear(
    delta: Sequence[float], u_min: float, kd: Sequence[float], gamma: Sequence[float], wstar_sq: Sequence[float]
) -> np.ndarray:
    """The offset of eq. 45 (corrected) before Lemma 3: delta_i + u_min^2/(4 k_{i,d}) + gamma_i W*^T W*/2."""
    return (
        np.asarray(delta, dtype=float)
        + u_min**2 / (4.0 * np.asarray(kd, dtype=float))
        + 0.5 * np.asarray(gamma, dtype=float) * np.asarray(wstar_sq, dtype=float)
    )


def rate_c_linear(k1: Sequence[float], k2: Sequence[float], gamma: Sequence[float], chi: Sequence[float]) -> np.ndarray:
    """The rate of eq. 45 (corrected) before Lemma 3: V-dot <= -c V + Y with c_i = min{2 k_{i,1}, 2 k_{i,2},
    chi_i gamma_i} (-k z^2/(Phi^2 - z^2) <= -2k (1/2) log Phi^2/(Phi^2 - z^2), -(gamma/2) W~^T W~ = -chi gamma
    W~^T W~/(2 chi))."""
    cg = np.asarray(chi, dtype=float) * np.asarray(gamma, dtype=float)
    return np.minimum(np.minimum(2.0 * np.asarray(k1), 2.0 * np.asarray(k2)), cg)


def residual_level(c: float, y: float, beta: float, gamma_: float) -> float:
    """Lemma 1's residual set {V : V^beta <= Y/((1 - Gamma) c)}: its level (Y/((1 - Gamma) c))^(1/beta)."""
    return (y / ((1.0 - gamma_) * c)) ** (1.0 / beta)


def settling_time(v0: float, c: float, y: float, beta: float, gamma_: float) -> float:
    """Eq. 58 (= eq. 11): T_r = [V(0)^(1-beta) - (Y/((1 - Gamma) c))^((1-beta)/beta)] / ((1 - beta) Gamma c).
    Negative when V(0) already lies in the residual set (then no time is needed)."""
    return (v0 ** (1.0 - beta) - (y / ((1.0 - gamma_) * c)) ** ((1.0 - beta) / beta)) / ((1.0 - beta) * gamma_ * c)


def z_fraction_bound(level: float) -> float:
    """The largest |z|/Phi one barrier term 1/2 log Phi^2/(Phi^2 - z^2) <= ``level`` allows (every term of V is
    >= 0, so V <= level bounds each): sqrt(1 - exp(-2 level))."""
    return math.sqrt(-math.expm1(-2.0 * level))


def barrier_term(z: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Eq. 22 in the corrected form: 1/2 log Phi^2/(Phi^2 - z^2); +inf where |z| >= Phi."""
    r = np.asarray(z, dtype=float) / np.asarray(phi, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = -0.5 * np.log1p(-(r * r))
    return np.where(np.abs(r) < 1.0, v, np.inf)


def weight_term(w_hat: np.ndarray, w_star: np.ndarray, chi: Sequence[float]) -> np.ndarray:
    """Eq. 29's W~^T W~ / (2 chi) per sample and channel; ``w_hat`` (samples, 6, nodes), ``w_star`` (6, nodes)."""
    wt = w_star[None, :, :] - w_hat
    return np.einsum("knj,knj->kn", wt, wt) / (2.0 * np.asarray(chi, dtype=float))[None, :]


def wstar_proxy(t: np.ndarray, w_hat: np.ndarray, kind: str) -> np.ndarray:
    """The stand-in for the unknown W* of eq. 17 (:data:`WSTAR_MEANING`), per channel (6, nodes)."""
    if kind == "zero":
        return np.zeros(w_hat.shape[1:])
    if kind == "late-mean":
        return w_hat[t >= 0.5 * t[-1]].mean(axis=0)
    if kind == "largest":
        k = np.argmax(np.einsum("knj,knj->kn", w_hat, w_hat), axis=0)
        return np.stack([w_hat[k[i], i] for i in range(w_hat.shape[1])])
    raise ValueError(f"W* proxy: one of {', '.join(WSTAR_PROXIES)}, got {kind!r}")


def comparison_solution(t: np.ndarray, v0: float, c: float, y: float, beta: float, substeps: int = 4) -> np.ndarray:
    """The comparison system of eq. 55, v-dot = -c v^beta + Y, v(0) = V(0), by RK4 on ``t``'s grid: V(t) <= v(t)
    wherever eq. 55 holds (the comparison lemma)."""

    def f(v: float) -> float:
        return -c * max(v, 0.0) ** beta + y

    out = np.empty(len(t))
    v = v0
    out[0] = v
    for k in range(1, len(t)):
        h = (t[k] - t[k - 1]) / substeps
        for _ in range(substeps):
            a = f(v)
            b = f(v + 0.5 * h * a)
            cc = f(v + 0.5 * h * b)
            d = f(v + h * cc)
            v += h * (a + 2 * b + 2 * cc + d) / 6.0
        out[k] = v
    return out


CHECK_TOL = 1e-5  # [1/s] the excess below which a sample counts as holding: the trapezoid's O(h^2) error


def inequality_check(
    t: np.ndarray, v: np.ndarray, rhs: np.ndarray, tc: float, switch: np.ndarray, tol: float = CHECK_TOL
) -> dict:
    """Eq. 55 (or eq. 45) on a logged flight, in its integral form over each control interval:
    (V_{k+1} - V_k)/h <= (b_k + b_{k+1})/2, with ``rhs`` = b_k the bound at V_k (the trapezoid of the integral of
    the bound: a V that meets the bound with equality passes to O(h^2), where the plain difference quotient against
    b_k would fail wherever V is convex; an excess up to ``tol`` counts as holding). The fraction of samples
    where it holds, and where it fails: how many, the largest excess, when, how many before the boundary's
    settling time ``tc`` and how many at a quantizer switch (``switch``: the channel's slot sent a new level at
    that sample or the next)."""
    with np.errstate(invalid="ignore"):  # inf - inf where a barrier was left: not finite, left out
        vd = np.diff(v) / np.diff(t)
        bound = 0.5 * (rhs[:-1] + rhs[1:])
    ok_rows = np.isfinite(vd) & np.isfinite(bound)
    fails = ok_rows & (vd > bound + tol)
    n = int(ok_rows.sum())
    doc = {
        "samples": n,
        "tolerance": tol,
        "holds_fraction": float(1.0 - fails.sum() / n) if n else None,
        "fails": int(fails.sum()),
        "fails_before_tc": int((fails & (t[:-1] < tc)).sum()),
        "fails_at_quantizer_switch": int((fails & (switch[:-1] | switch[1:])).sum()),
        "worst_excess": None,
        "worst_at_s": None,
        "first_fail_s": None,
        "last_fail_s": None,
    }
    if fails.any():
        with np.errstate(invalid="ignore"):
            excess = np.where(fails, vd - bound, -np.inf)
        k = int(np.argmax(excess))
        idx = np.flatnonzero(fails)
        doc.update(
            worst_excess=float(excess[k]),
            worst_at_s=float(t[k]),
            first_fail_s=float(t[idx[0]]),
            last_fail_s=float(t[idx[-1]]),
        )
    return doc


def entry_times(t: np.ndarray, v: np.ndarray, level: float) -> tuple[float | None, float | None]:
    """(the first time V <= level, the time from which V stays <= level to the end); None when never."""
    inside = v <= level
    if not inside.any():
        return None, None
    first = float(t[np.argmax(inside)])
    if inside.all():
        return first, float(t[0])
    last_out = int(np.flatnonzero(~inside)[-1])
    return first, (float(t[last_out + 1]) if last_out + 1 < len(t) else None)


def finite_time_scalar(z0: float, k: float, alpha: float, eps: float) -> dict:
    """The comparison the docs make, on one error: z-dot = -k z (exponential; reaches eps |z0| after
    ln(1/eps)/k, never 0) against the finite-time law z-dot = -k |z|^alpha sgn z, alpha in (0, 1), which reaches
    z = 0 exactly at T = |z0|^(1-alpha)/(k (1-alpha)) (V = z^2/2 gives V-dot = -k 2^((1+alpha)/2) V^((1+alpha)/2),
    Bhat and Bernstein 2000, Theorem 4.2; the same T with the settling-time estimate V(0)^(1-a)/(c (1-a)),
    no Lemma 3 and no offset)."""
    return {
        "z0": z0,
        "k": k,
        "alpha": alpha,
        "exponential_time_to_eps_s": math.log(1.0 / eps) / k,
        "eps": eps,
        "finite_time_settling_s": abs(z0) ** (1.0 - alpha) / (k * (1.0 - alpha)),
    }


# ---- the flight -----------------------------------------------------------------------------------------------------
@dataclass
class Flight:
    """An ftaqc flight with what the theorem needs beyond the engine's log: ``w_hat`` (samples, 6, nodes) the
    weights W^ each sample used (before its eq. 32 update), ``sent`` (samples, 6) whether a quantizer slot sent a
    new level at that sample."""

    result: object  # simulation.result.Result
    w_hat: np.ndarray
    sent: np.ndarray


def fly_with_weights(cfg, gains) -> Flight:
    """Fly ``cfg`` with ftaqc on the Python loop (the native plant: bit for bit the compiled engine), reading
    W^ from the controller state before each sample and the quantizer's sends after it."""
    from blfquad.simulation.build import pack
    from blfquad.simulation.loop import compiled_law, fly
    from blfquad.simulation.runner import assemble, backend, resolved_config

    plant_of, cfg = backend(cfg)
    p = pack(cfg, "ftaqc", gains)
    nodes = int(p.cp[F.F_NRBF])
    w_hat = np.zeros((p.n_ctrl, 6, nodes))
    sent = np.zeros((p.n_ctrl, 6), dtype=bool)
    step = compiled_law(p.cid, p.cp, p.cs)
    w_of = p.cs[F.G_W : F.G_W + 6 * F.MAX_NODES].reshape(6, F.MAX_NODES)  # a view: the live weights
    k = [0]

    def law(t: float, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        w_hat[k[0]] = w_of[:, :nodes]
        step(t, meas, ref, out)
        sent[k[0]] = p.cs[cm.S_SENT : cm.S_SENT + 6] != 0.0
        k[0] += 1

    plant = plant_of(p)
    from blfquad.simulation import engine as en

    summary, logarr, wall, _ = fly(plant, law, p, True)
    res = assemble(
        cfg,
        "ftaqc",
        resolved_config(cfg, "ftaqc", gains),
        summary,
        logarr,
        en.transmissions(summary),
        wall,
        dict(plant.info),
    )
    n = len(res.log)
    return Flight(result=res, w_hat=w_hat[:n], sent=sent[:n])


def lyapunov(log: np.ndarray, w_hat: np.ndarray, w_star: np.ndarray, chi: Sequence[float]) -> dict[str, np.ndarray]:
    """V_i(t) of eq. 29 per channel from the engine's log (z_{i,1}, z_{i,2}, Phi_{i,1}, Phi_{i,2}) and the weights:
    ``barrier1``, ``barrier2``, ``weights`` and their sum ``V`` (samples, 6)."""
    from blfquad.simulation.engine import L_OUT

    o = L_OUT
    b1 = barrier_term(log[:, o + cm.OUT_Z1 : o + cm.OUT_Z1 + 6], log[:, o + cm.OUT_PHI1 : o + cm.OUT_PHI1 + 6])
    b2 = barrier_term(log[:, o + cm.OUT_Z2 : o + cm.OUT_Z2 + 6], log[:, o + cm.OUT_PHI2 : o + cm.OUT_PHI2 + 6])
    wt = weight_term(w_hat, w_star, chi)
    return {"barrier1": b1, "barrier2": b2, "weights": wt, "V": b1 + b2 + wt}


# ---- the analysis --------------------------------------------------------------------------------------------------
def quantizer_u_min(cfg) -> float:
    """u_min of eqs. 5, 39 and 57 on the channels: the quantizer's dead zone when it quantizes u_1..u_6 (the
    ``channels`` placement), else 0 (Q(u_i) = u_i on the channels, omega_i = 0)."""
    q = cfg.quantizer
    return float(q.u_min) if q.enabled and q.placement == "channels" else 0.0


def constants(gains, u_min: float, wstar_sq: np.ndarray, beta: float) -> dict[str, np.ndarray]:
    """c (eq. 56), the rederived c, Y (eq. 57) and its four terms, the linear pair of eq. 45, per channel."""
    g = gains
    lam = lemma3_constant(beta)
    return {
        "c": rate_c(g.k1, g.k2, g.gamma),
        "c_rederived": rate_c_rederived(g.k1, g.k2, g.gamma, g.chi, beta),
        "Y": offset_y(g.delta, u_min, g.kd, g.gamma, g.k1, g.k2, wstar_sq, beta),
        "Y_delta": np.asarray(g.delta, dtype=float),
        "Y_quantizer": u_min**2 / (4.0 * np.asarray(g.kd, dtype=float)),
        "Y_weights": 0.5 * np.asarray(g.gamma, dtype=float) * wstar_sq,
        "Y_lemma3": (np.asarray(g.k1) + np.asarray(g.k2) + 0.5 * np.asarray(g.gamma)) * lam,
        "c_linear": rate_c_linear(g.k1, g.k2, g.gamma, g.chi),
        "Y_linear": offset_y_linear(g.delta, u_min, g.kd, g.gamma, wstar_sq),
    }


def _per(values, fmt=float) -> dict:
    return {a: (None if v is None else fmt(v)) for a, v in zip(AXES, values, strict=True)}


def _max_ratio(log: np.ndarray, oz: int, ophi: int) -> np.ndarray:
    from blfquad.simulation.engine import L_OUT

    return np.max(np.abs(log[:, L_OUT + oz : L_OUT + oz + 6] / log[:, L_OUT + ophi : L_OUT + ophi + 6]), axis=0)


RAW_REF = {"x": "x_ref", "y": "y_ref", "z": "z_ref", "phi": "phi_d", "theta": "theta_d", "psi": "psi_ref"}


def raw_e1_ratio(res, n: int) -> np.ndarray:
    """max |e_{i,1}|/Phi_{i,1} over the first ``n`` samples, with the raw error of the true state e_{i,1} =
    x_{i,1} - Xi_{i,d} (roll and pitch against the filtered extracted references), not the compensated z of eq. 20."""
    return np.array(
        [np.max(np.abs((res.column(a) - res.column(RAW_REF[a]))[:n] / res.column(f"Phi1_{a}")[:n])) for a in AXES]
    )


def analyse(
    cfg, gains, flight: Flight, beta: float = BETA, gamma_: float = GAMMA, proxy: str = "late-mean"
) -> tuple[dict, dict]:
    """theorem1.json's document and the series of its figure, for one flight (:func:`fly_with_weights`). V is
    defined only inside the barriers (eqs. 22, 29): a flight that leaves one is analysed up to that sample
    (``barrier_left_at_s``), the samples after it are not the theorem's."""
    from blfquad.errors import ConfigError
    from blfquad.simulation.engine import L_OUT

    res = flight.result
    inside = np.isfinite(lyapunov(res.log, flight.w_hat, np.zeros(flight.w_hat.shape[1:]), gains.chi)["V"]).all(1)
    n = len(inside) if inside.all() else int(np.argmin(inside))
    if n < 2:
        raise ConfigError(f"{res.scenario}: the flight left a barrier at its first sample; V (eq. 29) is undefined")
    left_at = None if n == len(inside) else float(res.log[n, 0])
    log, w_hat, sent = res.log[:n], flight.w_hat[:n], flight.sent[:n]
    t = log[:, 0]
    u_min = quantizer_u_min(cfg)
    tc = float(cfg.boundary.tc_s)
    w_star = wstar_proxy(t, w_hat, proxy)
    wsq = np.einsum("nj,nj->n", w_star, w_star)
    ly = lyapunov(log, w_hat, w_star, gains.chi)
    v = ly["V"]
    k = constants(gains, u_min, wsq, beta)
    c, y = k["c"], k["Y"]
    v0 = v[0]
    level = np.array([residual_level(c[i], y[i], beta, gamma_) for i in range(6)])
    tr = np.array([settling_time(v0[i], c[i], y[i], beta, gamma_) for i in range(6)])
    grid = {"beta": list(BETAS), "Gamma": list(GAMMAS)}
    tr_grid, bound_grid = {}, {}
    for i, a in enumerate(AXES):
        rows_t, rows_b = [], []
        for b in BETAS:
            yb = offset_y(gains.delta, u_min, gains.kd, gains.gamma, gains.k1, gains.k2, wsq, b)[i]
            rows_t.append([settling_time(v0[i], c[i], yb, b, gm) for gm in GAMMAS])
            rows_b.append([z_fraction_bound(residual_level(c[i], yb, b, gm)) for gm in GAMMAS])
        tr_grid[a], bound_grid[a] = rows_t, rows_b
    z1r = _max_ratio(log, cm.OUT_Z1, cm.OUT_PHI1)
    z1_max = np.max(np.abs(log[:, L_OUT + cm.OUT_Z1 : L_OUT + cm.OUT_Z1 + 6]), axis=0)
    z2r = _max_ratio(log, cm.OUT_Z2, cm.OUT_PHI2)
    e1r = raw_e1_ratio(res, n)
    rhs = -c[None, :] * np.power(np.maximum(v, 0.0), beta) + y[None, :]
    rhs_lin = -k["c_linear"][None, :] * v + k["Y_linear"][None, :]
    checks = [inequality_check(t, v[:, i], rhs[:, i], tc, sent[:, i]) for i in range(6)]
    checks_lin = [inequality_check(t, v[:, i], rhs_lin[:, i], tc, sent[:, i]) for i in range(6)]
    residual = {}
    for i, a in enumerate(AXES):
        first, stays = entry_times(t, v[:, i], level[i])
        residual[a] = {
            "level": float(level[i]),
            "z_over_phi_bound": z_fraction_bound(level[i]),
            "measured_max_z1_over_phi1": float(z1r[i]),
            "measured_max_z2_over_phi2": float(z2r[i]),
            "measured_max_e1_over_phi1": float(e1r[i]),
            "V_max": float(np.max(v[:, i])) if np.all(np.isfinite(v[:, i])) else None,
            "enters_s": first,
            "stays_from_s": stays,
        }
    sens = {}
    for px in WSTAR_PROXIES:
        ws = wstar_proxy(t, w_hat, px)
        sq = np.einsum("nj,nj->n", ws, ws)
        vv = lyapunov(log, w_hat, ws, gains.chi)["V"]
        yy = offset_y(gains.delta, u_min, gains.kd, gains.gamma, gains.k1, gains.k2, sq, beta)
        rr = -c[None, :] * np.power(np.maximum(vv, 0.0), beta) + yy[None, :]
        sens[px] = {
            a: {
                "w_star_norm": float(math.sqrt(sq[i])),
                "V0": float(vv[0, i]),
                "Y": float(yy[i]),
                "level": residual_level(c[i], yy[i], beta, gamma_),
                "z_over_phi_bound": z_fraction_bound(residual_level(c[i], yy[i], beta, gamma_)),
                "T_r": settling_time(vv[0, i], c[i], yy[i], beta, gamma_),
                "holds_fraction": inequality_check(t, vv[:, i], rr[:, i], tc, sent[:, i])["holds_fraction"],
            }
            for i, a in enumerate(AXES)
        }
    doc = {
        "source": "Theorem 1 of the paper (eqs. 52-58, Lemmas 1 and 3) evaluated on one flight (docs/theorem1.md)",
        "scenario": res.scenario,
        "controller": "ftaqc",
        "status": res.status,
        "duration_s": float(res.log[-1, 0] + (t[1] - t[0])),
        "barrier_left_at_s": left_at,
        "raw_error_left_at_s": res.constraints.get("first_violation_time_s"),
        "analysed_until_s": float(t[-1]),
        "beta": beta,
        "Gamma": gamma_,
        "u_min": u_min,
        "tc_s": tc,
        "w_star": {"proxy": proxy, "meaning": WSTAR_MEANING[proxy], "norm": _per(np.sqrt(wsq))},
        "lambda1_lambda3": {
            "printed": lemma3_constant(beta),
            "sup": lemma3_sup(beta),
            "eq52_holds": lemma3_constant(beta) >= lemma3_sup(beta),
            "by_beta": {
                str(b): {
                    "printed": lemma3_constant(b),
                    "sup": lemma3_sup(b),
                    "eq52_holds": lemma3_constant(b) >= lemma3_sup(b),
                }
                for b in BETAS
            },
        },
        "c": _per(c),
        "c_rederived": _per(k["c_rederived"]),
        "Y": _per(y),
        "Y_terms": {
            a: {key: float(k[f"Y_{key}"][i]) for key in ("delta", "quantizer", "weights", "lemma3")}
            for i, a in enumerate(AXES)
        },
        "V0": _per(v0),
        "T_r": {**grid, "rows": "beta", "columns": "Gamma", "by_channel": tr_grid, "at_beta_Gamma": _per(tr)},
        "residual_set": {**residual, "bound_grid": {**grid, "by_channel": bound_grid}},
        "inequality_holds_fraction": _per([ch["holds_fraction"] for ch in checks]),
        "inequality": dict(zip(AXES, checks, strict=True)),
        "linear_form": {
            "what": "eq. 45 corrected, before Lemma 3: V-dot <= -c V + Y, c = min{2k1, 2k2, chi gamma}",
            "c": _per(k["c_linear"]),
            "Y": _per(k["Y_linear"]),
            "holds_fraction": _per([ch["holds_fraction"] for ch in checks_lin]),
            "check": dict(zip(AXES, checks_lin, strict=True)),
        },
        "w_star_sensitivity": sens,
        "finite_time_comparison": finite_time_scalar(float(z1_max[0]), float(gains.k1[0]), 0.5, 1e-3),
    }
    tk = t[::FIG_EVERY]
    series = {
        "t": t,
        "V": v,
        "level": level,
        "T_r": tr,
        "c": c,
        "Y": y,
        "beta": beta,
        "t_comparison": tk,
        "comparison": np.stack([comparison_solution(tk, v0[i], c[i], y[i], beta) for i in range(6)], axis=1),
    }
    return doc, series


# ---- the command's files ---------------------------------------------------------------------------------------------
def figure(series: dict, doc: dict, path=None):
    """V_i(t) of eq. 29 per channel against the comparison system of eq. 55 (v-dot = -c v^beta + Y from V_i(0)),
    the residual level of Lemma 1 / eq. 58 and T_r (eq. 58) where it is positive."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, v = series["t"], series["V"]
    fig, axs = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True)
    for i, (ax, a) in enumerate(zip(axs.flat, AXES, strict=True)):
        ax.semilogy(t, np.maximum(v[:, i], 1e-12), color="tab:red", lw=0.8, label="$V_i(t)$ (eq. 29)")
        ax.semilogy(
            series["t_comparison"],
            series["comparison"][:, i],
            color="k",
            lw=1.0,
            ls="-.",
            label=r"$\dot v = -c v^\beta + Y$ (eq. 55)",
        )
        ax.axhline(series["level"][i], color="tab:blue", ls="--", lw=1.0, label="residual level (eq. 58)")
        tr = series["T_r"][i]
        if tr > 0:
            ax.axvline(tr, color="tab:green", lw=1.0, label=f"$T_r$ = {tr:.3g} s (eq. 58)")
        else:
            ax.text(
                0.98,
                0.04,
                f"$T_r$ = {tr:.2f} s <= 0: V(0) inside the set",
                transform=ax.transAxes,
                ha="right",
                fontsize=8,
            )
        bound = doc["residual_set"][a]["z_over_phi_bound"]
        meas = doc["residual_set"][a]["measured_max_z1_over_phi1"]
        ax.set_title(
            f"{a}: c = {series['c'][i]:.3g}, Y = {series['Y'][i]:.3g}; |z1|/Phi1 <= {bound:.3f} (flown {meas:.3f})",
            fontsize=9,
        )
        ax.set_ylim(1e-12, max(10.0, 3 * series["level"][i]))
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="center right")
        if i >= 3:
            ax.set_xlabel("t [s]")
    fig.suptitle(
        f"Theorem 1 (eqs. 55-58, Lemma 1) on {doc['scenario']} / ftaqc: V_i(t) against the comparison bound, "
        f"beta = {series['beta']}, Gamma = {doc['Gamma']}, W* = {doc['w_star']['proxy']}",
        fontsize=10,
    )
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def check_controller(name: str) -> None:
    """Only a controller with the paper's Lyapunov structure (eqs. 22, 29: the two barriers of eq. 6, the RBF
    weights of eq. 32) has a Theorem 1 to evaluate; ConfigError with a one-line reason otherwise."""
    from blfquad.control.registry import SPECS
    from blfquad.errors import ConfigError

    if name in SUPPORTED:
        return
    if name == "ftaqc-lag":
        raise ConfigError(
            "--controller ftaqc-lag: its Lyapunov function adds the actuator step (docs/actuator-lag.md), so "
            "Theorem 1's eqs. 55-58 are not its theorem (docs/theorem1.md, section ftaqc-lag); use --controller ftaqc"
        )
    if name in SPECS:
        raise ConfigError(
            f"--controller {name}: has no barrier Lyapunov function of eqs. 22 and 29 (no Phi-barriers, no RBF "
            "weights), so Theorem 1 says nothing about it; only ftaqc is allowed"
        )
    raise ConfigError(f"--controller {name}: Theorem 1 is about ftaqc; only ftaqc is allowed")


def markdown_table(doc: dict) -> list[str]:
    """The per-channel table (reproduce's table3.md and docs/theorem1.md)."""
    rs = doc["residual_set"]
    rows = [
        ("c (eq. 56)", lambda a: f"{doc['c'][a]:.3g}"),
        ("c rederived", lambda a: f"{doc['c_rederived'][a]:.3g}"),
        ("Y (eq. 57)", lambda a: f"{doc['Y'][a]:.3f}"),
        ("of it (k1 + k2 + gamma/2) lambda_1 lambda_3", lambda a: f"{doc['Y_terms'][a]['lemma3']:.3f}"),
        ("V(0)", lambda a: f"{doc['V0'][a]:.3g}"),
        ("max V(t)", lambda a: "inf (a barrier was left)" if rs[a]["V_max"] is None else f"{rs[a]['V_max']:.3g}"),
        ("residual level (Y/((1-Gamma)c))^(1/beta)", lambda a: f"{rs[a]['level']:.3f}"),
        ("bound on abs(z1)/Phi1 from it", lambda a: f"{rs[a]['z_over_phi_bound']:.4f}"),
        ("flown max abs(z1)/Phi1", lambda a: f"{rs[a]['measured_max_z1_over_phi1']:.4f}"),
        ("flown max abs(z2)/Phi2", lambda a: f"{rs[a]['measured_max_z2_over_phi2']:.4f}"),
        ("flown max abs(e1)/Phi1, the raw state error", lambda a: f"{rs[a]['measured_max_e1_over_phi1']:.4f}"),
        ("T_r (eq. 58) [s]", lambda a: f"{doc['T_r']['at_beta_Gamma'][a]:.3f}"),
        ("V enters the set at [s]", lambda a: "never" if rs[a]["enters_s"] is None else f"{rs[a]['enters_s']:.3f}"),
        ("eq. 55 holds (fraction of samples)", lambda a: f"{doc['inequality_holds_fraction'][a]:.4f}"),
        ("eq. 45 before Lemma 3 holds", lambda a: f"{doc['linear_form']['holds_fraction'][a]:.4f}"),
    ]
    lines = [
        f"| {doc['scenario']}, beta = {doc['beta']}, Gamma = {doc['Gamma']}, W* = {doc['w_star']['proxy']} | "
        + " | ".join(AXES)
        + " |",
        "|---|" + "---|" * len(AXES),
    ]
    lines += [f"| {label} | " + " | ".join(f(a) for a in AXES) + " |" for label, f in rows]
    return lines


def theorem1(cfg, gains, out=None, beta: float = BETA, gamma_: float = GAMMA, proxy: str = "late-mean") -> dict:
    """Fly, analyse and (with ``out``) write theorem1.json and theorem1.png; returns the document (with
    ``files``)."""
    import json
    from pathlib import Path

    from blfquad.simulation.result import atomic_write

    flight = fly_with_weights(cfg, gains)
    doc, series = analyse(cfg, gains, flight, beta, gamma_, proxy)
    doc["files"] = []
    if out is not None:
        out = Path(out)
        files = [out / "theorem1.json", out / "theorem1.png"]
        figure(series, doc, files[1])
        doc["files"] = [str(f) for f in files]
        atomic_write(files[0], (json.dumps(doc, indent=2) + "\n").encode())
    return doc
