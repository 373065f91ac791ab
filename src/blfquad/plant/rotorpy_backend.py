"""The RotorPy plant backend (``plant.backend = "rotorpy"``): blfquad's compiled controllers flown against
RotorPy's ``Multirotor`` (an independent simulator: quaternion rigid body, rotor-speed dynamics, rotor and
frame drag, wind), with the native backend's metrics, log layout, result.json and trajectory file.

One control sample k (t_k = k h, h = ``control_dt_s``):

1. RotorPy's state (position, velocity, quaternion [i, j, k, w], body rates) -> eq. 1's 12-vector (ZYX Euler
   angles and Euler rates, plant/attitude.py; psi is unwrapped to stay continuous), and through the native
   sensor model of ``[sensor]`` (plant/sensing.py, same seed, same noise) to the measurement;
2. the reference, then the compiled controller (``engine.controller_step``) writes rotor forces out[OUT_F:];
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
controllers' nominal model (``[nominal]``) defaults to the vehicle's eq.-2 equivalent (mass, inertia, arm,
k, b, rotor limits) instead of Table 1.
"""

from __future__ import annotations

import copy
import importlib
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import rotorpy  # noqa: F401  (without the extra this raises ImportError: runner.py turns it into exit 2)
from rotorpy.vehicles.multirotor import Multirotor
from rotorpy.wind.default_winds import ConstantWind, NoWind, SinusoidWind

from blfquad.control import common as cm
from blfquad.plant import qdrone_rotorpy_params
from blfquad.plant.attitude import body_rates, euler_rates, euler_to_quat, quat_to_euler
from blfquad.plant.dynamics import N_STATE
from blfquad.plant.mixing import forces_to_inputs
from blfquad.plant.params import P_SENS
from blfquad.plant.sensing import SP_SIZE, measure, seed_sensor
from blfquad.scenarios.disturbance import KINDS as DISTURBANCE_KINDS
from blfquad.scenarios.disturbance import disturbance
from blfquad.scenarios.loader import ConfigError
from blfquad.scenarios.reference import REF_SIZE, reference
from blfquad.scenarios.schema import ASSUMED_KEYS, Config, NominalConfig, VehicleConfig, WindConfig
from blfquad.simulation import engine as en
from blfquad.simulation.build import initial_aux, initial_state, pack, plant_vector, vehicle
from blfquad.simulation.result import Result
from blfquad.simulation.runner import _version, foreign_result, resolve, resolved_config

VEHICLES = ("qdrone", "hummingbird", "crazyflie")
GRAVITY = 9.81  # RotorPy's
CONTROL_ABSTRACTION = "cmd_motor_speeds"

