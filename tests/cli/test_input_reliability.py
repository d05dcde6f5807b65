"""The reliability issue, input side: each case refused with exit 2 and one line, never exit 1.

Cases 6–17 of the issue: interrupted writes, physical bounds, alias bombs,
duplicate keys, YAML 1.2 numbers, messages, plans for another scenario, terminal
escapes, lenient importers and size.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.cli import main
from tests.helpers import FIG7, fig7_with, write_mcap


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def refused(argv: list[str], capsys: pytest.CaptureFixture[str], *fragments: str) -> str:
    status, _, err = run(argv, capsys)
    assert status == 2, err
    assert "Traceback" not in err and "internal error" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def write_yaml(path: Path, data: Any) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


def plan_file(path: Path, **changes: Any) -> Path:
    data: dict[str, Any] = {
        "scenario": "paper-fig7",
        "planner": "nearest",
        "stops": [{"position": [57.0, 11.0], "tasks": [0, 1, 2, 3, 4, 5]}],
    }
    data.update(changes)
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


# --- case 6: atomic writes --------------------------------------------------------------------


def test_interrupted_trace_leaves_the_old_trace(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    trace = tmp_path / "run.mcap"
    assert (
        run(["simulate", str(FIG7), "--planner", "nearest", "--trace", str(trace)], capsys)[0] == 0
    )
    before = trace.read_bytes()
    layout = (tmp_path / "run.layout.json").read_bytes()  # written beside the trace

    from dessim.trace.writer import TraceWriter

    calls = {"n": 0}
    original = TraceWriter._write_sample

    def failing(self: TraceWriter, sample: Any) -> None:
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        original(self, sample)

    monkeypatch.setattr(TraceWriter, "_write_sample", failing)
    argv = ["simulate", str(FIG7), "--planner", "nearest", "--seed", "3", "--trace", str(trace)]
    assert run(argv, capsys)[0] == 130
    assert trace.read_bytes() == before
    assert (tmp_path / "run.layout.json").read_bytes() == layout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.layout.json", "run.mcap"]


def test_plan_events_render_and_import_write_whole_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "run.mcap"
    plan = tmp_path / "plan.json"
    assert run(["plan", str(FIG7), "--planner", "nearest", "-o", str(plan)], capsys)[0] == 0
    assert json.loads(plan.read_text())["planner"] == "nearest"
    assert run(["simulate", str(FIG7), "--plan", str(plan), "--trace", str(trace)], capsys)[0] == 0
    assert run(["trace", "events", str(trace), "--csv", str(tmp_path / "e.csv")], capsys)[0] == 0
    assert (tmp_path / "e.csv").read_text().startswith("time,kind")
    for picture in ("r.png", "r.gif"):
        argv = ["trace", "render", str(trace), "-o", str(tmp_path / picture), "--frames", "3"]
        assert run(argv, capsys)[0] == 0
    assert (tmp_path / "r.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "r.gif").read_bytes()[:3] == b"GIF"
    instance = tmp_path / "i.txt"
    instance.write_text("0 0\n3 4\n", encoding="utf-8")
    argv = ["import", "behdani", str(instance), "-o", str(tmp_path / "s.yaml"), "--range", "9"]
    assert run(argv, capsys)[0] == 0
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_unwritable_outputs_give_the_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    trace = tmp_path / "run.mcap"
    assert (
        run(["simulate", str(FIG7), "--planner", "nearest", "--trace", str(trace)], capsys)[0] == 0
    )
    line = refused(["trace", "events", str(trace), "--csv", str(tmp_path)], capsys, str(tmp_path))
    assert "None" not in line and "directory" in line
    missing = tmp_path / "no" / "plan.json"
    line = refused(["plan", str(FIG7), "-o", str(missing)], capsys, "does not exist")


# --- case 7: physical bounds ------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"tasks": [[1e200, 0, 1]] * 6}, "tasks[0]"),
        ({"tasks": [[0, 0, 1e300]] * 6}, "tasks[0]"),
        ({"carrier__start": [1e308, 0]}, "carrier.start[0]"),
        ({"carrier__max_speed": 1e200}, "carrier.max_speed"),
        ({"carrier__turn_rate": 1e-300}, "carrier.turn_rate"),
        ({"carrier__acceleration": 5e-324}, "carrier.acceleration"),
        ({"carrier__unload_time": 1e300}, "carrier.unload_time"),
        ({"uav__speed": 1e308}, "uav.speed"),
        ({"uav__range": 1e300}, "uav.range"),
        ({"carrier__uavs": 10**400}, "carrier.uavs"),
    ],
)
def test_values_beyond_the_bounds_are_refused(
    changes: dict[str, Any], field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_yaml(tmp_path / "s.yaml", fig7_with(**changes))
    for command in (["validate"], ["plan", "--planner", "tsp"]):
        refused([command[0], str(path), *command[1:]], capsys, f"{path}: {field}:")


def test_plan_positions_beyond_the_bounds(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = plan_file(tmp_path / "p.json", stops=[{"position": [1e300, 0], "tasks": [0]}])
    refused(["simulate", str(FIG7), "--plan", str(plan)], capsys, f"{plan}: stops[0].position[0]")


@pytest.mark.parametrize(("dist", "cv"), [("gamma", 1e-300), ("lognormal", 1e200)])
def test_noise_cv_bounds(
    dist: str, cv: float, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    noise = write_yaml(tmp_path / "n.yaml", {"uav_speed": {"dist": dist, "cv": cv}})
    argv = ["simulate", str(FIG7), "--planner", "nearest", "--noise", str(noise)]
    refused(argv, capsys, f"{noise}: uav_speed", "between 1e-06 and 10")


@pytest.mark.parametrize("seed", ["-1", str(2**63), "x"])
def test_bad_seeds(seed: str, capsys: pytest.CaptureFixture[str]) -> None:
    refused(["simulate", str(FIG7), "--planner", "nearest", f"--seed={seed}"], capsys, "--seed")


def test_largest_seed_is_accepted(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", str(FIG7), "--planner", "nearest", f"--seed={2**63 - 1}"]
    assert run(argv, capsys)[0] == 0


@pytest.mark.parametrize("dpi", ["0", "-5", "100000"])
def test_bad_dpi(dpi: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trace = tmp_path / "run.mcap"
    assert (
        run(["simulate", str(FIG7), "--planner", "nearest", "--trace", str(trace)], capsys)[0] == 0
    )
    argv = ["trace", "render", str(trace), "-o", str(tmp_path / "x.png"), f"--dpi={dpi}"]
    refused(argv, capsys, "--dpi: must be 10–1000")


@pytest.mark.parametrize("rate", ["1e-300", "1e300"])
def test_bad_trace_rates(rate: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["simulate", str(FIG7), "--planner", "nearest", "--trace", str(tmp_path / "t.mcap")]
    refused([*argv, "--trace-rate", rate], capsys, "--trace-rate")
    assert not list(tmp_path.iterdir())


def test_deep_nesting(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    deep = "[" * 100_000 + "]" * 100_000
    scenario = tmp_path / "s.yaml"
    scenario.write_text(FIG7.read_text() + f"extra: {deep}\n", encoding="utf-8")
    refused(["validate", str(scenario)], capsys, str(scenario), "nested more than 64")
    plan = tmp_path / "p.json"
    plan.write_text('{"params": ' + deep + "}", encoding="utf-8")
    refused(["validate", str(plan)], capsys, str(plan), "nested")
    refused(["simulate", str(FIG7), "--set", f"uav.range={deep}"], capsys, "--set", "nested")


# --- case 8: alias bombs ----------------------------------------------------------------------


def _bomb() -> str:
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for level, name in enumerate("bcdefghi"):
        previous = "abcdefghi"[level]
        lines.append(f"{name}: &{name} [" + ",".join([f"*{previous}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "bomb.yaml"
    path.write_text(_bomb(), encoding="utf-8")
    assert len(path.read_bytes()) <= 501
    refused(["validate", str(path)], capsys, str(path), "aliases are expanded")


# --- case 11: duplicate keys ------------------------------------------------------------------


def test_duplicate_yaml_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = FIG7.read_text()
    top = tmp_path / "top.yaml"
    top.write_text(text + "name: other\n", encoding="utf-8")
    first = next(n for n, line in enumerate(text.splitlines(), 1) if line.startswith("name:"))
    last = len(text.splitlines()) + 1
    refused(["validate", str(top)], capsys, f"duplicate key 'name' (lines {first} and {last})")
    nested = tmp_path / "nested.yaml"
    nested.write_text(text.replace("  speed: 1.0\n", "  speed: 1.0\n  speed: 2.0\n"), "utf-8")
    refused(["validate", str(nested)], capsys, str(nested), "duplicate key 'speed' (lines")


def test_duplicate_json_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan = tmp_path / "p.json"
    plan.write_text(
        '{"scenario": "paper-fig7",\n "planner": "a",\n "planner": "b",\n'
        ' "stops": [{"position": [1, 2], "tasks": [0, 1, 2, 3, 4, 5]}]}\n',
        encoding="utf-8",
    )
    refused(["validate", str(plan)], capsys, f"{plan}: duplicate key 'planner' (lines 2 and 3)")


def test_maxfly_twice(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "d.txt"
    path.write_text("#MAXFLY 30\n#MAXFLY 40\n1\n2\n2\n0 0 depot\n5 5 a\n", encoding="utf-8")
    argv = ["import", "tspd", str(path), "-o", str(tmp_path / "s.yaml")]
    refused(argv, capsys, str(path), "#MAXFLY given twice (lines 1 and 2)")


# --- case 12: YAML 1.2 numbers ----------------------------------------------------------------


@pytest.mark.parametrize("pure_python", [False, True])
def test_yaml12_floats_in_files(pure_python: bool) -> None:
    from dessim.boundary import load_yaml_text

    data = load_yaml_text(
        "a: [1e3, 1e308, 5e-324, 2.5E3, -1e-3, 7, .5]", "x", pure_python=pure_python
    )
    assert data == {"a": [1000.0, 1e308, 5e-324, 2500.0, -0.001, 7, 0.5]}
    assert isinstance(data["a"][5], int)


def test_yaml12_floats_through_the_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(FIG7.read_text().replace("range: 7.0", "range: 1e1"), encoding="utf-8")
    assert run(["validate", str(path)], capsys)[0] == 0
    argv = ["simulate", str(FIG7), "--planner", "nearest", "--set", "uav.range=1.5e1", "--json"]
    status, out, _ = run(argv, capsys)
    assert status == 0 and json.loads(out)["success"]
    refused(["simulate", str(FIG7), "--set", "uav.range=.inf"], capsys, "uav.range")


def test_c_and_pure_loaders_agree() -> None:
    from dessim.boundary import load_yaml_text
    from dessim.errors import InputError

    texts = [FIG7.read_text(), "a: 1\na: 2\n", _bomb(), "x: [" * 70 + "]" * 70, "a: *b\n", "- 1e3"]
    for text in texts:
        results = []
        for pure in (False, True):
            try:
                results.append(("ok", load_yaml_text(text, "f", pure_python=pure)))
            except InputError as error:
                results.append(("error", str(error).split(" at line")[0]))
        assert results[0] == results[1], text[:40]


# --- cases 13–15: messages, plans for another scenario, escapes -------------------------------


def test_plan_for_another_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan = plan_file(tmp_path / "p.json", scenario="paper-fig3")
    refused(
        ["simulate", str(FIG7), "--plan", str(plan)], capsys, f"{plan}: scenario:", "paper-fig3"
    )
    argv = ["simulate", str(FIG7), "--plan", str(plan), "--allow-other-scenario"]
    status, _, err = run(argv, capsys)
    assert status == 0 and "warning:" in err and "paper-fig3" in err
    same = plan_file(tmp_path / "same.json")
    assert run(["simulate", str(FIG7), "--plan", str(same), "--set", "uav.range=9"], capsys)[0] == 0


def test_control_characters_are_not_printed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A name with terminal escapes is refused (issue 23: printable names only), and the
    refusal shows them escaped; trace metadata: test_no_raw_carriage_return_reaches_…"""
    scenario = write_yaml(tmp_path / "s.yaml", fig7_with(name="evil\x1b[2J\x07\u202e"))
    status, out, err = run(["validate", str(scenario)], capsys)
    assert status == 2
    assert "\x1b" not in out + err and "\x07" not in err and "\u202e" not in err
    assert "must hold printable characters only" in err


