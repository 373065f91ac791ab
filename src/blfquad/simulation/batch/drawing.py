"""Drawing a batch's runs: :func:`make_spec` validates a batch up front, and :class:`RunBuilder` draws each
run's values (deterministic in the batch seed and the run index alone) and validates its config.

A run's config is resolved as every config is, by ``Config.model_validate`` (its derived defaults included: a
``[nominal]`` with ``follow_plant = true`` follows the varied plant, a start left out follows the varied
reference; a varied key that has no effect is refused, whatever its value); only the varied tables are validated
again. A run that cannot be flown (a rule coupling varied keys, a start outside the controller's initial
barriers) is an ``invalid`` row whose message begins with the varied keys and their values.
"""

from __future__ import annotations

import json
import math
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from blfquad.control import registry
from blfquad.scenarios.effect import INERT_ERROR, conditions, inert_reason, keys_to_recheck
from blfquad.scenarios.loader import (
    ConfigError,
    check_flown_tables,
    config_from_dict,
    controller_gains,
    format_validation,
    scenario_and_explicit,
    set_keys,
)
from blfquad.scenarios.schema import Config
from blfquad.simulation.batch.spec import BatchSpec, Target, _fmt_value, allowed_range, resolve_target
from blfquad.simulation.runner import preflight
from blfquad.simulation.user_controllers import is_reference, load_controller


def make_spec(
    scenario: str,
    controller: str,
    runs: int,
    vary: Sequence[str] = (),
    sets: Sequence[str] = (),
    seed: int = 0,
) -> BatchSpec:
    """Load and validate a batch: the scenario, the controller, every spec (up front). Raises ConfigError."""
    if runs < 1:
        raise ConfigError(f"--runs: must be >= 1, got {runs}")
    if seed < 0:
        raise ConfigError(f"--seed: must be >= 0, got {seed}")
    raw, explicit = scenario_and_explicit(scenario, list(sets))
    spec = BatchSpec(scenario, controller, runs, list(vary), list(sets), seed, raw, sorted(explicit))
    builder = RunBuilder.from_spec(spec)  # validates base config, controller and every spec
    if builder.python is not None:
        check_python_controller(builder)
    return spec


def check_python_controller(builder: RunBuilder) -> None:
    """Fly a Python controller one control sample on the base config, before anything is written: a return it
    cannot take (the wrong shape, a RotorPy command dict) is the controller's fault, not a draw's, so the batch is
    refused (ConfigError, as ``blfquad run`` refuses it) rather than written as a batch of invalid runs."""
    from blfquad.simulation.runner import fly_resolved

    cfg = builder.base_cfg
    fly_resolved(cfg.model_copy(update={"duration_s": cfg.control_dt_s}), builder.python, None, log=False)


