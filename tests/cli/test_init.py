"""``dessim init DIR``: exit codes and the one-line refusal (the files: tests/model)."""

from __future__ import annotations

from pathlib import Path

import pytest

from dessim.cli import main


def test_init_writes_a_project_and_refuses_to_overwrite(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    demo = tmp_path / "demo"
    assert main(["init", str(demo)]) == 0
    assert (demo / "configs" / "dmax_sweep.yaml").is_file()
    assert main(["validate", str(demo / "configs" / "dmax_sweep.yaml")]) == 0
    capsys.readouterr()
    assert main(["init", str(demo)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"error: {demo / 'configs'}") and "--force" in err
    assert main(["init", str(demo), "--force"]) == 0
