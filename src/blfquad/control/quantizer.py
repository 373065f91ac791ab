"""Hysteretic quantizer, eqs. 4-5 of the paper.

Standard form of Zhou, Wen and Yang 2014 (the paper's ref. [20]). Levels ``u_n = rho^(1-n) u_min``
(``n = 1, 2, ...``), ``delta = (1 - rho)/(1 + rho)``; the paper's ``lambda`` is ``rho`` and its ``kappa`` is
``delta``. The outputs are ``0``, ``+-u_n`` and ``+-u_n (1 + delta)``. Eq. 4 as printed has typos; the
corrected form is in ``docs/quantizer.md``.

Discrete-time reading of eq. 4 (it is written with ``du/dt``): each output has a *holding band* of ``|u|``,
the union of its rising and falling rows,

=====================  ======================================
output                 held while ``|u|`` is in
=====================  ======================================
``0``                  ``[0, u_min)``
``u_n``                ``(u_n/(1+delta), u_n/(1-delta)]``
``u_n (1+delta)``      ``(u_n, u_{n+1}]``
=====================  ======================================

The output is held while ``|u|`` stays in its band and the sign of ``u`` does not change. When ``|u|``
leaves the band upwards, the output becomes the one the *rising* rows of eq. 4 give for the new ``|u|``;
when it leaves downwards, the one the *falling* rows give. A sign change counts as ``|u|`` falling through
zero and rising again (rising rows, new sign). The new output is found in closed form with a logarithm, so a
jump across many levels in one sample costs the same as a small step. Every output is valid on its holding
band in the sense of eq. 5: ``|Q(u) - u| <= delta |u|`` for ``|u| >= u_min`` and ``|Q(u) - u| <= u_min``
for ``|u| < u_min``.

One deliberate deviation at a single point: eq. 4's rising dead-zone row includes ``|u| = u_min`` (output
0), which breaks eq. 5's first line there (``|0 - u_min| > delta u_min``); here ``|u| = u_min`` rising gives
``u_1 = u_min``.

State per channel, a float64 array of length :data:`QS_SIZE`:

* ``qs[QS_CODE]``: the output code, ``0`` for the dead zone, ``2n - 1`` for ``u_n``, ``2n`` for
  ``u_n (1+delta)`` (an integer stored as float64);
* ``qs[QS_OUT]``: the last output ``Q(u)``, with sign.

The state is interpreted with the ``rho`` and ``u_min`` passed to each step; keep them fixed over a run.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout

__all__ = [
    "QS_CODE",
    "QS_OUT",
    "QS_SIZE",
    "quantizer_delta",
    "quantizer_init",
    "quantizer_levels",
    "quantizer_step",
    "quantizer_step_tab",
    "quantizer_table",
]

# ---- the state of one quantizer channel (QS_SIZE values) ----
STATE = Layout(
    "QS_",
    0,
    [
        ("CODE", 1, "output code: 0 dead zone, 2n-1 -> u_n, 2n -> u_n (1 + delta) [1]"),
        ("OUT", 1, "last output Q(u), signed [the slot's unit]"),
    ],
    size="QS_SIZE",
)
QS_CODE, QS_OUT, QS_SIZE = STATE.offsets()
STATE.check(globals())

# ---- the level table a controller's header carries (QT_SIZE values): what the slow path would recompute ----
TABLE_LEVELS = 256  # levels u_1..u_256 tabulated (rho = 0.9, u_min = 0.1: up to 4.7e10); beyond, computed
TABLE = Layout(
    "QT_",
    0,
    [
        ("OK", 1, "1: the table below holds for this rho and u_min; 0: none (every value computed) [1]"),
        ("LOG_RHO", 1, "log(rho) [1]"),
        ("LOG_UMIN", 1, "log(u_min) [log of the slot's unit]"),
        ("LOG_1PD", 1, "log(1 + delta) [1]"),
        ("N", 1, "levels tabulated [1]"),
        ("LEVELS", TABLE_LEVELS, "u_n = rho^(1-n) u_min, n = 1..N, as _level computes them [the slot's unit]"),
    ],
    size="QT_SIZE",
)
QT_OK, QT_LOG_RHO, QT_LOG_UMIN, QT_LOG_1PD, QT_N, QT_LEVELS, QT_SIZE = TABLE.offsets()
TABLE.check(globals())

_MAX_FIX = 4  # bound on the rounding correction of the log-computed level index
_NO_TABLE = np.zeros(QT_SIZE)  # an empty table (QT_OK = 0): every logarithm and level computed


@hot()
def quantizer_delta(rho: float) -> float:
    """``delta = (1 - rho)/(1 + rho)``: eq. 4's relative half-width (the paper's ``kappa``), eq. 5's bound."""
    return (1.0 - rho) / (1.0 + rho)


