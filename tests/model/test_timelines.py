"""Whole mission timelines, computed by hand, asserted exactly (to 1e-9 s).

The scenarios use the paper's Fig. 3 rates: v_max 10 m/s, a 5 m/s², ω 2 rad/s,
τ 1 s, v_R 2 m/s, so v²/a = 20 m separates triangular from trapezoidal legs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dessim.noise import Factors
from dessim.plan import Plan, Stop
from dessim.schedule import evaluate
from dessim.simulation import simulate
from tests.helpers import make_scenario

SQRT2 = math.sqrt(2.0)


def timeline(outcome_events: object) -> list[tuple[str, str, float]]:
    return [(e.kind, e.entity, e.time) for e in outcome_events]  # type: ignore[attr-defined]


def assert_timeline(actual: list[tuple[str, str, float]], expected: list[tuple[str, str, float]]):
    assert [(k, e) for k, e, _ in actual] == [(k, e) for k, e, _ in expected]
    for (kind, entity, got), (_, _, want) in zip(actual, expected, strict=True):
        assert got == pytest.approx(want, abs=1e-9), (kind, entity)


def test_trapezoidal_then_triangular_leg_per_stop() -> None:
    # leg 0: 40 m straight ahead, trapezoid 2 s + 2 s + 2 s; τ = 1; flight 6 m up at 2 m/s.
    # leg 1: quarter turn (π/2 at 2 rad/s), then 10 m triangle of 2·sqrt(2) s.
    scenario = make_scenario([(40.0, 0.0, 6.0), (40.0, 13.0, 8.0)])
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,)), Stop((40.0, 10.0), (1,))))
    outcome = simulate(scenario, plan)
    turn = math.pi / 4.0
    arrive1 = 7.0 + turn + 2.0 * SQRT2
    arrival1 = arrive1 + 1.0 + math.sqrt(3.0**2 + 8.0**2) / 2.0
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
            ("depart", "carrier", 7.0),
            ("leg", "carrier", 7.0),
            ("turn", "carrier", 7.0),
            ("launch", "uav/0", 7.0),
            ("accelerate", "carrier", 7.0 + turn),
            ("decelerate", "carrier", 7.0 + turn + SQRT2),
            ("arrival", "uav/0", 10.0),
            ("arrive", "carrier", arrive1),
            ("unload", "carrier", arrive1),
            ("depart", "carrier", arrive1 + 1.0),
            ("launch", "uav/1", arrive1 + 1.0),
            ("arrival", "uav/1", arrival1),
            ("end", "mission", arrival1),
        ],
    )
    assert outcome.makespan == pytest.approx(arrival1, abs=1e-9)
    assert outcome.carrier_distance == pytest.approx(50.0)
    assert outcome.success


def test_per_stop_and_per_uav_unloading() -> None:
    # Two UAVs at one stop directly at the start (a zero-length leg: no motion at all).
    tasks = [(0.0, 0.0, 4.0), (0.0, 0.0, 8.0)]
    plan = Plan("test", "hand", (Stop((0.0, 0.0), (1, 0)),))
    per_stop = simulate(make_scenario(tasks, unload="per_stop"), plan)
    # one τ for the stop: both launch at 1 s; flights of 8 m and 4 m at 2 m/s
    assert [(u.task, u.launch, u.arrival) for u in per_stop.uavs] == [(1, 1.0, 5.0), (0, 1.0, 3.0)]
    per_uav = simulate(make_scenario(tasks, unload="per_uav"), plan)
    # τ per UAV in turn: launches at 1 s and 2 s
    assert [(u.task, u.launch, u.arrival) for u in per_uav.uavs] == [(1, 1.0, 5.0), (0, 2.0, 4.0)]
    kinds = [(e.kind, e.time) for e in per_uav.events if e.entity == "carrier"]
    assert kinds == [("leg", 0.0), ("arrive", 0.0), ("unload", 0.0), ("unload", 1.0),
                     ("depart", 2.0)]  # fmt: skip


def test_zero_length_leg_keeps_heading_for_the_next_turn() -> None:
    # heading π/2 at the start; the first stop is the start itself, the second is
    # straight behind (bearing -π/2): a full half turn, π at 2 rad/s = π/2 s.
    scenario = make_scenario([(0.0, 0.0, 2.0), (0.0, -40.0, 2.0)], heading=math.pi / 2)
    plan = Plan("test", "hand", (Stop((0.0, 0.0), (0,)), Stop((0.0, -40.0), (1,))))
    schedule = evaluate(scenario, plan)
    assert schedule.stops[0].arrive == 0.0
    assert schedule.stops[1].arrive == pytest.approx(1.0 + math.pi / 2.0 + 6.0, abs=1e-12)
    outcome = simulate(scenario, plan)
    assert outcome.makespan == pytest.approx(1.0 + math.pi / 2.0 + 6.0 + 1.0 + 1.0, abs=1e-9)


def test_turn_that_wraps_past_pi_in_a_mission() -> None:
    # heading 3.0 rad; the stop lies at bearing -3.0 rad: the short turn is 2π - 6 rad.
    end = (20.0 * math.cos(-3.0), 20.0 * math.sin(-3.0))
    scenario = make_scenario([(end[0], end[1], 0.0)], heading=3.0)
    plan = Plan("test", "hand", (Stop(end, (0,)),))
    outcome = simulate(scenario, plan)
    turn = (2.0 * math.pi - 6.0) / 2.0
    assert outcome.makespan == pytest.approx(turn + 4.0 + 1.0, abs=1e-9)  # 20 m = v²/a: 2v/a


def test_uav_runs_dry_under_the_endurance_battery() -> None:
    # range 10 m at 2 m/s = 5 s of flight. A flight factor of 0.5 flies at 1 m/s, so the
    # 8 m flight would take 8 s: the UAV runs dry after 5 s, 5 m along its path.
    scenario = make_scenario([(0.0, 0.0, 8.0)], range_=10.0, battery="endurance")
    plan = Plan("test", "hand", (Stop((0.0, 0.0), (0,)),))
    factors = Factors(np.ones(1), np.array([0.5]), np.ones(1))
    outcome = simulate(scenario, plan, factors)
    (uav,) = outcome.uavs
    assert not outcome.success and outcome.failed_uavs == 1
    assert uav.arrival is None
    assert uav.failed_at == pytest.approx(1.0 + 5.0, abs=1e-9)
    assert uav.failure_position == pytest.approx((0.0, 0.0, 5.0), abs=1e-9)
    assert uav.energy_left == 0.0
    assert [e.kind for e in outcome.events][-2:] == ["depleted", "end"]
    assert outcome.makespan == pytest.approx(6.0, abs=1e-9)
    # The same slow flight under the distance battery arrives: 8 m ≤ 10 m at any speed.
    distance = make_scenario([(0.0, 0.0, 8.0)], range_=10.0, battery="distance")
    arrived = simulate(distance, plan, factors)
    assert arrived.success and arrived.uavs[0].arrival == pytest.approx(9.0, abs=1e-9)
    assert arrived.uavs[0].energy_left == pytest.approx(0.2, abs=1e-12)


def test_noise_factors_scale_speed_and_tau() -> None:
    # leg factor 0.5: v_max 5 m/s, 40 m ≥ 25/5 → 40/5 + 5/5 = 9 s; τ factor 2 → 2 s;
    # flight factor 3: 6 m at 6 m/s = 1 s.
    scenario = make_scenario([(40.0, 0.0, 6.0)])
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,)),))
    factors = Factors(np.array([0.5]), np.array([3.0]), np.array([2.0]))
    assert simulate(scenario, plan, factors).makespan == pytest.approx(12.0, abs=1e-9)
    assert evaluate(scenario, plan, factors).makespan == pytest.approx(12.0, abs=1e-9)
