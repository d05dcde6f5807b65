"""The import contracts of pyproject.toml: complete, and `lint-imports` fails when one breaks."""

from __future__ import annotations

import pkgutil
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import dessim
from tests.helpers import ROOT

CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
#: dessim's modules outside the model: the CLI and the facade (dessim/__init__.py).
NOT_MODEL = {"dessim.cli", "dessim.__main__"}


def _contract(name_start: str) -> dict[str, object]:
    return next(c for c in CONFIG["contracts"] if c["name"].startswith(name_start))


def test_every_model_module_is_under_the_model_contract() -> None:
    modules = {f"dessim.{info.name}" for info in pkgutil.iter_modules(dessim.__path__)}
    model = _contract("dessim's model")
    assert set(model["source_modules"]) == modules - NOT_MODEL  # type: ignore[arg-type]


def _lint(tmp_path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(LINT_IMPORTS), "--config", str(tmp_path / "pyproject.toml"), "--no-cache"],
        cwd=tmp_path,
        env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=False,
    )


def test_a_forbidden_import_inside_a_function_breaks_the_lint(tmp_path: Path) -> None:
    for package in ("dessim", "planners", "policies", "studies"):
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("*.pyc"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    clean = _lint(tmp_path)
    assert clean.returncode == 0, clean.stdout + clean.stderr
    module = tmp_path / "planners" / "nearest.py"
    module.write_text(module.read_text() + "\n\ndef _sneaky() -> None:\n    import simpy  # noqa\n")
    broken = _lint(tmp_path)
    assert broken.returncode != 0
    assert "planners never import SimPy" in broken.stdout
    assert "BROKEN" in broken.stdout and "planners.nearest -> simpy" in broken.stdout


@pytest.mark.parametrize(
    ("module", "cycle"),
    [
        # the engines: the closed form reaching back into the SimPy model
        ("dessim/schedule.py", "from dessim import simulation"),
        # a TYPE_CHECKING import counts too: the grid of cells reaching back into the spec
        (
            "studies/grid.py",
            "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import studies.runner",
        ),
    ],
)
def test_an_import_cycle_breaks_the_lint(tmp_path: Path, module: str, cycle: str) -> None:
    """The acyclic contract fails on a deliberately added cycle between two modules."""
    for package in ("dessim", "planners", "policies", "studies"):
        shutil.copytree(ROOT / package, tmp_path / package, ignore=shutil.ignore_patterns("*.pyc"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    path = tmp_path / module
    header = "from typing import TYPE_CHECKING  # noqa\n"
    path.write_text(path.read_text() + f"\n\n{header}{cycle}  # noqa\n")
    broken = _lint(tmp_path)
    assert broken.returncode != 0
    assert "no import cycles between the modules" in broken.stdout
    assert "BROKEN" in broken.stdout
