"""Plan plots in the manner of the paper's Figure 7: tasks, stops, paths and reach.

:func:`plot_plan` draws one plan on one axes — a 3D axes gives the 3D view, a
plain axes the top view (x, y). Tasks are blue diamonds, deployment points
yellow circles labelled w1, w2, … in visiting order (in the top view, placed
where they overlap no other label), the carrier's start a red square and its
path a red line, each UAV's flight a dashed segment from its stop (x, y, 0) to
its task, and each stop's reach: the d_max sphere (a circle seen from above;
in the 3D view only while the spheres would not fill it).
In a collect mission the flight back to the recovery stop is dotted and a stop
that recovers UAVs has a thick outline. :func:`plan_figure` puts both views
side by side above one legend that says what each mark is; :func:`save_plan_figure`
writes it. Metres on every axis; the Agg backend only, never a window.

:func:`text_overlaps` and :func:`legends_over_data` check a drawn figure: no two
text boxes overlap (matplotlib's ``get_window_extent``) and no legend sits on
the data; the tests run them on every figure dessim writes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from matplotlib.text import Text
from matplotlib.ticker import MaxNLocator

from dessim.display import OBSTACLE_COLOURS, format_number
from dessim.errors import InputError
from dessim.paths import mission_paths
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario
from dessim.schedule import evaluate

TASK_STYLE: dict[str, Any] = {"marker": "D", "color": "tab:blue", "s": 36}
STOP_STYLE: dict[str, Any] = {"marker": "o", "color": "gold", "edgecolors": "black", "s": 48}
PATH_COLOR = "tab:red"
FLIGHT_STYLE: dict[str, Any] = {"color": "0.35", "linestyle": "--", "linewidth": 0.9}
RETURN_STYLE: dict[str, Any] = {"color": "tab:purple", "linestyle": ":", "linewidth": 1.1}
SPHERE_COLOR = "tab:orange"
#: In the 3D view the reach is drawn as a hemisphere only while d_max is at most this
#: fraction of the mission's ground extent; past it, only the top view shows the reach.
SPHERE_FRACTION = 0.2
#: Offsets (points) tried in turn for a stop's label in the top view.
LABEL_OFFSETS = (
    (5, 5),
    (5, -11),
    (-16, 5),
    (-16, -11),
    (8, -3),
    (-20, -3),
    (-5, 9),
    (-5, -15),
    (-36, 5),
    (-36, -11),
    (5, 14),
    (5, -20),
)


def plan_title(scenario: Scenario, plan: Plan) -> str:
    """``planner: makespan … s, carrier … m`` of the plan's closed-form schedule."""
    schedule = evaluate(scenario, plan)
    return (
        f"{plan.planner}: makespan {format_number(schedule.makespan, 's')}, "
        f"carrier {format_number(schedule.carrier_distance, 'm')}"
    )


def reach_text(scenario: Scenario) -> str:
    """What a stop's circle is: ``d_max = 15 m`` for a distance battery, the endurance
    and the nominal one-way reach for an endurance battery."""
    uav = scenario.uav
    if uav.battery == "endurance":
        return (
            f"endurance {format_number(uav.range / uav.speed, 's')} "
            f"({format_number(uav.range, 'm')} at v_R = {format_number(uav.speed, 'm/s')})"
        )
    return f"d_max = {format_number(uav.range, 'm')}"


def _is_3d(ax: Axes) -> bool:
    return getattr(ax, "name", "") == "3d"


def _recoveries(plan: Plan) -> dict[int, int]:
    """Task → the stop (index) whose carrier recovers its UAV (collect plans)."""
    return {task: k for k, stop in enumerate(plan.stops) for task in stop.recover}


def small_reach(scenario: Scenario, extent: float) -> bool:
    """Whether the 3D view draws the reach spheres: while d_max is at most
    :data:`SPHERE_FRACTION` of the mission's ground extent (m); past it they would
    fill the view, and only the top view's circles show the reach."""
    return scenario.uav.range <= SPHERE_FRACTION * extent


def _ground_extent(scenario: Scenario, plan: Plan) -> float:
    points = np.vstack(
        [
            np.asarray(scenario.task_array, dtype=float)[:, :2],
            np.asarray(scenario.carrier.start, dtype=float)[None, :],
            np.array([s.position for s in plan.stops], dtype=float).reshape(-1, 2),
        ]
    )
    return float(np.max(points.max(axis=0) - points.min(axis=0))) or 1.0


