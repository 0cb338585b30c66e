"""Deterministic JSON: fixed key order, two-space indent, lists of numbers on one line, floats
as Python's shortest round-trip repr, a final newline. Reading names the file on any problem."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from synthglass.errors import DataError


def to_plain(value):
    """Numpy scalars and arrays as Python numbers and nested lists; tuples as lists."""
    if isinstance(value, np.ndarray):
        return to_plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(key): to_plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_plain(item) for item in value]
    return value


def ordered(mapping: dict, first: tuple[str, ...]) -> dict:
    """`mapping` with the keys of `first` (those present) in that order, then the others sorted."""
    keys = [key for key in first if key in mapping]
    keys += sorted(key for key in mapping if key not in first)
    return {key: mapping[key] for key in keys}


def _scalar(value) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"JSON cannot hold the non-finite number {value}")
    return json.dumps(value, ensure_ascii=False)


def _encode(value, indent: int) -> str:
    pad = "  " * (indent + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{json.dumps(str(key))}: {_encode(item, indent + 1)}" for key, item in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * indent + "}"
    if isinstance(value, list):
        if all(not isinstance(item, (list, dict)) for item in value):
            return "[" + ", ".join(_scalar(item) for item in value) + "]"
        items = [pad + _encode(item, indent + 1) for item in value]
        return "[\n" + ",\n".join(items) + "\n" + "  " * indent + "]"
    if value is None or isinstance(value, (bool, int, float, str)):
        return _scalar(value)
    raise TypeError(f"cannot write {type(value).__name__} as JSON")


def sorted_keys(value):
    """`value` with every dict, at every depth, sorted by key (for dicts without a set order)."""
    if isinstance(value, dict):
        return {key: sorted_keys(value[key]) for key in sorted(value)}
    if isinstance(value, list):
        return [sorted_keys(item) for item in value]
    return value


def dumps(value) -> str:
    """Deterministic text of `value` (dicts keep their order: build them with `ordered` or
    `sorted_keys`); lists of scalars stay on one line. Ends with a newline."""
    return _encode(to_plain(value), 0) + "\n"


def write_json(path: Path | str, value) -> None:
    Path(path).write_text(dumps(value), encoding="utf-8")


def read_json(path: Path | str):
    """Parsed JSON of a file; DataError naming the file when missing or not valid JSON."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: file is missing")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DataError(f"{path}: unreadable JSON ({error})") from None
