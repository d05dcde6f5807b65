"""A top view of a traced mission, drawn from the trace file alone.

For reports and for readers without Foxglove: the scenario and plan come from
the trace's metadata records and the motion from ``/events``, read back with
:mod:`dessim.trace.reader` and replayed by :class:`dessim.trace.replay.Replay`
at the trace's own sampling rate, the replay that wrote the trace: the
carrier's path is the positions of ``/carrier/status`` and a flight in
progress is where ``/tf`` puts it. Axes are the ``world`` frame's x and y in
metres, times seconds from the mission start; the picture shows the mission at
its end (PNG) or as it unfolds (GIF, one frame per step of simulation time,
written with matplotlib's PillowWriter). Drawing uses matplotlib's ``Figure``
API with an Agg canvas of its own: the caller's pyplot backend is left alone.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from dessim.display import format_number
from dessim.errors import InputError, short_repr
from dessim.events import Event
from dessim.files import atomic_write
from dessim.plan import Plan
from dessim.plots import place_labels, plot_site
from dessim.scenario import Scenario
from dessim.trace.reader import iter_messages, read_metadata, trace_scenario_plan
from dessim.trace.replay import Flight, Replay, sampling_period_ns
from dessim.trace.schema import TOPIC_EVENTS

__all__ = ["RENDER_SUFFIXES", "Flight", "TraceData", "load_trace", "plot_mission", "render_trace"]

FloatArray = npt.NDArray[np.float64]
RENDER_SUFFIXES = (".png", ".gif")

_ARRIVED = "#2ca02c"
_DEPLETED = "#d62728"
_FLYING = "#17becf"
_RETURN = "#9467bd"  # a collect UAV's flight back to its recovery stop
_CARRIER = "#1f4fbf"
_PLAN = "#b8a000"
_STOP = "#ff7f0e"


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


def read_trace_events(path: str | Path) -> list[Event]:
    """The mission's events as the model emitted them, from a trace's ``/events``."""
    events = []
    for decoded in iter_messages(path, [TOPIC_EVENTS]):
        message = decoded.message
        try:
            data = json.loads(message.data_json) if message.data_json else {}
        except ValueError as error:
            raise InputError(str(path), f"damaged event at {message.time} s: {error}") from None
        events.append(Event(message.time, message.kind, message.entity, data))
    if not events:
        raise InputError(str(path), f"not a dessim trace: no messages on {TOPIC_EVENTS}")
    return events


def _sampling_period(path: str | Path, run: dict[str, str]) -> int:
    try:
        return sampling_period_ns(float(run["rate_hz"]))
    except (KeyError, ValueError, InputError):
        text = run.get("rate_hz", "(missing)")
        raise InputError(str(path), f"run metadata: rate_hz {text!r} is not a rate") from None


def load_trace(path: str | Path) -> TraceData:
    """Read the scenario, plan and events of a dessim trace; replay them as the writer did."""
    metadata = read_metadata(path)
    scenario, plan = trace_scenario_plan(path, metadata)
    run = metadata.get("run", {})
    period_ns = _sampling_period(path, run)
    events = read_trace_events(path)
    replay = Replay(scenario, plan.task_order, period_ns)
    try:
        carrier = [
            (sample.time, sample.carrier[0], sample.carrier[1])
            for sample in replay.run(events)
            if sample.carrier_status
        ]
    except (KeyError, IndexError, TypeError, ValueError) as error:
        raise InputError(str(path), f"the events do not replay: {error!r}") from None
    track = np.array(carrier, dtype=float)
    return TraceData(
        scenario=scenario,
        plan=plan,
        run=run,
        carrier_t=track[:, 0],
        carrier_xy=track[:, 1:3],
        flights=replay.flights(),
        end_time=carrier[-1][0],  # the last event's sample
    )


def plot_mission(
    trace: TraceData, ax: Axes, time: float | None = None, legend: bool = True
) -> Axes:
    """Draw the mission's top view at ``time`` (seconds; ``None`` = the end) on ``ax``,
    with its legend (:func:`mission_handles`) inside the axes unless ``legend`` is False
    (:func:`render_trace` puts it beside the axes)."""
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

    for stop in plan.stops:
        if not many:  # past 60 stops the d_max discs and labels would hide everything
            ax.add_patch(
                Circle(stop.position, d_max, facecolor="#4c8cff", edgecolor="#4c8cff", alpha=0.06)
            )
    route = np.array([scenario.carrier.start] + [s.position for s in plan.stops], dtype=float)
    stops = route[1:]
    if scenario.carrier.return_to_start:  # the planned drive back to the start
        route = np.vstack([route, route[:1]])
    # the plan dashed above the traced path, which mostly covers it
    ax.plot(route[:, 0], route[:, 1], ls=(0, (4, 3)), lw=1.0, color=_PLAN, zorder=6.5)
    origin = scenario.carrier.start
    ax.scatter([origin[0]], [origin[1]], marker="s", s=50, color=_CARRIER, zorder=7)
    plot_site(scenario, plan.stops, ax)  # obstacles and paths (dessim.plots)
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
        end = final if final is not None else flight.position_at(now)
        start = flight.start
        back = flight.return_start is not None and flight.return_start <= now
        if back and flight.served is not None:
            # a collect flight on its way back: the flight out (done) and the return leg
            served = flight.served
            segments.append(((start[0], start[1]), (served[0], served[1])))
            segment_colours.append(_ARRIVED)
            start = served
        colour = (_ARRIVED if flight.arrived else _DEPLETED) if finished else _FLYING
        segments.append(((start[0], start[1]), (end[0], end[1])))
        segment_colours.append(_RETURN if back and colour != _DEPLETED else colour)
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
    if not many:  # labels clear of each other, of the stops and of the tasks
        ax.set_aspect("equal", adjustable="datalim")
        ax.autoscale_view()
        stop_points = np.array([s.position for s in plan.stops], dtype=float).reshape(-1, 2)
        avoid = np.vstack([stop_points, tasks[:, :2], np.asarray(scenario.carrier.start)[None]])
        taken = place_labels(
            ax,
            tasks[:, :2],
            [f"T{q} ({format_number(z)} m)" for q, z in enumerate(tasks[:, 2])],
            avoid,
            size=7,
        )
        place_labels(
            ax,
            stop_points,
            [f"S{k}" for k in range(len(stop_points))],
            avoid,
            size=7,
            taken=taken,
            color=_STOP,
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
    if legend:
        ax.legend(handles=mission_handles(trace, time), fontsize=7, loc="best", framealpha=0.8)
    return ax


def mission_handles(trace: TraceData, time: float | None = None) -> list[Artist]:
    """What each mark of :func:`plot_mission` is; "ran dry" only when a UAV ran dry, "in
    flight" only when one flies at ``time``."""
    now = math.inf if time is None else time
    d_max = trace.scenario.uav.range
    many = len(trace.plan.stops) > 60
    handles: list[Artist] = [
        Line2D([], [], ls=(0, (4, 3)), color=_PLAN, label="planned carrier path"),
        Line2D([], [], color=_CARRIER, label="carrier path (traced)"),
        Line2D([], [], marker="s", ls="", color=_CARRIER, label="carrier start"),
        Line2D([], [], marker="s", ls="", color=_STOP, label="stop Sk"),
        Circle(
            (0, 0),
            1,
            facecolor="#4c8cff",
            alpha=0.15,
            label=f"reach d_max = {format_number(d_max, 'm')}"
            + (" (discs not drawn)" if many else ""),
        ),
        Line2D(
            [],
            [],
            marker="o",
            ls="",
            color="#888888",
            markeredgecolor="black",
            label="task Tq (height z)" if not many else "task",
        ),
        Line2D([], [], color=_ARRIVED, label="flight, task reached"),
    ]
    if any(not f.arrived for f in trace.flights):
        handles.append(Line2D([], [], color=_DEPLETED, marker="x", label="flight, ran dry"))
    if any(f.end_time is None or f.end_time > now for f in trace.flights if f.launch <= now):
        handles.append(Line2D([], [], color=_FLYING, marker="^", ls="", label="UAV in flight"))
    if trace.scenario.mission == "collect":
        handles.append(Line2D([], [], color=_RETURN, label="flight back to the recovery stop"))
    return handles


