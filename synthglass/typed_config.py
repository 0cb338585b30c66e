"""Typed configs from YAML: the one mechanism behind scene families, training runs and studies.

A config is a tree of dataclasses. Each field is declared with `setting(default, doc, ...)` (a
nested dataclass with `section(cls, doc)`): its docstring, allowed bounds or options and the
marks `identity.py` reads live in the field's metadata, readable at run time (`field_doc`,
`documented_yaml`, which writes each field's bounds beside its docstring). A bound is declared on
its field and checked on parsing (of a list of numbers, on every item); a dataclass's
`__post_init__` keeps only the rules that are not a field's range (one field against another, a
multiple of 14), raising `FieldError` to name the key. `parse_dataclass` turns parsed YAML into
the dataclasses; every problem is a `ConfigError` at a key path, which a loader turns into a
one-line `UserError` naming the file (or the `--set` that caused it), the key path, the value and
what is allowed. Unknown keys are errors; missing keys keep their defaults.

Numbers: PyYAML reads `1e-3` (an exponent without a dot) as text; every number field reads
numeric text as the number it spells, so `--set optim.lr=1e-4` and `exterior.buildings: 1e3`
both mean numbers (and are then range-checked like any other).

Value types with their own YAML form (a scene family's `Range`, `Choice`) define
`from_config(key, value, field_metadata)` and `to_yaml()`; the parser and writer call them.

`--set dotted.key=value` overrides (`apply_overrides`) walk the same schema, so a key that is not
a field, an index past a list's end or a value below a leaf is refused with the key named.

The validation is written here rather than delegated to pydantic: pydantic is not a dependency
of the package, its errors are several lines in its own words (which would have to be mapped
back to these messages one error type at a time), and scene families need checks pydantic does
not express directly (options kept in the schema's order, mix members resolved relative to
their file, sections allowed per builder).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import types
import typing
from pathlib import Path
from typing import Any, Literal

import yaml

from synthglass.errors import UserError

__all__ = [
    "ConfigError", "FieldError", "apply_override", "apply_overrides", "bounds_of", "bounds_text",
    "check_bounds", "documented_yaml", "dotted_overrides", "field_doc", "field_docs", "is_section",
    "load_yaml", "number", "out_of_bounds", "parse_dataclass", "parse_override", "parse_value",
    "section", "setting", "show", "strip_optional", "to_plain",
]

_NUMERIC_TEXT = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$")


class ConfigError(Exception):
    """A problem at a key path; the loader prefixes the file name and raises UserError."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key
        self.message = message


class FieldError(ValueError):
    """A rule of a dataclass's `__post_init__` broken by field `name` (the rules that are not the
    field's own bounds: one field against another); parsing names the key path,
    `<key> = <value>: <rule>`."""

    def __init__(self, name: str, value, rule: str):
        super().__init__(f"{name} = {show(value)}: {rule}")
        self.name, self.value, self.rule = name, value, rule


# ----------------------------------------------------------------------------- declaring fields


def setting(default=dataclasses.MISSING, doc: str = "", lo=None, hi=None, *, lo_open: bool = False,
            hi_open: bool = False, options=None, run_only: bool = False, resumable: bool = False,
            added_later: bool = False):
    """A config field: its default (lists and dicts are copied per instance), docstring, allowed
    bounds (numbers, ranges and the items of lists of numbers: [lo, hi], None unbounded;
    `lo_open` / `hi_open` leave a bound out, (lo, hi]) or options (text and choices), and what it
    means for identity:

    - `run_only`: changes how a run runs, not what it computes (threads, logging, caches): left
      out of result identities, and may change when a run resumes;
    - `resumable`: changes the result, yet a resumed run may change it (how long it trains; a
      value the checkpoint supersedes);
    - `added_later`: added after results were cached: left out of identities while it holds its
      default, so identities made before the field existed still hold.
    """
    metadata = {"doc": doc, "bounds": (lo, hi), "open": (lo_open, hi_open), "options": options,
                "run_only": run_only, "resumable": resumable or run_only, "added_later": added_later}
    if isinstance(default, (list, dict)):
        return dataclasses.field(default_factory=lambda: copy.deepcopy(default), metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def section(cls, doc: str = ""):
    """A nested dataclass field, its defaults when the YAML omits it."""
    return dataclasses.field(default_factory=cls, metadata={"doc": doc})


def field_doc(field: dataclasses.Field) -> str:
    return field.metadata.get("doc", "")


def bounds_of(cls, name: str) -> dict:
    """The bounds of field `name` of dataclass `cls` as `setting` keywords (lo, hi, lo_open,
    hi_open), for a field that must keep another one's range."""
    metadata = {f.name: f for f in dataclasses.fields(cls)}[name].metadata
    (lo, hi), (lo_open, hi_open) = metadata.get("bounds", (None, None)), metadata.get("open", (False, False))
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open}


