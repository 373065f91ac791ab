"""The effect rule made complete (issue 24): for every key of the schema and of every controller's gains, and for
every setting of the keys its rule depends on (its conditions, and theirs, :func:`worlds`), a short flight with the
key changed from its value there either changes the result (the log and the summary, bit for bit) or is refused by
the effect rule, naming the key. A key whose change changes nothing under some setting must be declared inert there
(``applies``, scenarios/effect.py); the sweep fails on any key that is declared to act but flies the same.

The cheap part (every test here without the ``long`` mark) flies each key in one setting where it acts and checks
every setting's refusal; the full sweep (``-m long``) flies every setting where the key acts, RotorPy's included."""

from __future__ import annotations

import importlib.util
import itertools
import typing
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel

from blfquad.control import registry
from blfquad.scenarios.effect import conditions, inert_reason, walk
from blfquad.scenarios.loader import ConfigError, build_config, controller_gains, set_keys
from blfquad.scenarios.schema import Config
from blfquad.simulation.runner import fly_resolved

COMPILED = ("ftaqc", "ftaqc-lag", "pid", "fls-pid", "se3")
NATIVE = ["duration_s=0.3"]  # 300 control samples
ROTORPY = ["duration_s=0.03"]  # RotorPy flies pid alone, 30 samples
HAS_ROTORPY = importlib.util.find_spec("rotorpy") is not None
HAS_TORCH = importlib.util.find_spec("torch") is not None  # RotorPy's Dryden wind needs it

# A value that acts inside the short flight where the generic change (x 0.7 + 0.013) would not, and why.
ACTING_VALUE: dict[str, typing.Any] = {
    "duration_s": 0.2,  # a shorter flight
    "plant_dt_s": 0.0005,  # control_dt_s stays a whole multiple of it
    "control_dt_s": 0.002,
    "plant.motor_tau_down_s": 0.05,  # not equal to the spin-up lag the setting gives
    "boundary.mu0": 0.9,  # mu0 > mue > mu_star (eq. 8)
    "boundary2.mu0": 0.9,
    "sensor.gyro_bias_walk": 2e-5,  # within 1000 times the BMI088's
    "reference.points": [[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 0.5, 0.0, 1.2, 0.1]],
    "controller.ftaqc.cross_term_sign": -1,
    "controller.ftaqc-lag.cross_term_sign": -1,
    "limits.box_m": 0.05,  # the box is left at once: the run diverges
    "limits.tilt_max_rad": 0.01,  # the clip of phi_d, theta_d bites at the start
    "limits.u3_min": 30.0,  # the floor on u_3 lifts the vehicle
    "disturbance.terms": [{"kind": "paper", "scale": 2.0}],
    "disturbance.gust_time_s": 0.05,  # inside the flight (its default, 5 s, is not)
    "disturbance.step_time_s": 0.05,
    "disturbance.terms[].gust_time_s": 0.05,
    "disturbance.terms[].step_time_s": 0.05,
    "plant.rotor_fault_time_s": 0.05,
    "plant.rotor_thrust_min": 3.0,  # above what a hover asks of a rotor: the clip acts
    "plant.rotor_thrust_max": 3.0,
    "nominal.rotor_thrust_min": 3.0,
    "nominal.rotor_thrust_max": 3.0,
    "boundary.tc_s": 0.1,  # the adjustment time T_c inside the flight
    "metrics.from_s": 0.1,
    "controller.pid.i_limit": 1e-4,  # the integrator's clip bites at once
    "controller.fls-pid.i_limit": 1e-4,
    "controller.ftaqc-lag.barrier_floor": 0.99,  # the floor on (Phi^2 - z^2) / Phi^2 bites at z = 0.1 Phi
    # eq. 8's adjustment: at the defaults every change below still adjusts at the first sample after t = 0, the
    # same way; these values stop it (or delay it)
    "boundary.l": 1000.0,  # l |z| < Phi waits for a far smaller error
    "boundary.a": 10.5,  # t_k + a dt_k < T_c fails from t = 0 on
    "boundary.mu_star": 0.65,  # above the new branch's mu_e: the adjustment is refused
}
# Settings that let a key's effect show in a short flight (not conditions of the key: a start off the reference,
# a vehicle other than the nominal model).
ACTING_WORLD: dict[str, list[str]] = {
    "nominal.follow_plant": ["plant.mass=1.3"],  # a plant equal to the nominal model gives the same model
    # the governor's duration T_g = clip(the budget's, governor_min_s, governor_max_s): the paper's start (at rest,
    # the reference moving) needs 2.5 s at 0.5 m/s^2, past governor_max_s, so each key shows where it decides T_g
    "controller.ftaqc-lag.governor_accel": ["controller.ftaqc-lag.governor_max_s=5.0"],
    "controller.ftaqc-lag.governor_min_s": ["controller.ftaqc-lag.governor_accel=100.0"],
    "controller.ftaqc-lag.governor_max_s": ["controller.ftaqc-lag.governor_accel=0.01"],
    # eq. 51's U_1 is clipped to 4 f_max / m of the nominal rotors: it bites in a climb (1 m below the reference)
    "nominal.rotor_thrust_max": ["initial.position=[0.0, 1.5, 1.0]"],
    # with boundary2.adapt alone, Phi_{i,2}'s first adjustment passes at either mu_star: its next ones, by 1 s, differ
    "boundary.mu_star": ["duration_s=1.0"],
}
# Keys that choose what other keys give: the changed flight sets one of them too (a constant wind of 0 m/s is no
# wind).
ACTING_WITH: dict[str, list[str]] = {
    "wind.kind": ["wind.velocity_m_s=[2.0, 0.0, 0.0]"],
}
# A setting of a key that needs a companion to be valid at all (waypoints need their points).
COMPANION: dict[tuple[str, typing.Any], list[str]] = {
    ("reference.kind", "waypoints"): ["reference.points=[[0.0, 0.0, 0.0, 1.0, 0.0], [1.0, 0.3, 0.0, 1.1, 0.0]]"],
}
# Keys that act outside a flight's log and summary, each checked by its own test below.
ACTS_ELSEWHERE = {
    "scenario": "names the run (result.json's scenario)",
    "seed": "seeds every random source (mocap's noise, the IMU's, RotorPy's wind, the gym environment's starts); "
    "a world without one flies the same at any seed, and a study sets it per run whatever the world",
    "controller": "the gains tables: swept key by key below",
    "reference.function": "a Python callable (reference.kind = 'callable'): no TOML value sets it",
}


