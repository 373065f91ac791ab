"""Vehicle parameters: Table 1 of the paper (Quanser QDrone) and the coefficients a_1..a_11 of eq. 1.

The paper lists m, k, l, tau (the rotor drag coefficient, written b below), J_xx, J_yy, J_zz (Table 1) and calls
a_1..a_11 "unknown". A plant needs values, so they are derived here from physical parameters, each documented
(see also ``docs/derivation.md``, section "Plant"):

* a_1, a_2, a_3 = translational drag coefficient / m  (drag force -c_t * velocity, c_t in kg/s);
* a_4 = (J_yy - J_zz)/J_xx, a_7 = (J_zz - J_xx)/J_yy, a_10 = (J_xx - J_yy)/J_zz  (Euler's rigid-body equations);
* a_5 = J_r/J_xx, a_8 = -J_r/J_yy  (rotor gyroscopic effect, J_r the rotor + propeller inertia);
* a_6, a_9, a_11 = rotational drag coefficient / J  (aerodynamic friction torque -c_r * rate, c_r in N m s/rad).

The packed parameter vector (``P_*`` indices) is what the compiled engine reads.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from blfquad.layout import Layout
from blfquad.plant.sensing import SP_SIZE

G = 9.81  # gravity acceleration [m/s^2], eq. 1

PARAMS = Layout(
    "P_",
    0,
    [
        ("M", 1, "mass [kg]"),
        ("G", 1, "gravity [m/s^2]"),
        ("L", 1, "arm length l [m], eq. 2"),
        ("K", 1, "thrust coefficient k [N s^2/rad^2], f = k Omega^2"),
        ("B", 1, "rotor drag (torque) coefficient [N m s^2/rad^2] (Table 1's tau)"),
        ("JXX", 1, "inertia about body x [kg m^2]"),
        ("JYY", 1, "about body y [kg m^2]"),
        ("JZZ", 1, "about body z [kg m^2]"),
        ("JR", 1, "rotor inertia [kg m^2]"),
        ("A1", 11, "the drag and gyroscopic coefficients a_1 .. a_11 of eq. 1 [1/s]"),
        ("FMIN", 1, "per-rotor thrust limits [N]: the lower"),
        ("FMAX", 1, "the upper [N]"),
        ("MOTOR_TAU", 1, "first-order motor (thrust) lag time constant [s]; 0 = ideal"),
        ("FAULT_ROTOR", 1, "rotor (1..4) that loses effectiveness; 0 = none [1]"),
        ("FAULT_T", 1, "when [s]"),
        ("FAULT_EFF", 1, "fraction of its thrust it still produces [1]"),
        ("MOTOR_TAU_DOWN", 1, "the motor lag while a rotor slows down [s]; 0 = MOTOR_TAU both ways"),
        ("LAG_SPEED", 1, "1: the lag acts on the rotor speed (thrust k Omega^2), 0: on the thrust [flag]"),
        ("CMD_DELAY", 1, "transport delay of the rotor commands, in whole control intervals; 0 = none [steps]"),
        ("CMD_RING", 1, "where the commands' ring starts in the plant's auxiliary state (plant/native.py) [index]"),
        ("SENS", SP_SIZE, "sensor parameters (plant/sensing.py SP_*) [SP_* units]"),
    ],
    size="P_SIZE",
)
(
    P_M, P_G, P_L, P_K, P_B, P_JXX, P_JYY, P_JZZ, P_JR, P_A1, P_FMIN, P_FMAX, P_MOTOR_TAU, P_FAULT_ROTOR, P_FAULT_T,
    P_FAULT_EFF, P_MOTOR_TAU_DOWN, P_LAG_SPEED, P_CMD_DELAY, P_CMD_RING, P_SENS, P_SIZE
) = PARAMS.offsets()
PARAMS.check(globals())


@dataclass(frozen=True)
class Vehicle:
    """Physical parameters of a quadrotor. Defaults: Table 1 (QDrone) plus documented choices.

    Attributes (SI units):
        mass: 1.2 kg (Table 1).
        arm_length: l = 0.2 m (Table 1).
        thrust_coeff: k = 2.98e-6 N s^2/rad^2 (Table 1).
        drag_coeff: the rotor torque coefficient, Table 1's tau = 1.14e-7 N m s^2/rad^2. Eq. 2's tau is the
            ratio drag_coeff / thrust_coeff (a length, 0.0383 m): see docs/derivation.md.
        jxx, jyy, jzz: 0.01, 0.01, 0.015 kg m^2 (Table 1; the units printed there are off).
        rotor_inertia: J_r = 3.357e-5 kg m^2 (the generic parameter set Table 1's k and tau come from,
            Luukkonen 2011, "Modelling and control of quadcopter"; the paper gives none).
        trans_drag: c_t = 0.25 kg/s per axis (same source), so a_1 = a_2 = a_3 = 0.208 1/s.
        rot_drag: c_r = 1e-3 N m s/rad per axis (chosen: gives a_6 = a_9 = 0.1 1/s, a_11 = 0.067 1/s,
            a slow aerodynamic damping that the paper's model has but never quantifies).
        rotor_thrust_min: 0 N (rotors cannot push).
        rotor_thrust_max: 6.0 N per rotor, a thrust-to-weight ratio of 2.04 for 1.2 kg; at k = 2.98e-6 that
            is 1419 rad/s (13,550 rpm), typical of 4S-powered 250-class motors with 5-inch propellers.
        motor_tau_s: 0 (ideal rotors); set e.g. 0.02 for a first-order motor lag.
    """

    mass: float = 1.2
    arm_length: float = 0.2
    thrust_coeff: float = 2.98e-6
    drag_coeff: float = 1.14e-7
    jxx: float = 0.01
    jyy: float = 0.01
    jzz: float = 0.015
    rotor_inertia: float = 3.357e-5
    trans_drag: float = 0.25
    rot_drag: float = 1e-3
    rotor_thrust_min: float = 0.0
    rotor_thrust_max: float = 6.0
    motor_tau_s: float = 0.0
    gravity: float = G

    def coefficients(self) -> np.ndarray:
        """a_1 .. a_11 of eq. 1, derived as the module docstring says."""
        m, jx, jy, jz, jr = self.mass, self.jxx, self.jyy, self.jzz, self.rotor_inertia
        return np.array(
            [
                self.trans_drag / m,  # a1
                self.trans_drag / m,  # a2
                self.trans_drag / m,  # a3
                (jy - jz) / jx,  # a4
                jr / jx,  # a5
                self.rot_drag / jx,  # a6
                (jz - jx) / jy,  # a7
                -jr / jy,  # a8
                self.rot_drag / jy,  # a9
                (jx - jy) / jz,  # a10
                self.rot_drag / jz,  # a11
            ]
        )

    def pack(self) -> np.ndarray:
        """The flat float64 vector the compiled plant reads (indices ``P_*``)."""
        p = np.zeros(P_SIZE)
        p[P_M] = self.mass
        p[P_G] = self.gravity
        p[P_L] = self.arm_length
        p[P_K] = self.thrust_coeff
        p[P_B] = self.drag_coeff
        p[P_JXX] = self.jxx
        p[P_JYY] = self.jyy
        p[P_JZZ] = self.jzz
        p[P_JR] = self.rotor_inertia
        p[P_A1 : P_A1 + 11] = self.coefficients()
        p[P_FMIN] = self.rotor_thrust_min
        p[P_FMAX] = self.rotor_thrust_max
        p[P_MOTOR_TAU] = self.motor_tau_s
        return p

    @property
    def hover_thrust_per_rotor(self) -> float:
        """m g / 4 [N]."""
        return self.mass * self.gravity / 4.0
