"""Choosing the Mitsuba variant, and a libLLVM that works with it.

Mitsuba's `llvm_ad_rgb` JIT-compiles its kernels with the system's libLLVM; an LLVM older than 19
loads fine and then aborts the whole process at the first real kernel ("LLVM ERROR: Cannot
select ..."). So every candidate library is tried first in a child process that renders a tiny
scene; only a library that survives that is handed to Dr.Jit (through `DRJIT_LIBLLVM_PATH`, which
must be set before the LLVM backend starts). `cuda_ad_rgb` is probed the same way.

Probe results are cached in this process and on disk (`~/.cache/synthglass/variant-probes.json`,
or under `$XDG_CACHE_HOME`), keyed by the library's real path, size and modification time and by
the Mitsuba and Dr.Jit versions, so that a CLI start or a new worker process does not pay for the
probe again. A probe that timed out is not cached. Nothing here runs at import time.
"""

from __future__ import annotations

import ctypes.util
import glob
import json
import os
import re
import signal
import subprocess
import sys
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Sequence

from synthglass import atomic
from synthglass.errors import UserError

VARIANTS = ("auto", "cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
MIN_LLVM_MAJOR = 19
PROBE_TIMEOUT_S = 120.0
LLVM_PATH_VARIABLE = "DRJIT_LIBLLVM_PATH"

# Glob patterns of libLLVM, most specific first; the user's DRJIT_LIBLLVM_PATH comes before all.
LLVM_PATTERNS = (
    "/usr/lib/llvm-*/lib/libLLVM*.so*",
    "/usr/lib/*-linux-gnu/libLLVM*.so*",
    "/usr/lib64/libLLVM*.so*",
    "/usr/local/lib/libLLVM*.so*",
    "/opt/homebrew/opt/llvm*/lib/libLLVM*.dylib",
    "/usr/local/opt/llvm*/lib/libLLVM*.dylib",
    "/opt/local/libexec/llvm-*/lib/libLLVM*.dylib",
)

_CUDA_DRIVER_PATTERNS = (
    "/usr/lib/*-linux-gnu/libcuda.so*", "/usr/lib64/libcuda.so*", "/usr/lib/wsl/lib/libcuda.so*",
)

# Renders a 4x4 image with the integrator and BSDFs the project uses: enough code for an LLVM that
# is too old to fail instruction selection (and abort), small enough to compile in about a second.
_PROBE_SCRIPT = """
import sys
import mitsuba as mi
mi.set_variant(sys.argv[1])
scene = mi.load_dict({
    "type": "scene",
    "integrator": {"type": "volpath", "max_depth": 4},
    "sensor": {"type": "perspective", "fov": 40,
               "film": {"type": "hdrfilm", "width": 4, "height": 4, "rfilter": {"type": "box"}}},
    "glass": {"type": "rectangle", "bsdf": {"type": "thindielectric"}},
    "ball": {"type": "sphere", "center": [0, 0, 4], "bsdf": {"type": "diffuse"}},
    "sky": {"type": "constant"},
})
import numpy as np
value = float(np.asarray(mi.render(scene, spp=2)).mean())
if not value == value:
    raise SystemExit("probe render returned NaN")
print("probe ok", value)
"""


@dataclass(frozen=True)
class ProbeResult:
    """Outcome of one probe: `ok`, and when not ok a one-line `reason`."""

    ok: bool
    reason: str = ""


@dataclass(frozen=True)
class LlvmCandidate:
    """A libLLVM file and its major version as read from its name (None when the name has none)."""

    path: str
    major: int | None
    from_environment: bool = False


# Sentinel of select_variant's cache_dir: use default_cache_dir().
DEFAULT_CACHE = object()

_memory_cache: dict[str, ProbeResult] = {}
# Set once the LLVM backend of this process has started: it cannot switch libraries afterwards.
_llvm_in_use: str | None = None


def default_cache_dir() -> Path:
    """Where probe results are kept: $XDG_CACHE_HOME/synthglass, else ~/.cache/synthglass."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "synthglass"


def llvm_major_version(path: str) -> int | None:
    """Major version of a libLLVM from its file name or folder (libLLVM-19.so, libLLVM.so.19.1,
    /usr/lib/llvm-19/lib/libLLVM.so, .../Cellar/llvm/19.1.0/lib/libLLVM.dylib); None if unknown."""
    for text in (os.path.realpath(path), path):
        name = os.path.basename(text)
        match = re.match(r"libLLVM-(\d+)", name) or re.match(r"libLLVM\.so\.(\d+)", name)
        if match:
            return int(match.group(1))
        match = re.search(r"llvm[-@/](\d+)", text)
        if match:
            return int(match.group(1))
    return None


def llvm_candidates(patterns: Sequence[str] = LLVM_PATTERNS) -> list[LlvmCandidate]:
    """libLLVM files to try, in order: $DRJIT_LIBLLVM_PATH if set, then the newest version first.

    Files that are the same library (symlinks) appear once; unknown versions come last.
    """
    candidates: list[LlvmCandidate] = []
    seen: set[str] = set()
    user_path = os.environ.get(LLVM_PATH_VARIABLE)
    if user_path:
        candidates.append(LlvmCandidate(user_path, llvm_major_version(user_path), from_environment=True))
        seen.add(os.path.realpath(user_path))
    found = []
    for pattern in patterns:
        for path in sorted(glob.glob(pattern)):
            real = os.path.realpath(path)
            if real in seen or not os.path.isfile(real) or path.endswith((".a", ".la")):
                continue
            seen.add(real)
            found.append(LlvmCandidate(path, llvm_major_version(path)))
    found.sort(key=lambda c: -1 if c.major is None else c.major, reverse=True)
    return candidates + found


def _versions() -> str:
    versions = []
    for package in ("mitsuba", "drjit"):
        try:
            versions.append(f"{package}={metadata.version(package)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{package}=?")
    return ",".join(versions)


def _cache_key(variant: str, library: str | None) -> str:
    key = f"{variant}|{_versions()}"
    if library is not None:
        real = os.path.realpath(library)
        try:
            stat = os.stat(real)
            key += f"|{real}|{stat.st_size}|{stat.st_mtime_ns}"
        except OSError:
            key += f"|{real}|missing"
    return key


def _read_disk_cache(cache_dir: Path | None) -> dict:
    if cache_dir is None:
        return {}
    try:
        data = json.loads((cache_dir / "variant-probes.json").read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_disk_cache(cache_dir: Path | None, key: str, result: ProbeResult) -> None:
    if cache_dir is None:
        return
    data = _read_disk_cache(cache_dir)
    data[key] = {"ok": result.ok, "reason": result.reason}
    try:
        cache_dir.mkdir(parents=True, exist_ok=True)
        atomic.write_text(cache_dir / "variant-probes.json", json.dumps(data, indent=1, sort_keys=True))
    except OSError:
        pass  # a read-only home only costs a probe next time


def _failure_reason(completed: subprocess.CompletedProcess) -> str:
    if completed.returncode < 0:
        try:
            status = f"killed by {signal.Signals(-completed.returncode).name}"
        except ValueError:
            status = f"killed by signal {-completed.returncode}"
    else:
        status = f"exit status {completed.returncode}"
    lines = [line.strip() for line in completed.stderr.splitlines() if line.strip()]
    detail = next((line for line in lines if "ERROR" in line), lines[-1] if lines else "")
    return f"{status}: {detail[:160]}" if detail else status


def probe_variant(
    variant: str, llvm_path: str | None = None, timeout_s: float = PROBE_TIMEOUT_S,
    cache_dir: Path | None = None, use_cache: bool = True,
) -> ProbeResult:
    """Render a tiny scene with `variant` in a child process (with DRJIT_LIBLLVM_PATH = llvm_path
    when given); the parent survives whatever the child does. Results are cached in memory and,
    when cache_dir is given, on disk; use_cache=False probes anew (and refreshes both caches)."""
    key = _cache_key(variant, llvm_path)
    if use_cache and key in _memory_cache:
        return _memory_cache[key]
    cached = _read_disk_cache(cache_dir).get(key) if use_cache else None
    if isinstance(cached, dict) and "ok" in cached:
        result = ProbeResult(bool(cached["ok"]), str(cached.get("reason", "")))
        _memory_cache[key] = result
        return result
    if llvm_path is not None and not os.path.isfile(llvm_path):
        result = ProbeResult(False, "no such file")
        _memory_cache[key] = result
        return result
    env = dict(os.environ)
    if llvm_path is not None:
        env[LLVM_PATH_VARIABLE] = llvm_path
    try:
        completed = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT, variant],
            env=env, capture_output=True, text=True, timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        result = ProbeResult(False, f"probe timed out after {timeout_s:g} s")
        _memory_cache[key] = result
        return result
    ok = completed.returncode == 0 and "probe ok" in completed.stdout
    result = ProbeResult(True) if ok else ProbeResult(False, _failure_reason(completed))
    _memory_cache[key] = result
    _write_disk_cache(cache_dir, key, result)
    return result


def probe_llvm(
    path: str, timeout_s: float = PROBE_TIMEOUT_S, cache_dir: Path | None = None, use_cache: bool = True,
) -> ProbeResult:
    """Whether `llvm_ad_rgb` renders with the libLLVM at `path` (tried in a child process)."""
    return probe_variant("llvm_ad_rgb", path, timeout_s, cache_dir, use_cache)


def find_llvm(
    candidates: Sequence[LlvmCandidate | str] | None = None, cache_dir: Path | None = None,
) -> tuple[str | None, list[str]]:
    """The first candidate libLLVM that passes the probe, and one note per rejected candidate.

    candidates: None searches with llvm_candidates(); plain paths are tried in the order given.
    Candidates whose name says a major version below 19 are rejected without a probe, except the
    one the user named in DRJIT_LIBLLVM_PATH, which is always probed.
    """
    if candidates is None:
        candidates = llvm_candidates()
    notes = []
    for candidate in candidates:
        if isinstance(candidate, (str, os.PathLike)):
            candidate = LlvmCandidate(str(candidate), llvm_major_version(str(candidate)))
        if (
            not candidate.from_environment
            and candidate.major is not None
            and candidate.major < MIN_LLVM_MAJOR
        ):
            notes.append(f"{candidate.path} (LLVM {candidate.major} < {MIN_LLVM_MAJOR})")
            continue
        result = probe_llvm(candidate.path, cache_dir=cache_dir)
        if result.ok:
            return candidate.path, notes
        notes.append(f"{candidate.path} ({result.reason})")
    return None, notes


def _cuda_driver_present() -> bool:
    """Cheap check before a CUDA probe: is the driver library on this machine at all?"""
    if ctypes.util.find_library("cuda") is not None:
        return True
    return any(glob.glob(pattern) for pattern in _CUDA_DRIVER_PATTERNS)


_NO_LLVM_FIX = (
    f"install libLLVM {MIN_LLVM_MAJOR} or newer (Debian/Ubuntu: apt install libllvm{MIN_LLVM_MAJOR}; "
    f"macOS: brew install llvm) or set {LLVM_PATH_VARIABLE} to its libLLVM"
)


def _choose(requested: str, llvm_libraries: Sequence[LlvmCandidate | str] | None, cache_dir: Path | None):
    """(variant, libLLVM path or None, warning line or None) for a requested variant name."""
    notes_before: list[str] = []
    if requested in ("cuda_ad_rgb", "auto") and _cuda_driver_present():
        # Not cached on disk: a shared home directory may be seen from nodes with and without GPUs.
        cuda = probe_variant("cuda_ad_rgb", None, cache_dir=None)
        if cuda.ok:
            return "cuda_ad_rgb", None, None
        if requested == "cuda_ad_rgb":
            raise UserError(f"variant cuda_ad_rgb does not work here ({cuda.reason}); use --variant auto")
        notes_before.append(f"CUDA driver found but cuda_ad_rgb failed ({cuda.reason})")
    elif requested == "cuda_ad_rgb":
        raise UserError(
            "variant cuda_ad_rgb needs an NVIDIA GPU and driver (no libcuda found); use --variant auto"
        )
    if requested == "scalar_rgb":
        return "scalar_rgb", None, None
    if _llvm_in_use is not None and llvm_libraries is None:
        # This process's LLVM backend has started with that library and cannot switch.
        return "llvm_ad_rgb", _llvm_in_use, None
    path, notes = find_llvm(llvm_libraries, cache_dir)
    tried = "; ".join(notes) if notes else "no libLLVM found"
    if path is None:
        if requested == "llvm_ad_rgb":
            raise UserError(f"variant llvm_ad_rgb has no working libLLVM (tried: {tried}); {_NO_LLVM_FIX}")
        warning = (
            f"synthglass: warning: rendering with scalar_rgb (much slower) because no working libLLVM "
            f">= {MIN_LLVM_MAJOR} was found (tried: {tried}); to fix, {_NO_LLVM_FIX}"
        )
        if notes_before:
            warning += f"; {'; '.join(notes_before)}"
        return "scalar_rgb", None, warning
    user_path = os.environ.get(LLVM_PATH_VARIABLE)
    if llvm_libraries is None and user_path and os.path.realpath(user_path) != os.path.realpath(path):
        notes_before.append(f"{LLVM_PATH_VARIABLE}={notes[0] if notes else user_path} failed")
    warning = None
    if notes_before:
        warning = f"synthglass: warning: {'; '.join(notes_before)}; rendering with llvm_ad_rgb and {path}"
    return "llvm_ad_rgb", path, warning


def select_variant(
    requested: str | None = None,
    threads: int | None = None,
    *,
    llvm_libraries: Sequence[LlvmCandidate | str] | None = None,
    cache_dir: Path | str | None | object = DEFAULT_CACHE,
) -> str:
    """Select the Mitsuba variant for this process and return its name.

    requested: "auto" or None (cuda_ad_rgb when CUDA works, else llvm_ad_rgb when a libLLVM >= 19
    works, else scalar_rgb with a one-line warning on stderr), or one of "cuda_ad_rgb",
    "llvm_ad_rgb", "scalar_rgb" (UserError when it cannot work here). threads: size of Dr.Jit's
    thread pool (None keeps its default, one thread per core). llvm_libraries replaces the
    search for libLLVM files (see find_llvm); cache_dir (None: no disk cache) replaces
    default_cache_dir().
    Sets DRJIT_LIBLLVM_PATH in os.environ when it picks a libLLVM.
    """
    global _llvm_in_use
    name = "auto" if requested is None else str(requested).strip()
    if name not in VARIANTS:
        raise UserError(f"unknown Mitsuba variant {requested!r}; choose one of {', '.join(VARIANTS)}")
    if threads is not None and (not isinstance(threads, int) or isinstance(threads, bool) or threads < 1):
        raise UserError(f"render threads must be a positive integer, got {threads!r}")
    if cache_dir is DEFAULT_CACHE:
        cache_dir = default_cache_dir()
    cache = Path(cache_dir) if cache_dir is not None else None
    variant, llvm_path, warning = _choose(name, llvm_libraries, cache)
    if llvm_path is not None and _llvm_in_use is None:
        os.environ[LLVM_PATH_VARIABLE] = llvm_path
    if warning:
        print(warning, file=sys.stderr)

    import drjit as dr
    import mitsuba as mi

    mi.set_variant(variant)
    if variant == "llvm_ad_rgb":
        _llvm_in_use = llvm_path
    if threads is not None:
        dr.set_thread_count(threads)
    return variant
