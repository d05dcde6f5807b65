"""The one replay of the event log: what the writer samples is what the renderer replays.

The writer feeds the SimPy model's events to :class:`Replay` as they happen; the
renderer feeds it the ``/events`` read back from the file. Both must give the
same samples, and those samples are what the trace holds.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.errors import InputError
from dessim.events import Event
from dessim.generate import random_scenario
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.simulation import Outcome
from dessim.trace import TOPIC_CARRIER_STATUS, TOPIC_TF, to_nanoseconds
from dessim.trace.render import read_trace_events
from dessim.trace.replay import Replay, sampling_period_ns
from planners import make_plan
from tests.trace.traces import Read, endurance_failure, read_all, write

Poses = dict[int, dict[str, tuple[float, float, float]]]


def _replay_poses(
    scenario: Scenario, plan: Plan, events: Sequence[Event], rate: float = 10.0
) -> tuple[Poses, dict[int, tuple[float, float]], Replay]:
    replay = Replay(scenario, plan.task_order, sampling_period_ns(rate))
    poses: Poses = {}
    carrier: dict[int, tuple[float, float]] = {}
    for sample in replay.run(events):
        x, y, _, _ = sample.carrier
        frames = {"carrier": (x, y, 0.0)}
        frames.update({f"uav/{track.uav}": track.position for track in sample.live})
        poses[sample.ns] = frames
        if sample.carrier_status:
            carrier[sample.ns] = (x, y)
    return poses, carrier, replay


def _written_poses(read: Read) -> tuple[Poses, dict[int, tuple[float, float]]]:
    poses: Poses = {
        log: {
            tf.child_frame_id: (tf.translation.x, tf.translation.y, tf.translation.z)
            for tf in message.transforms
        }
        for log, _, message in read.messages[TOPIC_TF]
    }
    carrier = {log: (m.x, m.y) for log, _, m in read.messages[TOPIC_CARRIER_STATUS]}
    return poses, carrier


def test_replay_gives_the_written_samples(
    fig7_nearest: tuple[Scenario, Plan], fig7_trace: tuple[Path, Outcome, Read]
) -> None:
    """Every /tf and /carrier/status message is one replay sample, equal to the last bit."""
    scenario, plan = fig7_nearest
    _, outcome, read = fig7_trace
    poses, carrier, replay = _replay_poses(scenario, plan, list(outcome.events))
    assert (poses, carrier) == _written_poses(read)
    assert replay.counts["arrived"] == len(outcome.uavs)


def test_renderer_replays_the_file_as_the_writer_did(
    fig7_nearest: tuple[Scenario, Plan], fig7_trace: tuple[Path, Outcome, Read]
) -> None:
    """The events read back from the file replay to the same positions as the live ones."""
    scenario, plan = fig7_nearest
    path, outcome, _ = fig7_trace
    events = read_trace_events(path)
    assert [(e.time, e.kind, e.entity) for e in events] == [
        (e.time, e.kind, e.entity) for e in outcome.events
    ]
    live = _replay_poses(scenario, plan, list(outcome.events))
    replayed = _replay_poses(scenario, plan, events)
    assert live[:2] == replayed[:2]
    assert live[2].flights() == replayed[2].flights()


def test_samples_at_event_times(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    """One sample per distinct event time, and periodic ones only while something moves."""
    _, outcome, read = fig7_trace
    event_ns = {to_nanoseconds(e.time) for e in outcome.events}
    written = set(read.times(TOPIC_TF))
    assert event_ns <= written
    periodic = written - event_ns
    assert all(ns % 100_000_000 == 0 for ns in periodic)


def test_flights_of_a_failed_mission(tmp_path: Path) -> None:
    scenario, plan, noise = endurance_failure()
    path = tmp_path / "dry.mcap"
    outcome = write(path, scenario, plan, noise=noise, seed=1)
    replay = Replay(scenario, plan.task_order, sampling_period_ns(10.0))
    for _ in replay.run(outcome.events):
        pass
    flights = replay.flights()
    assert [f.uav for f in flights] == [u.uav for u in outcome.uavs]
    for flight, uav in zip(flights, outcome.uavs, strict=True):
        assert not flight.arrived
        assert flight.end_time == uav.failed_at
        assert flight.end == uav.failure_position
        assert flight.position_at(flight.launch) == pytest.approx(flight.start)
        assert flight.end is not None and flight.end_time is not None
        assert flight.position_at(flight.end_time) == pytest.approx(flight.end, abs=1e-9)
    assert replay.counts["depleted"] == len(outcome.uavs)
    assert replay.phase == "done"


@pytest.mark.parametrize("rate", [0.0, -1.0, math.nan, math.inf, 1e-300, 1e300])
def test_bad_rates_name_the_argument(rate: float) -> None:
    with pytest.raises(InputError, match="number of Hz from") as caught:
        sampling_period_ns(rate)
    assert caught.value.source == "rate"


def test_sampling_periods() -> None:
    assert sampling_period_ns(10.0) == 100_000_000
    assert sampling_period_ns(3.0) == 333_333_333
    assert sampling_period_ns(1e6) == 1000


def test_replay_is_pure_python() -> None:
    code = (
        "import sys, dessim.trace.replay\n"
        "print([m for m in ('google.protobuf', 'mcap', 'matplotlib', 'pandas') "
        "if m in sys.modules])"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.slow
@settings(max_examples=10, deadline=None)
@given(
    tasks=st.integers(min_value=1, max_value=6),
    seed=st.integers(min_value=0, max_value=10_000),
    unload=st.sampled_from(["per_stop", "per_uav"]),
    battery=st.sampled_from(["distance", "endurance"]),
    rate=st.sampled_from([2.5, 10.0, 33.0]),
)
def test_any_mission_replays_to_its_trace(
    tasks: int, seed: int, unload: str, battery: str, rate: float
) -> None:
    scenario = random_scenario(tasks, seed, unload=unload, battery=battery)  # type: ignore[arg-type]
    plan = make_plan(scenario, "nearest", {}).plan
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "run.mcap"
        outcome = write(path, scenario, plan, seed=seed, rate=rate)
        read = read_all(path)
        events = read_trace_events(path)
    poses, carrier, _ = _replay_poses(scenario, plan, events, rate)
    assert (poses, carrier) == _written_poses(read)
    assert max(poses) == to_nanoseconds(outcome.makespan)
