"""Reliability of studies on hostile or extreme input: every case is bad input (exit 2, one
``error: …`` line, nothing written), or runs; none crashes, hangs, leaks processes or
reaches a scheduler the caller did not confirm.

Seeds and sizes are bounded when the file is read; an alias bomb is refused before it is
ever expanded and values in messages are cut (``dessim.errors.short_repr``); the tasks of
a study are made as the workers take them; pool workers die with the study process; a
study file's ``executor:`` address needs ``allow_remote``; and Dask traces land in the
results folder resolved by the client.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from dessim.cli import main
from dessim.errors import InputError, short_repr
from studies.executors import LocalPoolExecutor
from studies.grid import iter_chunks
from studies.runner import run_study
from studies.spec import MAX_REPLICATIONS, MAX_SEED, _axis_values, load_study
from tests.helpers import FIG7

BASE = f"""
name: tiny
scenario: {FIG7}
planners: [nearest]
replications: 2
"""


def write(tmp_path: Path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    status = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    return status, err


def assert_bad_input(status: int, err: list[str], *needles: str) -> None:
    assert status == 2, err
    assert len(err) == 1 and err[0].startswith("error: "), err
    for needle in needles:
        assert needle in err[0], err


def bomb(levels: int = 9) -> str:
    """A YAML list whose full expansion holds 9**levels strings (a 'billion laughs')."""
    anchors = ["&a0 [x,x,x,x,x,x,x,x,x]"]
    for level in range(1, levels + 1):
        anchors.append(f"&a{level} [" + ",".join([f"*a{level - 1}"] * 9) + "]")
    return "[" + ",".join(anchors) + "]"


# 1. seeds and sizes -------------------------------------------------------------------


@pytest.mark.parametrize("seed", [2**63, 2**64 + 5, 10**400])
def test_a_seed_past_64_bits_is_refused_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], seed: int
) -> None:
    study = write(tmp_path, BASE + f"seed: {seed}\n")
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out), "--workers", "1"], capsys)
    assert_bad_input(status, err, f"{study}: seed: must be at most 2**63 - 1")
    assert len(err[0]) < 500
    assert not out.exists()
    with pytest.raises(InputError) as caught:
        run_study(study, tmp_path / "lib", progress=False)
    assert caught.value.path == ("seed",)
    assert not (tmp_path / "lib").exists()


def test_the_largest_seed_runs(tmp_path: Path) -> None:
    study = write(tmp_path, BASE + f"seed: {MAX_SEED}\n")
    run = run_study(study, tmp_path / "out", workers=1, report=False, progress=False)
    assert run.runs == 2


@pytest.mark.parametrize(
    "replications", [MAX_REPLICATIONS + 1, 10**18, 1000000000000000000, 10**400]
)
def test_too_many_replications_are_refused_at_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], replications: int
) -> None:
    study = write(tmp_path, BASE.replace("replications: 2", f"replications: {replications}"))
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out), "--workers", "1"], capsys)
    assert_bad_input(status, err, "replications: at most 10000000 per cell and planner")
    assert not out.exists()


def test_too_many_runs_in_all_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = BASE.replace("replications: 2", f"replications: {MAX_REPLICATIONS}")
    study = write(
        tmp_path, text + "sweep: {uav.range: [7, 10, 15, 20, 25, 30, 35, 40, 45, 50, 55]}\n"
    )
    status, err = run_cli(["validate", str(study)], capsys)
    assert_bad_input(status, err, "replications:", "runs, more than a study may have")


def test_a_sweep_of_too_many_cells_is_refused_before_it_is_built(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    axes = "sweep:\n" + "".join(
        f"  {path}: [{', '.join(str(v) for v in range(10))}]\n"
        for path in (
            "uav.range",
            "uav.speed",
            "carrier.max_speed",
            "carrier.unload_time",
            "params.margin",
        )
    )
    study = write(tmp_path, BASE + axes)
    status, err = run_cli(["validate", str(study)], capsys)
    assert_bad_input(status, err, "sweep: 100000 cells × planners is more than a study may have")


def test_tasks_are_taken_from_the_study_as_the_workers_need_them() -> None:
    pulled = []

    def tasks() -> Iterator[int]:
        for number in range(10**9):
            pulled.append(number)
            yield number

    pool = LocalPoolExecutor(2)
    try:
        results = pool.run(abs, tasks())
        assert next(results) in range(4)
        assert len(pulled) <= 2 * (2 * 2)  # a window refilled once, not a billion futures
        results.close()
    finally:
        pool.close()
    chunks = iter_chunks(((0, block) for block in range(10**9)), 1)
    assert next(chunks) == (0, (0,)) and next(chunks) == (0, (1,))


# 2. billion laughs ----------------------------------------------------------------------


def test_an_alias_bomb_in_a_sweep_is_refused_briefly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study = write(tmp_path, BASE + f"sweep:\n  uav.range: {bomb()}\n")
    assert len(study.read_bytes()) < 600
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out), "--workers", "1"], capsys)
    assert_bad_input(status, err, f"{study}:", "aliases")
    assert len(err[0]) < 500
    assert not out.exists()


@pytest.mark.parametrize(
    "line",
    [
        "name: {bomb}",
        "seed: {bomb}",
        "set: {{uav.range: {bomb}}}",
        "noise: {{uav_speed: {{dist: {bomb}}}}}",
        "traces: {{replications: {bomb}}}",
    ],
)
def test_an_alias_bomb_anywhere_in_the_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str
) -> None:
    study = write(tmp_path, BASE + line.format(bomb=bomb()) + "\n")
    status, err = run_cli(["validate", str(study)], capsys)
    assert_bad_input(status, err, "aliases")
    assert len(err[0]) < 500


def test_a_planner_parameter_bomb_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = BASE.replace(
        "planners: [nearest]", f"planners: [{{name: nearest, params: {{margin: {bomb()}}}}}]"
    )
    study = write(tmp_path, text)
    status, err = run_cli(["validate", str(study)], capsys)
    assert_bad_input(status, err, "aliases")
    assert len(err[0]) < 500


def test_messages_cut_shared_values_without_expanding_them() -> None:
    value: object = ["x"] * 9
    for _ in range(9):
        value = [value] * 9
    with pytest.raises(InputError) as caught:
        _axis_values("uav.range", [value], "study.yaml")  # the message itself, no guard
    assert len(str(caught.value)) < 500 and str(caught.value).endswith("...)")
    text = short_repr(value)
    assert len(text) <= 200 and text.endswith("...")
    assert short_repr(10**5000) == "<an integer of about 5001 digits>"
    for plain in ([1, 2.5, {"a": (1,)}, None], "text", (), {"k": [True, -0.0]}):
        assert short_repr(plain) == repr(plain)
    assert len(short_repr("x" * 10**6, limit=50)) <= 50


def test_a_non_scalar_planner_parameter_is_one_short_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    long_list = "[" + ", ".join(["1"] * 5000) + "]"
    text = BASE.replace(
        "planners: [nearest]", f"planners: [{{name: nearest, params: {{margin: {long_list}}}}}]"
    )
    study = write(tmp_path, text)
    status, err = run_cli(["validate", str(study)], capsys)
    assert_bad_input(status, err, "planners[0].params.margin: a planner parameter is a number")
    assert len(err[0]) < 500


# 3. orphans -----------------------------------------------------------------------------


def children(pid: int) -> set[int]:
    """The live child processes of ``pid`` (from /proc, zombies left out)."""
    found: set[int] = set()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            found.update(int(c) for c in (task / "children").read_text().split())
        except OSError:
            continue
    return {child for child in found if alive(child)}


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads /proc (Linux)")
def test_pool_workers_exit_when_the_study_process_is_killed(tmp_path: Path) -> None:
    # SimPy, so that the workers are still busy when the poll below finds them (the batch
    # engine runs these 200,000 replications in about a second, which made the test racy)
    study = write(tmp_path, BASE.replace("replications: 2", "replications: 200000\nengine: simpy"))
    command = [
        sys.executable,
        "-c",
        "import sys; from dessim.cli import main; sys.exit(main(sys.argv[1:]))",
        "study",
        str(study),
        "--out",
        str(tmp_path / "out"),
        "--workers",
        "2",
    ]
    parent = subprocess.Popen(command, stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
    workers: set[int] = set()
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(workers) < 2:
            workers = children(parent.pid)
            time.sleep(0.2)
        assert len(workers) >= 2, "the pool never started"
        time.sleep(1.0)  # the workers are busy simulating
        parent.send_signal(signal.SIGKILL)
        parent.wait(10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and any(alive(pid) for pid in workers):
            time.sleep(0.2)
        assert not [pid for pid in workers if alive(pid)], "workers outlived their parent"
    finally:
        for pid in workers:
            if alive(pid):
                os.kill(pid, signal.SIGKILL)
        if parent.poll() is None:
            parent.kill()


def test_a_worker_exits_when_its_parent_is_gone_without_a_signal() -> None:
    """The portable watchdog: a process whose parent changes exits (no PDEATHSIG here)."""
    if not hasattr(os, "fork"):
        pytest.skip("needs fork")
    # The middle process prints the grandchild's pid and exits; the grandchild's watchdog
    # sees its parent change (to init or a subreaper) and exits within a second or two.
    code = (
        "import os, sys, time\n"
        "from studies import executors as e\n"
        "e._PR_SET_PDEATHSIG = 0\n"
        "r, w = os.pipe()\n"
        "pid = os.fork()\n"
        "if pid == 0:\n"
        "    os.close(r); e.die_with_parent(os.getppid()); os.write(w, b'x'); time.sleep(30)\n"
        "    os._exit(0)\n"
        "os.close(w); os.read(r, 1)\n"
        "print(pid, flush=True)\n"
        "os._exit(0)\n"
    )
    output = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    grandchild = int(output.stdout.split()[0])
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and alive(grandchild):
        time.sleep(0.1)
    try:
        assert not alive(grandchild)
    finally:
        if alive(grandchild):
            os.kill(grandchild, signal.SIGKILL)


# 4. remote schedulers -------------------------------------------------------------------


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:1", "tcp://example.invalid:8786"])
def test_a_study_file_scheduler_needs_confirmation(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], address: str
) -> None:
    study = write(tmp_path, BASE + f"executor: {address}\n")
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out)], capsys)
    assert_bad_input(status, err, f"{study}: executor: names the Dask scheduler", "confirms")
    assert not out.exists()
    with pytest.raises(InputError) as caught:
        run_study(study, out, progress=False)
    assert caught.value.source == str(study) and caught.value.path == ("executor",)
    assert not out.exists()


def test_executor_local_needs_no_confirmation(tmp_path: Path) -> None:
    study = write(tmp_path, BASE + "executor: local\n")
    run = run_study(study, tmp_path / "out", workers=1, report=False, progress=False)
    assert run.runs == 2


@pytest.fixture(scope="module")
def cluster_in(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    """A Dask LocalCluster of two worker processes started in a folder of its own."""
    distributed = pytest.importorskip("distributed")
    home = tmp_path_factory.mktemp("workers-cwd")
    before = Path.cwd()
    os.chdir(home)  # worker processes start in the current folder
    try:
        cluster = distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address=":0",
        )  # fmt: skip
    finally:
        os.chdir(before)
    with cluster:
        yield cluster.scheduler_address, home


@pytest.mark.slow
def test_a_confirmed_scheduler_from_the_file_or_the_argument_runs(
    tmp_path: Path, cluster_in: tuple[str, Path]
) -> None:
    address, _ = cluster_in
    study = write(tmp_path, BASE + f"executor: {address}\n")
    run = run_study(study, tmp_path / "a", allow_remote=True, report=False, progress=False)
    assert run.executor.startswith(f"Dask scheduler {address}")
    plain = write(tmp_path, BASE, "plain.yaml")
    run = run_study(plain, tmp_path / "b", scheduler=address, report=False, progress=False)
    assert run.executor.startswith("Dask scheduler")


# 5. Dask with a relative out --------------------------------------------------------------


@pytest.mark.slow
def test_dask_traces_land_in_a_relative_results_folder_of_the_client(
    tmp_path: Path, cluster_in: tuple[str, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    from distributed import Client

    address, workers_cwd = cluster_in
    client_cwd = tmp_path / "client"
    client_cwd.mkdir()
    with Client(address) as client:  # type: ignore[no-untyped-call]
        cwds = set(client.run(os.getcwd).values())
    assert cwds == {str(workers_cwd)}, cwds  # the workers really work elsewhere
    study = write(tmp_path, BASE + "traces: {replications: [0, 1]}\n")
    monkeypatch.chdir(client_cwd)
    run_study(study, "rel/out", scheduler=address, report=False, progress=False)
    traces = sorted(path.name for path in (client_cwd / "rel" / "out" / "traces").glob("*.mcap"))
    assert traces == ["cell000-nearest-r0.mcap", "cell000-nearest-r1.mcap"]
    assert not (workers_cwd / "rel").exists()


# 6. errors inside pool workers ----------------------------------------------------------


def test_a_missing_plan_reads_the_same_under_the_pool_and_in_process(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    study = write(tmp_path, BASE + "sweep: {uav.range: [15, 20]}\n")
    out = tmp_path / "out"
    run_study(study, out, workers=1, report=False, progress=False)
    (out / "plans" / "cell001-nearest.json").unlink()
    lines = []
    for workers in ("1", "2"):
        status, err = run_cli(["report", str(out), "--workers", workers], capsys)
        assert_bad_input(status, err, "cell001-nearest.json")
        lines.append(err[0])
    assert lines[0] == lines[1]


def test_a_sweep_integer_past_64_bits_is_refused_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Found by the fuzz test: uav.range 2**64 is a fine range, but not an int64 column."""
    study = write(tmp_path, BASE + "sweep: {uav.range: 18446744073709551616}\n")
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out), "--workers", "1"], capsys)
    assert_bad_input(status, err, "sweep.uav.range[0]: an integer of a sweep must fit in 64 bits")
    assert not out.exists()
    run = run_study(
        write(tmp_path, BASE + "sweep: {uav.range: 9.0e+6}\n", "float.yaml"),
        tmp_path / "float",
        workers=1,
        report=False,
        progress=False,
    )
    assert run.runs == 2


