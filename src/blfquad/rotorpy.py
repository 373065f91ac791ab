"""blfquad's compiled controllers as RotorPy controllers: :func:`as_controller`.

``as_controller("ftaqc", vehicle=quad_params)`` (or ``vehicle="qdrone"``; ``rate_hz`` defaults to the lowest
measured rate that flies it there, ``ctrl.rate_hz``, to give RotorPy's ``Environment(sim_rate=...)``) returns
an object with RotorPy's controller contract,
``update(t, state, flat_output) -> dict`` (every key of RotorPy's ``tests/test_controllers.py``) and ``reset()``,
so that a built-in controller (``ftaqc``, ``ftaqc-lag``, ``pid``, ``fls-pid``, ``se3``) flies inside RotorPy's
own ``Environment(...).run(...)`` next to RotorPy's ``SE3Control`` (docs/rotorpy-adapter.md).

This is the other direction of the RotorPy plant backend (plant/rotorpy_backend.py, where blfquad's loop flies
RotorPy's ``Multirotor``): here RotorPy's loop flies blfquad's controller. The conversions are the backend's:

1. RotorPy's state (position, velocity, quaternion [i, j, k, w], body rates) -> eq. 1's 12-vector (ZYX Euler
   angles and Euler rates; psi unwrapped, starting on the branch of the first reference yaw), used as the
   measurement as it is (RotorPy's ``use_mocap`` decides what the state is; blfquad's ``[sensor]`` is not used);
2. ``flat_output`` -> blfquad's 12-vector reference [x, y, z, vx, vy, vz, ax, ay, az, psi, psi', psi'']
   (jerk and snap are not used by any built-in controller);
3. one compiled step, ``engine.controller_step`` (the controller packed with ``control_dt_s = 1/rate_hz``);
4. the rotor forces (eq. 2's numbering) clipped to the vehicle's rotor limits, as ``engine.record_sample``
   clips them, -> RotorPy's rotors by :func:`~blfquad.plant.rotorpy_backend.allocation` -> speeds
   sign(f) sqrt(|f|/k_eta).

**Timing.** The controller has its own sample times t_k = k / ``rate_hz``. A call at time t steps it for every
sample t_k <= t not stepped yet (to a tolerance of 1e-6 samples), at the controller time t_k, and otherwise
returns the held command:

* RotorPy's ``sim_rate`` equal to ``rate_hz``: one step per call (the intended use);
* ``sim_rate`` a multiple of ``rate_hz`` (e.g. RotorPy at 1 kHz, the controller at 500 Hz): a step when t
  crosses the next sample, the command held in between (a zero-order hold, as on a real flight computer);
* calls slower than ``rate_hz``: the controller catches up, stepping each due sample on the state and reference
  of the call (its filters and integrators keep their time; the loop is then only as fast as the calls). A
  ``RuntimeWarning`` says so once; calls slower than the lowest rate that flies raise ``ValueError``.

The first call starts the controller's clock (at its sample t_k <= t); a call at a time before the previous
one (a new ``Environment.run``) resets the controller, as :meth:`RotorPyController.reset` does.

**Rates.** The built-in controllers are discretized continuous-time designs with the paper's gains; below some
control rate a controller cannot fly a vehicle, and where that rate lies depends on the vehicle's rotor lag
(RotorPy's tau_m: hummingbird 5 ms, qdrone 30 ms, crazyflie 72 ms): ftaqc flies hover and a circle at 100 Hz
on the hummingbird, needs 500 Hz on the qdrone (at 100 and 200 Hz it falls, z -> -67 m) and flies the
crazyflie at none of 100-1000 Hz. :data:`MIN_RATE_HZ` holds, per parameter set and controller, the lowest of
100, 200, 500, 1000 Hz from which every higher one flew hover and a 1 m circle in RotorPy's ``Environment``
(scripts/rotorpy_adapter_rates.py; the table is in docs/rotorpy-adapter.md). :func:`as_controller` refuses a
lower ``rate_hz`` with a ``ValueError`` naming the controller, the vehicle, the rate and the lowest measured
rate that flies (None: that it flies at no measured rate). A refusal, not a warning: the alternative is a
flight that falls (ftaqc at 100 Hz on the qdrone: 0.2 m off the hover after 0.7 s, 11 m at 3 s) while RotorPy's
run still ends by its timeout, and the check costs nothing. For a
custom parameter set, or a named one modified by ``[plant]`` sets, it uses the lowest rate over the measured
sets (below it the controller flew none of them): a necessary condition only. ``check_rate=False`` lifts it
(retuned gains, a study of the failure itself). The check knows nothing of the trajectory: ftaqc falls on
RotorPy's default circle (1 m at 0.2 Hz, 1.26 m/s) at every rate on every set, and flies the same circle at
0.1 Hz wherever the table says it flies (docs/rotorpy-adapter.md).

**Barrier controllers.** ``ftaqc`` and ``ftaqc-lag`` are undefined outside their initial barriers; the first
call runs the controller's preflight on RotorPy's state and the first reference (``ValueError`` naming the
channel), e.g. a vehicle that starts 2 m from the first reference point is outside Phi_{1,1}(0) = 1.5 m.
"""

