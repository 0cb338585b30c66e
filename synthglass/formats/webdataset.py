"""Export a native run as WebDataset tar shards, for streaming loaders; and read them back.

`<out>/shard-000000.tar, shard-000001.tar, ...` hold `samples_per_shard` samples each, in index
order. Sample `<run>/000012/` becomes the members `000012.<name>` for every file of its folder
(`000012.rgb.png`, `000012.meta.json`, ...), contiguous and sorted by name, so that WebDataset's
default grouping (the key is the member name up to the first dot of its base name; the rest is the
extension) gives one sample per key holding the same files. Files in sub-folders (`--save-scene`
writes `meshes/`, `textures/`) are kept with their relative path percent-encoded (`/` -> `%2F`,
`%` -> `%25`), since a `/` would split WebDataset's key; `read_webdataset` decodes it.

Shards are plain uncompressed tar (the images are compressed already) with fixed metadata (mtime,
owner, mode), so equal runs give equal bytes. Each shard is written under a hidden temporary name
and renamed. `<out>/synthglass_webdataset.json` records the source run and each shard's keys.
Re-exporting the same run into its earlier export rewrites the shards (a grown run is exported
whole) and removes shards beyond the new count; any other non-empty --out is refused.
"""

from __future__ import annotations

import os
import stat
import tarfile
from pathlib import Path
from typing import Iterable, Iterator
from urllib.parse import quote, unquote

from synthglass import atomic
from synthglass.errors import DataError, UserError
from synthglass.formats import jsonio, native
from synthglass.formats.export_gs3d import run_identity

RECORD_FILE = "synthglass_webdataset.json"
RECORD_FORMAT = "synthglass-webdataset-export/1"
SHARD_PATTERN = "shard-{:06d}.tar"
DEFAULT_SAMPLES_PER_SHARD = 1000

# Fixed member metadata: the bytes of a shard depend on the sample files only.
MEMBER_MTIME = 0
MEMBER_MODE = 0o644


def sample_files(folder: Path) -> dict[str, Path]:
    """Relative POSIX path -> file of every regular file under a sample folder, sorted by path.

    A symbolic link or other special file is a DataError: an export only copies what the run holds.
    """
    files = {}
    for path in sorted(folder.rglob("*")):
        mode = path.lstat().st_mode
        if stat.S_ISDIR(mode):
            continue
        if not stat.S_ISREG(mode):
            raise DataError(f"{path}: not a regular file (links are not exported)")
        files[path.relative_to(folder).as_posix()] = path
    return dict(sorted(files.items()))


def member_name(key: str, relative_path: str) -> str:
    """Tar member name of one file of sample `key`: `<key>.<percent-encoded relative path>`."""
    return f"{key}.{quote(relative_path, safe='')}"


def split_member_name(name: str) -> tuple[str, str]:
    """(key, relative path) of a member name; WebDataset's rule: the key ends at the first dot of
    the base name. DataError for names that do not fit it or decode to an unsafe path."""
    folder, _, base = name.rpartition("/")
    stem, dot, extension = base.partition(".")
    if not dot or not stem or not extension:
        raise DataError(f"tar member {name!r} is not <key>.<file name>")
    key = f"{folder}/{stem}" if folder else stem
    relative = unquote(extension)
    parts = relative.split("/")
    if relative.startswith("/") or any(part in ("", ".", "..") for part in parts):
        raise DataError(f"tar member {name!r} names an unsafe path {relative!r}")
    return key, relative


def _tar_info(name: str, size: int) -> tarfile.TarInfo:
    info = tarfile.TarInfo(name)
    info.size = size
    info.mtime = MEMBER_MTIME
    info.mode = MEMBER_MODE
    info.uid = info.gid = 0
    info.uname = info.gname = ""
    info.type = tarfile.REGTYPE
    return info