# ---- the keys, their conditions, the settings -----------------------------------------------------------------
def plain(path: str) -> str:
    """``disturbance.terms[0].step`` -> ``disturbance.terms[].step``: one key for every term."""
    out, depth = [], 0
    for c in path:
        if c == "[":
            depth += 1
            out.append("[]")
        elif c == "]":
            depth -= 1
        elif not depth:
            out.append(c)
    return "".join(out)


def universe(model: BaseModel, prefix: str = "") -> dict[str, tuple[type[BaseModel], str, str]]:
    """plain key -> (owner's model, field name, owner's plain path) of every leaf key of ``model`` (a config whose
    disturbance has one term, so the terms' keys are there; or a gains model, ``prefix`` = controller.<name>)."""
    out = {}
    for owner, path, name in walk(model):
        if isinstance(getattr(owner, name), BaseModel):
            continue  # a table: its keys are listed
        where = ".".join(p for p in (prefix, plain(path)) if p)
        out[f"{where}.{name}" if where else name] = (type(owner), name, where)
    return out


def config_universe() -> dict[str, tuple[type[BaseModel], str, str]]:
    return universe(Config.model_validate({"disturbance": {"terms": [{"kind": "paper"}]}}))


def gains_universe(controller: str) -> dict[str, tuple[type[BaseModel], str, str]]:
    return universe(registry.get(controller).gains(), f"controller.{controller}")


def alternatives(keys: dict, key: str) -> list[dict[str, typing.Any]]:
    """The key's conditions with absolute plain paths (a sibling's path completed with the owner's)."""
    model, name, where = keys[key]
    alts = conditions(model, name) or []
    absolute = []
    for alt in alts:
        absolute.append({(p if "." in p or not where else f"{where}.{p}"): v for p, v in alt.items()})
    return absolute


def dependencies(keys: dict, key: str) -> list[str]:
    """The keys the rule of ``key`` depends on, and those their rules depend on, in a fixed order."""
    seen: list[str] = []
    todo = [key]
    while todo:
        for alt in alternatives(keys, todo.pop(0)):
            for path in alt:
                if path not in seen and path != key:
                    seen.append(path)
                    todo.append(path)
    return seen


def domain(keys: dict, dep: str, default: typing.Any, mentioned: list[typing.Any]) -> list[typing.Any]:
    """The values the sweep gives a key a rule depends on: every value of a choice (a bool, a Literal), else its
    value in the base scenario, the values the rules name and another value."""
    model, name, _ = keys[dep]
    annotation = model.model_fields[name].annotation
    if annotation is bool:
        return [default, not default]
    choices = literal_args(annotation)
    if choices:
        return [default, *(c for c in choices if c != default)]
    if dep == "disturbance.terms":
        return [[], [{"kind": "paper"}]]
    out = [default]
    for v in [*mentioned, changed(default, model.model_fields[name])]:
        if v not in out:
            out.append(v)
    return out


