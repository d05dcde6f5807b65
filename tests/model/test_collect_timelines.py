"""Collect missions computed by hand, asserted exactly (to 1e-9 s) in all three engines.

Rates as in test_timelines: v_max 10 m/s, a 5 m/s², ω 2 rad/s, τ 1 s, v_R 2 m/s; a
40 m leg from rest to rest takes 2 + 2 + 2 s, so the carrier reaches (40, 0) at 6 s
and launches at 7 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dessim.batch import evaluate_block
from dessim.noise import FactorBlock, Factors
from dessim.plan import Plan, Stop
from dessim.results import CollectUAV
from dessim.scenario import CarrierSpec, Scenario, UAVSpec
from dessim.schedule import evaluate
from dessim.simulation import Outcome, simulate
from tests.model.test_timelines import assert_timeline, timeline


def collect_scenario(
    tasks: list[tuple[float, float, float]],
    *,
    service: float | tuple[float, ...] = 0.0,
    recover_time: float = 0.0,
    speed: float = 2.0,
    endurance: float = 50.0,
    return_to_start: bool = False,
    unload: str = "per_stop",
) -> Scenario:
    carrier = CarrierSpec(
        start=(0.0, 0.0),
        heading=0.0,
        max_speed=10.0,
        acceleration=5.0,
        turn_rate=2.0,
        unload_time=1.0,
        unload=unload,  # type: ignore[arg-type]
        uavs=len(tasks),
        return_to_start=return_to_start,
        recover_time=recover_time,
    )
    uav = UAVSpec(speed, speed * endurance, "endurance", service)
    return Scenario("test", carrier, uav, tuple(tasks), mission="collect")


def run_all(scenario: Scenario, plan: Plan, factors: Factors | None = None) -> Outcome:
    """SimPy's outcome, after checking that the closed form and the batch engine agree."""
    outcome = simulate(scenario, plan, factors)
    schedule = evaluate(scenario, plan, factors)
    row = factors or Factors.ones(scenario.task_count)
    block = FactorBlock(
        row.leg[None, :],
        row.flight[None, :],
        row.unload[None, :],
        None if row.service is None else row.service[None, :],
        np.array([row.return_leg]),
        None if row.extra_leg is None else row.extra_leg[None, :],
    )
    batch = evaluate_block(scenario, plan, block)
    assert outcome.collect is not None and schedule.collect is not None
    assert batch.collect is not None
    assert schedule.makespan == pytest.approx(outcome.makespan, abs=1e-9)
    assert batch.makespan[0] == pytest.approx(outcome.makespan, abs=1e-9)
    for s, c in zip(outcome.collect.uavs, schedule.collect.uavs, strict=True):
        assert s == c
        if c.stowed is not None:
            assert batch.collect.stowed[0, c.task] == pytest.approx(c.stowed, abs=1e-9)
        else:
            assert batch.collect.lost_at[0, c.task] == pytest.approx(c.lost_at, abs=1e-9)
    assert schedule.collect.carrier_wait_time == pytest.approx(
        outcome.collect.carrier_wait_time, abs=1e-9
    )
    return outcome


def uav(outcome: Outcome, task: int) -> CollectUAV:
    assert outcome.collect is not None
    (found,) = [u for u in outcome.collect.uavs if u.task == task]
    return found


def test_launch_and_wait_for_one_uav() -> None:
    # Launch at 7 s; 6 m up at 2 m/s: at the task at 10 s; service 4 s: 14 s; back down
    # 3 s: over the stop at 17 s; landing 2 s: stowed at 19 s; the carrier leaves then.
    scenario = collect_scenario([(40.0, 0.0, 6.0)], service=4.0, recover_time=2.0)
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,), (0,)),))
    outcome = run_all(scenario, plan)
    assert_timeline(
        timeline(outcome.events),
        [
            ("start", "mission", 0.0),
            ("leg", "carrier", 0.0),
            ("accelerate", "carrier", 0.0),
            ("cruise", "carrier", 2.0),
            ("decelerate", "carrier", 4.0),
            ("arrive", "carrier", 6.0),
            ("unload", "carrier", 6.0),
            ("launch", "uav/0", 7.0),
            ("serving", "uav/0", 10.0),
            ("returning", "uav/0", 14.0),
            ("waiting", "uav/0", 17.0),
            ("landing", "uav/0", 17.0),
            ("stowed", "uav/0", 19.0),
            ("depart", "carrier", 19.0),
            ("end", "mission", 19.0),
        ],
    )
    assert outcome.makespan == 19.0 and outcome.success
    summary = outcome.collect
    assert summary is not None
    assert summary.carrier_wait_time == 12.0  # 7 s (launch) to 19 s (stowed)
    assert summary.max_airtime_fraction == 12.0 / 50.0
    assert (summary.landed_uavs, summary.lost_uavs) == (1, 0)
    assert outcome.uavs[0].energy_left == pytest.approx(1.0 - 12.0 / 50.0)
    assert outcome.to_dict()["carrier_wait_time"] == 12.0


