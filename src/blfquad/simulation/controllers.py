"""The registry of built-in controllers: name -> compiled id, packing and state initialization."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from blfquad.control import ftaqc, ftaqc_lag, pid, se3


@dataclass(frozen=True)
class ControllerSpec:
    name: str
    cid: int
    pack: Callable  # (header, gains, cfg) -> cp
    init: Callable  # cp -> cs
    summary: str


def _pack_pid(header: np.ndarray, g, cfg) -> np.ndarray:
    return pid.pack_pid(header, g.kp, g.ki, g.kd, g.i_limit)


REGISTRY: dict[str, ControllerSpec] = {
    "ftaqc": ControllerSpec(
        "ftaqc",
        1,
        ftaqc.pack_ftaqc,
        ftaqc.init_ftaqc,
        "the proposed finite-time adaptive quantized BLF controller (Section 3)",
    ),
    "fls-pid": ControllerSpec(
        "fls-pid",
        2,
        lambda h, g, cfg: pid.pack_fls_pid(h, g),
        pid.init_pid,
        "fuzzy self-tuning PID, the paper's FLS-PID baseline (ref. [30], documented stand-in)",
    ),
    "ftaqc-lag": ControllerSpec(
        "ftaqc-lag",
        4,
        ftaqc_lag.pack_ftaqc_lag,
        ftaqc_lag.init_ftaqc_lag,
        "ftaqc with the rotor lag and the sensing delay in the design: an actuator step, a predictor "
        "(docs/actuator-lag.md)",
    ),
    "pid": ControllerSpec("pid", 0, _pack_pid, pid.init_pid, "cascaded PID baseline (position -> attitude)"),
    "se3": ControllerSpec(
        "se3",
        3,
        se3.pack_se3,
        se3.init_se3,
        "SE(3) geometric tracking controller baseline (Lee, Leok, McClamroch 2010; RotorPy's SE3Control form)",
    ),
}
