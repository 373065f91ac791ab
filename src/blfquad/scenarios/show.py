"""``blfquad show``: a scenario fully resolved, as a TOML scenario file that loads back to the same config.

Every key is written with the value it flies with, and the gains of every controller. Keys that are not fixed
values of the source are written commented out, under one comment line saying why:

* left out of the source, what they mean depends on other keys: ``initial.position`` and ``initial.euler`` start
  on the reference at t = 0; the vehicle keys of ``[plant]`` are Table 1's on the native backend and the RotorPy
  parameter set's on the rotorpy one; those of ``[nominal]`` Table 1's (the RotorPy vehicle's eq.-2 equivalent on
  that backend), or with ``nominal.follow_plant = true`` the plant's;
* they have no effect in this scenario (scenarios/effect.py): written, they would be refused at any other value;
* they are optional and unset (``sensor.kalman_*``: None, derived from other keys; TOML has no null).

So the file behaves as its source under further ``--set`` overrides too. Inside a list of tables
(``disturbance.terms``) a key without effect is left out (an inline table takes no comment).
"""

from __future__ import annotations

import re
from typing import Any

BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def toml_key(key: str) -> str:
    import tomli_w

    return key if BARE_KEY.match(key) else tomli_w.dumps({key: 0}).rsplit(" = ", 1)[0]


def toml_value(value: Any) -> str:
    """One TOML value on one line (arrays and tables inline)."""
    import tomli_w

    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    return tomli_w.dumps({"v": value})[len("v = ") :].rstrip("\n")


def toml_tables(doc: dict, prefix: str = "", follow: dict[str, str] | None = None) -> list[str]:
    """``doc`` as TOML lines: its plain keys, then one ``[table]`` per nested dict (recursively). A dotted key in
    ``follow`` is written commented out, after a comment line with its note (once per table and note)."""
    follow = follow or {}
    lines: list[str] = []
    noted: set[str] = set()
    for k, v in doc.items():
        if isinstance(v, dict):
            continue
        if v is None:  # an optional key left unset (TOML has no null): derived from other keys
            lines.append(f"# {toml_key(k)}: unset (None), derived from the keys above")
            continue
        why = follow.get(f"{prefix}{k}")
        if why is not None and why not in noted:
            lines.append(f"# {why}:")
            noted.add(why)
        lines.append(("# " if why is not None else "") + f"{toml_key(k)} = {toml_value(v)}")
    for k, v in doc.items():
        if isinstance(v, dict):
            name = f"{prefix}{toml_key(k)}"
            plain = any(not isinstance(x, dict) for x in v.values()) or not v
            lines += ["", f"[{name}]"] if plain else []  # a table of tables only needs no header of its own
            lines += toml_tables(v, f"{name}.", follow)
    return lines


def scenario_toml(scenario: str, sets: list[str]) -> str:
    """The fully resolved scenario as a TOML scenario file (module docstring). Loading it (``build_config``,
    ``blfquad run FILE``) gives the same Config, and the same gains for each controller, as ``scenario`` with
    ``sets``. Raises ConfigError on bad input."""
    from blfquad._version import __version__
    from blfquad.control.registry import SPECS
    from blfquad.scenarios.effect import inert_paths, prune
    from blfquad.scenarios.loader import apply_overrides, build_config, controller_gains, load_scenario_dict
    from blfquad.scenarios.schema import ASSUMED_KEYS, VehicleConfig

    cfg = build_config(scenario, sets)
    inert = inert_paths(cfg)
    doc = prune(cfg.model_dump(mode="json", exclude={"controller"}), {p for p in inert if "[" in p})
    tables = {k: v for k, v in cfg.controller.items() if isinstance(v, dict)}
    flat = {k: v for k, v in cfg.controller.items() if not isinstance(v, dict)}
    gains = {name: controller_gains(tables, name).model_dump(mode="json") for name in SPECS}
    doc["controller"] = {**flat, **gains}
    raw = apply_overrides(load_scenario_dict(scenario)[1], sets)

    def table(name: str) -> dict:
        return raw.get(name) if isinstance(raw.get(name), dict) else {}

    shown = "shown commented out, with the values they fly with"
    follow: dict[str, str] = {}
    for k in ("position", "euler"):
        if table("initial").get(k) is None:
            follow[f"initial.{k}"] = f"left out of the source, these start on the reference at t = 0 ({shown})"
    rotorpy = cfg.plant.backend == "rotorpy"
    for k in VehicleConfig.model_fields:
        if k not in table("plant"):  # what a key left out means depends on the backend
            follow[f"plant.{k}"] = (
                "left out of the source, these are plant.rotorpy_vehicle's own (shown with Table 1's)"
                if rotorpy
                else "left out of the source: Table 1's (on the rotorpy backend, plant.rotorpy_vehicle's own)"
            )
        if k in ASSUMED_KEYS or k in table("nominal"):
            continue
        if cfg.nominal.follow_plant:
            why = f"left out of the source, these follow [plant] (nominal.follow_plant; {shown})"
        elif rotorpy:
            why = "left out of the source, these are the RotorPy vehicle's eq.-2 equivalent (shown with Table 1's)"
        else:
            why = "left out of the source: Table 1's, whatever [plant] says (nominal.follow_plant = true: [plant]'s)"
        follow[f"nominal.{k}"] = why
    for path, reason in inert.items():
        if "[" not in path:
            follow[path] = f"{reason.replace('has no effect', 'no effect')}, shown commented out"
    text = " ".join([scenario, *(f"--set {s}" for s in sets)]).replace("\n", "\\n").replace("\r", "\\r")
    head = [
        f"# blfquad show {text}",
        f"# The fully resolved scenario (blfquad {__version__}): `blfquad run THIS_FILE` flies what it names.",
    ]
    if flat:
        head.append("# The plain keys of [controller] apply to the controller flown, over its [controller.NAME] table.")
    return "\n".join([*head, "", *toml_tables(doc, "", follow)]) + "\n"