@hot()
def _level(n: int, rho: float, u_min: float) -> float:
    """Level ``u_n = rho^(1-n) u_min`` of eq. 4 (``n >= 1``), without intermediate overflow for huge ``n``."""
    e = (1.0 - n) * math.log(rho)  # log of rho^(1-n), >= 0
    if e < 700.0:
        return u_min * rho ** (1.0 - n)
    le = math.log(u_min) + e
    if le > 709.78:  # beyond the float range (also keeps the pure-Python path free of OverflowError)
        return math.inf
    return math.exp(le)


@hot()
def _level_t(n: int, rho: float, u_min: float, t: np.ndarray, ot: int) -> float:
    """:func:`_level` from the table at ``t[ot:]`` when it holds level n (the same value: the table was filled
    by :func:`_level` itself), else computed."""
    if t[ot + QT_OK] != 0.0 and 1 <= n <= t[ot + QT_N]:
        return t[ot + QT_LEVELS + n - 1]
    return _level(n, rho, u_min)


@hot()
def _index_t(a: float, c_is_1pd: bool, rho: float, u_min: float, delta: float, t: np.ndarray, ot: int) -> int:
    """The ``n >= 1`` with ``u_n/c < a <= u_{n+1}/c`` (``n = 1`` for ``a <= u_1/c``), ``c = 1`` or ``c = 1 +
    delta``.

    Computed directly from logarithms (no overflow of ``a c``), then corrected for rounding by comparing with
    the levels themselves, so that it agrees exactly with the band tests of :func:`quantizer_step`. The
    logarithms of the constants and the levels come from the table at ``t[ot:]`` when it has them (the same
    values, computed once), else they are computed here.
    """
    c = 1.0 + delta if c_is_1pd else 1.0
    if t[ot + QT_OK] != 0.0:
        lc = t[ot + QT_LOG_1PD] if c_is_1pd else 0.0
        k = (math.log(a) + lc - t[ot + QT_LOG_UMIN]) / -t[ot + QT_LOG_RHO]
    else:
        k = (math.log(a) + math.log(c) - math.log(u_min)) / -math.log(rho)
    if not k < 4.0e15:  # far beyond any level a float can reach; keeps the int conversion defined
        k = 4.0e15
    n = int(math.ceil(k))
    if n < 1:
        n = 1
    for _ in range(_MAX_FIX):
        if n > 1 and a <= _level_t(n, rho, u_min, t, ot) / c:
            n -= 1
        elif a > _level_t(n + 1, rho, u_min, t, ot) / c:
            n += 1
        else:
            break
    return n


@hot()
def quantizer_table_into(rho: float, u_min: float, t: np.ndarray, ot: int) -> None:
    """Fill the level table at ``t[ot:]`` (``QT_SIZE`` values) for ``rho`` and ``u_min`` (left empty, ``QT_OK``
    = 0, for values the quantizer refuses)."""
    for j in range(QT_SIZE):
        t[ot + j] = 0.0
    if not (0.0 < rho < 1.0 and u_min > 0.0):
        return
    delta = (1.0 - rho) / (1.0 + rho)
    t[ot + QT_LOG_RHO] = math.log(rho)
    t[ot + QT_LOG_UMIN] = math.log(u_min)
    t[ot + QT_LOG_1PD] = math.log(1.0 + delta)
    t[ot + QT_N] = TABLE_LEVELS
    for n in range(1, TABLE_LEVELS + 1):
        t[ot + QT_LEVELS + n - 1] = _level(n, rho, u_min)
    t[ot + QT_OK] = 1.0


