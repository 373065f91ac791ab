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

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def rbf_basis(x: np.ndarray, centres: np.ndarray, width: float, out: np.ndarray) -> None:
    """Eq. 15 for every node: out[j] = exp(-sum_k (x_k - A_j)^2 / (2 B^2))."""
    inv = 1.0 / (2.0 * width * width)
    for j in range(centres.shape[0]):
        acc = 0.0
        for k in range(x.shape[0]):
            d = x[k] - centres[j]
            acc += d * d
        out[j] = np.exp(-acc * inv)


@njit(cache=True, error_model="numpy")
def rbf_output(w: np.ndarray, phi: np.ndarray) -> float:
    """W^T phi(X), the network's estimate of f_i + d_i (eq. 28)."""
    acc = 0.0
    for j in range(w.shape[0]):
        acc += w[j] * phi[j]
    return acc


@njit(cache=True, error_model="numpy")
def rbf_adapt(w: np.ndarray, phi: np.ndarray, eta: float, chi: float, gamma: float, h: float) -> None:
    """Exact discrete update of eq. 32 over a step h with eta and phi held, in place on w."""
    decay = np.exp(-chi * gamma * h)
    gain = (1.0 - decay) * eta / gamma
    for j in range(w.shape[0]):
        w[j] = decay * w[j] + gain * phi[j]


@njit(cache=True, error_model="numpy")
def rbf_adapt_decay(w: np.ndarray, phi: np.ndarray, eta: float, decay: float, gamma: float) -> None:
    """:func:`rbf_adapt` with ``decay = exp(-chi gamma h)`` precomputed (the hot loop's form)."""
    gain = (1.0 - decay) * eta / gamma
    for j in range(w.shape[0]):
        w[j] = decay * w[j] + gain * phi[j]