def label_stops(ax: Axes, scenario: Scenario, plan: Plan) -> None:
    """Label the stops w1, w2, … in a top view (:func:`place_labels`), clear of each
    other, of the start and of the task markers."""
    points = np.array([stop.position for stop in plan.stops], dtype=float).reshape(-1, 2)
    avoid = np.vstack(
        [
            np.asarray(scenario.carrier.start, dtype=float)[None, :],
            np.asarray(scenario.task_array, dtype=float)[:, :2],
            points,
        ]
    )
    texts = [f"w{number}" for number in range(1, len(points) + 1)]
    place_labels(ax, points, texts, avoid)


def place_labels(
    ax: Axes,
    points: np.ndarray,
    texts: Sequence[str],
    avoid: np.ndarray,
    size: float = 8.0,
    taken: list[tuple[float, float, float, float]] | None = None,
    **style: Any,
) -> list[tuple[float, float, float, float]]:
    """Annotate ``points`` (data coordinates, one row each) with ``texts``, each at the
    first of :data:`LABEL_OFFSETS` where its box overlaps no label placed before (and
    none of ``taken``) and no point of ``avoid`` (boxes estimated from the font size in
    the axes' current display coordinates). Returns every box placed, ``taken`` too."""
    figure = ax.get_figure()
    assert figure is not None
    transform = ax.transData
    scale = figure.dpi / 72.0
    boxes = list(taken or [])
    marks = [transform.transform(p) for p in avoid]
    for (x, y), text in zip(points, texts, strict=True):
        width, height = 0.62 * size * len(text) * scale + 2, size * scale + 2
        anchor = transform.transform((x, y))
        chosen = LABEL_OFFSETS[0]
        for dx, dy in LABEL_OFFSETS:
            x0, y0 = anchor[0] + dx * scale, anchor[1] + dy * scale
            box = (x0, y0, x0 + width, y0 + height)
            clear = all(not _boxes_meet(box, other) for other in boxes) and all(
                not (box[0] - 4 < m[0] < box[2] + 4 and box[1] - 4 < m[1] < box[3] + 4)
                for m in marks
            )
            if clear:
                chosen = (dx, dy)
                break
        x0, y0 = anchor[0] + chosen[0] * scale, anchor[1] + chosen[1] * scale
        boxes.append((x0, y0, x0 + width, y0 + height))
        ax.annotate(text, (x, y), textcoords="offset points", xytext=chosen, fontsize=size, **style)
    return boxes