def test_noise_swaps_the_landing_order() -> None:
    # Two UAVs launched at 7 s from (40, 0), 6 m and 8 m up, no service, 5 s to land.
    # Without noise task 0 is back first (13 s), lands 13-18; task 1 (back at 15 s)
    # hovers until 18 and lands 18-23.
    scenario = collect_scenario([(40.0, 0.0, 6.0), (40.0, 0.0, 8.0)], recover_time=5.0)
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0, 1), (0, 1)),))
    plain = run_all(scenario, plan)
    assert (uav(plain, 0).landing, uav(plain, 0).stowed) == (13.0, 18.0)
    assert (uav(plain, 1).reached, uav(plain, 1).landing, uav(plain, 1).stowed) == (
        15.0,
        18.0,
        23.0,
    )
    # Task 0's UAV at half speed (1 m/s) is back at 7 + 12 = 19 s: task 1 lands first,
    # 15-20, and task 0 hovers from 19 to 20 and lands 20-25.
    factors = Factors(np.ones(2), np.array([0.5, 1.0]), np.ones(2), np.ones(2), 1.0, np.ones(2))
    noisy = run_all(scenario, plan, factors)
    assert (uav(noisy, 1).landing, uav(noisy, 1).stowed) == (15.0, 20.0)
    assert (uav(noisy, 0).reached, uav(noisy, 0).landing, uav(noisy, 0).stowed) == (
        19.0,
        20.0,
        25.0,
    )
    assert noisy.makespan == 25.0
    landings = [e.entity for e in noisy.events if e.kind == "landing"]
    assert landings == ["uav/1", "uav/0"]  # uav/0 is task 0's (launch order)


def test_equal_arrivals_land_by_task_index() -> None:
    # Two identical tasks launched in the order [1, 0]: both are back at 13 s; the lower
    # task index lands first.
    scenario = collect_scenario([(40.0, 0.0, 6.0), (40.0, 0.0, 6.0)], recover_time=1.0)
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (1, 0), (0, 1)),))
    outcome = run_all(scenario, plan)
    assert (uav(outcome, 0).landing, uav(outcome, 1).landing) == (13.0, 14.0)


# A UAV launched at (40, 0) towards a task on the ground at (40, 30), 20 m/s: 1.5 s
# out, no service, 1.5 s to the rendezvous stop (40, 60): there at 10 s. The carrier
# turns a quarter (π/2 at 2 rad/s = π/4 s) and drives 60 m (60/10 + 10/5 = 8 s):
# there at 7 + π/4 + 8 s; the rendezvous launches nothing, so no unload.
LEAPFROG = Plan("test", "hand", (Stop((40.0, 0.0), (0,)), Stop((40.0, 60.0), (), (0,))))
CARRIER_THERE = 15.0 + math.pi / 4.0


def test_a_uav_hovers_at_a_later_stop_until_the_carrier_comes() -> None:
    scenario = collect_scenario([(40.0, 30.0, 0.0)], speed=20.0, recover_time=1.0)
    outcome = run_all(scenario, LEAPFROG)
    flight = uav(outcome, 0)
    assert flight.reached == pytest.approx(10.0, abs=1e-12)
    assert flight.landing == pytest.approx(CARRIER_THERE, abs=1e-9)
    assert flight.stowed == pytest.approx(CARRIER_THERE + 1.0, abs=1e-9)
    assert outcome.makespan == pytest.approx(CARRIER_THERE + 1.0, abs=1e-9)
    kinds = [(e.kind, e.entity) for e in outcome.events]
    assert kinds.index(("waiting", "uav/0")) < kinds.index(("arrive", "carrier"), 6)
    assert outcome.collect is not None
    assert outcome.collect.carrier_wait_time == pytest.approx(1.0, abs=1e-9)  # only at stop 1


