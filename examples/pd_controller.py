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
    tracking_error_e1,
)
from blfquad.control.registry import register
from blfquad.control.spec import ControllerSpec
from blfquad.layout import Layout
from blfquad.scenarios.fields import PosFloat, PosVec6, Strict
from blfquad.vectors import (  # the named 12-vectors: meas (and the state) X_*, ref REF_*
    REF_AX,
    REF_AY,
    REF_AZ,
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    REF_VX,
    REF_VY,
    REF_VZ,
    REF_X,
    REF_Y,
    REF_Z,
    X_PHI,
    X_PHI_DOT,
    X_PSI,
    X_PSI_DOT,
    X_THETA,
    X_THETA_DOT,
    X_VX,
    X_VY,
    X_VZ,
    X_X,
    X_Y,
    X_Z,
)

# the parameter block after the common header, declared once (blfquad/layout.py): its offsets follow from it
PARAMS = Layout(
    "",
    H_SIZE,
    [("KP", 6, "proportional gains (x, y, z, phi, theta, psi) [1/s^2]"), ("KD", 6, "derivative gains [1/s]")],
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
    ux = ref[REF_AX] + cp[KP] * (ref[REF_X] - meas[X_X]) + cp[KD] * (ref[REF_VX] - meas[X_VX])
    uy = ref[REF_AY] + cp[KP + 1] * (ref[REF_Y] - meas[X_Y]) + cp[KD + 1] * (ref[REF_VY] - meas[X_VY])
    uz = ref[REF_AZ] + cp[KP + 2] * (ref[REF_Z] - meas[X_Z]) + cp[KD + 2] * (ref[REF_VZ] - meas[X_VZ]) + cp[H_G]
    u1, phi_d, theta_d, phi_d_dot, theta_d_dot, phi_d_ddot, theta_d_ddot = position_stage(
        ux, uy, uz, ref[REF_PSI], cp, cs, out
    )
    u4 = phi_d_ddot + cp[KP + 3] * (phi_d - meas[X_PHI]) + cp[KD + 3] * (phi_d_dot - meas[X_PHI_DOT])
    u5 = theta_d_ddot + cp[KP + 4] * (theta_d - meas[X_THETA]) + cp[KD + 4] * (theta_d_dot - meas[X_THETA_DOT])
    e_psi, e_psi_dot = ref[REF_PSI] - meas[X_PSI], ref[REF_PSI_DOT] - meas[X_PSI_DOT]
    u6 = ref[REF_PSI_DDOT] + cp[KP + 5] * e_psi + cp[KD + 5] * e_psi_dot
    attitude_stage(u1, u4, u5, u6, cp, cs, out)
    e1 = out[OUT_Z1 : OUT_Z1 + 6]
    tracking_error_e1(meas, ref, phi_d, theta_d, e1)  # e_{i,1} against the references (eq. 18)
    monitor_constraints(t, e1, cp, cs, out)


SPEC = register(
    ControllerSpec("pd", "cascaded PD, a one-file example (examples/pd_controller.py)", PdGains, pack, init, step)
)
