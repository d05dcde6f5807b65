"""Traces of collect missions: the UAVs' new states, the flights back, the landing queue.

Random collect missions (tests/strategies.py) are simulated with a trace observer, the
file is read back with the mcap reader and checked against the model's outcome.
"""

from __future__ import annotations

import itertools
import json
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.plan import Plan
from dessim.scenario import Scenario, load_scenario
from dessim.trace import TOPIC_EVENTS, TOPIC_PROGRESS, uav_status_topic
from dessim.trace.layout import trace_layout
from dessim.trace.render import load_trace
from dessim.trace.scene import ARRIVED, RETURN
from dessim.trace.schema import (
    CARRIER_PHASES,
    TOPIC_CARRIER_SCENE,
    TOPIC_CARRIER_STATUS,
    TOPIC_DONE_SCENE,
    TOPIC_RECENT_SCENE,
    TOPIC_UAV_SCENE,
    clean_energy,
)
from planners import make_plan
from tests.helpers import FIG7
from tests.strategies import collect_missions
from tests.trace.traces import Read, read_all, write

#: The order of a collect UAV's states; a UAV may be lost after any airborne one.
ORDER = ("carried", "unloading", "flying", "serving", "returning", "waiting", "landing", "stowed")


def _in_order(states: list[str]) -> bool:
    indices = [ORDER.index(state) for state in states]
    return indices == sorted(set(indices)) and indices[0] == 0


@settings(max_examples=10, deadline=None)
@given(mission=collect_missions(max_tasks=4), rate=st.sampled_from([2.0, 10.0]))
def test_collect_missions_are_traced(mission: tuple[Scenario, Plan], rate: float) -> None:
    scenario, plan = mission
    with tempfile.TemporaryDirectory() as directory:
        path = Path(directory) / "collect.mcap"
        outcome = write(path, scenario, plan, rate=rate)
        read = read_all(path)
        layout = trace_layout(path)
        trace = load_trace(path)
    assert outcome.collect is not None
    events = [m for _, _, m in read.messages[TOPIC_EVENTS]]
    waited = {e.entity for e in events if e.kind == "waiting"}
    for uav in outcome.collect.uavs:
        rows = read.messages[uav_status_topic(uav.uav)]
        states = [state for state, _ in itertools.groupby(m.state for _, _, m in rows)]
        # in ORDER; states that begin and end at one instant show only the last of them
        assert _in_order(states[:-1] if states[-1] == "lost" else states)
        if uav.stowed is not None:
            assert states[-1] == "stowed"
            assert rows[-1][2].energy == pytest.approx(clean_energy(uav.energy_left), abs=1e-9)
        else:
            assert states[-1] == "lost"
            assert rows[-1][2].energy == 0.0
        # the battery drains through service, the flight back and the wait
        airborne = [m.energy for _, _, m in rows if m.state not in ("carried", "unloading")]
        assert airborne == sorted(airborne, reverse=True)
        assert all(0.0 <= e <= 1.0 for e in airborne)
    progress = [m for _, _, m in read.messages[TOPIC_PROGRESS]]
    final = progress[-1]
    assert final.stowed + final.lost == len(plan.task_order)
    assert final.stowed == sum(1 for u in outcome.collect.uavs if u.stowed is not None)
    # the landing queue: UAVs hovering over their recovery stop
    queue = max(m.waiting for m in progress)
    began = {e.entity: e.time for e in events if e.kind == "waiting"}
    ended = {
        e.entity: e.time for e in events if e.kind in ("landing", "lost") and e.entity in began
    }
    assert queue <= len(waited)
    assert (queue > 0) == any(ended[u] > began[u] for u in began)
    # the flights back are drawn (violet), one per UAV that came back over its stop
    scenes = read.messages.get(TOPIC_RECENT_SCENE, []) + read.messages.get(TOPIC_DONE_SCENE, [])
    last = {}
    for _, _, message in scenes:
        for entity in message.entities:
            last[entity.id] = entity
    backs = sum(
        1
        for entity in last.values()
        for line in entity.lines
        for colour in line.colors[::2]
        if (colour.r, colour.g, colour.b) == (RETURN.r, RETURN.g, RETURN.b)
    )
    assert backs == len(waited)
    # the layout has every UAV, the renderer replays the flights back
    values = json.dumps(layout)
    assert all(f"{uav_status_topic(u)}.state" in values for u in range(len(plan.task_order)))
    assert f"{TOPIC_PROGRESS}.waiting" in values
    returned = [f for f in trace.flights if f.return_start is not None]
    assert len(returned) == sum(1 for e in events if e.kind == "returning")


# --- the worked example of the landing queue -------------------------------------------------

QUEUE = FIG7.parent / "collect_queue.yaml"


@pytest.fixture(scope="module")
def queue_trace(tmp_path_factory: pytest.TempPathFactory) -> tuple[Scenario, Read]:
    """data/scenarios/collect_queue.yaml planned by tsp: UAVs hover and queue to land."""
    scenario = load_scenario(QUEUE, [])
    plan = make_plan(scenario, "tsp", {}).plan
    path = tmp_path_factory.mktemp("queue") / "queue.mcap"
    write(path, scenario, plan)
    return scenario, read_all(path)


