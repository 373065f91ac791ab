"""Attitude conversions between eq. 1's ZYX Euler angles and the rotation-matrix / quaternion / body-rate form
that RotorPy (and the SE(3) controller) use.

Eq. 1's translational rows are those of R = Rz(psi) Ry(theta) Rx(phi) (body to world, z up, thrust along the
body z axis): x-ddot = (c phi s theta c psi + s phi s psi) U_1 is R[0, 2] U_1. RotorPy's quaternions are
scalar-last, [i, j, k, w], for the same body-to-world rotation. Body rates omega = (p, q, r) and Euler rates
are related by omega = E(phi, theta) (phi_dot, theta_dot, psi_dot) with

    p = phi_dot - psi_dot s theta
    q = theta_dot c phi + psi_dot c theta s phi
    r = -theta_dot s phi + psi_dot c theta c phi

(singular at theta = +/- 90 degrees, where eq. 1 is singular too). Every function is compiled and allocates
nothing but its return value.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# every function here: no reference counting, as @hot (blfquad/compiled.py), with Python's error model


@njit(cache=True, _nrt=False)
def rotation_zyx(phi: float, theta: float, psi: float, out: np.ndarray) -> None:
    """R = Rz(psi) Ry(theta) Rx(phi) into out[3, 3]."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    out[0, 0] = cp * ct
    out[0, 1] = cp * st * sf - sp * cf
    out[0, 2] = cp * st * cf + sp * sf
    out[1, 0] = sp * ct
    out[1, 1] = sp * st * sf + cp * cf
    out[1, 2] = sp * st * cf - cp * sf
    out[2, 0] = -st
    out[2, 1] = ct * sf
    out[2, 2] = ct * cf


@njit(cache=True, _nrt=False)
def euler_zyx(r: np.ndarray) -> tuple[float, float, float]:
    """(phi, theta, psi) of a rotation matrix, theta in [-pi/2, pi/2], phi and psi in (-pi, pi]."""
    s = min(max(-r[2, 0], -1.0), 1.0)
    return np.arctan2(r[2, 1], r[2, 2]), np.arcsin(s), np.arctan2(r[1, 0], r[0, 0])


@njit(cache=True, _nrt=False)
def quat_to_euler(qx: float, qy: float, qz: float, qw: float) -> tuple[float, float, float]:
    """(phi, theta, psi) of a unit quaternion [i, j, k, w] (RotorPy's order), via the same formulas as
    :func:`euler_zyx` on its rotation matrix."""
    r20 = 2.0 * (qx * qz - qy * qw)
    r21 = 2.0 * (qy * qz + qx * qw)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    r10 = 2.0 * (qx * qy + qz * qw)
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    s = min(max(-r20, -1.0), 1.0)
    return np.arctan2(r21, r22), np.arcsin(s), np.arctan2(r10, r00)


@njit(cache=True, _nrt=False)
def euler_to_quat(phi: float, theta: float, psi: float) -> tuple[float, float, float, float]:
    """The unit quaternion [i, j, k, w] of Rz(psi) Ry(theta) Rx(phi)."""
    cf, sf = np.cos(0.5 * phi), np.sin(0.5 * phi)
    ct, st = np.cos(0.5 * theta), np.sin(0.5 * theta)
    cp, sp = np.cos(0.5 * psi), np.sin(0.5 * psi)
    return (
        sf * ct * cp - cf * st * sp,
        cf * st * cp + sf * ct * sp,
        cf * ct * sp - sf * st * cp,
        cf * ct * cp + sf * st * sp,
    )


@njit(cache=True, _nrt=False)
def body_rates(
    phi: float, theta: float, phi_dot: float, theta_dot: float, psi_dot: float
) -> tuple[float, float, float]:
    """Body rates (p, q, r) from ZYX Euler rates (module docstring)."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    return phi_dot - psi_dot * st, theta_dot * cf + psi_dot * ct * sf, -theta_dot * sf + psi_dot * ct * cf


@njit(cache=True, _nrt=False)
def euler_rates(phi: float, theta: float, p: float, q: float, r: float) -> tuple[float, float, float]:
    """ZYX Euler rates from body rates (p, q, r): the inverse of :func:`body_rates`."""
    cf, sf = np.cos(phi), np.sin(phi)
    ct, tt = np.cos(theta), np.tan(theta)
    a = q * sf + r * cf
    return p + a * tt, q * cf - r * sf, a / ct
