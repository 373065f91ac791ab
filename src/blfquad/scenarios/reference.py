"""Reference trajectories: position, yaw and their derivatives, evaluated by one compiled function of time.

* ``paper-helix`` (Section 4): x_d = c_x - R sin(w t), y_d = c_y + R cos(w t), z_d = A cos^2(w t) + z_0,
  psi_d = Y sin(w t), w = 2 pi / period. The paper's values: R = 1.5 m, A = 1.5 m, z_0 = 0.5 m, Y = 1 rad,
  period 30 s, centre (0, 0).
* ``circle``: x_d = c_x + R cos(w t), y_d = c_y + R sin(w t), z_d = z_0, psi_d = Y sin(w t).
* ``figure-eight``: x_d = c_x + R sin(w t), y_d = c_y + (R/2) sin(2 w t), z_d = z_0, psi_d = Y sin(w t).
* ``hover``: the fixed point (c_x, c_y, z_0), psi_d = 0.
* ``waypoints``: points (t_i, x_i, y_i, z_i, psi_i) with t_i increasing, at rest at each; between two, the
  minimum-jerk segment between rest states (Flash and Hogan 1985): p = p_i + (p_{i+1} - p_i) s^3 (10 - 15 s + 6 s^2),
  s = (t - t_i)/(t_{i+1} - t_i), for x, y, z and psi alike. Position, velocity and acceleration are continuous
  (velocity and acceleration are zero at every point); before the first point and after the last, the
  reference holds that point.
* ``callable``: a Python function t -> the 12 values, from the API (``simulate(..., reference=f)``). It is
  sampled before the flight at every control sample t_k = k h (h the engine's own control step, so the compiled
  engine reads exactly f(t_k)) into a table; between samples (never asked by the flight) it interpolates linearly,
  and it holds the ends.

The output vector (``REF_SIZE`` = 12): [x, y, z, vx, vy, vz, ax, ay, az, psi, psi_dot, psi_ddot].
The parameter vector ``rp``: the ``RF_*`` header below; waypoints append RF_COUNT points of 5 values, the
callable's table RF_COUNT samples of 12 values at RF_STEP spacing.
"""

from __future__ import annotations

import math

import numpy as np

from blfquad.compiled import hot
from blfquad.vectors import REF_SIZE

KINDS = {"hover": 0, "paper-helix": 1, "circle": 2, "figure-eight": 3, "waypoints": 4, "callable": 5}

RF_KIND = 0
RF_PERIOD = 1
RF_RADIUS = 2
RF_ZAMP = 3
RF_Z0 = 4
RF_YAW = 5
RF_CX = 6
RF_CY = 7
RF_SIZE = 8  # the periodic kinds and hover
RF_COUNT = 8  # waypoints and callable: the number of points or samples
RF_STEP = 9  # callable: the sample spacing h [s]
RF_DATA = 10  # waypoints: RF_COUNT x 5 values; callable: RF_COUNT x 12 values

WP_SIZE = 5
MAX_TABLE_SAMPLES = 5_000_000  # a callable's table: 12 floats a sample (480 MB at most)


