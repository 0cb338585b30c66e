"""Variant selection: libLLVM search and probe (in child processes), fallback, bad requests."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from synthglass.errors import UserError
from synthglass.render import variant
from synthglass.render.variant import LlvmCandidate, find_llvm, llvm_major_version, probe_llvm, select_variant


def installed_llvm(new_enough: bool) -> str | None:
    """The first libLLVM that the variant's own search finds (wherever scripts/install-system-deps.sh
    may have put it) whose name says it is >= MIN_LLVM_MAJOR (new_enough) or older; None if none."""
    for candidate in variant.llvm_candidates():
        if candidate.major is not None and (candidate.major >= variant.MIN_LLVM_MAJOR) == new_enough:
            return candidate.path
    return None


LLVM_NEW = installed_llvm(new_enough=True)
LLVM_OLD = installed_llvm(new_enough=False)
needs_llvm_new = pytest.mark.skipif(LLVM_NEW is None, reason=f"no libLLVM >= {variant.MIN_LLVM_MAJOR} found")
needs_llvm_old = pytest.mark.skipif(LLVM_OLD is None, reason=f"no libLLVM < {variant.MIN_LLVM_MAJOR} found")


def run_python(code: str, **env_changes) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    for key, value in env_changes.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)


@pytest.mark.parametrize(
    "path, major",
    [
        ("/usr/lib/x86_64-linux-gnu/libLLVM-19.so", 19),
        ("/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1", 19),
        ("/usr/lib/x86_64-linux-gnu/libLLVM-15.so.1", 15),
        ("/usr/lib/llvm-14/lib/libLLVM-14.0.6.so", 14),
        ("/opt/homebrew/Cellar/llvm/20.1.2/lib/libLLVM.dylib", 20),
        ("/opt/homebrew/opt/llvm@18/lib/libLLVM.dylib", 18),
        ("/somewhere/libLLVM.so", None),
    ],
)
def test_llvm_major_version_from_name(path, major):
    assert llvm_major_version(path) == major


def test_candidates_put_the_users_library_first_then_newest(monkeypatch, tmp_path):
    fake = tmp_path / "libLLVM-21.so"
    fake.write_bytes(b"")
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(fake))
    candidates = variant.llvm_candidates()
    assert candidates[0] == LlvmCandidate(str(fake), 21, from_environment=True)
    majors = [c.major for c in candidates[1:] if c.major is not None]
    assert majors == sorted(majors, reverse=True)
    real = [os.path.realpath(c.path) for c in candidates]
    assert len(real) == len(set(real)), "one entry per library, not per symlink"


@needs_llvm_new
def test_probe_accepts_a_new_enough_llvm():
    result = probe_llvm(LLVM_NEW, use_cache=False)
    assert result.ok, result.reason


@needs_llvm_old
def test_probe_rejects_an_old_llvm_in_a_child_that_leaves_the_parent_as_it_was():
    before = os.environ.get(variant.LLVM_PATH_VARIABLE)
    result = probe_llvm(LLVM_OLD, use_cache=False)
    assert not result.ok
    # An old LLVM fails instruction selection and aborts its process: the child's, whose
    # environment alone named the library.
    assert "SIGABRT" in result.reason or "LLVM ERROR" in result.reason, result.reason
    assert os.environ.get(variant.LLVM_PATH_VARIABLE) == before


def test_probe_of_a_missing_file_fails():
    assert not probe_llvm("/nonexistent/libLLVM-99.so", use_cache=False).ok


@needs_llvm_new
@needs_llvm_old
def test_find_llvm_tries_candidates_in_order_and_reports_the_failures():
    # major=None: the name does not rule the old LLVM out, so only its probe can.
    path, notes = find_llvm([LlvmCandidate(LLVM_OLD, None), LlvmCandidate(LLVM_NEW, 19)])
    assert path == LLVM_NEW
    assert len(notes) == 1 and LLVM_OLD in notes[0]


def test_find_llvm_rejects_old_versions_by_name_without_probing():
    path, notes = find_llvm([LlvmCandidate("/nonexistent/libLLVM-14.so", 14)])
    assert path is None and notes == ["/nonexistent/libLLVM-14.so (LLVM 14 < 19)"]


@needs_llvm_new
def test_probe_results_are_cached_on_disk(tmp_path):
    probe_llvm(LLVM_NEW, cache_dir=tmp_path, use_cache=False)
    cache_file = tmp_path / "variant-probes.json"
    entries = json.loads(cache_file.read_text())
    (key,) = [k for k in entries if os.path.realpath(LLVM_NEW) in k]
    assert entries[key]["ok"] is True
    # A second process-start reads the file instead of probing: mark the entry and see it come back.
    entries[key] = {"ok": False, "reason": "from the disk cache"}
    cache_file.write_text(json.dumps(entries))
    variant._memory_cache.clear()
    assert probe_llvm(LLVM_NEW, cache_dir=tmp_path).reason == "from the disk cache"
    variant._memory_cache.clear()


@pytest.mark.skipif(variant._cuda_driver_present(), reason="auto picks CUDA on this machine")
def test_no_working_llvm_falls_back_to_scalar_with_one_warning_line():
    result = run_python(
        "from synthglass.render.variant import select_variant\n"
        "print(select_variant(llvm_libraries=[], cache_dir=None))\n"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "scalar_rgb"
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert "scalar_rgb" in lines[0] and "libllvm19" in lines[0] and "DRJIT_LIBLLVM_PATH" in lines[0]


@needs_llvm_new
def test_auto_finds_a_working_llvm_in_a_fresh_process():
    result = run_python(
        "import os\n"
        "from synthglass.render.variant import select_variant\n"
        "import mitsuba as mi\n"
        "print(select_variant(threads=1), mi.variant(), os.environ['DRJIT_LIBLLVM_PATH'])\n",
        DRJIT_LIBLLVM_PATH=None,
    )
    assert result.returncode == 0, result.stderr
    name, active, path = result.stdout.split()
    if not variant._cuda_driver_present():
        assert name == active == "llvm_ad_rgb"
        assert llvm_major_version(path) >= 19
    assert result.stderr.strip() == ""


@needs_llvm_old
def test_a_broken_user_llvm_is_replaced_with_a_one_line_note():
    result = run_python(
        "from synthglass.render.variant import select_variant\n"
        "print(select_variant('llvm_ad_rgb', cache_dir=None))\n",
        DRJIT_LIBLLVM_PATH=LLVM_OLD,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "llvm_ad_rgb"
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and LLVM_OLD in lines[0]


def test_importing_changes_nothing():
    result = run_python(
        "import os, sys\n"
        "import synthglass.render.variant\n"
        "print('mitsuba' in sys.modules, 'drjit' in sys.modules, os.environ.get('DRJIT_LIBLLVM_PATH'))\n",
        DRJIT_LIBLLVM_PATH=None,
    )
    assert result.stdout.split() == ["False", "False", "None"], result.stderr


@pytest.mark.parametrize("requested", ["bogus", "llvm_ad_spectral", ""])
def test_unknown_variant_is_a_one_line_user_error(requested):
    with pytest.raises(UserError) as error:
        select_variant(requested)
    assert "\n" not in str(error.value) and "llvm_ad_rgb" in str(error.value)


@pytest.mark.parametrize("threads", [0, -2, 1.5, True])
def test_bad_thread_count_is_a_user_error(threads):
    with pytest.raises(UserError):
        select_variant(threads=threads)


@pytest.mark.skipif(variant._cuda_driver_present(), reason="this machine has a CUDA driver")
def test_cuda_without_a_gpu_is_a_user_error():
    with pytest.raises(UserError) as error:
        select_variant("cuda_ad_rgb")
    assert "\n" not in str(error.value) and "cuda_ad_rgb" in str(error.value)


def test_llvm_requested_without_a_working_llvm_is_a_user_error():
    with pytest.raises(UserError) as error:
        select_variant("llvm_ad_rgb", llvm_libraries=["/nonexistent/libLLVM-19.so"], cache_dir=None)
    message = str(error.value)
    assert "\n" not in message and "/nonexistent/libLLVM-19.so" in message and "libllvm19" in message


def test_select_variant_sets_the_thread_count(mitsuba_variant):
    import drjit as dr

    before = dr.thread_count()
    try:
        assert select_variant(mitsuba_variant, threads=1) == mitsuba_variant
        assert dr.thread_count() == 1
    finally:
        dr.set_thread_count(before)
