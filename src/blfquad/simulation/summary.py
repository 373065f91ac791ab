"""The summary vector of one flight (``engine.R_*``, filled by the compiled engine): the one place it is read.

:class:`blfquad.simulation.result.Result` (result.json) and the batch rows (runs.csv) decode it here into status,
metrics, constraints and events; :func:`summary_from_doc` builds it back from a result.json. The slots stay
defined in :mod:`blfquad.simulation.engine`, beside the compiled code that writes them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from blfquad.channels import AXES
from blfquad.simulation import actuation as ac
from blfquad.simulation import engine as en

STATUS_NAMES = {
    en.STATUS_OK: "ok",
    en.STATUS_DIVERGED: "diverged",
    en.STATUS_VIOLATED: "constraint_violated",
    en.STATUS_CONTROLLER_ERROR: "controller_error",
}
WHY_NAMES = {
    en.WHY_NONE: None,
    en.WHY_NONFINITE: "non-finite state or command",
    en.WHY_TILT: "tilt beyond 90 degrees",
    en.WHY_BOX: "left the box",
}
# the scalar metrics of a flight, in the order of runs.csv's columns and summary.json's statistics
METRICS = tuple(f"{a}_{m}" for a in AXES for m in ("mvte", "rmsvte")) + (
    "violations",
    "min_margin",
    "transmissions",
    "rotor_saturated_samples",
    "violations_raw",
    "min_margin_raw",
    # the link from controller to vehicle (issue 15): transmissions per quantizer slot (u_k, or U_k with the
    # placement "commands"), bits per transmission and per second (:func:`link`)
    *(f"transmissions_{k}" for k in range(1, 7)),
    "bits_per_transmission",
    "entropy_bits_per_transmission",
    "bits_per_s",
    "entropy_bits_per_s",
    "float_bits_per_s",
    # what the rotors are asked to do (issue 21; simulation/actuation.py): from actuation.START_S on
    *(f"act_{k}" for k in ("saturated_fraction", "commands_outside_limits", "rotor_tv_rate_n_per_s", "u1_std",
                           "u1_hf_share", "control_energy_n2s")),  # fmt: skip
)
ACTUATION_KEYS = tuple(m.removeprefix("act_") for m in METRICS if m.startswith("act_"))
FLOAT_BITS = 32  # what an unquantized link sends per value: a 32-bit float
LINK_KEYS = ("bits_per_transmission", "entropy_bits_per_transmission", "bits_per_s", "entropy_bits_per_s")
LOWER_IS_WORSE = {"min_margin", "min_margin_raw"}  # "worst" is the minimum for these, the maximum for the others


def _time(k: float, control_dt_s: float) -> float:
    """The time of control sample ``k`` (rounded to the nanosecond)."""
    return round(float(k) * control_dt_s, 9)


def samples(summary: np.ndarray) -> int:
    """The control samples flown."""
    return int(summary[en.R_SAMPLES])


def status(summary: np.ndarray) -> str:
    """``ok``, ``diverged``, ``constraint_violated`` or ``controller_error`` (a Python controller raised)."""
    return STATUS_NAMES[int(summary[en.R_STATUS])]


def status_time_s(summary: np.ndarray, control_dt_s: float) -> float | None:
    """When the flight diverged, its controller raised, or it first violated a constraint (None when ok)."""
    s = int(summary[en.R_STATUS])
    if s in (en.STATUS_DIVERGED, en.STATUS_CONTROLLER_ERROR):
        return _time(summary[en.R_STATUS_K], control_dt_s)
    if s == en.STATUS_VIOLATED:
        return _time(summary[en.R_FIRST_VIOL_K], control_dt_s)
    return None


def status_detail(summary: np.ndarray, error: str | None = None) -> str | None:
    """Why it diverged, the channel of the first violation, or the controller's ``error`` (None when ok)."""
    s = int(summary[en.R_STATUS])
    if s == en.STATUS_CONTROLLER_ERROR:
        return error or "the controller raised"
    if s == en.STATUS_DIVERGED:
        return WHY_NAMES[int(summary[en.R_WHY])]
    if s == en.STATUS_VIOLATED:
        return f"|z| >= Phi on channel {AXES[int(summary[en.R_VIOL_CH])]}"
    return None


