"""Rotor mixing of eq. 2, both directions, and the rotor-speed term Omega of eq. 1.

Eq. 2 maps the four rotor lift forces f_1..f_4 [N] to the inputs of eq. 1:

    U_1 = (f_1 + f_2 + f_3 + f_4) / m                   [m/s^2]
    U_2 = l (f_1 + f_2 - f_3 - f_4) / J_xx              [rad/s^2]
    U_3 = l (f_1 - f_2 - f_3 + f_4) / J_yy              [rad/s^2]
    U_4 = (b/k) (f_1 - f_2 + f_3 - f_4) / J_zz          [rad/s^2]

where eq. 2's ``tau`` is read as the drag-to-thrust ratio b/k (a length; see docs/derivation.md). Rotor speeds
follow from f = k Omega^2, and Omega = Omega_1 - Omega_2 + Omega_3 - Omega_4 (eq. 1).
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.plant.params import P_B, P_FAULT_EFF, P_FAULT_ROTOR, P_FAULT_T, P_JXX, P_JYY, P_JZZ, P_K, P_L, P_M


@hot(inline="always")
def inputs_of_forces(
    f1: float, f2: float, f3: float, f4: float, p: np.ndarray, o: int
) -> tuple[float, float, float, float]:
    """Eq. 2, written once: rotor forces f_1..f_4 [N] -> (U_1, U_2, U_3, U_4) with the vehicle packed at
    ``p[o:]`` (plant/params.py ``P_*``)."""
    tau = p[o + P_B] / p[o + P_K]
    u1 = (f1 + f2 + f3 + f4) / p[o + P_M]
    u2 = p[o + P_L] * (f1 + f2 - f3 - f4) / p[o + P_JXX]
    u3 = p[o + P_L] * (f1 - f2 - f3 + f4) / p[o + P_JYY]
    u4 = tau * (f1 - f2 + f3 - f4) / p[o + P_JZZ]
    return u1, u2, u3, u4


@hot(inline="always")
def forces_to_inputs(f: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Eq. 2: rotor forces f[4] -> out[4] = (U_1, U_2, U_3, U_4) (:func:`inputs_of_forces`)."""
    out[0], out[1], out[2], out[3] = inputs_of_forces(f[0], f[1], f[2], f[3], p, 0)


@hot(inline="always")
def inputs_to_forces(u: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Inverse of eq. 2: (U_1..U_4) -> rotor forces out[4] [N] (no limits applied)."""
    s = p[P_M] * u[0]
    a = p[P_JXX] * u[1] / p[P_L]
    b = p[P_JYY] * u[2] / p[P_L]
    c = p[P_JZZ] * u[3] * p[P_K] / p[P_B]
    out[0] = 0.25 * (s + a + b + c)
    out[1] = 0.25 * (s + a - b - c)
    out[2] = 0.25 * (s - a - b + c)
    out[3] = 0.25 * (s - a + b - c)


@hot()
def rotor_speeds(f: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    """Rotor speeds Omega_k = sqrt(f_k / k) [rad/s] (negative forces read as 0)."""
    for j in range(4):
        out[j] = np.sqrt(max(f[j], 0.0) / p[P_K])


@hot(inline="always")
def relative_rotor_speed(f: np.ndarray, p: np.ndarray) -> float:
    """Omega = Omega_1 - Omega_2 + Omega_3 - Omega_4 of eq. 1 [rad/s]."""
    k = p[P_K]
    w1 = np.sqrt(max(f[0], 0.0) / k)
    w2 = np.sqrt(max(f[1], 0.0) / k)
    w3 = np.sqrt(max(f[2], 0.0) / k)
    w4 = np.sqrt(max(f[3], 0.0) / k)
    return w1 - w2 + w3 - w4


@hot(inline="always")
def apply_rotor_fault(t: float, f: np.ndarray, p: np.ndarray, u: np.ndarray) -> None:
    """A rotor that lost effectiveness (``plant.rotor_fault_*``): from the fault time, rotor j produces only
    ``eff * f_j``. Eq. 2 is linear in f, so u (from :func:`forces_to_inputs`) is corrected by the lost part."""
    j = int(p[P_FAULT_ROTOR]) - 1
    if j < 0 or t < p[P_FAULT_T]:
        return
    lost = (1.0 - p[P_FAULT_EFF]) * f[j]
    s2 = 1.0 if j < 2 else -1.0  # signs of eq. 2's columns
    s3 = 1.0 if (j == 0 or j == 3) else -1.0
    s4 = 1.0 if (j == 0 or j == 2) else -1.0
    u[0] -= lost / p[P_M]
    u[1] -= s2 * p[P_L] * lost / p[P_JXX]
    u[2] -= s3 * p[P_L] * lost / p[P_JYY]
    u[3] -= s4 * (p[P_B] / p[P_K]) * lost / p[P_JZZ]