#: Resolutions ``render_trace`` accepts (dots per inch): below, nothing is legible; above,
#: an 8.6 × 6 inch picture needs gigabytes.
DPI_RANGE: tuple[int, int] = (10, 1000)
#: Most frames of a GIF.
MAX_FRAMES = 1000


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
    if suffix == ".gif" and not 2 <= frames <= MAX_FRAMES:
        raise InputError(
            "frames", f"a GIF needs 2 to {MAX_FRAMES} frames, not {short_repr(frames)}"
        )
    if not DPI_RANGE[0] <= dpi <= DPI_RANGE[1]:
        raise InputError(
            "dpi", f"must be {DPI_RANGE[0]}–{DPI_RANGE[1]} dots per inch, not {short_repr(dpi)}"
        )
    trace = load_trace(trace_path)
    figure = Figure(figsize=(8.6, 6.0), layout="constrained")
    figure.get_layout_engine().set(w_pad=0.15)  # type: ignore[union-attr,call-arg]
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    with atomic_write(output, "wb", what="the picture") as stream:
        figure.legend(
            handles=mission_handles(trace), loc="outside right upper", fontsize=7, frameon=False
        )
        if suffix == ".png":
            plot_mission(trace, ax, legend=False)
            figure.canvas.draw()
            ax.clear()  # again, with the labels placed in the final layout
            plot_mission(trace, ax, legend=False)
            # tight: the constrained layout leaves the legend beside the map a few pixels short
            figure.savefig(stream, dpi=dpi, format="png", bbox_inches="tight", pad_inches=0.08)
            return output
        from matplotlib.animation import PillowWriter

        class GifWriter(PillowWriter):
            """PillowWriter whose frames go to the open temporary file (``dessim.files``)."""

            def finish(self) -> None:
                self._frames[0].save(  # type: ignore[attr-defined]
                    stream,
                    format="GIF",
                    save_all=True,
                    append_images=self._frames[1:],  # type: ignore[attr-defined]
                    duration=int(1000 / self.fps),
                    loop=0,
                )

        writer = GifWriter(fps=max(1, min(20, frames // 6)))
        with writer.saving(figure, str(output), dpi):  # records the name; finish() writes
            for time in np.linspace(0.0, trace.end_time, frames):
                ax.clear()
                plot_mission(trace, ax, time=float(time), legend=False)
                _freeze_limits(ax, trace)
                writer.grab_frame()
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
