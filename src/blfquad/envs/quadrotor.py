"""``blfquad/Quadrotor-v0``: a scenario's quadrotor as a gymnasium environment (docs/gym.md).

One ``step`` is one control sample k of blfquad's closed loop (simulation/loop.py), with the policy in the
controller's place and the same compiled parts, so that a policy that reproduces a built-in controller flies
the same trajectory as ``blfquad.simulate`` (tests/test_gym_env.py: ``pid`` to the bit):

1. the action -> rotor force commands: ``action="u"`` is eq. 2's (U_1 [m/s^2], U_2..U_4 [rad/s^2]) mapped by
   the inverse of eq. 2 with the controller's nominal vehicle (``[nominal]``, else the plant), as blfquad maps a
   Python controller's output; ``action="rotor"`` is the four rotor forces [N] in eq. 2's numbering;
2. the constraint monitor of the baselines (``control.common.monitor_constraints`` with a ``pid``-packed header):
   Phi_{i,1} on the errors e_{i,1} of the measurement (position and yaw against the reference, roll and pitch
   against level, as for a Python controller, which reports no desired attitude);
3. ``engine.record_sample``: the clip to the rotor limits, metrics and constraint counts (``summary``);
4. the plant advances one control interval (``NativePlant``: RK4 with ``n_sub`` steps; the RotorPy plant when
   the scenario sets ``plant.backend = "rotorpy"``), then ``engine.check_divergence``;
5. the next reference and measurement (``[sensor]``) make the next observation.

Observation (24, float64): the measurement (12: [x, y, z, phi, theta, psi, vx, vy, vz, phi', theta', psi'],
ZYX Euler angles and their rates) then the reference (12: [x, y, z, vx, vy, vz, ax, ay, az, psi, psi',
psi'']). Termination: a non-finite command, or the divergence test (non-finite state, tilt >= 90 degrees, the
position outside ``limits.box_m``); truncation: the scenario's ``duration_s``. ``info`` (every step, as
safe-control-gym's): ``constraint_values`` |z_{i,1}| - Phi_{i,1} per channel (x, y, z, phi, theta, psi; >= 0 is
a violation), ``constraint_violation`` (1 when the bookkeeping counts the sample as violating: the measured or
the true error outside Phi_{i,1}), ``z``, ``phi``, ``margin`` (Phi - |z|)/Phi, of the sample the action was
applied at; ``rotor_forces`` (as clipped), ``saturated``; the true ``state`` and the time ``t`` of the returned
observation, ``current_step``; at the end ``status`` (ok, diverged, constraint_violated) and ``status_why``.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from blfquad.control import common as cm
from blfquad.control.boundary import BP_SIZE, BS_SIZE, boundary_eval
from blfquad.plant.dynamics import N_STATE
from blfquad.plant.mixing import forces_to_inputs
from blfquad.plant.params import P_B, P_FMAX, P_FMIN, P_JXX, P_JYY, P_JZZ, P_K, P_L, P_M, P_SENS
from blfquad.plant.sensing import SP_SEED, SP_SIZE, measure, seed_sensor
from blfquad.scenarios.reference import REF_SIZE, reference
from blfquad.scenarios.schema import Config
from blfquad.simulation import engine as en
from blfquad.simulation.build import pack, vehicle
from blfquad.simulation.runner import backend, override_sets, resolve

OBS_SIZE = N_STATE + REF_SIZE
CHANNELS = ("x", "y", "z", "phi", "theta", "psi")
_WHY = {en.WHY_NONE: "", en.WHY_NONFINITE: "non-finite", en.WHY_TILT: "tilt", en.WHY_BOX: "box"}

Reward = Callable[[np.ndarray, np.ndarray, dict], float]
"""``reward(obs, action, info) -> float``: ``obs`` the observation after the step, ``info`` its info."""


def position_error_reward(obs: np.ndarray, action: np.ndarray, info: dict) -> float:
    """The default reward: minus the squared position error of the true state after the step against the
    reference at that time; a non-finite state (divergence) scores minus three box widths squared."""
    x = info["state"]
    r = obs[N_STATE : N_STATE + 3]
    err = float(np.sum((x[0:3] - r) ** 2))
    return -err if math.isfinite(err) else -3.0 * (2.0 * info["box_m"]) ** 2


def u_box(nominal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The (U_1..U_4) box that rotor forces within the vehicle's limits reach (eq. 2): U_1 in
    [4 f_min, 4 f_max]/m, U_2 within +/- 2 l (f_max - f_min)/J_xx, U_3 the same over J_yy, U_4 within
    +/- 2 (b/k)(f_max - f_min)/J_zz."""
    span = nominal[P_FMAX] - nominal[P_FMIN]
    u2 = 2.0 * nominal[P_L] * span / nominal[P_JXX]
    u3 = 2.0 * nominal[P_L] * span / nominal[P_JYY]
    u4 = 2.0 * (nominal[P_B] / nominal[P_K]) * span / nominal[P_JZZ]
    low = np.array([4.0 * nominal[P_FMIN] / nominal[P_M], -u2, -u3, -u4])
    high = np.array([4.0 * nominal[P_FMAX] / nominal[P_M], u2, u3, u4])
    return low, high


