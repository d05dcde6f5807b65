"""Traces of collect missions: the UAVs' new states, the flights back, the landing queue.

Random collect missions (tests/strategies.py) are simulated with a trace observer, the
file is read back with the mcap reader and checked against the model's outcome.
"""

from __future__ import annotations

import itertools
import json
import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.trace import TOPIC_EVENTS, TOPIC_PROGRESS, uav_status_topic
from dessim.trace.layout import trace_layout
from dessim.trace.render import load_trace
from dessim.trace.scene import RETURN
from dessim.trace.schema import TOPIC_DONE_SCENE, TOPIC_RECENT_SCENE, clean_energy
from tests.strategies import collect_missions
from tests.trace.traces import read_all, write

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
