"""Fuzzy self-tuning of PID gains: the Mamdani inference of the FLS-PID baseline.

The paper compares against "FLS-PID" (its ref. [30], Rabah et al., IEEE Access 7 (2019) 38407) but neither
that text nor its rule base is available here. This module implements *the classic self-tuning rule base*
(see ``docs/fls_pid.md``) as a documented stand-in. No equation of the paper describes it.

Inference, exactly as built:

* inputs ``e`` and ``ec`` (error and error rate), already scaled into the universe ``[-3, 3]``; values
  outside are clipped to the universe edge;
* seven triangular sets NB, NM, NS, ZO, PS, PM, PB (indices 0..6) with centres -3..3 and feet at the
  neighbouring centres. After clipping, the outer sets NB and PB are triangles peaking at the edge (a
  shoulder beyond the edge is the same thing once inputs are clipped); the memberships of any input sum to
  1, and at most two are nonzero;
* rule ``(i, j)``: IF e is set i AND ec is set j THEN dK is set ``RULE[i, j]``; AND is ``min``, implication
  is Mamdani ``min`` (the rule's output set is clipped at its firing strength), aggregation is ``max``;
* the output sets are the same seven triangles on the output universe ``[-3, 3]`` (NB and PB are half
  triangles there), and the crisp output is the centroid of the aggregated set over ``[-3, 3]``.

The centroid is computed exactly: on each unit interval ``[m, m+1]`` of the output universe only the sets
centred at ``m`` and ``m+1`` are nonzero, so the aggregated membership is ``max(min(a, 1 - t), min(b, t))``,
``t = y - m``, with ``a``, ``b`` the aggregated strengths of those two sets. It is linear between the points
``{0, 1, 1-a, b, a, 1-b, 1/2}``, so its area and first moment are sums of exact trapezoid integrals: no grid,
no discretisation error.

Outputs ``(dKp, dKi, dKd)`` lie in ``[-8/3, 8/3]``, inside ``[-3, 3]``: a fully fired PB alone gives the
centroid of the half triangle on ``[2, 3]``, i.e. ``8/3``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from blfquad.compiled import hot

__all__ = [
    "NB",
    "NM",
    "NS",
    "ZO",
    "PS",
    "PM",
    "PB",
    "SET_NAMES",
    "RULE_KP",
    "RULE_KI",
    "RULE_KD",
    "UNIVERSE",
    "fuzzy_gains",
    "fuzzy_infer",
]

NB, NM, NS, ZO, PS, PM, PB = range(7)
SET_NAMES = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
UNIVERSE = 3.0  # inputs and outputs live on [-UNIVERSE, UNIVERSE]; set k is centred at k - 3


def _table(text: str) -> np.ndarray:
    """A 7x7 rule table from rows of set names (rows: e NB..PB; columns: ec NB..PB)."""
    rows = [[SET_NAMES.index(w) for w in line.split()] for line in text.strip().splitlines()]
    t = np.array(rows, dtype=np.int64)
    assert t.shape == (7, 7)
    t.setflags(write=False)
    return t


#: dKp rules, the classic self-tuning rule base (rows e NB..PB, columns ec NB..PB).
RULE_KP = _table("""
PB PB PM PM PS ZO ZO
PB PB PM PS PS ZO NS
PM PM PM PS ZO NS NS
PM PM PS ZO NS NM NM
PS PS ZO NS NS NM NM
PS ZO NS NM NM NM NB
ZO ZO NM NM NM NB NB
""")

#: dKi rules, the classic self-tuning rule base (rows e NB..PB, columns ec NB..PB).
RULE_KI = _table("""
NB NB NM NM NS ZO ZO
NB NB NM NS NS ZO ZO
NB NM NS NS ZO PS PS
NM NM NS ZO PS PM PM
NM NS ZO PS PS PM PB
ZO ZO PS PS PM PB PB
ZO ZO PS PM PM PB PB
""")

#: dKd rules, the classic self-tuning rule base (rows e NB..PB, columns ec NB..PB).
RULE_KD = _table("""
PS NS NB NB NB NM PS
PS NS NB NM NM NS ZO
ZO NS NM NM NS NS ZO
ZO NS NS NS NS NS ZO
ZO ZO ZO ZO ZO ZO ZO
PB NS PS PS PS PS PB
PB PM PM PM PS PS PB
""")

# one 3x7x7 array so that the jitted code sees a single compile-time constant
_RULES = np.stack([RULE_KP, RULE_KI, RULE_KD])
_RULES.setflags(write=False)


SCRATCH_SIZE = 14  # work slots of fuzzy_infer_into (7 clip levels, 7 breakpoints)


@hot(inline="always")
def _fuzzify(x: float) -> tuple[int, float]:
    """Clip ``x`` to [-3, 3]; return ``(i, t)``: membership ``1 - t`` of set ``i``, ``t`` of set ``i + 1``."""
    if x < -UNIVERSE:
        x = -UNIVERSE
    elif x > UNIVERSE:
        x = UNIVERSE
    s = x + UNIVERSE
    i = int(math.floor(s))
    if i > 5:
        i = 5
    return i, s - i


@hot(inline="always")
def _mu(a: float, b: float, t: float) -> float:
    """Aggregated membership on a unit interval: ``max(min(a, 1 - t), min(b, t))``."""
    return max(min(a, 1.0 - t), min(b, t))


@hot(inline="always")
def _centroid(alpha: np.ndarray, pts: np.ndarray) -> float:
    """Exact centroid over ``[-3, 3]`` of ``max_k min(alpha[k], tri_k(y))``; ``pts``: scratch, length 7."""
    area = 0.0
    moment = 0.0
    for m in range(6):
        a = alpha[m]
        b = alpha[m + 1]
        if a <= 0.0 and b <= 0.0:
            continue
        # breakpoints of the piecewise-linear membership on [0, 1], insertion-sorted
        pts[0] = 0.0
        pts[1] = 1.0
        pts[2] = 1.0 - a
        pts[3] = b
        pts[4] = a
        pts[5] = 1.0 - b
        pts[6] = 0.5
        for k in range(1, 7):
            v = pts[k]
            j = k - 1
            while j >= 0 and pts[j] > v:
                pts[j + 1] = pts[j]
                j -= 1
            pts[j + 1] = v
        y0 = m - UNIVERSE
        t0 = 0.0
        f0 = _mu(a, b, 0.0)
        for k in range(1, 7):
            t1 = pts[k]
            if t1 > 1.0:
                t1 = 1.0
            h = t1 - t0
            if h > 0.0:
                f1 = _mu(a, b, t1)
                area += 0.5 * h * (f0 + f1)
                # int over [t0, t1] of (y0 + t) mu(t) dt, mu linear
                moment += 0.5 * h * (f0 + f1) * y0 + h * (t0 * (2.0 * f0 + f1) + t1 * (f0 + 2.0 * f1)) / 6.0
                t0 = t1
                f0 = f1
    return moment / area


@numba.njit(cache=True, error_model="numpy")
def fuzzy_infer(e_s: float, ec_s: float, rules: np.ndarray, out: np.ndarray) -> None:
    """Mamdani inference for any stack of rule tables (see :func:`fuzzy_infer_into`)."""
    fuzzy_infer_into(e_s, ec_s, rules, out, np.empty(SCRATCH_SIZE))


@hot(inline="always")
def fuzzy_infer_into(e_s: float, ec_s: float, rules: np.ndarray, out: np.ndarray, scratch: np.ndarray) -> None:
    """Mamdani inference (min AND, min implication, max aggregation, centroid) for any stack of rule tables.

    ``rules`` has shape ``(k, 7, 7)`` of output-set indices 0..6; ``out[0:k]`` receives the crisp outputs.
    Inputs are clipped to ``[-3, 3]``; a NaN input gives NaN outputs. ``scratch`` has ``SCRATCH_SIZE`` slots
    (the hot loop passes one, so nothing is allocated per call).
    """
    nt = rules.shape[0]
    if math.isnan(e_s) or math.isnan(ec_s):
        for r in range(nt):
            out[r] = math.nan
        return
    ie, te = _fuzzify(e_s)
    ic, tc = _fuzzify(ec_s)
    mu_e0 = 1.0 - te
    mu_c0 = 1.0 - tc
    # firing strengths of the (at most) four active rules: min for AND
    w00 = min(mu_e0, mu_c0)
    w01 = min(mu_e0, tc)
    w10 = min(te, mu_c0)
    w11 = min(te, tc)
    alpha = scratch[:7]
    pts = scratch[7:]
    for r in range(nt):
        alpha[:] = 0.0
        # max aggregation of the clipped output sets, per output set
        k = rules[r, ie, ic]
        alpha[k] = max(alpha[k], w00)
        k = rules[r, ie, ic + 1]
        alpha[k] = max(alpha[k], w01)
        k = rules[r, ie + 1, ic]
        alpha[k] = max(alpha[k], w10)
        k = rules[r, ie + 1, ic + 1]
        alpha[k] = max(alpha[k], w11)
        out[r] = _centroid(alpha, pts)


@numba.njit(cache=True, error_model="numpy")  # allocates its scratch (fuzzy_infer): not for the hot path
def fuzzy_gains(e_s: float, ec_s: float, out: np.ndarray) -> None:
    """Gain corrections of the fuzzy self-tuning PID: writes ``out[0:3] = dKp, dKi, dKd``.

    ``e_s``, ``ec_s``: error and error rate already scaled into ``[-3, 3]`` (clipped there). Rule tables
    :data:`RULE_KP`, :data:`RULE_KI`, :data:`RULE_KD` (the classic self-tuning rule base, a stand-in for the
    paper's ref. [30]). Each output lies in ``[-8/3, 8/3]``.
    """
    fuzzy_infer(e_s, ec_s, _RULES, out)


@hot(inline="always")
def fuzzy_gains_into(e_s: float, ec_s: float, out: np.ndarray, scratch: np.ndarray) -> None:
    """:func:`fuzzy_gains` with a caller-provided scratch of ``SCRATCH_SIZE`` slots (no allocation)."""
    fuzzy_infer_into(e_s, ec_s, _RULES, out, scratch)
