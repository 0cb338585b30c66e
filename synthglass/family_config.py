"""Scene-family files (`synthglass/families/*.yaml`): parsing, mixes, overrides, writing, docs.

A family file names itself (`family`) and its builder (`builder`, a `Family` that a module of
`synthglass.scene` declares, found by `synthglass.scene.builders.FAMILIES`) and fills sections
(`synthglass.family_schema`): the common sections every builder reads and the builder's layout
sections (its config class's `sections`, e.g. `room` or `corridor`); a section the builder does
not read is an error. A `builder: mix` family instead lists `mix: [{file, weight}]` entries, paths
relative to the mix file; a resolved mix (`config_to_dict`) holds each member inline under
`config`. Existing files stay valid because every field has a default.

This module sits above the families (it imports their registry); the schema's names are handed on
from here, so a caller that loads families and names their types needs one import.

Loading uses `yaml.safe_load`; `load_family(path, overrides)` applies `--set key=value` overrides
after the file (`family_with_changes` a nested mapping of them). Every problem is a `UserError`
whose one-line message names the file (or the override), the key path (e.g.
`camera.height_handheld_m`), the value and what is allowed. `config_to_dict` of a
`with_knob_off` result is the derived family file to render.
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

from synthglass import atomic, typed_config
from synthglass.errors import UserError
from synthglass.family_schema import (
    COMMON_SECTIONS,
    KNOBS,
    REAL_FOV_X_DEG,
    CameraConfig,
    Choice,
    Family,
    FamilyConfig,
    IntRange,
    MixMember,
    Range,
    SensorConfig,
    fixed_camera,
    probability,
    weighted_index,
    with_knob_off,
)
from synthglass.identity import config_digest, result_identity
from synthglass.scene.builders import FAMILIES
from synthglass.typed_config import (
    ConfigError,
    apply_override,
    apply_overrides,
    check_bounds,
    dotted_overrides,
    load_yaml,
    number,
    parse_dataclass,
    parse_value,
    show,
    to_plain,
)

__all__ = [
    "builder_sections", "config_from_dict", "config_identity", "config_to_dict", "documented_yaml", "families",
    "family_with_changes", "field_docs", "load_family", "member_name", "mix_members", "write_derived_family",
    # Handed on from family_schema for the callers that load families and name their types.
    "COMMON_SECTIONS", "KNOBS", "REAL_FOV_X_DEG", "CameraConfig", "Choice", "Family", "FamilyConfig", "IntRange",
    "MixMember", "Range", "SensorConfig", "fixed_camera", "probability", "weighted_index", "with_knob_off",
]


def families() -> dict[str, Family]:
    """The registered families by builder name, in the order error messages list them."""
    return FAMILIES


@functools.cache
def _any_family() -> type:
    """One dataclass with the fields of every family's config class: the keys a family file or a
    `--set` may name whatever its builder (a section the builder does not read is refused when
    the result is parsed, with the same message as in a file)."""
    subclasses = tuple(dict.fromkeys(f.config for f in families().values() if f.config is not FamilyConfig))
    return dataclass(frozen=True)(type("AnyFamilyConfig", subclasses, {})) if subclasses else FamilyConfig


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
# Keys of the top level that are not sections.
_HEADER_KEYS = ("family", "builder", "description")


# ----------------------------------------------------------------------------- families


def config_from_dict(data, source: str = "<dict>", _stack: tuple[Path, ...] = ()) -> FamilyConfig:
    """A FamilyConfig from a parsed YAML mapping (e.g. a run's resolved config.yaml).

    `source` names the file in error messages and anchors the relative paths of a mix.
    Raises UserError.
    """
    return _checked(data, source, Path(source).parent, _stack)


def _checked(data, shown: str, folder: Path, stack: tuple[Path, ...]) -> FamilyConfig:
    """`_family_from_dict` with its ConfigError as a UserError naming `shown`."""
    try:
        return _family_from_dict(data, shown, folder, stack)
    except ConfigError as error:
        raise UserError(f"{shown}: {error.message}") from None


def _family_from_dict(data, source: str, folder: Path, stack: tuple[Path, ...]) -> FamilyConfig:
    """`folder` anchors the relative paths of a mix's members."""
    if not isinstance(data, dict):
        raise ConfigError("", f"expected a mapping at the top level, got {show(data)}")
    if "family" not in data:
        raise ConfigError("family", "missing key family (the family's name)")
    family = data["family"]
    if not isinstance(family, str) or not _NAME.match(family):
        raise ConfigError("family", f"family = {show(family)}: expected a name of letters, digits, _ . -")
    builder = data.get("builder", "room")
    if builder not in families() and builder != "mix":
        raise ConfigError("builder", f"builder = {show(builder)}: allowed {list(families()) + ['mix']}")
    if builder == "mix":
        extra = sorted(set(data) - set(_HEADER_KEYS) - {"mix"})
        if extra:
            raise ConfigError(extra[0], f"unknown key {extra[0]} in a mix family (allowed: family, "
                                         "builder, description, mix)")
        description = parse_value(str, data.get("description", ""), "description")
        members = _parse_mix(data.get("mix"), source, folder, stack)
        return FamilyConfig(family=family, builder="mix", description=description, mix=members)
    if "mix" in data:
        raise ConfigError(
            "mix", f"mix = {show(data['mix'])}: only a family with builder: mix has mix entries")
    sections = {key: value for key, value in data.items() if key not in ("family", "builder")}
    used = builder_sections(builder)
    for key in sections:
        if key in _section_names() and key not in used:
            raise ConfigError(key, f"section {key} is not read by builder {builder} (its sections: "
                                    f"{sorted(used)})")
    # Every family's keys count as known, so that an unknown key is named against all of them.
    known = [f.name for f in dataclasses.fields(_any_family())]
    config = parse_dataclass(families()[builder].config, sections, known=known)
    config = dataclasses.replace(config, family=family, builder=builder)
    _check_consistency(config)
    return config


def _parse_mix(entries, source: str, folder: Path, stack: tuple[Path, ...]) -> tuple[MixMember, ...]:
    if not isinstance(entries, list) or not entries:
        raise ConfigError("mix", f"mix = {show(entries)}: expected a list of {{file, weight}} entries")
    members = []
    for index, entry in enumerate(entries):
        key = f"mix[{index}]"
        if not isinstance(entry, dict):
            raise ConfigError(key, f"{key} = {show(entry)}: expected {{file, weight}}")
        unknown = sorted(set(entry) - {"file", "weight", "config"})
        if unknown:
            raise ConfigError(f"{key}.{unknown[0]}", f"unknown key {key}.{unknown[0]} (= "
                               f"{show(entry[unknown[0]])}); known keys: ['config', 'file', 'weight']")
        file = entry.get("file")
        if not isinstance(file, str) or not file:
            raise ConfigError(f"{key}.file", f"{key}.file = {show(file)}: expected a path to a family file")
        weight = number(f"{key}.weight", entry.get("weight", 1.0), integer=False)
        check_bounds(f"{key}.weight", weight, (weight,), 0.0, None)
        if "config" in entry:  # a resolved mix (a run's config.yaml) holds its members inline
            member = config_from_dict(entry["config"], f"{source} ({key}.config)", stack)
        else:
            member_path = folder / file
            if not member_path.is_file():
                raise ConfigError(f"{key}.file", f"{key}.file = {show(file)}: no such scene family file "
                                                  f"({member_path})")
            member = _load(member_path, stack)
        if member.builder == "mix":
            raise ConfigError(f"{key}.file", f"{key}.file = {show(file)}: a mix cannot contain a mix")
        members.append(MixMember(file=file, weight=weight, config=member))
    if sum(member.weight for member in members) <= 0:
        raise ConfigError("mix", "mix: at least one weight must be positive")
    return tuple(members)


def _check_consistency(config: FamilyConfig) -> None:
    """Checks that involve several fields (each message still names one key)."""
    camera = config.camera
    top = max(camera.height_handheld_m.hi, camera.height_robot_m.hi)
    for key, ceiling, allowance in config.lowest_ceilings():
        if ceiling.lo - allowance < top + 0.3:
            extra = f" plus {allowance} m of slab" if allowance else ""
            raise ConfigError(
                key, f"{key} = {show(ceiling.to_yaml())}: must exceed the highest camera height "
                f"({top} m) by 0.3 m{extra}"
            )


def _load(path: Path, stack: tuple[Path, ...], overrides=()) -> FamilyConfig:
    resolved = path.resolve()
    if path.is_file() and resolved in stack:
        raise UserError(f"{path}: mix includes itself")
    data = load_yaml(path, f"{path}: no such scene family file")
    stack = stack + (resolved,)
    return apply_overrides(data, _any_family(), overrides,
                           lambda data, shown: _checked(data, shown, path.parent, stack), str(path))


def load_family(path, overrides=()) -> FamilyConfig:
    """Load and validate a scene family file, then apply `--set KEY=VALUE` overrides (dotted keys,
    YAML values) in order. Raises UserError naming file (or override), key and value."""
    return _load(Path(path), (), overrides)


def family_with_changes(config: FamilyConfig, changes: dict, origin: str) -> FamilyConfig:
    """`config` with a nested mapping of changes (e.g. `{lighting: {mode: night}}`) applied as
    overrides: a mapping below a section changes that section's keys, any other value (a range, a
    choice map) replaces the field. Raises UserError naming `origin` and the key. A mix takes
    `family` and `description` itself, and each section's changes go to every member whose builder
    reads that section."""
    if config.builder == "mix":
        return _mix_with_changes(config, changes, origin)
    data = config_to_dict(config)
    for path, value in dotted_overrides(_any_family(), changes):
        apply_override(data, _any_family(), path, value, origin)
    return config_from_dict(data, origin)


def member_name(member: MixMember) -> str:
    """How a mix member is named in `mix_members`: its file's stem (`corridor` for corridor.yaml)."""
    return Path(member.file).stem


def mix_members(config: FamilyConfig, names, origin: str) -> FamilyConfig:
    """The mix `config` restricted to the members `names` (`member_name`), their weights kept (so
    each is drawn with weight / sum of the kept weights). Raises UserError naming `origin` when
    `config` is no mix or a name is none of its members."""
    names = list(names)
    if config.builder != "mix":
        raise UserError(f"{origin}: members = {names}: family {config.family} is no mix (builder: "
                        f"{config.builder}); name a mix family, e.g. mix")
    known = [member_name(m) for m in config.mix]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise UserError(f"{origin}: members = {names}: {unknown[0] if unknown else 'empty'}"
                        f"{' is no member of ' + config.family if unknown else ''}; its members: {known}")
    kept = tuple(m for m in config.mix if member_name(m) in names)
    return config_from_dict(config_to_dict(dataclasses.replace(config, mix=kept)), origin)


def _mix_with_changes(config: FamilyConfig, changes: dict, origin: str) -> FamilyConfig:
    own = {key: value for key, value in changes.items() if key in ("family", "description")}
    sections = {key: value for key, value in changes.items() if key not in own}
    for name in sections:
        if not any(name in builder_sections(member.config.builder) for member in config.mix):
            raise UserError(f"{origin}: no member of the mix {config.family} reads {name!r} "
                            f"(its members: {', '.join(m.file for m in config.mix)})")
    members = []
    for member in config.mix:
        read = {name: value for name, value in sections.items()
                if name in builder_sections(member.config.builder)}
        if read:
            member = dataclasses.replace(
                member, config=family_with_changes(member.config, read, f"{origin}, mix member {member.file}"))
        members.append(member)
    # Read back through the parser, so the changed mix is checked like a file (its name included).
    return config_from_dict(config_to_dict(dataclasses.replace(config, mix=tuple(members), **own)), origin)


# ----------------------------------------------------------------------------- writing


def config_to_dict(config: FamilyConfig) -> dict:
    """The resolved configuration as plain YAML/JSON data; `config_from_dict` reads it back equal."""
    if config.builder == "mix":
        return {
            "family": config.family,
            "builder": "mix",
            "description": config.description,
            "mix": [
                {"file": m.file, "weight": m.weight, "config": config_to_dict(m.config)} for m in config.mix
            ],
        }
    data = to_plain(config)
    del data["mix"]
    for name in _section_names():  # a builder's file holds only the sections it reads
        if name in data and name not in builder_sections(config.builder):
            del data[name]
    return data


def config_identity(config: FamilyConfig) -> dict:
    """`config_to_dict` without the fields marked `added_later` that hold their defaults
    (`identity.result_identity`, in every member of a mix): what a render run's hash and a study's
    derived family are made of, so that runs and pools made before such a field existed keep their
    identity. `config_from_dict` reads it back equal, the left-out fields at their defaults."""
    data = config_to_dict(config)
    if config.builder == "mix":
        for entry, member in zip(data["mix"], config.mix):
            entry["config"] = config_identity(member.config)
        return data
    return result_identity(type(config), data)


def write_derived_family(folder: Path, stem: str, data: dict) -> Path:
    """`folder/<stem>-<hash>.yaml` holding the resolved family `data` (`config_to_dict`), written
    once: the hash names its content, so every process deriving the same family reads one file."""
    path = folder / f"{stem}-{config_digest(data, 8)}.yaml"
    if not path.is_file():
        folder.mkdir(parents=True, exist_ok=True)
        atomic.write_text(path, yaml.safe_dump(data, sort_keys=False))
    return path


def documented_yaml(config: FamilyConfig, header: str = "") -> str:
    """The resolved family as a YAML file with every field's docstring as a comment above it
    (`header` becomes the leading comment lines). A mix is written plainly (members inline)."""
    data = config_to_dict(config)
    if config.builder == "mix":
        lines = [f"# {line}".rstrip() for line in header.splitlines()]
        return "\n".join(lines + [yaml.safe_dump(data, sort_keys=False)])
    return typed_config.documented_yaml(type(config), data, header)


def field_docs(builder: str | None = None) -> dict[str, str]:
    """{key path: docstring} of every field, for documentation and `--help` texts; with `builder`,
    of the header and the sections that builder reads only."""
    def skip(name: str) -> bool:
        return name == "mix" or (builder is not None and name in _section_names()
                                 and name not in builder_sections(builder))

    family = families().get(builder)
    return typed_config.field_docs(family.config if family else _any_family(), skip=skip)


# ----------------------------------------------------------------------------- sections and knobs

def _section_names() -> tuple[str, ...]:
    """Every section of every family's config (a field holding a section dataclass)."""
    return COMMON_SECTIONS + tuple(dict.fromkeys(
        name for family in families().values() for name in family.config.sections))


def builder_sections(builder: str) -> tuple[str, ...]:
    """The sections a builder reads (a family file of that builder may give only these)."""
    family = families().get(builder)
    return COMMON_SECTIONS + (family.config.sections if family else ())

