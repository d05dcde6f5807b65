"""``carrier.return_to_start`` on a deploy mission: hand-computed timelines (to 1e-9 s),
the three engines in agreement, and the scenario contract (file, dump, refusals).

Rates as in test_timelines: v_max 10 m/s, a 5 m/s², ω 2 rad/s, τ 1 s, v_R 2 m/s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dessim.batch import evaluate_block
from dessim.errors import InputError
from dessim.noise import FactorBlock, Factors
from dessim.plan import Plan, Stop
from dessim.scenario import parse_scenario_text, scenario_to_mapping
from dessim.schedule import evaluate
from dessim.simulation import simulate
from tests.helpers import make_scenario
from tests.model.test_timelines import assert_timeline, timeline

PLAN = Plan("test", "hand", (Stop((40.0, 0.0), (0,)),))


def test_return_leg_ends_the_mission_after_the_last_arrival() -> None:
    # Out: 40 m trapezoid (2 + 2 + 2 s), τ 1 s, depart 7 s; the UAV flies 6 m up: arrives 10 s.
    # Back: a half turn (π at 2 rad/s = π/2 s), then the same 40 m trapezoid, 6 s.
    scenario = make_scenario([(40.0, 0.0, 6.0)], return_to_start=True)
    home = 7.0 + math.pi / 2.0 + 6.0
    outcome = simulate(scenario, PLAN)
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
            ("accelerate", "carrier", 7.0 + math.pi / 2.0),
            ("arrival", "uav/0", 10.0),
            ("cruise", "carrier", 9.0 + math.pi / 2.0),
            ("decelerate", "carrier", 11.0 + math.pi / 2.0),
            ("home", "carrier", home),
            ("end", "mission", home),
        ],
    )
    (leg_event,) = [e for e in outcome.events if e.kind == "leg" and e.data["leg"] == 1]
    assert leg_event.data["end"] == [0.0, 0.0] and leg_event.data["heading"] == math.pi
    schedule = evaluate(scenario, PLAN)
    for makespan in (outcome.makespan, schedule.makespan, schedule.returned):
        assert makespan == pytest.approx(home, abs=1e-9)
    assert outcome.carrier_distance == schedule.carrier_distance == 80.0
    assert outcome.uavs[0].arrival == pytest.approx(10.0, abs=1e-9)


def test_a_late_arrival_still_ends_the_mission() -> None:
    # The UAV flies 28 m up: 14 s, arriving at 21 s, after the carrier is home (14.57 s).
    scenario = make_scenario([(40.0, 0.0, 28.0)], return_to_start=True)
    outcome = simulate(scenario, PLAN)
    assert outcome.makespan == pytest.approx(21.0, abs=1e-9)
    assert evaluate(scenario, PLAN).returned == pytest.approx(7.0 + math.pi / 2.0 + 6.0)
    assert [e.kind for e in outcome.events][-3:] == ["home", "arrival", "end"]


def test_the_return_leg_has_its_own_speed_factor() -> None:
    # return_leg factor 0.5: v_max 5 m/s, 40 m ≥ 25/5 m: 40/5 + 5/5 = 9 s of driving back.
    scenario = make_scenario([(40.0, 0.0, 6.0)], return_to_start=True)
    factors = Factors(np.ones(1), np.ones(1), np.ones(1), None, 0.5)
    want = 7.0 + math.pi / 2.0 + 9.0
    assert simulate(scenario, PLAN, factors).makespan == pytest.approx(want, abs=1e-9)
    assert evaluate(scenario, PLAN, factors).makespan == pytest.approx(want, abs=1e-9)
    block = FactorBlock(np.ones((2, 1)), np.ones((2, 1)), np.ones((2, 1)), None, np.array([1, 0.5]))
    batch = evaluate_block(scenario, PLAN, block)
    assert batch.makespan == pytest.approx([7.0 + math.pi / 2.0 + 6.0, want], abs=1e-9)
    assert batch.carrier_distance == 80.0


def test_a_last_stop_at_the_start_needs_no_return() -> None:
    # Two stops, the second at the start: the return leg has no length and takes no time.
    scenario = make_scenario([(40.0, 0.0, 6.0), (0.0, 0.0, 2.0)], return_to_start=True)
    plan = Plan("test", "hand", (Stop((40.0, 0.0), (0,)), Stop((0.0, 0.0), (1,))))
    plain = make_scenario([(40.0, 0.0, 6.0), (0.0, 0.0, 2.0)])
    assert simulate(scenario, plan).makespan == simulate(plain, plan).makespan
    outcome = simulate(scenario, plan)
    home = [e for e in outcome.events if e.kind == "home"]
    (depart,) = [e for e in outcome.events if e.kind == "depart" and e.data["stop"] == 1]
    assert len(home) == 1 and home[0].time == depart.time == 8.0 + math.pi / 2.0 + 6.0


def test_engines_agree_on_random_noisy_returns() -> None:
    rng = np.random.default_rng(5)
    tasks = [(float(x), float(y), 3.0) for x, y in rng.uniform(-60, 60, (6, 2))]
    for unload in ("per_stop", "per_uav"):
        scenario = make_scenario(tasks, unload=unload, return_to_start=True)
        plan = Plan(
            "test",
            "hand",
            tuple(Stop((t[0] + 1.0, t[1]), (q,)) for q, t in enumerate(tasks)),
        )
        shape = (8, 6)
        block = FactorBlock(
            rng.uniform(0.5, 1.5, shape),
            rng.uniform(0.5, 1.5, shape),
            rng.uniform(0.5, 1.5, shape),
            None,
            rng.uniform(0.5, 1.5, 8),
        )
        batch = evaluate_block(scenario, plan, block)
        for row in range(8):
            factors = block.row(row)
            sim = simulate(scenario, plan, factors)
            closed = evaluate(scenario, plan, factors)
            assert sim.makespan == pytest.approx(closed.makespan, abs=1e-9)
            assert batch.makespan[row] == pytest.approx(closed.makespan, abs=1e-9)
            assert sim.carrier_distance == pytest.approx(batch.carrier_distance, abs=1e-9)


TEXT = """
carrier: {max_speed: 10, acceleration: 5, turn_rate: 2, unload_time: 1%s}
uav: {speed: 2, range: 30}
tasks: [[40, 0, 6]]
"""


def test_the_file_key_round_trips_and_is_written_only_when_true() -> None:
    assert not parse_scenario_text(TEXT % "").carrier.return_to_start
    assert "return_to_start" not in scenario_to_mapping(parse_scenario_text(TEXT % ""))["carrier"]
    scenario = parse_scenario_text(TEXT % ", return_to_start: true")
    assert scenario.carrier.return_to_start
    assert scenario_to_mapping(scenario)["carrier"]["return_to_start"] is True


def test_a_non_boolean_is_refused_naming_the_field() -> None:
    with pytest.raises(InputError) as caught:
        parse_scenario_text(TEXT % ", return_to_start: 'yes'", "s.yaml")
    assert "carrier.return_to_start" in str(caught.value)
    assert "\n" not in str(caught.value)


def test_collect_keys_round_trip_through_the_file_mapping() -> None:
    from dessim.scenario import Scenario, scenario_from_mapping

    scenario = Scenario.create(
        tasks=[(40, 0, 6), (10, 10, 2)],
        carrier={
            "max_speed": 10,
            "acceleration": 5,
            "turn_rate": 2,
            "unload_time": 1,
            "recover_time": 2.5,
        },
        uav={"speed": 2, "range": 100, "battery": "endurance", "service_time": [3, 4]},
        mission="collect",
    )
    assert scenario.is_collect and scenario.service_times == (3.0, 4.0)
    mapping = scenario_to_mapping(scenario)
    assert mapping["mission"] == "collect"
    assert mapping["uav"]["service_time"] == [3.0, 4.0]
    assert mapping["carrier"]["recover_time"] == 2.5
    assert scenario_from_mapping(mapping, "again") == scenario
    deploy = scenario_to_mapping(parse_scenario_text(TEXT % ""))
    assert "mission" not in deploy and "service_time" not in deploy["uav"]


def test_the_trace_replay_follows_the_return_leg() -> None:
    from dessim.trace.replay import Replay

    scenario = make_scenario([(40.0, 0.0, 6.0)], return_to_start=True)
    outcome = simulate(scenario, PLAN)
    samples = list(Replay(scenario, PLAN.task_order, 100_000_000).run(outcome.events))
    xs = [s.carrier[0] for s in samples]
    assert max(xs) == pytest.approx(40.0) and xs[-1] == pytest.approx(0.0, abs=1e-9)
    assert samples[-1].phase == "done"
    back = [s for s in samples if s.leg == 1 and s.carrier_moving]
    assert back and all(0.0 <= s.carrier[0] <= 40.0 for s in back)
