"""External disturbances d_1..d_6 of eq. 1 (Section 4 of the paper), and other kinds for robustness studies.

A disturbance is a sum of terms, each of one kind, evaluated by one compiled function of time over a flat
parameter vector ``dp`` (the number of terms ``dp[D_COUNT]``, then ``T_SIZE`` values per term):

* ``paper`` (1): Section 4, times ``scale``:
  d_1 = 0.1 cos t, d_2 = 0.1 sin t, d_3 = 0.1 sin t cos t          [m/s^2]
  d_4 = 0.02 sin 0.5t, d_5 = 0.02 cos 0.5t, d_6 = 0.02 sin 0.5t cos 0.5t   [rad/s^2]
* ``step``  (2): a constant vector ``step`` from ``step_time_s`` on.
* ``gust``  (3): a 1-cosine wind gust on d_1..d_3: amplitude ``gust`` [m/s^2] per axis, starting at
  ``gust_time_s``, lasting ``gust_duration_s``.

The single-kind form of ``[disturbance]`` is packed as terms: ``none`` none, ``paper`` the paper's term, ``step``
and ``gust`` the paper's term (times ``scale``) and then the step or the gust, so every one of them sums exactly
as before (the terms are added in order onto 0.0). The disturbances enter eq. 1 as accelerations, as in the paper
(they are added to x-ddot etc. directly).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from blfquad.compiled import hot

KINDS = {"paper": 1, "step": 2, "gust": 3}

D_COUNT = 0  # the number of terms
D_TERMS = 1  # the first term
T_KIND = 0
T_SCALE = 1
T_T0 = 2  # step_time_s or gust_time_s
T_DUR = 3  # gust duration
T_VEC = 4  # 6 values: step vector, or gust amplitude (first 3)
T_SIZE = 10


def pack_terms(terms: Sequence[dict]) -> np.ndarray:
    """Pack terms (dicts with ``kind`` and that kind's keys, as ``disturbance.terms``) into the vector read by
    :func:`disturbance`."""
    dp = np.zeros(D_TERMS + T_SIZE * len(terms))
    dp[D_COUNT] = len(terms)
    for j, term in enumerate(terms):
        o = D_TERMS + j * T_SIZE
        kind = term["kind"]
        dp[o + T_KIND] = KINDS[kind]
        if kind == "paper":
            dp[o + T_SCALE] = term.get("scale", 1.0)
        elif kind == "step":
            dp[o + T_T0] = term.get("step_time_s", 0.0)
            dp[o + T_VEC : o + T_VEC + 6] = term.get("step", (0.0,) * 6)
        else:
            dp[o + T_T0] = term.get("gust_time_s", 0.0)
            dp[o + T_DUR] = term.get("gust_duration_s", 1.0)
            dp[o + T_VEC : o + T_VEC + 3] = term.get("gust", (0.0,) * 3)
    return dp


def pack_disturbance(
    kind: str = "paper",
    scale: float = 1.0,
    step: tuple[float, ...] = (0.0,) * 6,
    step_time_s: float = 0.0,
    gust: tuple[float, float, float] = (0.0, 0.0, 0.0),
    gust_time_s: float = 0.0,
    gust_duration_s: float = 1.0,
) -> np.ndarray:
    """Pack the single-kind form (``none``, ``paper``, ``step``, ``gust``: the module docstring) into the vector
    read by :func:`disturbance`."""
    if kind == "none":
        return pack_terms([])
    terms: list[dict] = [{"kind": "paper", "scale": scale}]
    if kind == "step":
        terms.append({"kind": "step", "step": step, "step_time_s": step_time_s})
    elif kind == "gust":
        terms.append({"kind": "gust", "gust": gust, "gust_time_s": gust_time_s, "gust_duration_s": gust_duration_s})
    elif kind != "paper":
        raise KeyError(kind)
    return pack_terms(terms)


def pack_disturbance_table(d) -> np.ndarray:
    """The vector of a ``[disturbance]`` table (scenarios/schema.py DisturbanceConfig): its terms, or its kind."""
    return pack_terms([t.model_dump() for t in d.term_list()])


@hot(inline="always")
def disturbance(t: float, dp: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """d_1..d_6 at time t [s]: the sum of the terms of ``dp`` (Section 4 for the ``paper`` kind)."""
    d0 = d1 = d2 = d3 = d4 = d5 = 0.0
    for j in range(int(dp[D_COUNT])):
        o = D_TERMS + j * T_SIZE
        kind = dp[o + T_KIND]
        if kind == 1.0:
            s = dp[o + T_SCALE]
            ct, st = np.cos(t), np.sin(t)
            ch, sh = np.cos(0.5 * t), np.sin(0.5 * t)
            d0 += s * 0.1 * ct
            d1 += s * 0.1 * st
            d2 += s * 0.1 * st * ct
            d3 += s * 0.02 * sh
            d4 += s * 0.02 * ch
            d5 += s * 0.02 * sh * ch
        elif kind == 2.0:
            if t >= dp[o + T_T0]:
                d0 += dp[o + T_VEC]
                d1 += dp[o + T_VEC + 1]
                d2 += dp[o + T_VEC + 2]
                d3 += dp[o + T_VEC + 3]
                d4 += dp[o + T_VEC + 4]
                d5 += dp[o + T_VEC + 5]
        elif kind == 3.0:
            tau = t - dp[o + T_T0]
            dur = dp[o + T_DUR]
            if 0.0 <= tau <= dur:
                w = 0.5 * (1.0 - np.cos(2.0 * np.pi * tau / dur))
                d0 += w * dp[o + T_VEC]
                d1 += w * dp[o + T_VEC + 1]
                d2 += w * dp[o + T_VEC + 2]
    return d0, d1, d2, d3, d4, d5
