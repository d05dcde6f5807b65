"""The motion model's formulas, checked against hand computation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.kinematics import (
    PLAN_SLACK,
    RANGE_TOLERANCE,
    REACH_INSET,
    carrier_leg,
    drive_time,
    flight_distance,
    flight_distances,
    flight_endurance,
    flight_position,
    longest_flight_first,
    nominal_unload_offsets,
    reach_radii,
    reach_radius,
    squared_flight_distances,
    squared_reach_radii,
    turn_time,
    unload_duration,
    unload_offsets,
    unload_offsets_array,
    within_range,
    wrap_angle,
)


def test_trapezoidal_drive_time() -> None:
    # d = 40 ≥ v²/a = 20: t = d/v + v/a = 4 + 2
    assert drive_time(40.0, 10.0, 5.0) == pytest.approx(6.0, abs=1e-12)


def test_triangular_drive_time() -> None:
    # d = 10 < 20: t = 2·sqrt(d/a) = 2·sqrt(2)
    assert drive_time(10.0, 10.0, 5.0) == pytest.approx(2.0 * math.sqrt(2.0), abs=1e-12)


def test_drive_time_is_continuous_at_the_switch() -> None:
    # at d = v²/a both formulas give 2v/a
    assert drive_time(20.0, 10.0, 5.0) == pytest.approx(4.0, abs=1e-12)
    assert drive_time(20.0 - 1e-9, 10.0, 5.0) == pytest.approx(4.0, abs=1e-8)


def test_zero_leg_takes_no_time_and_keeps_heading() -> None:
    leg = carrier_leg((3.0, 4.0), (3.0, 4.0), 1.25, 10.0, 5.0, 2.0)
    assert leg.duration == 0.0
    assert leg.heading == 1.25
    assert leg.position(0.0) == (3.0, 4.0)


def test_turn_wraps_past_pi() -> None:
    # from +3.0 rad to -3.0 rad the short way is +0.2832 rad through ±π, not -6 rad
    assert turn_time(3.0, -3.0, 2.0) == pytest.approx((2.0 * math.pi - 6.0) / 2.0, abs=1e-12)
    leg = carrier_leg((0.0, 0.0), (math.cos(-3.0), math.sin(-3.0)), 3.0, 10.0, 5.0, 2.0)
    assert leg.turn_time == pytest.approx((2.0 * math.pi - 6.0) / 2.0, abs=1e-12)
    halfway = leg.heading_at(leg.turn_time / 2.0)
    assert abs(wrap_angle(halfway - math.pi)) == pytest.approx(0.0, abs=1e-12)


def test_leg_phases_trapezoidal() -> None:
    leg = carrier_leg((0.0, 0.0), (40.0, 0.0), 0.0, 10.0, 5.0, 2.0)
    assert (leg.turn_time, leg.accelerate_time, leg.cruise_time, leg.decelerate_time) == (
        0.0,
        2.0,
        2.0,
        2.0,
    )
    assert leg.peak_speed == 10.0
    assert leg.position(2.0) == pytest.approx((10.0, 0.0))  # ½·a·t² = 10 m
    assert leg.position(4.0) == pytest.approx((30.0, 0.0))
    assert leg.position(6.0) == pytest.approx((40.0, 0.0))
    assert leg.speed(3.0) == 10.0


def test_leg_phases_triangular() -> None:
    leg = carrier_leg((0.0, 0.0), (0.0, 10.0), 0.0, 10.0, 5.0, 2.0)
    assert leg.turn_time == pytest.approx(math.pi / 4.0)
    assert leg.accelerate_time == pytest.approx(math.sqrt(2.0))
    assert leg.cruise_time == 0.0
    assert leg.peak_speed == pytest.approx(5.0 * math.sqrt(2.0))
    assert leg.position(math.sqrt(2.0))[1] == pytest.approx(5.0)


@settings(max_examples=200, deadline=None)
@given(
    d=st.floats(0.0, 500.0),
    v=st.floats(0.1, 30.0),
    a=st.floats(0.1, 20.0),
    h=st.floats(-10.0, 10.0),
)
def test_leg_profile_matches_drive_time(d: float, v: float, a: float, h: float) -> None:
    leg = carrier_leg((0.0, 0.0), (d, 0.0), h, v, a, 1.0)
    assert leg.drive_time == pytest.approx(drive_time(d, v, a), rel=1e-12, abs=1e-12)
    assert leg.position(leg.drive_time)[0] == pytest.approx(d, rel=1e-9, abs=1e-9)
    assert leg.peak_speed <= v * (1 + 1e-12)


def test_flight_geometry() -> None:
    assert flight_distance((0.0, 0.0), (3.0, 0.0, 4.0)) == 5.0
    assert flight_position((0.0, 0.0), (3.0, 0.0, 4.0), 2.5) == pytest.approx((1.5, 0.0, 2.0))


def test_battery_models() -> None:
    # distance: 10 m whatever the speed; endurance: 10 m / 2 m/s = 5 s of flight
    distance, seconds = flight_endurance("distance", 10.0, 2.0, 1.0)
    assert distance == pytest.approx(10.0) and seconds == pytest.approx(10.0)
    distance, seconds = flight_endurance("endurance", 10.0, 2.0, 1.0)
    assert distance == pytest.approx(5.0) and seconds == pytest.approx(5.0)


def test_unload_offsets() -> None:
    assert unload_offsets("per_stop", 3, 4.0, [1.5]) == [6.0, 6.0, 6.0]
    assert unload_offsets("per_uav", 3, 4.0, [1.0, 0.5, 2.0]) == [4.0, 6.0, 14.0]


# -- the formulas folded into kinematics: scalar and vectorised forms agree ---------------

heights = st.floats(0.0, 50.0, allow_nan=False)
ranges = st.floats(0.5, 60.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(z=st.lists(heights, min_size=1, max_size=8), range_=ranges)
def test_reach_radii_equal_the_scalar_reach_radius(z: list[float], range_: float) -> None:
    vector = reach_radii(np.array(z), range_)
    assert [float(r) for r in vector] == [reach_radius(h, range_) for h in z]  # bit for bit
    squared = squared_reach_radii(np.array(z), range_)
    assert np.array_equal(np.sqrt(np.maximum(squared, 0.0)), vector)


def test_reach_radius_hand_values_and_slack() -> None:
    assert reach_radius(3.0, 5.0) == 4.0
    assert reach_radius(6.0, 5.0) == 0.0  # out of reach: no disc
    shrunk = reach_radii(np.array([3.0]), 5.0, PLAN_SLACK)[0]
    assert shrunk < 4.0 and shrunk == pytest.approx(4.0, rel=1e-11)
    assert squared_reach_radii(np.array([3.0]), 5.0, squared_range=25.0)[0] == 16.0


@settings(max_examples=200, deadline=None)
@given(
    stop=st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
    tasks=st.lists(st.tuples(st.floats(-100, 100), st.floats(-100, 100), heights), min_size=1),
)
def test_flight_distances_agree_with_the_scalar_flight(
    stop: tuple[float, float], tasks: list[tuple[float, float, float]]
) -> None:
    vector = flight_distances(np.array(stop), np.array(tasks))
    for got, task in zip(vector, tasks, strict=True):
        # numpy squares by multiplication, Python's ** by pow: equal to the last bit or so
        assert float(got) == pytest.approx(flight_distance(stop, task), rel=1e-15, abs=1e-300)
    assert np.array_equal(
        np.sqrt(squared_flight_distances(np.array(stop), np.array(tasks))), vector
    )


def test_flight_distances_broadcast_one_stop_per_task() -> None:
    stops = np.array([[0.0, 0.0], [3.0, 0.0]])
    tasks = np.array([[3.0, 4.0, 0.0], [3.0, 0.0, 2.0]])
    assert flight_distances(stops, tasks).tolist() == [5.0, 2.0]


def test_longest_flight_first_breaks_ties_by_index() -> None:
    assert longest_flight_first([10, 11, 12, 13], np.array([1.0, 5.0, 3.0, 5.0])) == [
        11,
        13,
        12,
        10,
    ]
    assert longest_flight_first([], np.array([])) == []


@settings(max_examples=100, deadline=None)
@given(
    mode=st.sampled_from(["per_stop", "per_uav"]),
    tau=st.floats(0.0, 10.0),
    factors=st.lists(st.lists(st.floats(0.1, 3.0), min_size=4, max_size=4), min_size=1, max_size=5),
)
def test_unload_offsets_array_equals_the_scalar_offsets(
    mode: str, tau: float, factors: list[list[float]]
) -> None:
    block = np.array(factors)
    count = 4
    offsets = unload_offsets_array(mode, tau, block if mode == "per_uav" else block[:, :1])
    for row, values in enumerate(factors):
        expected = unload_offsets(mode, count, tau, values)
        assert np.broadcast_to(offsets[row], (count,)).tolist() == expected  # bit for bit


def test_nominal_unload_offsets_and_duration() -> None:
    assert nominal_unload_offsets("per_stop", 4.0, 3).tolist() == [4.0, 4.0, 4.0]
    assert nominal_unload_offsets("per_uav", 4.0, 3).tolist() == [4.0, 8.0, 12.0]
    assert unload_duration("per_stop", 4.0, 3) == 4.0
    assert unload_duration("per_uav", 4.0, 3) == 12.0
    # k·τ, not τ + … + τ: equal when τ·k is exact, within an ulp or so otherwise
    nominal = nominal_unload_offsets("per_uav", 0.1, 3)
    summed = unload_offsets("per_uav", 3, 0.1, [1.0, 1.0, 1.0])
    assert nominal.tolist() == pytest.approx(summed, rel=1e-15)


def test_tolerances_are_ordered() -> None:
    # what a planner deems reachable (PLAN_SLACK) the plan check accepts (RANGE_TOLERANCE)
    assert 0.0 < PLAN_SLACK < REACH_INSET <= RANGE_TOLERANCE
    assert within_range(10.0 * (1.0 + PLAN_SLACK), 10.0)
