"""The closed loop in Python: any plant behind :class:`Plant`, any controller as a :data:`ControlLaw`.

The compiled engine (simulation/engine.py) is the fast path for the native plant with a compiled controller.
Everything else flies here, with the engine's own compiled bookkeeping, so that every combination is scored
alike: a user's Python controller on either plant, a compiled controller on RotorPy's ``Multirotor``
(plant/rotorpy_backend.py), RotorPy's own controllers. One control sample k (t_k = k h):

1. the reference (scenarios/reference.py) and the measurement of the plant's state through ``[sensor]``
   (plant/sensing.py);
2. the control law writes the rotor force commands and the logged signals into ``out`` (control/common.py
   ``OUT_*``), and may return a command in the plant's own terms (RotorPy rotor speeds), which the plant then
   flies instead of the forces;
3. ``engine.record_sample``: the clip to the rotor limits, the metrics, the constraint counts, the log row;
4. the plant advances one control interval; ``engine.check_divergence`` on its new state.

With :class:`~blfquad.plant.native.NativePlant` and a compiled controller this is the engine's loop step for
step, and gives the same numbers bit for bit (tests/test_loop.py).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

import numpy as np

from blfquad.control import common as cm
from blfquad.plant.dynamics import N_STATE
from blfquad.plant.params import P_SENS
from blfquad.plant.sensing import SP_SIZE, measure, seed_sensor
from blfquad.scenarios.reference import REF_SIZE, reference
from blfquad.simulation import engine as en
from blfquad.simulation.build import Packed


class Plant(Protocol):
    """What the loop needs of a plant.

    ``x``: eq. 1's 12-state [x, y, z, phi, theta, psi, vx, vy, vz, phi', theta', psi'] (Euler angles ZYX and
    their rates), updated in place by :meth:`advance` (all NaN when the plant failed). ``aux``: the auxiliary
    state the sensor model reads (plant/sensing.py: rotor forces, then the sensor's own). ``limits``: a packed
    vehicle (plant/params.py) whose rotor limits clip the commands. ``info``: what result.json records about it.
    """

    x: np.ndarray
    aux: np.ndarray
    limits: np.ndarray
    info: dict

    def reset(self, x0: np.ndarray, aux0: np.ndarray) -> None: ...

    def advance(self, k: int, t: float, f_cmd: np.ndarray, native: object = None) -> None: ...

    def close(self) -> None: ...


ControlLaw = Callable[[float, np.ndarray, np.ndarray, np.ndarray], object]
"""``law(t, meas, ref, out) -> native command or None``: writes ``out`` (``OUT_*``) for sample t."""


def compiled_law(cid: int, cp: np.ndarray, cs: np.ndarray) -> ControlLaw:
    """A registered compiled controller (its step, from Python: ``engine.controller_step``)."""

    def law(t: float, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        en.controller_step(cid, t, meas, ref, cp, cs, out)

    return law


class ControllerFailure(Exception):
    """A user's controller raised at time ``t``: the loop ends the flight with status ``controller_error``."""

    def __init__(self, t: float, exc: BaseException) -> None:
        super().__init__(f"{type(exc).__name__}: {exc}")
        self.t = t


RICH_KEYS = ("u", "phi_d", "theta_d")


def parse_command(ret: object) -> tuple[np.ndarray, float | None, float | None]:
    """What a Python controller's ``update`` returns, as (U_1..U_4, phi_d or None, theta_d or None).

    Either the four inputs of eq. 2 (a flat sequence or 1-D array: U_1 = thrust / mass [m/s^2], U_2..U_4
    [rad/s^2]), or a mapping ``{"u": [U_1..U_4], "phi_d": rad, "theta_d": rad}`` that also reports the desired
    roll and pitch, so that the attitude errors are measured against them as for the built-in controllers.
    Anything else is refused with one line (ConfigError naming ``controller.update``)."""
    from collections.abc import Mapping

    from blfquad.errors import ConfigError

    phi_d = theta_d = None
    if isinstance(ret, Mapping):
        if "cmd_motor_speeds" in ret or "cmd_thrust" in ret:
            raise ConfigError(
                "controller.update: returned a RotorPy command dict; a blfquad Python controller returns U_1..U_4 "
                "or {'u': [U_1..U_4], 'phi_d': rad, 'theta_d': rad} (fly a RotorPy controller with "
                "blfquad.simulation.rotorpy_controllers.simulate_rotorpy_controller)"
            )
        extra = sorted(set(map(str, ret)) - set(RICH_KEYS))
        if "u" not in ret or extra:
            raise ConfigError(
                f"controller.update: a returned mapping has the keys {', '.join(RICH_KEYS)} ('u' required), "
                f"got {sorted(map(str, ret))}"
            )
        phi_d = _scalar(ret.get("phi_d"), "phi_d")
        theta_d = _scalar(ret.get("theta_d"), "theta_d")
        ret = ret["u"]
    try:
        u = np.asarray(ret, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(
            f"controller.update: must return 4 numbers (U_1..U_4) or a mapping with 'u', got {type(ret).__name__}"
        ) from None
    if u.shape != (4,):
        raise ConfigError(
            f"controller.update: must return 4 values (U_1..U_4) as a flat sequence, got shape {u.shape}"
        )
    return u, phi_d, theta_d


def _scalar(v: object, key: str) -> float | None:
    if v is None:
        return None
    from blfquad.errors import ConfigError

    try:
        return float(v)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"controller.update: '{key}' must be a number (rad), got {type(v).__name__}") from None


def python_law(update: Callable, cp: np.ndarray, cs: np.ndarray) -> ControlLaw:
    """A user's Python controller ``update(t, state, reference)`` (:func:`parse_command` for what it returns),
    on the built-ins' terms: its U_1..U_4 go through the same quantizer (at the commands: the quantized values
    are what is sent), the same thrust clamp and the same mapping to rotor forces with the nominal vehicle
    (control/common.py ``finish``, with ``cp``'s header), and the constraint monitor runs the Phi_{i,1}
    boundary on its errors: roll and pitch against its desired attitude when it reports one, else the absolute
    tilt. An exception in ``update`` becomes :class:`ControllerFailure`."""

    e1 = np.empty(6)

    def law(t: float, meas: np.ndarray, ref: np.ndarray, out: np.ndarray) -> None:
        try:
            ret = update(t, meas.copy(), ref.copy())
        except Exception as exc:  # the user's code: any failure ends the flight, kept as a result
            raise ControllerFailure(t, exc) from exc
        u, phi_d, theta_d = parse_command(ret)
        out[:] = 0.0
        phi_d = out[cm.OUT_ATT + cm.ATT_PHI] = phi_d if phi_d is not None else 0.0
        theta_d = out[cm.OUT_ATT + cm.ATT_THETA] = theta_d if theta_d is not None else 0.0
        cm.finish(u[0], u[1], u[2], u[3], cp, cs, out)
        cm.tracking_error_e1(meas, ref, phi_d, theta_d, e1)  # none reported: against 0 (x - 0.0 is x)
        cm.monitor_constraints(t, e1, cp, cs, out)

    return law


def fly(plant: Plant, law: ControlLaw, p: Packed, log: bool) -> tuple[np.ndarray, np.ndarray, float, str | None]:
    """Fly ``p.n_ctrl`` control samples of ``p.plant_dt * p.n_sub`` from ``p.x0``; returns (summary ``R_*``,
    log ``L_*`` with one row per sample or none, wall time [s], the controller's error message or None).
    ``p`` gives the reference table, the sensor (``p.pp``'s sensor block, seeded as the engine seeds it), the
    box and the initial state. A :class:`ControllerFailure` at sample k ends the flight there with status
    ``controller_error`` (the samples before it are kept)."""
    n = p.n_ctrl
    h = p.plant_dt * p.n_sub
    summary = en.new_summary()
    logarr = np.zeros((n if log else 0, en.L_SIZE))
    ref = np.empty(REF_SIZE)
    out = np.zeros(cm.OUT_SIZE)
    meas = np.empty(N_STATE)
    f_cmd = np.empty(4)
    e = np.empty(6)
    no_row = np.empty(0)  # the log row of a flight without a log
    book = np.zeros(en.BK_SIZE)
    sp = p.pp[P_SENS : P_SENS + SP_SIZE].copy()
    seed_sensor(sp)
    plant.reset(p.x0, p.f0)
    en.begin_summary(p.cp, summary)
    failure = None
    t0 = time.perf_counter()
    try:
        for k in range(n):
            t = k * h
            reference(t, p.rp, ref)
            measure(k, t, h, plant.x, meas, sp, plant.aux)
            try:
                native = law(t, meas, ref, out)
            except ControllerFailure as exc:
                summary[en.R_STATUS] = en.STATUS_CONTROLLER_ERROR
                summary[en.R_STATUS_K] = k
                failure = str(exc)
                break
            en.book_link(p.cs, book)
            row = logarr[k] if log else no_row
            if en.record_sample(k, t, (plant.x, ref, out, meas), plant.limits, (f_cmd, e), summary, row):
                break
            plant.advance(k, t, f_cmd, native)
            if en.check_divergence(k, plant.x, p.box, summary):
                break
    finally:
        plant.close()
    wall = time.perf_counter() - t0
    en.end_summary(p.cp, book, summary)
    return summary, logarr, wall, failure