def _boxes_meet(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def plot_site(
    scenario: Scenario,
    stops: Sequence[Stop],
    ax: Any,
    leg_style: dict[str, Any] | None = None,
    flight_style: dict[str, Any] | None = None,
) -> None:
    """A top view's site: footprints filled by kind (:data:`dessim.display.OBSTACLE_COLOURS`),
    the planned legs' polylines and the flights' ground tracks, on a matplotlib ``ax``
    (nothing without obstacles). ``dessim trace render`` and the plan plots draw it."""
    if not scenario.obstacles:
        return
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MplPath

    for obstacle in scenario.obstacles:
        r, g, b, _ = OBSTACLE_COLOURS[obstacle.kind]
        rings = [obstacle.polygon, *obstacle.holes]
        vertices = [point for ring in rings for point in [*ring, ring[0]]]
        codes = [
            code
            for ring in rings
            for code in [MplPath.MOVETO] + [MplPath.LINETO] * (len(ring) - 1) + [MplPath.CLOSEPOLY]
        ]
        alpha = 0.8 if obstacle.kind == "building" else 0.3
        ax.add_patch(
            PathPatch(
                MplPath(vertices, codes),
                facecolor=(r, g, b, alpha),
                edgecolor=(0.3, 0.3, 0.3, 1.0),
                lw=0.5,
                zorder=1,
            )
        )
    paths = mission_paths(scenario, Plan(scenario.name, "site", tuple(stops)))
    assert paths is not None
    legs = {"linewidth": 1.0, "color": "#c8b400", "zorder": 3, **(leg_style or {})}
    flights = {
        "linewidth": 0.6,
        "linestyle": ":",
        "color": "#1fa8d8",
        "zorder": 3,
        **(flight_style or {}),
    }
    for leg in paths["legs"] + ([paths["return_leg"]] if paths["return_leg"] else []):
        array = np.asarray(leg, dtype=float)
        ax.plot(array[:, 0], array[:, 1], **legs)
    for flight in paths["flights"]:
        array = np.asarray(flight["out"], dtype=float)
        ax.plot(array[:, 0], array[:, 1], **flights)


def plot_plan(scenario: Scenario, plan: Plan, ax: Axes | None = None, labels: bool = True) -> Axes:
    """Draw ``plan`` on ``ax`` (a new 3D axes if None) and return the axes. ``labels``:
    label the stops of a top view now (:func:`label_stops`; a figure whose layout is
    not final yet labels them after its first draw)."""
    if ax is None:
        ax = Figure(figsize=(7, 6)).add_subplot(projection="3d")
    three_d = _is_3d(ax)
    view: Any = ax  # a 3D axes has the z methods the Axes type does not declare
    tasks = np.asarray(scenario.task_array, dtype=float)
    start = np.asarray(scenario.carrier.start, dtype=float)
    stops = np.array([stop.position for stop in plan.stops], dtype=float).reshape(-1, 2)
    path = np.vstack([start, stops])
    if scenario.carrier.return_to_start:
        path = np.vstack([path, start])
    range_ = scenario.uav.range
    extent = _ground_extent(scenario, plan)
    recovers = [k for k, stop in enumerate(plan.stops) if stop.recover]
    if three_d:
        ground = path
        if scenario.obstacles:  # the legs' polylines around the footprints
            paths = mission_paths(scenario, plan)
            assert paths is not None
            legs = paths["legs"] + ([paths["return_leg"]] if paths["return_leg"] else [])
            ground = np.array([point for leg in legs for point in leg], dtype=float)
        view.plot(ground[:, 0], ground[:, 1], np.zeros(len(ground)), color=PATH_COLOR)
        view.scatter([start[0]], [start[1]], [0.0], marker="s", color=PATH_COLOR, s=50)
        view.scatter(tasks[:, 0], tasks[:, 1], tasks[:, 2], **TASK_STYLE)
        view.scatter(stops[:, 0], stops[:, 1], np.zeros(len(stops)), **STOP_STYLE)
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi / 2, 7))
        for x, y in stops if small_reach(scenario, extent) else ():  # large: top view only
            view.plot_wireframe(
                x + range_ * np.cos(u) * np.sin(v),
                y + range_ * np.sin(u) * np.sin(v),
                range_ * np.cos(v),
                color=SPHERE_COLOR,
                linewidth=0.4,
                alpha=0.35,
            )
    else:
        if scenario.obstacles:  # the footprints, and legs and flights along their paths
            leg = {"color": PATH_COLOR, "linewidth": 1.5}
            plot_site(scenario, plan.stops, ax, leg, FLIGHT_STYLE)
        else:
            ax.plot(path[:, 0], path[:, 1], color=PATH_COLOR)
        ax.scatter([start[0]], [start[1]], marker="s", color=PATH_COLOR, s=50, zorder=3)
        ax.scatter(tasks[:, 0], tasks[:, 1], zorder=3, **TASK_STYLE)
        ax.scatter(stops[:, 0], stops[:, 1], zorder=3, **STOP_STYLE)
        if recovers:
            ax.scatter(
                stops[recovers, 0],
                stops[recovers, 1],
                marker="o",
                s=110,
                facecolors="none",
                edgecolors="tab:purple",
                linewidths=1.6,
                zorder=3,
            )
        for x, y in stops:
            ax.add_patch(
                Circle((x, y), range_, fill=False, color=SPHERE_COLOR, linewidth=0.8, alpha=0.7)
            )
        ax.set_aspect("equal", adjustable="datalim")
    back = _recoveries(plan)
    for stop in plan.stops:
        x, y = stop.position
        for task in stop.tasks:
            tx, ty, tz = scenario.tasks[task]
            if three_d:
                view.plot([x, tx], [y, ty], [0.0, tz], **FLIGHT_STYLE)
            elif not scenario.obstacles:  # on a site: drawn along its path (plot_site)
                ax.plot([x, tx], [y, ty], **FLIGHT_STYLE)
            if task in back:
                rx, ry = plan.stops[back[task]].position
                if three_d:
                    view.plot([tx, rx], [ty, ry], [tz, 0.0], **RETURN_STYLE)
                else:
                    ax.plot([tx, rx], [ty, ry], **RETURN_STYLE)
    if not three_d and labels:
        label_stops(ax, scenario, plan)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if three_d:
        view.set_zlabel("z (m)")
        for axis, ticks in ((view.xaxis, 5), (view.yaxis, 5), (view.zaxis, 3)):
            axis.labelpad = 20  # clear of the tick labels
            axis.set_major_locator(MaxNLocator(ticks))  # few enough not to touch
        points = np.vstack([tasks, np.column_stack([path, np.zeros(len(path))])])
        low, high = points.min(axis=0), points.max(axis=0)
        span = np.maximum(high - low, 1.0)
        # true scale on all axes (spheres look round), z at least 0.3 of the ground span
        ceiling = max(float(high[2]), min(range_, extent), 0.3 * float(max(span[0], span[1])))
        view.set_box_aspect((float(span[0]), float(span[1]), ceiling), zoom=0.85)
        view.set_zlim(0.0, ceiling)
    ax.set_title(plan_title(scenario, plan), fontsize=9)
    return ax


