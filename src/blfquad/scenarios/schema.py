"""The configuration schema (pydantic): every key of a scenario, with its default, unit and allowed range.

A scenario is a TOML document with these tables (docs/scenarios.md). Unknown keys, non-finite numbers (TOML allows
``nan`` and ``inf``), wrong types and out-of-range values are refused with a message naming the key.
Controller gains live in ``[controller.<name>]`` tables of a preset; flat keys in ``[controller]`` (for example
``--set controller.k1=[3,3,3,2,2,1.5]``) apply to the controller being flown.

A key that acts only under some settings (a kind, the backend) says so with ``json_schema_extra=applies(...)``
(scenarios/effect.py); :meth:`Config._no_setting_without_effect` refuses such a key set while it has no effect.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, ValidationInfo, model_validator

from blfquad.scenarios.disturbance_schema import DisturbanceConfig
from blfquad.scenarios.effect import applies, check_effect, inert_paths, never, never_reason, prune
from blfquad.scenarios.fields import NonNeg, PosFloat, PosVec6, Strict, Vec3, Vec6

__all__ = ["NonNeg", "PosFloat", "PosVec6", "Strict", "Vec3", "Vec6"]


class VehicleConfig(Strict):
    """Physical vehicle (defaults: Table 1, QDrone; see plant/params.py for sources)."""

    mass: PosFloat = Field(1.2, description="kg (Table 1)")
    arm_length: PosFloat = Field(0.2, description="m (Table 1)")
    thrust_coeff: PosFloat = Field(2.98e-6, description="N s^2/rad^2 (Table 1, k)")
    drag_coeff: PosFloat = Field(1.14e-7, description="N m s^2/rad^2 (Table 1, tau)")
    jxx: PosFloat = Field(0.01, description="kg m^2 (Table 1)")
    jyy: PosFloat = Field(0.01, description="kg m^2 (Table 1)")
    jzz: PosFloat = Field(0.015, description="kg m^2 (Table 1)")
    rotor_inertia: NonNeg = Field(3.357e-5, description="kg m^2 (rotor + propeller)")
    trans_drag: NonNeg = Field(0.25, description="kg/s, translational drag")
    rot_drag: NonNeg = Field(1e-3, description="N m s/rad, rotational drag")
    rotor_thrust_min: NonNeg = Field(0.0, description="N per rotor")
    rotor_thrust_max: PosFloat = Field(6.0, description="N per rotor")
    motor_tau_s: NonNeg = Field(0.0, description="s, first-order motor lag (0 = ideal)")
    gravity: PosFloat = Field(9.81, description="m/s^2")

    @model_validator(mode="after")
    def _limits(self) -> VehicleConfig:
        if self.rotor_thrust_max <= self.rotor_thrust_min:
            raise ValueError("rotor_thrust_max must be > rotor_thrust_min")
        if 4.0 * self.rotor_thrust_max <= self.mass * self.gravity:
            raise ValueError(
                f"rotor_thrust_max must exceed mass*gravity/4 = {self.mass * self.gravity / 4:.3g} N (cannot hover)"
            )
        return self


_UNMODELLED = "no built-in controller models it (the vehicle's drag and rotor inertia are the plant's)"


class NominalConfig(VehicleConfig):
    """The controller's model of the vehicle (``[nominal]``): what the scenario declares, Table 1 where it declares
    nothing (on the RotorPy backend: the ``plant.rotorpy_vehicle`` parameter set's eq.-2 equivalent). It does not
    follow ``[plant]`` (a file's, a ``--set``'s or a ``--vary``'s) unless ``follow_plant = true``: then every vehicle
    key that ``[nominal]`` leaves out is the flown plant's. ``motor_tau_s`` and ``sensing_delay_s`` are what the
    controller *assumes* about its rotors and its sensing, never copied from the plant (a plant whose lag differs
    is a model mismatch)."""

    follow_plant: bool = Field(False, description="the vehicle keys [nominal] leaves out are the flown [plant]'s")
    motor_tau_s: NonNeg = Field(0.0, description="s, the rotor lag the controller assumes (ftaqc-lag)")
    sensing_delay_s: NonNeg = Field(0.0, description="s, the position sensing delay the controller assumes (ftaqc-lag)")
    # the plant's keys no built-in controller models (the RBF networks learn the drag; none cancels the rotors'
    # gyroscopic torque): kept so [nominal] reads as [plant] does, refused when set (tests/test_effect_sweep.py)
    rotor_inertia: NonNeg = Field(3.357e-5, description="kg m^2", json_schema_extra=never(_UNMODELLED))
    trans_drag: NonNeg = Field(0.25, description="kg/s", json_schema_extra=never(_UNMODELLED))
    rot_drag: NonNeg = Field(1e-3, description="N m s/rad", json_schema_extra=never(_UNMODELLED))


# the keys of [nominal] that are assumptions of the controller, not copies of the true vehicle
ASSUMED_KEYS = ("motor_tau_s", "sensing_delay_s")
# the keys of [nominal] that follow [plant] (with follow_plant = true) when [nominal] leaves them out: not the
# ones no controller models
FROM_PLANT_KEYS = tuple(
    k for k in VehicleConfig.model_fields if k not in ASSUMED_KEYS and never_reason(NominalConfig, k) is None
)


def nominal_table(plant: dict[str, Any], nominal: dict[str, Any]) -> dict[str, Any]:
    """A ``[nominal]`` table with ``follow_plant = true`` completed from ``[plant]``: the plant's vehicle keys (not
    :data:`ASSUMED_KEYS`, which keep their own defaults), then the keys the table sets."""
    return {**{k: v for k, v in plant.items() if k in FROM_PLANT_KEYS}, **nominal}


NATIVE = applies({"backend": ["native"]})


class PlantConfig(VehicleConfig):
    """The true vehicle flown (``[plant]``), its backend and its faults."""

    backend: Literal["native", "rotorpy"] = Field("native", description="native: eq. 1; rotorpy: RotorPy Multirotor")
    rotorpy_vehicle: Literal["qdrone", "hummingbird", "crazyflie"] = Field(
        "qdrone",
        description="RotorPy parameter set (backend rotorpy)",
        json_schema_extra=applies({"backend": ["rotorpy"]}),
    )
    # no RotorPy counterpart: they act on the native plant only
    rotor_inertia: NonNeg = Field(3.357e-5, description="kg m^2 (rotor + propeller)", json_schema_extra=NATIVE)
    rot_drag: NonNeg = Field(1e-3, description="N m s/rad, rotational drag", json_schema_extra=NATIVE)
    # actuators unlike the controllers' first-order thrust model (docs/actuation.md): native plant, with a lag
    motor_tau_down_s: NonNeg = Field(
        0.0,
        description="s, the motor lag while a rotor slows down (0: motor_tau_s both ways; PX4's Iris SITL: 12.5 ms "
        "up, 25 ms down)",
        json_schema_extra=applies({"backend": ["native"], "motor_tau_s": {"not": [0.0]}}),
    )
    motor_lag_on: Literal["thrust", "speed"] = Field(
        "thrust",
        description="the first-order lag acts on the thrust, or on the rotor speed Omega with thrust k Omega^2",
        json_schema_extra=applies({"backend": ["native"], "motor_tau_s": {"not": [0.0]}}),
    )
    command_delay_s: float = Field(
        0.0,
        ge=0,
        lt=0.5,
        description="s, transport delay of the rotor commands (a host-to-vehicle link), rounded to whole control "
        "periods",
        json_schema_extra=NATIVE,
    )
    rotor_fault_index: Annotated[int, Field(ge=0, le=4)] = Field(0, description="rotor that loses effect (0: none)")
    rotor_fault_time_s: NonNeg = Field(
        0.0,
        description="s, when the rotor fault starts",
        json_schema_extra=applies({"rotor_fault_index": [1, 2, 3, 4]}),
    )
    rotor_fault_effectiveness: float = Field(
        0.8,
        ge=0,
        le=1,
        description="thrust fraction left after the fault",
        json_schema_extra=applies({"rotor_fault_index": [1, 2, 3, 4]}),
    )


# the wind acts through RotorPy's aerodynamics: the rotorpy backend, with its drag on (plant.trans_drag > 0)
_AERO: dict[str, Any] = {"plant.backend": ["rotorpy"], "plant.trans_drag": {"not": [0.0]}}


class WindConfig(Strict):
    """Wind for the RotorPy backend (RotorPy's wind models, world frame; docs/rotorpy.md). It acts through
    RotorPy's aerodynamic model (drag on the airspeed), so not on the native plant nor with aerodynamics off.

    ``constant``: ``velocity_m_s``. ``sinusoid``: ``velocity_m_s`` + A sin(2 pi f (t + phase)) per axis.
    ``dryden``: Dryden turbulence with mean ``velocity_m_s`` and intensity ``amplitude_m_s`` (RotorPy's model
    needs torch installed)."""

    kind: Literal["none", "constant", "sinusoid", "dryden"] = Field("none", json_schema_extra=applies(_AERO))
    velocity_m_s: Vec3 = Field(
        [0.0, 0.0, 0.0],
        description="m/s, constant wind, sinusoid offset or Dryden mean",
        json_schema_extra=applies({**_AERO, "kind": ["constant", "sinusoid", "dryden"]}),
    )
    amplitude_m_s: Vec3 = Field(  # a sinusoid of frequency 0 is sin(0) = 0 whatever its amplitude
        [0.0, 0.0, 0.0],
        description="m/s, sinusoid amplitude or Dryden sigma",
        json_schema_extra=applies(
            {**_AERO, "kind": ["dryden"]}, {**_AERO, "kind": ["sinusoid"], "frequency_hz": {"any_not": [0.0]}}
        ),
    )
    frequency_hz: Vec3 = Field(
        [0.0, 0.0, 0.0],
        description="Hz, sinusoid frequency",
        json_schema_extra=applies({**_AERO, "kind": ["sinusoid"], "amplitude_m_s": {"any_not": [0.0]}}),
    )
    phase_s: Vec3 = Field(
        [0.0, 0.0, 0.0],
        description="s, sinusoid phase offset",
        json_schema_extra=applies(
            {**_AERO, "kind": ["sinusoid"], "amplitude_m_s": {"any_not": [0.0]}, "frequency_hz": {"any_not": [0.0]}}
        ),
    )
    altitude_m: PosFloat = Field(
        2.0,
        description="m, Dryden model's operating altitude (length scales)",
        json_schema_extra=applies({**_AERO, "kind": ["dryden"]}),
    )


_PERIODIC = ["paper-helix", "circle", "figure-eight"]
Waypoint = Annotated[list[float], Field(min_length=5, max_length=5)]


class ReferenceConfig(Strict):
    """The reference trajectory (scenarios/reference.py): a periodic kind, ``hover``, ``waypoints`` (minimum-jerk
    segments between [t, x, y, z, psi] points), or ``callable``, a Python function set from the API."""

    kind: Literal["paper-helix", "circle", "figure-eight", "hover", "waypoints", "callable"] = "paper-helix"
    period_s: PosFloat = Field(30.0, description="s (Section 4: 30)", json_schema_extra=applies({"kind": _PERIODIC}))
    radius_m: NonNeg = Field(1.5, description="m (Section 4: 1.5)", json_schema_extra=applies({"kind": _PERIODIC}))
    height_amp_m: NonNeg = Field(
        1.5,
        description="m, A in z_d = A cos^2(wt) + z0 (Section 4: 1.5)",
        json_schema_extra=applies({"kind": ["paper-helix"]}),
    )
    altitude_m: float = Field(
        0.5, description="m, z0 (Section 4: 0.5)", json_schema_extra=applies({"kind": [*_PERIODIC, "hover"]})
    )
    yaw_amp_rad: float = Field(1.0, description="rad (Section 4: 1)", json_schema_extra=applies({"kind": _PERIODIC}))
    center_m: Annotated[list[float], Field(min_length=2, max_length=2)] = Field(
        [0.0, 0.0], description="m, (c_x, c_y)", json_schema_extra=applies({"kind": [*_PERIODIC, "hover"]})
    )
    points: list[Waypoint] = Field(
        default_factory=list,
        description="[[t, x, y, z, psi], ...] (s, m, rad): rest at each, minimum-jerk between",
        json_schema_extra=applies({"kind": ["waypoints"]}),
    )
    function: Callable[[float], Any] | None = Field(
        None,
        exclude=True,
        description="Python only: t -> the 12 reference values (simulate(..., reference=f))",
        json_schema_extra=applies({"kind": ["callable"]}),
    )

    @model_validator(mode="after")
    def _kind_needs(self) -> ReferenceConfig:
        if self.kind == "waypoints":
            if not self.points:
                raise ValueError("reference.points: kind 'waypoints' needs at least one point [t, x, y, z, psi]")
            times = [p[0] for p in self.points]
            if times[0] < 0.0:
                raise ValueError(f"reference.points: the first point's time must be >= 0, got {times[0]:g}")
            for i in range(1, len(times)):
                if not times[i] > times[i - 1]:
                    raise ValueError(
                        f"reference.points: times must increase, point {i} has t = {times[i]:g} after {times[i - 1]:g}"
                    )
        if self.kind == "callable" and self.function is None:
            raise ValueError(
                "reference.function: kind 'callable' needs a Python function t -> 12 values "
                "(blfquad.simulate(..., reference=f)); it cannot come from TOML"
            )
        return self


class InitialConfig(Strict):
    """The state at t = 0. ``position`` and ``euler`` left out start on the reference: its position at t = 0
    and level with its yaw (resolved before the flight and written into result.json)."""

    position: Vec3 | None = Field(None, description="m (default: the reference at t = 0)")
    velocity: Vec3 = Field([0.0, 0.0, 0.0], description="m/s")
    euler: Vec3 | None = Field(None, description="rad, (phi, theta, psi) (default: level, the reference yaw)")
    euler_rates: Vec3 = Field([0.0, 0.0, 0.0], description="rad/s")


class QuantizerConfig(Strict):
    """The hysteresis quantizer of eq. 3. ``rho`` acts even when it is off: ftaqc's law uses its kappa."""

    enabled: bool = True
    rho: float = Field(0.9, gt=0, lt=1, description="the paper's lambda (Table 2: 0.9)")
    u_min: PosFloat = Field(0.1, description="dead zone (Table 2: 0.1)", json_schema_extra=applies({"enabled": [True]}))
    placement: Literal["channels", "commands"] = Field(
        "channels",
        description="channels: u_1..u_6 of eq. 3; commands: U_1..U_4",
        json_schema_extra=applies({"enabled": [True]}),
    )
    trigger: Literal["none", "relative", "fixed"] = Field(
        "none",
        description="event trigger of the link: none sends every change (docs/quantizer.md)",
        json_schema_extra=applies({"enabled": [True]}),
    )
    trigger_threshold: NonNeg = Field(
        0.1,
        description="relative: delta_t of |Q(u) - v| >= delta_t |v| + m; fixed: m of |Q(u) - v| >= m",
        json_schema_extra=applies({"enabled": [True], "trigger": ["relative", "fixed"]}),
    )
    trigger_offset: NonNeg = Field(
        0.0,
        description="m of the relative rule (channel units)",
        json_schema_extra=applies({"enabled": [True], "trigger": ["relative"]}),
    )


# a Phi's eq.-8 keys act while it adjusts online: Phi_{i,1}'s own, or Phi_{i,2}'s (which takes them from [boundary])
_ADJUSTS = applies(
    {"kind": ["adjustable"], "adapt": [True]}, {"boundary2.kind": ["adjustable"], "boundary2.adapt": [True]}
)


class BoundaryConfig(Strict):
    """Phi_{i,1} of eqs. 7-8 (Table 2) and its comparison kinds (Figure 2). Phi_{i,2} ([boundary2]) takes
    ``tc_s``, the eq.-8 keys and ``alpha`` from this table."""

    kind: Literal["adjustable", "exponential", "constant"] = "adjustable"
    tc_s: PosFloat = Field(
        3.0,
        description="T_c, settling time (Table 2: 3)",
        json_schema_extra=applies({"kind": ["adjustable"]}, {"boundary2.kind": ["adjustable"]}),
    )
    mu0: PosFloat = Field(0.8, description="mu_{i,0}(0) (Table 2: 0.8)")
    mue: PosFloat = Field(0.7, description="mu_{i,e}(0) (Table 2: 0.7)")
    l: float = Field(1.1, gt=1, description="l_i > 1 (Table 2: 1.1)", json_schema_extra=_ADJUSTS)
    l_mu0: float = Field(0.8, gt=0, lt=1, description="l_{mu_{i,0}} (Table 2: 0.8)", json_schema_extra=_ADJUSTS)
    l_mue: float = Field(0.8, gt=0, lt=1, description="l_{mu_{i,e}} (Table 2: 0.8)", json_schema_extra=_ADJUSTS)
    a: float = Field(2.0, gt=1, description="a > 1 of eq. 8 (not given)", json_schema_extra=_ADJUSTS)
    dt_k_s: PosFloat = Field(0.3, description="transition time Delta t_k (not given)", json_schema_extra=_ADJUSTS)
    mu_star: PosFloat = Field(0.1, description="mu*, floor (not given)", json_schema_extra=_ADJUSTS)
    adapt: bool = Field(
        True, description="adjust online per eq. 8", json_schema_extra=applies({"kind": ["adjustable"]})
    )
    alpha: PosFloat = Field(
        1.5,
        description="1/s, eq. 9 (not given)",
        json_schema_extra=applies({"kind": ["exponential"]}, {"boundary2.kind": ["exponential"]}),
    )
    exp_final: PosFloat = Field(
        0.25, description="mu_e(m) used by eq. 9", json_schema_extra=applies({"kind": ["exponential"]})
    )
    scale: PosVec6 = Field([1.0] * 6, description="per-channel multiplier (x, y, z, phi, theta, psi)")

    @model_validator(mode="after")
    def _order(self) -> BoundaryConfig:
        if not self.mu0 > self.mue > self.mu_star:
            raise ValueError(f"need mu0 > mue > mu_star (eq. 8), got {self.mu0} > {self.mue} > {self.mu_star}")
        return self


class Boundary2Config(Strict):
    """Phi_{i,2}, the bound on z_{i,2} (Table 2 gives one set of boundary values; see docs/derivation.md)."""

    kind: Literal["adjustable", "exponential", "constant"] = "adjustable"
    mu0: PosFloat = Field(0.8, description="mu_{i,0}(0) of Phi_{i,2}")
    mue: PosFloat = Field(0.7, description="mu_{i,e}(0) of Phi_{i,2}")
    adapt: bool = Field(
        False, description="adjust Phi_{i,2} online too", json_schema_extra=applies({"kind": ["adjustable"]})
    )
    scale: PosVec6 = Field([1.0] * 6, description="per-channel multiplier")

    @model_validator(mode="after")
    def _order(self) -> Boundary2Config:
        if not self.mu0 > self.mue:
            raise ValueError(f"need mu0 > mue, got {self.mu0} > {self.mue}")
        return self


class LimitsConfig(Strict):
    u3_min: NonNeg = Field(4.9, description="m/s^2, floor on u_3 before eq. 51 (g/2)")
    tilt_max_rad: float = Field(0.6, gt=0, lt=1.5, description="rad, clip of phi_d, theta_d")
    box_m: PosFloat = Field(50.0, description="m, divergence box half-width")


_MOCAP = applies({"kind": ["mocap"]})
_DIFFERENCE = applies({"kind": ["mocap"], "estimator": ["difference"]})
_KALMAN = applies({"kind": ["mocap"], "estimator": ["kalman"]})

G0 = 9.80665  # [m/s^2] the standard gravity of a data sheet's g
# The IMU's defaults: the Bosch BMI088 (the Crazyflie 2.1's IMU), its data sheet BST-BMI088-DS001's typical
# figures where it gives one (docs/sensing.md); a figure it does not give is a stated choice.
BMI088 = {
    "accel_noise_density": 175e-6 * G0,  # 175 ug/sqrt(Hz) (data sheet, typical)
    "accel_bias_walk": 1e-4,  # not in the data sheet: chosen [m/s^3/sqrt(Hz)]
    "accel_bias_m_s2": 0.05,  # a residual after the pad's level calibration (the data sheet's offset: 20 mg)
    "gyro_noise_density": 0.014 * 3.141592653589793 / 180.0,  # 0.014 deg/s/sqrt(Hz) (data sheet, typical)
    "gyro_bias_walk": 1e-5,  # not in the data sheet: chosen [rad/s^2/sqrt(Hz)]
    "gyro_bias_rad_s": 0.005,  # a residual after the at-rest calibration (the data sheet's offset: 1 deg/s)
}
# the part's own figure that "absurd" is measured against (1,000 times it is refused): the data sheet's offsets
# for the biases, the defaults for the rest
BMI088_SCALE = {
    **BMI088,
    "accel_bias_m_s2": 20e-3 * G0,
    "gyro_bias_rad_s": 1.0 * 3.141592653589793 / 180.0,
    "kalman_accel_noise_density": BMI088["accel_noise_density"],
    "kalman_accel_bias_walk": BMI088["accel_bias_walk"],
}
ABSURD = 1000.0


class SensorConfig(Strict):
    """What the controller sees. ``ideal``: the true state. ``mocap``: motion-capture-like position (and
    orientation) at ``position_rate_hz`` with noise and latency, and one of two estimators: ``difference`` (the
    velocity from the filtered difference of those samples, attitude and rates as the truth with noise every
    step: plant/sensing.py) or ``kalman`` (an IMU, a BMI088's densities, and the flight stack's estimator fusing
    it with the delayed samples: plant/estimation.py, docs/sensing.md)."""

    kind: Literal["ideal", "mocap"] = "ideal"
    estimator: Literal["difference", "kalman"] = Field(
        "difference", description="difference (the default) or kalman (IMU + filter)", json_schema_extra=_MOCAP
    )
    position_rate_hz: PosFloat = Field(
        120.0, description="Hz, position sample rate (<= control rate)", json_schema_extra=_MOCAP
    )
    position_noise_m: NonNeg = Field(0.0005, description="m, std of position noise", json_schema_extra=_MOCAP)
    position_latency_s: NonNeg = Field(0.01, description="s, position latency (< 0.5 s)", json_schema_extra=_MOCAP)
    velocity_cutoff_hz: PosFloat = Field(
        15.0, description="Hz, low-pass on the differenced velocity", json_schema_extra=_DIFFERENCE
    )
    attitude_noise_rad: NonNeg = Field(
        0.002,
        description="rad, std of attitude noise (kalman: of the mocap orientation, at its rate)",
        json_schema_extra=_MOCAP,
    )
    rate_noise_rad_s: NonNeg = Field(0.01, description="rad/s, std of body-rate noise", json_schema_extra=_DIFFERENCE)
    accel_noise_density: NonNeg = Field(
        BMI088["accel_noise_density"],
        description="m/s^2/sqrt(Hz), accelerometer white noise",
        json_schema_extra=_KALMAN,
    )
    accel_bias_walk: NonNeg = Field(
        BMI088["accel_bias_walk"],
        description="m/s^3/sqrt(Hz), accelerometer bias random walk",
        json_schema_extra=_KALMAN,
    )
    accel_bias_m_s2: NonNeg = Field(
        BMI088["accel_bias_m_s2"], description="m/s^2, std of the initial accelerometer bias", json_schema_extra=_KALMAN
    )
    gyro_noise_density: NonNeg = Field(
        BMI088["gyro_noise_density"], description="rad/s/sqrt(Hz), gyro white noise", json_schema_extra=_KALMAN
    )
    gyro_bias_walk: NonNeg = Field(
        BMI088["gyro_bias_walk"], description="rad/s^2/sqrt(Hz), gyro bias random walk", json_schema_extra=_KALMAN
    )
    gyro_bias_rad_s: NonNeg = Field(
        BMI088["gyro_bias_rad_s"], description="rad/s, std of the initial gyro bias", json_schema_extra=_KALMAN
    )
    gyro_cutoff_hz: PosFloat = Field(
        80.0, description="Hz, the rates' 2nd-order low-pass (the Crazyflie firmware's)", json_schema_extra=_KALMAN
    )
    attitude_crossover_hz: PosFloat = Field(
        1.0, description="Hz, where the mocap orientation takes over from the gyro", json_schema_extra=_KALMAN
    )
    kalman_accel_noise_density: NonNeg | None = Field(
        None, description="m/s^2/sqrt(Hz), the filter's (None: accel_noise_density)", json_schema_extra=_KALMAN
    )
    kalman_accel_bias_walk: NonNeg | None = Field(
        None, description="m/s^3/sqrt(Hz), the filter's (None: accel_bias_walk)", json_schema_extra=_KALMAN
    )
    kalman_position_noise_m: NonNeg | None = Field(
        None, description="m, the filter's (None: position_noise_m)", json_schema_extra=_KALMAN
    )

    @model_validator(mode="after")
    def _latency(self) -> SensorConfig:
        if self.position_latency_s >= 0.5:
            raise ValueError(f"position_latency_s must be < 0.5 s, got {self.position_latency_s}")
        for key, scale in BMI088_SCALE.items():
            value = getattr(self, key)
            if value is not None and value > ABSURD * scale:
                raise ValueError(
                    f"sensor.{key} = {value:g} is over {ABSURD:g} times the BMI088's {scale:.3g}: refused as absurd"
                )
        return self


class MetricsConfig(Strict):
    """The window of MVTE and RMSVTE (docs/result-schema.md); the constraints count every sample."""

    from_s: NonNeg = Field(0.0, description="s, first sample counted (0: the whole flight, Table 3's reading)")


class Config(Strict):
    """A fully resolved scenario. ``Config.model_validate(table)`` is the one place a scenario is resolved: besides
    checking every key, it fills the derived defaults (:meth:`_nominal_from_plant`, :meth:`_start_on_reference`)
    and refuses a key set without effect (:meth:`_no_setting_without_effect`)."""

    scenario: str = "custom"
    duration_s: PosFloat = Field(60.0, description="s (two periods of the 30 s reference)")
    plant_dt_s: PosFloat = Field(
        0.001,
        description="s, RK4 step (RotorPy integrates each control interval itself)",
        json_schema_extra=applies({"plant.backend": ["native"]}),
    )
    control_dt_s: PosFloat = Field(0.001, description="s, controller sample time")
    seed: Annotated[int, Field(ge=0, le=2**32 - 1)] = 0
    plant: PlantConfig = PlantConfig()
    nominal: NominalConfig = Field(NominalConfig(), description="the controller's vehicle model")
    reference: ReferenceConfig = ReferenceConfig()
    disturbance: DisturbanceConfig = DisturbanceConfig()
    initial: InitialConfig = InitialConfig()
    quantizer: QuantizerConfig = QuantizerConfig()
    boundary: BoundaryConfig = BoundaryConfig()
    boundary2: Boundary2Config = Boundary2Config()
    limits: LimitsConfig = LimitsConfig()
    sensor: SensorConfig = SensorConfig()
    wind: WindConfig = WindConfig()
    metrics: MetricsConfig = MetricsConfig()
    controller: dict = Field(default_factory=dict, description="gains by controller name")

    @model_validator(mode="after")
    def _steps(self) -> Config:
        ratio = self.control_dt_s / self.plant_dt_s
        native = self.plant.backend == "native"  # RotorPy integrates each control interval with its own steps
        if native and (ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6):
            raise ValueError(
                f"control_dt_s ({self.control_dt_s}) must be a whole multiple of plant_dt_s ({self.plant_dt_s})"
            )
        if self.duration_s < self.control_dt_s:
            raise ValueError("duration_s must be at least control_dt_s")
        samples = self.duration_s / self.control_dt_s
        if abs(samples - round(samples)) > 1e-6 * max(1.0, samples):
            raise ValueError(
                f"duration_s ({self.duration_s}) must be a whole multiple of control_dt_s ({self.control_dt_s})"
            )
        if self.sensor.kind == "mocap" and self.sensor.position_rate_hz > 1.0 / self.control_dt_s + 1e-9:
            raise ValueError(
                f"sensor.position_rate_hz ({self.sensor.position_rate_hz}) must be <= the control rate "
                f"({1.0 / self.control_dt_s:g} Hz)"
            )
        se = self.sensor
        if se.kind == "mocap" and se.estimator == "kalman" and se.gyro_cutoff_hz >= 0.5 / self.control_dt_s:
            raise ValueError(
                f"sensor.gyro_cutoff_hz ({se.gyro_cutoff_hz:g}) must be below half the control rate "
                f"({0.5 / self.control_dt_s:g} Hz)"
            )
        if self.duration_s / self.control_dt_s > 5e7:
            raise ValueError("duration_s / control_dt_s must be at most 5e7 samples")
        delay = self.plant.command_delay_s / self.control_dt_s
        if abs(delay - round(delay)) > 1e-6 * max(1.0, delay):
            raise ValueError(
                f"plant.command_delay_s ({self.plant.command_delay_s}) must be a whole multiple of control_dt_s "
                f"({self.control_dt_s}): the commands change once a control period"
            )
        return self

    @model_validator(mode="before")
    @classmethod
    def _nominal_from_plant(cls, data: Any) -> Any:
        """With ``nominal.follow_plant = true``, the vehicle keys ``[nominal]`` leaves out are the plant's (the keys
        ``[plant]`` sets; :func:`nominal_table`); the keys of :data:`ASSUMED_KEYS` never follow the plant. Without
        it, ``[nominal]`` is what it declares, Table 1 elsewhere, whatever ``[plant]`` says."""
        if not isinstance(data, dict):
            return data
        nominal = data.get("nominal")  # a NominalConfig is resolved already (also what validate_assignment passes)
        if not isinstance(nominal, dict) or nominal.get("follow_plant") is not True:
            return data
        plant = data.get("plant", {})
        if isinstance(plant, BaseModel):  # the keys its table set, as from a TOML table
            plant = {k: getattr(plant, k) for k in plant.model_fields_set}
        if not isinstance(plant, dict):
            return data  # a malformed [plant] is refused by its own validation
        return {**data, "nominal": nominal_table(plant, nominal)}

    @model_validator(mode="after")
    def _start_on_reference(self) -> Config:
        """An initial position or attitude left out starts on the reference: its position at t = 0, level with
        its yaw."""
        initial = self.initial
        if initial.position is not None and initial.euler is not None:
            return self
        from blfquad.scenarios.reference import reference_at

        ref = [float(v) for v in reference_at(self.reference)]
        update: dict[str, list[float]] = {}
        if initial.position is None:
            update["position"] = ref[0:3]
        if initial.euler is None:
            update["euler"] = [0.0, 0.0, ref[9]]
        self.initial = initial.model_copy(update=update, deep=True)  # a new table: the one given is left as it was
        return self

    @model_validator(mode="after")
    def _no_setting_without_effect(self, info: ValidationInfo) -> Config:
        """A key set (by any file of the ``inherit`` chain, ``--set`` or Python) to a value other than its default
        while it has no effect is refused (scenarios/effect.py). A validation context ``{"varied": keys}`` checks
        those keys whatever their value (``--vary``); ``{"recheck": keys}`` checks only those keys (a batch's run:
        effect.keys_to_recheck)."""
        context = info.context if isinstance(info.context, dict) else {}
        check_effect(self, frozenset(context.get("varied", ())), context.get("recheck"))
        return self


def assumed_lag(cfg: Config) -> float:
    """The rotor lag the controller assumes: ``nominal.motor_tau_s``."""
    return cfg.nominal.motor_tau_s


def assumed_delay(cfg: Config) -> float:
    """The position sensing delay the controller assumes: ``nominal.sensing_delay_s``."""
    return cfg.nominal.sensing_delay_s


def effective_dump(cfg: Config) -> dict:
    """``cfg`` as result.json records it: ``model_dump(mode="json")`` without every key that had no effect
    (scenarios/effect.py; a table left empty, such as ``[wind]`` on the native plant, is left out). On the RotorPy
    backend the ``[plant]`` vehicle keys the scenario leaves out are RotorPy's own (result.json's
    ``rotorpy.params``), so they are left out too. A callable reference is recorded by its name."""
    inert: dict[str, str] = dict(inert_paths(cfg))
    if cfg.plant.backend == "rotorpy":
        inert.update(
            {f"plant.{k}": "RotorPy's" for k in VehicleConfig.model_fields if k not in cfg.plant.model_fields_set}
        )
    d = prune(cfg.model_dump(mode="json"), inert)
    if cfg.reference.kind == "callable":
        f = cfg.reference.function
        name = getattr(f, "__qualname__", type(f).__qualname__)
        d["reference"]["function"] = f"{getattr(f, '__module__', None) or '?'}.{name}"
    return d
