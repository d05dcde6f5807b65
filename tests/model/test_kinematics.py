"""The motion model's formulas, checked against hand computation."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.kinematics import (
    carrier_leg,
    drive_time,
    flight_distance,
    flight_endurance,
    flight_position,
    turn_time,
    unload_offsets,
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