def test_not_an_mcap_file_says_why(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mcap.writer import MCAP0_MAGIC

    path = tmp_path / "magic.mcap"
    path.write_bytes(MCAP0_MAGIC)
    line = refused(["trace", "info", str(path)], capsys, str(path))
    assert "()" not in line


# --- case 16: lenient importers ---------------------------------------------------------------


@pytest.mark.parametrize("number", ["2_9.95", "١٢", "nan", "inf", "1e400"])
def test_importers_take_plain_numbers_only(
    number: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "b.txt"
    path.write_text(f"0 0\n{number} 4\n", encoding="utf-8")
    argv = ["import", "behdani", str(path), "-o", str(tmp_path / "s.yaml"), "--range", "9"]
    refused(argv, capsys, str(path))
    assert not (tmp_path / "s.yaml").exists()


# --- case 17: size ----------------------------------------------------------------------------


@pytest.mark.slow  # PyYAML builds the 1,000,001 tasks before the count is checked: ~30 s
def test_too_many_tasks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from dessim.scenario import MAX_TASKS

    data = fig7_with(tasks=[[0, 0, 1]] * (MAX_TASKS + 1))
    del data["carrier"]["uavs"]
    path = tmp_path / "big.yaml"
    path.write_text(json.dumps(data), encoding="utf-8")  # JSON is YAML, and quick to write
    refused(["validate", str(path)], capsys, f"{path}: tasks:", "more than the limit")


@pytest.mark.slow
def test_100k_tasks_validate(tmp_path: Path) -> None:
    import random

    from dessim.scenario import load_scenario

    rng = random.Random(1)
    data = fig7_with(
        tasks=[[rng.uniform(0, 1e4), rng.uniform(0, 1e4), 3.0] for _ in range(100_000)]
    )
    del data["carrier"]["uavs"]
    path = tmp_path / "big.yaml"
    path.write_text(json.dumps(data), encoding="utf-8")  # JSON is YAML, and quick to write
    scenario = load_scenario(path)
    assert scenario.task_count == 100_000


# --- issue 23 ---------------------------------------------------------------------------------


@pytest.mark.parametrize("command", ["validate", "simulate", "plan"])
def test_a_device_is_read_no_further_than_the_limit(command: str) -> None:
    """Case 7: /dev/zero reports size 0; at most the limit + 1 bytes are read. In a child
    process with 2 GB of address space, so that a regression fails instead of eating the
    machine's memory."""
    import resource
    import subprocess
    import sys

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))

    done = subprocess.run(
        [sys.executable, "-m", "dessim", command, "/dev/zero"],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=limit,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0] == "error: /dev/zero: holds more than the limit of 268,435,456 bytes"