def test_a_long_planner_parameter_string_is_cut_in_the_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = BASE.replace(
        "planners: [nearest]", f"planners: [{{name: lee2016, params: {{order: {'x' * 100000}}}}}]"
    )
    status, err = run_cli(["validate", str(write(tmp_path, text))], capsys)
    assert_bad_input(status, err, "planners[0].params")
    assert len(err[0]) < 600


@pytest.mark.parametrize("key", ['"\\r"', '"a\\nb"', '"\\u2028"', "k" * 1000])
def test_a_key_with_a_line_break_or_of_any_length_stays_one_short_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], key: str
) -> None:
    """Found by the fuzz test: an unknown key "\\r" split the error line in two."""
    study = write(tmp_path, BASE + f"{key}: 1\n")
    status, err = run_cli(["study", str(study), "--out", str(tmp_path / "out")], capsys)
    assert_bad_input(status, err, "unknown key")
    assert len(err[0]) < 500


def test_a_cell_whose_numbers_overflow_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Found by the fuzz test: a range of 1.34e154 m squared overflows a float in the
    planners (OverflowError, exit 1 before); the scenario's bounds now refuse it first."""
    study = write(tmp_path, BASE + "sweep: {uav.range: 1.3407807916534788e+154}\n")
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out), "--workers", "1"], capsys)
    assert_bad_input(status, err, "uav.range: input should be less than or equal to 10000000")
    assert not out.exists()


