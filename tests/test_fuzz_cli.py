"""Fuzzing the command line: whatever the files and arguments, dessim exits 0 or 2.

Hypothesis builds scenario, plan, noise and instance files across the whole float
range (1e308, 5e-324, -0.0, nan/inf spellings, huge integers) and malformed
structures (wrong types, missing, extra and duplicate keys, deep nesting,
unicode), damages a good trace, and runs ``validate``, ``plan``, ``simulate``
(``--plan``, ``--noise``, ``--seed``, ``--trace``), ``import`` and ``trace
info | events | render`` through :func:`dessim.cli.main`. Every exit must be 0 or
2 (never 1, an internal error), with no traceback on stderr. Every command that
writes a file is also given hostile output paths (an input, links to an input, to
another file and to nothing, a folder, a FIFO, a null device, a 0600 file, a
missing folder): inputs, link targets and special files must not change.

``DESSIM_FUZZ_EXAMPLES`` sets the number of examples (default 30, well under a
minute); a long local run: ``DESSIM_FUZZ_EXAMPLES=20000 timeout 900 pytest
tests/test_fuzz_cli.py``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import select
import stat
import tempfile
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dessim.cli import main
from tests.helpers import FIG7, entries

EXAMPLES = int(os.environ.get("DESSIM_FUZZ_EXAMPLES", "30"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=EXAMPLES <= 30,
    suppress_health_check=list(HealthCheck),
)

#: Numbers across the whole float range, and spellings YAML may or may not read as numbers.
numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e308, -1e308, 5e-324, -0.0, 0.0, 1e200, 1e-300, 1e7, 1e5, 1e-6, 65536.0]),
    st.integers(-(10**30), 10**30),
    st.sampled_from([10**400, -(10**400), 2**63, -1, 0, 1, 7]),
)
spellings = st.sampled_from(
    [".inf", "-.inf", ".nan", "nan", "inf", "1e3", "1e308", "5e-324", "1_000", "0x10", "١٢",
     "2_9.95", "-0.0", "1e999", "12:30", "~", "[]", "{}", "'x'", "\x1b[31mred", "é"]
)  # fmt: skip
junk = st.one_of(
    numbers,
    st.text(max_size=12),
    st.booleans(),
    st.none(),
    st.lists(numbers, max_size=4),
    st.dictionaries(st.text(max_size=5), numbers, max_size=3),
)

BASE: dict[str, Any] = yaml.safe_load(FIG7.read_text())
NOISE: dict[str, Any] = {"uav_speed": {"dist": "lognormal", "cv": 0.1}}


def _paths(data: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    found = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            found += _paths(value, (*prefix, index))
    return found


@st.composite
def mutated(draw: st.DrawFn, base: Any) -> Any:
    """``base`` with a few values replaced, deleted or added."""
    data = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(0, 3))):
        paths = _paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        action = draw(st.sampled_from(["set", "set", "delete", "extra"]))
        if action == "set":
            parent[path[-1]] = draw(junk)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(st.text(max_size=6))] = draw(junk)
        else:
            parent.append(draw(junk))
    return data


@st.composite
def yaml_text(draw: st.DrawFn, base: Any) -> str:
    """A YAML file: a mutated ``base``, then perhaps damaged as text."""
    text = yaml.safe_dump(draw(mutated(base)), sort_keys=False, allow_unicode=True)
    lines = text.splitlines()
    kind = draw(
        st.sampled_from(["plain", "plain", "spelling", "duplicate", "deep", "alias", "cut"])
    )
    if kind == "spelling" and lines:
        index = draw(st.integers(0, len(lines) - 1))
        head = lines[index].rsplit(" ", 1)[0]
        lines[index] = f"{head} {draw(spellings)}"
    elif kind == "duplicate" and lines:
        lines.append(lines[draw(st.integers(0, len(lines) - 1))])
    elif kind == "deep":
        depth = draw(st.sampled_from([70, 1200, 100_000]))
        lines.append("deep: " + "[" * depth + "]" * depth)
    elif kind == "alias":
        lines += ["a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1]"] + [
            f"a{n}: &a{n} [" + ", ".join([f"*a{n - 1}" if n > 1 else "*a"] * 9) + "]"
            for n in range(1, 9)
        ]
    elif kind == "cut":
        text = "\n".join(lines)
        return text[: draw(st.integers(0, len(text)))]
    return "\n".join(lines) + "\n"


def plan_data() -> dict[str, Any]:
    return {
        "scenario": "paper-fig7",
        "planner": "nearest",
        "params": {},
        "stops": [{"position": [57.0, 11.0], "tasks": [0, 1, 2, 3, 4, 5]}],
        "predicted": {"makespan": 1.0, "carrier_distance": 1.0},
        "stats": {},
    }


@st.composite
def json_text(draw: st.DrawFn) -> str:
    text = json.dumps(draw(mutated(plan_data())), indent=1, allow_nan=True)
    kind = draw(st.sampled_from(["plain", "plain", "duplicate", "deep", "number", "cut"]))
    if kind == "duplicate":
        text = text.replace('"planner"', '"scenario": "x", "planner"', 1)
    elif kind == "deep":
        depth = draw(st.sampled_from([70, 100_000]))
        text = text.replace('"params": {}', '"params": ' + "[" * depth + "]" * depth, 1)
    elif kind == "number":
        number = draw(st.sampled_from(["1e400", "-1e400", "NaN", "Infinity", "1" * 5000, "5e-324"]))
        text = text.replace("57.0", number, 1)
    elif kind == "cut":
        text = text[: draw(st.integers(0, len(text)))]
    return text


@st.composite
def instance_text(draw: st.DrawFn) -> tuple[str, str]:
    fmt = draw(st.sampled_from(["cetsp", "behdani", "tspd"]))
    number = st.one_of(
        st.sampled_from(["1", "0", "-3", "2_9.95", "١٢", "1e308", "5e-324", "nan", "1e400", "7.5"]),
        st.floats(allow_nan=False, allow_infinity=False).map(repr),
    )
    rows = draw(st.integers(1, 4))
    if fmt == "cetsp":
        lines = ["//Depot: 0, 0, 0"] + [
            " ".join(draw(number) for _ in range(5)) for _ in range(rows)
        ]
    elif fmt == "behdani":
        lines = [" ".join(draw(number) for _ in range(2)) for _ in range(rows + 1)]
    else:
        lines = [f"#MAXFLY {draw(number)}", draw(number), draw(number), str(rows + 1)] + [
            f"{draw(number)} {draw(number)} n{i}" for i in range(rows + 1)
        ]
        if draw(st.booleans()):
            lines.insert(1, "#MAXFLY 30")
    return fmt, "\n".join(lines) + "\n"


def run(argv: list[str]) -> tuple[int, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(argv)
    return status, err.getvalue()


def check(argv: list[str]) -> None:
    status, err = run(argv)
    assert status in (0, 2), f"dessim {argv} exited {status}: {err}"
    assert "Traceback" not in err and "internal error" not in err, err
    if status == 2:
        lines = [line for line in err.splitlines() if line.startswith("error: ")]
        assert len(lines) == 1, err


@pytest.fixture(scope="module")
def good_trace(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("trace") / "good.mcap"
    assert run(["simulate", str(FIG7), "--planner", "nearest", "--trace", str(path)])[0] == 0
    return path.read_bytes()


def _damage(data: bytes, rng: random.Random) -> bytes:
    data = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        kind = rng.random()
        if kind < 0.5 and data:
            data[rng.randrange(len(data))] = rng.randrange(256)
        elif kind < 0.8:
            data = data[: rng.randrange(len(data) + 1)]
        else:
            at = rng.randrange(len(data) + 1)
            data[at:at] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 16)))
    return bytes(data)


seeds = st.one_of(st.integers(-(2**70), 2**70), st.sampled_from(["x", "1e3", "-0", "0x10"]))


@FUZZ
@given(
    scenario=yaml_text(BASE),
    noise=yaml_text(NOISE),
    plan=json_text(),
    seed=seeds,
    rate=st.sampled_from(["10", "0", "1e-300", "1e300", "nan"]),
    command=st.sampled_from(["validate", "plan", "simulate", "simulate-plan"]),
)
def test_mission_commands_exit_0_or_2(
    scenario: str, noise: str, plan: str, seed: Any, rate: str, command: str
) -> None:
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        (here / "s.yaml").write_text(scenario, encoding="utf-8")
        (here / "n.yaml").write_text(noise, encoding="utf-8")
        (here / "p.json").write_text(plan, encoding="utf-8")
        files = [str(here / name) for name in ("s.yaml", "n.yaml", "p.json")]
        if command == "validate":
            for name in files:
                check(["validate", name])
        elif command == "plan":
            check(["plan", files[0], "--planner", "nearest", "-o", str(here / "out.json")])
        elif command == "simulate":
            check(
                [
                    "simulate",
                    files[0],
                    "--planner",
                    "nearest",
                    "--noise",
                    files[1],
                    "--seed",
                    str(seed),
                    "--trace",
                    str(here / "t.mcap"),
                    "--trace-rate",
                    rate,
                ]
            )
        else:
            check(
                [
                    "simulate",
                    str(FIG7),
                    "--plan",
                    files[2],
                    "--noise",
                    files[1],
                    "--seed",
                    str(seed),
                    "--allow-other-scenario",
                ]
            )


@FUZZ
@given(instance=instance_text(), range_=st.sampled_from([None, "30", "1e308", "5e-324", "-1"]))
def test_import_exits_0_or_2(instance: tuple[str, str], range_: str | None) -> None:
    fmt, text = instance
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        (here / "i.txt").write_text(text, encoding="utf-8")
        argv = ["import", fmt, str(here / "i.txt"), "-o", str(here / "s.yaml")]
        if range_ is not None:
            argv += [f"--range={range_}"]
        check(argv)


@FUZZ
@given(
    seed=st.integers(0, 2**32),
    command=st.sampled_from(["info", "events", "render"]),
    dpi=st.sampled_from(["20", "0", "-5", "100000"]),
)
def test_damaged_traces_exit_0_or_2(good_trace: bytes, seed: int, command: str, dpi: str) -> None:
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        path = here / "t.mcap"
        path.write_bytes(_damage(good_trace, random.Random(seed)))
        if command == "info":
            check(["trace", "info", str(path), "--full"])
        elif command == "events":
            check(["trace", "events", str(path), "--csv", str(here / "e.csv")])
        else:
            check(["trace", "render", str(path), "-o", str(here / "r.png"), "--dpi", dpi])


#: Commands that write a file, with the placeholder ``{out}`` for the output path.
WRITERS = {
    "plan": ["plan", "{s}", "--planner", "nearest", "-o", "{out}"],
    "plot": ["plan", "{s}", "--planner", "nearest", "--plot", "{out}"],
    "simulate": ["simulate", "{s}", "--planner", "nearest", "--trace", "{out}"],
    "events": ["trace", "events", "{t}", "--csv", "{out}"],
    "layout": ["trace", "layout", "{t}", "-o", "{out}"],
    "extract": ["trace", "extract", "{t}", "--scenario", "{out}"],
    "import": ["import", "cetsp", "{i}", "-o", "{out}"],
}
OUTPUTS = ["input", "input-link", "other-link", "dangling-link", "folder", "fifo", "null",
           "private", "missing-folder", "fresh"]  # fmt: skip


def _drain(path: Path) -> Callable[[], None]:
    """Read a FIFO in a thread until the writer closes it; returns the stop function."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)  # a reader, so a writer's open returns
    stop = threading.Event()

    def read() -> None:
        while not stop.is_set():
            ready, _, _ = select.select([fd], [], [], 0.05)
            if ready:
                with contextlib.suppress(BlockingIOError):
                    os.read(fd, 65536)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()

    def close() -> None:
        stop.set()
        thread.join()
        os.close(fd)

    return close


