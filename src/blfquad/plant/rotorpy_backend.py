"""The RotorPy plant backend (``plant.backend = "rotorpy"``): RotorPy's ``Multirotor`` (an independent
simulator: quaternion rigid body, rotor-speed dynamics, rotor and frame drag, wind) behind blfquad's plant
interface (:class:`RotorPyPlant`), so that the Python closed loop (simulation/loop.py) flies any controller on
it with the native backend's metrics, log layout, result.json and trajectory file. This module is an adapter
only: it imports nothing from the simulation layer.

One control sample k (t_k = k h, h = ``control_dt_s``), the loop's steps with this plant:

1. RotorPy's state (position, velocity, quaternion [i, j, k, w], body rates) -> eq. 1's 12-vector (ZYX Euler
   angles and Euler rates, plant/attitude.py; psi is unwrapped to stay continuous), and through the native
   sensor model of ``[sensor]`` (plant/sensing.py, same seed, same noise) to the measurement;
2. the reference, then the controller (compiled or not) writes rotor forces out[OUT_F:];
3. ``engine.record_sample``: the native bookkeeping (clip to the vehicle's rotor limits, metrics, constraint
   counts, log row);
4. the clipped forces (blfquad's rotor numbering of eq. 2) -> the body wrench by eq. 2 with the *vehicle's*
   geometry -> RotorPy's own allocation ``TM_to_f`` -> ``cmd_motor_speeds`` = sqrt(f/k_eta). For the QDrone
   set (built in eq. 2's numbering) this map is the identity; hummingbird and crazyflie number their rotors
   from front-left and spin them in the mirrored pattern, so the map is a renumbering for thrust, roll and pitch
   plus a yaw flip, which no renumbering alone can express (tests/test_rotorpy.py checks each axis);
5. RotorPy integrates one control interval with the speeds held (``Multirotor.step``: ``solve_ivp`` RK45, its
   default), with the wind of ``[wind]`` evaluated at t_k and the ``[disturbance]`` d_1..d_6 added as
   accelerations exactly as eq. 1 adds them (:class:`DisturbedMultirotor`); a ``plant.rotor_fault_*`` scales
   the speed of the RotorPy rotor in that rotor's quadrant by sqrt(effectiveness) (its thrust and torque by
   the effectiveness, as the native plant does) from the fault time;
6. ``engine.check_divergence`` on the new state.

Why ``cmd_motor_speeds``: the controllers end in four rotor forces (their own allocation, eq. 2 inverted), so
the lowest-level command RotorPy takes is the faithful one; ``cmd_ctbm`` would only re-run the same
allocation inside RotorPy, and ``cmd_ctbr``/``cmd_ctatt`` would replace the controllers' attitude loops by
RotorPy's. The vehicle's parameter set comes from ``plant.rotorpy_vehicle``; the ``[plant]`` keys a scenario
sets explicitly override their RotorPy counterparts (:func:`rotorpy_setup`, docs/rotorpy.md), and the
controllers' nominal model (``[nominal]``) defaults to the declared vehicle's eq.-2 equivalent (mass, inertia,
arm, k, b, rotor limits) instead of Table 1 (the flown one's with ``nominal.follow_plant = true``).
"""

from __future__ import annotations

import copy
import importlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rotorpy  # noqa: F401  (without the extra this raises ImportError: runner.py turns it into exit 2)
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.wind.default_winds import ConstantWind, NoWind, SinusoidWind

from blfquad.errors import ConfigError
from blfquad.plant import qdrone_rotorpy_params
from blfquad.plant.attitude import body_rates, euler_rates, euler_to_quat, quat_to_euler
from blfquad.plant.dynamics import N_STATE
from blfquad.plant.params import Vehicle
from blfquad.scenarios.disturbance import D_COUNT, disturbance
from blfquad.scenarios.schema import ASSUMED_KEYS, Config, NominalConfig, VehicleConfig, WindConfig
from blfquad.vectors import (
    REF_AX,
    REF_AZ,
    REF_PSI,
    REF_PSI_DDOT,
    REF_PSI_DOT,
    REF_VX,
    REF_VZ,
    REF_X,
    REF_Z,
    X_PHI,
    X_PHI_DOT,
    X_PSI,
    X_PSI_DOT,
    X_THETA,
    X_THETA_DOT,
    X_VX,
    X_VZ,
    X_X,
    X_Z,
)

