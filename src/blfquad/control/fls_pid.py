"""``fls-pid``: the paper's FLS-PID baseline (ref. [30]; a documented stand-in, docs/fls_pid.md).

It runs the cascade of ``pid`` (control/pid.py) with every gain corrected online: K = K0 + K_scale * dK, where
(dKp, dKi, dKd) come from the classic self-tuning Mamdani rule base on (e, e-dot) scaled into [-3, 3]
(control/fuzzy.py). Its parameter block is pid's followed by the fuzzy scales (``pid.FZ_KPS``...).
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from blfquad.compiled import hot
from blfquad.control.pid import (
    CP_SIZE,
    CP_SIZE_FUZZY,
    FUZZY_PARAMS,
    FZ_ECS,
    FZ_ES,
    FZ_KDS,
    FZ_KIS,
    FZ_KPS,
    STATE,
    cascade_step,
    init_pid,
    pack_pid,
)
from blfquad.control.spec import ControllerSpec
from blfquad.scenarios.fields import NonNegVec6, PosFloat, PosVec6, Strict


class FlsPidGains(Strict):
    """Fuzzy self-tuning PID (this module): K = K0 + K_scale * dK per axis."""

    kp: PosVec6 = [6.25, 6.25, 6.25, 256.0, 256.0, 100.0]
    ki: NonNegVec6 = [1.0, 1.0, 1.5, 20.0, 20.0, 10.0]
    kd: PosVec6 = [4.5, 4.5, 4.5, 28.8, 28.8, 18.0]
    kp_scale: NonNegVec6 = [0.5, 0.5, 0.5, 20.0, 20.0, 8.0]
    ki_scale: NonNegVec6 = [0.1, 0.1, 0.15, 2.0, 2.0, 1.0]
    kd_scale: NonNegVec6 = [0.3, 0.3, 0.3, 2.0, 2.0, 1.2]
    e_scale: PosVec6 = Field([10.0, 10.0, 10.0, 20.0, 20.0, 20.0], description="maps e into [-3, 3]")
    ec_scale: PosVec6 = Field([3.0, 3.0, 3.0, 2.0, 2.0, 2.0], description="maps e-dot into [-3, 3]")
    i_limit: PosFloat = 2.0
    att_ref_wn: PosFloat = 40.0
    att_ref_damping: PosFloat = 0.8


def pack_fls_pid(header: np.ndarray, g: FlsPidGains, cfg: object = None) -> np.ndarray:
    """Parameter vector of ``fls-pid``: the PID block followed by the fuzzy scales."""
    cp = np.zeros(CP_SIZE_FUZZY)
    cp[:CP_SIZE] = pack_pid(header, g.kp, g.ki, g.kd, g.i_limit)
    cp[FZ_KPS : FZ_KPS + 6] = g.kp_scale
    cp[FZ_KIS : FZ_KIS + 6] = g.ki_scale
    cp[FZ_KDS : FZ_KDS + 6] = g.kd_scale
    cp[FZ_ES : FZ_ES + 6] = g.e_scale
    cp[FZ_ECS : FZ_ECS + 6] = g.ec_scale
    return cp


@hot()
def fls_pid_step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    """One control sample of the fuzzy self-tuning PID (``fls-pid``)."""
    cascade_step(t, meas, ref, cp, cs, out, True)


SPEC = ControllerSpec(
    name="fls-pid",
    summary="fuzzy self-tuning PID, the paper's FLS-PID baseline (ref. [30], documented stand-in)",
    gains=FlsPidGains,
    pack=pack_fls_pid,
    init=init_pid,
    step=fls_pid_step,
    colour="tab:blue",
    compile_s=32,
    cache=True,
    params=FUZZY_PARAMS,
    state=STATE,
)
