"""The studies package: cheap to import, lazy entry points, a caller's plotting backend left
alone, and library code that names arguments, never command-line flags."""

from __future__ import annotations

import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import studies
from tests.helpers import ROOT

HEAVY = ("pandas", "pyarrow", "matplotlib", "dask", "distributed", "scipy")


def run_python(code: str) -> str:
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


def test_importing_studies_loads_no_heavy_library() -> None:
    loaded = run_python(
        f"""
        import sys
        import studies
        print(",".join(m for m in {HEAVY!r} if m in sys.modules))
        """
    )
    assert loaded == ""


def test_the_entry_points_are_exported_lazily() -> None:
    from studies.report import rebuild_report
    from studies.runner import StudyRun, run_study
    from studies.spec import StudySpec, load_study, study_from_mapping

    assert studies.run_study is run_study
    assert studies.load_study is load_study
    assert studies.rebuild_report is rebuild_report
    assert studies.StudySpec is StudySpec and studies.StudyRun is StudyRun
    assert studies.study_from_mapping is study_from_mapping
    assert set(studies.__all__) <= set(dir(studies))
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = studies.nothing  # type: ignore[attr-defined]


def test_run_study_takes_a_path_or_a_spec(tmp_path: Path) -> None:
    study_file = tmp_path / "tiny.yaml"
    study_file.write_text(
        f"scenario: {ROOT / 'data/scenarios/paper_fig7.yaml'}\nplanners: [nearest]\n"
        "replications: 3\n",
        encoding="utf-8",
    )
    from_path = studies.run_study(
        study_file, out=tmp_path / "a", workers=1, report=False, progress=False
    )
    spec = studies.load_study(str(study_file))
    from_spec = studies.run_study(spec, out=tmp_path / "b", workers=1, report=False, progress=False)
    assert spec.name == "tiny"
    assert from_path.runs == from_spec.runs == 3
    assert (tmp_path / "a" / "runs.csv").read_bytes() == (tmp_path / "b" / "runs.csv").read_bytes()


@pytest.mark.slow  # a fresh interpreter importing pandas and matplotlib
def test_drawing_study_plots_leaves_the_callers_backend_alone(tmp_path: Path) -> None:
    """A notebook's backend stays as it was: studies draw on Figure objects, no pyplot."""
    out = run_python(
        f"""
        import sys
        import matplotlib
        matplotlib.use("svg")
        import pandas as pd
        from studies import plots, report

        summary = pd.DataFrame({{
            "cell": [0, 1], "uav.range": [10.0, 15.0], "planner": ["a", "a"],
            "makespan_mean": [30.0, 25.0], "makespan_ci95_low": [29.0, 24.0],
            "makespan_ci95_high": [31.0, 26.0], "planned_makespan": [29.5, 24.5],
            "success_rate": [0.9, 1.0], "success_ci95_low": [0.8, 0.95],
            "success_ci95_high": [0.95, 1.0],
        }})
        runs = pd.DataFrame({{"planner": ["a"] * 4, "makespan": [1.0, 2.0, 3.0, 4.0]}})
        for name, draw in [
            ("sweep", lambda: plots.plot_makespan_sweep(summary, "uav.range")),
            ("success", lambda: plots.plot_success_sweep(summary, "uav.range")),
            ("ecdf", lambda: plots.plot_makespan_ecdf(runs, title="t")),
            ("risk", lambda: plots.plot_risk_tradeoff(summary, "uav.range")),
        ]:
            plots.save_figure(draw().figure, {str(tmp_path)!r} + f"/{{name}}.png")
        figure = report._sweep_figure(
            summary, "uav.range", [], "makespan", plots.planner_styles(["a"])
        )
        plots.save_figure(figure, {str(tmp_path)!r} + "/f.png")
        print(matplotlib.get_backend(), "matplotlib.pyplot" in sys.modules)
        """
    )
    assert out == "svg False"
    for name in ("sweep", "success", "ecdf", "risk", "f"):
        assert (tmp_path / f"{name}.png").read_bytes().startswith(b"\x89PNG")


def test_no_command_line_flag_is_named_in_the_studies_package() -> None:
    """Library errors and docs name arguments (``workers``); the CLI maps them to flags.
    ``studies/commands.py`` is the command line itself (it moves into ``dessim.cli``)."""
    flag = re.compile(r"--[a-z]")
    found = [
        f"{path.name}:{number}: {line.strip()}"
        for path in sorted((ROOT / "studies").glob("*.py"))
        if path.name != "commands.py"
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if flag.search(line)
    ]
    assert found == []