@hot()
def _set(qs: np.ndarray, code: int, out: float) -> float:
    qs[QS_CODE] = code
    qs[QS_OUT] = out
    return out


@hot()
def _rising(
    a: float, s: float, rho: float, u_min: float, delta: float, qs: np.ndarray, t: np.ndarray, ot: int
) -> float:
    """Output of eq. 4's rising rows for ``|u| = a``.

    ``u_n`` on ``(u_n, u_n/(1-delta)]``, ``u_n (1+delta)`` on ``(u_n/(1-delta), u_{n+1}]``, 0 below ``u_min``
    (and ``u_1`` at ``a = u_min``, see the module docstring).
    """
    if a < u_min:
        return _set(qs, 0, 0.0)
    n = _index_t(a, False, rho, u_min, delta, t, ot)
    un = _level_t(n, rho, u_min, t, ot)
    if a <= un / (1.0 - delta):
        return _set(qs, 2 * n - 1, s * un)
    return _set(qs, 2 * n, s * un * (1.0 + delta))


@hot()
def _falling(
    a: float, s: float, rho: float, u_min: float, delta: float, qs: np.ndarray, t: np.ndarray, ot: int
) -> float:
    """Output of eq. 4's falling rows for ``|u| = a``: 0 on ``[0, u_min/(1+delta)]``, ``u_n`` on
    ``(u_n/(1+delta), u_n]``, ``u_n (1+delta)`` on ``(u_n, u_n/(1-delta)]``."""
    if a <= u_min / (1.0 + delta):
        return _set(qs, 0, 0.0)
    n = _index_t(a, True, rho, u_min, delta, t, ot)  # u_n/(1+delta) < a <= u_{n+1}/(1+delta)
    un = _level_t(n, rho, u_min, t, ot)
    if a <= un:
        return _set(qs, 2 * n - 1, s * un)
    return _set(qs, 2 * n, s * un * (1.0 + delta))


@numba.njit(cache=True, error_model="numpy")
def quantizer_init() -> np.ndarray:
    """Fresh state of one channel of the hysteretic quantizer (eq. 4): dead zone, last output 0."""
    return np.zeros(QS_SIZE)


@hot(inline="always")
def quantizer_step(u: float, rho: float, u_min: float, qs: np.ndarray) -> float:
    """One sample of the hysteretic quantizer, eq. 4; returns ``Q(u)`` and updates ``qs`` in place.

    The common case, ``|u|`` comfortably inside the band where the current nonzero output is held (both kinds
    of output are held on ``(|q|/(1+delta), |q|/(1-delta)]``, since the bands tile), returns at once, inlined
    into the caller; samples within a relative 1e-12 of a band edge and every change of output go through the
    exact :func:`quantizer_update`.
    """
    return quantizer_step_at(u, rho, u_min, qs, 0)


@hot(inline="always")
def quantizer_step_at(u: float, rho: float, u_min: float, s: np.ndarray, o: int) -> float:
    """:func:`quantizer_step` on the state at ``s[o:]`` (read in place; sliced only when the output changes)."""
    return quantizer_step_tab(u, rho, u_min, s, o, _NO_TABLE, 0)