def out_of_bounds(instance) -> list[tuple[str, object, str]]:
    """(field name, value, allowed bounds text) of every number field of a dataclass instance
    outside its declared bounds (for settings made in code rather than parsed)."""
    found = []
    for f in dataclasses.fields(instance):
        value = getattr(instance, f.name)
        lo, hi = f.metadata.get("bounds", (None, None))
        if (lo, hi) == (None, None) or isinstance(value, bool) or not isinstance(value, (int, float)):
            continue
        try:
            check_bounds(f.name, value, (value,), lo, hi, *f.metadata.get("open", (False, False)))
        except ConfigError:
            found.append((f.name, value, bounds_text(lo, hi, *f.metadata.get("open", (False, False)))))
    return found


def _is_value_type(hint) -> bool:
    return isinstance(hint, type) and hasattr(hint, "from_config")


def is_section(hint) -> bool:
    """Whether an annotation is a nested config dataclass (not a value type such as Range)."""
    return dataclasses.is_dataclass(hint) and not _is_value_type(hint)


def field_docs(cls, prefix: str = "", skip=lambda name: False) -> dict[str, str]:
    """{key path: docstring} of every field of dataclass `cls` and its sections (for docs and
    help texts); `skip(name)` leaves out top-level fields."""
    docs = {}
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if skip(f.name):
            continue
        key = f"{prefix}.{f.name}" if prefix else f.name
        docs[key] = field_doc(f)
        if is_section(hints[f.name]):
            docs.update(field_docs(hints[f.name], key))
    return docs


# ----------------------------------------------------------------------------- parsing values


def show(value) -> str:
    """Short text of a value for error messages."""
    text = repr(value) if isinstance(value, str) else json.dumps(value, default=str)
    return text if len(text) <= 80 else text[:77] + "..."


def bounds_text(lo, hi, lo_open: bool = False, hi_open: bool = False) -> str:
    """`[lo, hi]`, `(lo, hi]`, `[lo, inf]` ...: the allowed values as error messages and
    documented YAML show them."""
    return (f"{'(' if lo_open else '['}{'-inf' if lo is None else lo}, "
            f"{'inf' if hi is None else hi}{')' if hi_open else ']'}")


def number(key: str, value, integer: bool) -> float | int:
    """`value` as an int or a finite float; numeric text (YAML's `1e-3`) counts as its number."""
    if isinstance(value, str) and _NUMERIC_TEXT.match(value.strip()):
        value = float(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, f"{key} = {show(value)}: expected {'an integer' if integer else 'a number'}")
    if not math.isfinite(value):
        raise ConfigError(key, f"{key} = {show(value)}: expected a finite number")
    if integer and isinstance(value, float):
        if not value.is_integer():
            raise ConfigError(key, f"{key} = {show(value)}: expected an integer")
        value = int(value)
    return int(value) if integer else float(value)


def check_bounds(key: str, shown, values, lo, hi, lo_open: bool = False, hi_open: bool = False) -> None:
    """ConfigError unless every one of `values` lies in [lo, hi] (None: unbounded; an open bound
    excludes its own value)."""
    for value in values:
        below = lo is not None and (value <= lo if lo_open else value < lo)
        above = hi is not None and (value >= hi if hi_open else value > hi)
        if below or above:
            raise ConfigError(key, f"{key} = {show(shown)}: out of range, allowed "
                                   f"{bounds_text(lo, hi, lo_open, hi_open)}")


