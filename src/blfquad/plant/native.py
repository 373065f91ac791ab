"""The native plant (eq. 1): a fixed-step RK4 rigid body with first-order rotors, behind the plant interface.

:func:`advance_plant` is the compiled step that every compiled engine inlines (simulation/engine.py).
:class:`NativePlant` wraps it in the interface of simulation/loop.py, for the Python closed loop (a user's
Python controller; and the test that the Python loop flies a compiled controller exactly as the engine does).
"""

from __future__ import annotations

import numpy as np

from blfquad.compiled import hot
from blfquad.plant.dynamics import N_STATE, rk4_step
from blfquad.plant.mixing import apply_rotor_fault, forces_to_inputs, relative_rotor_speed
from blfquad.plant.params import P_CMD_DELAY, P_CMD_RING, P_K, P_LAG_SPEED, P_MOTOR_TAU, P_MOTOR_TAU_DOWN


@hot(inline="always")
def lag_rotor_speeds(f: np.ndarray, f_cmd: np.ndarray, k: float, decay_up: float, decay_down: float) -> None:
    """One step of a first-order lag on the rotor speeds: Omega follows Omega_cmd = sqrt(f_cmd / k) (the decay
    of a spin-up or of a slow-down), and the thrust is k Omega^2: an actuator unlike the controllers' lag on the
    thrust (faster to settle near zero thrust, slower near full)."""
    for j in range(4):
        w = np.sqrt(max(f[j], 0.0) / k)
        wc = np.sqrt(max(f_cmd[j], 0.0) / k)
        d = decay_up if wc >= w else decay_down
        w = wc + (w - wc) * d
        f[j] = k * w * w


def command_ring_size(delay_steps: int) -> int:
    """Doubles of the plant's auxiliary state that a transport delay of ``delay_steps`` control intervals
    needs (:func:`delayed_commands`): the ring's head, the command in effect (4), then 4 per interval; 0 for
    none."""
    return 0 if delay_steps == 0 else 5 + 4 * delay_steps


@hot(inline="always")
def delayed_commands(f_cmd: np.ndarray, aux: np.ndarray, pp: np.ndarray) -> np.ndarray:
    """The rotor commands that reach the rotors this control interval: ``f_cmd`` itself, or with a transport
    delay of d = pp[P_CMD_DELAY] intervals the commands sent d intervals ago (before the first d, the ring's
    initial content: hover). The ring lives in ``aux`` from pp[P_CMD_RING]: [head, in effect (4), d slots (4
    each)]; this pushes ``f_cmd`` and returns a view of the command in effect."""
    d = int(pp[P_CMD_DELAY])
    if d == 0:
        return f_cmd
    o = int(pp[P_CMD_RING])
    slot = int(aux[o])
    base = o + 5 + 4 * slot
    for j in range(4):
        aux[o + 1 + j] = aux[base + j]
        aux[base + j] = f_cmd[j]
    aux[o] = float((slot + 1) % d)
    return aux[o + 1 : o + 5]


@hot(inline="always")
def advance_plant(
    t: float, x: np.ndarray, f: np.ndarray, f_cmd: np.ndarray, pp: np.ndarray, dp: np.ndarray, steps: tuple,
    scratch: tuple,
) -> None:
    """Advance the plant (state ``x``, rotor forces ``f``; vehicle ``pp``, disturbance ``dp``) from t over
    ``steps = (n_sub, dt)``: n_sub RK4 steps of dt with the rotor commands held; f follows f_cmd (optional lag:
    on the thrust or on the rotor speed, with its own time constant while slowing down; optional transport
    delay of the commands, :func:`delayed_commands`).
    ``scratch = (work, u)``: the RK4 stages (5, N_STATE) and the inputs (4)."""
    n_sub, dt = steps
    work, u = scratch
    f_cmd = delayed_commands(f_cmd, f, pp)
    tau = pp[P_MOTOR_TAU]
    decay = np.exp(-dt / tau) if tau > 0.0 else 0.0
    tau_down = pp[P_MOTOR_TAU_DOWN] if pp[P_MOTOR_TAU_DOWN] > 0.0 else tau
    decay_down = np.exp(-dt / tau_down) if tau > 0.0 else 0.0  # ideal rotors (tau = 0) have no lag either way
    on_speed = pp[P_LAG_SPEED] != 0.0 and tau > 0.0
    for s in range(n_sub):
        if on_speed:
            lag_rotor_speeds(f, f_cmd, pp[P_K], decay, decay_down)
        else:
            for j in range(4):
                d = decay if f_cmd[j] >= f[j] else decay_down
                f[j] = f_cmd[j] + (f[j] - f_cmd[j]) * d
        forces_to_inputs(f, pp, u)
        apply_rotor_fault(t + s * dt, f, pp, u)
        omega = relative_rotor_speed(f, pp)
        rk4_step(t + s * dt, x, u, omega, dt, pp, dp, work)


class NativePlant:
    """Eq. 1 as a :class:`blfquad.simulation.loop.Plant`: ``pp`` the true vehicle (plant/params.py, with its
    fault and sensor), ``dp`` the disturbance (scenarios/disturbance.py), ``n_sub`` RK4 steps of ``plant_dt``
    per control interval."""

    def __init__(self, pp: np.ndarray, dp: np.ndarray, n_sub: int, plant_dt: float) -> None:
        self.limits = pp
        self.dp = dp
        self.n_sub = n_sub
        self.plant_dt = plant_dt
        self.info: dict = {}
        self.x = np.zeros(N_STATE)
        self.aux = np.zeros(4)
        self._work = np.empty((5, N_STATE))
        self._u = np.empty(4)

    def reset(self, x0: np.ndarray, aux0: np.ndarray) -> None:
        """Start a flight at state ``x0`` with the auxiliary state ``aux0`` (rotor forces, then the sensor's)."""
        self.x = x0.copy()
        self.aux = aux0.copy()

    def advance(self, k: int, t: float, f_cmd: np.ndarray, native: object = None) -> None:
        """One control interval from t with the clipped rotor force commands ``f_cmd`` held."""
        steps, scratch = (self.n_sub, self.plant_dt), (self._work, self._u)
        advance_plant(t, self.x, self.aux, f_cmd, self.limits, self.dp, steps, scratch)

    def close(self) -> None:
        """Nothing to release."""
