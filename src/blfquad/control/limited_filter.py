"""The magnitude- and rate-limited command filter of command-filtered backstepping (Farrell, Polycarpou, Sharma
and Dong, "Command filtered backstepping", IEEE TAC 54(6), 2009), on ftaqc-lag's actuator step (its item 12).

The filter is the eq. 19 form with a magnitude limit S_M on its input and a rate limit S_R on its rate command,

    xi'' = 2 zeta w (S_R(w / (2 zeta) (S_M(v) - xi)) - xi'),

which is xi'' = w^2 (v - xi) - 2 zeta w xi' while no limit acts. Its output difference xi - v is what the
compensation (q_2, eq. 25 pattern) removes from the constrained error. The limits come from the nominal rotors
(:func:`rotor_input_limits`).
"""

from __future__ import annotations

import math

import numpy as np

from blfquad.compiled import hot
from blfquad.control.command_filter import FS_XI, FS_XIDOT
from blfquad.plant.params import P_B, P_FMAX, P_FMIN, P_JXX, P_JYY, P_JZZ, P_K, P_L, P_M


def rotor_input_limits(veh: np.ndarray, g: float, tau_n: float) -> tuple[list[float], list[float], list[float]]:
    """(lower, upper, rate) limits of (U_1, u_4, u_5, u_6) for the vehicle packed in ``veh`` (plant/params.py):
    U_1 within 4 [f_min, f_max] / m; each torque input within what the rotors give with the thrust at hover,
    4 l d / J_xx, 4 l d / J_yy, 4 (b/k) d / J_zz with d = min(f_max - f_h, f_h - f_min), f_h = m g / 4 (eq. 2);
    every rate within the whole range in tau_n (a first-order rotor slews its range in about tau_n)."""
    m, arm, fmin, fmax = veh[P_M], veh[P_L], veh[P_FMIN], veh[P_FMAX]
    fh = m * g / 4.0
    d = max(min(fmax - fh, fh - fmin), 0.0)
    gains = (4.0 / m, 4.0 * arm / veh[P_JXX], 4.0 * arm / veh[P_JYY], 4.0 * (veh[P_B] / veh[P_K]) / veh[P_JZZ])
    lo = [gains[0] * fmin] + [-k * d for k in gains[1:]]
    hi = [gains[0] * fmax] + [k * d for k in gains[1:]]
    return lo, hi, [k * (fmax - fmin) / tau_n for k in gains]


def rate_decay(wn: float, damping: float, h: float) -> float:
    """exp(-2 zeta w h): the exact update over a step of the rate state's first-order lag."""
    return math.exp(-2.0 * damping * wn * h)


@hot(inline="always")
def limited_filter_step(
    v: float, limits: tuple[float, float, float], filt: tuple[float, float, float, float], s: np.ndarray, o_fs: int
) -> None:
    """One step of the limited filter on the state at ``s[o_fs:]`` (command_filter.py's ``FS_*``):
    ``limits = (lower, upper, rate)``, ``filt = (w, zeta, exp(-2 zeta w h), h)``. The rate command r = S_R(...) is
    held over the step, the rate state's lag is updated exactly and xi integrated with it (unlimited: the eq. 19
    filter, discretized by that hold instead of exactly)."""
    lo, hi, rate = limits
    wn, damping, dec, h = filt
    vm = min(max(v, lo), hi)
    xi, xd = s[o_fs + FS_XI], s[o_fs + FS_XIDOT]
    r = min(max(0.5 * wn / damping * (vm - xi), -rate), rate)
    s[o_fs + FS_XI] = xi + r * h + (xd - r) * (1.0 - dec) / (2.0 * damping * wn)
    s[o_fs + FS_XIDOT] = r + (xd - r) * dec
