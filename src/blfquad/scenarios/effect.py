"""No setting without effect: when a config key acts, and the one check of the keys a scenario sets.

A field of the schema (or of any :class:`~blfquad.scenarios.fields.Strict` model, a controller's gains
included) that acts only under some settings declares them with :func:`applies`::

    step: Vec6 = Field([0.0] * 6, json_schema_extra=applies({"kind": ["step"]}))
    velocity_m_s: Vec3 = Field(..., json_schema_extra=applies({"plant.backend": ["rotorpy"], "kind": [...]}))

Each argument of :func:`applies` is one alternative: a table of conditions that must all hold; the key acts when
any alternative holds. A condition's path without a dot names a sibling key (the same table, or the same term of
a list of tables); a dotted path is absolute from the config's root. Its value is the list of values under which
the key acts, or ``{"not": [...]}``, the values under which it does not; for a key whose value is a list (one
entry per channel or axis), ``{"any": [...]}`` holds when some entry is one of the values and ``{"any_not": [...]}``
when some entry is none of them (a per-channel rule declared on the whole vector: the key acts when it acts on
some channel). A key with no declaration always acts; one declared with :func:`never` acts under no setting (it is
kept for a reason its declaration gives, e.g. the controllers' vehicle model mirrors the plant's keys).

:func:`check_effect` (run by ``Config``'s last validator, so by every way a config is made: a file, ``--set``,
``--vary``, Python) refuses a key that the scenario *sets* (pydantic's ``model_fields_set``, through the whole
``inherit`` chain) to a value other than its default while its conditions fail, naming the key, the setting that
makes it inert and what would make it act. A key set to its default while inert is accepted: it says nothing
the default would not, flies the same, and is not recorded (:func:`effective_dump`, result.json's config, leaves
out every inert key). A varied key (``blfquad batch --vary``) is refused whatever its value.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from pydantic import BaseModel
from pydantic_core import PydanticCustomError

INERT_ERROR = "inert_key"  # the pydantic error type of a refusal (loader.format_validation prints it as is)


FORMS = ("not", "any", "any_not")  # a condition's value: a list of values, or one of these tables


def applies(*alternatives: dict[str, Any]) -> dict[str, Any]:
    """The ``json_schema_extra`` of a key that acts only when one of ``alternatives`` holds (module docstring)."""
    for alt in alternatives:
        for path, values in alt.items():
            ok = isinstance(values, list) or (
                isinstance(values, dict) and len(values) == 1 and list(values)[0] in FORMS
            )
            if not ok:
                raise TypeError(
                    f"applies: condition on {path!r} must be a list of values or {{'not' | 'any' | 'any_not': [...]}}"
                )
    return {"applies": [dict(a) for a in alternatives]}


def never(reason: str) -> dict[str, Any]:
    """The ``json_schema_extra`` of a key that acts under no setting, with the reason it is kept (set to anything
    but its default, it is refused: ``has no effect: <reason>``)."""
    return {"never": reason}


def never_reason(model: type[BaseModel], name: str) -> str | None:
    extra = model.model_fields[name].json_schema_extra
    return extra.get("never") if isinstance(extra, dict) else None


def conditions(model: type[BaseModel], name: str) -> list[dict[str, Any]] | None:
    """The alternatives under which field ``name`` of ``model`` acts (None: it always acts)."""
    extra = model.model_fields[name].json_schema_extra
    return extra.get("applies") if isinstance(extra, dict) else None


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, list) and not v:
        return "[]"
    return str(v)


_UNKNOWN = object()  # a condition's path outside the tree checked (a gain's condition on the config, no config given)


def _lookup(root: BaseModel, owner: BaseModel, owner_path: str, path: str) -> tuple[str, Any]:
    """(shown path, value) of a condition's path: a sibling of ``owner`` or an absolute dotted path (``_UNKNOWN``
    when ``root`` has no such path)."""
    if "." not in path:
        return (f"{owner_path}.{path}" if owner_path else path), getattr(owner, path)
    node: Any = root
    for part in path.split("."):
        if not isinstance(node, BaseModel) or part not in type(node).model_fields:
            return path, _UNKNOWN
        node = getattr(node, part)
    return path, node


def _holds(value: Any, values: Any) -> bool:
    if isinstance(values, dict) and "not" in values:
        return value not in values["not"]
    if isinstance(values, dict) and "any" in values:
        return any(v in values["any"] for v in value)
    if isinstance(values, dict):
        return any(v not in values["any_not"] for v in value)
    return value in values


def _want(shown: str, values: Any) -> str:
    if isinstance(values, dict) and "not" in values:
        return f"{shown} is not " + " or ".join(_fmt(v) for v in values["not"])
    if isinstance(values, dict) and "any" in values:
        return f"some entry of {shown} is " + " or ".join(_fmt(v) for v in values["any"])
    if isinstance(values, dict):
        return f"some entry of {shown} is not " + " or ".join(_fmt(v) for v in values["any_not"])
    if values == [[]]:
        return f"{shown} is empty"
    if len(values) == 1:
        return f"{shown} = {_fmt(values[0])}"
    return f"{shown} is " + ", ".join(_fmt(v) for v in values[:-1]) + f" or {_fmt(values[-1])}"


def _have(shown: str, value: Any) -> str:
    if isinstance(value, list) and value and isinstance(value[0], BaseModel):
        return f"{shown} set"
    return f"{shown} = {_fmt(value)}"


def inert_reason(
    root: BaseModel, owner: BaseModel, owner_path: str, name: str, context: BaseModel | None = None
) -> str | None:
    """Why field ``name`` of ``owner`` (at ``owner_path`` in ``root``) has no effect, or None when it acts:
    ``"has no effect with A = x (it applies when A = y)"``. A dotted path is looked up in ``context`` when given
    (a controller's gains: the config they fly in), else in ``root``; a path neither has holds (the key acts)."""
    reason = never_reason(type(owner), name)
    if reason is not None:
        return f"has no effect: {reason}"
    alts = conditions(type(owner), name)
    if not alts:
        return None
    have: list[str] = []
    want: list[str] = []
    for alt in alts:
        failed = []
        parts = []
        for path, values in alt.items():
            shown, value = _lookup(root if context is None or "." not in path else context, owner, owner_path, path)
            parts.append(_want(shown, values))
            if value is not _UNKNOWN and not _holds(value, values):
                failed.append(_have(shown, value))
        if not failed:
            return None
        have += [f for f in failed if f not in have]
        want.append(" and ".join(parts))
    return f"has no effect with {' and '.join(have)} (it applies when {' or when '.join(want)})"


def when(model: type[BaseModel], name: str, owner_path: str = "") -> str | None:
    """``"applies when A = x or when B = y"`` for a field with conditions (None: it always acts)."""
    reason = never_reason(model, name)
    if reason is not None:
        return f"never applies: {reason}"
    alts = conditions(model, name)
    if not alts:
        return None
    shown = [
        " and ".join(_want(p if "." in p or not owner_path else f"{owner_path}.{p}", v) for p, v in alt.items())
        for alt in alts
    ]
    return "applies when " + " or when ".join(shown)


def walk(model: BaseModel, path: str = "") -> Iterator[tuple[BaseModel, str, str]]:
    """(owner, owner's path, field name) of every field of ``model`` and of its nested tables and lists of tables,
    in schema order."""
    for name in type(model).model_fields:
        value = getattr(model, name)
        yield model, path, name
        where = f"{path}.{name}" if path else name
        if isinstance(value, BaseModel):
            yield from walk(value, where)
        elif isinstance(value, list):
            for i, item in enumerate(value):
                if isinstance(item, BaseModel):
                    yield from walk(item, f"{where}[{i}]")


def _plain(path: str) -> str:
    """A path without its list indices (``disturbance.terms[1].step`` -> ``disturbance.terms.step``)."""
    out, depth = [], 0
    for c in path:
        depth += c == "["
        if not depth:
            out.append(c)
        depth -= c == "]"
    return "".join(out)


def check_effect(
    root: BaseModel,
    varied: frozenset[str] | set[str] = frozenset(),
    keys: frozenset[str] | None = None,
    context: BaseModel | None = None,
) -> None:
    """Refuse (``PydanticCustomError``) the first key set to a non-default value, or varied, that has no effect.
    ``varied``: dotted keys (``disturbance.step``) checked whatever their value. ``keys``: when given, only these
    keys (concrete paths, :func:`keys_to_recheck`) are checked, not the whole tree: a batch's run, whose other keys
    were checked once in its base config and cannot have changed their effect. ``context``: the config a
    controller's gains (``root``) fly in; their conditions on it are checked for the ``varied`` (the user's own)
    keys only: a file's gains table serves every config around it, as its other keys serve every controller."""
    fields = walk(root) if keys is None else (_field_at(root, key) for key in sorted(keys))
    for owner, path, name in fields:
        key = f"{path}.{name}" if path else name
        if name not in owner.model_fields_set and key not in varied and _plain(key) not in varied:
            continue
        mine = key in varied or _plain(key) in varied
        reason = inert_reason(root, owner, path, name, context if mine else None)
        if reason is None:
            continue
        info = type(owner).model_fields[name]
        if key not in varied and _plain(key) not in varied:
            default = info.get_default(call_default_factory=True)
            if getattr(owner, name) == default:
                continue
        raise PydanticCustomError(INERT_ERROR, "{key}: {reason}", {"key": key, "reason": reason})


def _field_at(root: BaseModel, key: str) -> tuple[BaseModel, str, str]:
    """(owner, owner's path, field name) of a concrete dotted key (``disturbance.terms[1].scale``)."""
    path, _, name = key.rpartition(".")
    node: Any = root
    if path:
        for part in path.split("."):
            field, _, index = part.partition("[")
            node = getattr(node, field)
            if index:
                node = node[int(index.rstrip("]"))]
    return node, path, name


def keys_to_recheck(base: BaseModel, varied: frozenset[str] | set[str]) -> frozenset[str]:
    """The keys of ``base`` whose effect can change when the ``varied`` keys (plain dotted paths) change: the
    varied keys themselves and every key with a condition on one of them. The others keep the effect they have in
    ``base``."""
    out = set()
    varied = set(varied)
    for owner, path, name in walk(base):
        key = f"{path}.{name}" if path else name
        if key in varied or _plain(key) in varied:
            out.add(key)
            continue
        for alt in conditions(type(owner), name) or []:
            paths = {_plain(p if "." in p or not path else f"{path}.{p}") for p in alt}
            if paths & varied:
                out.add(key)
    return frozenset(out)


def inert_paths(root: BaseModel) -> dict[str, str]:
    """Every key that has no effect in ``root`` (set or not), with its reason, by dotted path."""
    out = {}
    for owner, path, name in walk(root):
        reason = inert_reason(root, owner, path, name)
        if reason is not None:
            out[f"{path}.{name}" if path else name] = reason
    return out


def prune(doc: dict, inert: dict[str, str] | set[str], path: str = "") -> dict:
    """``doc`` (a ``model_dump``) without the keys of ``inert``; a table left empty is left out too."""
    out: dict = {}
    for k, v in doc.items():
        where = f"{path}.{k}" if path else k
        if where in inert:
            continue
        if isinstance(v, dict):
            v = prune(v, inert, where)
            if not v:
                continue
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            v = [prune(x, inert, f"{where}[{i}]") for i, x in enumerate(v)]
        out[k] = v
    return out