def literal_args(annotation: typing.Any) -> tuple:
    """The values of a Literal (or of one inside an Annotated or an Optional)."""
    if typing.get_origin(annotation) is typing.Literal:
        return typing.get_args(annotation)
    for arg in typing.get_args(annotation):
        found = literal_args(arg)
        if found:
            return found
    return ()


def changed(value: typing.Any, info: typing.Any) -> typing.Any:
    """Another valid value of a field of this value (the sweep's change where ACTING_VALUE names none)."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 1 if value < 4 else value - 1
    if isinstance(value, float):
        return value * 0.7 + 0.013
    if isinstance(value, str):
        return next(a for a in literal_args(info.annotation) if a != value)
    if value is None:
        return 0.0013
    if isinstance(value, list) and value and isinstance(value[0], list):
        return [[v * 0.7 + 0.013 for v in row] for row in value]
    if isinstance(value, list):
        return [changed(v, info) for v in value]
    raise TypeError(f"no change known for {value!r}")


def worlds(keys: dict, key: str, base: dict[str, typing.Any]) -> list[dict[str, typing.Any]]:
    """Every setting of the keys the rule of ``key`` depends on (the product of their domains), the base
    scenario's own setting first."""
    deps = dependencies(keys, key)
    mentioned: dict[str, list] = {d: [] for d in deps}
    for k in [key, *deps]:
        for alt in alternatives(keys, k):
            for path, values in alt.items():
                if not isinstance(values, dict):
                    mentioned[path] += values
                elif "not" in values:
                    mentioned[path] += values["not"]  # (an entry's value, "any", is not a value of the key)
    domains = [domain(keys, d, base.get(d), mentioned[d]) for d in deps]
    return [dict(zip(deps, combo, strict=True)) for combo in itertools.product(*domains)]


TERM = "disturbance.terms[]."


def as_sets(setting: dict[str, typing.Any], base: dict[str, typing.Any]) -> list[str]:
    """``--set`` strings of a setting: the keys that differ from the base scenario, a term's keys as one term."""
    term = {p.removeprefix(TERM): v for p, v in setting.items() if p.startswith(TERM)}
    sets = [f"disturbance.terms={toml([{'kind': 'paper', **term}])}"] if term else []
    for path, value in setting.items():
        if not path.startswith(TERM) and value != base.get(path):
            sets.append(f"{path}={toml(value)}")
            if isinstance(value, str):
                sets += [s for s in COMPANION.get((path, value), []) if s.split("=")[0] not in setting]
    return sets


def toml(v: typing.Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list):
        return "[" + ", ".join(toml(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml(x)}" for k, x in v.items()) + "}"
    return repr(v)


def concrete(key: str) -> str:
    """The key's path in a built config (the sweep's one term is terms[0])."""
    return key.replace("terms[].", "terms[0].")


def value_at(root: BaseModel, path: str) -> typing.Any:
    node: typing.Any = root
    for part in concrete(path).split("."):
        field, _, index = part.partition("[")
        node = getattr(node, field)
        if index:
            node = node[int(index.rstrip("]"))]
    return node


def base_values(root: BaseModel, keys: dict, prefix: str = "") -> dict[str, typing.Any]:
    out = {}
    for key in keys:
        if key.startswith(TERM):
            continue
        try:
            out[key] = value_at(root, key.removeprefix(prefix))
        except (AttributeError, IndexError):
            pass
    return out


_FLOWN: dict[tuple, list] = {}


def flown(scenario: str, sets: list[str], controller: str) -> list:
    """The log and the summary of a flight (the engine on the native plant, RotorPy's plant there), cached."""
    ident = (scenario, tuple(sets), controller)
    if ident not in _FLOWN:
        cfg = build_config(scenario, sets)
        gains = controller_gains(cfg.controller, controller, set_keys(sets), cfg)
        res = fly_resolved(cfg, controller, gains)
        _FLOWN[ident] = [res.log, res.summary]
    return _FLOWN[ident]


def same(a: list, b: list) -> bool:
    return all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(a, b, strict=True))


BARE = str(Path(__file__).parent / "data" / "schema-defaults.toml")  # no key set: every key at its default