def pack_reference(
    kind: str = "paper-helix",
    period_s: float = 30.0,
    radius_m: float = 1.5,
    height_amp_m: float = 1.5,
    altitude_m: float = 0.5,
    yaw_amp_rad: float = 1.0,
    center_m: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Pack the settings of a periodic kind or ``hover`` into the flat vector read by :func:`reference`."""
    rp = np.zeros(RF_SIZE)
    rp[RF_KIND] = KINDS[kind]
    rp[RF_PERIOD] = period_s
    rp[RF_RADIUS] = radius_m
    rp[RF_ZAMP] = height_amp_m
    rp[RF_Z0] = altitude_m
    rp[RF_YAW] = yaw_amp_rad
    rp[RF_CX] = center_m[0]
    rp[RF_CY] = center_m[1]
    return rp


def pack_waypoints(points) -> np.ndarray:
    """The vector of a ``waypoints`` reference: [t, x, y, z, psi] rows, t increasing."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, WP_SIZE)
    rp = np.zeros(RF_DATA + pts.size)
    rp[RF_KIND] = KINDS["waypoints"]
    rp[RF_COUNT] = pts.shape[0]
    rp[RF_DATA:] = pts.ravel()
    return rp


def sample_callable(function, n: int, h: float) -> np.ndarray:
    """The vector of a ``callable`` reference: ``function`` at t_k = k h, k = 0..n-1 (ConfigError naming
    ``reference.function`` for a bad return)."""
    from blfquad.errors import ConfigError

    if n > MAX_TABLE_SAMPLES:
        raise ConfigError(
            f"reference.function: {n:,} control samples to tabulate, at most {MAX_TABLE_SAMPLES:,} "
            "(shorten duration_s or raise control_dt_s)"
        )
    rp = np.zeros(RF_DATA + n * REF_SIZE)
    rp[RF_KIND] = KINDS["callable"]
    rp[RF_COUNT] = n
    rp[RF_STEP] = h
    table = rp[RF_DATA:].reshape(n, REF_SIZE)
    for k in range(n):
        table[k] = call_reference(function, k * h)  # the engine's own sample time
    return rp


def call_reference(function, t: float) -> np.ndarray:
    """``function(t)`` as the 12 reference values (ConfigError naming ``reference.function`` otherwise)."""
    from blfquad.errors import ConfigError

    try:
        v = np.asarray(function(t), dtype=np.float64)
    except Exception as exc:  # the user's function: its error, one line
        raise ConfigError(f"reference.function: raised at t = {t:g} s: {type(exc).__name__}: {exc}") from None
    if v.shape != (REF_SIZE,):
        raise ConfigError(
            f"reference.function: returned shape {v.shape} at t = {t:g} s, expected 12 values "
            "[x, y, z, vx, vy, vz, ax, ay, az, psi, psi_dot, psi_ddot]"
        )
    if not np.all(np.isfinite(v)):
        raise ConfigError(f"reference.function: returned a non-finite value at t = {t:g} s")
    return v


@hot(forceinline=False)
def _waypoints(t: float, rp: np.ndarray, out: np.ndarray) -> None:
    n = int(rp[RF_COUNT])
    last = RF_DATA + (n - 1) * WP_SIZE
    if t <= rp[RF_DATA] or n == 1:
        i0, i1, s, dur = RF_DATA, RF_DATA, 0.0, 1.0
    elif t >= rp[last]:
        i0, i1, s, dur = last, last, 0.0, 1.0
    else:
        lo, hi = 0, n - 1  # t_lo <= t < t_hi
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if rp[RF_DATA + mid * WP_SIZE] <= t:
                lo = mid
            else:
                hi = mid
        i0, i1 = RF_DATA + lo * WP_SIZE, RF_DATA + hi * WP_SIZE
        dur = rp[i1] - rp[i0]
        s = (t - rp[i0]) / dur
    s2 = s * s
    s3 = s2 * s
    g = s3 * (10.0 - 15.0 * s + 6.0 * s2)  # the minimum-jerk shape and its derivatives in s
    gd = 30.0 * s2 * (1.0 - s) * (1.0 - s) / dur
    gdd = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (dur * dur)
    for j in range(3):  # x, y, z
        a = rp[i0 + 1 + j]
        d = rp[i1 + 1 + j] - a
        out[j], out[j + 3], out[j + 6] = a + d * g, d * gd, d * gdd
    a = rp[i0 + 4]  # psi
    d = rp[i1 + 4] - a
    out[9], out[10], out[11] = a + d * g, d * gd, d * gdd


@hot(forceinline=False)
def _table(t: float, rp: np.ndarray, out: np.ndarray) -> None:
    n = int(rp[RF_COUNT])
    h = rp[RF_STEP]
    k = int(math.floor(t / h + 0.5))
    if k < 0:
        k = 0
    if k > n - 1:
        k = n - 1
    if k * h == t or k == 0 and t <= 0.0 or k == n - 1 and t >= k * h:
        for j in range(REF_SIZE):
            out[j] = rp[RF_DATA + k * REF_SIZE + j]
        return
    k0 = int(math.floor(t / h))
    if k0 > n - 2:
        k0 = n - 2
    w = (t - k0 * h) / h
    for j in range(REF_SIZE):
        a = rp[RF_DATA + k0 * REF_SIZE + j]
        out[j] = a + w * (rp[RF_DATA + (k0 + 1) * REF_SIZE + j] - a)


@hot(forceinline=True)
def reference(t: float, rp: np.ndarray, out: np.ndarray) -> None:
    """Write the reference at time t [s] into out[12] (layout in the module docstring)."""
    kind = int(rp[RF_KIND])
    for j in range(REF_SIZE):
        out[j] = 0.0
    if kind == 4:
        _waypoints(t, rp, out)
        return
    if kind == 5:
        _table(t, rp, out)
        return
    cx, cy, z0 = rp[RF_CX], rp[RF_CY], rp[RF_Z0]
    if kind == 0:
        out[0], out[1], out[2] = cx, cy, z0
        return
    w = 2.0 * np.pi / rp[RF_PERIOD]
    r = rp[RF_RADIUS]
    s, c = np.sin(w * t), np.cos(w * t)
    yaw = rp[RF_YAW]
    out[9] = yaw * s
    out[10] = yaw * w * c
    out[11] = -yaw * w * w * s
    if kind == 1:
        a = rp[RF_ZAMP]
        s2, c2 = np.sin(2.0 * w * t), np.cos(2.0 * w * t)
        out[0], out[3], out[6] = cx - r * s, -r * w * c, r * w * w * s
        out[1], out[4], out[7] = cy + r * c, -r * w * s, -r * w * w * c
        out[2], out[5], out[8] = 0.5 * a * (1.0 + c2) + z0, -a * w * s2, -2.0 * a * w * w * c2
    elif kind == 2:
        out[0], out[3], out[6] = cx + r * c, -r * w * s, -r * w * w * c
        out[1], out[4], out[7] = cy + r * s, r * w * c, -r * w * w * s
        out[2] = z0
    else:
        s2, c2 = np.sin(2.0 * w * t), np.cos(2.0 * w * t)
        out[0], out[3], out[6] = cx + r * s, r * w * c, -r * w * w * s
        out[1], out[4], out[7] = cy + 0.5 * r * s2, r * w * c2, -2.0 * r * w * w * s2
        out[2] = z0


def pack_reference_table(r, n: int | None = None, h: float | None = None) -> np.ndarray:
    """The vector of a ``[reference]`` table (scenarios/schema.py ReferenceConfig). A ``callable`` is sampled at
    ``n`` control samples of ``h`` (the flight's: simulation/build.py passes them)."""
    if r.kind == "waypoints":
        return pack_waypoints(r.points)
    if r.kind == "callable":
        if n is None or h is None:
            raise ValueError("a callable reference is tabulated for a flight: pass n and h")
        return sample_callable(r.function, n, h)
    return pack_reference(
        r.kind, r.period_s, r.radius_m, r.height_amp_m, r.altitude_m, r.yaw_amp_rad, tuple(r.center_m)
    )


def reference_at(r, t: float = 0.0) -> np.ndarray:
    """The reference vector (``REF_SIZE``) of a ``[reference]`` table at time t (a callable: called)."""
    if r.kind == "callable":
        return call_reference(r.function, t)
    out = np.zeros(REF_SIZE)
    reference(t, pack_reference_table(r), out)
    return out