@pytest.mark.parametrize(
    ("generate", "fragment"),
    [
        ("seeds: 1000000000", "more than 2000 instances"),
        ("seeds: 100000000", "more than 2000 instances"),
        ("seeds: [-1]", "scenarios.generate.seeds: a seed is 0"),
        ("seeds: [18446744073709551616]", "scenarios.generate.seeds: a seed is 0"),
        ("seeds: 2, size: .inf", "scenarios.generate.size: must be a number of metres"),
        ("seeds: 2, height: 1e300", "scenarios.generate.height: must be a number of metres"),
    ],
)
def test_generated_instance_counts_are_checked_before_anything_is_built(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], generate: str, fragment: str
) -> None:
    """Case 8: counts and seeds checked first (a billion seeds used to hang)."""
    study = tmp_path / "g.yaml"
    study.write_text(
        f"name: g\nscenarios: {{generate: {{tasks: 5, {generate}}}}}\n"
        "planners: [nearest]\nreplications: 2\n"
    )
    refused(["validate", str(study)], capsys, str(study), fragment)


def _fig7_text_with_first_task(task: str) -> str:
    lines = FIG7.read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("tasks:")) + 1
    lines[first] = f"  - {task}"
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("task", "x"), [("[010, 5, 1]", 10.0), ("[0o10, 5, 1]", 8.0), ("[0x10, 5, 1]", 16.0)]
)
def test_yaml_numbers_follow_the_1_2_core_schema(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], task: str, x: float
) -> None:
    """Case 14: 010 is ten (YAML 1.1: octal 8); 0o10 is the octal spelling."""
    from dessim.scenario import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(_fig7_text_with_first_task(task))
    assert load_scenario(path).tasks[0][0] == x


