"""Dotted ``NAME=VALUE`` overrides of a build's parameters, type checked (``with_overrides``), and
their nested dict form for storage (``params_to_dict``, ``params_from_dict``)."""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any, Mapping

from kinegraph.motion.params.build import GraphParams


def _field_names(obj: Any, prefix: str = "") -> list[str]:
    out = []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            out += _field_names(v, prefix + f.name + ".")
        else:
            out.append(prefix + f.name)
    return out


def _parse_value(name: str, text: Any, typ: Any) -> Any:
    if not isinstance(text, str):
        value = text
    elif typ is bool:
        low = text.strip().lower()
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"parameter {name} wants true/false, got {text!r}")
    elif typ is int:
        try:
            return int(text)
        except ValueError:
            raise ValueError(f"parameter {name} wants a whole number, got {text!r}") from None
    elif typ is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"parameter {name} wants a number (inf allowed), got {text!r}") from None
    else:
        return text
    # non-string values (from JSON or Python): check the type
    if typ is bool and not isinstance(value, bool):
        raise TypeError(f"parameter {name} wants a bool, got {type(value).__name__}")
    if typ is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise TypeError(f"parameter {name} wants an int, got {type(value).__name__}")
    if typ is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise TypeError(f"parameter {name} wants a number, got {type(value).__name__}")
        return float(value)
    if typ is str and not isinstance(value, str):
        raise TypeError(f"parameter {name} wants a string, got {type(value).__name__}")
    return value


def _set(obj: Any, path: list[str], raw: Any, full: str) -> Any:
    hints = typing.get_type_hints(type(obj))
    names = {f.name for f in dataclasses.fields(obj)}
    head = path[0]
    if head not in names:
        raise KeyError(head)
    cur = getattr(obj, head)
    if len(path) == 1:
        if dataclasses.is_dataclass(cur):
            raise ValueError(f"parameter {full} is a group; set one of its fields, e.g. {full}.{dataclasses.fields(cur)[0].name}")
        return dataclasses.replace(obj, **{head: _parse_value(full, raw, hints[head])})
    if not dataclasses.is_dataclass(cur):
        raise KeyError(full)
    return dataclasses.replace(obj, **{head: _set(cur, path[1:], raw, full)})


def with_overrides(params: GraphParams, overrides: Mapping[str, Any] | list[str]) -> GraphParams:
    """A copy of ``params`` with dotted names set, e.g. ``{"loops.min_period_fraction": "0.9"}``.

    Parameters
    ----------
    params : GraphParams
        Starting values (not changed).
    overrides : mapping of str to str or value, or list of "NAME=VALUE" strings
        String values are parsed by the field's type (bool: true/false, float: "inf" allowed).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones), a value that does not parse, or a
        value out of range.
    """
    if isinstance(overrides, (list, tuple)):
        pairs = {}
        for item in overrides:
            if not isinstance(item, str) or "=" not in item:
                raise ValueError(f"parameter override {item!r} must look like NAME=VALUE, e.g. window=5")
            k, v = item.split("=", 1)
            pairs[k.strip()] = v.strip()
        overrides = pairs
    out = params
    for name, raw in overrides.items():
        if name == "name":
            raise ValueError("parameter 'name' is the preset's name; choose a preset instead of setting it")
        try:
            out = _set(out, name.split("."), raw, name)
        except KeyError:
            known = ", ".join(n for n in _field_names(params) if n != "name")
            raise ValueError(f"unknown parameter {name!r}; known parameters: {known}") from None
    if overrides:
        out = dataclasses.replace(out, name=params.name if params.name.endswith("+custom") else params.name + "+custom")
    return out


def params_to_dict(params: GraphParams) -> dict[str, Any]:
    """Nested plain dict (JSON-ready: infinities become the string "inf")."""
    def conv(v: Any) -> Any:
        if isinstance(v, float) and math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if isinstance(v, dict):
            return {k: conv(x) for k, x in v.items()}
        return v
    return conv(dataclasses.asdict(params))


def params_from_dict(d: Mapping[str, Any]) -> GraphParams:
    """Inverse of ``params_to_dict``; unknown names raise ``ValueError``."""
    flat: dict[str, Any] = {}

    def walk(prefix: str, m: Mapping[str, Any]) -> None:
        for k, v in m.items():
            if isinstance(v, Mapping):
                walk(prefix + k + ".", v)
            else:
                flat[prefix + k] = v

    walk("", d)
    name = flat.pop("name", "custom")
    # strings such as "inf" go through the string parser; other values are type checked
    base = dataclasses.replace(GraphParams(), name=name)
    out = base
    for k, v in flat.items():
        if isinstance(v, str) and v in ("inf", "-inf"):
            v = float(v)
        try:
            out = _set(out, k.split("."), v, k)
        except KeyError:
            raise ValueError(f"unknown parameter {k!r} in stored params") from None
    return out