from __future__ import annotations

import json
import math
import warnings
from typing import Any

import numpy as np

try:
    import rotorpy  # noqa: F401  (the RotorPy package: imports are absolute, this module is blfquad.rotorpy)
except ImportError as exc:  # pragma: no cover - exercised without the extra
    raise ImportError(f"blfquad.rotorpy needs RotorPy: pip install 'blfquad[rotorpy]' ({exc})") from exc

from blfquad.control import common as cm
from blfquad.control import registry
from blfquad.control.spec import Start
from blfquad.plant import rotorpy_backend as rb
from blfquad.plant.attitude import body_rates, euler_to_quat
from blfquad.plant.dynamics import N_STATE
from blfquad.scenarios.reference import REF_SIZE
from blfquad.scenarios.schema import ASSUMED_KEYS, Config, NominalConfig, VehicleConfig
from blfquad.simulation.build import pack
from blfquad.simulation.engine import controller_step
from blfquad.simulation.runner import resolve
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
    X_PSI,
)

MEASURED_RATES_HZ = (100.0, 200.0, 500.0, 1000.0)
"""The control rates scripts/rotorpy_adapter_rates.py flies."""

MIN_RATE_HZ: dict[str, dict[str, float | None]] = {
    # per RotorPy parameter set as it is: the lowest of MEASURED_RATES_HZ from which every higher one flew hover
    # and circle in scripts/rotorpy_adapter_rates.py (None: at none of them); docs/rotorpy-adapter.md
    "qdrone": {"pid": 100.0, "fls-pid": 100.0, "se3": 100.0, "ftaqc": 500.0, "ftaqc-lag": 100.0},
    "hummingbird": {"pid": 100.0, "fls-pid": 100.0, "se3": 100.0, "ftaqc": 100.0, "ftaqc-lag": 100.0},
    "crazyflie": {"pid": 1000.0, "fls-pid": 500.0, "se3": 100.0, "ftaqc": None, "ftaqc-lag": 100.0},
}
"""Lowest control rate [Hz] measured to fly, per vehicle and built-in controller (docs/rotorpy-adapter.md)."""

RETURN_KEYS = ("cmd_motor_speeds", "cmd_motor_thrusts", "cmd_thrust", "cmd_moment", "cmd_q", "cmd_w", "cmd_v",
               "cmd_acc")  # fmt: skip
"""The keys of RotorPy's controller contract (its tests/test_controllers.py), in its order."""

_TOL = 1e-6  # samples: a call within this of a sample time is at it (RotorPy's time is a running sum)


def min_rate(name: str, vehicle: str | None) -> float | None:
    """The lowest rate measured to fly controller ``name``: the vehicle's own entry of :data:`MIN_RATE_HZ` for a
    parameter set as it is (``vehicle`` its name); for a custom or modified vehicle (``vehicle`` None) the lowest
    over the measured sets (below it the controller flew none of them). None: it flew at no measured rate;
    0 for a controller that was not measured (a user's)."""
    if vehicle in MIN_RATE_HZ:
        return MIN_RATE_HZ[vehicle].get(name, 0.0)
    known = [t[name] for t in MIN_RATE_HZ.values() if name in t]
    if not known:
        return 0.0
    flown = [r for r in known if r is not None]
    return min(flown) if flown else None