def metrics(summary: np.ndarray) -> dict[str, dict[str, float]]:
    """MVTE and RMSVTE per axis (Table 3): max |e| and sqrt(mean e^2) over the samples of the metric window
    (:func:`metrics_window`; by default every sample flown)."""
    n = max(float(summary[en.R_MSAMPLES]), 1.0)
    return {
        a: {"mvte": float(summary[en.R_MAXE + i]), "rmsvte": float(np.sqrt(summary[en.R_SSE + i] / n))}
        for i, a in enumerate(AXES)
    }


ATTITUDE_REFERENCE = "phi_d, theta_d extracted by eqs. 49-51 and filtered (the attitude loop's references)"


def metrics_window(summary: np.ndarray, control_dt_s: float) -> dict[str, Any]:
    """The samples MVTE and RMSVTE count: from ``from_s`` (``metrics.from_s``, 0 by default: the whole flight)
    to the last sample flown, ``samples`` of them; what roll and pitch are measured against."""
    n = int(summary[en.R_MSAMPLES])
    first = float(summary[en.R_FROM_K])
    last = samples(summary) - 1
    return {
        "from_s": _time(first, control_dt_s),
        "to_s": _time(last, control_dt_s) if n > 0 else None,
        "samples": n,
        "phi_theta_against": ATTITUDE_REFERENCE,
    }


def link_channels(summary: np.ndarray) -> list[str]:
    """The quantized signals on the link, by quantizer slot: u1..u6 (placement "channels") or U1..U4."""
    n = int(summary[en.R_LINK_CH])
    return [f"U{k + 1}" for k in range(4)] if n == 4 else [f"u{k + 1}" for k in range(6)]


def fixed_bits(levels: int) -> int:
    """Bits of a fixed-length index code over ``levels`` symbols (1 for a single one, 0 for none)."""
    return 0 if levels <= 0 else max(1, math.ceil(math.log2(levels)))


def link(summary: np.ndarray, control_dt_s: float, trigger: str = "none") -> dict[str, Any]:
    """The cost of communication from controller to vehicle: per quantized channel its transmissions, the levels
    it used, the bits of a fixed-length index code over them and the entropy of its transmitted levels (a lower
    bound for any symbol-by-symbol code); summed, bits per transmission and per second of flight, against
    32-bit floats sent at the control rate (``float_bits_per_s``). Without the quantizer only the float rate is
    given (the link figures are None); for a result.json of an earlier version, which did not count them, nothing
    (``{}``)."""
    if summary[en.R_LINK] < 0.0:
        return {}
    names = link_channels(summary)
    flown = max(samples(summary), 1) * control_dt_s
    per: dict[str, dict[str, Any]] = {}
    tx_total = bits = ent = every = 0.0
    on = summary[en.R_LINK] != 0.0
    for i, name in enumerate(names):
        tx = int(summary[en.R_TX + i])
        levels = int(summary[en.R_LEVELS + i])
        b = fixed_bits(levels)
        h = float(summary[en.R_ENTROPY + i])
        per[name] = {"transmissions": tx, "levels": levels, "bits_fixed": b, "entropy_bits": h}
        tx_total += tx
        bits += tx * b
        ent += tx * h
        every += b
    float_rate = len(names) * FLOAT_BITS / control_dt_s
    out: dict[str, Any] = {"trigger": trigger if on else "none", "channels": per}
    if on:
        out.update(
            {
                "bits_per_transmission": bits / tx_total if tx_total else 0.0,
                "entropy_bits_per_transmission": ent / tx_total if tx_total else 0.0,
                "bits_per_s": bits / flown,
                "entropy_bits_per_s": ent / flown,
                "every_sample_bits_per_s": every / control_dt_s,
            }
        )
    else:
        out.update({k: None for k in (*LINK_KEYS, "every_sample_bits_per_s")})
    out["float_bits_per_s"] = float_rate
    return out


def constraints(summary: np.ndarray, control_dt_s: float) -> dict[str, Any]:
    """Violations of the barriers and the smallest margin to them (None where no barrier applies), for the
    constrained signal and the raw one, and the first violation."""
    first = summary[en.R_FIRST_VIOL_K]
    margin = float(summary[en.R_MIN_MARGIN])
    raw = float(summary[en.R_MIN_MARGIN_RAW])
    if _blew_up(summary):  # a diverged flight: its margins up to the blow-up (divergence() keeps the rest)
        margin, raw = float(summary[en.R_MARGIN_PRE]), float(summary[en.R_MARGIN_RAW_PRE])
    return {
        "violations": int(summary[en.R_VIOL]),
        "violations_raw": int(summary[en.R_VIOL_RAW]),
        "min_margin": margin if np.isfinite(margin) else None,
        "min_margin_raw": raw if np.isfinite(raw) else None,
        "first_violation_time_s": None if first < 0 else _time(first, control_dt_s),
        "first_violation_channel": None if first < 0 else AXES[int(summary[en.R_VIOL_CH])],
    }


STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot")  # X_*


def _blew_up(summary: np.ndarray) -> bool:
    return int(summary[en.R_STATUS]) == en.STATUS_DIVERGED and summary[en.R_BLOWUP_K] >= 0


def divergence(summary: np.ndarray, control_dt_s: float) -> dict[str, Any] | None:
    """How a diverged flight diverged (result.json ``divergence``; None for any other status): when and why the
    plant's checks ended it and on which state (``rotor commands``: a non-finite command); when and on which
    channel an error first passed twice its barrier (``blow_up_*``, engine.MARGIN_FLOOR; None when none did),
    and the least margins of the whole flight, blow-up included (``constraints`` gives them up to the blow-up)."""
    if int(summary[en.R_STATUS]) != en.STATUS_DIVERGED:
        return None
    ch = int(summary[en.R_DIV_CH])
    blown = _blew_up(summary)
    flown = [float(summary[en.R_MIN_MARGIN]), float(summary[en.R_MIN_MARGIN_RAW])]
    return {
        "time_s": _time(summary[en.R_STATUS_K], control_dt_s),
        "cause": WHY_NAMES[int(summary[en.R_WHY])],
        "channel": STATE_NAMES[ch] if ch >= 0 else "rotor commands",
        "blow_up_time_s": _time(summary[en.R_BLOWUP_K], control_dt_s) if blown else None,
        "blow_up_channel": AXES[int(summary[en.R_BLOWUP_CH])] if blown else None,
        "min_margin_flown": flown[0] if np.isfinite(flown[0]) else None,
        "min_margin_raw_flown": flown[1] if np.isfinite(flown[1]) else None,
    }


def rotor_saturated_samples(summary: np.ndarray) -> int:
    """Control samples with a rotor command at its limit."""
    return int(summary[en.R_SAT])


def rotor_limit(summary: np.ndarray, control_dt_s: float) -> dict[str, Any] | None:
    """The rotor-limit event (samples, first time, first rotor, 1-based), None when no rotor hit its limit."""
    sat_k = summary[en.R_SAT_K]
    if sat_k < 0:
        return None
    return {
        "samples": rotor_saturated_samples(summary),
        "first_time_s": _time(sat_k, control_dt_s),
        "first_rotor": int(summary[en.R_SAT_ROTOR]) + 1,
    }


def actuation(summary: np.ndarray) -> dict[str, Any]:
    """What the rotors were asked to do (result.json ``actuation``; simulation/actuation.py says what each
    figure means on a vehicle)."""
    block = summary[en.R_ACT : en.R_ACT + ac.AC_SIZE]
    return ac.decode(block, float(summary[en.R_SAT]), float(summary[en.R_SAMPLES]))


STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "vx", "vy", "vz", "phi_dot", "theta_dot", "psi_dot")


def estimation(summary: np.ndarray) -> dict[str, float]:
    """The RMS error of the state the controller was given against the truth, per state over the samples flown
    (result.json ``estimation``; 0 everywhere with the ideal sensor) [m, rad, m/s, rad/s]."""
    n = max(float(summary[en.R_SAMPLES]), 1.0)
    return {
        name: float(np.sqrt(summary[en.R_EST_SSE + j] / n)) for j, name in enumerate(STATE_NAMES)
    }


def metric_values(summary: np.ndarray, transmissions: int, control_dt_s: float) -> dict[str, float | int | None]:
    """Every metric of :data:`METRICS` (as result.json gives them; None for a margin where no barrier applies)."""
    c = constraints(summary, control_dt_s)
    values: dict[str, float | int | None] = {
        f"{a}_{m}": v for a, per_axis in metrics(summary).items() for m, v in per_axis.items()
    }
    values.update({k: c[k] for k in ("violations", "min_margin", "violations_raw", "min_margin_raw")})
    values["transmissions"] = int(transmissions)
    values["rotor_saturated_samples"] = rotor_saturated_samples(summary)
    lk = link(summary, control_dt_s)
    per_channel = list(lk.get("channels", {}).values())
    for k in range(1, 7):  # placement "commands": four channels, the last two None
        values[f"transmissions_{k}"] = per_channel[k - 1]["transmissions"] if k <= len(per_channel) else None
    values.update({k: lk.get(k) for k in (*LINK_KEYS, "float_bits_per_s")})
    act = actuation(summary)
    values.update({f"act_{k}": act[k] for k in ACTUATION_KEYS})
    return {m: values[m] for m in METRICS}


