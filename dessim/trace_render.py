"""A top view of a traced mission, drawn from the trace file alone.

For reports and for readers without Foxglove: the scenario and plan come from
the trace's metadata records, the carrier's path from ``/carrier/status``
(sampled like its transform) and the UAV flights from ``/events``, read back with
:mod:`dessim.trace_read`. Axes are the ``world`` frame's x and y in metres;
the picture shows the mission at its end (PNG) or as it unfolds (GIF, one frame
per step of simulation time, written with matplotlib's PillowWriter).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from dessim.errors import InputError
from dessim.kinematics import flight_position
from dessim.plan import Plan, plan_from_dict
from dessim.scenario import Scenario
from dessim.scenario_file import parse_scenario_text
from dessim.trace import TOPIC_CARRIER_STATUS, TOPIC_EVENTS
from dessim.trace_read import iter_messages, read_metadata

FloatArray = npt.NDArray[np.float64]
RENDER_SUFFIXES = (".png", ".gif")

_ARRIVED = "#2ca02c"
_DEPLETED = "#d62728"
_FLYING = "#17becf"
_CARRIER = "#1f4fbf"
_PLAN = "#b8a000"
_STOP = "#ff7f0e"


@dataclass(frozen=True)
class Flight:
    """One UAV's flight as the events tell it (times in s, positions in m)."""

    uav: int
    task: int
    stop: int
    launch: float
    speed: float
    start: tuple[float, float, float]
    target: tuple[float, float, float]
    end_time: float | None
    end: tuple[float, float, float] | None
    arrived: bool


@dataclass(frozen=True)
class TraceData:
    """What a picture needs, read back from one trace file."""

    scenario: Scenario
    plan: Plan
    run: dict[str, str]
    carrier_t: FloatArray
    carrier_xy: FloatArray  # shape (n, 2)
    flights: tuple[Flight, ...]
    end_time: float

    @property
    def success(self) -> bool:
        return all(f.arrived for f in self.flights) and len(self.flights) == len(
            self.plan.task_order
        )


def load_trace(path: str | Path) -> TraceData:
    """Read the scenario, plan, carrier path and UAV flights of a dessim trace."""
    metadata = read_metadata(path)
    if "scenario" not in metadata or "plan" not in metadata:
        raise InputError(str(path), "not a dessim trace: no scenario/plan metadata records")
    scenario = parse_scenario_text(metadata["scenario"]["yaml"], f"{path}: scenario metadata")
    plan = plan_from_dict(json.loads(metadata["plan"]["json"]), f"{path}: plan metadata")
    carrier: list[tuple[float, float, float]] = []
    launches: dict[int, dict[str, Any]] = {}
    endings: dict[int, tuple[float, dict[str, Any], bool]] = {}
    end_time = 0.0
    for decoded in iter_messages(path, [TOPIC_CARRIER_STATUS, TOPIC_EVENTS]):
        t = decoded.log_time_ns / 1e9
        end_time = max(end_time, t)
        if decoded.topic == TOPIC_CARRIER_STATUS:
            carrier.append((t, decoded.message.x, decoded.message.y))
            continue
        event = decoded.message
        if event.kind not in ("launch", "arrival", "depleted"):
            continue
        uav = int(event.entity.split("/")[1])
        data = json.loads(event.data_json)
        if event.kind == "launch":
            launches[uav] = {"time": event.time, **data}
        else:
            endings[uav] = (event.time, data, event.kind == "arrival")
    if not carrier:
        raise InputError(str(path), f"not a dessim trace: nothing on {TOPIC_CARRIER_STATUS}")
    flights = []
    for uav in sorted(launches):
        launch = launches[uav]
        ending = endings.get(uav)
        flights.append(
            Flight(
                uav=uav,
                task=int(launch["task"]),
                stop=int(launch["stop"]),
                launch=float(launch["time"]),
                speed=float(launch["speed"]),
                start=_xyz(launch["position"]),
                target=_xyz(launch["target"]),
                end_time=ending[0] if ending else None,
                end=_xyz(ending[1]["position"]) if ending else None,
                arrived=ending[2] if ending else False,
            )
        )
    track = np.array(carrier, dtype=float)
    return TraceData(
        scenario=scenario,
        plan=plan,
        run=metadata.get("run", {}),
        carrier_t=track[:, 0],
        carrier_xy=track[:, 1:3],
        flights=tuple(flights),
        end_time=end_time,
    )