def require_rate(name: str, rate_hz: float, vehicle: str | None = None, what: str = "rate_hz") -> None:
    """ValueError when controller ``name`` is not known to fly ``vehicle`` (a set's name; None: a custom or
    modified vehicle) at ``rate_hz`` (:func:`min_rate`, :data:`MIN_RATE_HZ`)."""
    low = min_rate(name, vehicle)
    rates = ", ".join(f"{r:g}" for r in MEASURED_RATES_HZ)
    it = f"the RotorPy {vehicle} set" if vehicle else "any RotorPy set (this vehicle is custom or modified)"
    hint = "or check_rate=False (e.g. with retuned gains or a vehicle with faster rotors)"
    if low is None:
        raise ValueError(
            f"{what}: {name} flies {it} at none of the measured rates ({rates} Hz: it falls on the hover or the "
            f"circle of scripts/rotorpy_adapter_rates.py); use another controller, {hint}"
        )
    if rate_hz < low * (1.0 - 1e-6):
        why = "measured: it falls" if any(abs(rate_hz - r) < 1e-6 * r for r in MEASURED_RATES_HZ) else "not measured"
        raise ValueError(
            f"{what}: {name} cannot fly {it} at {rate_hz:g} Hz ({why}); the lowest measured rate that flies it is "
            f"{low:g} Hz (of {rates} Hz, scripts/rotorpy_adapter_rates.py). Use rate_hz >= {low:g} and "
            f"Environment(sim_rate=...) >= it, {hint}"
        )


def default_rate(name: str, vehicle: str | None) -> float:
    """``rate_hz=None``'s rate: the lowest measured rate that flies controller ``name`` on the set ``vehicle``
    (:data:`MIN_RATE_HZ`); on a custom or modified vehicle the highest of those over the sets that it flies (it
    flew each of them from there). ValueError where it flies at no measured rate."""
    low = min_rate(name, vehicle)
    if vehicle is None:
        known = [t[name] for t in MIN_RATE_HZ.values() if t.get(name) is not None]
        low = max(known) if known else (None if name in MIN_RATE_HZ["qdrone"] else 100.0)
    if low is None:
        require_rate(name, MEASURED_RATES_HZ[-1], vehicle)  # raises: it flies at no measured rate
    return float(low or 100.0)


def stock_name(params: dict) -> str | None:
    """The RotorPy parameter set (``qdrone``, ``hummingbird``, ``crazyflie``) that ``params`` is, as it is, or
    None (a custom or modified set)."""
    return next((n for n in rb.VEHICLES if _same(params, rb.vehicle_params(n))), None)


def reference_vector(flat_output: dict, out: np.ndarray | None = None) -> np.ndarray:
    """blfquad's 12-vector reference (scenarios/reference.py) from RotorPy's ``flat_output``."""
    ref = np.zeros(REF_SIZE) if out is None else out
    ref[REF_X : REF_Z + 1] = flat_output["x"]
    ref[REF_VX : REF_VZ + 1] = flat_output.get("x_dot", 0.0)
    ref[REF_AX : REF_AZ + 1] = flat_output.get("x_ddot", 0.0)
    ref[REF_PSI] = float(flat_output.get("yaw", 0.0))
    ref[REF_PSI_DOT] = float(flat_output.get("yaw_dot", 0.0))
    ref[REF_PSI_DDOT] = float(flat_output.get("yaw_ddot", 0.0))
    return ref


def _nominal(cfg: Config, veh: VehicleConfig) -> Config:
    """``cfg`` with its nominal model the vehicle's eq.-2 equivalent, then the keys ``[nominal]`` sets (as
    :func:`~blfquad.plant.rotorpy_backend.rotorpy_setup` resolves it)."""
    nom = {k: v for k, v in veh.model_dump().items() if k not in ASSUMED_KEYS}
    if cfg.nominal is not None:
        nom.update({k: getattr(cfg.nominal, k) for k in cfg.nominal.model_fields_set})
        nom.update({k: getattr(cfg.nominal, k) for k in ASSUMED_KEYS})
    return cfg.model_copy(update={"nominal": NominalConfig(**nom)})


def _rate_config(rate_hz: float) -> dict:
    """The keys the adapter fixes: the control step and a duration that fits it (not used: RotorPy's loop
    decides how long it flies). The config is a RotorPy-backend one (``plant_dt_s`` has no effect there: RotorPy
    integrates)."""
    h = 1.0 / rate_hz
    return {"control_dt_s": h, "duration_s": h}