def summary_from_doc(doc: dict[str, Any]) -> np.ndarray:
    """The summary vector that gives result.json's status, metrics, constraints and events back."""
    s = en.new_summary()
    dt = float(doc["control_dt_s"])

    def sample(t: float | None) -> float:
        return -1.0 if t is None else float(round(t / dt))

    code = {name: c for c, name in STATUS_NAMES.items()}[doc["status"]]
    s[en.R_STATUS] = code
    n = int(doc["samples"])
    s[en.R_SAMPLES] = n
    if code in (en.STATUS_DIVERGED, en.STATUS_CONTROLLER_ERROR):
        s[en.R_STATUS_K] = sample(doc["status_time_s"])
        s[en.R_WHY] = {why: c for c, why in WHY_NAMES.items()}.get(doc.get("status_detail"), en.WHY_NONE)
    window = doc.get("metrics_window") or {}
    counted = int(window.get("samples", n))
    s[en.R_MSAMPLES] = counted
    s[en.R_FROM_K] = sample(window.get("from_s", 0.0))
    for i, a in enumerate(AXES):
        m = doc["metrics"][a]
        s[en.R_MAXE + i] = m["mvte"]
        s[en.R_SSE + i] = _sum_of_squares(float(m["rmsvte"]), max(float(counted), 1.0))
    q = doc.get("quantizer") or {}
    per = q.get("channels")
    s[en.R_LINK] = -1.0  # not counted (a result.json of an earlier version), unless it says otherwise
    if isinstance(per, dict):
        s[en.R_LINK] = 0.0 if q.get("bits_per_s") is None else 1.0
        s[en.R_LINK_CH] = 4.0 if len(per) == 4 else 6.0
        for i, ch in enumerate(per.values()):
            s[en.R_TX + i] = ch["transmissions"]
            s[en.R_LEVELS + i] = ch["levels"]
            s[en.R_ENTROPY + i] = ch["entropy_bits"]
    c = doc["constraints"]
    s[en.R_VIOL] = c["violations"]
    s[en.R_VIOL_RAW] = c.get("violations_raw", 0)
    for key, slot in (("min_margin", en.R_MIN_MARGIN), ("min_margin_raw", en.R_MIN_MARGIN_RAW)):
        if c.get(key) is not None:
            s[slot] = c[key]
    div = doc.get("divergence")
    if isinstance(div, dict):
        ch = div.get("channel")
        s[en.R_DIV_CH] = STATE_NAMES.index(ch) if ch in STATE_NAMES else -1.0
        if div.get("blow_up_time_s") is not None:
            s[en.R_BLOWUP_K] = sample(div["blow_up_time_s"])
            s[en.R_BLOWUP_CH] = AXES.index(div["blow_up_channel"])
            s[en.R_MARGIN_PRE], s[en.R_MARGIN_RAW_PRE] = s[en.R_MIN_MARGIN], s[en.R_MIN_MARGIN_RAW]
            for key, slot in (("min_margin_flown", en.R_MIN_MARGIN), ("min_margin_raw_flown", en.R_MIN_MARGIN_RAW)):
                s[slot] = np.inf if div.get(key) is None else div[key]
    s[en.R_FIRST_VIOL_K] = sample(c.get("first_violation_time_s"))
    if c.get("first_violation_channel") is not None:
        s[en.R_VIOL_CH] = AXES.index(c["first_violation_channel"])
    s[en.R_SAT] = doc.get("rotor_saturated_samples", 0)
    for j, name in enumerate(STATE_NAMES):
        rms = (doc.get("estimation") or {}).get(name)
        if rms is not None:
            s[en.R_EST_SSE + j] = _sum_of_squares(float(rms), max(float(n), 1.0))
    limit = doc.get("events", {}).get("rotor_limit")
    if limit:
        s[en.R_SAT_K] = sample(limit["first_time_s"])
        s[en.R_SAT_ROTOR] = limit["first_rotor"] - 1
    return s


def _sum_of_squares(rms: float, n: float) -> float:
    """The sum whose sqrt(sum / n) is ``rms`` to the last bit (the sqrt is monotonic: step until it is)."""
    total = rms * rms * n
    for _ in range(64):
        got = float(np.sqrt(total / n))
        if got == rms:
            break
        total = float(np.nextafter(total, np.inf if got < rms else -np.inf))
    return total