class RunBuilder:
    """Draws, validates and packs runs of one batch; built once per process (or Dask task)."""

    def __init__(self, spec: BatchSpec, base_cfg: Config) -> None:
        self.spec = spec
        self.base_cfg = base_cfg
        # a controller given as FILE.py:Name / module:Name: a ControllerSpec (registered here, flown compiled) or
        # a Python controller (flown in worker processes, with no registered controller: flown None, no gains,
        # packed as blfquad run packs it)
        self.python: object | None = None
        flown: str | None = spec.controller
        if is_reference(spec.controller):
            got = load_controller(spec.controller)
            if isinstance(got, str):
                flown = got
            else:
                self.python, flown = got, None
        self.controller = flown
        explicit = set_keys(spec.sets)  # every key given: another controller's table has no effect, reset or not
        check_flown_tables(explicit, flown)  # --set controller.<other>.KEY: no effect (--vary: resolve_target)
        mine = frozenset(spec.explicit)
        self.base_gains = None if flown is None else controller_gains(base_cfg.controller, flown, mine, base_cfg)
        self.vary = spec.specs
        keys = [v.key for v in self.vary]
        dup = {k for k in keys if keys.count(k) > 1}
        if dup:
            raise ConfigError(f"--vary {sorted(dup)[0]}: given more than once")
        if flown is None:
            for v in self.vary:
                if v.key.split(".")[0].split("[")[0] == "controller":
                    raise ConfigError(f"--vary {v.key}: a Python controller ({spec.controller}) has no gains table")
        self.targets = [resolve_target(v.key, flown) for v in self.vary]
        self.grid = [(i, v.params) for i, v in enumerate(self.vary) if v.kind == "grid"]
        self.grid_size = math.prod(len(p) for _, p in self.grid) if self.grid else 1
        self.total = spec.runs * self.grid_size
        raw_nominal = spec.raw.get("nominal")
        self.raw_nominal = raw_nominal if isinstance(raw_nominal, dict) else {}
        self._dumps = {
            name: getattr(base_cfg, name).model_dump()
            for name in Config.model_fields
            if isinstance(getattr(base_cfg, name), BaseModel)
        }
        # the varied keys of the config: checked for effect whatever their drawn value
        self._varied = frozenset(t.field if t.where == "top" else f"{t.section}.{t.field}" for t in self.targets)
        self._check_effect()
        # a run's config is checked for effect on these keys only (the others act as in the base config)
        self._recheck = keys_to_recheck(base_cfg, self._varied)
        self._gains_dump = {} if self.base_gains is None else self.base_gains.model_dump()
        raw_initial = spec.raw.get("initial")
        self._initial_unset = [k for k in ("position", "euler") if k not in (raw_initial or {})]
        # the controller's preflight (ftaqc refuses a start outside its initial barriers, as blfquad run does):
        # checked per run only when a varied key can move the start, the reference, the barriers or the gains;
        # the base config once here
        self._check_barrier = False
        if flown is not None and registry.get(flown).preflight is not None:
            preflight(base_cfg, flown, self.base_gains)
            self._check_barrier = any(
                t.where in ("top", "gains") or t.section in ("initial", "reference", "boundary", "boundary2")
                for t in self.targets
            )
        self._fields = {name: getattr(base_cfg, name) for name in Config.model_fields}
        for t in self.targets:
            if t.index is None:
                continue
            whole = self.base_value(Target(t.key, t.where, t.section, t.field, None, t.model))
            name = f"{t.section or 'controller'}.{t.field}"
            if whole is None:
                raise ConfigError(
                    f"--vary {t.key}: {name} is not set in the scenario (it has a computed default); "
                    f"set the whole list with --set {name}=[...]"
                )
            if t.index >= len(whole):
                raise ConfigError(f"--vary {t.key}: index {t.index} out of range ({name} has {len(whole)} values)")
        self._check_specs()

    @classmethod
    def from_spec(cls, spec: BatchSpec) -> RunBuilder:
        """The (cached) builder of a batch spec."""
        return _builder(json.dumps(spec.__dict__, sort_keys=True, default=str), spec)

    # -- up-front checks --------------------------------------------------------------------------------------
    def _check_effect(self) -> None:
        """A varied key that has no effect in the base config is refused, unless a key of its condition is varied
        too (then each run is checked: a run where it has no effect is invalid)."""
        for spec, t in zip(self.vary, self.targets, strict=True):
            if t.where == "gains":
                continue
            owner = self.base_cfg if t.where == "top" else getattr(self.base_cfg, t.section)
            reason = inert_reason(self.base_cfg, owner, "" if t.where == "top" else t.section, t.field)
            if reason is None:
                continue
            paths = {p for alt in conditions(type(owner), t.field) or [] for p in alt}
            paths = {p if "." in p or t.where == "top" else f"{t.section}.{p}" for p in paths}
            if not paths & self._varied:
                key = t.field if t.where == "top" else f"{t.section}.{t.field}"
                raise ConfigError(f"--vary {spec.text}: {key} {reason}")

    def _check_specs(self) -> None:
        for spec, target in zip(self.vary, self.targets, strict=True):
            rng_text, ok = allowed_range(target)
            path = {"gains": f"controller.{target.field}", "top": target.field}.get(
                target.where, f"{target.section}.{target.field}"
            )
            # a rule that couples this key with another varied key of its table is left to each run
            alone = not any(
                o is not target and (o.where, o.section) == (target.where, target.section) for o in self.targets
            )
            if spec.kind == "uniform":
                bounds, probes = list(spec.params), list(spec.params)
                what = "the range"
            elif spec.kind == "normal":
                mean, std = spec.params
                bounds, probes = [mean - 4 * std, mean + 4 * std], [mean]
                what = "MEAN +/- 4 STD"
            else:
                bounds, probes = list(spec.params), list(spec.params)
                what = "the value"
            for b in bounds:
                if not ok(b):
                    raise ConfigError(
                        f"--vary {spec.text}: {what} reaches {b!r}, outside the allowed range of {spec.key} "
                        f"({rng_text})"
                    )
            for p in probes:
                values = [self.base_value(t) for t in self.targets]
                values[self.targets.index(target)] = float(p) if spec.kind in ("uniform", "normal") else p
                got = self._resolve(values, self.base_cfg.seed)
                # a value the schema refuses is the spec's fault; a start the controller cannot take (its
                # preflight) is a property of the draw: such runs are invalid rows, so every controller flies the
                # same draws
                # (a key without effect in the base config is refused by _check_effect; at a probe, only one whose
                # condition is varied too: left to each run)
                if isinstance(got, _Failure) and not got.preflight and not got.inert:
                    err = got.message
                    if err.startswith((path + ":", path + ".", path + "[")) or alone:
                        raise ConfigError(f"--vary {spec.text}: at {spec.key}={_fmt_value(p)}: {err}")

    def base_value(self, target: Target) -> Any:
        """The base config's value of a target."""
        if target.where == "gains":
            v = self._gains_dump[target.field]
        elif target.where == "top":
            v = self._fields[target.field]
        else:
            v = self._dumps[target.section][target.field]
        return v[target.index] if target.index is not None and isinstance(v, list) else v

    # -- one run ------------------------------------------------------------------------------------------------
    def draw(self, i: int) -> tuple[int, list]:
        """(config seed, values of the varied keys) of run i: deterministic in (seed, i) alone."""
        ss = np.random.SeedSequence(self.spec.seed, spawn_key=(i,))
        seed = int(ss.generate_state(1, np.uint32)[0])  # 32 bits: what the sensor's numba generator takes
        rng = None
        values: list = [None] * len(self.vary)
        g = i % self.grid_size
        for j, params in reversed(self.grid):  # last grid key varies fastest
            values[j] = params[g % len(params)]
            g //= len(params)
        for j, v in enumerate(self.vary):
            if not v.random:
                continue
            if rng is None:
                rng = np.random.Generator(np.random.PCG64(ss.spawn(1)[0]))
            if v.kind == "uniform":
                values[j] = float(rng.uniform(v.params[0], v.params[1]))
            elif v.kind == "normal":
                values[j] = float(rng.normal(v.params[0], v.params[1]))
            else:
                values[j] = v.params[int(rng.integers(len(v.params)))]
        return seed, values

    def config_for(self, values: Sequence[Any], seed: int) -> tuple[Config, BaseModel] | str:
        """(config, gains) with the varied values set, or why the run cannot be flown: one line that begins with
        the varied keys and their values (``at reference.period_s=4: ...``)."""
        got = self._resolve(values, seed)
        if not isinstance(got, _Failure):
            return got
        drawn = ", ".join(f"{v.key}={_fmt_value(x)}" for v, x in zip(self.vary, values, strict=True))
        return f"at {drawn}: {got.message}"

    def _resolve(self, values: Sequence[Any], seed: int) -> tuple[Config, BaseModel] | _Failure:
        sections: dict[str, dict] = {}
        top: dict[str, Any] = {"seed": seed}
        gains: dict[str, Any] = {}
        for target, value in zip(self.targets, values, strict=True):
            if target.where == "gains":
                dest, base = gains, self._gains_dump
            elif target.where == "top":
                dest, base = top, self._fields
            else:
                dest = sections.setdefault(target.section, {})
                base = self._dumps[target.section]
            if target.index is not None:
                cur = list(dest.get(target.field, base[target.field]))  # checked in __init__: a long enough list
                cur[target.index] = value
                value = cur
            dest[target.field] = value
        if "reference" in sections and self._initial_unset:
            initial = sections.setdefault("initial", {})
            for k in self._initial_unset:  # left out: Config starts it on the (varied) reference
                initial.setdefault(k, None)
        prefix = ""
        try:
            update: dict[str, Any] = dict(top)
            for name, upd in sections.items():
                if name == "nominal":
                    continue
                prefix = f"{name}."
                # from the keys the scenario set, so that the table knows which keys were given (the RotorPy
                # backend maps only the [plant] keys a scenario sets onto the vehicle's own parameters)
                base = getattr(self.base_cfg, name)
                given = {k: self._dumps[name][k] for k in base.model_fields_set}
                update[name] = type(base).model_validate({**given, **upd})
            follow = sections.get("nominal", {}).get("follow_plant", self.base_cfg.nominal.follow_plant)
            if "nominal" in sections or (follow is True and "plant" in sections):
                # the [nominal] table as given, with its varied keys (Config completes it from the varied plant
                # when it follows the plant)
                update["nominal"] = {**self.raw_nominal, **sections.get("nominal", {})}
            prefix = ""
            context = {"varied": self._varied, "recheck": self._recheck}
            cfg = Config.model_validate({**self._fields, **update}, context=context)
            prefix = "controller."
            g = type(self.base_gains).model_validate({**self._gains_dump, **gains}) if gains else self.base_gains
        except ValidationError as exc:
            return _Failure(format_validation(exc, prefix), False, exc.errors()[0]["type"] == INERT_ERROR)
        if self._check_barrier:
            try:
                preflight(cfg, self.controller, g)
            except ConfigError as exc:
                return _Failure(f"{self.controller} cannot start there: {exc}", True)
        return cfg, g


class _Failure:
    """Why a run cannot be flown: the message, whether the controller's preflight said so, and whether it is a
    key without effect."""

    def __init__(self, message: str, preflight: bool, inert: bool = False) -> None:
        self.message = message
        self.preflight = preflight
        self.inert = inert


_BUILDERS: dict[str, RunBuilder] = {}
_BUILDERS_LOCK = threading.Lock()


def _builder(key: str, spec: BatchSpec) -> RunBuilder:
    """One RunBuilder per distinct batch spec and process (a Dask worker reuses it across tasks)."""
    with _BUILDERS_LOCK:
        if key in _BUILDERS:
            return _BUILDERS[key]
    try:
        base = config_from_dict(spec.raw, frozenset(spec.explicit))
    except ConfigError as exc:
        raise ConfigError(f"scenario {spec.scenario}: {exc}") from None
    if not is_reference(spec.controller):
        controller_gains(base.controller, spec.controller)  # unknown controller -> ConfigError
    builder = RunBuilder(spec, base)
    with _BUILDERS_LOCK:
        if len(_BUILDERS) >= 8:
            _BUILDERS.clear()
        _BUILDERS[key] = builder
    return builder