VEHICLES = ("qdrone", "hummingbird", "crazyflie")
GRAVITY = 9.81  # RotorPy's
CONTROL_ABSTRACTION = "cmd_motor_speeds"

# [plant] keys with a RotorPy counterpart (an explicitly set one overrides the parameter set)
_DIRECT = {"mass": "mass", "jxx": "Ixx", "jyy": "Iyy", "jzz": "Izz", "thrust_coeff": "k_eta", "drag_coeff": "k_m"}
# rotor_inertia and rot_drag have none: the schema refuses them on this backend (scenarios/schema.py PlantConfig)


def vehicle_params(name: str) -> dict:
    """A fresh copy of a RotorPy parameter set: ``qdrone`` (Table 1, plant/qdrone_rotorpy_params.py) or
    RotorPy's own ``hummingbird`` / ``crazyflie``."""
    if name == "qdrone":
        return copy.deepcopy(qdrone_rotorpy_params.quad_params)
    if name in VEHICLES:
        mod = importlib.import_module(f"rotorpy.vehicles.{name}_params")
        return copy.deepcopy(mod.quad_params)
    raise ConfigError(f"plant.rotorpy_vehicle: must be one of {', '.join(VEHICLES)}, got {name!r}")


def moment_arm(params: dict) -> float:
    """The per-axis moment arm l of eq. 2 for a RotorPy geometry: mean |x| and |y| of the rotor positions."""
    pos = np.array([params["rotor_pos"][k] for k in params["rotor_pos"]], dtype=float)
    return float(np.mean(np.abs(pos[:, :2])))


def hover_speed(params: dict) -> float:
    """Rotor speed at hover, sqrt(m g / (4 k_eta)) [rad/s]."""
    return float(np.sqrt(params["mass"] * GRAVITY / (4.0 * params["k_eta"])))


def equivalent_vehicle(params: dict, aero: bool = True) -> VehicleConfig:
    """The eq.-2 vehicle closest to a RotorPy parameter set: mass, inertia, moment arm, k, b, rotor limits and
    time constant, and the hover-equivalent linear drags of its rotor drag (translational 4 k_d Omega_h,
    rotational 4 k_z Omega_h l^2, from the hubs' airspeed under body rates); RotorPy has no rotor gyroscopic
    term (J_r = 0). It is the controllers' default nominal model on the rotorpy backend."""
    k = params["k_eta"]
    l = moment_arm(params)
    wh = hover_speed(params)
    return VehicleConfig(
        mass=float(params["mass"]),
        arm_length=l,
        thrust_coeff=float(k),
        drag_coeff=float(params["k_m"]),
        jxx=float(params["Ixx"]),
        jyy=float(params["Iyy"]),
        jzz=float(params["Izz"]),
        rotor_inertia=0.0,
        trans_drag=float(4.0 * params.get("k_d", 0.0) * wh) if aero else 0.0,
        rot_drag=float(4.0 * params.get("k_z", 0.0) * wh * l * l) if aero else 0.0,
        rotor_thrust_min=float(k * params["rotor_speed_min"] ** 2),
        rotor_thrust_max=float(k * params["rotor_speed_max"] ** 2),
        motor_tau_s=float(params["tau_m"]),
        gravity=GRAVITY,
    )


def native_equivalent_sets(name: str) -> list[str]:
    """``--set`` overrides that make the native plant the RotorPy vehicle's eq.-1 equivalent (crosscheck);
    none for ``qdrone``, whose parameter set is built from the native plant's Table 1 values."""
    if name == "qdrone":
        return []
    v = equivalent_vehicle(vehicle_params(name))
    keys = ("mass", "arm_length", "thrust_coeff", "drag_coeff", "jxx", "jyy", "jzz", "rotor_inertia")
    keys += ("trans_drag", "rot_drag", "rotor_thrust_min", "rotor_thrust_max")
    return [f"plant.{key}={getattr(v, key)!r}" for key in keys]


