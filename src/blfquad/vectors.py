"""The two 12-vectors every controller step reads, named once: the (measured) state and the reference.

``meas`` (and the true state ``x`` of the plant, eq. 1) is laid out as :data:`STATE`; ``ref`` as
:data:`REFERENCE`. The compiled code indexes them with the module-level int constants below (``meas[X_PHI]``,
``ref[REF_PSI]``), which numba folds in; a loop over the three axes adds the axis to the first one
(``meas[X_VX + j]``, ``ref[REF_AX + j]``). :mod:`blfquad.plant.dynamics` re-exports ``N_STATE`` and
:mod:`blfquad.scenarios.reference` ``REF_SIZE``.
"""

from __future__ import annotations

from blfquad.layout import Layout

STATE = Layout(
    "X_",
    0,
    [
        ("X", 1, "position x [m] (world frame, z up)"),
        ("Y", 1, "position y [m]"),
        ("Z", 1, "position z [m]"),
        ("PHI", 1, "roll phi [rad] (ZYX Euler angles)"),
        ("THETA", 1, "pitch theta [rad]"),
        ("PSI", 1, "yaw psi [rad]"),
        ("VX", 1, "velocity x_dot [m/s]"),
        ("VY", 1, "velocity y_dot [m/s]"),
        ("VZ", 1, "velocity z_dot [m/s]"),
        ("PHI_DOT", 1, "Euler-angle rate phi_dot [rad/s] (eq. 1 is written in them)"),
        ("THETA_DOT", 1, "theta_dot [rad/s]"),
        ("PSI_DOT", 1, "psi_dot [rad/s]"),
    ],
    size="N_STATE",
)
(
    X_X, X_Y, X_Z, X_PHI, X_THETA, X_PSI, X_VX, X_VY, X_VZ, X_PHI_DOT, X_THETA_DOT, X_PSI_DOT, N_STATE
) = STATE.offsets()
STATE.check(globals())

REFERENCE = Layout(
    "REF_",
    0,
    [
        ("X", 1, "desired position x_d [m]"),
        ("Y", 1, "y_d [m]"),
        ("Z", 1, "z_d [m]"),
        ("VX", 1, "desired velocity x_d' [m/s]"),
        ("VY", 1, "y_d' [m/s]"),
        ("VZ", 1, "z_d' [m/s]"),
        ("AX", 1, "desired acceleration x_d'' [m/s^2]"),
        ("AY", 1, "y_d'' [m/s^2]"),
        ("AZ", 1, "z_d'' [m/s^2]"),
        ("PSI", 1, "desired yaw psi_d [rad]"),
        ("PSI_DOT", 1, "psi_d' [rad/s]"),
        ("PSI_DDOT", 1, "psi_d'' [rad/s^2]"),
    ],
    size="REF_SIZE",
)
(
    REF_X, REF_Y, REF_Z, REF_VX, REF_VY, REF_VZ, REF_AX, REF_AY, REF_AZ, REF_PSI, REF_PSI_DOT, REF_PSI_DDOT, REF_SIZE
) = REFERENCE.offsets()
REFERENCE.check(globals())