def plan_legend_handles(scenario: Scenario, plan: Plan) -> list[Any]:
    """What each mark of a plan plot is, for the figure's one legend."""
    handles: list[Any] = [
        Line2D(
            [],
            [],
            color=PATH_COLOR,
            marker="s",
            markevery=[0],
            label="carrier path from its start (square)",
        ),
        Line2D(
            [], [], linestyle="", label="stops w1, w2, … (visiting order)", **_marker(STOP_STYLE)
        ),
        Line2D([], [], linestyle="", label="tasks", **_marker(TASK_STYLE)),
        Line2D([], [], label="UAV flight to its task", **FLIGHT_STYLE),
        Line2D(
            [],
            [],
            color=SPHERE_COLOR,
            label=f"reach of a stop: {reach_text(scenario)}"
            + ("" if small_reach(scenario, _ground_extent(scenario, plan)) else " (top view)"),
        ),
    ]
    if scenario.obstacles:
        from matplotlib.patches import Patch

        kinds = sorted({obstacle.kind for obstacle in scenario.obstacles})
        handles += [
            Patch(
                facecolor=(*OBSTACLE_COLOURS[kind][:3], 0.8 if kind == "building" else 0.3),
                edgecolor="0.3",
                label=f"{kind.replace('_', '-')} footprint (top view)",
            )
            for kind in kinds
        ]
    if any(stop.recover for stop in plan.stops):
        handles += [
            Line2D([], [], label="flight back to the recovery stop", **RETURN_STYLE),
            Line2D(
                [],
                [],
                linestyle="",
                marker="o",
                markersize=10,
                markerfacecolor="none",
                markeredgecolor="tab:purple",
                markeredgewidth=1.6,
                label="recovery stop",
            ),
        ]
    return handles


def _marker(style: dict[str, Any]) -> dict[str, Any]:
    return {
        "marker": style["marker"],
        "markerfacecolor": style["color"],
        "markeredgecolor": style.get("edgecolors", style["color"]),
        "color": style["color"],
    }


def plan_figure(scenario: Scenario, plan: Plan) -> Figure:
    """The 3D view and the top view of ``plan`` side by side, one legend below."""
    figure = Figure(figsize=(13, 6.6), layout="constrained")
    figure.get_layout_engine().set(wspace=0.08)  # type: ignore[union-attr,call-arg]
    plot_plan(scenario, plan, figure.add_subplot(1, 2, 1, projection="3d")).set_title("3D view")
    top = plot_plan(scenario, plan, figure.add_subplot(1, 2, 2), labels=False)
    top.set_title("top view")
    handles = plan_legend_handles(scenario, plan)
    figure.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(4, len(handles)),
        fontsize=8,
        frameon=False,
    )
    figure.suptitle(
        f"{scenario.name} ({reach_text(scenario)}, {len(plan.stops)} stops) — "
        + plan_title(scenario, plan)
    )
    _draw(figure)  # the final layout, then the labels where they fit
    label_stops(top, scenario, plan)
    return figure


def _check_target(path: str | Path) -> tuple[Path, str]:
    target = Path(path)
    suffix = target.suffix.lower().lstrip(".")
    if suffix not in Figure().canvas.get_supported_filetypes():
        known = ", ".join(sorted(Figure().canvas.get_supported_filetypes()))
        raise InputError(str(path), f"unknown image format {suffix!r} (known: {known})")
    if not target.parent.is_dir():
        raise InputError(str(path), f"directory {str(target.parent)!r} does not exist")
    return target, suffix


