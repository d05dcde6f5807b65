"""The SimPy model and the closed form agree to 1e-9 s: without noise, and with the same draws."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.schedule import evaluate
from dessim.simulation import simulate
from tests.strategies import factors, plans, scenarios


def assert_agree(scenario, plan, draws) -> None:  # type: ignore[no-untyped-def]
    schedule = evaluate(scenario, plan, draws)
    outcome = simulate(scenario, plan, draws)
    assert outcome.makespan == pytest.approx(schedule.makespan, abs=1e-9)
    assert outcome.carrier_distance == pytest.approx(schedule.carrier_distance, abs=1e-9)
    assert outcome.success == schedule.success
    assert len(outcome.uavs) == len(schedule.uavs) == scenario.task_count
    for simulated, closed in zip(outcome.uavs, schedule.uavs, strict=True):
        assert (simulated.uav, simulated.task, simulated.stop) == (
            closed.uav,
            closed.task,
            closed.stop,
        )
        assert simulated.launch == pytest.approx(closed.launch, abs=1e-9)
        assert (simulated.arrival is None) == (closed.arrival is None)
        if closed.arrival is not None:
            assert simulated.arrival == pytest.approx(closed.arrival, abs=1e-9)
        else:
            assert simulated.failed_at == pytest.approx(closed.failed_at, abs=1e-9)
            assert simulated.failure_position == pytest.approx(closed.failure_position, abs=1e-9)
        assert simulated.energy_left == pytest.approx(closed.energy_left, abs=1e-9)


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_simpy_equals_closed_form_without_noise(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    plan = data.draw(plans(scenario))
    assert_agree(scenario, plan, None)


@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_simpy_equals_closed_form_with_the_same_draws(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    plan = data.draw(plans(scenario))
    assert_agree(scenario, plan, data.draw(factors(scenario.task_count)))


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_every_uav_and_event_is_logged(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    plan = data.draw(plans(scenario))
    outcome = simulate(scenario, plan)
    kinds = [e.kind for e in outcome.events]
    assert kinds[0] == "start" and kinds[-1] == "end"
    assert kinds.count("arrive") == kinds.count("depart") == len(plan.stops)
    assert kinds.count("launch") == scenario.task_count
    assert kinds.count("arrival") + kinds.count("depleted") == scenario.task_count
    times = [e.time for e in outcome.events]
    assert times == sorted(times)
    assert outcome.events[-1].time == outcome.makespan
