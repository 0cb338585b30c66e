"""Renders and exports of a domain-gap study, cached in its cache folder and shared by cells.

- `cache/families/`: the family files rendered (knob-off families derived with
  `synthglass.family_config.with_knob_off`, the proxy family with its `changes` applied);
- `cache/synthetic/<family>-<hash>/pool/`: one render run per family; it grows when a larger
  set is asked for (sample i depends only on (seed, i), so a run of n samples is the first n of
  any longer run);
- `cache/synthetic/<family>-<hash>/first<n>/`: the first n samples of the pool, hard-linked (a
  run folder identical to `synthglass render --n n`), the training set of every cell that needs
  that many synthetic training images;
- `cache/proxy_target-<hash>/`: the proxy target's render, and its GS3D root `gs3d/` (unless
  `real.root` names where it goes), exported with `frames_per_sequence` consecutive frames per
  sequence (`export_gs3d.export_run`).
"""

from __future__ import annotations

import functools
import json
import os
import shutil
from pathlib import Path

from synthglass import atomic, family_config, resources
from synthglass.errors import UserError
from synthglass.formats import gs3d, native
from synthglass.formats.export_gs3d import export_run
from synthglass.formats.splits import index_split
from synthglass.identity import config_digest
from synthglass.job.run import RenderJob, run_job
from synthglass.study.study_config import PROXY_LABEL, AblationConfig, RenderSection

PROXY_RECORD = "synthglass_proxy.json"
PROXY_FORMAT = "synthglass-proxy-target/1"


class RenderFailed(UserError):
    """A render or export the study needs did not complete."""


def family_data(name_or_path: str, changes: dict | None = None, knob: str | None = None,
                members: list[str] | None = None) -> dict:
    """The resolved family (`family_config.config_identity`) of a family file or name, a mix restricted to
    `members` (`family_config.mix_members`), with `changes` applied as overrides
    (`family_config.family_with_changes`) and `knob` switched off."""
    path = resources.scene_file(name_or_path)
    family = family_config.load_family(path)
    if members is not None:
        family = family_config.mix_members(family, members, f"{path} with members")
    if changes:
        family = family_config.family_with_changes(family, changes,
                                                   f"{path} with the changes of proxy_target.changes")
    if knob is not None:
        family = family_config.with_knob_off(family, knob)
    return family_config.config_identity(family)


def render_run(family_file: Path, out: Path, n: int, seed: int, render: RenderSection) -> None:
    """Render samples 0..n-1 of a family into `out` (missing ones only). RenderFailed."""
    if out.is_dir() and set(range(n)) <= set(native.list_samples(out)):
        return
    job = RenderJob(scene_file=family_file, out=out, n=n, seed=seed, settings=render.settings(),
                    variant=render.variant, workers=render.workers, progress=False)
    if run_job(job) != 0:
        raise RenderFailed(f"rendering {n} samples of {family_file} into {out} left failures (see its "
                           "failures-*.jsonl); rerun the study to retry them")


@functools.lru_cache(maxsize=256)
def renders_for_training(size: int, val_fraction: float) -> int:
    """The smallest run length n whose native split (no test share, `val_fraction` validation)
    has `size` training samples and, when val_fraction > 0, at least one validation sample."""
    train = val = 0
    n = 0
    while train < size or (val_fraction > 0 and val == 0):
        split = index_split(n, 0.0, val_fraction)
        train += split == "train"
        val += split == "val"
        n += 1
        if n > 100 * size + 1000:
            raise UserError(f"val_fraction {val_fraction} leaves too few training samples for {size}")
    return n