def as_controller(
    name: str,
    vehicle: str | dict | None = None,
    rate_hz: float | None = None,
    scenario: str | Config = "paper",
    sets: list[str] | None = None,
    check_rate: bool = True,
    quad_params: dict | None = None,
) -> RotorPyController:
    """Built-in controller ``name`` with RotorPy's controller interface (module docstring).

    ``vehicle`` (required: the adapter cannot see the ``Multirotor`` it flies): a RotorPy parameter set by name
    (``qdrone``, ``hummingbird``, ``crazyflie``; plant/rotorpy_backend.py) or the ``quad_params`` dict given to
    RotorPy's ``Multirotor`` (recognized as its set when it is one as it is: the rate table applies); the
    controller's nominal model is its eq.-2 equivalent (mass, inertia, moment arm, k, b, rotor limits), then
    what the scenario's ``[nominal]`` sets explicitly. ``quad_params``: the ``Multirotor``'s dict, checked
    against a named ``vehicle`` (a mismatch is refused), or the vehicle itself when ``vehicle`` is left out.
    ``rate_hz``: the controller's sample rate, RotorPy's ``sim_rate``; None (the default): the lowest measured
    rate that flies this controller on this vehicle (:func:`default_rate`; give RotorPy
    ``Environment(sim_rate=ctrl.rate_hz)``). ``scenario`` and ``sets`` give the gains, barriers, quantizer and
    limits (``--set`` strings; ``[plant]`` keys adjust a named vehicle as on the RotorPy backend); the scenario's
    reference, initial state, disturbance, wind and sensor play no part. ``check_rate``: refuse a rate below
    :data:`MIN_RATE_HZ` (ValueError).
    """
    registry.get(name)  # ConfigError naming the choices when unknown
    vehicle = _vehicle(vehicle, quad_params)
    named = isinstance(vehicle, str)
    if rate_hz is None:  # the set as it is (a named one that no [plant] set modifies), or None: custom/modified
        modified = any(str(item).split("=", 1)[0].strip().startswith("plant.") for item in sets or [])
        stock = stock_name(vehicle) if not named else (None if modified else vehicle)
        rate_hz = default_rate(name, stock)
    rate_hz = float(rate_hz)
    if not (math.isfinite(rate_hz) and rate_hz > 0.0):
        raise ValueError(f"rate_hz: must be a positive number of Hz, got {rate_hz!r}")
    fixed = _rate_config(rate_hz)
    if isinstance(scenario, Config):
        if sets:
            raise ValueError("sets: pass overrides with a scenario name, not with a Config object")
        data = scenario.model_dump(exclude_unset=True)
        data.update(fixed)
        data.pop("plant_dt_s", None)
        data["sensor"] = {"kind": "ideal"}
        data.setdefault("plant", {})["backend"] = "rotorpy"
        if named:
            data["plant"]["rotorpy_vehicle"] = vehicle
        cfg, gains = resolve(Config.model_validate(data), name)
    else:
        extra = [f"{k}={v!r}" for k, v in fixed.items()] + ['sensor.kind="ideal"', 'plant.backend="rotorpy"']
        if named:
            extra.append(f"plant.rotorpy_vehicle={json.dumps(vehicle)}")
        cfg, gains = resolve(scenario, name, [*(sets or []), *extra])
    if named:
        su = rb.rotorpy_setup(cfg)
        params, veh, cfg = su.params, su.vehicle, su.cfg
    elif isinstance(vehicle, dict):
        params = vehicle
        try:
            veh = VehicleConfig(**rb.equivalent_vehicle(params).model_dump())
        except (KeyError, ValueError) as exc:
            raise ValueError(f"vehicle: not a usable RotorPy parameter set ({exc})") from None
        cfg = _nominal(cfg, veh)
    else:
        raise ValueError(f"vehicle: a RotorPy parameter set name or quad_params dict, got {type(vehicle).__name__}")
    stock = (vehicle if _same(params, rb.vehicle_params(vehicle)) else None) if named else stock_name(params)
    if check_rate:
        require_rate(name, rate_hz, stock)
    return RotorPyController(name, cfg, gains, params, veh, rate_hz, check_rate=check_rate, stock=stock)


