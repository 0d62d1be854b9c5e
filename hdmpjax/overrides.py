"""``key.sub=value`` overrides of frozen config dataclasses, validated before anything compiles."""

from __future__ import annotations

import ast
import dataclasses
import typing
from typing import Any


class ConfigError(ValueError):
    """A config override names a key that does not exist or gives a value of the wrong type."""


def valid_keys(cfg: Any, prefix: str = "") -> list[str]:
    """Every dotted leaf key of a nested config dataclass."""
    keys = []
    for field in dataclasses.fields(cfg):
        value = getattr(cfg, field.name)
        if dataclasses.is_dataclass(value):
            keys += valid_keys(value, f"{prefix}{field.name}.")
        else:
            keys.append(prefix + field.name)
    return keys


def _coerce(key: str, text: str, current: Any, annotation: Any) -> Any:
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError):
        value = text
    want = type(current)
    options = [typing.get_origin(a) or a for a in typing.get_args(annotation)]
    if value is None and type(None) in options:
        return None  # an optional key (``float | None``) set back to None
    if want is bool and not isinstance(value, bool):
        raise ConfigError(f"{key} must be True or False, got {text!r}")
    # the types the value may take: the current value's, or a key now None its annotation's
    types = (
        (want,)
        if current is not None
        else tuple(a for a in options if isinstance(a, type) and a is not type(None))
    )
    if float in types and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if (want is tuple or current is None) and isinstance(value, list):
        value = tuple(value)
    if types and not isinstance(value, types):
        names = " or ".join(t.__name__ for t in types)
        like = f"(like {current!r})" if current is not None else "or None"
        raise ConfigError(f"{key} must be {names} {like}, got {text!r}")
    return value


def apply_overrides(cfg: Any, overrides: list[str]) -> Any:
    """Returns ``cfg`` with each ``a.b=value`` applied; raises ConfigError listing valid keys."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r} is not of the form key=value")
        key, text = item.split("=", 1)
        cfg = _replace(cfg, key.strip().split("."), text.strip(), key.strip(), cfg)
    return cfg


def _replace(node: Any, path: list[str], text: str, key: str, root: Any) -> Any:
    names = {f.name: f for f in dataclasses.fields(node)}
    if path[0] not in names:
        keys = "\n  ".join(valid_keys(root))
        raise ConfigError(f"unknown config key {key!r}; valid keys:\n  {keys}")
    current = getattr(node, path[0])
    if len(path) == 1:
        if dataclasses.is_dataclass(current):
            raise ConfigError(f"{key} is a group; set one of its keys, e.g. {key}.<name>=...")
        hints = typing.get_type_hints(type(node))
        value = _coerce(key, text, current, hints.get(path[0]))
    else:
        if not dataclasses.is_dataclass(current):
            keys = "\n  ".join(valid_keys(root))
            raise ConfigError(f"unknown config key {key!r}; valid keys:\n  {keys}")
        value = _replace(current, path[1:], text, key, root)
    return dataclasses.replace(node, **{path[0]: value})


def to_dict(cfg: Any) -> dict:
    """JSON-ready nested dict of a config."""
    return dataclasses.asdict(cfg)
