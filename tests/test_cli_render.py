"""`synthglass render` end to end through the real CLI: files, determinism, resume, bad input."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from synthglass.cli import main

TINY = ["--width", "80", "--height", "64", "--spp", "4", "--no-progress"]
LABEL_FILES = ["instances.png", "depth.exr", "centerness.exr", "planes.json", "camera.json", "meta.json"]
SAMPLE_FILES = ["rgb.png", *LABEL_FILES]


def synthglass(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    result = subprocess.run(
        [sys.executable, "-m", "synthglass", *args], capture_output=True, text=True, timeout=600
    )
    if check and result.returncode != 0:
        raise AssertionError(f"exit {result.returncode}\n{result.stdout}\n{result.stderr}")
    return result


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("runs") / "reference"
    synthglass("render", "--n", "3", "--seed", "7", "--out", str(out), *TINY)
    return out


def sample_bytes(run: Path, index: int, names=SAMPLE_FILES) -> dict[str, bytes]:
    return {name: (run / f"{index:06d}" / name).read_bytes() for name in names}


def test_render_writes_complete_samples(reference_run):
    for index in range(3):
        folder = reference_run / f"{index:06d}"
        assert sorted(p.name for p in folder.iterdir()) == sorted(SAMPLE_FILES)
        meta = json.loads((folder / "meta.json").read_text())
        assert meta["format"] == "synthglass/1" and meta["index"] == index and meta["seed"] == 7
        camera = json.loads((folder / "camera.json").read_text())
        assert camera["width"] == 80 and camera["height"] == 64
        K = np.array(camera["K"])
        assert np.isclose(K[0, 2], 39.5) and np.isclose(K[1, 2], 31.5)
    assert (reference_run / "config.yaml").is_file()
    records = [json.loads(line) for line in (reference_run / "manifest-0-of-1.jsonl").read_text().splitlines()]
    assert sorted(r["index"] for r in records) == [0, 1, 2]
    # The process sizes its render template once, before its first sample.
    assert [("template_s" in r["timings"]) for r in sorted(records, key=lambda r: r["index"])] == [True, False, False]
    assert not list(reference_run.glob(".tmp-*"))


def test_same_command_same_bytes(reference_run, tmp_path):
    again = tmp_path / "again"
    synthglass("render", "--n", "3", "--seed", "7", "--out", str(again), *TINY)
    for index in range(3):
        assert sample_bytes(again, index) == sample_bytes(reference_run, index)


def test_another_roulette_changes_the_image_only_and_is_recorded(reference_run, tmp_path):
    """--rr-depth 2 and volpath's own 5 trace other paths than the default 3: other RGB, the same
    labels. Every run and sample records its depth, except volpath's own (records made at it
    before the setting existed stay as they were)."""
    depths = {}
    for depth in (2, 5):
        depths[depth] = tmp_path / f"rr{depth}"
        synthglass("render", "--n", "1", "--seed", "7", "--rr-depth", str(depth), "--out", str(depths[depth]), *TINY)
    reference = sample_bytes(reference_run, 0)
    assert json.loads(reference["meta.json"])["render"]["rr_depth"] == 3
    assert "rr_depth: 3" in (reference_run / "config.yaml").read_text()
    for depth, out in depths.items():
        ours = sample_bytes(out, 0)
        assert ours["rgb.png"] != reference["rgb.png"]
        assert all(ours[name] == reference[name] for name in LABEL_FILES if name != "meta.json")
        render = json.loads(ours["meta.json"])["render"]
        assert render["max_depth"] == 12 and render.get("rr_depth") == (None if depth == 5 else depth)
        assert ("rr_depth" in (out / "config.yaml").read_text()) == (depth != 5)


def test_other_seed_other_samples(reference_run, tmp_path):
    other = tmp_path / "other"
    synthglass("render", "--n", "1", "--seed", "8", "--out", str(other), *TINY)
    assert sample_bytes(other, 0, ["rgb.png"]) != sample_bytes(reference_run, 0, ["rgb.png"])


def test_rerun_redoes_nothing_and_extends(reference_run, tmp_path):
    run = tmp_path / "grow"
    synthglass("render", "--n", "2", "--seed", "7", "--out", str(run), *TINY)
    stamps = {p.name: p.stat().st_mtime_ns for p in run.glob("0*/rgb.png")}
    result = synthglass("render", "--n", "3", "--seed", "7", "--out", str(run), *TINY)
    assert "rendered 1 samples" in result.stdout
    assert {p.name: p.stat().st_mtime_ns for p in run.glob("00000[01]/rgb.png")} == stamps
    assert sample_bytes(run, 2) == sample_bytes(reference_run, 2)


def test_killed_run_resumes_to_the_uninterrupted_result(reference_run, tmp_path):
    run = tmp_path / "killed"
    command = [sys.executable, "-m", "synthglass", "render", "--n", "3", "--seed", "7", "--out", str(run), *TINY]
    # SIGKILL at several moments: start-up, mid-render, right after a sample appeared.
    rng = np.random.default_rng(0)
    for wait_for_sample in (False, True, False, True):
        before = len(list(run.glob("0*"))) if run.exists() else 0
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + (300 if wait_for_sample else rng.uniform(0.5, 4.0))
        while time.time() < deadline and process.poll() is None:
            if wait_for_sample and len(list(run.glob("0*"))) > before:
                break
            time.sleep(0.02)
        process.send_signal(signal.SIGKILL)
        process.wait()
        for folder in run.glob("0*") if run.exists() else []:  # what exists is complete
            assert sorted(p.name for p in folder.iterdir()) == sorted(SAMPLE_FILES)
    synthglass(*command[3:])
    assert sorted(p.name for p in run.iterdir() if not p.name.startswith(".")) == sorted(
        p.name for p in reference_run.iterdir() if not p.name.startswith(".")
    )
    for index in range(3):
        assert sample_bytes(run, index) == sample_bytes(reference_run, index)
    assert not list(run.glob(".tmp-*"))


def test_other_configuration_is_refused(reference_run, capsys):
    before = sorted(os.listdir(reference_run))
    status = main(["render", "--n", "3", "--seed", "7", "--out", str(reference_run),
                   "--width", "80", "--height", "64", "--spp", "8", "--no-progress"])
    err = capsys.readouterr().err
    assert status == 2
    assert "spp" in err and "different configuration" in err
    assert sorted(os.listdir(reference_run)) == before


@pytest.mark.parametrize(
    "args, expected",
    [
        (["--n", "0"], "--n"),
        (["--n", "2", "--shard", "3/2"], "shard"),
        (["--n", "2", "--shard", "x"], "shard"),
        (["--n", "2", "--width", "15"], "16"),
        (["--n", "2", "--height", "8"], "16"),
        (["--n", "2", "--rr-depth", "0"], "--rr-depth"),
        (["--n", "2", "--scene", "does-not-exist.yaml"], "does-not-exist.yaml"),
        (["--n", "2", "--variant", "no_such_variant"], "no_such_variant"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, args, expected):
    out = tmp_path / "out"
    status = main(["render", *TINY, *args, "--out", str(out)])  # later flags win: args override TINY
    err = capsys.readouterr().err
    assert status == 2
    assert expected in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_render_settings_name_each_setting_out_of_range_by_its_key_or_flag():
    from synthglass.errors import UserError
    from synthglass.job.worker import RenderSettings

    assert RenderSettings().range_errors() == []
    bad = RenderSettings(width=8, spp=0, max_depth=1, denoise=False)
    assert bad.range_errors() == [
        "width = 8: out of range, allowed [16, inf]",
        "spp = 0: out of range, allowed [1, inf]",
        "max_depth = 1: out of range, allowed [2, inf]",
    ]
    with pytest.raises(UserError, match=re.escape("--max-depth = 1: out of range, allowed [2, inf]")):
        RenderSettings(max_depth=1, denoise=False).validate()


def test_bad_scene_files(tmp_path, capsys):
    cases = {
        "malformed.yaml": "family: [unclosed\n",
        "unknown.yaml": "family: x\nbuilder: room\nno_such_key: 1\n",
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text)
        out = tmp_path / f"out-{name}"
        status = main(["render", "--n", "1", "--scene", str(path), "--out", str(out), *TINY])
        err = capsys.readouterr().err
        assert status == 2, name
        assert name in err and len(err.strip().splitlines()) == 1, err
        assert not out.exists()


def test_out_naming_a_file_is_refused(tmp_path, capsys):
    existing = tmp_path / "file.txt"
    existing.write_text("keep me")
    status = main(["render", "--n", "1", "--out", str(existing), *TINY])
    assert status == 2 and "existing file" in capsys.readouterr().err
    assert existing.read_text() == "keep me"


def test_preview_writes_a_contact_sheet(reference_run, tmp_path):
    from PIL import Image

    sheet = tmp_path / "sheet.png"
    synthglass("preview", str(reference_run), "--out", str(sheet))
    image = Image.open(sheet)
    assert image.width > 4 * 200 and image.height > 3 * 100
    pixels = np.asarray(image)
    assert pixels.std() > 5  # not a blank canvas
