"""How numbers and names are shown to a person: one formatter, one table of display names.

Every number that a figure, a table of ``report.md`` or a terminal line shows
goes through :func:`format_number`: four significant digits (``1.783``,
``50.14``, ``0.0123``), integers exactly (counts and seeds), large values
without an exponent up to 10⁹ (``12350``), then the unit after a space
(``35 m``, ``97.5 %``). NaN and None read ``–``.

Every name goes through :data:`QUANTITIES`: a dotted scenario path, a study
axis or a column of ``summary.csv`` maps to a :class:`Quantity` with the
paper's symbol (d_max, v_R, τ …) and its unit, so that axis labels read
"UAV range d_max (m)" and panel titles "d_max = 35 m". The CSV and JSON files
keep the raw names (``uav.range``, ``makespan_mean``); only what a person
reads is translated. A path the table does not know is shown as it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: Significant digits of every number shown to a person.
SIGNIFICANT = 4


def _round_significant(value: float, digits: int) -> float:
    if value == 0.0 or not math.isfinite(value):
        return value
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))


def format_number(value: Any, unit: str = "", digits: int = SIGNIFICANT, sign: bool = False) -> str:
    """``value`` with ``digits`` significant digits and ``unit`` after a space.

    Integers (``int``, not ``float``) are exact; ``True``/``False`` read yes/no;
    NaN and None read ``–`` (without a unit); a string is returned as it is.
    ``sign`` puts ``+`` before positive values (differences)."""
    if value is None:
        return "–"
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "yes" if value else "no"
    if hasattr(value, "item") and not isinstance(value, int | float):
        value = value.item()  # numpy scalars
        if isinstance(value, bool):
            return "yes" if value else "no"
    if isinstance(value, int):
        text = f"{value:+d}" if sign else str(value)
    else:
        number = float(value)
        if math.isnan(number):
            return "–"
        if math.isinf(number):
            text = ("+" if sign and number > 0 else "") + ("∞" if number > 0 else "−∞")
        else:
            rounded = _round_significant(number, digits)
            plus = "+" if sign else ""
            if 10**digits <= abs(rounded) < 1e9:
                text = f"{rounded:{plus}.0f}"
            else:
                text = f"{rounded:{plus}.{digits}g}"
            if text in ("-0", "+0", "-0.0"):
                text = "0"
    return f"{text} {unit}" if unit else text


def format_percent(fraction: float, digits: int = 3) -> str:
    """A fraction as a percentage (``0.975`` → ``97.5 %``), ``digits`` significant."""
    return format_number(100.0 * float(fraction), "%", digits=digits)


def format_interval(
    value: float, low: float, high: float, unit: str = "", sign: bool = False
) -> str:
    """``50.14 s [49.82, 50.46]``: a value and its interval, each formatted alike."""
    bounds = ", ".join(format_number(v, sign=sign) for v in (low, high))
    return f"{format_number(value, unit, sign=sign)} [{bounds}]"


@dataclass(frozen=True)
class Quantity:
    """A name as a person reads it: ``name`` (words), ``symbol`` (the paper's, may be
    empty), ``unit`` (SI, empty when dimensionless) and ``note`` (what the axis label
    says in place of a unit, e.g. "fraction of d_max")."""

    name: str
    symbol: str = ""
    unit: str = ""
    note: str = ""

    @property
    def label(self) -> str:
        """``UAV range d_max (m)``: for axes and table headers."""
        words = f"{self.name} {self.symbol}" if self.symbol else self.name
        unit = self.unit or self.note
        return f"{words} ({unit})" if unit else words

    @property
    def short(self) -> str:
        """``d_max``, or the name when there is no symbol."""
        return self.symbol or self.name


#: Display names of the scenario paths a study sweeps and of the result columns.
QUANTITIES: dict[str, Quantity] = {
    "uav.range": Quantity("UAV range", "d_max", "m"),
    "uav.speed": Quantity("UAV speed", "v_R", "m/s"),
    "uav.service_time": Quantity("service time", "", "s"),
    "uav.battery": Quantity("battery model"),
    "carrier.max_speed": Quantity("carrier top speed", "v_C", "m/s"),
    "carrier.acceleration": Quantity("carrier acceleration", "a_C", "m/s²"),
    "carrier.turn_rate": Quantity("carrier turn rate", "ω_C", "rad/s"),
    "carrier.unload_time": Quantity("unload time", "τ", "s"),
    "carrier.unload": Quantity("unloading"),
    "carrier.uavs": Quantity("UAVs carried"),
    "carrier.recover_time": Quantity("landing time", "", "s"),
    "params.margin": Quantity("planning margin", "", note="fraction of the battery"),
    "instance": Quantity("instance"),
    "cell": Quantity("cell"),
    "planner": Quantity("planner"),
    "reference": Quantity("reference"),
    "parameter": Quantity("parameter"),
    "n": Quantity("replications"),
    "problems": Quantity("problems"),
    "wins": Quantity("wins"),
    "makespan": Quantity("makespan", "", "s"),
    "makespan_mean": Quantity("mean makespan", "", "s"),
    "makespan_std": Quantity("makespan std. dev.", "", "s"),
    "makespan_p50": Quantity("median makespan", "", "s"),
    "makespan_p95": Quantity("95th-percentile makespan", "", "s"),
    "planned_makespan": Quantity("planned makespan", "", "s"),
    "carrier_distance": Quantity("carrier distance", "", "m"),
    "carrier_distance_mean": Quantity("mean carrier distance", "", "m"),
    "success_rate": Quantity("success rate", "", note="fraction of runs"),
    "success_rate_diff": Quantity("success-rate difference", "", note="fraction of runs"),
    "failed_uavs_mean": Quantity("UAVs lost per run"),
    "halfwidth": Quantity("95 % half-width", "", "s"),
    "halfwidth_relative": Quantity("half-width / mean"),
    "target": Quantity("target half-width", "", "s"),
    "met": Quantity("target met"),
    "src": Quantity("SRC"),
    "src_abs": Quantity("|SRC|"),
    "sobol_first": Quantity("Sobol S1"),
    "ratio_mean": Quantity("mean ratio to the reference"),
    "ratio_geomean": Quantity("geometric-mean ratio to the reference"),
    "win_rate": Quantity("win rate"),
    # The study report's "What obstacles cost" (studies/site_cost.py).
    "site": Quantity("site"),
    "open": Quantity("without obstacles"),
    "values": Quantity("other swept values"),
    "makespan_site": Quantity("mean makespan on the site", "", "s"),
    "makespan_open": Quantity("mean makespan without obstacles", "", "s"),
    "makespan_ratio": Quantity("makespan ratio, site / open"),
    "distance_site": Quantity("mean carrier distance on the site", "", "m"),
    "distance_open": Quantity("mean carrier distance without obstacles", "", "m"),
}

#: How each kind of obstacle is drawn (RGBA, 0–1), in figures and traces alike.
OBSTACLE_COLOURS: dict[str, tuple[float, float, float, float]] = {
    "building": (0.55, 0.55, 0.6, 1.0),
    "no_fly": (0.95, 0.2, 0.2, 0.25),
    "no_drive": (0.2, 0.4, 0.95, 0.35),
}

_NOISE_WORDS = {
    "carrier_speed": "carrier speed",
    "uav_speed": "UAV speed",
    "unload_time": "unload time",
    "service_time": "service time",
}


def quantity(path: str) -> Quantity:
    """The display name of a scenario path, study axis or column (the raw path when the
    table does not know it; ``noise.X.cv`` reads "cv of X noise", dimensionless)."""
    if path in QUANTITIES:
        return QUANTITIES[path]
    parts = path.split(".")
    if len(parts) == 3 and parts[0] == "noise":
        words = _NOISE_WORDS.get(parts[1], parts[1].replace("_", " "))
        if parts[2] == "cv":
            return Quantity(f"cv of {words} noise", note="dimensionless")
        if parts[2] == "value":
            return Quantity(f"fixed {words} factor", note="dimensionless")
    return Quantity(path)


def axis_label(path: str) -> str:
    """``UAV range d_max (m)``: the label of an axis or a table column."""
    return quantity(path).label


def assignment(path: str, value: Any) -> str:
    """``d_max = 35 m``: one value of a swept path (panel titles, cell descriptions)."""
    q = quantity(path)
    return f"{q.short} = {format_number(value, q.unit)}"
