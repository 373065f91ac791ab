"""The 6-DOF quadrotor model of eq. 1 and its fixed-step RK4 integrator.

State vector (12, SI units, angles in radians):
    [x, y, z, phi, theta, psi, x_dot, y_dot, z_dot, phi_dot, theta_dot, psi_dot]
The attitude rows of eq. 1 are written in the Euler-angle rates, as in the paper. The inputs U_1..U_4 (eq. 2)
and the rotor-speed term Omega are held constant over a step; the disturbances d_1..d_6 (Section 4) are
evaluated at each RK4 stage time.
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.plant.params import P_A1, P_G
from blfquad.scenarios.disturbance import disturbance
from blfquad.vectors import (
    N_STATE,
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


@hot()
def derivative(
    t: float, s: np.ndarray, u: np.ndarray, omega: float, p: np.ndarray, dp: np.ndarray, out: np.ndarray
) -> None:
    """Right-hand side of eq. 1 with disturbances d(t) (kind and scale in ``dp``)."""
    derivative_d(s, u, omega, p, disturbance(t, dp), out)


@hot(inline="always")
def derivative_d(s: np.ndarray, u: np.ndarray, omega: float, p: np.ndarray, d: tuple, out: np.ndarray) -> None:
    """Right-hand side of eq. 1 for given disturbance values ``d = (d_1, ..., d_6)``."""
    d0, d1, d2, d3, d4, d5 = d
    phi, theta, psi = s[X_PHI], s[X_THETA], s[X_PSI]
    vx, vy, vz = s[X_VX], s[X_VY], s[X_VZ]
    dphi, dtheta, dpsi = s[X_PHI_DOT], s[X_THETA_DOT], s[X_PSI_DOT]
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    u1 = u[0]
    out[X_X] = vx
    out[X_Y] = vy
    out[X_Z] = vz
    out[X_PHI] = dphi
    out[X_THETA] = dtheta
    out[X_PSI] = dpsi
    out[X_VX] = (cphi * sth * cpsi + sphi * spsi) * u1 - p[P_A1 + 0] * vx + d0
    out[X_VY] = (cphi * sth * spsi - sphi * cpsi) * u1 - p[P_A1 + 1] * vy + d1
    out[X_VZ] = (cphi * cth) * u1 - p[P_G] - p[P_A1 + 2] * vz + d2
    out[X_PHI_DOT] = p[P_A1 + 3] * dtheta * dpsi + p[P_A1 + 4] * dtheta * omega - p[P_A1 + 5] * dphi + d3 + u[1]
    out[X_THETA_DOT] = p[P_A1 + 6] * dphi * dpsi + p[P_A1 + 7] * dphi * omega - p[P_A1 + 8] * dtheta + d4 + u[2]
    out[X_PSI_DOT] = p[P_A1 + 9] * dphi * dtheta - p[P_A1 + 10] * dpsi + d5 + u[3]


@hot(forceinline=True)
def rk4_step(
    t: float,
    s: np.ndarray,
    u: np.ndarray,
    omega: float,
    dt: float,
    p: np.ndarray,
    dp: np.ndarray,
    work: np.ndarray,
) -> None:
    """One classical RK4 step of eq. 1 of length ``dt``, in place on ``s``.

    ``work`` is a (5, 12) scratch array, so the hot loop allocates nothing. The disturbance is evaluated at the
    three distinct stage times (t, t + dt/2, t + dt), once each.
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    tmp = work[4]
    d_start = disturbance(t, dp)
    d_mid = disturbance(t + 0.5 * dt, dp)
    derivative_d(s, u, omega, p, d_start, k1)
    for j in range(N_STATE):
        tmp[j] = s[j] + 0.5 * dt * k1[j]
    derivative_d(tmp, u, omega, p, d_mid, k2)
    for j in range(N_STATE):
        tmp[j] = s[j] + 0.5 * dt * k2[j]
    derivative_d(tmp, u, omega, p, d_mid, k3)
    for j in range(N_STATE):
        tmp[j] = s[j] + dt * k3[j]
    derivative_d(tmp, u, omega, p, disturbance(t + dt, dp), k4)
    for j in range(N_STATE):
        s[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