@hot(inline="always")
def quantizer_step_tab(u: float, rho: float, u_min: float, s: np.ndarray, o: int, t: np.ndarray, ot: int) -> float:
    """:func:`quantizer_step_at` with the level table at ``t[ot:]`` (:func:`quantizer_table_into`) for the slow
    path: the same outputs and states, bit for bit, without recomputing the logarithms and powers."""
    q = s[o + QS_OUT]
    if s[o + QS_CODE] > 0.0 and (u > 0.0) == (q > 0.0) and 0.0 < rho < 1.0:
        a = abs(u)
        aq = abs(q)
        delta = (1.0 - rho) / (1.0 + rho)
        if aq / (1.0 + delta) * (1.0 + 1e-12) < a < aq / (1.0 - delta) * (1.0 - 1e-12):
            return q
    return quantizer_update_tab(u, rho, u_min, s[o : o + QS_SIZE], t, ot)


# out of line on purpose (the slow path): forceinline=False is explicit, else a forceinline caller that
# compiles it first would hand it its flag (numba inherits unset flags from the caller being compiled)
@hot(forceinline=False)
def quantizer_update(u: float, rho: float, u_min: float, qs: np.ndarray) -> float:
    """One sample of the hysteretic quantizer, eq. 4; returns ``Q(u)`` and updates ``qs`` in place.

    ``rho`` in (0, 1) is the level ratio (the paper's ``lambda``), ``u_min > 0`` the dead-zone size. The
    output satisfies eq. 5 after every step (see the module docstring for the discrete-time rule). A NaN or
    infinite ``u`` is returned as is and leaves the state unchanged (the engine detects non-finite commands);
    invalid ``rho`` or ``u_min`` give NaN.
    """
    return quantizer_update_tab(u, rho, u_min, qs, _NO_TABLE, 0)


@hot(forceinline=False)
def quantizer_update_tab(u: float, rho: float, u_min: float, qs: np.ndarray, t: np.ndarray, ot: int) -> float:
    """:func:`quantizer_update` with the level table at ``t[ot:]`` (an empty one: every value computed)."""
    if not (0.0 < rho < 1.0 and u_min > 0.0):
        return math.nan
    a = abs(u)
    if not a < math.inf:  # NaN or +-inf
        return u
    delta = (1.0 - rho) / (1.0 + rho)
    code = int(qs[QS_CODE])
    q = qs[QS_OUT]
    s = 1.0 if u >= 0.0 else -1.0
    if code <= 0:  # dead zone, held on [0, u_min)
        if a < u_min:
            return _set(qs, 0, 0.0)
        return _rising(a, s, rho, u_min, delta, qs, t, ot)
    if (u > 0.0) != (q > 0.0):  # sign change (or u = 0): |u| fell through zero, then rises
        return _rising(a, s, rho, u_min, delta, qs, t, ot)
    n = (code + 1) // 2
    un = _level_t(n, rho, u_min, t, ot)
    if code % 2 == 1:  # output u_n, held on (u_n/(1+delta), u_n/(1-delta)]
        lo = un / (1.0 + delta)
        hi = un / (1.0 - delta)
    else:  # output u_n (1+delta), held on (u_n, u_{n+1}]
        lo = un
        hi = _level_t(n + 1, rho, u_min, t, ot)
    if a > hi:
        return _rising(a, s, rho, u_min, delta, qs, t, ot)
    if a <= lo:
        return _falling(a, s, rho, u_min, delta, qs, t, ot)
    return q


def quantizer_table(rho: float, u_min: float) -> np.ndarray:
    """The level table (``QT_SIZE`` values) of ``rho`` and ``u_min`` for :func:`quantizer_step_tab`."""
    t = np.zeros(QT_SIZE)
    quantizer_table_into(float(rho), float(u_min), t, 0)
    return t


def quantizer_levels(rho: float, u_min: float, n: int) -> np.ndarray:
    """The first ``n`` levels ``u_k = rho^(1-k) u_min``, ``k = 1..n``, of eq. 4."""
    if not 0.0 < rho < 1.0:
        raise ValueError(f"rho must be in (0, 1), got {rho}")
    if not u_min > 0.0:
        raise ValueError(f"u_min must be > 0, got {u_min}")
    return np.array([_level(k, rho, u_min) for k in range(1, int(n) + 1)], dtype=np.float64)