@dataclass
class RotorPySetup:
    """One RotorPy flight's vehicle: the effective parameter set and how it was derived."""

    name: str
    params: dict
    vehicle: VehicleConfig  # eq.-2 equivalent: rotor limits of the bookkeeping, default nominal model
    cfg: Config  # the config with the nominal model resolved
    aero: bool
    ideal_motors: bool
    gravity: float
    notes: list[str] = field(default_factory=list)


def rotorpy_setup(cfg: Config) -> RotorPySetup:
    """The RotorPy vehicle of a config: ``plant.rotorpy_vehicle``'s parameter set with every ``[plant]`` key
    the scenario set explicitly mapped onto its counterpart (docs/rotorpy.md):

    mass, jxx/jyy/jzz, thrust_coeff (k_eta), drag_coeff (k_m) directly; arm_length scales the rotor positions;
    rotor_thrust_min/max set the rotor speed limits sqrt(f/k_eta); motor_tau_s sets tau_m, and 0 means ideal
    rotors (their speeds are set to the command at every sample); trans_drag = 0 switches RotorPy's
    aerodynamics off (frame and rotor drag, and with them the wind), > 0 sets k_d = k_z = trans_drag /
    (4 Omega_hover); gravity replaces RotorPy's 9.81. rotor_inertia and rot_drag have no RotorPy counterpart (the
    schema refuses them here). The nominal model defaults to the eq.-2 equivalent of the parameter set as
    declared (``[plant]`` keys do not move it), or, with ``nominal.follow_plant = true``, of the vehicle flown;
    keys set in ``[nominal]`` override it.
    """
    plant = cfg.plant
    if cfg.wind.kind == "dryden":
        dryden_class()  # refuse before the flight
    params = vehicle_params(plant.rotorpy_vehicle)
    given = plant.model_fields_set
    notes: list[str] = []
    for key, rp_key in _DIRECT.items():
        if key in given:
            params[rp_key] = float(getattr(plant, key))
    if "arm_length" in given:
        scale = plant.arm_length / moment_arm(params)
        params["rotor_pos"] = {k: scale * np.asarray(v, dtype=float) for k, v in params["rotor_pos"].items()}
    if "rotor_thrust_min" in given:
        params["rotor_speed_min"] = float(np.sqrt(plant.rotor_thrust_min / params["k_eta"]))
    if "rotor_thrust_max" in given:
        params["rotor_speed_max"] = float(np.sqrt(plant.rotor_thrust_max / params["k_eta"]))
    ideal = False
    if "motor_tau_s" in given:
        if plant.motor_tau_s > 0.0:
            params["tau_m"] = float(plant.motor_tau_s)
        else:
            ideal = True
    aero = True
    if "trans_drag" in given:
        if plant.trans_drag > 0.0:
            params["k_d"] = params["k_z"] = float(plant.trans_drag / (4.0 * hover_speed(params)))
        else:
            aero = False
    gravity = float(plant.gravity) if "gravity" in given else GRAVITY
    try:
        veh = equivalent_vehicle(params, aero).model_copy(update={"gravity": gravity})
        veh = VehicleConfig(**veh.model_dump())
    except ValueError as exc:
        raise ConfigError(f"plant: the RotorPy vehicle is invalid ({exc})") from None
    if ideal:
        veh = veh.model_copy(update={"motor_tau_s": 0.0})
    # the controller's model: the declared vehicle's equivalent (plant.rotorpy_vehicle's parameter set as it is,
    # so a [plant] key does not move it), or with nominal.follow_plant the flown vehicle's; then the keys [nominal]
    # sets. The rotor lag and sensing delay are what the controller assumes, never the vehicle's own tau_m
    declared = equivalent_vehicle(vehicle_params(plant.rotorpy_vehicle))
    base = veh if cfg.nominal.follow_plant else declared
    nom = {k: v for k, v in base.model_dump().items() if k not in ASSUMED_KEYS}
    nom.update({k: getattr(cfg.nominal, k) for k in cfg.nominal.model_fields_set})
    nom.update({k: getattr(cfg.nominal, k) for k in (*ASSUMED_KEYS, "follow_plant")})
    nominal = NominalConfig(**nom)
    cfg2 = cfg.model_copy(update={"nominal": nominal})
    return RotorPySetup(plant.rotorpy_vehicle, params, veh, cfg2, aero, ideal, gravity, notes)


