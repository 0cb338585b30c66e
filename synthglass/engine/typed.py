"""Typed dataclasses from parsed YAML, and dotted-key overrides (`--set a.b=value`).

Every problem is a `UserError` whose one line names the file (or `--set`), the key path, the
value and what is allowed. Unknown keys are errors. Values of `--set` are parsed as YAML
scalars or flow collections (`yaml.safe_load`), so `--set optim.lr=1e-4`,
`--set data.sources.0.root=renders/x` and `--set 'data.size=[84, 70]'` all work.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import types
import typing
from typing import Any, Literal

import yaml

from synthglass.errors import UserError

_FLOAT_TEXT = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


class ConfigError(Exception):
    """A problem at a key path; the loader prefixes the file name and raises UserError."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key
        self.message = message


def show(value) -> str:
    """Short text of a value for error messages."""
    text = repr(value) if isinstance(value, str) else json.dumps(value, default=str)
    return text if len(text) <= 80 else text[:77] + "..."


def _join(prefix: str, name) -> str:
    return f"{prefix}.{name}" if prefix else str(name)


def parse_value(hint, value, key: str):
    """`value` checked and converted to the type `hint` (a field annotation)."""
    origin = typing.get_origin(hint)
    if hint is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(hint)
        if value is None and type(None) in options:
            return None
        errors = []
        for option in options:
            if option is type(None):
                continue
            try:
                return parse_value(option, value, key)
            except ConfigError as error:
                errors.append(error.message)
        raise ConfigError(key, errors[0] if len(errors) == 1 else f"{key} = {show(value)}: expected "
                          + " or ".join(_type_name(o) for o in options))
    if origin is Literal:
        allowed = typing.get_args(hint)
        if value not in allowed:
            raise ConfigError(key, f"{key} = {show(value)}: allowed {list(allowed)}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, f"{key} = {show(value)}: expected true or false")
        return value
    if hint is int:
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, f"{key} = {show(value)}: expected an integer")
        return value
    if hint is float:
        # PyYAML reads 5e-6 (no dot) as text; accept numeric text for number fields.
        if isinstance(value, str) and _FLOAT_TEXT.match(value.strip()):
            value = float(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(key, f"{key} = {show(value)}: expected a finite number")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"{key} = {show(value)}: expected text")
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"{key} = {show(value)}: expected a list")
        args = typing.get_args(hint)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(key, f"{key} = {show(value)}: expected {len(args)} items")
            return tuple(parse_value(a, v, f"{key}.{i}") for i, (a, v) in enumerate(zip(args, value)))
        item = args[0] if args else Any
        items = [parse_value(item, v, f"{key}.{i}") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(key, f"{key} = {show(value)}: expected a mapping")
        return {str(k): v for k, v in value.items()}
    if dataclasses.is_dataclass(hint):
        return parse_dataclass(hint, value, key)
    raise TypeError(f"no parser for the field type {hint!r} at {key}")


def _type_name(hint) -> str:
    return getattr(hint, "__name__", str(hint))


def parse_dataclass(cls, data, prefix: str = ""):
    """An instance of dataclass `cls` from a mapping; missing keys keep their defaults."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(prefix, f"{prefix or 'the top level'} = {show(data)}: expected a mapping of keys")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    values = {}
    for name, value in data.items():
        key = _join(prefix, name)
        if name not in fields:
            raise ConfigError(key, f"unknown key {key}; known keys of {prefix or 'the top level'}: {sorted(fields)}")
        values[name] = parse_value(hints[name], value, key)
    required = [n for n, f in fields.items() if n not in values and f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    if required:
        raise ConfigError(_join(prefix, required[0]), f"missing key {_join(prefix, required[0])}")
    try:
        return cls(**values)
    except (ValueError, TypeError) as error:  # __post_init__ checks of ranges
        raise ConfigError(prefix, f"{prefix + ': ' if prefix else ''}{error}") from None


def to_plain(value):
    """Dataclasses, tuples and nested containers as YAML-safe dicts, lists and scalars."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    return value


# ----------------------------------------------------------------------------- overrides


def parse_override(text: str) -> tuple[list[str], object]:
    """`a.b.0.c=value` -> (["a", "b", "0", "c"], YAML value). Raises UserError."""
    if "=" not in text:
        raise UserError(f"--set {text}: expected KEY=VALUE with a dotted key, e.g. optim.lr=1e-4")
    key, _, raw = text.partition("=")
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise UserError(f"--set {text}: the key is empty or has an empty part")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError as error:
        line = str(error).splitlines()[0]
        raise UserError(f"--set {text}: the value is not valid YAML ({line})") from None
    return key.split("."), value


def apply_override(data: dict, cls, path: list[str], value, origin: str) -> None:
    """Set `path` in the raw mapping `data` (parsed YAML of dataclass `cls`) to `value`.

    Every step of the path must exist in the schema: a field of a dataclass, an index of a list
    that exists, or any key of a free-form mapping. Raises UserError naming `origin`.
    """
    hint: Any = cls
    node: Any = data
    for depth, part in enumerate(path):
        key = ".".join(path[: depth + 1])
        hint = _strip_optional(hint)
        last = depth == len(path) - 1
        if dataclasses.is_dataclass(hint):
            fields = {f.name: f for f in dataclasses.fields(hint) if f.init}
            if part not in fields:
                raise UserError(f"{origin}: unknown key {key}; known keys here: {sorted(fields)}")
            child_hint = typing.get_type_hints(hint)[part]
            if last:
                node[part] = value
                return
            if node.get(part) is None:
                node[part] = _default_plain(fields[part])
            node, hint = node[part], child_hint
        elif typing.get_origin(hint) in (list, tuple):
            if not isinstance(node, list) or not part.isdigit() or int(part) >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise UserError(f"{origin}: {key}: index {part} is not in the list of {size} items")
            args = typing.get_args(hint)
            if last:
                node[int(part)] = value
                return
            node, hint = node[int(part)], args[0] if args else Any
        elif typing.get_origin(hint) is dict or hint is dict or hint is Any:
            if not isinstance(node, dict):
                raise UserError(f"{origin}: {key}: {'.'.join(path[:depth])} is not a mapping")
            if last:
                node[part] = value
                return
            node = node.setdefault(part, {})
            hint = Any
        else:
            raise UserError(f"{origin}: {key}: {'.'.join(path[:depth])} has no keys below it")


def _strip_optional(hint):
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        if len(options) == 1:
            return options[0]
    return hint


def _default_plain(field: dataclasses.Field):
    if field.default_factory is not dataclasses.MISSING:
        return to_plain(field.default_factory())
    if field.default is not dataclasses.MISSING and field.default is not None:
        return to_plain(field.default)
    return {}


def load_yaml_config(path, cls, from_dict, overrides=()):
    """Read a YAML config of dataclass `cls` (yaml.safe_load), then apply `--set` overrides in order.

    `from_dict(data, origin)` builds and checks the config; the file alone must be valid (its
    errors name the file), then each override is checked as it is applied (errors name it).
    Raises UserError.
    """
    from pathlib import Path

    path = Path(path)
    if not path.is_file():
        raise UserError(f"config file not found: {path}")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as error:
        raise UserError(f"{path}: not valid YAML ({str(error).splitlines()[0]})") from None
    data = {} if data is None else data
    from_dict(data, str(path))
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, cls, keys, value, f"--set {text}")
        from_dict(data, f"--set {text}")
    return from_dict(data, str(path))
