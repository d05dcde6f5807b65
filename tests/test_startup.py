"""Starting is cheap: `import dessim` and `dessim --help` load none of the heavy libraries."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = (
    "matplotlib",
    "pandas",
    "pyarrow",
    "google.protobuf",
    "dask",
    "distributed",
    "scipy",
    "scipy.special",
    "scipy.stats",
)

PROBES = {
    "import dessim": "import dessim",
    # `python -m dessim --help`, with the modules it loaded printed after the help
    "python -m dessim --help": (
        "import runpy, sys\nsys.argv = ['dessim', '--help']\ntry:\n"
        "    runpy.run_module('dessim', run_name='__main__', alter_sys=True)\n"
        "except SystemExit:\n    pass"
    ),
    "import dessim.noise": "import dessim.noise",
}


@pytest.mark.parametrize("probe", PROBES)
def test_no_heavy_import(probe: str) -> None:
    code = f"{PROBES[probe]}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    loaded = set(json.loads(result.stdout.splitlines()[-1]))
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_python_dash_m_dessim() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "dessim", "--help"], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0
    assert "simulate" in result.stdout and "init" in result.stdout
    version = subprocess.run(
        [sys.executable, "-m", "dessim", "--version"], capture_output=True, text=True, check=False
    )
    assert version.returncode == 0 and version.stdout.startswith("dessim ")
