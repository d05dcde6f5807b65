"""The built wheel works without the repository: install it in a fresh venv, init, study.

Builds from a copy of the distribution's sources (so nothing left in build/ of the
checkout can leak in), installs into a new virtual environment without system
site-packages (dependencies come from PyPI or pip's cache), and runs the
command line from a folder outside the repository.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers import ROOT

SOURCES = ("pyproject.toml", "setup.py", "MANIFEST.in", "README.md", "LICENSE")
PACKAGES = ("dessim", "planners", "policies", "studies", "configs", "data/scenarios")

SMALL_STUDY = """\
name: small
scenario: ../data/scenarios/paper_fig7.yaml
planners: [nearest, lee2016]
sweep:
  uav.range: [10]
noise:
  uav_speed: {dist: lognormal, cv: 0.1}
replications: 20
seed: 1
"""


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in {"PYTHONPATH", "VIRTUAL_ENV"}}
    return subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, check=False)


def _ok(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 0, f"{result.args}\n{result.stdout}\n{result.stderr}"
    return result.stdout


@pytest.mark.slow
def test_wheel_installs_and_runs_outside_the_repository(tmp_path: Path) -> None:
    source = tmp_path / "source"
    source.mkdir()
    for name in SOURCES:
        shutil.copy2(ROOT / name, source / name)
    for name in PACKAGES:
        shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    dist = tmp_path / "dist"
    _ok(
        _run([sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(source)], source)
    )
    (wheel,) = dist.glob("dessim-*.whl")

    env_dir = tmp_path / "venv"
    _ok(_run([sys.executable, "-m", "venv", str(env_dir)], tmp_path))  # no system site-packages
    bin_dir = env_dir / "bin"
    install = [str(bin_dir / "python"), "-m", "pip", "install", "--quiet", "--no-compile"]
    _ok(_run([*install, str(wheel)], tmp_path))

    work = tmp_path / "work"
    work.mkdir()
    where = _ok(
        _run([str(bin_dir / "python"), "-c", "import dessim; print(dessim.__file__)"], work)
    )
    assert Path(where.strip()).is_relative_to(env_dir)
    dessim = str(bin_dir / "dessim")
    _ok(_run([dessim, "init", "demo"], work))
    refused = _run([dessim, "init", "demo"], work)
    assert refused.returncode == 2 and "already exists" in refused.stderr
    _ok(_run([dessim, "validate", "demo/configs/dmax_sweep.yaml"], work))
    (work / "demo" / "configs" / "small.yaml").write_text(SMALL_STUDY)
    _ok(_run([dessim, "study", "demo/configs/small.yaml", "--out", "out", "--workers", "1"], work))
    assert (work / "out" / "report.md").is_file()
