"""What the rotors are asked to do: the actuation figures of a flight, accumulated in the engine for every
controller (result.json ``actuation``, the batch rows' ``act_*`` columns, ``blfquad reproduce``'s actuation table).

A controller can hold its barriers and still be unflyable: a relay-like command heats the motors, saturates the
ESCs and sings. These figures say how the commands behave, from the rotor force commands ``f_cmd`` (after the
clip to the rotor limits, as the motors receive them) and the collective thrust command U_1 (``out[OUT_U]``, as
transmitted), counted from :data:`START_S` into the flight (the take-up of the initial error is not chatter) or
from the metric window's first sample if that is later:

* ``rotor_tv_rate_n_per_s``: the mean total-variation rate of a rotor command, sum_k sum_j |f_j,k - f_j,k-1| /
  (4 T) [N/s]. A smooth command tracking the helix moves a few N/s; a relay moves its amplitude every sample.
  On a vehicle: ESC and motor current slew, heat, audible noise.
* ``u1_std``: the standard deviation of U_1 [m/s^2]: how much the collective thrust swings.
* ``u1_hf_share``: the share of U_1's variance above 5 Hz: the variance of U_1 through a second-order Butterworth
  high-pass at :data:`HF_EDGE_HZ` over the variance of U_1 (a -3 dB edge, not a brick wall; tested against an
  FFT in tests/test_actuation.py). A vehicle's rigid-body modes are below a few Hz: command power above 5 Hz is
  noise, vibration and motor heat, not tracking.
* ``control_energy_n2s``: h sum_k sum_j f_j,k^2 [N^2 s], the squared-force effort (a motor's electrical power grows
  with thrust^1.5 by momentum theory; this is the usual quadratic proxy).
* ``commands_outside_limits``: rotor commands (one per rotor and sample, before the clip) below 0 N or above the
  rotor's f_max: thrust a propeller cannot give.
* ``saturated_samples`` and ``saturated_fraction``: samples with a rotor command clipped by the limits, over the
  whole flight (the engine's ``R_SAT``).

The accumulators live in the engine's summary vector (a block of it, :data:`ACTUATION`), not in the controller's
state: they are the bench's bookkeeping.
"""

from __future__ import annotations

import math

import numpy as np

from blfquad.compiled import hot
from blfquad.layout import Layout

START_S = 2.0  # [s] the figures count from here (or the metric window's start, if later)
HF_EDGE_HZ = 5.0  # [Hz] the high-pass edge of u1_hf_share

ACTUATION = Layout(
    "AC_",
    0,
    [
        ("FROM_K", 1, "first control sample counted [sample index]"),
        ("N", 1, "samples counted [1]"),
        ("H", 1, "control step [s]"),
        ("FPREV", 4, "the previous sample's rotor commands [N]"),
        ("TV", 1, "sum over counted samples and rotors of |f_j,k - f_j,k-1| [N]"),
        ("OUTSIDE", 1, "rotor commands below 0 N or above f_max, before the clip [count]"),
        ("U1REF", 1, "U_1 of the first counted sample, the shift of the sums below [m/s^2]"),
        ("U1S", 1, "sum of U_1 - U1REF [m/s^2]"),
        ("U1SS", 1, "sum of (U_1 - U1REF)^2 [m^2/s^4]"),
        ("HPB", 3, "high-pass numerator b0, b1, b2 [-]"),
        ("HPA", 2, "high-pass denominator a1, a2 [-]"),
        ("HPZ", 2, "high-pass state (transposed direct form II) [m/s^2]"),
        ("HPSS", 1, "sum of the high-passed U_1 squared [m^2/s^4]"),
        ("ENERGY", 1, "h sum of sum_j f_j^2 [N^2 s]"),
    ],
    size="AC_SIZE",
)
(
    AC_FROM_K, AC_N, AC_H, AC_FPREV, AC_TV, AC_OUTSIDE, AC_U1REF, AC_U1S, AC_U1SS, AC_HPB, AC_HPA, AC_HPZ, AC_HPSS,
    AC_ENERGY, AC_SIZE
) = ACTUATION.offsets()
ACTUATION.check(globals())


@hot(inline="always")
def highpass(edge_hz: float, h: float) -> tuple[float, float, float, float, float]:
    """(b0, b1, b2, a1, a2) of the second-order Butterworth high-pass at ``edge_hz`` sampled at ``h`` [s]
    (bilinear transform with the edge prewarped; scipy.signal.butter(2, edge, "high", fs=1/h) is the oracle)."""
    k = np.tan(np.pi * edge_hz * h)
    r2 = np.sqrt(2.0)
    norm = 1.0 / (1.0 + r2 * k + k * k)
    return norm, -2.0 * norm, norm, 2.0 * (k * k - 1.0) * norm, (1.0 - r2 * k + k * k) * norm