def _at(read: Read, topic: str, ns: int) -> list[Any]:
    return [message for log, _, message in read.messages[topic] if log == ns]


def _finished(
    read: Read, ns: int, *, before: bool = False
) -> tuple[list[Any], list[Any], list[Any]]:
    """The finished drawing shown at ``ns`` (or just before it): the newest keyframe of
    /scene/done and the newest /scene/recent, joined: (points, colours, spheres)."""
    points: list[Any] = []
    colours: list[Any] = []
    spheres: list[Any] = []
    for topic in (TOPIC_DONE_SCENE, TOPIC_RECENT_SCENE):
        shown = [
            m
            for log, _, m in read.messages.get(topic, [])
            if log < ns or (log == ns and not before)
        ]
        if shown:
            entity = shown[-1].entities[0]
            for line in entity.lines:
                points += line.points
                colours += line.colors
            spheres += entity.spheres
    return points, colours, spheres


def _colour(c: Any) -> tuple[float, float, float]:
    return (round(c.r, 6), round(c.g, 6), round(c.b, 6))


def test_service_waiting_and_stowing_are_drawn_when_they_happen(
    queue_trace: tuple[Scenario, Read],
) -> None:
    """Each collect event is drawn at its own time: the flight out when service begins,
    the task green when it is served (the flight back starts), the flight back violet
    when the UAV hovers over its stop, the carrier's count when it is stowed."""
    scenario, read = queue_trace
    events = [m for _, _, m in read.messages[TOPIC_EVENTS]]
    stowed = 0
    aboard = scenario.task_count
    for event in events:
        ns = round(event.time * 1e9)
        data = json.loads(event.data_json)
        if event.kind in ("serving", "returning", "waiting"):
            assert len(_at(read, TOPIC_RECENT_SCENE, ns)) == 1  # drawn at its own time
            points, colours, spheres = _finished(read, ns)
            earlier = _finished(read, ns, before=True)
            # what is new at this instant (several UAVs may share it)
            ends = {
                (round(p.x, 6), round(p.y, 6), _colour(c))
                for p, c in zip(
                    points[len(earlier[0]) :][1::2], colours[len(earlier[1]) :][1::2], strict=True
                )
            }
            served = {
                (round(p.pose.position.x, 6), round(p.pose.position.y, 6), _colour(p.color))
                for p in spheres[len(earlier[2]) :]
            }
            x, y = round(data["position"][0], 6), round(data["position"][1], 6)
        if event.kind == "serving":  # the flight out, green, ending at the task
            assert (x, y, _colour(ARRIVED)) in ends
            (uavs,) = _at(read, TOPIC_UAV_SCENE, ns)
            labels = [t.text for e in uavs.entities for t in e.texts]
            assert f"{event.entity[4:]} serving T{data['task']}" in labels
        elif event.kind == "returning":  # served: a green sphere on the task, now
            task = scenario.tasks[data["task"]]
            assert (round(task[0], 6), round(task[1], 6), _colour(ARRIVED)) in served
        elif event.kind == "waiting":  # back over the stop: the flight back, violet
            assert (x, y, _colour(RETURN)) in ends
        elif event.kind in ("unload", "stowed"):  # the carrier's label counts those aboard
            stowed += event.kind == "stowed"
            aboard += 1 if event.kind == "stowed" else -len(data["uavs"])
            (carrier,) = _at(read, TOPIC_CARRIER_SCENE, ns)
            (label,) = carrier.entities[0].texts
            assert label.text == f"carrier: {aboard} UAV{'' if aboard == 1 else 's'} aboard"
    assert stowed == scenario.task_count


def test_the_worked_example_queues_and_its_carrier_recovers(
    queue_trace: tuple[Scenario, Read],
) -> None:
    """UAVs hover in the queue (its count rises above 0, as steps), their labels say so,
    and the carrier waits for the landings in its own phase."""
    _, read = queue_trace
    progress = read.messages[TOPIC_PROGRESS]
    assert max(m.waiting for _, _, m in progress) >= 2
    # a count is a step: each change is preceded by the previous counts 1 ns before it
    for (a, _, before), (b, _, after) in itertools.pairwise(progress):
        if before.waiting != after.waiting and b - a > 1:
            raise AssertionError(f"a ramp from {a} to {b} ns")
    labels = {
        t.text for _, _, m in read.messages[TOPIC_UAV_SCENE] for e in m.entities for t in e.texts
    }
    assert any(label.endswith("waits at S0") for label in labels)
    assert any(label.endswith("→ S1") for label in labels)
    phases = [m.phase for _, _, m in read.messages[TOPIC_CARRIER_STATUS]]
    assert "recovering" in phases and "unloading" in phases
    codes = {m.phase: m.phase_code for _, _, m in read.messages[TOPIC_CARRIER_STATUS]}
    assert all(CARRIER_PHASES[code] == phase for phase, code in codes.items())