class _NumbaRandomState(ctypes.Structure):
    """numba's per-thread generator state (``rnd_state_t`` of numba's ``_random.c``): the Mersenne Twister and the
    cached second normal of its polar method. The sensor (plant/sensing.py) draws from it inside compiled code."""

    _fields_ = [
        ("index", ctypes.c_int),
        ("mt", ctypes.c_uint * 624),
        ("has_gauss", ctypes.c_int),
        ("gauss", ctypes.c_double),
        ("is_initialized", ctypes.c_int),
    ]


class _OwnGenerator:
    """An environment's own copy of numba's generator: swapped in around each sensor call and out after, so that
    environments in one process (a sync vector env) draw each from its own stream, as each would alone."""

    def __init__(self) -> None:
        from numba import _helperlib

        self._ptr = _helperlib.rnd_get_np_state_ptr()
        self._mine = _NumbaRandomState()
        self._other = _NumbaRandomState()
        self._size = ctypes.sizeof(_NumbaRandomState)

    def __enter__(self) -> None:
        ctypes.memmove(ctypes.addressof(self._other), self._ptr, self._size)
        ctypes.memmove(self._ptr, ctypes.addressof(self._mine), self._size)

    def __exit__(self, *exc: object) -> None:
        ctypes.memmove(ctypes.addressof(self._mine), self._ptr, self._size)
        ctypes.memmove(self._ptr, ctypes.addressof(self._other), self._size)


