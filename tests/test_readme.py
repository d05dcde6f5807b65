"""The README's Python quick start runs as written, from the repository's root."""

from __future__ import annotations

import re
import subprocess
import sys

from tests.helpers import ROOT

HEADING = "## Python quick start"


def quick_start() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split(HEADING, 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, f"no python code block after {HEADING!r}"
    return match.group(1)


def test_quick_start_is_short_and_runs() -> None:
    code = quick_start()
    assert len(code.strip().splitlines()) <= 6
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert float(result.stdout.split()[-1]) > 0.0