class SyntheticSets:
    """Render pools and their first-n views, one pool per (family, knob)."""

    def __init__(self, config: AblationConfig, cache: Path):
        self.config, self.cache = config, cache
        self._families: dict[str | None, tuple[str, dict]] = {}

    def family(self, knob: str | None) -> tuple[str, dict]:
        """(folder stem, resolved family data) of the synthetic family with `knob` off."""
        if knob not in self._families:
            data = family_data(self.config.synthetic.family, knob=knob, members=self.config.synthetic.members)
            stem = str(data.get("family", "family")) + (f"-no-{knob}" if knob else "")
            self._families[knob] = (stem, data)
        return self._families[knob]

    def identity(self, knob: str | None) -> dict:
        """What decides the pixels and labels of the pool: the family, seed and render settings."""
        _, data = self.family(knob)
        synthetic = self.config.synthetic
        return {"family": data, "seed": synthetic.seed, "render": synthetic.render.identity()}

    def pool_folder(self, knob: str | None) -> Path:
        stem, _ = self.family(knob)
        return self.cache / "synthetic" / f"{stem}-{config_digest(self.identity(knob), 8)}"

    def view_folder(self, knob: str | None, n: int) -> Path:
        """The run folder of the first n samples of the pool (a path only: `render_views` makes it)."""
        return self.pool_folder(knob) / f"first{n}"

    def render_views(self, knob: str | None, sizes: list[int], log) -> list[Path]:
        """Make the first-n views of the pool with `knob` off for every n of `sizes`: render the
        pool's missing samples up to the largest n whose view is missing (one render job, so its
        workers start once), then hard-link each missing view. Views made earlier are kept as they
        are. Returns the view folders. RenderFailed."""
        views = {n: self.view_folder(knob, n) for n in sorted(set(sizes))}
        missing = [n for n, view in views.items() if not (view / ".complete").is_file()]
        pool = self.pool_folder(knob) / "pool"
        if missing:
            stem, data = self.family(knob)
            family_file = family_config.write_derived_family(self.cache / "families", stem, data)
            n = max(missing)
            rendered = len(native.list_samples(pool)) if pool.is_dir() else 0
            if rendered < n:
                log(f"  rendering synthetic pool {pool} ({stem}): samples up to {n}, {rendered} there")
            render_run(family_file, pool, n, self.config.synthetic.seed, self.config.synthetic.render)
            absent = sorted(set(range(n)) - set(native.list_samples(pool)))
            if absent:
                raise RenderFailed(f"{pool}: samples {absent[:5]} of the first {n} are missing")
            for size in missing:
                link_view(pool, views[size], size)
        return list(views.values())


def _link_or_copy(source: str, target: str) -> None:
    try:
        os.link(source, target)
    except OSError:  # a file system without hard links
        shutil.copy2(source, target)


def link_view(pool: Path, view: Path, n: int) -> None:
    """`view`: config.yaml and sample folders 0..n-1 of `pool`, hard-linked, then `.complete`."""
    temporary = atomic.temporary_sibling(view)
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir(parents=True)
    _link_or_copy(str(pool / "config.yaml"), str(temporary / "config.yaml"))
    for index in range(n):
        name = native.sample_folder(pool, index).name
        shutil.copytree(pool / name, temporary / name, copy_function=_link_or_copy)
    (temporary / ".complete").write_text(f"first {n} samples of {pool}\n", encoding="utf-8")
    shutil.rmtree(view, ignore_errors=True)
    os.replace(temporary, view)


def render_seconds(runs: list[Path]) -> tuple[int, float]:
    """(samples, seconds) rendered into the run folders `runs` so far: the samples their manifests
    list and the sum of those samples' stage timings. The sum is worker time: with two workers,
    wall time is about half of it when nothing else runs beside them."""
    samples, seconds = 0, 0.0
    for run in runs:
        if run.is_dir():
            for record in native.read_manifests(run).finished.values():
                samples += 1
                seconds += sum(float(value) for value in (record.get("timings") or {}).values())
    return samples, seconds


# ----------------------------------------------------------------------------- the target domain


def proxy_identity(config: AblationConfig) -> dict:
    proxy = config.proxy_target
    return {"family": family_data(proxy.family, proxy.changes, members=proxy.members), "n": proxy.n, "seed": proxy.seed,
            "test_fraction": proxy.test_fraction, "frames_per_sequence": proxy.frames_per_sequence,
            "render": proxy.render.identity()}