def fault_rotor(params: dict, blf_rotor: int) -> int:
    """The RotorPy rotor (0..3) in the quadrant of blfquad's rotor ``blf_rotor`` (1..4, eq. 2's numbering:
    rear left, front left, front right, rear right)."""
    sx, sy = {1: (-1, 1), 2: (1, 1), 3: (1, -1), 4: (-1, -1)}[blf_rotor]
    for i, key in enumerate(params["rotor_pos"]):
        p = params["rotor_pos"][key]
        if np.sign(p[0]) == sx and np.sign(p[1]) == sy:
            return i
    raise ConfigError(f"plant.rotor_fault_index: the RotorPy vehicle has no rotor where rotor {blf_rotor} is")


def allocation(params: dict, veh: VehicleConfig) -> np.ndarray:
    """The 4x4 map from blfquad's rotor forces (eq. 2's numbering) to RotorPy's rotor forces: eq. 2 with the
    vehicle's own geometry gives the body wrench [T, M_x, M_y, M_z], RotorPy's ``TM_to_f`` allocates it."""
    l, c = veh.arm_length, veh.drag_coeff / veh.thrust_coeff
    eq2 = np.array([[1.0, 1.0, 1.0, 1.0], [l, l, -l, -l], [l, -l, -l, l], [c, -c, c, -c]])
    pos = [np.asarray(params["rotor_pos"][k], dtype=float) for k in params["rotor_pos"]]
    f_to_tm = np.vstack(
        (
            np.ones(4),
            [p[1] for p in pos],  # M_x = sum y_i f_i
            [-p[0] for p in pos],  # M_y = -sum x_i f_i
            (params["k_m"] / params["k_eta"]) * np.asarray(params["rotor_directions"], dtype=float),
        )
    )
    return np.linalg.solve(f_to_tm, eq2)


def speeds_from_forces(f: np.ndarray, k_eta: float) -> np.ndarray:
    """Rotor speeds sign(f) sqrt(|f|/k_eta), as RotorPy's own controllers compute them (its plant clips)."""
    return np.sign(f) * np.sqrt(np.abs(f) / k_eta)


class DisturbedMultirotor(Multirotor):
    """RotorPy's Multirotor plus blfquad's disturbances d_1..d_6 (scenarios/disturbance.py) entering as eq. 1
    has them: d_1..d_3 on the world-frame acceleration, d_4..d_6 on the Euler-angle accelerations, i.e.
    E(phi, theta) (d_4, d_5, d_6) on the body-rate derivative (plant/attitude.py). ``t0`` is the absolute time
    of the interval RotorPy is integrating (its ODE time starts at 0 in every step)."""

    def __init__(self, quad_params: dict, dp: np.ndarray, **kwargs: Any) -> None:
        super().__init__(quad_params, **kwargs)
        self.dp = dp
        self.t0 = 0.0

    def _s_dot_fn(self, t: float, s: np.ndarray, cmd_rotor_speeds: np.ndarray) -> np.ndarray:
        s_dot = super()._s_dot_fn(t, s, cmd_rotor_speeds)
        d0, d1, d2, d3, d4, d5 = disturbance(self.t0 + t, self.dp)
        s_dot[3] += d0
        s_dot[4] += d1
        s_dot[5] += d2
        q = s[6:10] / np.linalg.norm(s[6:10])
        phi, theta, _ = quat_to_euler(q[0], q[1], q[2], q[3])
        a, b, c = body_rates(phi, theta, d3, d4, d5)  # E(phi, theta) is linear in its rate argument
        s_dot[10] += a
        s_dot[11] += b
        s_dot[12] += c
        return s_dot


class _OffsetWind:
    """A constant wind plus another RotorPy wind model (world frame)."""

    def __init__(self, offset: np.ndarray, inner: Any) -> None:
        self.offset = np.asarray(offset, dtype=float)
        self.inner = inner

    def update(self, t: float, position: np.ndarray) -> np.ndarray:
        return self.offset + np.asarray(self.inner.update(t, position), dtype=float)


