"""External disturbances d_1..d_6 of eq. 1 (Section 4 of the paper), and other kinds for robustness studies.

All kinds are evaluated by one compiled function of time over a flat parameter vector ``dp``:

* ``none``  (0): d = 0.
* ``paper`` (1): Section 4, times ``scale``:
  d_1 = 0.1 cos t, d_2 = 0.1 sin t, d_3 = 0.1 sin t cos t          [m/s^2]
  d_4 = 0.02 sin 0.5t, d_5 = 0.02 cos 0.5t, d_6 = 0.02 sin 0.5t cos 0.5t   [rad/s^2]
* ``step``  (2): the paper's disturbance (times ``scale``) plus a constant vector ``step`` from ``step_time_s`` on.
* ``gust``  (3): the paper's disturbance (times ``scale``) plus a 1-cosine wind gust on d_1..d_3: amplitude
  ``gust`` [m/s^2] per axis, starting at ``gust_time_s``, lasting ``gust_duration_s``.

The disturbances enter eq. 1 as accelerations, as in the paper (they are added to x-ddot etc. directly).
"""

from __future__ import annotations

import numpy as np
from numba import njit

KINDS = {"none": 0, "paper": 1, "step": 2, "gust": 3}

D_KIND = 0
D_SCALE = 1
D_T0 = 2  # step_time_s or gust_time_s
D_DUR = 3  # gust duration
D_VEC = 4  # 6 values: step vector, or gust amplitude (first 3)
D_SIZE = 10


def pack_disturbance(
    kind: str = "paper",
    scale: float = 1.0,
    step: tuple[float, ...] = (0.0,) * 6,
    step_time_s: float = 0.0,
    gust: tuple[float, float, float] = (0.0, 0.0, 0.0),
    gust_time_s: float = 0.0,
    gust_duration_s: float = 1.0,
) -> np.ndarray:
    """Pack disturbance settings into the flat vector read by :func:`disturbance`."""
    dp = np.zeros(D_SIZE)
    dp[D_KIND] = KINDS[kind]
    dp[D_SCALE] = scale
    if kind == "step":
        dp[D_T0] = step_time_s
        dp[D_VEC : D_VEC + 6] = step
    elif kind == "gust":
        dp[D_T0] = gust_time_s
        dp[D_DUR] = gust_duration_s
        dp[D_VEC : D_VEC + 3] = gust
    return dp


@njit(cache=True, error_model="numpy", inline="always")
def disturbance(t: float, dp: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """d_1..d_6 at time t [s] (Section 4 for the ``paper`` kind)."""
    kind = int(dp[D_KIND])
    if kind == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    s = dp[D_SCALE]
    ct, st = np.cos(t), np.sin(t)
    ch, sh = np.cos(0.5 * t), np.sin(0.5 * t)
    d0 = s * 0.1 * ct
    d1 = s * 0.1 * st
    d2 = s * 0.1 * st * ct
    d3 = s * 0.02 * sh
    d4 = s * 0.02 * ch
    d5 = s * 0.02 * sh * ch
    if kind == 2 and t >= dp[D_T0]:
        d0 += dp[D_VEC]
        d1 += dp[D_VEC + 1]
        d2 += dp[D_VEC + 2]
        d3 += dp[D_VEC + 3]
        d4 += dp[D_VEC + 4]
        d5 += dp[D_VEC + 5]
    elif kind == 3:
        tau = t - dp[D_T0]
        dur = dp[D_DUR]
        if 0.0 <= tau <= dur:
            w = 0.5 * (1.0 - np.cos(2.0 * np.pi * tau / dur))
            d0 += w * dp[D_VEC]
            d1 += w * dp[D_VEC + 1]
            d2 += w * dp[D_VEC + 2]
    return d0, d1, d2, d3, d4, d5
