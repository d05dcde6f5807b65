"""The trace writer: an observer of the SimPy model whose files hold the whole mission.

Every trace here is a real file, read back whole with the mcap reader
(:func:`tests.trace.traces.read_all`).
"""

from __future__ import annotations

import itertools
import json
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim import __version__
from dessim.errors import InputError
from dessim.generate import random_scenario
from dessim.noise import NO_NOISE, FactorDistribution, NoiseSpec
from dessim.plan import Plan, plan_from_dict
from dessim.scenario import Scenario, parse_scenario_text
from dessim.simulation import Outcome, simulate
from dessim.trace import (
    TOPIC_DONE_SCENE,
    TOPIC_EVENTS,
    TOPIC_LOG,
    TOPIC_RECENT_SCENE,
    TOPIC_TF,
    UAV_STATES,
    TraceWriter,
    to_nanoseconds,
    uav_status_topic,
)
from dessim.trace.reader import read_events, read_info
from dessim.trace.schema import EPOCH_NS
from dessim.trace.writer import plan_metadata
from planners import make_plan
from tests.trace.traces import Read, endurance_failure, read_all, stamp_ns, write


def test_uses_foxglove_well_known_schemas(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    _, _, read = fig7_trace
    assert read.schemas["/scene/static"] == "foxglove.SceneUpdate"
    assert read.schemas["/scene/uavs"] == "foxglove.SceneUpdate"
    assert read.schemas[TOPIC_TF] == "foxglove.FrameTransforms"
    assert read.schemas[TOPIC_LOG] == "foxglove.Log"
    assert read.schemas["/carrier/status"] == "dessim.CarrierStatus"
    assert read.schemas[uav_status_topic(0)] == "dessim.UAVStatus"
    assert read.library == f"dessim/{__version__}"


def test_times_are_simulation_nanoseconds_and_span_the_mission(
    fig7_trace: tuple[Path, Outcome, Read],
) -> None:
    _, outcome, read = fig7_trace
    every: list[int] = []
    for topic, rows in read.messages.items():
        logs = [log for log, _, _ in rows]
        assert logs == sorted(logs), f"{topic}: log times go back"
        for log, publish, message in rows:
            assert publish == log
            if message.DESCRIPTOR.fields_by_name.get("timestamp") is not None:
                assert stamp_ns(message) == log, topic
            for child in getattr(message, "transforms", ()):
                assert stamp_ns(child) == log
            for entity in getattr(message, "entities", ()):
                assert stamp_ns(entity) == log
        every += logs
    assert min(every) == 0
    assert max(every) == to_nanoseconds(outcome.makespan)
    info = read_info(fig7_trace[0])
    assert (info.start_ns, info.epoch_ns) == (EPOCH_NS, EPOCH_NS)
    assert (info.start, info.end) == (0.0, to_nanoseconds(outcome.makespan) / 1e9)


def test_every_event_and_every_uav_appears(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    path, outcome, read = fig7_trace
    traced = [message for _, _, message in read.messages[TOPIC_EVENTS]]
    assert [(e.time, e.kind, e.entity) for e in traced] == [
        (e.time, e.kind, e.entity) for e in outcome.events
    ]
    assert [json.loads(e.data_json) for e in traced] == [
        json.loads(json.dumps(dict(e.data))) for e in outcome.events
    ]
    logs = [message for _, _, message in read.messages[TOPIC_LOG]]
    assert len(logs) == len(outcome.events)
    assert {log.name for log in logs} >= {f"uav/{u.uav}" for u in outcome.uavs}
    assert logs[-1].message.startswith("mission end")
    frames = {
        tf.child_frame_id for _, _, message in read.messages[TOPIC_TF] for tf in message.transforms
    }
    assert frames == {"carrier"} | {f"uav/{u.uav}" for u in outcome.uavs}
    for uav in outcome.uavs:
        states = [m.state for _, _, m in read.messages[uav_status_topic(uav.uav)]]
        assert [s for s, _ in itertools.groupby(states)] == [
            "carried",
            "unloading",
            "flying",
            "arrived",
        ]
        final = read.messages[uav_status_topic(uav.uav)][-1]
        assert final[0] == to_nanoseconds(uav.arrival or 0.0)
        assert final[2].energy == pytest.approx(uav.energy_left, abs=1e-9)
    events = read_events(path)
    assert len(events) == len(outcome.events)
    assert list(events["kind"]) == [e.kind for e in outcome.events]
    launches = events[events["kind"] == "launch"]
    assert sorted(launches["uav"]) == [u.uav for u in outcome.uavs]


def test_carrier_motion_rebuilt_from_the_leg_profiles(
    fig7_nearest: tuple[Scenario, Plan], fig7_trace: tuple[Path, Outcome, Read]
) -> None:
    _, plan = fig7_nearest
    _, outcome, read = fig7_trace
    carrier = {
        log: tf
        for log, _, message in read.messages[TOPIC_TF]
        for tf in message.transforms
        if tf.child_frame_id == "carrier"
    }
    arrivals = [e for e in outcome.events if e.kind == "arrive"]
    for event, stop in zip(arrivals, plan.stops, strict=True):
        tf = carrier[to_nanoseconds(event.time)]
        assert (tf.translation.x, tf.translation.y) == pytest.approx(stop.position, abs=1e-9)
    # sampled at 10 Hz while the carrier drives to the first stop
    period = 100_000_000
    first = to_nanoseconds(arrivals[0].time)
    assert all(k * period in carrier for k in range(first // period + 1))
    speeds = [m.speed for _, _, m in read.messages["/carrier/status"]]
    leg = next(e for e in outcome.events if e.kind == "leg")
    assert max(speeds) == pytest.approx(
        max(e.data["peak_speed"] for e in outcome.events if e.kind == "leg")
    )
    assert min(speeds) == 0.0 and leg.data["peak_speed"] > 0.0


def test_rate_sets_the_sampling(fig7_nearest: tuple[Scenario, Plan], tmp_path: Path) -> None:
    scenario, plan = fig7_nearest
    write(tmp_path / "slow.mcap", scenario, plan, rate=2.0)
    write(tmp_path / "fast.mcap", scenario, plan, rate=20.0)
    slow = read_all(tmp_path / "slow.mcap").times(TOPIC_TF)
    fast = read_all(tmp_path / "fast.mcap").times(TOPIC_TF)
    assert 5 * len(slow) < len(fast)
    with pytest.raises(InputError, match=r"^rate: must be a number of Hz from") as caught:
        TraceWriter(tmp_path / "bad.mcap", scenario, plan, seed=0, noise=NO_NOISE, rate=0.0)
    assert caught.value.source == "rate"  # the argument; the command line names its flag
    assert not (tmp_path / "bad.mcap").exists()


def test_metadata_records_the_run(
    fig7_nearest: tuple[Scenario, Plan], fig7_trace: tuple[Path, Outcome, Read]
) -> None:
    scenario, plan = fig7_nearest
    _, outcome, read = fig7_trace
    meta = read.metadata
    assert set(meta) == {"scenario", "plan", "run", "outcome"}
    assert parse_scenario_text(meta["scenario"]["yaml"]) == scenario
    assert plan_from_dict(json.loads(meta["plan"]["json"])) == plan
    assert meta["run"]["planner"] == "nearest"
    assert meta["run"]["seed"] == "3"
    assert json.loads(meta["run"]["noise"]) == NO_NOISE.to_dict()
    assert meta["run"]["dessim_version"] == __version__
    assert "mission start" in meta["run"]["epoch"]
    assert float(meta["outcome"]["makespan"]) == outcome.makespan


def test_failed_mission_is_traced_to_the_moment_of_failure(tmp_path: Path) -> None:
    scenario, plan, noise = endurance_failure()
    path = tmp_path / "dry.mcap"
    outcome = write(path, scenario, plan, noise=noise, seed=1)
    assert not outcome.success
    read = read_all(path)
    last_failure = max(u.failed_at for u in outcome.uavs if u.failed_at is not None)
    assert max(max(read.times(topic)) for topic in read.messages) == to_nanoseconds(last_failure)
    for uav in outcome.uavs:
        assert uav.failed_at is not None and uav.failure_position is not None
        final_log, _, final = read.messages[uav_status_topic(uav.uav)][-1]
        assert (final.state, final.energy) == ("depleted", 0.0)
        assert final_log == to_nanoseconds(uav.failed_at)
        assert (final.x, final.y, final.z) == pytest.approx(uav.failure_position, abs=1e-9)
    # the dry UAVs are drawn red where they stopped, in the newest finished-flights message
    finished = [read.messages[TOPIC_RECENT_SCENE][-1][2]]
    if TOPIC_DONE_SCENE in read.messages:
        finished.append(read.messages[TOPIC_DONE_SCENE][-1][2])
    red = [
        (c.pose.position.x, c.pose.position.y, c.pose.position.z)
        for update in finished
        for entity in update.entities
        for c in entity.cubes
        if c.color.r > 0.9 and c.color.g < 0.2
    ]
    expected = sorted(u.failure_position for u in outcome.uavs if u.failure_position)
    assert np.allclose(sorted(red), expected, atol=1e-9)
    levels = [m.level for _, _, m in read.messages[TOPIC_LOG]]
    assert levels.count(3) == len(outcome.uavs)  # one WARNING per depletion
    assert levels[-1] == 4  # mission end, failed: ERROR


def test_run_metadata_takes_extra_entries(
    fig7_nearest: tuple[Scenario, Plan], tmp_path: Path
) -> None:
    scenario, plan = fig7_nearest
    path = tmp_path / "study.mcap"
    writer = TraceWriter(
        path, scenario, plan, seed=5, noise=NO_NOISE, run={"cell": "2", "replication": "17"}
    )
    writer.close(simulate(scenario, plan, None, [writer.observe]))
    run = read_all(path).metadata["run"]
    assert (run["cell"], run["replication"], run["seed"]) == ("2", "17", "5")


def test_same_seed_same_bytes(tmp_path: Path) -> None:
    scenario, plan, _ = endurance_failure()
    noise = NoiseSpec(
        carrier_speed=FactorDistribution("lognormal", 0.1),
        uav_speed=FactorDistribution("gamma", 0.1),
        unload_time=FactorDistribution("uniform", 0.2),
    )
    write(tmp_path / "a.mcap", scenario, plan, noise=noise, seed=7)
    write(tmp_path / "b.mcap", scenario, plan, noise=noise, seed=7)
    write(tmp_path / "c.mcap", scenario, plan, noise=noise, seed=8)
    a = (tmp_path / "a.mcap").read_bytes()
    assert a == (tmp_path / "b.mcap").read_bytes()
    assert a != (tmp_path / "c.mcap").read_bytes()


def test_finished_flights_survive_a_seek(tmp_path: Path) -> None:
    """The newest /scene/done plus the newest /scene/recent hold every finished flight."""
    scenario = random_scenario(60, seed=5, unload="per_uav")
    plan = make_plan(scenario, "nearest", {}).plan
    outcome = write(tmp_path / "m60.mcap", scenario, plan)
    read = read_all(tmp_path / "m60.mcap")
    assert len(read.messages[TOPIC_DONE_SCENE]) >= 2
    for topic in read.messages:
        times = read.times(topic)
        assert times == sorted(times)
    done = read.messages[TOPIC_DONE_SCENE][-1][2].entities[0]
    recent = read.messages[TOPIC_RECENT_SCENE][-1][2].entities[0]
    lines = [point for entity in (done, recent) for line in entity.lines for point in line.points]
    assert len(lines) == 2 * len(outcome.uavs)
    spheres = [s.pose.position for entity in (done, recent) for s in entity.spheres]
    reached = sorted((p.x, p.y, p.z) for p in spheres)
    assert np.allclose(reached, sorted(scenario.tasks[u.task] for u in outcome.uavs))
    states = {m.state for u in outcome.uavs for _, _, m in read.messages[uav_status_topic(u.uav)]}
    assert states == set(UAV_STATES[:5]) - {"depleted"}  # the deploy states


@settings(max_examples=12, deadline=None)
@given(
    tasks=st.integers(min_value=1, max_value=7),
    seed=st.integers(min_value=0, max_value=10_000),
    unload=st.sampled_from(["per_stop", "per_uav"]),
    battery=st.sampled_from(["distance", "endurance"]),
    cv=st.sampled_from([0.0, 0.2]),
    rate=st.sampled_from([3.0, 10.0]),
)
def test_any_mission_is_traced_whole(
    tasks: int, seed: int, unload: str, battery: str, cv: float, rate: float
) -> None:
    scenario = random_scenario(tasks, seed, unload=unload, battery=battery)  # type: ignore[arg-type]
    plan = make_plan(scenario, "nearest", {}).plan
    noise = NoiseSpec(
        carrier_speed=FactorDistribution("lognormal", cv),
        uav_speed=FactorDistribution("lognormal", cv),
        unload_time=FactorDistribution("lognormal", cv),
    )
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "run.mcap"
        outcome = write(path, scenario, plan, noise=noise, seed=seed, rate=rate)
        read = read_all(path)
    for topic in read.messages:
        assert read.times(topic) == sorted(read.times(topic)), topic
    assert min(min(read.times(t)) for t in read.messages) == 0
    assert max(max(read.times(t)) for t in read.messages) == to_nanoseconds(outcome.makespan)
    assert len(read.messages[TOPIC_EVENTS]) == len(outcome.events)
    for uav in outcome.uavs:
        final = read.messages[uav_status_topic(uav.uav)][-1][2]
        assert final.state == ("arrived" if uav.arrival is not None else "depleted")
        assert final.energy == pytest.approx(uav.energy_left, abs=1e-9)


def test_plan_metadata_is_the_plan_file_without_stats(fig7_nearest: tuple[Scenario, Plan]) -> None:
    scenario, plan = fig7_nearest
    result = make_plan(scenario, "nearest", {})
    assert result.stats  # the planner recorded its wall-clock time
    record = plan_metadata(plan, result.prediction)
    assert record["planner"] == "nearest"
    assert plan_from_dict(json.loads(record["json"])) == plan
    assert json.loads(record["json"])["stats"] == {}
    assert json.loads(record["json"])["predicted"] == result.prediction.to_dict()


def test_writing_after_close_is_refused(
    fig7_nearest: tuple[Scenario, Plan], tmp_path: Path
) -> None:
    scenario, plan = fig7_nearest
    path = tmp_path / "closed.mcap"
    writer = TraceWriter(path, scenario, plan, seed=0, noise=NO_NOISE)
    outcome = simulate(scenario, plan, None, [writer.observe])
    writer.close(outcome)
    writer.close(outcome)  # a second close does nothing
    with pytest.raises(RuntimeError, match="closed"):
        writer.observe(outcome.events[0])
    assert len(read_all(path).messages[TOPIC_EVENTS]) == len(outcome.events)


def test_finished_flights_in_wire_format_decode_as_built() -> None:
    """scene.finished_update (keyframes from bytes) is the message of scene.finished_entity."""
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    from dessim.trace import scene

    start = scene.point((0.0, 0.0, 0.0))
    items = [
        scene.finished_flight(0, 3, start, (1.0, 2.0, 3.0), True, 0.5),
        scene.finished_flight(1, 4, start, (-1.5, 2.0, 0.25), False, 0.5),
        scene.return_leg(2, start, (7.0, 8.0, 0.0)),
        scene.finished_flight(3, 5, start, (1e4, -2e4, 30.0), True, 0.5),
    ]
    for count in range(len(items) + 1):
        first, rest = scene.FinishedDrawing(), scene.FinishedDrawing()
        for i, item in enumerate(items[:count]):
            (first if i < 2 else rest).add(item)
        first.extend(rest)
        data = scene.finished_update(123_456_789, "done", first, 0.5)
        built = SceneUpdate(
            entities=[scene.finished_entity(123_456_789, "done", items[:count], 0.5)]
        )
        assert SceneUpdate.FromString(data) == built
        assert first.count == count


def test_flying_paths_in_wire_format_decode_as_built() -> None:
    """scene.flying_paths_update is the SceneUpdate of scene.flying_paths."""
    from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate

    from dessim.trace import scene

    now = scene.stamp(987_654_321)
    starts = [(0.0, 0.0, 0.0), (1.5, -2.0, 0.0), (3e4, 2e4, 0.0)]
    ends = [(1.0, 2.0, 3.0), (-1.5, 2.0, 0.25), (3e4 + 1, 2e4 - 1, 30.0)]
    for count in range(len(starts) + 1):
        built = scene.flying_paths(
            now, [(scene.point(s), e) for s, e in zip(starts[:count], ends, strict=False)], 0.7
        )
        data = scene.flying_paths_update(
            now,
            [(scene.point_field(s), e) for s, e in zip(starts[:count], ends, strict=False)],
            0.7,
        )
        assert SceneUpdate.FromString(data) == SceneUpdate(entities=[built])
