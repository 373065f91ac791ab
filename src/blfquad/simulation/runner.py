"""``simulate``: the Python entry point for one flight, on either plant, with a registered controller or a
user's own object."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from blfquad.control import common as cm
from blfquad.errors import ConfigError
from blfquad.plant.native import NativePlant
from blfquad.scenarios.loader import build_config, controller_gains, set_keys
from blfquad.scenarios.schema import Config, effective_dump
from blfquad.simulation import engine as en
from blfquad.simulation.build import Packed, pack
from blfquad.simulation.loop import Plant, compiled_law, fly, python_law
from blfquad.simulation.result import Result


class PythonController(Protocol):
    """A user's own controller, flown on the slower Python path through the same plant.

    ``reset()`` is called once before the flight. ``update(t, state, reference)`` (or ``step``) is called at
    every control sample with ``state`` the 12-vector [x, y, z, phi, theta, psi, vx, vy, vz, phi_dot,
    theta_dot, psi_dot] and ``reference`` the 12-vector [x, y, z, vx, vy, vz, ax, ay, az, psi, psi_dot,
    psi_ddot]; it returns the four inputs (U_1 [m/s^2], U_2, U_3, U_4 [rad/s^2]) of eq. 2, which are mapped to
    rotor forces with the nominal vehicle and clipped to the rotor limits.
    """

    def reset(self) -> None: ...

    def update(self, t: float, state: np.ndarray, reference: np.ndarray) -> Any: ...


def _version() -> str:
    from blfquad._version import __version__

    return __version__


def resolve(
    scenario: str | Config = "paper",
    controller: str | None = "ftaqc",
    sets: list[str] | None = None,
    seed: int | None = None,
) -> tuple[Config, Any]:
    """(config, gains) for a scenario and controller name; raises ConfigError on bad input. ``controller``
    None: a flight whose controller is not a registered one (a Python controller, a gym policy, RotorPy's own),
    the config alone and gains None."""
    if isinstance(scenario, Config):
        cfg = scenario
        if sets:
            raise ConfigError("sets: pass overrides with a scenario name, not with a Config object")
    else:
        cfg = build_config(scenario, sets, seed)
    if controller is None:
        return cfg, None
    gains = controller_gains(cfg.controller, controller, set_keys(sets), cfg)
    preflight(cfg, controller, gains)
    return cfg, gains


def preflight(cfg: Config, controller: str, gains) -> None:
    """The controller's own check of the start (its spec's ``preflight``, e.g. ftaqc's initial barriers);
    raises ConfigError naming the key."""
    from blfquad.control import registry
    from blfquad.control.spec import Start
    from blfquad.scenarios.reference import reference_at
    from blfquad.simulation.build import initial_state, pack_header

    spec = registry.get(controller)
    if spec.preflight is None:
        return
    header = pack_header(cfg, gains.att_ref_wn, gains.att_ref_damping)
    spec.preflight(cfg, gains, Start(header=header, x0=initial_state(cfg), ref0=reference_at(cfg.reference)))


def resolved_config(cfg: Config, controller: str, gains) -> dict:
    """The fully resolved config as a plain dict (result.json's ``config``): every key that acted, both vehicle
    models (``plant`` flown, ``nominal`` the controller's), and the flown controller's gains
    (scenarios/schema.py :func:`effective_dump`)."""
    d = effective_dump(cfg)
    d["controller"] = {"name": controller, **gains.model_dump(mode="json")}
    return d


def override_sets(overrides: dict[str, Any] | None) -> list[str]:
    """``{"plant.mass": 1.3, "reference.kind": "circle"}`` as ``--set`` strings (each value written as TOML)."""
    import json

    sets = []
    for key, value in (overrides or {}).items():
        if not isinstance(key, str) or not key:
            raise ConfigError(f"overrides: keys are dotted config keys such as 'plant.mass', got {key!r}")
        if isinstance(value, np.ndarray):
            value = value.tolist()
        if isinstance(value, np.generic):
            value = value.item()
        if not isinstance(value, bool | int | float | str | list | tuple):
            raise ConfigError(f"{key}: an override is a number, a bool, a string or a list, got {type(value).__name__}")
        sets.append(f"{key}={json.dumps(list(value) if isinstance(value, tuple) else value)}")
    return sets


def simulate(
    scenario: str | Config = "paper",
    controller: str | PythonController = "ftaqc",
    sets: list[str] | None = None,
    seed: int | None = None,
    log: bool = True,
    overrides: dict[str, Any] | None = None,
    reference: Callable[[float], Any] | None = None,
) -> Result:
    """Fly one scenario with one controller and return a :class:`Result`.

    ``scenario`` is a preset name, a TOML path or a :class:`Config`; ``controller`` a registered name
    (``blfquad list``) or an object with ``reset()`` and ``update(t, state, reference)``. Overrides come as
    ``sets=["plant.mass=1.3"]`` (the CLI's ``--set``), as ``overrides={"plant.mass": 1.3}``, or both (the dict's
    after the strings). ``reference``: a function t -> the 12 reference values [x, y, z, vx, vy, vz, ax, ay, az,
    psi, psi_dot, psi_ddot] flown instead of the scenario's (``reference.kind = "callable"``: tabulated at every
    control sample before the flight, so any controller flies it on either plant; scenarios/reference.py). A
    :class:`Config` takes it in its own ``reference`` table instead (``kind="callable", function=f``).

    The native plant with a compiled controller flies on that controller's compiled engine
    (simulation/engine.py); every other pairing (a Python controller, the RotorPy plant) on the Python closed
    loop (simulation/loop.py), with the same bookkeeping.
    """
    if overrides:
        sets = [*(sets or []), *override_sets(overrides)]
    compiled = isinstance(controller, str)
    if reference is not None:
        scenario = with_reference(scenario, reference, sets, seed)
        sets = None
    cfg, gains = resolve(scenario, controller if compiled else None, sets, seed)
    if log:
        check_log_size(cfg)
    return fly_resolved(cfg, controller, gains, log)


def with_reference(scenario: str | Config, function: Any, sets: list[str] | None, seed: int | None) -> Config:
    """The scenario (a name or file, with ``sets``) flying the Python reference ``function`` (ConfigError)."""
    from blfquad.scenarios.loader import config_from_dict, scenario_and_explicit

    if isinstance(scenario, Config):
        raise ConfigError(
            "reference: with a Config, set its reference table instead: reference={'kind': 'callable', 'function': f}"
        )
    if not callable(function):
        raise ConfigError(f"reference: a function t -> 12 values, got {type(function).__name__}")
    raw, explicit = scenario_and_explicit(scenario, sets)
    if seed is not None:
        raw["seed"] = seed
    table = raw.get("reference") if isinstance(raw.get("reference"), dict) else {}
    raw["reference"] = {**table, "kind": "callable", "function": function}
    return config_from_dict(raw, explicit)


def fly_resolved(cfg: Config, controller: str | PythonController, gains: Any, log: bool = True) -> Result:
    """:func:`simulate` after the resolution: a validated config and the gains of ``controller`` (None for a
    Python controller: the common header and state alone are packed, its link and the monitor's boundary)."""
    compiled = isinstance(controller, str)
    update = None
    if not compiled:
        update = getattr(controller, "update", None) or getattr(controller, "step", None)
        if update is None or not hasattr(controller, "reset"):
            raise ConfigError("controller: a Python controller needs reset() and update(t, state, reference)")
    plant_of, cfg = backend(cfg)
    p = pack(cfg, controller if compiled else None, gains)
    if compiled and cfg.plant.backend == "native":
        logarr = np.zeros((p.n_ctrl if log else 0, en.L_SIZE))
        x, f = p.x0.copy(), p.f0.copy()
        summary = en.new_summary()
        t0 = time.perf_counter()
        en.run_closed_loop(p.cid, *p.args(x, f), logarr, summary)
        wall = time.perf_counter() - t0
        conf = resolved_config(cfg, controller, gains)
        return assemble(cfg, controller, conf, summary, logarr, en.transmissions(summary), wall, {})
    plant = plant_of(p)
    if compiled:
        law = compiled_law(p.cid, p.cp, p.cs)
    else:
        p.cp[cm.H_QPLACE] = 1.0  # a Python controller returns U_1..U_4: they are what is quantized and sent
        controller.reset()
        law = python_law(update, p.cp, p.cs)
    summary, logarr, wall, failure = fly(plant, law, p, log)
    extra = dict(plant.info)
    if failure is not None:
        extra["controller_error"] = failure
    if compiled:
        conf = resolved_config(cfg, controller, gains)
        return assemble(cfg, controller, conf, summary, logarr, en.transmissions(summary), wall, extra)
    name = type(controller).__name__
    conf = foreign_config(cfg, name, {"python": True})
    if cfg.quantizer.enabled and cfg.quantizer.placement != "commands":
        conf["quantizer"]["placement"] = "commands"
        conf["controller"]["quantizer_note"] = (
            f"placement {cfg.quantizer.placement!r} quantizes the six channel inputs u_1..u_6 inside a built-in "
            "controller; a Python controller returns U_1..U_4, which are quantized instead"
        )
    return assemble(cfg, name, conf, summary, logarr, en.transmissions(summary), wall, extra)


def backend(cfg: Config) -> tuple[Callable[[Packed], Plant], Config]:
    """The plant of ``cfg.plant.backend`` as a factory ``plant_of(packed)``, and the config with the backend's
    resolution (RotorPy: the vehicle's parameter set and the nominal model that follows from it)."""
    if cfg.plant.backend == "rotorpy":
        rb = rotorpy_backend()
        su = rb.rotorpy_setup(cfg)
        return (lambda p: rb.RotorPyPlant(su, p.dp)), su.cfg
    return (lambda p: NativePlant(p.pp, p.dp, p.n_sub, p.plant_dt)), cfg


def assemble(
    cfg: Config,
    name: str,
    conf: dict,
    summary: np.ndarray,
    logarr: np.ndarray,
    transmissions: int,
    wall: float,
    extra: dict,
) -> Result:
    """The one place a flight becomes a :class:`Result`: ``conf`` the resolved config (result.json's
    ``config``), ``transmissions`` the quantizer's count (0 when blfquad quantized nothing),
    ``extra`` what the plant records (``backend``, RotorPy's parameters). After an early end (divergence, a
    controller's error) the log keeps only the samples flown."""
    flown = int(summary[en.R_SAMPLES])
    if logarr.shape[0] > flown:
        logarr = logarr[:flown]
    return Result(
        scenario=cfg.scenario,
        controller=name,
        config=conf,
        summary=summary,
        log=logarr,
        transmissions=transmissions,
        wall_time_s=wall,
        version=_version(),
        extra=dict(extra),
    )


MAX_LOG_BYTES = 4 * 2**30


def check_log_size(cfg: Config) -> None:
    """A logged flight keeps one row per control sample in memory: refuse one that would need more than 4 GiB."""
    n = int(round(cfg.duration_s / cfg.control_dt_s))
    need = n * en.L_SIZE * 8
    if need > MAX_LOG_BYTES:
        raise ConfigError(
            f"duration_s: a logged flight of {n:,} samples needs {need / 2**30:.1f} GiB of log (at most "
            f"{MAX_LOG_BYTES / 2**30:.0f} GiB); shorten duration_s, raise control_dt_s, or fly it unlogged with "
            "blfquad batch"
        )


def rotorpy_backend(needed_by: str = "plant.backend: 'rotorpy'"):
    """The RotorPy backend module (plant/rotorpy_backend.py), or ConfigError with the install hint when the
    extra is missing: ``<needed_by> needs the optional extra: pip install 'blfquad[rotorpy]' (why)``."""
    try:
        from blfquad.plant import rotorpy_backend as module
    except ImportError as exc:
        raise ConfigError(f"{needed_by} needs the optional extra: pip install 'blfquad[rotorpy]' ({exc})") from None
    return module


def foreign_config(cfg: Config, name: str, tag: dict) -> dict:
    """The resolved config of a flight whose controller is not a registered one (a user's Python object,
    RotorPy's own controller): the controller named ``name`` and described by ``tag``."""
    conf = effective_dump(cfg)
    conf["controller"] = {"name": name, **tag}
    return conf
