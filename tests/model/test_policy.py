"""The decision hook of the SimPy model: a policy is asked at every decision event.

A recording policy must be asked at each arrival at a stop, after each launch, after
each landing and at each loss, at the times the closed form gives for them; asking it
must change nothing (the default policy, which is never asked, gives the same outcome to
the bit); it sees the clock, the stop and each UAV's status, not the random factors; and
an answer the model cannot carry out is refused.
"""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.noise import Factors
from dessim.plan import Plan, Stop
from dessim.policy import FOLLOW_PLAN, Action, Decision, FollowPlan, MissionState, Policy
from dessim.schedule import evaluate
from dessim.simulation import simulate
from tests.helpers import make_scenario
from tests.model.test_collect_timelines import collect_scenario
from tests.strategies import factors, plans, scenarios


class Recorder:
    """Follows the plan, and writes down every decision and what it saw."""

    def __init__(self) -> None:
        self.decisions: list[Decision] = []
        self.seen: list[tuple[float, int | None, tuple[str, ...]]] = []

    def decide(self, decision: Decision, state: MissionState) -> Action:
        self.decisions.append(decision)
        self.seen.append((state.time, state.stop, tuple(state.uav_status)))
        return Action.FOLLOW_PLAN


def _kinds(recorder: Recorder) -> list[tuple[str, float, int | None, tuple[int, ...]]]:
    return [(d.kind, d.time, d.stop, d.uavs) for d in recorder.decisions]


def test_the_policy_protocol_and_the_default() -> None:
    assert isinstance(Recorder(), Policy) and isinstance(FOLLOW_PLAN, FollowPlan)
    assert FOLLOW_PLAN.decide(Decision("arrive", 0.0, 0), None) is Action.FOLLOW_PLAN  # type: ignore[arg-type]


def test_a_deploy_mission_asks_at_arrivals_launches_and_losses() -> None:
    """Two stops, per_uav unloading, one UAV whose 3.1 m range does not reach its task."""
    tasks = [(3.0, 4.0, 2.0), (3.5, 4.5, 1.0), (20.0, -5.0, 3.0), (21.0, -4.0, 0.0)]
    scenario = make_scenario(tasks, unload="per_uav", range_=3.1)
    plan = Plan("test", "manual", (Stop((3.0, 3.0), (0, 1)), Stop((19.0, -5.0), (3, 2))))
    schedule = evaluate(scenario, plan)
    recorder = Recorder()
    simulate(scenario, plan, policy=recorder)
    expected = []
    for index, stop in enumerate(schedule.stops):
        expected.append(("arrive", stop.arrive, index, ()))
        for uav in schedule.uavs:
            if uav.stop == index:
                expected.append(("launch", uav.launch, index, (uav.uav,)))
    failed = [u for u in schedule.uavs if u.arrival is None]
    assert len(failed) == 1
    expected += [("lost", u.failed_at, 1, (u.uav,)) for u in failed]
    assert sorted(_kinds(recorder), key=lambda d: (d[1], d[0])) == sorted(
        expected, key=lambda d: (d[1], d[0])
    )
    # At the first arrival every UAV is aboard; at the end of the run none is.
    assert recorder.seen[0] == (schedule.stops[0].arrive, 0, ("carried",) * 4)
    assert "carried" not in recorder.seen[-1][2]


def test_a_collect_mission_asks_at_landings_and_losses() -> None:
    """Three UAVs land at stop 0 (recover_time 2 s: they queue); the far one is lost."""
    scenario = collect_scenario(
        [(41.0, 0.0, 0.0), (42.0, 0.0, 0.0), (140.0, 0.0, 0.0)], recover_time=2.0, endurance=40.0
    )
    plan = Plan("test", "manual", (Stop((40.0, 0.0), (0, 1, 2), recover=(0, 1, 2)),))
    schedule = evaluate(scenario, plan)
    assert schedule.collect is not None
    recorder = Recorder()
    outcome = simulate(scenario, plan, policy=recorder)
    assert outcome.collect is not None and outcome.collect.lost_uavs == 1
    landings = [("landing", u.stowed, 0, (u.uav,)) for u in schedule.collect.uavs if not u.lost]
    losses = [("lost", u.lost_at, 0, (u.uav,)) for u in schedule.collect.uavs if u.lost]
    kinds = _kinds(recorder)
    assert [d for d in kinds if d[0] == "landing"] == sorted(landings, key=lambda d: d[1])
    assert [d for d in kinds if d[0] == "lost"] == losses
    assert kinds[:2] == [
        ("arrive", schedule.stops[0].arrive, 0, ()),
        ("launch", schedule.uavs[0].launch, 0, (0, 1, 2)),
    ]
    at_first_landing = recorder.seen[kinds.index(landings[0])][2]
    assert at_first_landing[landings[0][3][0]] == "stowed"


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_asking_a_policy_changes_nothing(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    plan = data.draw(plans(scenario))
    draws: Factors | None = data.draw(st.none() | factors(scenario.task_count))
    recorder = Recorder()
    asked = simulate(scenario, plan, draws, policy=recorder)
    default = simulate(scenario, plan, draws)
    assert (asked.makespan, asked.success, asked.uavs) == (
        default.makespan,
        default.success,
        default.uavs,
    )
    assert asked.raw_events == default.raw_events
    arrivals = [d for d in recorder.decisions if d.kind == "arrive"]
    assert [d.stop for d in arrivals] == list(range(len(plan.stops)))
    assert all(a.time <= b.time for a, b in itertools.pairwise(recorder.decisions))


def test_an_answer_the_model_cannot_follow_is_refused() -> None:
    class Stubborn:
        def decide(self, decision: Decision, state: MissionState) -> Action:
            return "replan"  # type: ignore[return-value]

    class Waiting:
        def decide(self, decision: Decision, state: MissionState) -> Action:
            return Action.wait(1.0)

    scenario = make_scenario([(3.0, 4.0, 2.0)])
    plan = Plan("test", "manual", (Stop((3.0, 3.0), (0,)),))
    with pytest.raises(ValueError, match="not an Action"):
        simulate(scenario, plan, policy=Stubborn())
    # A collect mission asks its policy, but can only follow the plan.
    collect = collect_scenario([(41.0, 0.0, 0.0)], endurance=40.0)
    recover = Plan("test", "manual", (Stop((40.0, 0.0), (0,), recover=(0,)),))
    with pytest.raises(ValueError, match="can only follow the plan"):
        simulate(collect, recover, policy=Waiting())
