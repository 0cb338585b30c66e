"""The built wheel holds the scene families and configs, and renders outside the checkout.

Builds with the venv's setuptools (`pip wheel --no-deps --no-build-isolation --no-index`: nothing
is fetched), installs the wheel alone into a folder (`pip install --no-deps --target`) and runs
`python -m synthglass` with only that folder on PYTHONPATH from a folder outside the checkout, so
the checkout's package cannot be imported; the dependencies come from the venv. About 30 s.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from synthglass import resources

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--n", "1", "--width", "32", "--height", "24", "--spp", "1", "--no-progress"]
pytestmark = pytest.mark.slow


def run(args: list[str], cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    result = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{args}\n{result.stdout}\n{result.stderr}"
    return result


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> tuple[Path, str]:
    """(the wheel, the build log). Built from a copy of the sources, so the checkout gets no
    build/ folder and no stale build output gets in."""
    scratch = tmp_path_factory.mktemp("wheel")
    source = scratch / "source"
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, source / name)
    shutil.copytree(ROOT / "synthglass", source / "synthglass",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    built = run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--no-index", "-v",
                 "-w", str(scratch / "dist"), str(source)], cwd=scratch)
    (found,) = (scratch / "dist").glob("synthglass-*.whl")
    return found, built.stdout + built.stderr


def test_wheel_holds_the_families_and_configs_and_builds_without_warnings(wheel):
    path, log = wheel
    names = set(zipfile.ZipFile(path).namelist())
    for kind in (resources.FAMILIES, resources.CONFIGS):
        for name in resources.names(kind):
            assert f"synthglass/{kind}/{name}.yaml" in names
    assert "deprecated" not in log  # e.g. setuptools' `project.license` as a TOML table


def test_installed_wheel_renders_from_outside_the_checkout(wheel, tmp_path):
    path, _ = wheel
    target, elsewhere = tmp_path / "installed", tmp_path / "elsewhere"
    elsewhere.mkdir()
    run([sys.executable, "-m", "pip", "install", "--no-deps", "--no-index", "--target", str(target), str(path)],
        cwd=tmp_path)
    env = {**os.environ, "PYTHONPATH": str(target)}
    imported = run([sys.executable, "-c", "import synthglass; print(synthglass.__file__)"], elsewhere, env)
    assert Path(imported.stdout.strip()).is_relative_to(target)
    for scene, folder in ((None, "mix"), ("office", "office")):
        chosen = ["--scene", scene] if scene else []
        result = run([sys.executable, "-m", "synthglass", "render", *TINY, *chosen], elsewhere, env)
        assert f"into renders/{folder}" in result.stdout and "s per sample" in result.stdout
        assert (elsewhere / "renders" / folder / "000000" / "meta.json").is_file()
    listed = run([sys.executable, "-m", "synthglass", "configs"], elsewhere, env).stdout
    assert str(target) in listed and "smoke" in listed