def sweep(key: str, controller: str | None = None, fly_every: bool = False) -> tuple[list[str], dict[str, int]]:
    """The sweep of one key over every setting of the keys its rule depends on: (failures, counts). A config
    key flies the schema's defaults (``BARE``) with the compiled controllers; ``controller``'s gain flies the
    ``paper`` preset's tables with that controller. ``fly_every``: fly every setting where the key acts (else
    the first), and check every other setting's refusal."""
    if controller is None:
        scenario, keys, prefix, controllers = BARE, config_universe(), "", COMPILED
    else:  # a gain's rule may name config keys (ftaqc-lag's actuator step: nominal.motor_tau_s)
        scenario, prefix, controllers = "paper", f"controller.{controller}.", (controller,)
        keys = {**config_universe(), **gains_universe(controller)}
    model, name, _ = keys[key]

    def roots_of(sets: list[str]) -> tuple[Config, BaseModel]:
        """(the config, the key's root: the config or the gains)."""
        cfg = build_config(scenario, sets)
        if controller is None:
            return cfg, cfg
        return cfg, controller_gains(cfg.controller, controller, set_keys(sets), cfg)

    cfg0, root0 = roots_of(NATIVE)
    base = base_values(cfg0, config_universe())
    if controller is not None:
        base |= {prefix + k: v for k, v in base_values(root0, gains_universe(controller), prefix).items()}
    for k, (m, n, _) in keys.items():  # the sweep's one term starts as the paper's, at the term's defaults
        if k.startswith(TERM):
            base[k] = "paper" if n == "kind" else m.model_fields[n].get_default(call_default_factory=True)
    failures: list[str] = []
    counts = {"flown": 0, "refused": 0, "unreachable": 0, "not flown": 0}
    flew = False
    for setting in worlds(keys, key, base):
        if key.startswith(TERM):
            setting = {f"{TERM}kind": "paper", **setting}  # the sweep's one term
        sets = as_sets(setting, base) + ACTING_WORLD.get(key, [])
        rotorpy = setting.get("plant.backend") == "rotorpy"
        try:
            cfg, root = roots_of((ROTORPY if rotorpy else NATIVE) + sets)
        except ConfigError:
            counts["unreachable"] += 1  # a key of the setting has no effect in it: another setting covers it
            continue
        path = concrete(key.removeprefix(prefix))
        current = value_at(root, path)
        value = ACTING_VALUE.get(key, changed(current, model.model_fields[name]))
        rotorpy = rotorpy or (key == "plant.backend" and value == "rotorpy")
        start = ROTORPY if rotorpy else NATIVE
        with_key = as_sets({**setting, key: value}, base) + ACTING_WORLD.get(key, []) + ACTING_WITH.get(key, [])
        shown = prefix + path
        owner_path, _, field = path.rpartition(".")
        owner = value_at(root, owner_path) if owner_path else root
        if inert_reason(root, owner, owner_path, field, cfg if controller else None) is not None:
            try:
                roots_of(start + with_key)
            except ConfigError as exc:
                if str(exc).startswith(f"{shown}: has no effect"):
                    counts["refused"] += 1
                else:
                    failures.append(f"{shown} at {sets}: refused for another reason: {exc}")
                continue
            failures.append(f"{shown} at {sets}: has no effect there, yet {value!r} is accepted")
            continue
        dryden = "dryden" in (setting.get("wind.kind"), value)
        if (flew and not fly_every) or (rotorpy and not HAS_ROTORPY) or (dryden and not HAS_TORCH):
            counts["not flown"] += 1
            continue
        flew = True
        counts["flown"] += 1
        fleet = ("pid",) if rotorpy else controllers
        try:
            differs = any(
                not same(flown(scenario, start + sets, c), flown(scenario, start + with_key, c)) for c in fleet
            )
        except ConfigError as exc:
            failures.append(f"{shown} at {sets}: {value!r} refused: {exc}")
            continue
        if not differs:
            failures.append(f"{shown} = {value!r} at {sets or 'the defaults'} flies the same as {current!r} ({fleet})")
    if not flew and not counts["refused"] and key not in ACTS_ELSEWHERE:
        failures.append(f"{key}: acts in no setting the sweep can reach")
    return failures, counts


# ---- the tests ---------------------------------------------------------------------------------------------------
CONFIG_KEYS = [k for k in config_universe() if k not in ACTS_ELSEWHERE]
GAIN_KEYS = [(c, k) for c in COMPILED for k in gains_universe(c)]


@pytest.mark.parametrize("key", CONFIG_KEYS)
def test_a_config_key_changes_the_flight_or_is_refused_in_every_setting_of_its_rule(key):
    """Cheap part: every setting's refusal, and one flight where the key acts."""
    failures, counts = sweep(key)
    assert not failures, "\n".join(failures)
    assert counts["flown"] + counts["refused"] > 0