@hot(inline="always")
def begin(from_k: float, h: float, acc: np.ndarray, o: int) -> None:
    """Reset the block ``acc[o : o + AC_SIZE]`` for a flight at control step ``h`` [s] whose metric window starts
    at sample ``from_k``: count from max(from_k, START_S / h). The high-pass is :func:`highpass`'s, with the edge
    kept below Nyquist whatever the step."""
    for j in range(AC_SIZE):
        acc[o + j] = 0.0
    acc[o + AC_FROM_K] = max(from_k, np.floor(START_S / h + 0.5))
    acc[o + AC_H] = h
    b0, b1, b2, a1, a2 = highpass(min(HF_EDGE_HZ, 0.45 / h), h)
    acc[o + AC_HPB], acc[o + AC_HPB + 1], acc[o + AC_HPB + 2] = b0, b1, b2
    acc[o + AC_HPA], acc[o + AC_HPA + 1] = a1, a2


@hot(inline="always")
def accumulate(k: int, f_raw: np.ndarray, o_f: int, f_cmd: np.ndarray, u1: float, fmax: float, acc: np.ndarray,
               o: int) -> None:  # fmt: skip
    """Sample k: ``f_raw[o_f : o_f + 4]`` the rotor commands before the clip, ``f_cmd`` after it, ``u1`` the
    transmitted U_1, ``fmax`` the rotor limit; ``acc[o : o + AC_SIZE]`` the block. Allocates nothing."""
    if k < acc[o + AC_FROM_K]:
        return
    first = acc[o + AC_N] == 0.0
    if first:
        acc[o + AC_U1REF] = u1
    du = u1 - acc[o + AC_U1REF]
    acc[o + AC_N] += 1.0
    acc[o + AC_U1S] += du
    acc[o + AC_U1SS] += du * du
    # the high-pass of U_1 (transposed direct form II), fed the shifted U_1 (a constant passes as zero)
    y = acc[o + AC_HPB] * du + acc[o + AC_HPZ]
    acc[o + AC_HPZ] = acc[o + AC_HPB + 1] * du - acc[o + AC_HPA] * y + acc[o + AC_HPZ + 1]
    acc[o + AC_HPZ + 1] = acc[o + AC_HPB + 2] * du - acc[o + AC_HPA + 1] * y
    acc[o + AC_HPSS] += y * y
    energy = 0.0
    for j in range(4):
        c = f_cmd[j]
        raw = f_raw[o_f + j]
        if raw < 0.0 or raw > fmax:
            acc[o + AC_OUTSIDE] += 1.0
        if not first:
            acc[o + AC_TV] += abs(c - acc[o + AC_FPREV + j])
        acc[o + AC_FPREV + j] = c
        energy += c * c
    acc[o + AC_ENERGY] += acc[o + AC_H] * energy


def decode(acc: np.ndarray, saturated: float, samples: float) -> dict[str, float | int | None]:
    """The figures of a block (module docstring); ``saturated`` and ``samples`` are the engine's R_SAT and
    R_SAMPLES. Figures of an empty window (a flight shorter than START_S) are None."""
    n, h = float(acc[AC_N]), float(acc[AC_H])
    out: dict[str, float | int | None] = {
        "from_s": float(acc[AC_FROM_K]) * h,
        "samples": int(n),
        "saturated_samples": int(saturated),
        "saturated_fraction": float(saturated / samples) if samples > 0 else None,
        "commands_outside_limits": int(acc[AC_OUTSIDE]),
    }
    if n < 2:
        return out | {"rotor_tv_rate_n_per_s": None, "u1_std": None, "u1_hf_share": None, "control_energy_n2s": None}
    mean = acc[AC_U1S] / n
    var = max(acc[AC_U1SS] / n - mean * mean, 0.0)
    out["rotor_tv_rate_n_per_s"] = float(acc[AC_TV] / (4.0 * (n - 1.0) * h))
    out["u1_std"] = float(math.sqrt(var))
    out["u1_hf_share"] = float(min(acc[AC_HPSS] / n / var, 1.0)) if var > 0.0 else 0.0
    out["control_energy_n2s"] = float(acc[AC_ENERGY])
    return out
