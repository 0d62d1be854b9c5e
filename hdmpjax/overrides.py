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


def _parse(text: str) -> Any:
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def _tuples(value: Any) -> Any:
    """Lists (as JSON and literals give them) as tuples, at every depth."""
    return tuple(_tuples(v) for v in value) if isinstance(value, (list, tuple)) else value


def _coerce(key: str, value: Any, text: str, current: Any, annotation: Any) -> Any:
    """``value`` (parsed from ``text``) as the type of the key's ``current`` value, or of its
    annotation when it is None now; ConfigError naming the key otherwise."""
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
        value = _tuples(value)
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
        key, text = key.strip(), text.strip()
        cfg = _replace(cfg, key.split("."), (_parse(text), text), key, cfg)
    return cfg


def _replace(node: Any, path: list[str], given: tuple[Any, str], key: str, root: Any) -> Any:
    names = {f.name: f for f in dataclasses.fields(node)}
    if path[0] not in names:
        keys = "\n  ".join(valid_keys(root))
        raise ConfigError(f"unknown config key {key!r}; valid keys:\n  {keys}")
    current = getattr(node, path[0])
    if len(path) == 1:
        if dataclasses.is_dataclass(current):
            raise ConfigError(f"{key} is a group; set one of its keys, e.g. {key}.<name>=...")
        hints = typing.get_type_hints(type(node))
        value = _coerce(key, *given, current, hints.get(path[0]))
    else:
        if not dataclasses.is_dataclass(current):
            keys = "\n  ".join(valid_keys(root))
            raise ConfigError(f"unknown config key {key!r}; valid keys:\n  {keys}")
        value = _replace(current, path[1:], given, key, root)
    return dataclasses.replace(node, **{path[0]: value})


def to_dict(cfg: Any) -> dict:
    """JSON-ready nested dict of a config."""
    return dataclasses.asdict(cfg)


def added_key(default: Any, since: str) -> Any:
    """A config field added after run directories existed (``since``: the date): its
    ``default`` must keep the computation before it, and a saved config that lacks the key
    (``restore``) takes that default."""
    return dataclasses.field(default=default, metadata={"added": since})


def declared_default(cls: type, name: str, key: str) -> Any:
    """The default of field ``name`` as the first class in ``cls``'s bases that declares it
    gives it (``HRLConfig.pretrain_lr``'s, not ``PickPlaceConfig``'s override of it), if it
    was declared with ``added_key``; ConfigError naming ``key`` otherwise."""
    for base in reversed(cls.__mro__):
        field = getattr(base, "__dataclass_fields__", {}).get(name)
        if field is not None:
            if "added" in field.metadata:
                return field.default
            break
    raise ConfigError(f"it has no {key} (damaged, or not written by hdmpjax)")


def restore(template: Any, saved: dict) -> tuple[Any, list[str]]:
    """A config as ``saved`` (an earlier config's ``to_dict``, read back from JSON) records it,
    built on ``template`` (a config of the same experiment, for the structure and the types;
    none of its values is kept) with every value type-checked as an override is.

    A key ``saved`` lacks, if declared with ``added_key``, was added to hdmpjax after it was
    written; it takes the default of the class that first declares it (``declared_default``):
    the value that keeps the computation before the key (the paper's ``pretrain_lr=1e-4``, not
    the 3e-3 that ``pickplace`` has set since). Returns the config and those added keys. Any
    other missing key, or a saved key this version has no field for, is a ConfigError naming
    it."""
    values: dict[str, Any] = {}
    added: list[str] = []

    def walk(node: Any, stored: dict, prefix: str) -> None:
        extra = sorted(set(stored) - {f.name for f in dataclasses.fields(node)})
        if extra:
            keys = ", ".join(prefix + name for name in extra)
            raise ConfigError(f"{keys} is saved, but this hdmpjax has no such key")
        for field in dataclasses.fields(node):
            key, value = prefix + field.name, getattr(node, field.name)
            if field.name not in stored:
                leaves = dict(_leaves(declared_default(type(node), field.name, key), key))
                values.update(leaves)
                added.extend(leaves)
            elif dataclasses.is_dataclass(value):
                walk(value, stored[field.name], key + ".")
            else:
                values[key] = _tuples(stored[field.name])

    walk(template, saved, "")
    cfg = template
    for key, value in values.items():
        cfg = _replace(cfg, key.split("."), (value, repr(value)), key, cfg)
    return cfg, added


def _leaves(value: Any, key: str):
    """``(dotted key, value)`` of every leaf under ``key`` (``value`` itself if not a group)."""
    if not dataclasses.is_dataclass(value):
        yield key, value
        return
    for field in dataclasses.fields(value):
        yield from _leaves(getattr(value, field.name), f"{key}.{field.name}")
