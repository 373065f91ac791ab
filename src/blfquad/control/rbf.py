"""Radial-basis-function network of eqs. 14-15 and its adaptive law eq. 32.

Basis (eq. 15): phi_j(X) = exp(-|X - c_j|^2 / (2 B^2)), j = 1..N, with centre vectors c_j = A_j * (1, ..., 1)
(Table 2: A = [-10, -6, -2, 0, 2, 6, 10], B = 3). The network output W^T phi(X) approximates f_i + d_i (eq. 28).

Adaptive law (eq. 32): W' = chi eta phi(X) - chi gamma W, with eta = z_2 / (Phi_2^2 - z_2^2) (eq. 38).
At Table 2 values chi gamma = 8400 1/s (a 0.12 ms time constant), so explicit Euler at a 1 ms control step is
unstable. With eta and phi held over the step the law is linear in W and has the exact update

    W+ = exp(-chi gamma h) W + (1 - exp(-chi gamma h)) eta phi / gamma,

which is stable for every step h (docs/derivation.md, "RBF adaptation").
"""

from __future__ import annotations

import functools

import numpy as np

from blfquad.compiled import hot


@hot(inline="always")
def rbf_basis(x: np.ndarray, centres: np.ndarray, width: float, out: np.ndarray) -> None:
    """Eq. 15 for every node: out[j] = exp(-sum_k (x_k - A_j)^2 / (2 B^2))."""
    inv = 1.0 / (2.0 * width * width)
    for j in range(centres.shape[0]):
        acc = 0.0
        for k in range(x.shape[0]):
            d = x[k] - centres[j]
            acc += d * d
        out[j] = np.exp(-acc * inv)


@hot(inline="always")
def rbf_output(w: np.ndarray, phi: np.ndarray) -> float:
    """W^T phi(X), the network's estimate of f_i + d_i (eq. 28)."""
    acc = 0.0
    for j in range(w.shape[0]):
        acc += w[j] * phi[j]
    return acc


@hot()
def rbf_adapt(w: np.ndarray, phi: np.ndarray, eta: float, chi: float, gamma: float, h: float) -> None:
    """Exact discrete update of eq. 32 over a step h with eta and phi held, in place on w."""
    decay = np.exp(-chi * gamma * h)
    gain = (1.0 - decay) * eta / gamma
    for j in range(w.shape[0]):
        w[j] = decay * w[j] + gain * phi[j]


@hot(inline="always")
def rbf_adapt_decay(w: np.ndarray, phi: np.ndarray, eta: float, decay: float, gamma: float) -> None:
    """:func:`rbf_adapt` with ``decay = exp(-chi gamma h)`` precomputed (the hot loop's form)."""
    gain = (1.0 - decay) * eta / gamma
    for j in range(w.shape[0]):
        w[j] = decay * w[j] + gain * phi[j]


MAX_POWER = 16  # lattice multiples |m_j| <= MAX_POWER (lattice's max_power)
POW_SIZE = 2 * (MAX_POWER + 1)  # the scratch of rbf_fused: r^0..r^MAX_POWER, then r^-0..r^-MAX_POWER


def lattice(centres, max_power: int = MAX_POWER) -> tuple[float, np.ndarray]:
    """(d, m) with centres = d * m, m integers of magnitude <= max_power, if such a step d exists; else (0, []).
    Memoized (a batch packs the same centres for every run); the array is a fresh copy each call."""
    step, mult = _lattice(tuple(float(c) for c in np.asarray(centres, dtype=np.float64).ravel()), int(max_power))
    return step, np.array(mult, dtype=np.float64)


@functools.lru_cache(maxsize=256)
def _lattice(centres: tuple[float, ...], max_power: int) -> tuple[float, tuple[float, ...]]:
    c = np.asarray(centres, dtype=np.float64)
    nz = np.abs(c[c != 0.0])
    if nz.size == 0:
        return 0.0, ()
    for d in sorted(set(nz.tolist())):
        for div in range(1, max_power + 1):
            step = d / div
            m = c / step
            if np.all(np.abs(m - np.round(m)) < 1e-12) and np.max(np.abs(m)) <= max_power:
                return step, tuple(np.round(m).tolist())
    return 0.0, ()