@pytest.mark.parametrize(("controller", "key"), GAIN_KEYS)
def test_a_gain_changes_the_flight_or_is_refused_in_every_setting_of_its_rule(controller, key):
    failures, counts = sweep(key, controller)
    assert not failures, "\n".join(failures)
    assert counts["flown"] + counts["refused"] > 0


@pytest.mark.long
def test_the_full_sweep_flies_every_setting_where_a_key_acts():
    """Every key, every setting of its rule where it acts, flown (RotorPy's settings with its plant); a summary
    of what was flown, refused and unreachable (a setting whose own keys have no effect in it)."""
    failures: list[str] = []
    total = {"flown": 0, "refused": 0, "unreachable": 0, "not flown": 0}
    for key in CONFIG_KEYS:
        f, counts = sweep(key, fly_every=True)
        failures += f
        total = {k: total[k] + counts[k] for k in total}
    for controller, key in GAIN_KEYS:
        f, counts = sweep(key, controller, fly_every=True)
        failures += f
        total = {k: total[k] + counts[k] for k in total}
    assert not failures, "\n".join(failures)
    assert total["flown"] > len(CONFIG_KEYS) + len(GAIN_KEYS), total
    # what is left unflown is RotorPy's Dryden wind without torch (or RotorPy's settings without RotorPy)
    assert total["not flown"] == 0 or not (HAS_ROTORPY and HAS_TORCH), total


def test_the_sweep_covers_every_key_and_its_tables_name_only_real_keys():
    keys = set(config_universe()) | {k for c in COMPILED for k in gains_universe(c)}
    assert len(CONFIG_KEYS) + len(ACTS_ELSEWHERE) == len(config_universe())
    assert len(GAIN_KEYS) == sum(len(gains_universe(c)) for c in COMPILED)
    named = set(ACTING_VALUE) | set(ACTING_WORLD) | set(ACTING_WITH) | {k for k, _ in COMPANION}
    assert named <= keys, sorted(named - keys)
    assert set(ACTS_ELSEWHERE) - {"controller"} <= keys


def test_a_rule_has_settings_and_a_key_is_swept_over_all_of_them():
    keys = config_universe()
    assert dependencies(keys, "wind.phase_s") == [
        "plant.backend", "plant.trans_drag", "wind.kind", "wind.amplitude_m_s", "wind.frequency_hz",
    ]  # fmt: skip
    base = base_values(build_config(BARE, NATIVE), keys)
    settings = worlds(keys, "boundary.l", base)
    assert len(settings) == 3 * 2 * 3 * 2  # boundary.kind, boundary.adapt, boundary2.kind, boundary2.adapt
    # backend 2, trans_drag 3 (its default, the 0 its rule names, another), wind.kind 4, amplitude 2, frequency 2
    assert len(worlds(keys, "wind.phase_s", base)) == 96  # docs/scenarios.md quotes these two and the key counts
    assert (len(CONFIG_KEYS), len(GAIN_KEYS)) == (123, 76)
    failures, counts = sweep("boundary.l", fly_every=True)
    assert not failures and counts == {"flown": 7, "refused": 9, "unreachable": 20, "not flown": 0}, counts


# ---- the keys that act outside a flight's log and summary --------------------------------------------------------
def test_seed_seeds_the_noise_where_there_is_noise():
    a = flown("mocap", NATIVE, "pid")
    b = flown("mocap", [*NATIVE, "seed=7"], "pid")
    assert not same(a, b)


def test_seed_seeds_the_gym_environments_first_start():
    pytest.importorskip("gymnasium")
    from blfquad.envs.quadrotor import QuadrotorEnv

    starts = []
    for seed in (0, 7):
        env = QuadrotorEnv("paper", sets=[f"seed={seed}"])
        starts.append(env.reset()[0])
        env.close()
    assert not np.array_equal(starts[0], starts[1])


def test_scenario_names_the_run():
    import blfquad

    res = blfquad.simulate("paper", "pid", sets=["duration_s=0.01", 'scenario="mine"'], log=False)
    assert res.scenario == "mine"


def test_a_reference_function_flies():
    import blfquad

    def ref(t: float) -> np.ndarray:
        out = np.zeros(12)
        out[2] = 1.0 + 0.1 * t
        return out

    res = blfquad.simulate("paper", "pid", sets=["duration_s=0.05"], reference=ref)
    assert res.column("z_ref")[-1] == pytest.approx(1.0 + 0.1 * 0.049)