def dryden_class() -> type:
    """RotorPy's DrydenGust, or ConfigError: RotorPy 3.0's Dryden module imports torch."""
    try:
        from rotorpy.wind.dryden_winds import DrydenGust
    except ImportError as exc:
        raise ConfigError(
            f"wind.kind: 'dryden' needs RotorPy's Dryden model, which imports torch ({exc}); "
            "pip install torch, or choose none, constant or sinusoid"
        ) from None
    return DrydenGust


def make_wind(wc: WindConfig, dt: float) -> Any:
    """A RotorPy wind model for ``[wind]`` (world frame, m/s)."""
    if wc.kind == "none":
        return NoWind()
    if wc.kind == "constant":
        return ConstantWind(*wc.velocity_m_s)
    if wc.kind == "sinusoid":
        inner = SinusoidWind(np.array(wc.amplitude_m_s), np.array(wc.frequency_hz), np.array(wc.phase_s))
        return _OffsetWind(np.array(wc.velocity_m_s), inner)
    return dryden_class()(
        dt=dt, avg_wind=np.array(wc.velocity_m_s), sig_wind=np.array(wc.amplitude_m_s), altitude=wc.altitude_m
    )


def rotorpy_state(x: np.ndarray, speeds: np.ndarray) -> dict:
    """RotorPy's state dict for eq. 1's 12-vector x and rotor speeds."""
    q = euler_to_quat(x[X_PHI], x[X_THETA], x[X_PSI])
    w = body_rates(x[X_PHI], x[X_THETA], x[X_PHI_DOT], x[X_THETA_DOT], x[X_PSI_DOT])
    return {
        "x": np.array(x[X_X : X_Z + 1], dtype=float),
        "v": np.array(x[X_VX : X_VZ + 1], dtype=float),
        "q": np.array(q),
        "w": np.array(w),
        "wind": np.zeros(3),
        "rotor_speeds": np.array(speeds, dtype=float),
    }


def blf_state(state: dict, psi_prev: float, x: np.ndarray) -> None:
    """Eq. 1's 12-vector from RotorPy's state into x, with psi unwrapped to the branch nearest ``psi_prev``."""
    q = state["q"]
    phi, theta, psi = quat_to_euler(q[0], q[1], q[2], q[3])
    psi = psi_prev + (psi - psi_prev + np.pi) % (2.0 * np.pi) - np.pi
    w = state["w"]
    x[X_X : X_Z + 1] = state["x"]
    x[X_PHI], x[X_THETA], x[X_PSI] = phi, theta, psi
    x[X_VX : X_VZ + 1] = state["v"]
    x[X_PHI_DOT], x[X_THETA_DOT], x[X_PSI_DOT] = euler_rates(phi, theta, w[0], w[1], w[2])


def _rotorpy_version() -> str:
    from importlib.metadata import version

    return version("rotorpy")


