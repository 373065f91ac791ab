"""Rotor allocation within the rotor limits: U_1..U_4 (eq. 2's inputs) made feasible for rotors that can only push,
between f_min and f_max, before they are sent (ftaqc-lag's item 8, docs/actuation.md).

The inverse of eq. 2 with the nominal vehicle maps U = (U_1, U_2, U_3, U_4) to rotor forces

    f_j = (m U_1 + s_a,j J_x U_2 / l + s_b,j J_y U_3 / l + s_c,j J_z U_4 k / b) / 4

with the signs of plant/mixing.py. Clipping each f_j to [f_min, f_max] afterwards (what the rotors do) changes
the thrust and the three torques at once, in a direction no controller asked for: a clipped roll command tilts
the thrust, a clipped thrust command turns the vehicle. :func:`allocate` instead keeps the priorities of a flight
controller's mixer (PX4's multirotor mixer: roll and pitch first, the collective shifted to make room, yaw last):

1. roll and pitch: their spread over the rotors kept whole if it fits in [f_min, f_max], else scaled together by
   the factor that makes it fit;
2. the thrust, shifted (up or down) into the room roll, pitch and yaw leave, or, if yaw does not fit beside roll
   and pitch, into the room roll and pitch leave;
3. yaw, scaled by the largest lambda_y in [0, 1] that keeps every f_j within the limits.

Each step keeps what the previous made feasible (a spread that fits, then lambda_y = 0 always fits), so the result
is always inside the limits: the rotors are never asked for less than f_min or more than f_max, and what was not
delivered, U' - U, is returned for the compensation signals (the command-filtered backstepping of Farrell,
Polycarpou, Sharma and Dong, IEEE TAC 2009: the error a limit causes is kept out of the errors the barriers
constrain, and reported by the raw margin). Thrust is given up before attitude: a barrier on roll and pitch
broken by a scaled torque (measured with thrust first: a 1.8-kg vehicle broke its pitch barrier at 1.49 s) costs
more than a short altitude error.
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.plant.params import P_B, P_FMAX, P_FMIN, P_JXX, P_JYY, P_JZZ, P_K, P_L, P_M

# the signs of (roll, pitch, yaw) torque in rotor j's force (plant/mixing.py inputs_to_forces)
SIGNS = ((1.0, 1.0, 1.0), (1.0, -1.0, -1.0), (-1.0, -1.0, 1.0), (-1.0, 1.0, -1.0))


@hot(inline="always")
def _largest_scale(base: float, part: float, lam: float, fmin: float, fmax: float) -> float:
    """The largest scale <= lam of ``part`` that keeps ``base + scale * part`` in [fmin, fmax] (base is in it)."""
    if base + lam * part > fmax and part > 0.0:
        lam = min(lam, (fmax - base) / part)
    elif base + lam * part < fmin and part < 0.0:
        lam = min(lam, (fmin - base) / part)
    return max(lam, 0.0)


@hot(inline="always")
def allocate(
    u1: float, u2: float, u3: float, u4: float, p: np.ndarray, o: int, f: np.ndarray, o_f: int
) -> tuple[float, float, float, float]:
    """Feasible (U_1', U_2', U_3', U_4') for the vehicle ``p[o:]`` (plant/params.py layout) by the priorities of
    the module docstring; writes the rotor forces into ``f[o_f : o_f + 4]`` (each within [f_min, f_max])."""
    m, arm, jx, jy, jz = p[o + P_M], p[o + P_L], p[o + P_JXX], p[o + P_JYY], p[o + P_JZZ]
    ratio = p[o + P_B] / p[o + P_K]
    fmin, fmax = p[o + P_FMIN], p[o + P_FMAX]
    ra, rb, rc = 0.25 * jx * u2 / arm, 0.25 * jy * u3 / arm, 0.25 * jz * u4 / ratio
    # 1. roll and pitch: their spread over the rotors must fit in [f_min, f_max]; scaled only if it cannot
    lo, hi = np.inf, -np.inf
    for j in range(4):
        sa, sb, _ = SIGNS[j]
        t = sa * ra + sb * rb
        lo, hi = min(lo, t), max(hi, t)
    lam_rp = 1.0
    if hi - lo > fmax - fmin:
        lam_rp = (fmax - fmin) / (hi - lo)
    lo, hi = lam_rp * lo, lam_rp * hi
    # 2. the thrust, shifted (the collective, per rotor) into what roll, pitch and the whole yaw leave if they
    #    leave room (so feasible inputs pass unchanged), else into what roll and pitch alone leave
    lo_y, hi_y = np.inf, -np.inf
    for j in range(4):
        sa, sb, sc = SIGNS[j]
        t = lam_rp * (sa * ra + sb * rb) + sc * rc
        lo_y, hi_y = min(lo_y, t), max(hi_y, t)
    want = 0.25 * m * u1
    if hi_y - lo_y <= fmax - fmin:
        base = min(max(want, fmin - lo_y), fmax - hi_y)
    else:
        base = min(max(want, fmin - lo), fmax - hi)
    # 3. yaw, scaled by the largest factor that keeps every rotor within the limits (1 when step 2 made room)
    lam_y = 1.0
    for j in range(4):
        sa, sb, sc = SIGNS[j]
        lam_y = _largest_scale(base + lam_rp * (sa * ra + sb * rb), sc * rc, lam_y, fmin, fmax)
    for j in range(4):
        sa, sb, sc = SIGNS[j]
        fj = base + lam_rp * (sa * ra + sb * rb) + lam_y * sc * rc
        f[o_f + j] = min(max(fj, fmin), fmax)  # within rounding already; exactly inside for the plant
    return 4.0 * base / m, lam_rp * u2, lam_rp * u3, lam_y * u4