# [plant] keys with a RotorPy counterpart (an explicitly set one overrides the parameter set)
_DIRECT = {"mass": "mass", "jxx": "Ixx", "jyy": "Iyy", "jzz": "Izz", "thrust_coeff": "k_eta", "drag_coeff": "k_m"}
_NO_COUNTERPART = ("rotor_inertia", "rot_drag")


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
    (4 Omega_hover); gravity replaces RotorPy's 9.81. rotor_inertia and rot_drag have no RotorPy counterpart.
    The nominal model defaults to the resulting vehicle; keys set in ``[nominal]`` override it.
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
    for key in _NO_COUNTERPART:
        if key in given:
            notes.append(f"plant.{key}: no RotorPy counterpart, ignored")
    try:
        veh = equivalent_vehicle(params, aero).model_copy(update={"gravity": gravity})
        veh = VehicleConfig(**veh.model_dump())
    except ValueError as exc:
        raise ConfigError(f"plant: the RotorPy vehicle is invalid ({exc})") from None
    if ideal:
        veh = veh.model_copy(update={"motor_tau_s": 0.0})
    # the controller's model: the vehicle's equivalent, then the keys [nominal] sets; the rotor lag and sensing
    # delay are what the controller assumes ([nominal], default 0), never the vehicle's own tau_m
    nom = {k: v for k, v in veh.model_dump().items() if k not in ASSUMED_KEYS}
    if cfg.nominal is not None:
        nom.update({k: getattr(cfg.nominal, k) for k in cfg.nominal.model_fields_set})
        nom.update({k: getattr(cfg.nominal, k) for k in ASSUMED_KEYS})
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
    q = euler_to_quat(x[3], x[4], x[5])
    w = body_rates(x[3], x[4], x[9], x[10], x[11])
    return {
        "x": np.array(x[0:3], dtype=float),
        "v": np.array(x[6:9], dtype=float),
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
    x[0:3] = state["x"]
    x[3], x[4], x[5] = phi, theta, psi
    x[6:9] = state["v"]
    x[9], x[10], x[11] = euler_rates(phi, theta, w[0], w[1], w[2])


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


# The control hook: (t, RotorPy state, eq. 1 state, reference, out) -> RotorPy rotor speeds, or None to fly the
# clipped rotor forces out[OUT_F:] through :func:`allocation`.
ControlHook = Callable[[float, dict, np.ndarray, np.ndarray, np.ndarray], "np.ndarray | None"]


def _fly(su: RotorPySetup, dp: np.ndarray, rp: np.ndarray, control: ControlHook, log: bool) -> tuple:
    """The closed loop of the module docstring; returns (summary, log array, wall time [s])."""
    cfg = su.cfg
    h = cfg.control_dt_s
    n_ctrl = int(round(cfg.duration_s / h))
    params = su.params
    kw: dict[str, Any] = {"control_abstraction": CONTROL_ABSTRACTION, "aero": su.aero}
    if int(dp[0]) == DISTURBANCE_KINDS["none"]:
        plant = Multirotor(params, **kw)
    else:
        plant = DisturbedMultirotor(params, dp, **kw)
    if su.gravity != GRAVITY:
        plant.g = su.gravity
        plant.weight = np.array([0.0, 0.0, -plant.mass * su.gravity])
    wind = make_wind(cfg.wind, h)
    amap = allocation(params, su.vehicle)
    pp = vehicle(su.vehicle).pack()  # rotor limits for the bookkeeping's clip
    k_eta, w_min, w_max = params["k_eta"], params["rotor_speed_min"], params["rotor_speed_max"]
    pl = cfg.plant
    faulty = fault_rotor(params, pl.rotor_fault_index) if pl.rotor_fault_index else -1
    fault_gain = float(np.sqrt(pl.rotor_fault_effectiveness))  # thrust and torque scale with speed^2
    sp = plant_vector(cfg)[P_SENS : P_SENS + SP_SIZE]  # the native sensor model, fed the RotorPy state
    aux = initial_aux(cfg)
    x = initial_state(cfg)
    f0 = np.full(4, su.vehicle.mass * su.gravity / 4.0)
    state = rotorpy_state(x, np.clip(speeds_from_forces(amap @ f0, k_eta), w_min, w_max))
    summary = en.new_summary()
    logarr = np.zeros((n_ctrl if log else 0, en.L_SIZE))
    ref = np.empty(REF_SIZE)
    out = np.zeros(cm.OUT_SIZE)
    meas = np.empty(N_STATE)
    f_cmd = np.empty(4)
    e = np.empty(6)
    dummy = np.empty(en.L_SIZE)
    box = cfg.limits.box_m
    rng_state = np.random.get_state()  # RotorPy's Dryden model draws from numpy's global generator
    np.random.seed(cfg.seed)
    seed_sensor(sp)
    t0 = time.perf_counter()
    try:
        for k in range(n_ctrl):
            t = k * h
            reference(t, rp, ref)
            measure(k, t, h, x, meas, sp, aux)
            speeds = control(t, state, meas, ref, out)
            row = logarr[k] if log else dummy
            if en.record_sample(k, t, x, ref, out, pp, f_cmd, e, summary, row, log):
                break
            if speeds is None:
                speeds = speeds_from_forces(amap @ f_cmd, k_eta)
            if faulty >= 0 and t >= pl.rotor_fault_time_s:
                speeds = speeds.copy()
                speeds[faulty] *= fault_gain
            if su.ideal_motors:
                state["rotor_speeds"] = np.clip(speeds, w_min, w_max)
            state["wind"] = np.asarray(wind.update(t, state["x"]), dtype=float)
            plant.t0 = t
            try:
                state = plant.step(state, {CONTROL_ABSTRACTION: speeds}, h)
                blf_state(state, x[5], x)
            except (ValueError, FloatingPointError, OverflowError):
                x[:] = np.nan
            if en.check_divergence(k, x, box, summary):
                break
    finally:
        np.random.set_state(rng_state)
    wall = time.perf_counter() - t0
    if summary[en.R_STATUS] == en.STATUS_OK and summary[en.R_VIOL] > 0:
        summary[en.R_STATUS] = en.STATUS_VIOLATED
    return summary, logarr, wall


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


def simulate_rotorpy(cfg: Config, controller: str, gains: Any, log: bool = True) -> Result:
    """Fly built-in ``controller`` (compiled, ``engine.controller_step``) on RotorPy (module docstring)."""
    su = rotorpy_setup(cfg)
    p = pack(su.cfg, controller, gains)

    def control(t: float, state: dict, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        en.controller_step(p.cid, t, meas, ref, p.cp, p.cs, out)

    summary, logarr, wall = _fly(su, p.dp, p.rp, control, log)
    return Result(
        scenario=cfg.scenario,
        controller=controller,
        config=resolved_config(su.cfg, controller, gains),
        summary=summary,
        log=logarr,
        transmissions=int(p.cs[cm.S_TRANS]),
        wall_time_s=wall,
        version=_version(),
        extra=_info(su),
    )


def flat_output(ref: np.ndarray) -> dict:
    """RotorPy's ``flat_output`` dict for blfquad's 12-vector reference (no jerk or snap: zeros)."""
    return {
        "x": ref[0:3].copy(),
        "x_dot": ref[3:6].copy(),
        "x_ddot": ref[6:9].copy(),
        "x_dddot": np.zeros(3),
        "x_ddddot": np.zeros(3),
        "yaw": float(ref[9]),
        "yaw_dot": float(ref[10]),
        "yaw_ddot": float(ref[11]),
    }


def simulate_rotorpy_controller(
    scenario: str | Config,
    rp_controller: Any,
    sets: list[str] | None = None,
    seed: int | None = None,
    log: bool = True,
    name: str | None = None,
) -> Result:
    """Fly a controller with RotorPy's interface (``update(t, state, flat_output)`` returning a dict with
    ``cmd_motor_speeds``, e.g. RotorPy's ``SE3Control``) on the RotorPy plant of a scenario, through the same
    bookkeeping. It sees RotorPy's true state (not ``[sensor]``). Its speeds go to the plant unchanged (a rotor
    fault still applies); the log's rotor forces are their k_eta Omega^2 mapped
    back to eq. 2's numbering, phi_d/theta_d come from ``cmd_q`` when given, and the constraint monitor runs
    the Phi_{i,1} boundary on the errors as for the baselines."""
    cfg, gains = resolve(scenario, "pid", sets, seed)
    su = rotorpy_setup(cfg)
    p = pack(su.cfg, "pid", gains)  # reference, disturbance and the monitor's boundary, as for any controller
    inv_map = np.linalg.inv(allocation(su.params, su.vehicle))
    pp = vehicle(su.vehicle).pack()
    k_eta = su.params["k_eta"]
    e1 = np.empty(6)

    def control(t: float, state: dict, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> np.ndarray:
        cmd = rp_controller.update(t, state, flat_output(ref))
        speeds = np.asarray(cmd["cmd_motor_speeds"], dtype=float)
        out[:] = 0.0
        out[cm.OUT_F : cm.OUT_F + 4] = inv_map @ (np.sign(speeds) * k_eta * speeds**2)
        forces_to_inputs(out[cm.OUT_F : cm.OUT_F + 4], pp, out[cm.OUT_U : cm.OUT_U + 4])
        if "cmd_q" in cmd:
            qd = np.asarray(cmd["cmd_q"], dtype=float)
            phi_d, theta_d, _ = quat_to_euler(qd[0], qd[1], qd[2], qd[3])
            out[cm.OUT_ATT], out[cm.OUT_ATT + 1] = phi_d, theta_d
        e1[:3] = (meas[0] - ref[0], meas[1] - ref[1], meas[2] - ref[2])
        e1[3:] = (meas[3] - out[cm.OUT_ATT], meas[4] - out[cm.OUT_ATT + 1], meas[5] - ref[9])
        cm.monitor_constraints(t, e1, p.cp, p.cs, out)
        return speeds

    summary, logarr, wall = _fly(su, p.dp, p.rp, control, log)
    label = name or type(rp_controller).__name__
    return foreign_result(su.cfg, gains, label, {"rotorpy": True}, summary, logarr, wall, _info(su))


def simulate_rotorpy_python(cfg: Config, ctrl: Any, log: bool = True) -> Result:
    """A user's Python controller (runner.py's ``PythonController``: ``reset()``, ``update(t, state, reference)``
    returning U_1..U_4 of eq. 2) on the RotorPy plant, as runner.py's slower path flies it on the native one:
    inputs mapped to rotor forces with the nominal vehicle, then the same bookkeeping and rotor map."""
    from blfquad.plant.mixing import inputs_to_forces
    from blfquad.scenarios.loader import controller_gains

    su = rotorpy_setup(cfg)
    gains = controller_gains(cfg.controller, "pid")
    p = pack(su.cfg, "pid", gains)  # reference, disturbance and the monitor's boundary, as runner.py does
    update = getattr(ctrl, "update", None) or getattr(ctrl, "step", None)
    if update is None or not hasattr(ctrl, "reset"):
        raise ConfigError("controller: a Python controller needs reset() and update(t, state, reference)")
    ctrl.reset()
    nominal = vehicle(su.cfg.nominal).pack()
    e1 = np.empty(6)

    def control(t: float, state: dict, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        cmd = np.asarray(update(t, meas.copy(), ref.copy()), dtype=np.float64).reshape(-1)
        if cmd.shape != (4,):
            raise ConfigError(f"controller.update: must return 4 values (U_1..U_4), got shape {cmd.shape}")
        out[:] = 0.0
        out[cm.OUT_U : cm.OUT_U + 4] = cmd
        inputs_to_forces(cmd, nominal, out[cm.OUT_F : cm.OUT_F + 4])
        e1[:] = (meas[0] - ref[0], meas[1] - ref[1], meas[2] - ref[2], meas[3], meas[4], meas[5] - ref[9])
        cm.monitor_constraints(t, e1, p.cp, p.cs, out)

    summary, logarr, wall = _fly(su, p.dp, p.rp, control, log)
    return foreign_result(su.cfg, gains, type(ctrl).__name__, {"python": True}, summary, logarr, wall, _info(su))


def rotorpy_se3(scenario: str | Config, gains: Any = None, sets: list[str] | None = None) -> Any:
    """RotorPy's own ``SE3Control`` for a scenario's RotorPy vehicle, with blfquad's ``Se3Gains`` (default:
    the scenario's ``[controller.se3]``), for the comparison with the compiled ``se3``."""
    from rotorpy.controllers.quadrotor_control import SE3Control

    cfg, g = resolve(scenario, "se3", sets)
    g = gains or g
    su = rotorpy_setup(cfg)
    ctrl = SE3Control(su.params)
    ctrl.kp_pos = np.array(g.kp_pos, dtype=float)
    ctrl.kd_pos = np.array(g.kd_pos, dtype=float)
    ctrl.kp_att = np.array(g.kp_att, dtype=float)
    ctrl.kd_att = np.array(g.kd_att, dtype=float)
    ctrl.g = su.gravity
    return ctrl


__all__ = [
    "VEHICLES",
    "DisturbedMultirotor",
    "RotorPySetup",
    "allocation",
    "equivalent_vehicle",
    "native_equivalent_sets",
    "rotorpy_se3",
    "rotorpy_setup",
    "simulate_rotorpy",
    "simulate_rotorpy_controller",
    "simulate_rotorpy_python",
    "vehicle_params",
]
