"""The batch engine equals the closed form and the SimPy model, replication by replication.

Random scenarios (both unload modes, both battery models), random plans (stops
near, at or beyond the reach of their tasks, repeated positions for zero-length
legs) and noisy factor blocks that make some UAVs run dry; every row of the
block is compared with ``schedule.evaluate`` and ``simulation.simulate`` on the
same factors to 1e-9 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.batch import evaluate_block
from dessim.generate import random_scenario
from dessim.kinematics import drive_phases_array, flight_distance, flight_endurance_array
from dessim.noise import FactorBlock, FactorDistribution, NoiseSpec, draw_block
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario
from dessim.schedule import evaluate
from dessim.simulation import simulate
from tests.helpers import make_scenario


def random_plan(scenario: Scenario, rng: np.random.Generator) -> Plan:
    """Tasks shuffled into groups of 1–3; each stop near its group's centroid on the ground,
    or at the previous stop's position (a zero-length leg)."""
    order = rng.permutation(scenario.task_count).tolist()
    stops: list[Stop] = []
    while order:
        size = int(rng.integers(1, 4))
        group, order = order[:size], order[size:]
        if stops and rng.random() < 0.15:
            position = stops[-1].position
        else:
            xy = np.array([scenario.tasks[t][:2] for t in group]).mean(axis=0)
            xy = xy + rng.normal(0.0, 2.0, size=2)
            position = (float(xy[0]), float(xy[1]))
        stops.append(Stop(position, tuple(group)))
    return Plan(scenario.name, "random", tuple(stops))


def near_limit(scenario: Scenario, plan: Plan, factor: float) -> Scenario:
    """The scenario with its range set to ``factor`` × the plan's longest flight (but never
    below the highest task), so flights end close to the battery limit."""
    longest = max(
        flight_distance(stop.position, scenario.tasks[task])
        for stop in plan.stops
        for task in stop.tasks
    )
    highest = max(z for _, _, z in scenario.tasks)
    return scenario.with_range(max(longest * factor, highest))


def assert_rows_match(scenario: Scenario, plan: Plan, block: FactorBlock) -> int:
    """Compare every row; returns how many UAVs failed over the block."""
    result = evaluate_block(scenario, plan, block)
    failures = 0
    for row in range(block.replications):
        factors = block.row(row)
        schedule = evaluate(scenario, plan, factors)
        outcome = simulate(scenario, plan, factors)
        assert result.makespan[row] == pytest.approx(schedule.makespan, abs=1e-9)
        assert result.makespan[row] == pytest.approx(outcome.makespan, abs=1e-9)
        assert bool(result.success[row]) is schedule.success is outcome.success
        assert int(result.failed_uavs[row]) == schedule.failed_uavs == outcome.failed_uavs
        for reference in (schedule.uavs, outcome.uavs):
            for timing in reference:
                launch = result.launch[row, timing.task]
                arrival = result.arrival[row, timing.task]
                failed_at = result.failed_at[row, timing.task]
                assert launch == pytest.approx(timing.launch, abs=1e-9)
                if timing.arrival is None:
                    assert math.isnan(arrival)
                    assert failed_at == pytest.approx(timing.failed_at, abs=1e-9)
                else:
                    assert math.isnan(failed_at)
                    assert arrival == pytest.approx(timing.arrival, abs=1e-9)
        failures += schedule.failed_uavs
    assert result.carrier_distance == pytest.approx(schedule.carrier_distance, abs=1e-9)
    return failures


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    task_count=st.integers(1, 12),
    unload=st.sampled_from(["per_stop", "per_uav"]),
    battery=st.sampled_from(["distance", "endurance"]),
    cv=st.sampled_from([0.0, 0.1, 0.3]),
    factor=st.sampled_from([0.9, 1.0, 1.05, 1.5]),
)
def test_batch_equals_closed_form_and_simpy(
    seed: int, task_count: int, unload: str, battery: str, cv: float, factor: float
) -> None:
    scenario = random_scenario(
        task_count,
        seed,
        size=60.0,
        height=20.0,
        unload=unload,  # type: ignore[arg-type]
        battery=battery,  # type: ignore[arg-type]
        acceleration=2.0,  # v²/a = 112 m: both triangular and trapezoidal legs occur
    )
    rng = np.random.default_rng(seed)
    plan = random_plan(scenario, rng)
    scenario = near_limit(scenario, plan, factor)
    dist = FactorDistribution("lognormal", cv)
    noise = NoiseSpec(carrier_speed=dist, uav_speed=dist, unload_time=dist)
    assert_rows_match(scenario, plan, draw_block(noise, rng, 6, task_count))


def test_failures_happen_and_match() -> None:
    # Stops exactly at d_max with slow UAVs under the endurance battery: some run dry.
    scenario = make_scenario(
        [(10.0, 0.0, 6.0), (30.0, 5.0, 3.0), (30.0, 9.0, 4.0)],
        range_=8.0,
        battery="endurance",
        unload="per_uav",
    )
    plan = Plan(
        "test",
        "hand",
        (Stop((10.0 - math.sqrt(28.0), 0.0), (0,)), Stop((30.0, 0.0), (1, 2))),
    )
    noise = NoiseSpec(uav_speed=FactorDistribution("uniform", 0.2))
    block = draw_block(noise, np.random.default_rng(7), 50, 3)
    assert assert_rows_match(scenario, plan, block) > 0


def test_no_noise_equals_predicted_makespan() -> None:
    scenario = random_scenario(8, 3)
    plan = random_plan(scenario, np.random.default_rng(3))
    block = draw_block(NoiseSpec(), np.random.default_rng(0), 4, 8)
    result = evaluate_block(scenario, plan, block)
    assert np.allclose(result.makespan, evaluate(scenario, plan).makespan, rtol=0, atol=1e-9)


def test_block_of_wrong_shape_is_refused() -> None:
    scenario = random_scenario(5, 1)
    plan = random_plan(scenario, np.random.default_rng(1))
    ones = np.ones((3, 4))
    with pytest.raises(ValueError, match="expected"):
        evaluate_block(scenario, plan, FactorBlock(ones, ones, ones))


def test_vectorised_kinematics_equal_scalar() -> None:
    from dessim.kinematics import carrier_leg, flight_endurance

    speeds = np.array([0.5, 3.0, 10.0, 40.0])
    for distance in (0.0, 1.0, 25.0, 400.0):
        ramp, cruise = drive_phases_array(distance, speeds, 4.0)
        for k, speed in enumerate(speeds):
            leg = carrier_leg((0.0, 0.0), (distance, 0.0), 0.0, float(speed), 4.0, 1.0)
            assert ramp[k] == leg.accelerate_time == leg.decelerate_time
            assert cruise[k] == leg.cruise_time
    for battery in ("distance", "endurance"):
        reach, seconds = flight_endurance_array(battery, 12.0, 2.0, speeds)
        for k, speed in enumerate(speeds):
            assert (reach[k], seconds[k]) == flight_endurance(battery, 12.0, 2.0, float(speed))