def _xyz(values: Any) -> tuple[float, float, float]:
    return (float(values[0]), float(values[1]), float(values[2]))


def _flight_position(flight: Flight, time: float) -> tuple[float, float, float]:
    """Where a flight in progress is at ``time`` (the kinematics' straight flight)."""
    travelled = flight.speed * max(0.0, time - flight.launch)
    return flight_position((flight.start[0], flight.start[1]), flight.target, travelled)


def plot_mission(trace: TraceData, ax: Axes, time: float | None = None) -> Axes:
    """Draw the mission's top view at ``time`` (seconds; ``None`` = the end) on ``ax``."""
    now = math.inf if time is None else time
    scenario, plan = trace.scenario, trace.plan
    d_max = scenario.uav.range
    tasks = scenario.task_array
    reached = {
        f.task for f in trace.flights if f.arrived and f.end_time is not None and f.end_time <= now
    }
    failed = {
        f.task
        for f in trace.flights
        if not f.arrived and f.end_time is not None and f.end_time <= now
    }
    many = len(plan.stops) > 60

    for index, stop in enumerate(plan.stops):
        if not many:  # past 60 stops the d_max discs and labels would hide everything
            ax.add_patch(
                Circle(stop.position, d_max, facecolor="#4c8cff", edgecolor="#4c8cff", alpha=0.06)
            )
            ax.annotate(
                f"S{index}",
                stop.position,
                textcoords="offset points",
                xytext=(5, -10),
                fontsize=7,
                color=_STOP,
            )
    route = np.array([scenario.carrier.start] + [s.position for s in plan.stops], dtype=float)
    ax.plot(route[:, 0], route[:, 1], ls="--", lw=1.0, color=_PLAN, zorder=2)
    stops = route[1:]
    ax.scatter(stops[:, 0], stops[:, 1], marker="s", s=14 if many else 30, color=_STOP, zorder=4)

    shown = trace.carrier_t <= now
    path = trace.carrier_xy[shown]
    if len(path):
        ax.plot(path[:, 0], path[:, 1], lw=1.6, color=_CARRIER, zorder=6)
        x, y = path[-1]
        ax.scatter([x], [y], marker="o", s=60, color=_CARRIER, edgecolor="white", zorder=6)

    segments: list[tuple[tuple[float, float], tuple[float, float]]] = []
    segment_colours: list[str] = []
    flying: list[tuple[float, float]] = []
    for flight in trace.flights:
        if flight.launch > now:
            continue
        finished = flight.end_time is not None and flight.end_time <= now
        final = flight.end if finished else None
        end = final if final is not None else _flight_position(flight, now)
        segments.append(((flight.start[0], flight.start[1]), (end[0], end[1])))
        segment_colours.append((_ARRIVED if flight.arrived else _DEPLETED) if finished else _FLYING)
        if finished and not flight.arrived:
            ax.scatter([end[0]], [end[1]], marker="x", s=70, color=_DEPLETED, lw=2, zorder=8)
            ax.annotate(
                f"uav/{flight.uav} dry",
                (end[0], end[1]),
                textcoords="offset points",
                xytext=(6, -11),
                fontsize=7,
                color=_DEPLETED,
            )
        elif not finished:
            flying.append((end[0], end[1]))
    # one collection for all flights: thousands of them draw in one call
    ax.add_collection(
        LineCollection(segments, colors=segment_colours, linewidths=0.6 if many else 1.2, zorder=5)
    )
    if flying:
        xs, ys = [p[0] for p in flying], [p[1] for p in flying]
        ax.scatter(xs, ys, marker="^", s=30, color=_FLYING, zorder=8)

    colours = [
        _ARRIVED if q in reached else _DEPLETED if q in failed else "#888888"
        for q in range(scenario.task_count)
    ]
    ax.scatter(
        tasks[:, 0],
        tasks[:, 1],
        s=12 if many else 40,
        c=colours,
        edgecolor="black",
        linewidths=0.4,
        zorder=7,
    )
    if not many:
        for q, (x, y, z) in enumerate(tasks):
            ax.annotate(
                f"T{q} ({z:g} m)", (x, y), textcoords="offset points", xytext=(5, 4), fontsize=7
            )

    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.3, alpha=0.5)
    done = sum(1 for f in trace.flights if f.end_time is not None and f.end_time <= now)
    dry = len(failed)
    verdict = (
        "success"
        if trace.success
        else f"{sum(1 for f in trace.flights if not f.arrived)} UAV(s) ran dry"
    )
    title = f"{scenario.name} · {plan.planner} · seed {trace.run.get('seed', '?')}\n" + (
        f"end at {trace.end_time:.2f} s: {verdict}"
        if time is None
        else f"t = {now:7.2f} s · {done}/{len(plan.task_order)} flights over, {dry} dry"
    )
    ax.set_title(title, fontsize=9)
    handles = [
        Line2D([], [], ls="--", color=_PLAN, label="planned carrier path"),
        Line2D([], [], color=_CARRIER, label="carrier path (traced)"),
        Line2D([], [], marker="s", ls="", color=_STOP, label="stop"),
        Circle(
            (0, 0),
            1,
            facecolor="#4c8cff",
            alpha=0.15,
            label=f"d_max = {d_max:.4g} m" + (" (discs not drawn)" if many else ""),
        ),
        Line2D([], [], color=_ARRIVED, marker="o", label="flight, task reached"),
        Line2D([], [], color=_DEPLETED, marker="x", label="flight, ran dry"),
    ]
    ax.legend(handles=handles, fontsize=7, loc="best", framealpha=0.8)
    return ax