def test_a_uav_runs_dry_while_it_hovers() -> None:
    # Endurance 8 s: the UAV hovering over (40, 60) since 10 s runs dry at 7 + 8 = 15 s,
    # before the carrier gets there (15.785 s). It is lost there, on the ground point's
    # vertical; the carrier does not wait for it.
    scenario = collect_scenario([(40.0, 30.0, 0.0)], speed=20.0, recover_time=1.0, endurance=8.0)
    outcome = run_all(scenario, LEAPFROG)
    flight = uav(outcome, 0)
    assert flight.lost and flight.lost_at == 15.0
    assert flight.lost_position == (40.0, 60.0, 0.0)
    assert flight.landing is None and flight.stowed is None
    assert not outcome.success and outcome.failed_uavs == 1
    assert outcome.makespan == 15.0  # the mission ends with its last UAV
    assert [e.kind for e in outcome.events][-2:] == ["lost", "end"]
    assert outcome.uavs[0].failed_at == 15.0 and outcome.uavs[0].arrival is None
    assert outcome.collect is not None and outcome.collect.max_airtime_fraction == 1.0


def test_a_uav_whose_landing_cannot_end_in_time_never_takes_the_pad() -> None:
    # Endurance 10 s: dry at 17 s. Its turn comes when the carrier arrives (15.785 s), but
    # a 2 s landing would end after 17 s: it never lands and is lost at 17 s over the
    # stop; the carrier leaves at once (it knows the battery level).
    scenario = collect_scenario(
        [(40.0, 30.0, 0.0)], speed=20.0, recover_time=2.0, endurance=10.0, return_to_start=True
    )
    outcome = run_all(scenario, LEAPFROG)
    flight = uav(outcome, 0)
    assert flight.lost_at == 17.0 and flight.lost_position == (40.0, 60.0, 0.0)
    (depart,) = [e for e in outcome.events if e.kind == "depart" and e.data["stop"] == 1]
    assert depart.time == pytest.approx(CARRIER_THERE, abs=1e-9)
    assert not [e for e in outcome.events if e.kind == "landing"]


def test_a_uav_runs_dry_on_its_way_back() -> None:
    # 6 m up at 2 m/s (3 s), 10 s of service, then back down: endurance 15 s runs out
    # 2 s into the return, 4 m along it: at (40, 0, 2) at 7 + 15 = 22 s.
    scenario = collect_scenario([(40.0, 0.0, 6.0)], service=10.0, endurance=15.0)
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,), (0,)),))
    outcome = run_all(scenario, plan)
    flight = uav(outcome, 0)
    assert flight.lost_at == 22.0
    assert flight.lost_position == pytest.approx((40.0, 0.0, 2.0), abs=1e-12)
    assert flight.reached is None and flight.returning == 20.0


def test_return_to_start_on_a_collect_mission() -> None:
    # The launch-and-wait mission above, then home: a half turn (π/2 s) and 40 m (6 s).
    scenario = collect_scenario(
        [(40.0, 0.0, 6.0)], service=4.0, recover_time=2.0, return_to_start=True
    )
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,), (0,)),))
    outcome = run_all(scenario, plan)
    home = 19.0 + math.pi / 2.0 + 6.0
    assert outcome.makespan == pytest.approx(home, abs=1e-9)
    assert outcome.carrier_distance == 80.0
    assert [e.kind for e in outcome.events][-2:] == ["home", "end"]
    assert uav(outcome, 0).stowed == 19.0


def test_per_uav_unloading_launches_in_turn() -> None:
    # τ per UAV: launches at 7 and 8 s; each 6 m up and back, no service: back at 13 and
    # 14 s; landing 0.5 s each.
    scenario = collect_scenario(
        [(40.0, 0.0, 6.0), (40.0, 0.0, 6.0)], recover_time=0.5, unload="per_uav"
    )
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0, 1), (1, 0)),))
    outcome = run_all(scenario, plan)
    assert [(u.launch, u.landing, u.stowed) for u in outcome.collect.uavs] == [  # type: ignore[union-attr]
        (7.0, 13.0, 13.5),
        (8.0, 14.0, 14.5),
    ]