def write_shard(path: Path, samples: list[tuple[str, dict[str, Path]]]) -> None:
    """Write (key, files) samples into the tar `path`: via a temporary file, fsynced, renamed."""
    with atomic.replacing(path, fsync=True) as temporary, open(temporary, "wb") as handle:
        with tarfile.open(fileobj=handle, mode="w", format=tarfile.PAX_FORMAT) as tar:
            for key, files in samples:
                for relative, source in files.items():
                    with open(source, "rb") as data:
                        size = os.fstat(data.fileno()).st_size
                        tar.addfile(_tar_info(member_name(key, relative), size), data)


def _check_target(run_dir: Path, out_dir: Path, samples_per_shard: int) -> dict:
    """Refuse bad input before writing anything; returns the export record (without shards)."""
    if isinstance(samples_per_shard, bool) or not isinstance(samples_per_shard, int) or samples_per_shard < 1:
        raise UserError(f"--samples-per-shard must be a positive integer, got {samples_per_shard!r}")
    if not run_dir.is_dir():
        raise UserError(f"run folder {run_dir} does not exist")
    if not native.list_samples(run_dir):
        raise UserError(f"{run_dir} holds no sample folders (<index:06d>/): not a synthglass run")
    record = {"format": RECORD_FORMAT, "source": run_identity(run_dir)}
    if out_dir.exists() and not out_dir.is_dir():
        raise UserError(f"--out {out_dir} is an existing file")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        try:
            previous = jsonio.read_json(out_dir / RECORD_FILE)
        except DataError:
            previous = None
        if not isinstance(previous, dict) or any(previous.get(k) != v for k, v in record.items()):
            raise UserError(f"--out {out_dir} is not empty and is not a webdataset export of {run_dir}")
    return record


def export_webdataset(
    run_dir: Path | str,
    out_dir: Path | str,
    samples_per_shard: int = DEFAULT_SAMPLES_PER_SHARD,
    progress=None,
) -> list[Path]:
    """Write every complete sample of `run_dir` into tar shards in `out_dir`; returns the shards.

    progress, if given, wraps the iterable of shard numbers (e.g. tqdm).
    """
    run_dir, out_dir = Path(run_dir), Path(out_dir)
    record = _check_target(run_dir, out_dir, samples_per_shard)
    indices = native.list_samples(run_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    groups = [indices[start:start + samples_per_shard] for start in range(0, len(indices), samples_per_shard)]
    shards, listed = [], []
    for number in progress(range(len(groups))) if progress else range(len(groups)):
        samples = [(f"{index:06d}", sample_files(native.sample_folder(run_dir, index)))
                   for index in groups[number]]
        path = out_dir / SHARD_PATTERN.format(number)
        write_shard(path, samples)
        shards.append(path)
        listed.append({"name": path.name, "keys": [key for key, _ in samples]})
    for stale in sorted(out_dir.glob("shard-*.tar")):
        if stale not in shards:
            stale.unlink()
    record.update({"samples_per_shard": samples_per_shard, "samples": len(indices), "shards": listed})
    jsonio.write_json(out_dir / RECORD_FILE, record)
    return shards


def read_webdataset(shards: Iterable[Path | str]) -> Iterator[tuple[str, dict[str, bytes]]]:
    """(key, {relative path: bytes}) per sample of the shards, in order, read as a stream.

    Untrusted shards stay data: nothing is extracted to disk; a member that is not a regular file,
    has an unsafe or repeated name, or a key that comes back after another key's files (a sample
    not contiguous) is a DataError naming the shard.
    """
    for shard in shards:
        current, files, finished = None, {}, set()
        try:
            with tarfile.open(shard, mode="r|") as tar:
                for member in tar:
                    if not member.isreg():
                        raise DataError(f"{shard}: member {member.name!r} is not a regular file")
                    key, relative = split_member_name(member.name)
                    if key != current:
                        if current is not None:
                            yield current, files
                            finished.add(current)
                        if key in finished:
                            raise DataError(f"{shard}: the files of sample {key!r} are not contiguous")
                        current, files = key, {}
                    if relative in files:
                        raise DataError(f"{shard}: sample {key!r} holds {relative!r} twice")
                    files[relative] = tar.extractfile(member).read()
        except (tarfile.TarError, OSError) as error:
            raise DataError(f"{shard}: not a readable tar file ({error})") from None
        if current is not None:
            yield current, files