def render_trace(
    trace_path: str | Path, output: str | Path, *, frames: int = 60, dpi: int = 120
) -> Path:
    """Draw a trace to ``output``: a PNG of the end state or a GIF of ``frames`` steps."""
    output = Path(output)
    suffix = output.suffix.lower()
    if suffix not in RENDER_SUFFIXES:
        raise InputError(
            str(output), f"unknown picture type {suffix or '(none)'!r}; use .png or .gif"
        )
    if suffix == ".gif" and frames < 2:
        raise InputError("--frames", f"a GIF needs at least 2 frames, not {frames}")
    trace = load_trace(trace_path)
    figure = Figure(figsize=(7.0, 6.4), layout="constrained")
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    try:
        if suffix == ".png":
            plot_mission(trace, ax)
            figure.savefig(output, dpi=dpi)
            return output
        from matplotlib.animation import PillowWriter

        writer = PillowWriter(fps=max(1, min(20, frames // 6)))
        with writer.saving(figure, str(output), dpi):
            for time in np.linspace(0.0, trace.end_time, frames):
                ax.clear()
                plot_mission(trace, ax, time=float(time))
                _freeze_limits(ax, trace)
                writer.grab_frame()
    except OSError as error:
        raise InputError(str(output), f"cannot write the picture: {error.strerror}") from None
    return output


def _freeze_limits(ax: Axes, trace: TraceData) -> None:
    """Keep every GIF frame on the same axes (the whole mission plus d_max)."""
    points = np.vstack(
        [
            trace.scenario.task_array[:, :2],
            np.array([s.position for s in trace.plan.stops], dtype=float),
            trace.carrier_xy,
        ]
    )
    pad = trace.scenario.uav.range
    low, high = points.min(axis=0) - pad, points.max(axis=0) + pad
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal", adjustable="box")
