"""The three engines agree on collect missions: SimPy (the reference), the closed form
and the batch engine, on every UAV's landing, stowing and loss and on the makespan, to
1e-9 s (hypothesis: both unload modes, same-stop and later-stop recoveries, queues
that change order under noise, losses while waiting, ties)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st

from dessim.batch import evaluate_block
from dessim.events import Event
from dessim.noise import FactorBlock, Factors
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from dessim.simulation import delay_until, simulate
from tests.strategies import collect_factors, collect_missions

TOL = 1e-9


def _same(a: float | None, b: float | None) -> None:
    assert (a is None) == (b is None)
    if a is not None and b is not None:
        assert a == pytest.approx(b, abs=TOL)


def assert_agree(scenario: Scenario, plan: Plan, rows: list[Factors | None]) -> None:
    block = None
    if all(row is not None for row in rows):
        stacked = [r for r in rows if r is not None]
        block = FactorBlock(
            np.stack([r.leg for r in stacked]),
            np.stack([r.flight for r in stacked]),
            np.stack([r.unload for r in stacked]),
            np.stack([r.service for r in stacked if r.service is not None]),
            np.array([r.return_leg for r in stacked]),
            np.stack([r.extra_leg for r in stacked if r.extra_leg is not None]),
        )
    else:
        ones = np.ones((len(rows), scenario.task_count))
        block = FactorBlock(ones, ones, ones, None, None, ones)
    batch = evaluate_block(scenario, plan, block)
    assert batch.collect is not None
    for b, factors in enumerate(rows):
        outcome = simulate(scenario, plan, factors)
        schedule = evaluate(scenario, plan, factors)
        assert outcome.collect is not None and schedule.collect is not None
        assert outcome.makespan == pytest.approx(schedule.makespan, abs=TOL)
        assert batch.makespan[b] == pytest.approx(schedule.makespan, abs=TOL)
        assert outcome.carrier_distance == pytest.approx(schedule.carrier_distance, abs=TOL)
        assert outcome.success == schedule.success == bool(batch.success[b])
        sim, closed = outcome.collect, schedule.collect
        assert sim.carrier_wait_time == pytest.approx(closed.carrier_wait_time, abs=TOL)
        assert batch.collect.carrier_wait_time[b] == pytest.approx(closed.carrier_wait_time)
        assert sim.max_airtime_fraction == pytest.approx(closed.max_airtime_fraction, abs=TOL)
        assert batch.collect.max_airtime_fraction[b] == pytest.approx(
            closed.max_airtime_fraction, abs=TOL
        )
        assert sim.landed_uavs == closed.landed_uavs == batch.collect.landed_uavs[b]
        assert sim.lost_uavs == closed.lost_uavs == batch.collect.lost_uavs[b]
        assert len(sim.uavs) == len(closed.uavs) == scenario.task_count
        for s, c in zip(sim.uavs, closed.uavs, strict=True):
            assert (s.uav, s.task, s.stop, s.recover_stop) == (
                c.uav,
                c.task,
                c.stop,
                c.recover_stop,
            )
            for name in ("launch", "served", "returning", "reached", "landing", "stowed"):
                _same(getattr(s, name), getattr(c, name))
            _same(s.lost_at, c.lost_at)
            if c.lost_position is not None:
                assert s.lost_position == pytest.approx(c.lost_position, abs=TOL)
            q = c.task
            for got, want in (
                (batch.launch[b, q], c.launch),
                (batch.collect.landing[b, q], c.landing),
                (batch.collect.stowed[b, q], c.stowed),
                (batch.collect.lost_at[b, q], c.lost_at),
            ):
                if want is None:
                    assert math.isnan(got)
                else:
                    assert got == pytest.approx(want, abs=TOL)


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_engines_agree_without_noise(data: st.DataObject) -> None:
    scenario, plan = data.draw(collect_missions())
    assert_agree(scenario, plan, [None])


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_engines_agree_with_the_same_draws(data: st.DataObject) -> None:
    scenario, plan = data.draw(collect_missions())
    m = scenario.task_count
    rows: list[Factors | None] = [data.draw(collect_factors(m)) for _ in range(3)]
    assert_agree(scenario, plan, rows)


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_every_uav_ends_stowed_or_lost_and_the_carrier_leaves_each_stop(
    data: st.DataObject,
) -> None:
    scenario, plan = data.draw(collect_missions())
    outcome = simulate(scenario, plan, data.draw(collect_factors(scenario.task_count)))
    kinds = [e.kind for e in outcome.events]
    assert kinds.count("stowed") + kinds.count("lost") == scenario.task_count
    # The mission ends with its last UAV: a carrier bound for a stop whose UAVs are all
    # lost already need not get there, unless it must drive home.
    departs = kinds.count("depart")
    assert (
        departs == len(plan.stops)
        if scenario.carrier.return_to_start
        else departs <= len(plan.stops)
    )
    assert kinds.count("landing") == kinds.count("stowed")
    for uav in outcome.collect.uavs if outcome.collect else ():
        assert uav.flight_time <= scenario.uav.endurance * (1 + 1e-12)


@pytest.mark.slow
def test_the_random_missions_reach_the_hard_cases() -> None:
    """The strategy above does produce the cases the property must cover."""
    from hypothesis import find

    def outcome(mission: tuple[Scenario, Plan]):  # type: ignore[no-untyped-def]
        schedule = evaluate(*mission)
        assert schedule.collect is not None
        return schedule.collect.uavs

    def hovered_dry(mission: tuple[Scenario, Plan]) -> bool:
        return any(u.lost and u.reached is not None for u in outcome(mission))

    def met_later(mission: tuple[Scenario, Plan]) -> bool:
        return any(
            u.recover_stop > u.stop and u.landing is not None and u.reached is not None
            for u in outcome(mission)
        )

    def queued(mission: tuple[Scenario, Plan]) -> bool:
        return any(
            u.landing is not None and u.reached is not None and u.landing > u.reached
            for u in outcome(mission)
        )

    for predicate in (hovered_dry, met_later, queued):
        # Generation only: the first mission found is enough, shrinking it is not needed
        # (it cost ~15 s); derandomized, so the search is the same on every run.
        quick = settings(
            max_examples=2000, database=None, phases=[Phase.generate], derandomize=True
        )
        find(collect_missions(), predicate, settings=quick)


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_an_unobserved_collect_run_gives_what_an_observed_run_gives(data: st.DataObject) -> None:
    """Unobserved, a round trip is one event (its arrival at the ground point) instead of a
    chain of three: the same outcome to the bit, and the same replayed event log."""
    scenario, plan = data.draw(collect_missions())
    draws = data.draw(collect_factors(scenario.task_count))
    seen: list[Event] = []
    observed = simulate(scenario, plan, draws, [seen.append])
    quiet = simulate(scenario, plan, draws)
    assert quiet.to_dict() == observed.to_dict()
    assert quiet.collect == observed.collect
    assert [(e.time, e.kind, e.entity) for e in quiet.events] == [
        (e.time, e.kind, e.entity) for e in seen
    ]


@given(
    now=st.floats(0.0, 1e9, allow_nan=False),
    ahead=st.floats(0.0, 1e9, allow_nan=False),
)
def test_a_delay_lands_on_the_instant(now: float, ahead: float) -> None:
    instant = now + ahead
    delay = delay_until(now, instant)
    assert delay is not None and delay >= 0.0 and now + delay == instant
