"""The example files that ship: the paper's scenarios, the study configs and the layout."""

from __future__ import annotations

from pathlib import Path

import pytest

from dessim.errors import InputError
from dessim.resources import example_files, write_examples
from tests.helpers import ROOT


def test_the_examples_are_the_repositorys_folders() -> None:
    files = example_files()
    assert {"configs/dmax_sweep.yaml", "configs/foxglove-layout.json"} <= files.keys()
    assert {"data/scenarios/paper_fig7.yaml", "data/scenarios/paper_fig3.yaml"} <= files.keys()
    for relative, source in files.items():
        assert source.read_bytes() == (ROOT / relative).read_bytes()


def test_write_examples_never_overwrites_without_force(tmp_path: Path) -> None:
    written = write_examples(tmp_path)
    assert {p.relative_to(tmp_path).as_posix() for p in written} == example_files().keys()
    target = tmp_path / "configs" / "dmax_sweep.yaml"
    target.write_text("mine")
    with pytest.raises(InputError, match="already exists"):
        write_examples(tmp_path)
    assert target.read_text() == "mine"
    write_examples(tmp_path, force=True)
    assert target.read_bytes() == (ROOT / "configs" / "dmax_sweep.yaml").read_bytes()
