"""Second-order command filter of eq. 19, discretized exactly (zero-order hold on the input).

Eq. 19 reads tau_1' = zeta tau_2, tau_2' = -2 p zeta tau_2 - zeta (tau_1 - alpha), with output xi = tau_1 (the
paper reuses ``zeta`` for the output in eq. 18; here ``wn`` is the natural frequency and ``damping`` is p).
In the output and its rate (xi, xi_dot = wn tau_2) this is the linear system

    xi'' = -2 p wn xi' - wn^2 (xi - alpha),

whose exact discrete update over a control step h with alpha held is x+ = A_d x + B_d alpha, A_d = expm(A h).
The matrix exponential is :func:`expm_small` (scaling and squaring of a Taylor series in plain Python floats),
not scipy's: scipy multiplies through OpenBLAS, whose kernels depend on the CPU, so the filter's coefficients, and
with them every flight, differed in the last bits from one CPU to another (docs/reproducibility.md).
The filter's own rate xi_dot is what eq. 31 uses, so no signal is ever differentiated numerically. The filter
starts at xi(0) = alpha(0), xi_dot(0) = 0, as the paper prescribes.

The same block (other parameters) smooths and differentiates the attitude reference extracted by eqs. 49-50.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout

PARAMS = Layout(
    "FP_",
    0,
    [
        ("A00", 1, "A_d[0, 0] = d xi+ / d xi, A_d = expm(A h) [1]"),
        ("A01", 1, "A_d[0, 1] = d xi+ / d xi_dot [s]"),
        ("A10", 1, "A_d[1, 0] = d xi_dot+ / d xi [1/s]"),
        ("A11", 1, "A_d[1, 1] = d xi_dot+ / d xi_dot [1]"),
        ("B0", 1, "B_d[0] = d xi+ / d alpha [1]"),
        ("B1", 1, "B_d[1] = d xi_dot+ / d alpha [1/s]"),
        ("WN", 1, "natural frequency wn [rad/s] (the paper's zeta_i of eq. 19)"),
        ("DAMPING", 1, "damping ratio [1] (the paper's p_i of eq. 19)"),
    ],
    size="FP_SIZE",
)
(FP_A00, FP_A01, FP_A10, FP_A11, FP_B0, FP_B1, FP_WN, FP_DAMPING, FP_SIZE) = PARAMS.offsets()
PARAMS.check(globals())

STATE = Layout(
    "FS_",
    0,
    [
        ("XI", 1, "the output xi [the input's unit]"),
        ("XIDOT", 1, "its rate xi_dot [the input's unit / s]"),
        ("INIT", 1, "0 until the first sample sets xi = alpha (1 after) [1]"),
    ],
    size="FS_SIZE",
)
(FS_XI, FS_XIDOT, FS_INIT, FS_SIZE) = STATE.offsets()
STATE.check(globals())


def filter_params(wn: float, damping: float, h: float) -> np.ndarray:
    """Exact ZOH discretization of eq. 19 at step h [s] (natural frequency wn [rad/s], damping p).

    Memoized (batches pack the same filters thousands of times); the result is a fresh array each call."""
    return np.array(_filter_params(float(wn), float(damping), float(h)))


@functools.lru_cache(maxsize=4096)
def _filter_params(wn: float, damping: float, h: float) -> tuple[float, ...]:
    # The augmented matrix [[A h, B h], [0, 0]] holds A_d and B_d in its exponential (zero-order hold). It is
    # taken in the balanced coordinates (xi, xi_dot / wn), where every entry is of the order of wn h (in
    # (xi, xi_dot) the wn^2 h entries dominate and the squarings lose digits), and mapped back by T = diag(1, wn).
    a = wn * h
    e = expm_small([[0.0, a, 0.0], [-a, -2.0 * damping * a, a], [0.0, 0.0, 0.0]])
    return (e[0][0], e[0][1] / wn, e[1][0] * wn, e[1][1], e[0][2], e[1][2] * wn, wn, damping)  # PARAMS' order


def _matmul(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    n = len(a)
    return [[math.fsum(a[i][k] * b[k][j] for k in range(n)) for j in range(n)] for i in range(n)]


def expm_small(m: list[list[float]], terms: int = 20) -> list[list[float]]:
    """exp(m) of a small square matrix (lists of floats), by scaling and squaring: m / 2^s with its infinity
    norm at most 1/2, its Taylor series to ``terms`` terms (truncation below 0.5^21 / 21! ~ 1e-26 relative), then
    s squarings. Plain float arithmetic, each sum by ``math.fsum`` (correctly rounded), so the result is the same
    bit for bit on every IEEE-754 machine. Checked against scipy.linalg.expm (tests/test_control_blocks.py)."""
    n = len(m)
    norm = max(sum(abs(v) for v in row) for row in m)
    s = 0
    while norm > 0.5:
        norm *= 0.5
        s += 1
    scale = math.ldexp(1.0, -s)
    a = [[v * scale for v in row] for row in m]
    eye = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    result, term = [row[:] for row in eye], [row[:] for row in eye]
    for k in range(1, terms + 1):
        term = [[v / k for v in row] for row in _matmul(term, a)]
        result = [[result[i][j] + term[i][j] for j in range(n)] for i in range(n)]
    for _ in range(s):
        result = _matmul(result, result)
    return result


@hot(inline="always")
def filter_output(alpha: float, fp: np.ndarray, fs: np.ndarray) -> tuple[float, float]:
    """(xi, xi_dot) at the current sample; on the first call the filter is set to xi = alpha, xi_dot = 0."""
    if fs[FS_INIT] == 0.0:
        fs[FS_XI] = alpha
        fs[FS_XIDOT] = 0.0
        fs[FS_INIT] = 1.0
    return fs[FS_XI], fs[FS_XIDOT]


@hot(inline="always")
def filter_advance(alpha: float, fp: np.ndarray, fs: np.ndarray) -> None:
    """Advance the filter one step with the input alpha held (exact update of eq. 19)."""
    x0, x1 = fs[FS_XI], fs[FS_XIDOT]
    fs[FS_XI] = fp[FP_A00] * x0 + fp[FP_A01] * x1 + fp[FP_B0] * alpha
    fs[FS_XIDOT] = fp[FP_A10] * x0 + fp[FP_A11] * x1 + fp[FP_B1] * alpha


@hot(inline="always")
def filter_accel(alpha: float, fp: np.ndarray, fs: np.ndarray) -> float:
    """xi'' at the current sample from eq. 19 itself: -2 p wn xi' - wn^2 (xi - alpha)."""
    wn, p = fp[FP_WN], fp[FP_DAMPING]
    return -2.0 * p * wn * fs[FS_XIDOT] - wn * wn * (fs[FS_XI] - alpha)