@hot(inline="always")
def rbf_basis_2d(
    x0: float,
    x1: float,
    centres: np.ndarray,
    width: float,
    step: float,
    mult: np.ndarray,
    const: np.ndarray,
    out: np.ndarray,
) -> None:
    """Eq. 15 for a 2-D input and centres A_j (1, 1), with one exponential instead of one per node when the
    centres lie on a lattice A_j = step * m_j (Table 2's do, step 2):

        phi_j = exp(-(x0^2 + x1^2)/(2B^2)) * exp(A_j (x0 + x1)/B^2) * exp(-A_j^2/B^2),
        exp(A_j (x0 + x1)/B^2) = r^{m_j},  r = exp(step (x0 + x1)/B^2).

    ``const[j] = exp(-A_j^2/B^2)`` is precomputed. Falls back to the direct formula when there is no lattice
    or when r^{m_j} could leave the float range.
    Agrees with :func:`rbf_basis` to a few ulps (tests/test_control_blocks.py)."""
    inv = 1.0 / (width * width)
    ssum = x0 + x1
    arg = step * ssum * inv
    if step <= 0.0 or not abs(arg) < 40.0:
        for j in range(centres.shape[0]):
            d0 = x0 - centres[j]
            d1 = x1 - centres[j]
            out[j] = np.exp(-(d0 * d0 + d1 * d1) * 0.5 * inv)
        return
    base = np.exp(-(x0 * x0 + x1 * x1) * 0.5 * inv)
    r = np.exp(arg)
    rinv = 1.0 / r
    for j in range(centres.shape[0]):
        m = int(mult[j])
        f = r if m > 0 else rinv
        p = 1.0
        for _ in range(abs(m)):
            p *= f
        out[j] = base * p * const[j]


# 16 positional parameters, on purpose: this is the hot loop's innermost composite, inlined by numba into
# ftaqc's channel (rbf_estimate), and its offsets are plain ints so that one compiled body serves any layout of
# cp and cs (numba folds the caller's constants in); a tuple of them would be one more aggregate numba types and
# copies on every inlining, for no reader's gain (its only caller names every argument's role).
@hot(inline="always")
def rbf_fused(
    cp: np.ndarray,
    cs: np.ndarray,
    n: int,
    x0: float,
    x1: float,
    o_centres: int,
    width: float,
    step: float,
    o_mult: int,
    o_const: int,
    o_w: int,
    eta: float,
    decay: float,
    gamma: float,
    mmax: int,
    o_pow: int,
) -> float:
    """The hot loop's RBF block for one channel, in one pass over the nodes: the basis of eq. 15 (as
    :func:`rbf_basis_2d`), the output W^T phi with the weights before this sample's update (:func:`rbf_output`),
    and the exact update of eq. 32 (:func:`rbf_adapt_decay`). Parameters (centres, lattice multiples,
    exp(-A_j^2/B^2)) are read from ``cp`` and the weights from ``cs`` at the given offsets, without slicing;
    the arithmetic is the same, operation for operation, as the three separate functions. The powers r^m of the
    lattice are made once, up to ``mmax`` (the largest |m_j|), into the scratch ``cs[o_pow:o_pow + POW_SIZE]``,
    by the same repeated products as :func:`rbf_basis_2d`'s (so the same values)."""
    inv = 1.0 / (width * width)
    arg = step * (x0 + x1) * inv
    gain = (1.0 - decay) * eta / gamma
    west = 0.0
    if step <= 0.0 or not abs(arg) < 40.0:
        for j in range(n):
            c = cp[o_centres + j]
            d0 = x0 - c
            d1 = x1 - c
            ph = np.exp(-(d0 * d0 + d1 * d1) * 0.5 * inv)
            wj = cs[o_w + j]
            west += wj * ph
            cs[o_w + j] = decay * wj + gain * ph
        return west
    base = np.exp(-(x0 * x0 + x1 * x1) * 0.5 * inv)
    r = np.exp(arg)
    rinv = 1.0 / r
    neg = o_pow + MAX_POWER + 1
    pp = 1.0
    pn = 1.0
    cs[o_pow] = 1.0
    cs[neg] = 1.0
    for k in range(1, mmax + 1):
        pp *= r
        pn *= rinv
        cs[o_pow + k] = pp
        cs[neg + k] = pn
    for j in range(n):
        m = int(cp[o_mult + j])
        p = cs[o_pow + m] if m > 0 else cs[neg - m]
        ph = base * p * cp[o_const + j]
        wj = cs[o_w + j]
        west += wj * ph
        cs[o_w + j] = decay * wj + gain * ph
    return west