def test_the_command_line_confirms_a_file_scheduler_with_allow_remote(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("studies.executors.DASK_CONNECT_TIMEOUT", "1s")  # nothing listens there
    study = write(tmp_path, BASE + "executor: tcp://127.0.0.1:1\n")
    out = tmp_path / "out"
    args = ["study", str(study), "--out", str(out), "--allow-remote"]
    status, err = run_cli(args, capsys)
    # confirmed, so it tries to connect (and nobody listens on port 1); issue 23, case 18:
    # the error names the file's executor, where the address came from, not --scheduler
    assert_bad_input(status, err, f"error: {study}: executor: cannot reach the Dask scheduler")
    assert not out.exists()
    status, err = run_cli([*args, "--scheduler", "tcp://127.0.0.1:1"], capsys)
    assert_bad_input(status, err, "error: --scheduler: cannot reach the Dask scheduler")


@pytest.mark.parametrize(
    ("line", "needle"),
    [
        ("sweep: {carrier.unload_time: 8.98846567431158e+307}", "must be at most 1e+300"),
        ("sweep: {carrier.unload_time: 1.0e+300}", "less than or equal to 1000000"),
        ("set: {carrier.unload_time: 1.0e+307}", "less than or equal to 1000000"),
    ],
)
def test_a_cell_whose_makespan_no_plot_can_draw_is_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], line: str, needle: str
) -> None:
    """Found by the fuzz test: τ = 9e307 s gave an infinite makespan, and the report's
    plots failed (exit 1) after the runs were written."""
    study = write(tmp_path, BASE + line + "\n")
    out = tmp_path / "out"
    status, err = run_cli(["study", str(study), "--out", str(out), "--workers", "1"], capsys)
    assert_bad_input(status, err, needle)
    assert not out.exists()


def test_a_bad_set_value_is_blamed_on_the_study_file(tmp_path: Path) -> None:
    study = tmp_path / "s.yaml"
    study.write_text(
        f"scenario: {FIG7}\nset: {{uav.range: -1}}\nplanners: [lee2016]\nreplications: 2\n"
    )
    with pytest.raises(InputError) as caught:
        load_study(study)
    assert caught.value.source == str(study) and caught.value.field == "set.uav.range"


@pytest.mark.parametrize(
    ("entry", "field"),
    [
        ('{name: tsp, label: "a b"}', "planners[1].label"),
        ("5", "planners[1]"),
        ("{label: x}", "planners[1].name"),
    ],
)
def test_a_bad_planner_entry_names_its_own_field(tmp_path: Path, entry: str, field: str) -> None:
    study = tmp_path / "s.yaml"
    study.write_text(f"scenario: {FIG7}\nplanners: [lee2016, {entry}]\nreplications: 2\n")
    with pytest.raises(InputError) as caught:
        load_study(study)
    assert caught.value.field == field and ".str" not in str(caught.value)
