"""Attitude and thrust extraction, eqs. 46-51: from the position channels' inputs to phi_d, theta_d and U_1.

Given the virtual accelerations (u_1, u_2, u_3) of eqs. 46-48 and the yaw reference psi_d:
    theta_d = arctan((u_1 cos psi_d + u_2 sin psi_d) / u_3)          (eq. 49)
    phi_d   = arctan(cos theta_d (u_1 sin psi_d - u_2 cos psi_d) / u_3) (eq. 50)
    U_1     = u_3 / (cos phi_d cos theta_d)                           (eq. 51)
Eq. 51 needs u_3 > 0: it is floored at ``u3_min`` (a total thrust cannot be negative; docs/derivation.md), and
the extracted angles are clipped to +/- ``tilt_max`` [rad] (a safety limit every flight stack has).
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot


@hot(inline="always")
def extract_attitude(
    u1: float, u2: float, u3: float, psi_d: float, u3_min: float, tilt_max: float
) -> tuple[float, float, float]:
    """(phi_d, theta_d, U_1) from eqs. 49-51, with the floor on u_3 and the tilt clip."""
    u3 = max(u3, u3_min)
    cp, sp = np.cos(psi_d), np.sin(psi_d)
    theta = np.arctan((u1 * cp + u2 * sp) / u3)
    theta = min(max(theta, -tilt_max), tilt_max)
    phi = np.arctan(np.cos(theta) * (u1 * sp - u2 * cp) / u3)
    phi = min(max(phi, -tilt_max), tilt_max)
    return phi, theta, u3 / (np.cos(phi) * np.cos(theta))