def _vehicle(vehicle: str | dict | None, quad_params: dict | None) -> str | dict:
    """The vehicle ``as_controller`` was given: a set's name or a ``quad_params`` dict, with ``quad_params`` (the
    ``Multirotor``'s) checked against a named one. ValueError: none given, or a mismatch."""
    sets_ = ", ".join(rb.VEHICLES)
    if quad_params is not None and not isinstance(quad_params, dict):
        raise ValueError(f"quad_params: the dict given to RotorPy's Multirotor, got {type(quad_params).__name__}")
    if vehicle is None:
        if quad_params is None:
            raise ValueError(
                f"vehicle: required, the adapter cannot see the Multirotor it flies: a RotorPy set's name ({sets_}) "
                "or the quad_params dict given to the Multirotor (as_controller(name, vehicle=quad_params))"
            )
        return quad_params
    if isinstance(vehicle, str):
        if vehicle not in rb.VEHICLES:
            raise ValueError(f"vehicle: a RotorPy set's name ({sets_}) or a quad_params dict, got {vehicle!r}")
        if quad_params is not None and not _same(quad_params, rb.vehicle_params(vehicle)):
            other = stock_name(quad_params)
            is_ = f"RotorPy's {other} set" if other else "not that set (a custom or modified one)"
            raise ValueError(
                f"vehicle: {vehicle!r}, but the Multirotor's quad_params is {is_}: pass vehicle=quad_params "
                "(the controller's model and rate table follow the vehicle flown)"
            )
        return vehicle
    if isinstance(vehicle, dict):
        if quad_params is not None and not _same(vehicle, quad_params):
            raise ValueError("vehicle: a quad_params dict other than quad_params=: give the Multirotor's dict once")
        return vehicle
    raise ValueError(f"vehicle: a RotorPy parameter set name or quad_params dict, got {type(vehicle).__name__}")


