"""What identifies a config: its hash, its differences from another, and the part that decides results.

- `config_digest`: hex SHA-256 of a plain config (canonical JSON, sorted keys). A render run's
  `meta.json` records it in full with json's default separators; a study names its cells and
  cache folders by the first 8 digits with compact separators. Both kinds of hash exist on disk,
  so both spellings stay.
- `differences`: the dotted keys at which two plain configs differ, with both values.
- `result_identity`: a plain config without the fields that do not change results. A field says
  so once, on itself (`typed_config.setting(run_only=True)`, `added_later=True`); every other
  field, a new one included, is part of the identity.
- `resumable_keys` / `may_change_on_resume`: the fields a resumed run may change (run-only ones
  and those marked `resumable`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import typing

from synthglass.typed_config import is_section, strip_optional, to_plain

__all__ = ["config_digest", "differences", "may_change_on_resume", "result_identity", "resumable_keys"]


def config_digest(plain, length: int = 64, compact: bool = True) -> str:
    """The first `length` hex digits of SHA-256 of `plain` as canonical JSON (sorted keys; compact
    separators, or json's default `", "` and `": "` with `compact=False`)."""
    separators = (",", ":") if compact else None
    text = json.dumps(plain, sort_keys=True, separators=separators, default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:length]


def differences(old, new, prefix: str = "") -> list[tuple[str, object, object]]:
    """(dotted key, old value, new value) wherever two plain configs differ, sorted by key.
    Mappings are compared key by key, lists of mappings of the same length item by item (keys
    `sources.0.root`); anything else, a missing key included (None), as a whole."""
    if isinstance(old, dict) and isinstance(new, dict):
        keys = sorted(set(old) | set(new), key=str)
        return [d for k in keys for d in differences(old.get(k), new.get(k), f"{prefix}{k}.")]
    if (isinstance(old, list) and isinstance(new, list) and len(old) == len(new)
            and all(isinstance(item, dict) for item in old + new)):
        return [d for i, (a, b) in enumerate(zip(old, new)) for d in differences(a, b, f"{prefix}{i}.")]
    return [] if old == new else [(prefix[:-1], old, new)]


# ----------------------------------------------------------------------------- field marks


def _list_item(hint):
    """The item type of a `list[X]` annotation, else None."""
    if typing.get_origin(hint) is list and typing.get_args(hint):
        return typing.get_args(hint)[0]
    return None


def _default_plain(field: dataclasses.Field):
    if field.default_factory is not dataclasses.MISSING:
        return to_plain(field.default_factory())
    return to_plain(field.default)


def result_identity(cls, plain: dict) -> dict:
    """A copy of `plain` (the plain form of a `cls` config) without its run-only fields and
    without its `added_later` fields that hold their defaults."""
    hints = typing.get_type_hints(cls)
    kept = {}
    for f in dataclasses.fields(cls):
        if f.name not in plain or f.metadata.get("run_only"):
            continue
        value = plain[f.name]
        if f.metadata.get("added_later") and value == _default_plain(f):
            continue
        hint = strip_optional(hints[f.name])
        item = _list_item(hint)
        if is_section(hint) and isinstance(value, dict):
            value = result_identity(hint, value)
        elif item is not None and is_section(item) and isinstance(value, list):
            value = [result_identity(item, v) if isinstance(v, dict) else v for v in value]
        kept[f.name] = value
    return kept


def _field_at(cls, key: str) -> dataclasses.Field | None:
    """The field a dotted key (`data.sources.0.validate`) of a `cls` config lands in, or None
    when the key is no field (a list's length, a key of a free-form mapping)."""
    hint, field = cls, None
    for part in key.split("."):
        hint = strip_optional(hint)
        item = _list_item(hint)
        if is_section(hint):
            fields = {f.name: f for f in dataclasses.fields(hint)}
            if part not in fields:
                return None
            field, hint = fields[part], typing.get_type_hints(hint)[part]
        elif item is not None and part.isdigit():
            hint = item
        else:
            return field if field is not None and typing.get_origin(hint) is dict else None
    return field


def may_change_on_resume(cls, key: str) -> bool:
    """Whether the field at dotted `key` may differ when a run of a `cls` config resumes."""
    field = _field_at(cls, key)
    return field is not None and bool(field.metadata.get("resumable"))


def resumable_keys(cls, prefix: str = "") -> list[str]:
    """Dotted keys of the fields that may change on resume (`*` for a position in a list)."""
    keys = []
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        hint = strip_optional(hints[f.name])
        item = _list_item(hint)
        if f.metadata.get("resumable"):
            keys.append(key)
        elif is_section(hint):
            keys += resumable_keys(hint, key + ".")
        elif item is not None and is_section(item):
            keys += resumable_keys(item, key + ".*.")
    return keys
