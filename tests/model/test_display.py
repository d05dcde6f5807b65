"""The one number formatter and the display-name table (dessim.display)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dessim.display import (
    assignment,
    axis_label,
    format_interval,
    format_number,
    format_percent,
    quantity,
)


@pytest.mark.parametrize(
    ("value", "unit", "text"),
    [
        (1.783387639349363, "m/s", "1.783 m/s"),  # the sensitivity panel titles
        (35.0, "m", "35 m"),
        (50.13612, "s", "50.14 s"),
        (0.012345, "", "0.01235"),
        (12345.6, "s", "12350 s"),  # no exponent below 1e9
        (2.5e-7, "", "2.5e-07"),
        (1000, "", "1000"),  # integers are exact
        (123456, "", "123456"),
        (-0.0, "s", "0 s"),
        (math.nan, "s", "–"),
        (None, "s", "–"),
        (True, "", "yes"),
        (np.float64(3.14159), "rad", "3.142 rad"),
        (np.int64(256), "", "256"),
        (np.bool_(False), "", "no"),
        ("per_stop", "", "per_stop"),
    ],
)
def test_every_number_has_four_significant_digits_and_its_unit(
    value: object, unit: str, text: str
) -> None:
    assert format_number(value, unit) == text


def test_signs_percentages_and_intervals() -> None:
    assert format_number(0.21349, "s", sign=True) == "+0.2135 s"
    assert format_number(-1.5, sign=True) == "-1.5"
    assert format_percent(0.97513) == "97.5 %"
    assert format_percent(1.0) == "100 %"
    assert format_interval(52.0222, 51.8957, 52.1488, "s") == "52.02 s [51.9, 52.15]"
    assert format_interval(-0.5, -0.61, -0.39, sign=True) == "-0.5 [-0.61, -0.39]"


def test_display_names_carry_the_papers_symbols_and_units() -> None:
    assert axis_label("uav.range") == "UAV range d_max (m)"
    assert axis_label("carrier.unload_time") == "unload time τ (s)"
    assert axis_label("uav.speed") == "UAV speed v_R (m/s)"
    assert axis_label("params.margin") == "planning margin (fraction of the battery)"
    assert axis_label("uav.service_time") == "service time (s)"  # had no unit
    assert axis_label("noise.uav_speed.cv") == "cv of UAV speed noise (dimensionless)"
    assert axis_label("halfwidth") == "95 % half-width (s)"  # dmax_precision's column
    assert axis_label("makespan_mean") == "mean makespan (s)"
    assert assignment("uav.range", 35) == "d_max = 35 m"
    assert assignment("uav.speed", 1.783387639349363) == "v_R = 1.783 m/s"
    assert assignment("params.margin", 0.1) == "planning margin = 0.1"
    # unknown paths are shown as they are, never invented
    assert quantity("carrier.heading").label == "carrier.heading"