def parse_value(hint, value, key: str, metadata=None):
    """`value` checked and converted to the type `hint` (a field annotation) with the bounds and
    options of the field's `metadata`."""
    metadata = metadata or {}
    origin = typing.get_origin(hint)
    if hint is Any:
        return value
    if _is_value_type(hint):
        return hint.from_config(key, value, metadata)
    if origin in (typing.Union, types.UnionType):
        return _parse_union(hint, value, key, metadata)
    if origin is Literal:
        allowed = typing.get_args(hint)
        if value not in allowed:
            raise ConfigError(key, f"{key} = {show(value)}: allowed {list(allowed)}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, f"{key} = {show(value)}: expected true or false")
        return value
    if hint in (int, float):
        parsed = number(key, value, integer=hint is int)
        check_bounds(key, value, (parsed,), *metadata.get("bounds", (None, None)),
                     *metadata.get("open", (False, False)))
        return parsed
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"{key} = {show(value)}: expected text")
        options = metadata.get("options")
        if options is not None and value not in options:
            raise ConfigError(key, f"{key} = {show(value)}: allowed {list(options)}")
        return value
    if origin in (list, tuple):
        return _parse_sequence(hint, value, key, metadata)
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(key, f"{key} = {show(value)}: expected a mapping")
        return {str(k): v for k, v in value.items()}
    if dataclasses.is_dataclass(hint):
        return parse_dataclass(hint, value, key)
    raise TypeError(f"no parser for the field type {hint!r} at {key}")


def _parse_union(hint, value, key: str, metadata):
    options = typing.get_args(hint)
    if value is None and type(None) in options:
        return None
    errors = []
    for option in options:
        if option is type(None):
            continue
        try:
            return parse_value(option, value, key, metadata)
        except ConfigError as error:
            errors.append(error.message)
    if len(errors) == 1:
        raise ConfigError(key, errors[0])
    names = " or ".join(getattr(option, "__name__", str(option)) for option in options)
    raise ConfigError(key, f"{key} = {show(value)}: expected {names}")


def _parse_sequence(hint, value, key: str, metadata):
    """A list or tuple; items that are numbers keep the field's bounds."""
    if not isinstance(value, (list, tuple)):
        raise ConfigError(key, f"{key} = {show(value)}: expected a list")
    args = typing.get_args(hint)
    items_metadata = {name: metadata[name] for name in ("bounds", "open") if name in metadata}
    if typing.get_origin(hint) is tuple and args and args[-1] is not Ellipsis:
        if len(value) != len(args):
            raise ConfigError(key, f"{key} = {show(value)}: expected {len(args)} items")
        return tuple(parse_value(a, v, f"{key}.{i}", items_metadata)
                     for i, (a, v) in enumerate(zip(args, value)))
    item = args[0] if args else Any
    items = [parse_value(item, v, f"{key}.{i}", items_metadata) for i, v in enumerate(value)]
    return tuple(items) if typing.get_origin(hint) is tuple else items


def _join(prefix: str, name) -> str:
    return f"{prefix}.{name}" if prefix else str(name)


def parse_dataclass(cls, data, prefix: str = "", known=None):
    """An instance of dataclass `cls` from a mapping; missing keys keep their defaults. `known`
    limits the keys a file may give (default: every field)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(prefix, f"{prefix or 'the top level'} = {show(data)}: expected a mapping of keys")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    allowed = sorted(fields if known is None else known)
    values = {}
    for name, value in data.items():
        key = _join(prefix, name)
        if name not in allowed:
            raise ConfigError(key, f"unknown key {key} (= {show(value)}); known keys of "
                              f"{prefix or 'the top level'}: {allowed}")
        values[name] = parse_value(hints[name], value, key, fields[name].metadata)
    required = [n for n, f in fields.items() if n not in values and f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING]
    if required:
        raise ConfigError(_join(prefix, required[0]), f"missing key {_join(prefix, required[0])}")
    try:
        return cls(**values)
    except FieldError as error:  # a __post_init__ rule that names its field
        key = _join(prefix, error.name)
        raise ConfigError(key, f"{key} = {show(error.value)}: {error.rule}") from None
    except (ValueError, TypeError) as error:  # other __post_init__ rules
        raise ConfigError(prefix, f"{prefix + ': ' if prefix else ''}{error}") from None


# ----------------------------------------------------------------------------- writing


def to_plain(value):
    """Dataclasses, value types and nested containers as YAML-safe dicts, lists and scalars."""
    if hasattr(value, "to_yaml"):
        return value.to_yaml()
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(v) for v in value]
    return value


def _flow(value) -> str:
    """One YAML value in flow style: 0.5, [1, 2], {day: 0.6, night: 0.4}, true, "text"."""
    if isinstance(value, str):
        return json.dumps(value)
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6, sort_keys=False).strip()
    return text.removesuffix("...").strip()


def _comment(text: str, indent: str) -> list[str]:
    import textwrap

    text = " ".join(text.split())
    return textwrap.wrap(text, width=100, initial_indent=indent + "# ", subsequent_indent=indent + "# ",
                         break_on_hyphens=False)


def documented_yaml(cls, data: dict, header: str = "") -> str:
    """YAML text of `data` (the plain form of a `cls` config) with every field's docstring as a
    comment above it; `header` becomes the leading comment lines."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    body = _documented_lines(cls, data, "")
    if lines and body and body[0]:
        lines.append("")
    return "\n".join(lines + body) + "\n"