def save_plan_figure(scenario: Scenario, plan: Plan, path: str | Path, *more: str | Path) -> None:
    """Write a figure with the 3D view and the top view of ``plan`` to ``path`` and to
    every path of ``more`` (format from each suffix: a PNG and its SVG, say).

    An unknown image format or a path that cannot be written is an
    :class:`~dessim.errors.InputError` naming the path.
    """
    targets = [_check_target(p) for p in (path, *more)]
    figure = plan_figure(scenario, plan)
    from dessim.files import atomic_write

    for target, suffix in targets:
        with atomic_write(target, "wb", what="the figure") as stream:
            figure.savefig(stream, dpi=110, format=suffix)


def _draw(figure: Figure) -> Any:
    """Draw ``figure`` on an Agg canvas (its final layout); returns the renderer."""
    canvas = FigureCanvasAgg(figure)
    canvas.draw()  # type: ignore[no-untyped-call]
    return canvas.get_renderer()  # type: ignore[no-untyped-call]


def _shown_tick_labels(axis: Any) -> list[Text]:
    """The tick labels of ``axis`` that are drawn: those of ticks inside its view."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-9 * max(1.0, abs(low), abs(high))
    labels = []
    for tick in axis.get_major_ticks():
        if low - slack <= tick.get_loc() <= high + slack:
            labels += [label for label in (tick.label1, tick.label2) if label.get_visible()]
    return labels


def _figure_texts(figure: Figure) -> list[Text]:
    """Every text a person sees in ``figure`` once drawn: figure texts and legends, and
    per visible axes its titles, axis labels, shown tick labels, annotations, legend."""
    texts: list[Text] = list(figure.texts)
    for legend in figure.legends:
        texts += legend.get_texts()
    for ax in figure.axes:
        if not ax.get_visible():
            continue
        texts += [ax.title, ax._left_title, ax._right_title]  # type: ignore[attr-defined]
        axes_list = [ax.xaxis, ax.yaxis] + ([ax.zaxis] if _is_3d(ax) else [])  # type: ignore[attr-defined]
        for axis in axes_list:
            texts.append(axis.label)
            texts += _shown_tick_labels(axis)
        texts += ax.texts
        shown = ax.get_legend()
        if shown is not None:
            texts += shown.get_texts()
    return [t for t in texts if t.get_visible() and t.get_text().strip()]


def _corner_ticks(ax: Axes) -> list[Text]:
    """The first and last shown tick label of each axis of a 3D axes (where two of its
    axes meet, their end labels may touch; that pair alone is exempt)."""
    ends: list[Text] = []
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):  # type: ignore[attr-defined]
        shown = _shown_tick_labels(axis)
        ends += shown[:1] + shown[-1:]
    return ends


def text_overlaps(figure: Figure, tolerance: float = 1.0) -> list[tuple[str, str]]:
    """The pairs of texts of ``figure`` whose boxes overlap by more than ``tolerance``
    pixels both ways once drawn (matplotlib's ``get_window_extent``): labels, titles,
    tick labels, annotations and legend entries. Empty for a legible figure. The end
    tick labels of two axes of a 3D view, which meet at the box's corners, are exempt
    from each other."""
    renderer = _draw(figure)
    texts = _figure_texts(figure)
    corner = {id(t) for ax in figure.axes if _is_3d(ax) for t in _corner_ticks(ax)}
    boxes = [(t.get_text(), t.get_window_extent(renderer), id(t) in corner) for t in texts]
    found = []
    for k, (text, box, first_corner) in enumerate(boxes):
        for other, other_box, second_corner in boxes[k + 1 :]:
            if first_corner and second_corner:
                continue  # a 3D view's axes meet at a corner, where their end ticks touch
            width = min(box.x1, other_box.x1) - max(box.x0, other_box.x0)
            height = min(box.y1, other_box.y1) - max(box.y0, other_box.y0)
            if width > tolerance and height > tolerance:
                found.append((text, other))
    return found


def legends_over_data(figure: Figure) -> list[str]:
    """The legends of ``figure`` that lie over a visible axes' data area (by the
    first text of each legend): empty when every legend sits beside the panels."""
    renderer = _draw(figure)
    found = []
    legends = list(figure.legends) + [
        legend for ax in figure.axes if (legend := ax.get_legend()) is not None
    ]
    for legend in legends:
        box = legend.get_window_extent(renderer)
        for ax in figure.axes:
            shown = ax.get_visible() and ax.axison  # an axes turned off holds no data
            if shown and box.overlaps(ax.get_window_extent(renderer)):
                texts = legend.get_texts()
                found.append(texts[0].get_text() if texts else "(empty legend)")
                break
    return found
