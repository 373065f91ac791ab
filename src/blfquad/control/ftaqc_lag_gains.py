"""The gains of ``ftaqc-lag`` (control/ftaqc_lag.py): ftaqc's, then the actuator step, the predictor and the
actuation items of docs/actuation.md, each with its unit, range and the setting under which it acts."""

from __future__ import annotations

from pydantic import Field

from blfquad.control import ftaqc as ft
from blfquad.scenarios.effect import applies
from blfquad.scenarios.fields import NonNeg, NonNegVec6, PosFloat, PosVec6

# when a key acts (scenarios/effect.py; a per-channel rule on the whole vector: it acts when it acts on some channel)
# the actuator step's keys act with an assumed rotor lag (tau_n = 0: u = v); a condition on the config is checked for
# the keys the user sets (scenarios/effect.py check_effect)
_LAG = applies({"nominal.motor_tau_s": {"not": [0.0]}})
_GOV = applies({"governor_accel": {"not": [0.0]}})  # the start-up governor's keys, when it is on
_CERT = applies({"certainty": {"any": [True]}})  # item 9's bias, on the channels with certainty
_BIAS = applies({"certainty": {"any": [True]}, "bias_gain": {"any_not": [0.0]}})


class FtaqcLagGains(ft.FtaqcGains):
    """``ftaqc-lag`` (this module): ftaqc's gains, then the actuator step, the predictor, the smoothing rule
    and the Phi_{i,2} factors (docs/actuator-lag.md). The assumed lag and delay are in ``[nominal]``."""

    delta: PosVec6 = Field(  # item 4's delta_i replaces it where rate_bandwidth is set
        [0.1] * 6,
        description="delta_i of eq. 37 (Table 2)",
        json_schema_extra=applies({"rate_bandwidth": {"any": [0.0]}}),
    )

    k3: PosFloat = Field(25.0, description="1/s, k_3 of the actuator step (z_3' = -k_3 z_3)", json_schema_extra=_LAG)
    actuator_filter_wn: PosFloat = Field(
        150.0, description="rad/s, the actuator step's command filter (eq. 19 form)", json_schema_extra=_LAG
    )
    actuator_filter_damping: PosFloat = Field(0.8, description="its damping", json_schema_extra=_LAG)
    actuator_compensation: bool = Field(True, description="q_2' = -k_2 q_2 + (xi_3 - v) (eq. 25 pattern)")
    actuator_saturation_model: bool = Field(
        True, description="clip the actuator model to the nominal rotor limits", json_schema_extra=_LAG
    )
    predictor: bool = Field(
        True,
        description="carry the measurement over nominal.sensing_delay_s",
        json_schema_extra=applies({"nominal.sensing_delay_s": {"not": [0.0]}}),
    )
    rate_bandwidth: NonNegVec6 = Field(
        [0.0] * 6, description="rad/s, omega_i: delta_i = Delta^2/((1-kappa) omega_i Phi_2^2) (0: eq. 37's delta_i)"
    )
    delta_max: PosVec6 = Field([10.0] * 6, description="caps on that delta_i (the residual of the Lyapunov bound)")
    phi2_scale: PosVec6 = Field([1.0] * 6, description="factors on Phi_{i,2} (times boundary2.scale)")
    governor_accel: NonNeg = Field(0.0, description="m/s^2, start-up governor's acceleration budget (0: none)")
    governor_min_s: NonNeg = Field(0.5, description="s, the governor's shortest duration", json_schema_extra=_GOV)
    governor_max_s: NonNeg = Field(
        1.5, description="s, its longest duration (keep it below boundary.tc_s)", json_schema_extra=_GOV
    )
    kh_max: NonNeg = Field(
        0.0, description="item 7: eq. 37's slope K times the control step h stays <= this (0: no floor on delta_i)"
    )
    rotor_allocation: bool = Field(
        False, description="item 8: U_1..U_4 allocated within the nominal rotor limits, roll and pitch first, yaw last"
    )
    certainty: list[bool] = Field(
        [False] * 6,
        min_length=6,
        max_length=6,
        description="item 9, per channel: eq. 37 as printed (false), or u = -Delta + kappa * eq. 37 (true: Delta "
        "cancelled, only the quantizer's sector dominated; docs/actuation.md)",
    )
    bias_gain: NonNegVec6 = Field(
        [0.0] * 6, description="1/s, item 9: b_i' = gamma_b eta_i, the bias estimate", json_schema_extra=_CERT
    )
    bias_max: PosVec6 = Field([5.0] * 6, description="item 9: |b_i| <= b_max (channel units)", json_schema_extra=_BIAS)
    tilt_on_model: bool = Field(
        False,
        description="item 11: u_1, u_2 scaled by r = min(1, u_3 / (g + z_d'')) before eqs. 49-50, so the tilt is "
        "never steeper than eq. 49's and a lighter vehicle does not raise the x, y loop gain by m_n / m",
    )
    mass_ratio_s: NonNeg = Field(
        0.0,
        description="s, item 11: a low-pass time constant T_m on r (0: r of the sample)",
        json_schema_extra=applies({"tilt_on_model": [True]}),
    )
    actuator_limits: bool = Field(
        False,
        description="item 12: the actuator filter limited in magnitude (the nominal rotors' range: U_1 whole, each "
        "torque with the thrust at hover) and rate (the full range in tau_n), its difference to v compensated in q_2 "
        "(command-filtered backstepping, Farrell, Polycarpou, Sharma and Dong, IEEE TAC 2009)",
        json_schema_extra=_LAG,
    )
    barrier_floor: float = Field(
        1e-9, gt=0.0, lt=1.0, description="item 10: floor on (Phi^2 - z^2) / Phi^2 in the laws: past the barrier the "
        "gains stay at most 1/floor times their value at z = 0 (ftaqc: 1e-9, a numerical guard)",
    )