class QuadrotorEnv(gymnasium.Env):
    """A blfquad scenario as a gymnasium environment (module docstring; docs/gym.md).

    ``scenario``: a preset name, a TOML path or a :class:`~blfquad.Config`; ``sets``/``overrides``: as for
    ``blfquad.simulate`` (e.g. ``sets=["duration_s=5"]``); ``action``: ``"u"`` (U_1..U_4) or ``"rotor"`` (rotor
    forces); ``reward``: a callable ``reward(obs, action, info)`` (default :func:`position_error_reward`).

    Actions are not clipped to the action space: the rotor forces they make are clipped to the rotor limits, as
    every blfquad controller's are (``info["saturated"]``). ``reset(seed=s)`` seeds the sensor noise (``mocap``
    sensor; the ideal sensor draws none) with s; the first reset without a seed uses the scenario's ``seed``, a
    later one draws a seed from the environment's generator. ``initial_spread``: each reset starts the position
    and the attitude off the scenario's start by a draw, per channel uniform within +-``initial_spread`` of the
    channel's barrier Phi_{i,1}(0) (inside the constraints), at rest, from the environment's generator (seeded
    by ``reset(seed=...)``); 0 keeps the scenario's fixed start. ``reset(options={"initial_state": x0})`` starts
    from a given 12-state. ``terminate_on_violation``: end the episode (``terminated``) at the first sample the
    monitor counts as violating. ``render_mode="rgb_array"``: :meth:`render` returns a frame (matplotlib, Agg).
    ``summary`` is the episode's blfquad summary (simulation/engine.py ``R_*``).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        scenario: str | Config = "paper",
        sets: list[str] | None = None,
        overrides: dict[str, Any] | None = None,
        action: str = "u",
        reward: Reward | None = None,
        render_mode: str | None = None,
        terminate_on_violation: bool = False,
        initial_spread: float = 0.1,
    ) -> None:
        if action not in ("u", "rotor"):
            raise ValueError(f"action: 'u' (U_1..U_4 of eq. 2) or 'rotor' (rotor forces), got {action!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: None or 'rgb_array' (a matplotlib frame), got {render_mode!r}")
        if not isinstance(terminate_on_violation, bool):
            raise ValueError(f"terminate_on_violation: true or false, got {terminate_on_violation!r}")
        spread = float(initial_spread) if isinstance(initial_spread, int | float) else math.nan
        if not 0.0 <= spread <= 1.0 or isinstance(initial_spread, bool):
            raise ValueError(
                f"initial_spread: in [0, 1] (a fraction of each channel's initial barrier; 0: the scenario's fixed "
                f"start), got {initial_spread!r}"
            )
        self.render_mode = render_mode
        self.terminate_on_violation = terminate_on_violation
        self.initial_spread = spread
        self._view: Any = None
        self._trail: list[np.ndarray] = []
        self._rng = _OwnGenerator()
        if reward is not None and not callable(reward):
            raise ValueError("reward: a callable reward(obs, action, info) -> float")
        if overrides:
            sets = [*(sets or []), *override_sets(overrides)]
        cfg, _ = resolve(scenario, None, sets)
        plant_of, cfg = backend(cfg)
        self.cfg = cfg
        self.action_kind = action
        self.reward_fn: Reward = reward or position_error_reward
        self._p = p = pack(cfg, None, None)  # the common header and state: the link and the monitor's boundary
        p.cp[cm.H_QPLACE] = 1.0  # a U action is quantized as a Python controller's U_1..U_4 are (simulation/loop.py)
        self._plant = plant_of(p)
        self._nominal = vehicle(cfg.nominal or cfg.plant).pack()  # as the header's (H_VEH), a Python controller's
        self.h = p.plant_dt * p.n_sub  # the loop's control step (simulation/loop.py computes t = k h alike)
        self.n_steps = p.n_ctrl
        limits = self._plant.limits
        if action == "rotor":
            self.action_space = spaces.Box(limits[P_FMIN], limits[P_FMAX], shape=(4,), dtype=np.float64)
        else:
            low, high = u_box(self._nominal)
            self.action_space = spaces.Box(low, high, dtype=np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float64)
        self._sp = p.pp[P_SENS : P_SENS + SP_SIZE].copy()
        self._ref = np.empty(REF_SIZE)
        self._meas = np.empty(N_STATE)
        self._out = np.zeros(cm.OUT_SIZE)
        self._f_cmd = np.empty(4)
        self._e = np.empty(6)
        self._e1 = np.empty(6)
        self._row = np.empty(0)  # no log
        self._cs = cm.init_common_state(p.cp, cm.S_SIZE)
        self._book = np.zeros(en.BK_SIZE)  # the link's bookkeeping, as the loops keep it (engine.book_link)
        self.summary = en.new_summary()
        self._k = 0
        self._done = True
        self._seeded = False

    # ---- gymnasium API -------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        first = seed is None and not self._seeded
        super().reset(seed=self.cfg.seed if first else seed)  # the first reset: the scenario's seed
        if seed is not None:
            sensor_seed = int(seed) % 2**32
        elif first:
            sensor_seed = self.cfg.seed
        else:
            sensor_seed = int(self.np_random.integers(2**32))
        self._seeded = True
        self._sp[SP_SEED] = sensor_seed
        with self._rng:  # seeded inside: this environment's stream from here on
            seed_sensor(self._sp)
        self._cs = cm.init_common_state(self._p.cp, cm.S_SIZE)
        x0 = self._p.x0
        if options and options.get("initial_state") is not None:
            x0 = np.asarray(options["initial_state"], dtype=np.float64).reshape(-1)
            if x0.shape != (N_STATE,) or not np.all(np.isfinite(x0)):
                raise ValueError(f"options['initial_state']: a finite 12-vector, got shape {x0.shape}")
        elif self.initial_spread > 0.0:
            x0 = x0.copy()
            phi = self._initial_barriers()
            draw = self.np_random.uniform(-1.0, 1.0, size=6)
            for i in range(6):  # x, y, z, then phi, theta, psi: the state's first six
                if np.isfinite(phi[i]):
                    x0[i] += self.initial_spread * phi[i] * draw[i]
        self._book[:] = 0.0
        self.summary = en.new_summary()
        en.begin_summary(self._p.cp, self.summary)  # the metric window (metrics.from_s), as the loops set it
        self._out[:] = 0.0
        self._k = 0
        self._done = False
        self._plant.reset(x0, self._p.f0)
        self._observe(0, 0.0)
        self._trail = [self._plant.x[0:3].copy()]
        info = {"t": 0.0, "current_step": 0, "state": self._plant.x.copy(), "box_m": self._p.box}
        info.update(self._initial_constraints())
        self._last = info
        return self._obs(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if self._done:
            raise RuntimeError("step: the episode has ended (terminated or truncated); call reset()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (4,):
            raise ValueError(f"step: the action has 4 values, got shape {a.shape}")
        k, h, p, plant = self._k, self.h, self._p, self._plant
        t = k * h
        out, meas, ref = self._out, self._meas, self._ref
        out[:] = 0.0
        if self.action_kind == "u":  # the scenario's quantizer, the thrust clamp, eq. 2 inverted: the built-ins' path
            cm.finish(a[0], a[1], a[2], a[3], p.cp, self._cs, out)
            en.book_link(self._cs, self._book)
        else:  # rotor forces: sent as they are (no quantizer, no clamp other than the rotor limits)
            out[cm.OUT_F : cm.OUT_F + 4] = a
            forces_to_inputs(a, self._nominal, out[cm.OUT_U : cm.OUT_U + 4])
        e1 = self._e1  # the monitor's errors, as simulation/loop.py python_law has them
        cm.tracking_error_e1(meas, ref, 0.0, 0.0, e1)  # no attitude references: against 0 (x - 0.0 is x)
        cm.monitor_constraints(t, e1, p.cp, self._cs, out)
        summary = self.summary
        viol0, sat0 = summary[en.R_VIOL], summary[en.R_SAT]
        stop = en.record_sample(
            k, t, (plant.x, ref, out, meas), plant.limits, (self._f_cmd, self._e), summary, self._row
        )
        info = self._constraints(out)
        info["constraint_violation"] = int(summary[en.R_VIOL] > viol0)
        info["saturated"] = bool(summary[en.R_SAT] > sat0)
        info["rotor_forces"] = self._f_cmd.copy()
        if not stop:
            plant.advance(k, t, self._f_cmd, None)
            stop = en.check_divergence(k, plant.x, p.box, summary)
        self._k = k = k + 1
        stop = stop or (self.terminate_on_violation and bool(info["constraint_violation"]))
        terminated = bool(stop)
        truncated = not terminated and k >= self.n_steps
        self._done = terminated or truncated
        if not terminated:
            self._observe(k, k * h)
        if self._done:
            en.end_summary(p.cp, self._book, summary)  # the link's figures and the status, as the loops end a flight
            info["status"] = ("ok", "diverged", "constraint_violated")[int(summary[en.R_STATUS])]
            info["status_why"] = _WHY[int(summary[en.R_WHY])]
            plant.close()
        info["current_step"] = k
        info["t"] = k * h
        info["state"] = plant.x.copy()
        info["box_m"] = p.box
        obs = self._obs()
        self._last = info
        if np.all(np.isfinite(info["state"][0:3])):
            self._trail.append(info["state"][0:3].copy())
            del self._trail[: -self.TRAIL]
        return obs, float(self.reward_fn(obs, a, info)), terminated, truncated, info

    TRAIL = 2000  # the positions a frame draws (the last ones)

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``: the present sample as an RGB frame (uint8, height x width x 3): the
        top view (x, y) and the side view (x or t, z) of the vehicle's recent path and position, the reference's
        path and present point, and the barrier tube Phi_{i,1} around the reference (the box its x, y, z errors
        must stay in). None without a render mode."""
        if self.render_mode != "rgb_array":
            return None
        if self._view is None:
            from blfquad.envs.render import View

            self._view = View(self._p.rp, self.h, self.n_steps, self._initial_barriers())
        return self._view.frame(self._k * self.h, np.array(self._trail), self._ref, self._last["phi"])

    def close(self) -> None:
        self._plant.close()
        if self._view is not None:
            self._view.close()
            self._view = None

    # ---- helpers -------------------------------------------------------------------------------------------
    def _observe(self, k: int, t: float) -> None:
        reference(t, self._p.rp, self._ref)
        with self._rng:  # the sensor's noise from this environment's own stream
            measure(k, t, self.h, self._plant.x, self._meas, self._sp, self._plant.aux)

    def _obs(self) -> np.ndarray:
        obs = np.concatenate((self._meas, self._ref))
        return np.nan_to_num(obs, nan=0.0, posinf=np.inf, neginf=-np.inf)  # a diverged state: see info["state"]

    @staticmethod
    def _constraints(out: np.ndarray) -> dict:
        z = out[cm.OUT_Z1 : cm.OUT_Z1 + 6].copy()
        phi = out[cm.OUT_PHI1 : cm.OUT_PHI1 + 6].copy()
        return {"z": z, "phi": phi, "margin": (phi - np.abs(z)) / phi, "constraint_values": np.abs(z) - phi}

    def _initial_barriers(self) -> np.ndarray:
        """Phi_{i,1}(0) of the monitor per channel (x, y, z, phi, theta, psi)."""
        cp, cs = self._p.cp, self._cs
        bp = cp[cm.H_BND1 : cm.H_BND1 + BP_SIZE]
        out = np.empty(6)
        for i in range(6):
            phi, _, _ = boundary_eval(0.0, bp, cs[cm.S_BND1 + i * BS_SIZE : cm.S_BND1 + (i + 1) * BS_SIZE].copy())
            out[i] = cp[cm.H_BSCALE1 + i] * phi
        return out

    def _initial_constraints(self) -> dict:
        """The constraint values at the reset state, from the boundary's value at t = 0 (nothing is stepped)."""
        cp, cs, meas, ref = self._p.cp, self._cs, self._meas, self._ref
        e = np.array([meas[0] - ref[0], meas[1] - ref[1], meas[2] - ref[2], meas[3], meas[4], meas[5] - ref[9]])
        bp = cp[cm.H_BND1 : cm.H_BND1 + BP_SIZE]
        out = np.zeros(cm.OUT_SIZE)
        for i in range(6):
            phi, _, _ = boundary_eval(0.0, bp, cs[cm.S_BND1 + i * BS_SIZE : cm.S_BND1 + (i + 1) * BS_SIZE])
            out[cm.OUT_Z1 + i] = e[i]
            out[cm.OUT_PHI1 + i] = cp[cm.H_BSCALE1 + i] * phi
        return self._constraints(out)


__all__ = ["CHANNELS", "OBS_SIZE", "QuadrotorEnv", "position_error_reward", "u_box"]