def proxy_render_folder(identity: dict, cache: Path) -> Path:
    """The render run of the proxy target whose identity is `identity`."""
    return cache / f"proxy_target-{config_digest(identity, 8)}" / "render"


def target_folder(config: AblationConfig, cache: Path, origin: str) -> Path:
    """The GS3D root every cell is evaluated on: `real.root`, else the proxy target's folder in the
    cache. A path only: `prepare_target` builds or checks it.

    UserError when there is neither."""
    if config.real.root is not None:
        return Path(config.real.root)
    if config.proxy_target is not None:
        return cache / f"proxy_target-{config_digest(proxy_identity(config), 8)}" / "gs3d"
    raise UserError(f"{origin}: real.root is null and there is no proxy_target section to build one")


def prepare_target(config: AblationConfig, cache: Path, origin: str, log) -> Path:
    """The target's folder (`target_folder`), ready to train and test on: a missing proxy target is
    rendered and exported (`build_proxy_target`), a real dataset is only checked.

    UserError naming `real.root` and the config file when the folder holds something else (another
    proxy target, other files) or, for real data, is not there; RenderFailed."""
    root = target_folder(config, cache, origin)
    record = root / PROXY_RECORD
    if config.is_proxy and config.proxy_target is not None:
        identity = proxy_identity(config)
        if record.is_file():
            saved = json.loads(record.read_text(encoding="utf-8"))
            if saved.get("identity_sha") != config_digest(identity, 8):
                raise UserError(f"{origin}: real.root = {str(root)!r} holds a proxy target built from "
                                "another proxy_target section: delete it or point real.root elsewhere")
            return root
        if root.exists() and any(root.iterdir()):
            raise UserError(f"{origin}: real.root = {str(root)!r} is not empty and is no proxy target of "
                            "this config: point real.root elsewhere")
        log(f"  rendering the proxy target: {config.proxy_target.n} frames, exported to {root}")
        build_proxy_target(config, cache, root, identity)
        return root
    if not (root / "train").is_dir() or not (root / "test").is_dir():
        what = ("the proxy target domain" if config.is_proxy
                else "the real dataset (GS3D layout, docs/CONVENTIONS.md)")
        state = "does not exist" if not root.exists() else "has no train/ and test/ folders"
        raise UserError(f"{origin}: real.root = {str(root)!r} {state}: put {what} there, or edit real.root "
                        "in this file")
    return root


def build_proxy_target(config: AblationConfig, cache: Path, root: Path, identity: dict) -> None:
    """Render the proxy family, export it to GS3D with consecutive frames grouped into sequences
    (as the real dataset's recordings are), write the record."""
    proxy = config.proxy_target
    family_file = family_config.write_derived_family(cache / "families", "proxy_target", identity["family"])
    render = proxy_render_folder(identity, cache)
    render_run(family_file, render, proxy.n, proxy.seed, proxy.render)
    assembling = atomic.temporary_sibling(root)
    shutil.rmtree(assembling, ignore_errors=True)
    summary = export_run(render, assembling, test_fraction=proxy.test_fraction,
                         frames_per_sequence=proxy.frames_per_sequence)
    frames = {split: [name for name, _ in gs3d.list_frames(assembling, split)] for split in gs3d.SPLITS}
    record = {"format": PROXY_FORMAT, "label": PROXY_LABEL, "identity_sha": config_digest(identity, 8),
              "identity": identity, "render": str(render), "frames": frames,
              "exported": {split: len(indices) for split, indices in summary.written.items()}}
    text = json.dumps(record, indent=1, sort_keys=True) + "\n"
    (assembling / PROXY_RECORD).write_text(text, encoding="utf-8")
    root.parent.mkdir(parents=True, exist_ok=True)
    if root.exists():
        root.rmdir()  # empty (checked by the caller)
    os.replace(assembling, root)
