"""The closed-loop model (dessim/operations.py) and the built-in policies (policies/).

Hand-computed timelines, asserted exactly, on the paper's Fig. 3 rates (v_max 10 m/s,
a 5 m/s², ω 2 rad/s, τ 1 s, v_R 2 m/s): a 40 m leg straight ahead takes 2 s + 2 s + 2 s
(accelerate, cruise, decelerate). Then the properties: with faults and noise off, every
built-in policy is the open-loop run; under noise and faults no policy launches more
UAVs than carried or one not aboard, no energy goes below zero, event times never go
back, and no task is served twice.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dessim.faults import FaultDraws, FaultSpec, FaultStream, RepairTime
from dessim.kinematics import flight_distance, within_range
from dessim.noise import FactorDistribution, Factors, NoiseSpec, draw_block
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario
from dessim.simulation import operate, simulate
from policies import build_policy
from tests.helpers import make_scenario
from tests.strategies import factors, plans, scenarios

POLICIES = ("open_loop", "replan", "guard", "spare")


def timeline(outcome: object) -> list[tuple[str, str, float]]:
    return [(e.kind, e.entity, e.time) for e in outcome.events]  # type: ignore[attr-defined]


def assert_timeline(
    actual: list[tuple[str, str, float]], expected: list[tuple[str, str, float]]
) -> None:
    assert [(k, e) for k, e, _ in actual] == [(k, e) for k, e, _ in expected]
    for (kind, entity, got), (_, _, want) in zip(actual, expected, strict=True):
        assert got == pytest.approx(want, abs=1e-9), (kind, entity)


def with_uavs(scenario: Scenario, uavs: int) -> Scenario:
    return dataclasses.replace(scenario, carrier=dataclasses.replace(scenario.carrier, uavs=uavs))


def faults(spec: FaultSpec, m: int, seed: int = 7, **arrays: list[float]) -> FaultDraws:
    """Fault draws by hand: no launch fails, no UAV fails, full batteries unless given."""
    return FaultDraws(
        spec,
        np.array(arrays.get("launch_u", [1.0] * m)),
        np.array(arrays.get("failure_after", [math.inf] * m)),
        np.array(arrays.get("capacity", [1.0] * m)),
        seed=seed,
    )


def ones(m: int, draws: FaultDraws | None = None, flight: list[float] | None = None) -> Factors:
    one = np.ones(m)
    return Factors(one, one if flight is None else np.array(flight), one, faults=draws)


# One stop 40 m ahead, one task 6 m above it (a 3 s flight); arrive 6, launch 7.
ONE_TASK = make_scenario([(40.0, 0.0, 6.0)])
ONE_STOP = Plan("test", "hand", (Stop((40.0, 0.0), (0,)),))
APPROACH = [
    ("start", "mission", 0.0),
    ("leg", "carrier", 0.0),
    ("accelerate", "carrier", 0.0),
    ("cruise", "carrier", 2.0),
    ("decelerate", "carrier", 4.0),
    ("arrive", "carrier", 6.0),
    ("unload", "carrier", 6.0),
]


def test_a_launch_failure_with_spare() -> None:
    """The launch at 7 fails; the spare is unloaded at once (τ) and flies at 8: 8 + 3."""
    spec = FaultSpec(launch_failure=0.5)
    assert not FaultStream(spec, np.random.default_rng(7)).spare()[0]  # the spare's draw
    scenario = with_uavs(ONE_TASK, 2)
    outcome = operate(
        scenario, ONE_STOP, ones(1, faults(spec, 1, launch_u=[0.1])), build_policy("spare")
    )
    assert_timeline(
        timeline(outcome),
        [
            *APPROACH,
            ("fault", "uav/0", 7.0),
            ("action", "carrier", 7.0),
            ("unload", "carrier", 7.0),
            ("depart", "carrier", 8.0),
            ("launch", "uav/1", 8.0),
            ("arrival", "uav/1", 11.0),
            ("end", "mission", 11.0),
        ],
    )
    assert outcome.success and outcome.tasks_served == 1 and outcome.mission_time == 11.0
    assert outcome.faults["launch_failure"] == 1 and outcome.policy_actions == 1
    # Open loop gives the task up at the failed launch: nothing more happens.
    alone = operate(scenario, ONE_STOP, ones(1, faults(spec, 1, launch_u=[0.1])))
    assert not alone.success and alone.tasks_served == 0 and alone.makespan == 7.0
    assert alone.mission_time == 7.0 and alone.tasks_served_fraction == 0.0


def test_a_uav_lost_mid_flight_with_spare() -> None:
    """UAV 0 fails 1.5 s into its 3 s flight (3 m up); the carrier, idle at its stop, makes
    a new stop where it is (a leg of 0 m), unloads a spare (τ) and it flies 3 s."""
    spec = FaultSpec(uav_failure=0.1)
    assert not FaultStream(spec, np.random.default_rng(7)).spare()[1] < 3.0  # the spare's
    scenario = with_uavs(ONE_TASK, 2)
    draws = faults(spec, 1, failure_after=[1.5])
    outcome = operate(scenario, ONE_STOP, ones(1, draws), build_policy("spare"))
    assert_timeline(
        timeline(outcome),
        [
            *APPROACH,
            ("depart", "carrier", 7.0),
            ("launch", "uav/0", 7.0),
            ("fault", "uav/0", 8.5),
            ("lost", "uav/0", 8.5),
            ("action", "carrier", 8.5),
            ("leg", "carrier", 8.5),
            ("arrive", "carrier", 8.5),
            ("unload", "carrier", 8.5),
            ("depart", "carrier", 9.5),
            ("launch", "uav/1", 9.5),
            ("arrival", "uav/1", 12.5),
            ("end", "mission", 12.5),
        ],
    )
    lost = next(e for e in outcome.events if e.kind == "fault")
    assert lost.data["fault"] == "uav_failure" and lost.data["position"] == [40.0, 0.0, 3.0]
    assert outcome.success and outcome.faults["uav_failure"] == 1
    assert [u.failed_at for u in outcome.uavs] == [8.5, None]


def test_a_carrier_breakdown_on_one_leg() -> None:
    """The breakdown comes g s into the drive (the replication's draw, inside the cruise);
    the carrier stands there 10 s, then cruises and decelerates as planned."""
    spec = FaultSpec(carrier_breakdown=0.2, repair=RepairTime(10.0))
    draws = faults(spec, 1, seed=16)
    stream = draws.stream()
    g, repair = stream.next_breakdown()
    assert 2.0 < g < 4.0 and repair == 10.0 and stream.next_breakdown()[0] > 10.0
    outcome = operate(ONE_TASK, ONE_STOP, ones(1, draws))
    assert_timeline(
        timeline(outcome),
        [
            ("start", "mission", 0.0),
            ("leg", "carrier", 0.0),
            ("accelerate", "carrier", 0.0),
            ("cruise", "carrier", 2.0),
            ("fault", "carrier", g),
            ("repaired", "carrier", g + 10.0),
            ("decelerate", "carrier", 14.0),
            ("arrive", "carrier", 16.0),
            ("unload", "carrier", 16.0),
            ("depart", "carrier", 17.0),
            ("launch", "uav/0", 17.0),
            ("arrival", "uav/0", 20.0),
            ("end", "mission", 20.0),
        ],
    )
    fault = next(e for e in outcome.events if e.kind == "fault")
    assert fault.data["position"] == pytest.approx([10.0 + 10.0 * (g - 2.0), 0.0, 0.0])
    assert outcome.faults["carrier_breakdown"] == 1 and outcome.success


def test_a_guard_move_closer() -> None:
    """Endurance battery (30 m at 2 m/s: 15 s), UAV speed uniform with half-width 0.2: the
    q = 0.25 quantile is 0.9, a pessimistic reach of 27 m. The task is 28 m away: the
    carrier turns a quarter (π/4 s) and drives 1 m closer (a 2·√(d/5) s triangle, d = 1 m
    and the hair inside the circle that guard keeps: 27·1e-9 m)."""
    scenario = make_scenario([(40.0, 28.0, 0.0)], battery="endurance")
    noise = NoiseSpec(uav_speed=FactorDistribution("uniform", 0.2 / math.sqrt(3.0)))
    guard = build_policy("guard", {"q": 0.25}, noise)
    outcome = operate(scenario, ONE_STOP, None, guard, noise=noise)
    ramp = math.sqrt((28.0 - 27.0 * (1.0 - 1e-9)) / 5.0)
    arrive = 6.0 + math.pi / 4.0 + 2.0 * ramp
    flight = 27.0 * (1.0 - 1e-9) / 2.0
    assert_timeline(
        timeline(outcome),
        [
            ("start", "mission", 0.0),
            ("leg", "carrier", 0.0),
            ("accelerate", "carrier", 0.0),
            ("cruise", "carrier", 2.0),
            ("decelerate", "carrier", 4.0),
            ("arrive", "carrier", 6.0),
            ("action", "carrier", 6.0),
            ("depart", "carrier", 6.0),
            ("leg", "carrier", 6.0),
            ("turn", "carrier", 6.0),
            ("accelerate", "carrier", 6.0 + math.pi / 4.0),
            ("decelerate", "carrier", 6.0 + math.pi / 4.0 + ramp),
            ("arrive", "carrier", arrive),
            ("unload", "carrier", arrive),
            ("depart", "carrier", arrive + 1.0),
            ("launch", "uav/0", arrive + 1.0),
            ("arrival", "uav/0", arrive + 1.0 + flight),
            ("end", "mission", arrive + 1.0 + flight),
        ],
    )
    stop = next(e for e in outcome.events if e.kind == "arrive" and e.data["stop"] == 1)
    assert stop.data["position"] == pytest.approx([40.0, 1.0], abs=1e-6)
    # Open loop flies the 28 m from the stop: 14 s.
    assert simulate(scenario, ONE_STOP).makespan == 7.0 + 14.0


def test_a_replan_after_one_slow_flight() -> None:
    """Endurance battery, 30 m (15 s). UAV 0 flies at half speed (6 s, arrives at 13),
    while the carrier drives 100 m to stop 1 (12 s: arrive at 19). Realised factor 0.5:
    the estimated reach is 15 m, and task 1 is 20 m from stop 1. Open loop launches there
    and the UAV (at half speed too) runs dry after 15 m at 35; replan (tsp) moves the stop
    to 15 m from the task (5 m on, a 2 s triangle), and the flight lands at 22 + 15."""
    scenario = make_scenario([(40.0, 0.0, 6.0), (160.0, 0.0, 0.0)], battery="endurance")
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,)), Stop((140.0, 0.0), (1,))))
    slow = ones(2, flight=[0.5, 0.5])
    closed = operate(scenario, plan, slow)
    assert closed.makespan == 35.0 and closed.tasks_served == 1
    assert (
        closed == operate(scenario, plan, slow) and simulate(scenario, plan, slow).makespan == 35.0
    )
    outcome = operate(scenario, plan, slow, build_policy("replan"))
    drive = [
        ("start", "mission", 0.0),
        ("leg", "carrier", 0.0),
        ("accelerate", "carrier", 0.0),
        ("cruise", "carrier", 2.0),
        ("decelerate", "carrier", 4.0),
        ("arrive", "carrier", 6.0),
        ("unload", "carrier", 6.0),
        ("depart", "carrier", 7.0),
        ("leg", "carrier", 7.0),
        ("accelerate", "carrier", 7.0),
        ("launch", "uav/0", 7.0),
        ("cruise", "carrier", 9.0),
        ("arrival", "uav/0", 13.0),
        ("decelerate", "carrier", 17.0),
        ("arrive", "carrier", 19.0),
    ]
    assert_timeline(
        timeline(outcome),
        [
            *drive,
            ("action", "carrier", 19.0),
            ("depart", "carrier", 19.0),
            ("leg", "carrier", 19.0),
            ("accelerate", "carrier", 19.0),
            ("decelerate", "carrier", 20.0),
            ("arrive", "carrier", 21.0),
            ("unload", "carrier", 21.0),
            ("depart", "carrier", 22.0),
            ("launch", "uav/1", 22.0),
            ("arrival", "uav/1", 37.0),
            ("end", "mission", 37.0),
        ],
    )
    assert outcome.success and outcome.policy_actions == 1


# Properties -----------------------------------------------------------------------------


def _within_range(scenario: Scenario, plan: Plan) -> bool:
    return all(
        within_range(flight_distance(stop.position, scenario.tasks[t]), scenario.uav.range)
        for stop in plan.stops
        for t in stop.tasks
    )


@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.data())
def test_the_closed_loop_model_is_the_open_loop_one_without_faults(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    if data.draw(st.booleans()):
        carrier = dataclasses.replace(scenario.carrier, return_to_start=True)
        scenario = dataclasses.replace(scenario, carrier=carrier)
    plan = data.draw(plans(scenario))
    drawn = data.draw(st.one_of(st.none(), factors(scenario.task_count)))
    expected, got = simulate(scenario, plan, drawn), operate(scenario, plan, drawn)
    assert (got.makespan, got.carrier_distance, got.success, got.uavs) == (
        expected.makespan,
        expected.carrier_distance,
        expected.success,
        expected.uavs,
    )

    def order(e: tuple) -> tuple:  # type: ignore[type-arg]
        return (e[0], e[1], e[2])

    assert sorted(got.raw_events, key=order) == sorted(expected.raw_events, key=order)


@settings(max_examples=80, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.data())
def test_without_noise_and_faults_every_policy_is_open_loop(data: st.DataObject) -> None:
    scenario = data.draw(scenarios(max_tasks=5))
    plan = data.draw(plans(scenario))
    assume(_within_range(scenario, plan))
    scenario = with_uavs(scenario, scenario.task_count + data.draw(st.integers(0, 2)))
    expected = simulate(scenario, plan)
    for name in POLICIES:
        got = operate(scenario, plan, None, build_policy(name))
        assert (got.makespan, got.carrier_distance, got.success, got.uavs) == (
            expected.makespan,
            expected.carrier_distance,
            expected.success,
            expected.uavs,
        ), name
        assert got.policy_actions == 0


NOISY = NoiseSpec(
    carrier_speed=FactorDistribution("lognormal", 0.2),
    uav_speed=FactorDistribution("lognormal", 0.3),
    unload_time=FactorDistribution("gamma", 0.3),
    faults=FaultSpec(
        launch_failure=0.2,
        uav_failure=0.05,
        carrier_breakdown=0.05,
        repair=RepairTime(5.0, FactorDistribution("lognormal", 0.5)),
        battery_capacity=FactorDistribution("uniform", 0.1),
    ),
)


@settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.data(), st.integers(0, 2**32 - 1), st.sampled_from(POLICIES))
def test_invariants_under_noise_and_faults(data: st.DataObject, seed: int, name: str) -> None:
    scenario = data.draw(scenarios(max_tasks=5))
    scenario = with_uavs(scenario, scenario.task_count + data.draw(st.integers(0, 3)))
    plan = data.draw(plans(scenario))
    drawn = draw_block(NOISY, np.random.default_rng(seed), 1, scenario.task_count).row(0)
    outcome = operate(scenario, plan, drawn, build_policy(name, {}, NOISY), noise=NOISY)
    times = [e.time for e in outcome.events]
    assert times == sorted(times)
    launches = [e for e in outcome.events if e.kind in ("launch",)]
    failed_launches = [
        e for e in outcome.events if e.kind == "fault" and e.data["fault"] == "launch_failure"
    ]
    assert len(launches) + len(failed_launches) <= scenario.carrier.uavs
    uav_ids = [e.entity for e in [*launches, *failed_launches]]
    assert len(uav_ids) == len(set(uav_ids))  # a UAV leaves the carrier once
    assert all(u.energy_left >= 0.0 for u in outcome.uavs)
    assert all(e.data.get("energy_left", 0.0) >= 0.0 for e in outcome.events)
    served = [e.data["task"] for e in outcome.events if e.kind == "arrival"]
    assert len(served) == len(set(served)) == outcome.tasks_served
    assert outcome.success == (outcome.tasks_served == scenario.task_count)
    assert outcome.mission_time <= outcome.makespan


def test_faults_come_from_a_stream_apart_from_the_factors() -> None:
    """Adding faults changes no factor of a seed; the same seed gives the same faults."""
    noise = NoiseSpec(uav_speed=FactorDistribution("lognormal", 0.3))
    plain = draw_block(noise, np.random.default_rng(5), 4, 6)
    faulty = draw_block(
        dataclasses.replace(noise, faults=NOISY.faults), np.random.default_rng(5), 4, 6
    )
    for name in ("leg", "flight", "unload", "service", "return_leg"):
        np.testing.assert_array_equal(getattr(plain, name), getattr(faulty, name))
    np.testing.assert_array_equal(plain.extra_leg_array(), faulty.extra_leg_array())
    assert plain.faults is None and faulty.faults is not None
    again = draw_block(NOISY, np.random.default_rng(5), 4, 6).faults
    assert again is not None
    np.testing.assert_array_equal(again.launch_u, faulty.faults.launch_u)
    np.testing.assert_array_equal(again.seeds, faulty.faults.seeds)


def test_a_policy_answer_the_run_cannot_carry_out_is_refused() -> None:
    from dessim.policy import Action

    class Greedy:
        def decide(self, decision, state):  # type: ignore[no-untyped-def]
            return Action.spare(0) if decision.kind == "arrive" else Action.FOLLOW_PLAN

    with pytest.raises(ValueError, match="needs no spare"):
        operate(ONE_TASK, ONE_STOP, None, Greedy())


class _Watcher:
    """Wraps a policy and writes down, at each decision, what its snapshot showed."""

    def __init__(self, inner: object) -> None:
        self.inner, self.seen = inner, []  # type: ignore[var-annotated]

    def begin(self) -> None:
        getattr(self.inner, "begin", lambda: None)()

    def decide(self, decision, state):  # type: ignore[no-untyped-def]
        views = [(u.uav, u.status) for u in state.uavs]
        self.seen.append(
            (state.time, set(state.tasks_done), set(state.realised_uav_factors), views)
        )
        return self.inner.decide(decision, state)  # type: ignore[attr-defined]


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(st.data(), st.integers(0, 2**32 - 1), st.sampled_from(("spare", "replan")))
def test_a_snapshot_shows_no_flight_end_before_it_comes(
    data: st.DataObject, seed: int, name: str
) -> None:
    """The snapshot is computed when read, from the run's records, which know each
    flight's end from take-off: it must still show a task done, a realised factor or an
    ended status only once that flight's end has come."""
    scenario = data.draw(scenarios(max_tasks=5))
    scenario = with_uavs(scenario, scenario.task_count + 2)
    plan = data.draw(plans(scenario))
    drawn = draw_block(NOISY, np.random.default_rng(seed), 1, scenario.task_count).row(0)
    watcher = _Watcher(build_policy(name, {}, NOISY))
    outcome = operate(scenario, plan, drawn, watcher, noise=NOISY)
    ends = {u.uav: u.arrival if u.arrival is not None else u.failed_at for u in outcome.uavs}
    for time, done, realised, views in watcher.seen:
        for task in done:
            assert any(u.task == task and u.arrival is not None and u.arrival <= time
                       for u in outcome.uavs)  # fmt: skip
        for task in realised:
            assert any(u.task == task and ends[u.uav] <= time for u in outcome.uavs)
        for uav, status in views:
            ended = status not in ("flying", "failed", "aborted")
            assert ended == (ends[uav] <= time) or status in ("failed", "aborted"), (uav, status)
