"""A compiled controller in one file: a cascaded PD (no integrators), registered with one line.

    import blfquad, pd_controller            # importing the file registers "pd"
    res = blfquad.simulate("paper", controller="pd")

The controller gets everything the built-in ones get: the quantizer, the extraction of eqs. 49-51, the thrust
clamp, the mapping to rotor forces and the constraint monitor, through control/common.py's stages. Its engine is
compiled on its first use in each process (``cache=False``: numba's cache would not see an edit of this file).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from pydantic import Field

from blfquad.control.common import (
    H_G,
    H_SIZE,
    OUT_Z1,
    S_SIZE,
    attitude_stage,
    init_common_state,
    monitor_constraints,
    position_stage,
)
from blfquad.control.registry import register
from blfquad.control.spec import ControllerSpec
from blfquad.layout import Layout
from blfquad.scenarios.fields import PosFloat, PosVec6, Strict

# the parameter block after the common header, declared once (blfquad/layout.py): its offsets follow from it
PARAMS = Layout(
    "",
    H_SIZE,
    [("KP", 6, "proportional gains (x, y, z, phi, theta, psi)"), ("KD", 6, "derivative gains")],
    size="CP_SIZE",
)
KP, KD, CP_SIZE = PARAMS.offsets()


class PdGains(Strict):
    """Gains of the PD cascade (x, y, z, phi, theta, psi); the two att_ref keys configure the common header."""

    kp: PosVec6 = Field([6.25, 6.25, 6.25, 256.0, 256.0, 100.0], description="1/s^2")
    kd: PosVec6 = Field([4.5, 4.5, 4.5, 28.8, 28.8, 18.0], description="1/s")
    att_ref_wn: PosFloat = 40.0
    att_ref_damping: PosFloat = 0.8


def pack(header: np.ndarray, g: PdGains, cfg: object) -> np.ndarray:
    cp = np.zeros(CP_SIZE)
    cp[:H_SIZE] = header
    return PARAMS.pack(cp, KP=g.kp, KD=g.kd)


def init(cp: np.ndarray) -> np.ndarray:
    return init_common_state(cp, S_SIZE)


# _nrt=False: no reference counting, as the built-ins (blfquad/compiled.py); the engine's loop then counts none
# either (numba refuses to compile an allocation here). Not cached: numba's cache would not see blfquad change.
@njit(error_model="numpy", _nrt=False)
def step(t: float, meas: np.ndarray, ref: np.ndarray, cp: np.ndarray, cs: np.ndarray, out: np.ndarray) -> None:
    ux = ref[6] + cp[KP] * (ref[0] - meas[0]) + cp[KD] * (ref[3] - meas[6])
    uy = ref[7] + cp[KP + 1] * (ref[1] - meas[1]) + cp[KD + 1] * (ref[4] - meas[7])
    uz = ref[8] + cp[KP + 2] * (ref[2] - meas[2]) + cp[KD + 2] * (ref[5] - meas[8]) + cp[H_G]
    u1, phd, thd, phdd, thdd, phddd, thddd = position_stage(ux, uy, uz, ref[9], cp, cs, out)
    u4 = phddd + cp[KP + 3] * (phd - meas[3]) + cp[KD + 3] * (phdd - meas[9])
    u5 = thddd + cp[KP + 4] * (thd - meas[4]) + cp[KD + 4] * (thdd - meas[10])
    u6 = ref[11] + cp[KP + 5] * (ref[9] - meas[5]) + cp[KD + 5] * (ref[10] - meas[11])
    attitude_stage(u1, u4, u5, u6, cp, cs, out)
    e1 = out[OUT_Z1 : OUT_Z1 + 6]
    e1[0], e1[1], e1[2] = meas[0] - ref[0], meas[1] - ref[1], meas[2] - ref[2]
    e1[3], e1[4], e1[5] = meas[3] - phd, meas[4] - thd, meas[5] - ref[9]
    monitor_constraints(t, e1, cp, cs, out)


SPEC = register(
    ControllerSpec("pd", "cascaded PD, a one-file example (examples/pd_controller.py)", PdGains, pack, init, step)
)
