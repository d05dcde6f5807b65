"""Importers of the public instances (CETSP, Behdani, TSP-D), on the shipped files and bad ones.

The shipped files are read where the project keeps them, ``../shared/instances``
next to the repository (never copied in); the tests that need them are skipped
with a message when that folder is absent. Bad files are written to tmp_path.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.errors import InputError
from dessim.importers import (
    DEFAULTS,
    import_scenario,
    minimum_feasible_range,
    read_behdani,
    read_cetsp,
    read_instance,
    read_tspd,
)
from dessim.scenario import load_scenario
from tests.helpers import ROOT

INSTANCES = ROOT.parent / "shared" / "instances"
needs_instances = pytest.mark.skipif(
    not INSTANCES.is_dir(), reason=f"public instances not found at {INSTANCES}"
)

#: (format, file, targets, depot, range from the file or None)
SHIPPED = [
    ("cetsp", "cetsp_3d/kroD100.txt", 99, (2.78, 1.65), 7.798),
    ("cetsp", "cetsp_3d/rat195.txt", 194, (12.7, 29.0), 5.78),
    ("cetsp", "cetsp_2d/bubbles1.txt", 36, (100.0, 100.0), 10.0),
    ("cetsp", "cetsp_2d/concentricCircles1.txt", 16, (100.0, 100.0), 3.0),
    ("behdani", "cetsp_behdani/tp-10-0", 10, (0.0200201, 5.63585), None),
    ("tspd", "tspd/uniform-51-n10.txt", 9, (0.3988941261817107, 0.7256161053999765), None),
    (
        "tspd",
        "tspd/uniform-51-n10-maxradius-40.txt",
        9,
        (0.3988941261817107, 0.7256161053999765),
        20.63492185592182,
    ),
    ("tspd", "tspd/doublecenter-1-n5.txt", 4, (31.72211530938005, -20.383734992809732), None),
]


@needs_instances
@pytest.mark.parametrize(("format_", "name", "count", "depot", "file_range"), SHIPPED)
def test_shipped_instance_reads(
    format_: str, name: str, count: int, depot: tuple[float, float], file_range: float | None
) -> None:
    instance = read_instance(format_, INSTANCES / name)
    assert len(instance.targets) == count
    assert instance.depot == depot
    assert instance.range == file_range
    assert all(z >= 0 for _, _, z in instance.targets)


@needs_instances
@pytest.mark.parametrize(("format_", "name", "count", "depot", "file_range"), SHIPPED)
def test_shipped_instance_imports_via_cli(
    tmp_path: Path,
    format_: str,
    name: str,
    count: int,
    depot: tuple[float, float],
    file_range: float | None,
) -> None:
    out = tmp_path / "scenario.yaml"
    instance = read_instance(format_, INSTANCES / name)
    needed = minimum_feasible_range(instance)
    args = ["import", format_, str(INSTANCES / name), "-o", str(out)]
    if file_range is None or file_range < needed:
        args += ["--range", str(max(needed * 1.1, 2.5))]
    assert main(args) == 0
    scenario = load_scenario(out)
    assert scenario.task_count == count == scenario.carrier.uavs
    assert scenario.carrier.start == depot
    assert scenario.carrier.max_speed == DEFAULTS["carrier"]["max_speed"]
    assert scenario.tasks == instance.targets
    if file_range is not None and file_range >= needed:
        assert scenario.uav.range == file_range
    assert out.read_text().startswith("# Command: `dessim import")


@needs_instances
def test_rat195_radius_too_short_names_targets_and_minimum_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = INSTANCES / "cetsp_3d" / "rat195.txt"
    instance = read_cetsp(path)
    high = [k for k, (_, _, z) in enumerate(instance.targets) if z > 5.78]
    assert main(["import", "cetsp", str(path), "-o", str(tmp_path / "s.yaml")]) == 2
    message = capsys.readouterr().err
    assert message.count("\n") == 1
    assert f"{len(high)} of 194 targets" in message
    assert f"tasks {', '.join(map(str, high))} " in message
    assert "R ≥ 7.9 m" in message
    assert not (tmp_path / "s.yaml").exists()
    scenario, _ = import_scenario("cetsp", path, range_=7.9)
    assert scenario.uav.range == 7.9


@needs_instances
def test_range_and_set_override_the_file(tmp_path: Path) -> None:
    path = INSTANCES / "tspd" / "uniform-51-n10-maxradius-40.txt"
    scenario, comment = import_scenario(
        "tspd", path, range_=12.0, overrides=["carrier.unload=per_uav", "uav.speed=2"]
    )
    assert scenario.uav.range == 12.0
    assert scenario.carrier.unload == "per_uav"
    assert scenario.uav.speed == 2.0
    assert "from the range argument" in comment and "override uav.speed=2" in comment
    default, _ = import_scenario("tspd", path)
    # drone cost 0.5 per distance against the truck's 1.0: twice the carrier's v_max
    assert default.uav.speed == 2 * DEFAULTS["carrier"]["max_speed"]
    assert default.uav.range == pytest.approx(20.63492185592182)


@needs_instances
def test_missing_range_is_asked_for(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = INSTANCES / "cetsp_behdani" / "tp-10-0"
    assert main(["import", "behdani", str(path), "-o", str(tmp_path / "s.yaml")]) == 2
    assert "error: --range: required: " in capsys.readouterr().err


def test_both_depot_comment_styles(tmp_path: Path) -> None:
    colon = tmp_path / "colon.txt"
    colon.write_text("//x y z r d\n1 2 3 5 10\r\n\r\n//Depot: 2.78, 1.65, 0\r\n")
    worded = tmp_path / "worded.txt"
    worded.write_text("4 5 0 3 12\n//Depot is 100, 100, 0\n")
    assert read_cetsp(colon).depot == (2.78, 1.65)
    assert read_cetsp(colon).targets == ((1.0, 2.0, 3.0),)
    assert read_cetsp(worded).depot == (100.0, 100.0)


def _expect_line_error(reader: object, path: Path, text: str, line: int | None, words: str) -> None:
    path.write_text(text)
    with pytest.raises(InputError) as caught:
        reader(path)  # type: ignore[operator]
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    if line is not None:
        assert f"line {line}:" in message
    assert words in message


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("1 2 3 4 5\n1 2 3\n//Depot: 0, 0, 0\n", 2, "expected 5 numbers"),
        ("1 2 3 4 5\n1 2 x 4 5\n//Depot: 0, 0, 0\n", 2, "expected numbers"),
        ("1 2 nan 4 5\n//Depot: 0, 0, 0\n", 1, "expected numbers"),
        ("1 2 -1 4 5\n//Depot: 0, 0, 0\n", 1, "z = -1.0 < 0"),
        ("1 2 3 0 5\n//Depot: 0, 0, 0\n", 1, "radius 0.0 must be positive"),
        ("1 2 3 4 5\n//Depot: 0, 0, 2\n", 2, "on the ground"),
        ("1 2 3 4 5\n2 3 1 4 5\n", None, "no depot comment"),
        ("//only comments\n", None, "no target lines"),
        ("", None, "empty"),
    ],
)
def test_bad_cetsp_files(tmp_path: Path, text: str, line: int | None, words: str) -> None:
    _expect_line_error(read_cetsp, tmp_path / "bad.txt", text, line, words)


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        ("0 0\n1 2\n3\n", 3, "expected 2 numbers"),
        ("0 0\n1 two\n", 2, "expected numbers"),
        ("0 0\n", None, "at least one target"),
    ],
)
def test_bad_behdani_files(tmp_path: Path, text: str, line: int | None, words: str) -> None:
    _expect_line_error(read_behdani, tmp_path / "tp-bad", text, line, words)


TSPD_GOOD = "/*truck*/\n1.0\n/*drone*/\n0.5\n/*nodes*/\n3\n0 0 depot\n1 1 a\n2 2 b\n"


@pytest.mark.parametrize(
    ("text", "line", "words"),
    [
        (TSPD_GOOD.replace("2 2 b\n", "2 2"), 9, "expected `x y name`"),
        (TSPD_GOOD.replace("2 2 b\n", ""), None, "announces 3 nodes, the file has 2"),
        (TSPD_GOOD.replace("2 2 b\n", "2 2 b\n3 3 c\n"), 10, "more than the 3 nodes"),
        (TSPD_GOOD.replace("\n3\n", "\n2.5\n"), 6, "must be an integer"),
        (TSPD_GOOD.replace("0.5", "0"), 4, "must be positive"),
        ("#MAXFLY\n" + TSPD_GOOD, 1, "#MAXFLY needs one positive distance"),
        ("/*truck\n1.0\n", 1, "unterminated"),
        ("/*truck*/\n1.0\n/*drone*/\n0.5\n", None, "truncated at line 4"),
        (TSPD_GOOD.replace("1 1 a", "1 x a"), 8, "expected numbers"),
    ],
)
def test_bad_tspd_files(tmp_path: Path, text: str, line: int | None, words: str) -> None:
    _expect_line_error(read_tspd, tmp_path / "bad.txt", text, line, words)


def test_good_tspd_text_reads(tmp_path: Path) -> None:
    path = tmp_path / "good.txt"
    path.write_text("#MAXFLY 7.5\n" + TSPD_GOOD)
    instance = read_tspd(path)
    assert instance.depot == (0.0, 0.0)
    assert instance.targets == ((1.0, 1.0, 0.0), (2.0, 2.0, 0.0))
    assert instance.range == 7.5
    assert instance.range_origin == "#MAXFLY (line 1)"


@pytest.mark.parametrize("format_", ["cetsp", "behdani", "tspd"])
def test_bad_file_via_cli_exits_2_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], format_: str
) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text({"cetsp": "1 2 3\n", "behdani": "0 0\n1\n", "tspd": "1.0\n0.5\nten\n"}[format_])
    out = tmp_path / "s.yaml"
    assert main(["import", format_, str(bad), "-o", str(out), "--range", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "line" in err and "Traceback" not in err
    assert not out.exists()


def test_cli_refuses_unknown_format_and_bad_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tmp_path / "tp"
    good.write_text("0 0\n3 4\n")
    out = str(tmp_path / "s.yaml")
    assert main(["import", "tsplib", str(good), "-o", out]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert main(["import", "behdani", str(good), "-o", out, "--range", "-1"]) == 2
    assert "--range" in capsys.readouterr().err
    args = ["import", "behdani", str(good), "-o", out, "--range", "2"]
    assert main([*args, "--set", "uav.rnage=3"]) == 2
    assert "uav.rnage: unknown key" in capsys.readouterr().err
    assert main([*args, "--set", "carrier.max_speed=0"]) == 2
    assert "carrier.max_speed" in capsys.readouterr().err
    assert main(args) == 0
    assert math.isclose(load_scenario(out).uav.range, 2.0)
    # a range given by --set alone is enough too
    assert main(["import", "behdani", str(good), "-o", out, "--set", "uav.range=3"]) == 0
    assert math.isclose(load_scenario(out).uav.range, 3.0)


def test_unwritable_output_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = tmp_path / "tp"
    good.write_text("0 0\n3 4\n")
    assert main(["import", "behdani", str(good), "-o", str(tmp_path), "--range", "2"]) == 2
    assert "cannot write the scenario" in capsys.readouterr().err
