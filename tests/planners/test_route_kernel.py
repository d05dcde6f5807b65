"""The planners' vectorised closed form (:func:`planners.stop_positions.route_times`)
against the scalar reference :func:`dessim.schedule.evaluate` (eq. 1–2), on any plan
whose flights are in range. The batch engine's kernel has the same check in
tests/model/test_batch.py."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from dessim.plan import flights_out_of_range
from dessim.schedule import evaluate
from planners.stop_positions import route_times, stop_lateness
from tests.strategies import plans, scenarios


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_route_times_equal_the_closed_form(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    plan = data.draw(plans(scenario))
    assume(not flights_out_of_range(plan, scenario))
    schedule = evaluate(scenario, plan)
    assume(schedule.success)
    groups = [stop.tasks for stop in plan.stops]
    positions = np.array([stop.position for stop in plan.stops], dtype=float)
    times = route_times(scenario, groups, positions)
    scale = 1.0 + schedule.makespan
    assert times.makespan == pytest.approx(schedule.makespan, abs=1e-9 * scale)
    assert times.arrive == pytest.approx([s.arrive for s in schedule.stops], abs=1e-9 * scale)
    assert times.depart == pytest.approx([s.depart for s in schedule.stops], abs=1e-9 * scale)
    for k, stop in enumerate(plan.stops):
        latest = max(u.end for u in schedule.uavs if u.stop == k)
        lateness = stop_lateness(scenario, stop.tasks, positions[k])
        assert times.arrive[k] + lateness == pytest.approx(latest, abs=1e-9 * scale)
