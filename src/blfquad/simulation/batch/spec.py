"""A batch's specification: the ``--vary KEY=SPEC`` grammar (see :mod:`blfquad.simulation.batch`), where a
varied key lands in the config, its allowed range, and :class:`BatchSpec`, everything that defines a batch's runs.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
import tomllib
import types
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel

from blfquad.control import registry
from blfquad.scenarios.loader import ConfigError, parse_value
from blfquad.scenarios.schema import Config

TOP_KEYS = ("duration_s", "plant_dt_s", "control_dt_s")  # top-level keys that may be varied
SPEC_FIELDS = ("scenario", "scenario_sha256", "controller", "sets", "vary", "seed", "runs")  # what --resume checks


@dataclass(frozen=True)
class Target:
    """Where a varied key lands in the config."""

    key: str  # as written, e.g. "initial.position[2]"
    where: str  # "top", "section" or "gains"
    section: str  # Config field (section) name; "" for top and gains
    field: str  # field within the section / top-level / gains model
    index: int | None  # element of a list-valued field
    model: type[BaseModel]


@dataclass(frozen=True)
class VarySpec:
    """One ``--vary KEY=SPEC``."""

    key: str
    kind: str  # "uniform", "normal", "choice", "grid"
    params: tuple  # (low, high) | (mean, std) | values
    text: str  # KEY=SPEC as given

    @property
    def random(self) -> bool:
        """Drawn per run (not a grid)."""
        return self.kind in ("uniform", "normal", "choice")


_KEY = re.compile(r"^([A-Za-z_][\w-]*(?:\.[A-Za-z_][\w-]*)*)(?:\[(\d+)\])?$")


def _number(text: str, what: str, item: str) -> float:
    try:
        v = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        v = None
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ConfigError(f"--vary {item}: {what} must be a finite number, got {text!r}")
    return float(v)


def parse_vary(item: str) -> VarySpec:
    """Parse ``KEY=SPEC`` (see the module docstring); raises ConfigError naming the key."""
    if "=" not in item:
        raise ConfigError(f"--vary {item!r}: expected KEY=SPEC (uniform:LOW:HIGH, normal:MEAN:STD, choice:A,B, [A,B])")
    key, spec = (s.strip() for s in item.split("=", 1))
    if not _KEY.match(key):
        raise ConfigError(f"--vary {item!r}: bad key {key!r} (dotted config key, optionally [index])")
    kind, _, rest = spec.partition(":")
    if kind == "uniform":
        parts = rest.split(":")
        if len(parts) != 2:
            raise ConfigError(f"--vary {key}: expected uniform:LOW:HIGH, got {spec!r}")
        low, high = (_number(p, w, key) for p, w in zip(parts, ("LOW", "HIGH"), strict=True))
        if not low < high:
            raise ConfigError(f"--vary {key}: uniform needs LOW < HIGH, got {low} and {high}")
        return VarySpec(key, "uniform", (low, high), item)
    if kind == "normal":
        parts = rest.split(":")
        if len(parts) != 2:
            raise ConfigError(f"--vary {key}: expected normal:MEAN:STD, got {spec!r}")
        mean, std = (_number(p, w, key) for p, w in zip(parts, ("MEAN", "STD"), strict=True))
        if not std > 0:
            raise ConfigError(f"--vary {key}: normal needs STD > 0, got {std}")
        return VarySpec(key, "normal", (mean, std), item)
    if kind == "choice":
        values = _toml_list(rest, key, "choice")
        return VarySpec(key, "choice", tuple(values), item)
    if spec.startswith("["):
        values = _toml_list(spec[1:-1] if spec.endswith("]") else spec[1:], key, "grid")
        if not spec.endswith("]"):
            raise ConfigError(f"--vary {key}: a grid is a TOML list [A, B, ...], got {spec!r}")
        return VarySpec(key, "grid", tuple(values), item)
    raise ConfigError(
        f"--vary {key}: unknown spec {spec!r}; use uniform:LOW:HIGH, normal:MEAN:STD, choice:A,B,... or [A,B,...]"
    )


def _toml_list(text: str, key: str, kind: str) -> list:
    """Comma-separated TOML values (a bare word is a string, as for --set)."""
    try:
        values = tomllib.loads(f"v = [{text}]")["v"]
    except tomllib.TOMLDecodeError:
        try:
            values = [parse_value(p.strip()) for p in text.split(",")]
        except ConfigError:
            raise ConfigError(f"--vary {key}: {kind} values must be TOML values, got {text!r}") from None
    if not values:
        raise ConfigError(f"--vary {key}: {kind} needs at least one value")
    for v in values:
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"--vary {key}: {kind} values must be finite, got {v}")
    return values


def _section_model(ann: Any) -> type[BaseModel] | None:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in typing.get_args(ann):
        if isinstance(a, type) and issubclass(a, BaseModel):
            return a
    return None


def resolve_target(key: str, controller: str | None) -> Target:
    """The config location of a varied key (``controller`` None: no gains, a Python controller's); raises
    ConfigError for an unknown key."""
    m = _KEY.match(key)
    assert m is not None
    parts = m.group(1).split(".")
    index = int(m.group(2)) if m.group(2) is not None else None

    def unknown(name: str, options: Sequence[str], prefix: str) -> ConfigError:
        close = difflib.get_close_matches(name, list(options), n=1)
        hint = f"; did you mean {prefix}{close[0]}?" if close else ""
        return ConfigError(f"--vary {key}: unknown key{hint}")

    fields = Config.model_fields
    head = parts[0]
    if head == "controller":
        if controller is None:
            raise ConfigError(f"--vary {key}: a controller that is not a registered one has no gains table")
        gmodel = registry.get(controller).gains
        if len(parts) == 3:
            if parts[1] not in registry.SPECS:
                raise unknown(parts[1], list(registry.SPECS), "controller.")
            if parts[1] != controller:
                raise ConfigError(f"--vary {key}: has no effect: {controller} flies, not {parts[1]}")
            parts = ["controller", parts[2]]
        if len(parts) != 2:
            raise ConfigError(f"--vary {key}: expected controller.GAIN or controller.{controller}.GAIN")
        if parts[1] not in gmodel.model_fields:
            raise unknown(parts[1], list(gmodel.model_fields), "controller.")
        target = Target(key, "gains", "", parts[1], index, gmodel)
    elif len(parts) == 1:
        if head not in TOP_KEYS:
            if head in fields:
                raise ConfigError(f"--vary {key}: cannot be varied (top-level keys: {', '.join(TOP_KEYS)})")
            raise unknown(head, [*TOP_KEYS, *fields], "")
        target = Target(key, "top", "", head, index, Config)
    else:
        sub = _section_model(fields[head].annotation) if head in fields else None
        if sub is None or len(parts) != 2:
            if sub is None:
                raise unknown(head, [k for k in fields if _section_model(fields[k].annotation)], "")
            raise ConfigError(f"--vary {key}: unknown key")
        if parts[1] not in sub.model_fields:
            raise unknown(parts[1], list(sub.model_fields), f"{head}.")
        target = Target(key, "section", head, parts[1], index, sub)
    ann, _ = _unwrap(target.model.model_fields[target.field].annotation)
    is_list = typing.get_origin(ann) is list
    if index is not None and not is_list:
        raise ConfigError(f"--vary {key}: {m.group(1)} is not a list, it takes no [index]")
    return target


def _unwrap(ann: Any) -> tuple[Any, list]:
    """(type, constraints) of an annotation without its ``Optional`` and ``Annotated`` layers."""
    metadata: list = []
    while True:
        origin = typing.get_origin(ann)
        if origin is typing.Annotated:
            ann, *extra = typing.get_args(ann)
            for e in extra:
                metadata += list(getattr(e, "metadata", [e]))
        elif origin in (typing.Union, types.UnionType) and type(None) in typing.get_args(ann):
            rest = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(rest) != 1:
                return ann, metadata
            ann = rest[0]
        else:
            return ann, metadata


def _constraints(target: Target) -> tuple[list, tuple | None]:
    """(annotated_types constraints, Literal values) that apply to one value of the target."""
    info = target.model.model_fields[target.field]
    ann, metadata = _unwrap(info.annotation)
    metadata = list(info.metadata) + metadata
    if target.index is not None:  # one element of a list: its own constraints
        args = typing.get_args(ann)
        ann, metadata = _unwrap(args[0] if args else Any)
    literal = typing.get_args(ann) if typing.get_origin(ann) is typing.Literal else None
    return metadata, literal


def allowed_range(target: Target) -> tuple[str, Callable[[Any], bool]]:
    """A readable allowed range of the key and a test of a value against it (the single-key rules only)."""
    metadata, literal = _constraints(target)
    if literal is not None:
        return "one of " + ", ".join(repr(v) for v in literal), lambda v: v in literal
    lo = hi = None
    lo_open = hi_open = False
    for c in metadata:
        for attr, is_lo, is_open in (
            ("gt", True, True),
            ("ge", True, False),
            ("lt", False, True),
            ("le", False, False),
        ):
            v = getattr(c, attr, None)
            if v is not None:
                if is_lo:
                    lo, lo_open = v, is_open
                else:
                    hi, hi_open = v, is_open
    if lo is None and hi is None:
        return "", lambda v: True
    text = "".join(
        [
            f"{lo:g} {'<' if lo_open else '<='} " if lo is not None else "",
            target.key,
            f" {'<' if hi_open else '<='} {hi:g}" if hi is not None else "",
        ]
    )

    def ok(v: Any) -> bool:
        if not isinstance(v, int | float) or isinstance(v, bool):
            return True  # type errors are left to validation
        if lo is not None and (v <= lo if lo_open else v < lo):
            return False
        return not (hi is not None and (v >= hi if hi_open else v > hi))

    return text, ok


@dataclass
class BatchSpec:
    """Everything that defines a batch's runs (and what --resume checks)."""

    scenario: str
    controller: str
    runs: int
    vary: list[str] = field(default_factory=list)
    sets: list[str] = field(default_factory=list)
    seed: int = 0
    raw: dict = field(default_factory=dict)  # the scenario as loaded, with the sets applied (travels to workers)
    explicit: list[str] = field(default_factory=list)  # the keys the sets give explicitly (loader.set_keys)

    @property
    def specs(self) -> list[VarySpec]:
        return [parse_vary(v) for v in self.vary]

    def record(self) -> dict:
        """The stored batch spec (summary.json ``batch``)."""
        return {
            "scenario": self.scenario,
            "scenario_sha256": hashlib.sha256(json.dumps(self.raw, sort_keys=True, default=str).encode()).hexdigest(),
            "controller": self.controller,
            "sets": list(self.sets),
            "vary": list(self.vary),
            "seed": self.seed,
            "runs": self.runs,
        }


def _fmt_value(v: Any) -> str:
    """A drawn value as a TOML value (a string bare, as --set takes it)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, int | str):
        return str(v)
    return json.dumps(v)