def _same(a: Any, b: Any) -> bool:
    """Two RotorPy parameter sets (nested dicts of numbers and arrays) are equal."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    try:
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    except (TypeError, ValueError):
        return a == b


class RotorPyController:
    """A built-in blfquad controller behind RotorPy's controller interface (made by :func:`as_controller`).

    ``update(t, state, flat_output)`` returns RotorPy's command dict: ``cmd_motor_speeds`` [rad/s] and
    ``cmd_motor_thrusts`` [N] of RotorPy's rotors (what the controller flies), the body wrench they make
    (``cmd_thrust`` [N], ``cmd_moment`` [N m]), the desired attitude ``cmd_q`` [i, j, k, w] (the controller's
    filtered phi_d, theta_d and the reference yaw) and body rates ``cmd_w`` (from phi_d', theta_d', psi_d'; 0
    for se3, which logs none), the velocity command ``cmd_v`` (the filtered virtual control xi that ftaqc's
    position channels track; the reference velocity for the other controllers) and ``cmd_acc`` (the position
    channels' acceleration commands u_1..u_3 as used, gravity included, like RotorPy's F_des/m). ``out`` is the
    controller's last output vector (control/common.py ``OUT_*``: barriers, errors), ``steps`` how many samples
    it has stepped since the last reset.
    """

    def __init__(
        self,
        name: str,
        cfg: Config,
        gains: Any,
        params: dict,
        veh: VehicleConfig,
        rate_hz: float,
        *,
        check_rate: bool = True,
        stock: str | None = None,
    ) -> None:
        self.name = name
        self.rate_hz = rate_hz
        self.dt = 1.0 / rate_hz
        self.cfg, self.gains = cfg, gains
        self.params, self.vehicle = params, veh
        self.check_rate = check_rate
        self.stock = stock  # the RotorPy set's name when the vehicle is that set as it is (the rate table's key)
        self._spec = registry.get(name)
        p = pack(cfg, name, gains)
        self._cid, self._cp = p.cid, p.cp
        self._amap = rb.allocation(params, veh)
        pos = [np.asarray(params["rotor_pos"][k], dtype=float) for k in params["rotor_pos"]]
        dirs = np.asarray(params["rotor_directions"], dtype=float)
        self._f_to_tm = np.vstack(([1.0] * 4, [q[1] for q in pos], [-q[0] for q in pos],
                                   (params["k_m"] / params["k_eta"]) * dirs))  # fmt: skip
        self._k_eta = float(params["k_eta"])
        self._fmin, self._fmax = veh.rotor_thrust_min, veh.rotor_thrust_max
        self._x = np.zeros(N_STATE)
        self._ref = np.zeros(REF_SIZE)
        self.reset()

    def reset(self) -> None:
        """A fresh controller state (integrators, filters, adaptive weights, barriers at t = 0); the next call
        starts its clock."""
        self._cs = self._spec.init(self._cp)
        self.out = np.zeros(cm.OUT_SIZE)
        self.steps = 0
        self._next_k: int | None = None
        self._t_last = -math.inf
        self._psi = 0.0
        self._warned = False
        self._cmd: dict | None = None

    def update(self, t: float, state: dict, flat_output: dict) -> dict:
        """RotorPy's controller call (class docstring); steps the controller when a sample is due."""
        t = float(t)
        if t < self._t_last - 1e-12:
            self.reset()  # a new flight
        dt_call = t - self._t_last
        self._t_last = t
        ref = reference_vector(flat_output, self._ref)
        k_due = math.floor(t * self.rate_hz + _TOL)
        first = self._next_k is None
        if first:
            self._psi = ref[REF_PSI]
            self._next_k = k_due
        x = self._x
        rb.blf_state(state, self._psi, x)
        self._psi = x[X_PSI]
        n = k_due - self._next_k + 1
        if first and self._spec.preflight is not None:
            self._preflight(x, ref)
        if n > 1 and not first:
            self._slow_calls(dt_call, n)
        for k in range(self._next_k, k_due + 1):
            controller_step(self._cid, k * self.dt, x, ref, self._cp, self._cs, self.out)
            self.steps += 1
        if n > 0:
            self._next_k = k_due + 1
            self._cmd = self._command(ref)
        assert self._cmd is not None
        return {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self._cmd.items()}

    def _preflight(self, x: np.ndarray, ref: np.ndarray) -> None:
        """The controller's own start check (ftaqc: the initial barriers) on RotorPy's first state."""
        start = Start(header=self._cp[: cm.H_SIZE].copy(), x0=x.copy(), ref0=ref.copy())
        try:
            self._spec.preflight(self.cfg, self.gains, start)
        except ValueError as exc:
            msg = str(exc).replace("initial.", "the RotorPy initial state's ")
            raise ValueError(f"{self.name} at its first call: {msg}") from None

    def _slow_calls(self, dt_call: float, n: int) -> None:
        """Calls slower than the control period: refuse below the lowest rate that flies, else warn once."""
        call_rate = 1.0 / dt_call
        if self.check_rate:
            try:
                require_rate(self.name, call_rate, self.stock, what="update calls")
            except ValueError as exc:
                raise ValueError(
                    f"update calls: every {dt_call * 1e3:.4g} ms ({call_rate:.4g} Hz), slower than rate_hz "
                    f"{self.rate_hz:g}: the controller then steps only as often as it is called, and "
                    + str(exc).removeprefix("update calls: ")
                    + f". Make Environment(sim_rate=...) {self.rate_hz:g}"
                ) from None
        if not self._warned:
            self._warned = True
            warnings.warn(
                f"{self.name}: update is called every {dt_call * 1e3:.4g} ms, slower than its control period "
                f"{self.dt * 1e3:.4g} ms: it steps {n} samples per call on the held state (the loop runs at "
                f"{call_rate:.4g} Hz); make rate_hz RotorPy's sim_rate",
                RuntimeWarning,
                stacklevel=3,
            )

    def _command(self, ref: np.ndarray) -> dict:
        out = self.out
        f = np.clip(out[cm.OUT_F : cm.OUT_F + 4], self._fmin, self._fmax)  # engine.record_sample's clip
        thrusts = self._amap @ f
        speeds = np.sign(thrusts) * np.sqrt(np.abs(thrusts) / self._k_eta)
        tm = self._f_to_tm @ thrusts
        att = out[cm.OUT_ATT : cm.OUT_ATT + cm.ATT_SIZE]
        phi_d, theta_d = att[cm.ATT_PHI], att[cm.ATT_THETA]
        phi_d_dot, theta_d_dot = att[cm.ATT_PHI_DOT], att[cm.ATT_THETA_DOT]
        psi_d, psi_d_dot = ref[REF_PSI], ref[REF_PSI_DOT]
        cmd_v = out[cm.OUT_XI : cm.OUT_XI + 3].copy() if self._spec.barrier else ref[REF_VX : REF_VZ + 1].copy()
        return {
            "cmd_motor_speeds": speeds,
            "cmd_motor_thrusts": thrusts,
            "cmd_thrust": float(tm[0]),
            "cmd_moment": tm[1:4].copy(),
            "cmd_q": np.array(euler_to_quat(phi_d, theta_d, psi_d)),
            "cmd_w": np.array(body_rates(phi_d, theta_d, phi_d_dot, theta_d_dot, psi_d_dot)),
            "cmd_v": cmd_v,
            "cmd_acc": out[cm.OUT_UQ : cm.OUT_UQ + 3].copy(),
        }


__all__ = [
    "MEASURED_RATES_HZ",
    "MIN_RATE_HZ",
    "RETURN_KEYS",
    "RotorPyController",
    "as_controller",
    "default_rate",
    "min_rate",
    "reference_vector",
    "require_rate",
    "stock_name",
]