def _documented(field: dataclasses.Field, indent: str) -> list[str]:
    """Comment lines of a field: its docstring, then its bounds ("allowed [lo, hi]", unless the
    docstring says them) or options on a line of their own."""
    doc = field_doc(field)
    lines = _comment(doc, indent)
    lo, hi = field.metadata.get("bounds", (None, None))
    allowed = bounds_text(lo, hi, *field.metadata.get("open", (False, False)))
    if (lo, hi) != (None, None) and allowed not in doc:
        lines.append(f"{indent}# allowed {allowed}")
    if field.metadata.get("options") is not None:
        lines.append(f"{indent}# allowed {list(field.metadata['options'])}")
    return lines


def _documented_lines(cls, data: dict, indent: str) -> list[str]:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    hints = typing.get_type_hints(cls)
    lines = []
    for name, value in data.items():
        hint = hints[name]
        if is_section(hint) and isinstance(value, dict):
            lines += ([""] if not indent else []) + _comment(field_doc(fields[name]), indent)
            lines += [f"{indent}{name}:"] + _documented_lines(hint, value, indent + "  ")
        else:
            lines += _documented(fields[name], indent) + [f"{indent}{name}: {_flow(value)}"]
    return lines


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
        hint = strip_optional(hint)
        last = depth == len(path) - 1
        if is_section(hint):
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


def dotted_overrides(cls, changes: dict, prefix: tuple[str, ...] = ()) -> list[tuple[list[str], object]]:
    """A nested mapping of changes as (key path, value) overrides of `cls`: a mapping below a
    section is walked key by key, any other value (a range, a choice map) replaces the field."""
    hint = strip_optional(cls)
    hints = typing.get_type_hints(hint) if is_section(hint) else {}
    overrides = []
    for name, value in changes.items():
        path = prefix + (str(name),)
        child = strip_optional(hints.get(name))
        if isinstance(value, dict) and is_section(child):
            overrides += dotted_overrides(child, value, path)
        else:
            overrides.append((list(path), value))
    return overrides


def strip_optional(hint):
    """`X` of an `X | None` annotation; any other annotation as it is."""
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


def load_yaml(path: Path, missing: str) -> object:
    """Parsed YAML of `path` (yaml.safe_load). UserError `missing` when there is no such file, or
    naming the file and the line of malformed YAML."""
    if not path.is_file():
        raise UserError(missing)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"{path}: cannot read: {error}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise UserError(f"{path}: malformed YAML{where}: {problem}") from None


def apply_overrides(data, cls, overrides, from_dict, shown: str):
    """The config `from_dict(data, origin)` builds from raw YAML `data` of dataclass `cls` after
    the `--set KEY=VALUE` texts `overrides`, in order. The file alone must be valid (its errors
    name `shown`, the file), then each override is checked as it is applied (errors name it)."""
    data = {} if data is None else data
    from_dict(data, shown)
    for text in overrides:
        keys, value = parse_override(text)
        apply_override(data, cls, keys, value, f"--set {text}")
        from_dict(data, f"--set {text}")
    return from_dict(data, shown)