@pytest.mark.parametrize("task", ["[1:30, 5, 1]", "[1_0, 5, 1]", "[yes, 5, 1]", "[on, 5, 1]"])
def test_yaml_1_1_spellings_are_strings_and_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], task: str
) -> None:
    """Case 14: sexagesimal 1:30 (YAML 1.1: 90), 1_0, yes and on are strings here."""
    path = tmp_path / "s.yaml"
    path.write_text(_fig7_text_with_first_task(task))
    refused(["validate", str(path)], capsys, str(path), "tasks[0]")


def test_yaml_booleans_are_only_true_and_false(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = yaml.safe_load(FIG7.read_text())
    for spelling in ("yes", "on", "y"):
        text = yaml.safe_dump(data).replace("uavs: 6", f"uavs: 6\n  return_to_start: {spelling}")
        path = write_text(tmp_path / f"{spelling}.yaml", text)
        refused(["validate", str(path)], capsys, "carrier.return_to_start", "valid boolean")
    text = yaml.safe_dump(data).replace("uavs: 6", "uavs: 6\n  return_to_start: true")
    assert run(["validate", str(write_text(tmp_path / "t.yaml", text))], capsys)[0] == 0


def write_text(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_a_trace_with_two_scenario_attachments_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Case 15: extract used to write the last one silently."""
    scenarios = (("scenario.yaml", FIG7.read_bytes()), ("scenario.yaml", b"name: other\n"))
    path = write_mcap(tmp_path / "two.mcap", scenarios)
    out = tmp_path / "s.yaml"
    refused(
        ["trace", "extract", str(path), "--scenario", str(out)],
        capsys,
        str(path),
        "two attachments named 'scenario.yaml'",
    )
    assert not out.exists()


def test_a_scenario_name_with_a_carriage_return_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Case 17: names are printable characters only."""
    for name in ("a\rb", "a\u202eb", "tab\there"):
        path = write_yaml(tmp_path / "s.yaml", fig7_with(name=name))
        refused(["validate", str(path)], capsys, "name: must hold printable characters only")


def test_no_raw_carriage_return_reaches_the_terminal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Case 17: trace metadata printed by trace info --full is sanitised, \\r included."""
    metadata = {"run": {"note": "hidden\rshown", "other": "x\x1b[2Ky"}}
    path = write_mcap(tmp_path / "m.mcap", metadata=metadata, library="evil\rlibrary")
    status, out, err = run(["trace", "info", str(path), "--full"], capsys)
    assert status == 0, err
    assert "\r" not in out and "\x1b" not in out
    assert "hidden\\rshown" in out and "evil\\rlibrary" in out


@pytest.mark.parametrize("name", ["plan.JSON", "plan.plan", "plan"])
def test_validate_tells_a_plan_by_its_content(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    """Case 20: a plan not named *.json used to be checked as a study."""
    path = plan_file(tmp_path / name)
    status, out, err = run(["validate", str(path)], capsys)
    assert status == 0, err
    assert out.strip() == f"{path}: valid plan (nearest, 1 stops, 6 tasks)"


def test_validate_tells_a_scenario_missing_its_carrier_from_a_noise_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = write_yaml(tmp_path / "u.yaml", {"uav": {"speed": 1.0, "range": 7.0}})
    refused(["validate", str(path)], capsys, f"{path}: carrier: missing required key")
    unknown = write_yaml(tmp_path / "f.yaml", {"foo": 1})
    refused(["validate", str(unknown)], capsys, "cannot tell what kind of file", "--kind")
    noise = write_yaml(tmp_path / "n.yaml", {"uav_speed": {"dist": "lognormal", "cv": 0.1}})
    refused(["validate", "--kind", "scenario", str(noise)], capsys, "missing required key")
    status, out, _ = run(["validate", "--kind", "noise", str(noise)], capsys)
    assert status == 0 and "valid noise file" in out


def test_a_set_of_a_whole_section_names_no_internal_class(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Case 20: --set carrier= used to say "instance of CarrierModel"."""
    for assignment in ("carrier=", "carrier=3", "uav=x"):
        line = refused(["plan", str(FIG7), "--set", assignment], capsys, "must be a mapping")
        assert "Model" not in line


def test_an_empty_instance_list_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Case 20: scenarios: [] is not "every optional source is absent"."""
    study = tmp_path / "g.yaml"
    study.write_text("name: g\nscenarios: []\nplanners: [nearest]\nreplications: 2\n")
    refused(["validate", str(study)], capsys, "scenarios: is an empty list")


number_text = st.one_of(
    st.integers(-(10**20), 10**20).map(str),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.sampled_from(["1e3", "-2.5E-3", "0", "-0", "1.", "010", ".5", "1_0", "0x1", "nan", "-0.0"]),
)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    tasks=st.lists(st.tuples(number_text, number_text, number_text), min_size=1, max_size=5),
    indent=st.sampled_from(["", "  ", "    "]),
    after=st.sampled_from(["", "mission: deliver\n", "tasks: []\n", "# end\n"]),
)
def test_the_fast_paths_read_what_pyyaml_reads(
    tasks: list[tuple[str, str, str]], indent: str, after: str
) -> None:
    """Case 12: the task-block and JSON fast paths of parse_yaml_mapping give the values
    (and types) PyYAML gives with the core schema, or the same refusal."""
    from dessim.boundary import load_yaml_text, parse_yaml_mapping
    from dessim.errors import InputError

    lines = "".join(f"{indent}- [{x}, {y}, {z}]\n" for x, y, z in tasks)
    text = f"name: fast\ntasks:\n{lines}{after}"
    rows = ", ".join(f"[{x}, {y}, {z}]" for x, y, z in tasks)
    as_json = f'{{"name": "fast", "tasks": [{rows}]}}'  # raw tokens: JSON or only YAML
    for document in (text, as_json):
        try:
            expected: Any = load_yaml_text(document, "f")
        except InputError as error:
            expected = str(error)
        try:
            got: Any = parse_yaml_mapping(document, "f")
        except InputError as error:
            got = str(error)
        assert repr(got) == repr(expected), document