@pytest.mark.parametrize("output", OUTPUTS)
@pytest.mark.parametrize("command", sorted(WRITERS))
def test_outputs_never_destroy_inputs_or_special_files(
    good_trace: bytes, command: str, output: str
) -> None:
    """Whatever the output path is, the command exits 0 or 2; inputs, link targets and
    special files are unchanged but for a written FIFO or device, which stay what they are."""
    with tempfile.TemporaryDirectory() as folder:
        here = Path(folder)
        inputs = {"s": here / "s.yaml", "t": here / "t.mcap", "i": here / "i.txt"}
        inputs["s"].write_bytes(FIG7.read_bytes())
        inputs["t"].write_bytes(good_trace)
        inputs["i"].write_text("//Depot: 0, 0, 0\n10 0 0 5 1\n0 10 0 5 1\n")
        (here / "mine.txt").write_text("someone else's\n")
        words = WRITERS[command]
        first_input = next(w for w in words if w in ("{s}", "{t}", "{i}"))[1:-1]
        out = here / "out"
        stop: Callable[[], None] | None = None
        if output == "input":
            out = inputs[first_input]
        elif output == "input-link":
            out.symlink_to(inputs[first_input].name)
        elif output == "other-link":
            out.symlink_to("mine.txt")
        elif output == "dangling-link":
            out.symlink_to("nowhere.txt")
        elif output == "folder":
            out.mkdir()
        elif output == "fifo":
            os.mkfifo(out)
            stop = _drain(out)
        elif output == "null":  # a node of its own: a regression replaces it, not /dev/null
            try:
                os.mknod(out, stat.S_IFCHR | 0o666, os.makedev(1, 3))
            except PermissionError:
                pytest.skip("creating a device node needs root")
        elif output == "private":
            out.write_text("old\n")
            os.chmod(out, 0o600)
        elif output == "missing-folder":
            out = here / "no" / "out"
        before = entries(here)
        argv = [word.format(out=out, **{k: str(v) for k, v in inputs.items()}) for word in words]
        try:
            check(argv)
        finally:
            if stop is not None:
                stop()
        after = entries(here)
        changed = {
            name for name in before.keys() | after.keys() if before.get(name) != after.get(name)
        }
        allowed = (
            {"out", "t.layout.json", "out.layout.json"} if output in ("fresh", "private") else set()
        )
        assert changed <= allowed, (argv, changed)
        if output == "private" and "out" in changed:
            assert stat.S_IMODE(os.lstat(out).st_mode) == 0o600
