"""The files that ship inside the package: scene families and example configs.

`synthglass/families/*.yaml` are the scene families (`--scene NAME`), `synthglass/configs/*.yaml`
the training and study configs (`--config NAME`). They are package data, so an installed
synthglass finds them wherever it runs; a name is a file's stem (`office`, `smoke`).

A `--scene`/`--config` path that exists is used as given (relative to the working directory), so
a user's own files work as before. A config's references to other configs (`base_train:`) are
looked up beside that config first, then as such a path, so a packaged study config finds its
packaged training config whatever the working directory holds.
"""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

import yaml

from synthglass.errors import UserError

FAMILIES = "families"
CONFIGS = "configs"
_WHAT = {FAMILIES: "scene family", CONFIGS: "config"}


def folder(kind: str) -> Path:
    """The packaged folder of `kind` (FAMILIES or CONFIGS)."""
    root = resources.files("synthglass") / kind
    # Families and configs are read by path (a mix's members lie beside it), which a package on
    # disk, as pip installs it, gives; a zipped one does not.
    if not isinstance(root, Path):
        raise UserError(f"synthglass is installed as {root}, not as files on disk: reinstall it with pip")
    return root


def names(kind: str) -> list[str]:
    """Stems of the packaged YAML files of `kind`, sorted."""
    return sorted(path.stem for path in folder(kind).glob("*.yaml"))


def find(kind: str, name_or_path: str | Path, beside: Path | None = None) -> Path:
    """The file a `--scene`/`--config` value or a config's reference names; UserError otherwise.

    In order: a relative path in the folder `beside` (a config's own folder); a path that exists;
    a packaged file by name, with or without `.yaml`.
    """
    text = str(name_or_path)
    path = Path(text)
    if beside is not None and not path.is_absolute() and (beside / path).is_file():
        return beside / path
    if path.is_file():
        return path
    if path.parent == Path(".") and path.suffix in ("", ".yaml"):
        packaged = folder(kind) / f"{path.stem}.yaml"
        if packaged.is_file():
            return packaged
    if path.exists():
        raise UserError(f"{_WHAT[kind]} {text} is not a file")
    if path.parent != Path(".") or path.suffix in (".yaml", ".yml"):
        raise UserError(f"{_WHAT[kind]} file {text} does not exist")
    raise UserError(f"no {_WHAT[kind]} {text!r}: give a YAML file or one of {names(kind)}")


def scene_file(name_or_path: str | Path | None) -> Path:
    """A `--scene` value: a family file, or a packaged family by name (default: the mix)."""
    return find(FAMILIES, name_or_path or "mix")


def config_file(name_or_path: str | Path, beside: Path | None = None) -> Path:
    """A `--config` value or a config's reference (`base_train:`, looked up `beside` it first)."""
    return find(CONFIGS, name_or_path, beside)


def describe(kind: str) -> list[tuple[str, str]]:
    """(name, first line of its `description`) of every packaged file of `kind`."""
    rows = []
    for name in names(kind):
        data = yaml.safe_load((folder(kind) / f"{name}.yaml").read_text(encoding="utf-8")) or {}
        text = " ".join(str(data.get("description", "")).split())
        rows.append((name, text))
    return rows


def copy_to(kind: str, destination: Path) -> list[Path]:
    """Copy every packaged file of `kind` into `destination` (so relative references still hold);
    refuses to overwrite, before copying anything."""
    sources = sorted(folder(kind).glob("*.yaml"))
    targets = [destination / source.name for source in sources]
    existing = [str(target) for target in targets if target.exists()]
    if existing:
        raise UserError(f"--copy {destination}: would overwrite {existing[0]}"
                        + (f" and {len(existing) - 1} more" if len(existing) > 1 else ""))
    if destination.exists() and not destination.is_dir():
        raise UserError(f"--copy {destination} is an existing file, not a folder")
    destination.mkdir(parents=True, exist_ok=True)
    for source, target in zip(sources, targets):
        shutil.copyfile(source, target)
    return targets