@hot(inline="always")
def filter_output_at(alpha: float, s: np.ndarray, o_fs: int) -> tuple[float, float]:
    """:func:`filter_output` on the state at ``s[o_fs:]`` (read in place)."""
    if s[o_fs + FS_INIT] == 0.0:
        s[o_fs + FS_XI] = alpha
        s[o_fs + FS_XIDOT] = 0.0
        s[o_fs + FS_INIT] = 1.0
    return s[o_fs + FS_XI], s[o_fs + FS_XIDOT]


@hot(inline="always")
def filter_advance_at(alpha: float, p: np.ndarray, o_fp: int, s: np.ndarray, o_fs: int) -> None:
    """:func:`filter_advance` with the parameters at ``p[o_fp:]`` and the state at ``s[o_fs:]``."""
    x0, x1 = s[o_fs + FS_XI], s[o_fs + FS_XIDOT]
    s[o_fs + FS_XI] = p[o_fp + FP_A00] * x0 + p[o_fp + FP_A01] * x1 + p[o_fp + FP_B0] * alpha
    s[o_fs + FS_XIDOT] = p[o_fp + FP_A10] * x0 + p[o_fp + FP_A11] * x1 + p[o_fp + FP_B1] * alpha


@hot(inline="always")
def filter_accel_at(alpha: float, p: np.ndarray, o_fp: int, s: np.ndarray, o_fs: int) -> float:
    """:func:`filter_accel` with the parameters at ``p[o_fp:]`` and the state at ``s[o_fs:]``."""
    wn, damping = p[o_fp + FP_WN], p[o_fp + FP_DAMPING]
    return -2.0 * damping * wn * s[o_fs + FS_XIDOT] - wn * wn * (s[o_fs + FS_XI] - alpha)
