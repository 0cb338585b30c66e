"""scripts/study_rows.sh: a study run row by row, each finished row committed, and a lost study
folder costs only the rows not committed yet (real renders and trainings at the smoke size)."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "study_rows.sh"
SMOKE = ROOT / "synthglass" / "configs" / "domain_gap_smoke.yaml"
# The smoke matrix cut to one trained row, so that the test stays short.
OPTIONS = ["--device", "cpu", "--set", "matrix.sources=[real_only]", "--set", "matrix.real_fractions=[1.0]"]
ROWS = ["sources/baselines", "sources/real_only-f1"]
TIMING = {"train_seconds", "eval_seconds", "pretrain_seconds"}


def git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, check=True, capture_output=True, text=True).stdout


def run_script(repo: Path, study: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "SYNTHGLASS": f"{sys.executable} -m synthglass",
           "GIT_AUTHOR_NAME": "t", "GIT_AUTHOR_EMAIL": "t@example.org", "GIT_COMMITTER_NAME": "t",
           "GIT_COMMITTER_EMAIL": "t@example.org"}
    return subprocess.run(["bash", str(SCRIPT), str(SMOKE), str(study), "results", *OPTIONS], cwd=repo, env=env,
                          capture_output=True, text=True, timeout=1200)


def without_timings(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return [{key: value for key, value in row.items() if key not in TIMING} for row in csv.DictReader(handle)]


def test_rows_are_committed_one_by_one_and_a_lost_study_folder_redoes_only_the_missing_row(tmp_path):
    repo, study = tmp_path / "clone", tmp_path / "study"
    repo.mkdir()
    git(repo, "init", "-q")
    first = run_script(repo, study)
    assert first.returncode == 0, first.stdout + first.stderr
    subjects = git(repo, "log", "--format=%s").splitlines()
    assert subjects == [f"study: row {row}" for row in reversed(ROWS)]  # one commit per row, in order
    tracked = set(git(repo, "ls-files").splitlines())
    assert {f"results/rows/{row}{suffix}" for row in ROWS for suffix in (".csv", ".by_group.csv")} <= tracked
    assert {"results/results.csv", "results/results.md"} <= tracked
    row_file = repo / "results" / "rows" / "sources" / "real_only-f1.csv"
    before = without_timings(row_file)
    assert [row["status"] for row in before] == ["finished"]
    table = [line for line in (repo / "results" / "results.md").read_text().splitlines() if line.startswith("| real only")]
    assert table and f"| {float(before[0]['iou']):.3f} |" in table[0]  # the row reached the rebuilt tables

    # The machine is lost: the study folder is gone, and the last row's files were never committed.
    shutil.rmtree(study)
    git(repo, "rm", "-q", "results/rows/sources/real_only-f1.csv", "results/rows/sources/real_only-f1.by_group.csv")
    git(repo, "commit", "-q", "-m", "drop a row")
    again = run_script(repo, study)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "== row sources/real_only-f1" in again.stdout and "== row sources/baselines" not in again.stdout
    assert git(repo, "log", "-1", "--format=%s").strip() == "study: row sources/real_only-f1"
    assert without_timings(row_file) == before  # rebuilt from nothing: the same cell and metrics
    # Everything committed: a third call has nothing to do.
    third = run_script(repo, study)
    assert third.returncode == 0 and "== row" not in third.stdout
