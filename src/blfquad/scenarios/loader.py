"""Scenarios: TOML presets and files, ``--set`` overrides, and validation into a :class:`Config`.

Nothing but TOML is ever parsed (no eval, no pickle, no YAML tags). Every failure raises :class:`ConfigError`
with a one-line message naming the key or path and what is allowed.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError
from pydantic_core import PydanticCustomError

from blfquad.errors import ConfigError
from blfquad.scenarios.effect import INERT_ERROR, check_effect
from blfquad.scenarios.schema import Config

__all__ = ["ConfigError", "build_config", "controller_gains"]


def preset_names() -> list[str]:
    """Names of the built-in presets (``scenarios/presets/*.toml``)."""
    root = resources.files("blfquad.scenarios") / "presets"
    return sorted(p.name[:-5] for p in root.iterdir() if p.name.endswith(".toml"))


def _read_toml_text(text: str, where: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: malformed TOML: {exc}") from None


MAX_INHERIT_DEPTH = 8


def load_scenario_dict(scenario: str) -> tuple[str, dict]:
    """(name, raw dict) of a preset name or a TOML file path. A top-level ``inherit`` key starts from another
    scenario and overrides it: a preset name, or a TOML file path relative to the file that inherits it. A cycle
    is refused with its chain (``inherit: cycle a.toml -> b.toml -> a.toml``)."""
    return _load(scenario, None, [], [])


def _presets_dir() -> Path:
    return Path(str(resources.files("blfquad.scenarios") / "presets"))


def _path_like(ref: str) -> bool:
    return ref.endswith(".toml") or "/" in ref or "\\" in ref


def _read_scenario_file(path: Path, shown: str) -> dict:
    """The TOML table of a scenario file (UTF-8, as TOML requires)."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"scenario file {shown}: unreadable ({exc.strerror or exc.__class__.__name__})") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"scenario file {shown}: not UTF-8 (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
            "scenario files must be UTF-8 text (TOML is UTF-8)"
        ) from None
    return _read_toml_text(text, f"scenario file {shown}")


def _load(ref: str, base: Path | None, chain: list[str], seen: list[str]) -> tuple[str, dict]:
    """Load ``ref`` (a preset name or a path; relative to ``base``, the folder of the including file, when it is
    inherited), following its ``inherit``. ``chain``/``seen``: the refs as written and their identities so far."""
    presets = preset_names()
    inherited = base is not None
    if ref in presets:
        key, name, where = f"preset {ref}", ref, f"preset {ref}"
        path, folder = None, _presets_dir()
    else:
        path = Path(ref) if base is None or Path(ref).is_absolute() else base / ref
        if not (_path_like(ref) or path.exists()):
            close = difflib.get_close_matches(ref, presets, n=1)
            if inherited:
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise ConfigError(
                    f"inherit: {ref!r} (in {chain[-1]}) is neither a preset ({', '.join(presets)}) nor a .toml "
                    f"file{hint}"
                )
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ConfigError(f"scenario {ref!r}: not a preset ({', '.join(presets)}) nor a .toml file{hint}")
        if not path.exists():
            if inherited:
                raise ConfigError(f"inherit: file {ref!r} (in {chain[-1]}) not found (looked for {path})")
            raise ConfigError(f"scenario file {ref}: not found")
        if not path.is_file():
            if inherited:
                raise ConfigError(f"inherit: {ref!r} (in {chain[-1]}) is not a file ({path})")
            raise ConfigError(f"scenario file {ref}: not a file")
        key, name, where, folder = str(path.resolve()), path.stem, f"scenario file {ref}", path.resolve().parent
    shown = [*chain, ref]
    if key in seen:
        raise ConfigError(f"inherit: cycle {' -> '.join(shown)} (a scenario cannot inherit itself)")
    if len(chain) > MAX_INHERIT_DEPTH:
        raise ConfigError(f"inherit: chain deeper than {MAX_INHERIT_DEPTH} scenarios: {' -> '.join(shown)}")
    if ref in presets:
        text = (resources.files("blfquad.scenarios") / "presets" / f"{ref}.toml").read_text(encoding="utf-8")
        raw = _read_toml_text(text, where)
    else:
        raw = _read_scenario_file(path, ref)
    inherit = raw.pop("inherit", None)
    if inherit is not None:
        if not isinstance(inherit, str) or not inherit.strip():
            raise ConfigError(
                f"inherit: must be a preset name ({', '.join(presets)}) or a .toml file path, got {inherit!r} "
                f"(in {ref})"
            )
        _, base_raw = _load(inherit, folder, shown, [*seen, key])
        raw = merge(base_raw, raw)
    return name, raw


def merge(base: dict, over: dict) -> dict:
    """Recursive dict merge, ``over`` wins."""
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def parse_value(text: str, key: str | None = None) -> Any:
    """A ``--set`` value in TOML syntax; a bare word that is not TOML is taken as a string. ``key``: the key it is
    set to, named in the refusal (``--set duration_s=[1,2: not a TOML value ...``)."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        if text and all(c.isalnum() or c in "-_." for c in text) and not text[0].isdigit():
            return text
        shown = f"--set {key}={text}" if key is not None else f"--set value {text!r}"
        raise ConfigError(
            f"{shown}: not a TOML value (a number, true or false, a \"quoted string\", a [list] or a {{table}})"
        ) from None


def apply_overrides(raw: dict, sets: list[str]) -> dict:
    """Apply ``KEY=VALUE`` overrides (dotted keys) to a raw config dict."""
    out = copy.deepcopy(raw)
    for item in sets:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected KEY=VALUE")
        key, value = item.split("=", 1)
        key = key.strip()
        parts = key.split(".")
        if not key or any(not p for p in parts):
            raise ConfigError(f"--set {item!r}: empty key")
        node = out
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"--set {key}: {p} is not a table")
            node = nxt
        node[parts[-1]] = parse_value(value.strip(), key)
    return out


def set_keys(sets: list[str] | tuple[str, ...] | None) -> frozenset[str]:
    """The dotted keys that ``--set`` strings set: a key given a table sets each key of it, and a key given a list
    of tables sets each key of its tables (``disturbance.terms[1].step``). These keys are the user's
    explicit ones: each is checked for effect whatever its value (:func:`config_from_dict`)."""
    keys: set[str] = set()

    def leaves(key: str, value: Any) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                leaves(f"{key}.{k}", v)
            return
        keys.add(key)
        if isinstance(value, list):
            for i, item in enumerate(value):
                if isinstance(item, dict):
                    leaves(f"{key}[{i}]", item)

    for item in sets or ():
        if "=" not in item:
            continue  # refused by apply_overrides
        key, value = item.split("=", 1)
        leaves(key.strip(), parse_value(value.strip(), key.strip()))
    return frozenset(keys)


def check_flown_tables(keys: frozenset[str] | set[str], flown: str | None, option: str = "--set") -> None:
    """Refuse an explicit key (``--set``/``--vary``) of a controller table other than the flown one's: it has no
    effect (``controller.ftaqc.k1`` while pid flies). ``flown`` None: a controller that is not a registered one
    (a Python object), which has no gains table at all. A file may carry every controller's table (presets do)."""
    from blfquad.control import registry

    for key in sorted(keys):
        parts = key.split(".")
        if parts[0] != "controller" or len(parts) < 2:
            continue
        if flown is None:
            raise ConfigError(
                f"{option} {key}: has no effect: the controller that flies is your own (not a registered one), "
                "which has no gains table"
            )
        if len(parts) >= 3 and parts[1] in registry.SPECS and parts[1] != flown:
            mine = parts[2] in registry.get(flown).gains.model_fields
            raise ConfigError(
                f"{option} {key}: has no effect: {flown} flies, not {parts[1]} (fly {parts[1]} with --controller "
                f"{parts[1]}" + (f", or set controller.{flown}.{parts[2]})" if mine else ")")
            )


def _check_finite(value: Any, key: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{key}: must be a finite number, got {value}")
    if isinstance(value, list):
        for i, v in enumerate(value):
            _check_finite(v, f"{key}[{i}]")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_finite(v, f"{key}.{k}")


def _check_keys(raw: dict, model: type[BaseModel], prefix: str) -> None:
    fields = model.model_fields
    for key, value in raw.items():
        full = f"{prefix}{key}"
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=1)
            hint = f"; did you mean {prefix}{close[0]}?" if close else ""
            raise ConfigError(f"{full}: unknown key{hint}")
        ann = fields[key].annotation
        sub = _model_of(ann)
        if sub is not None and isinstance(value, dict):
            _check_keys(value, sub, f"{full}.")
        if sub is not None and isinstance(value, list):  # a list of tables (disturbance.terms)
            for i, item in enumerate(value):
                if isinstance(item, dict):
                    _check_keys(item, sub, f"{full}[{i}].")


def _model_of(ann: Any) -> type[BaseModel] | None:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in getattr(ann, "__args__", ()) or ():
        if isinstance(a, type) and issubclass(a, BaseModel):
            return a
    return None


_NAMED = re.compile(r"^([A-Za-z_][\w.\[\]-]*): ")


def format_validation(exc: ValidationError, prefix: str = "") -> str:
    """One line from a pydantic error: the dotted key (after ``prefix``), the message and the value given. A
    message that already names a key within the failing table (``reference.points: ...``) is kept as it is."""
    err = exc.errors()[0]
    loc = ""
    for p in err["loc"]:
        if str(p).startswith("function-"):
            continue
        loc += f"[{p}]" if isinstance(p, int) else (f".{p}" if loc else str(p))
    key = prefix + loc if loc else prefix.rstrip(".") or "config"
    msg = err["msg"]
    if msg.startswith("Value error, "):
        msg = msg[len("Value error, ") :]
    named = _NAMED.match(msg)
    if err["type"] == INERT_ERROR or (
        named and (key == "config" or named.group(1) == key or named.group(1).startswith((key + ".", key + "[")))
    ):
        return msg
    got = err.get("input")
    shown = "" if isinstance(got, dict | BaseModel) or got is None else f" (got {got!r})"
    return f"{key}: {msg}{shown}"


def controller_gains(
    raw_controller: dict, name: str, explicit: frozenset[str] = frozenset(), cfg: BaseModel | None = None
) -> BaseModel:
    """Resolve the gains of controller ``name``: its defaults, then ``[controller.<name>]``, then the flat
    keys of ``[controller]``. ``explicit``: the dotted keys the user set (:func:`set_keys`); a gain among them
    without effect is refused whatever its value, under the conditions on ``cfg`` (the config flown) too."""
    from blfquad.control import registry

    GAINS = registry.gains_models()
    model = registry.get(name).gains
    for other in raw_controller:
        if isinstance(raw_controller[other], dict) and other not in GAINS:
            close = difflib.get_close_matches(other, list(GAINS), n=1)
            hint = f"; did you mean controller.{close[0]}?" if close else ""
            raise ConfigError(f"controller.{other}: unknown controller table{hint}")
    for cname, table in raw_controller.items():
        if isinstance(table, dict):
            _check_keys(table, GAINS[cname], f"controller.{cname}.")
    flat = {k: v for k, v in raw_controller.items() if not isinstance(v, dict)}
    _check_keys(flat, model, "controller.")
    merged = merge(raw_controller.get(name, {}), flat)
    try:
        gains = model(**merged)
    except ValidationError as exc:
        loc = exc.errors()[0]["loc"]
        prefix = "controller." if loc and str(loc[0]) in flat else f"controller.{name}."
        raise ConfigError(format_validation(exc, prefix)) from None
    mine = {k.split(".", 2)[2] for k in explicit if k.startswith(f"controller.{name}.") and k.count(".") == 2}
    mine |= {k.split(".", 1)[1] for k in explicit if k.startswith("controller.") and k.count(".") == 1}
    try:  # a gain that declares when it acts (scenarios/effect.py, paths within the gains table)
        check_effect(gains, frozenset(mine), context=cfg)
    except PydanticCustomError as exc:
        raise ConfigError(f"controller.{name}.{exc.message()}") from None
    return gains


def scenario_dict(scenario: str, sets: list[str] | None = None) -> dict:
    """The raw table of a scenario (preset or file, ``inherit`` followed) with the ``--set`` overrides applied and
    its ``scenario`` name defaulting to the preset's name or the file's stem. Not validated."""
    return scenario_and_explicit(scenario, sets)[0]


_MISSING = object()


def _raw_at(raw: dict, key: str) -> Any:
    node: Any = raw
    for part in key.split("."):
        name, _, index = part.partition("[")
        if not isinstance(node, dict) or name not in node:
            return _MISSING
        node = node[name]
        if index:
            i = int(index.rstrip("]"))
            if not isinstance(node, list) or i >= len(node):
                return _MISSING
            node = node[i]
    return node


def scenario_and_explicit(scenario: str, sets: list[str] | None = None) -> tuple[dict, frozenset[str]]:
    """(:func:`scenario_dict`, the keys the user set explicitly): the ``--set`` keys (:func:`set_keys`), less
    those that undo a value the scenario file gives (``--set disturbance.step=[0,0,0,0,0,0]`` over
    step-disturbance's step: how a kind is switched back without writing a file; such a key is checked as a
    file's key is, so it is accepted at its default)."""
    name, base = load_scenario_dict(scenario)
    raw = apply_overrides(base, sets or [])
    raw.setdefault("scenario", name)
    explicit = {k for k in set_keys(sets) if _raw_at(base, k) in (_MISSING, _raw_at(raw, k))}
    return raw, frozenset(explicit)


def config_from_dict(raw: dict, explicit: frozenset[str] = frozenset()) -> Config:
    """Validate a raw scenario table into a :class:`Config` (``Config.model_validate``, which fills the derived
    defaults), after checking it for non-finite numbers and unknown keys. ``explicit``: the keys the user set
    (:func:`set_keys` of the ``--set`` strings), refused without effect whatever their value; a key a file sets
    is refused only when it differs from its default (scenarios/effect.py). Raises ConfigError with a one-line
    message; ``raw`` is left as it was."""
    _check_finite(raw, "config")
    controller = raw.get("controller", {})
    if not isinstance(controller, dict):
        raise ConfigError("controller: must be a table of gains")
    _check_keys({k: v for k, v in raw.items() if k != "controller"}, Config, "")
    try:
        return Config.model_validate(raw, context={"varied": explicit} if explicit else None)
    except ValidationError as exc:
        raise ConfigError(format_validation(exc)) from None


def build_config(scenario: str, sets: list[str] | None = None, seed: int | None = None) -> Config:
    """Load a preset or file, apply overrides, validate. Raises ConfigError with a one-line message."""
    raw, explicit = scenario_and_explicit(scenario, sets)
    if seed is not None:
        raw["seed"] = seed
    return config_from_dict(raw, explicit)