def _jsonable(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _info(su: RotorPySetup) -> dict:
    return {
        "backend": "rotorpy",
        "rotorpy": {
            "version": _rotorpy_version(),
            "vehicle": su.name,
            "control_abstraction": CONTROL_ABSTRACTION,
            "aero": su.aero,
            "ideal_motors": su.ideal_motors,
            "integrator": "Multirotor.step: scipy solve_ivp RK45 over each control interval (RotorPy's default)",
            "wind": su.cfg.wind.kind,
            "notes": su.notes,
            "equivalent_vehicle": su.vehicle.model_dump(mode="json"),
            "params": _jsonable(su.params),
        },
    }


class RotorPyPlant:
    """RotorPy's ``Multirotor`` as a :class:`blfquad.simulation.loop.Plant` (steps 1, 4, 5 of the module
    docstring): ``su`` the vehicle (:func:`rotorpy_setup`), ``dp`` the disturbance (scenarios/disturbance.py).
    ``state`` is RotorPy's own state dict, for controllers with RotorPy's interface. A ``native`` command in
    :meth:`advance` is four rotor speeds [rad/s], flown instead of the forces."""

    def __init__(self, su: RotorPySetup, dp: np.ndarray) -> None:
        cfg = su.cfg
        self.su = su
        self.h = cfg.control_dt_s
        params = su.params
        kw: dict[str, Any] = {"control_abstraction": CONTROL_ABSTRACTION, "aero": su.aero}
        if int(dp[D_COUNT]) == 0:  # no disturbance term
            self.plant = Multirotor(params, **kw)
        else:
            self.plant = DisturbedMultirotor(params, dp, **kw)
        if su.gravity != GRAVITY:
            self.plant.g = su.gravity
            self.plant.weight = np.array([0.0, 0.0, -self.plant.mass * su.gravity])
        self.wind = make_wind(cfg.wind, self.h)
        self.amap = allocation(params, su.vehicle)
        fields = set(Vehicle.__dataclass_fields__)
        veh = Vehicle(**{k: v for k, v in su.vehicle.model_dump().items() if k in fields})
        self.limits = veh.pack()  # rotor limits for the bookkeeping's clip
        self.k_eta, self.w_min, self.w_max = params["k_eta"], params["rotor_speed_min"], params["rotor_speed_max"]
        pl = cfg.plant
        self.fault_time = pl.rotor_fault_time_s
        self.faulty = fault_rotor(params, pl.rotor_fault_index) if pl.rotor_fault_index else -1
        self.fault_gain = float(np.sqrt(pl.rotor_fault_effectiveness))  # thrust and torque scale with speed^2
        self.seed = cfg.seed
        self.info = _info(su)
        self.x = np.zeros(N_STATE)
        self.aux = np.zeros(4)
        self.state: dict = {}
        self._rng_state: Any = None

    def reset(self, x0: np.ndarray, aux0: np.ndarray) -> None:
        """Start at eq. 1's ``x0`` with the rotors at hover speed; seeds numpy's global generator (RotorPy's
        Dryden model draws from it) with the config's seed, restored by :meth:`close`."""
        self.x = x0.copy()
        self.aux = aux0.copy()
        f0 = np.full(4, self.su.vehicle.mass * self.su.gravity / 4.0)
        speeds = np.clip(speeds_from_forces(self.amap @ f0, self.k_eta), self.w_min, self.w_max)
        self.state = rotorpy_state(self.x, speeds)
        self._rng_state = np.random.get_state()
        np.random.seed(self.seed)

    def advance(self, k: int, t: float, f_cmd: np.ndarray, native: object = None) -> None:
        """One control interval with the rotor speeds held: ``native`` speeds, or those of ``f_cmd`` mapped by
        :func:`allocation`; a rotor fault scales its rotor's speed; a failed integration sets x to NaN."""
        if native is None:
            speeds = speeds_from_forces(self.amap @ f_cmd, self.k_eta)
        else:
            speeds = np.asarray(native, dtype=float)
        if self.faulty >= 0 and t >= self.fault_time:
            speeds = speeds.copy()
            speeds[self.faulty] *= self.fault_gain
        state = self.state
        if self.su.ideal_motors:
            state["rotor_speeds"] = np.clip(speeds, self.w_min, self.w_max)
        state["wind"] = np.asarray(self.wind.update(t, state["x"]), dtype=float)
        self.plant.t0 = t
        try:
            self.state = self.plant.step(state, {CONTROL_ABSTRACTION: speeds}, self.h)
            blf_state(self.state, self.x[X_PSI], self.x)
        except (ValueError, FloatingPointError, OverflowError):
            self.x[:] = np.nan

    def close(self) -> None:
        """Restore numpy's global generator."""
        if self._rng_state is not None:
            np.random.set_state(self._rng_state)
            self._rng_state = None


def flat_output(ref: np.ndarray) -> dict:
    """RotorPy's ``flat_output`` dict for blfquad's 12-vector reference (no jerk or snap: zeros)."""
    return {
        "x": ref[REF_X : REF_Z + 1].copy(),
        "x_dot": ref[REF_VX : REF_VZ + 1].copy(),
        "x_ddot": ref[REF_AX : REF_AZ + 1].copy(),
        "x_dddot": np.zeros(3),
        "x_ddddot": np.zeros(3),
        "yaw": float(ref[REF_PSI]),
        "yaw_dot": float(ref[REF_PSI_DOT]),
        "yaw_ddot": float(ref[REF_PSI_DDOT]),
    }


__all__ = [
    "VEHICLES",
    "DisturbedMultirotor",
    "RotorPyPlant",
    "RotorPySetup",
    "allocation",
    "equivalent_vehicle",
    "flat_output",
    "native_equivalent_sets",
    "rotorpy_setup",
    "vehicle_params",
]
