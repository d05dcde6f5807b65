"""Plan plots in the manner of the paper's Figure 7: tasks, stops, paths and reach spheres.

:func:`plot_plan` draws one plan on one axes — a 3D axes gives the 3D view, a
plain axes the top view (x, y). Tasks are blue diamonds, deployment points
yellow circles labelled w1, w2, … in visiting order, the carrier's start a red
square and its path a red line, each UAV's flight a dashed segment from its
stop (x, y, 0) to its task, and the d_max sphere (a circle seen from above)
around each stop. :func:`save_plan_figure` puts both views side by side and
writes an image. Metres on every axis; the Agg backend only, never a window.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from dessim.errors import InputError
from dessim.plan import Plan
from dessim.scenario import Scenario
from dessim.schedule import evaluate

TASK_STYLE: dict[str, Any] = {"marker": "D", "color": "tab:blue", "s": 36}
STOP_STYLE: dict[str, Any] = {"marker": "o", "color": "gold", "edgecolors": "black", "s": 48}
PATH_COLOR = "tab:red"
FLIGHT_STYLE: dict[str, Any] = {"color": "0.35", "linestyle": "--", "linewidth": 0.9}
SPHERE_COLOR = "tab:orange"


def plan_title(scenario: Scenario, plan: Plan) -> str:
    """``planner: makespan … s, carrier … m`` of the plan's closed-form schedule."""
    schedule = evaluate(scenario, plan)
    return (
        f"{plan.planner}: makespan {schedule.makespan:.2f} s, "
        f"carrier {schedule.carrier_distance:.2f} m"
    )


def _is_3d(ax: Axes) -> bool:
    return getattr(ax, "name", "") == "3d"


def plot_plan(scenario: Scenario, plan: Plan, ax: Axes | None = None) -> Axes:
    """Draw ``plan`` on ``ax`` (a new 3D axes if None) and return the axes."""
    if ax is None:
        ax = Figure(figsize=(7, 6)).add_subplot(projection="3d")
    three_d = _is_3d(ax)
    view: Any = ax  # a 3D axes has the z methods the Axes type does not declare
    tasks = np.asarray(scenario.task_array, dtype=float)
    start = np.asarray(scenario.carrier.start, dtype=float)
    stops = np.array([stop.position for stop in plan.stops], dtype=float).reshape(-1, 2)
    path = np.vstack([start, stops])
    range_ = scenario.uav.range
    if three_d:
        view.plot(path[:, 0], path[:, 1], np.zeros(len(path)), color=PATH_COLOR, label="carrier")
        view.scatter([start[0]], [start[1]], [0.0], marker="s", color=PATH_COLOR, s=50)
        view.scatter(tasks[:, 0], tasks[:, 1], tasks[:, 2], label="tasks", **TASK_STYLE)
        view.scatter(stops[:, 0], stops[:, 1], np.zeros(len(stops)), label="stops", **STOP_STYLE)
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi / 2, 7))
        for x, y in stops:
            view.plot_wireframe(
                x + range_ * np.cos(u) * np.sin(v),
                y + range_ * np.sin(u) * np.sin(v),
                range_ * np.cos(v),
                color=SPHERE_COLOR,
                linewidth=0.4,
                alpha=0.35,
            )
    else:
        ax.plot(path[:, 0], path[:, 1], color=PATH_COLOR, label="carrier")
        ax.scatter([start[0]], [start[1]], marker="s", color=PATH_COLOR, s=50)
        ax.scatter(tasks[:, 0], tasks[:, 1], label="tasks", **TASK_STYLE)
        ax.scatter(stops[:, 0], stops[:, 1], label="stops", **STOP_STYLE)
        for x, y in stops:
            ax.add_patch(
                Circle((x, y), range_, fill=False, color=SPHERE_COLOR, linewidth=0.8, alpha=0.7)
            )
        ax.set_aspect("equal", adjustable="datalim")
    for number, stop in enumerate(plan.stops, start=1):
        x, y = stop.position
        for task in stop.tasks:
            tx, ty, tz = scenario.tasks[task]
            if three_d:
                view.plot([x, tx], [y, ty], [0.0, tz], **FLIGHT_STYLE)
            else:
                ax.plot([x, tx], [y, ty], **FLIGHT_STYLE)
        if three_d:
            view.text(x, y, 0.0, f" w{number}", fontsize=8)
        else:
            ax.annotate(f"w{number}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if three_d:
        view.set_zlabel("z (m)")
        points = np.vstack([tasks, np.column_stack([path, np.zeros(len(path))])])
        low, high = points.min(axis=0), points.max(axis=0)
        span = np.maximum(high - low, 1.0)
        # true scale on all axes (spheres look round), z at least 0.3 of the ground span
        ceiling = max(float(high[2]), range_, 0.3 * float(max(span[0], span[1])))
        view.set_box_aspect((float(span[0]), float(span[1]), ceiling))
        view.set_zlim(0.0, ceiling)
    ax.set_title(plan_title(scenario, plan), fontsize=9)
    return ax


def save_plan_figure(scenario: Scenario, plan: Plan, path: str | Path) -> None:
    """Write a figure with the 3D view and the top view of ``plan`` (format from the suffix).

    An unknown image format or a path that cannot be written is an
    :class:`~dessim.errors.InputError` naming the path.
    """
    target = Path(path)
    suffix = target.suffix.lower().lstrip(".")
    if suffix not in Figure().canvas.get_supported_filetypes():
        known = ", ".join(sorted(Figure().canvas.get_supported_filetypes()))
        raise InputError(str(path), f"unknown image format {suffix!r} (known: {known})")
    if not target.parent.is_dir():
        raise InputError(str(path), f"directory {str(target.parent)!r} does not exist")
    figure = Figure(figsize=(13, 6), layout="constrained")
    plot_plan(scenario, plan, figure.add_subplot(1, 2, 1, projection="3d")).set_title("3D view")
    top = plot_plan(scenario, plan, figure.add_subplot(1, 2, 2))
    top.set_title("top view")
    top.legend(loc="best", fontsize=8)
    figure.suptitle(
        f"{scenario.name} (d_max = {scenario.uav.range:g} m, {len(plan.stops)} stops) — "
        + plan_title(scenario, plan)
    )
    from dessim.files import atomic_write

    with atomic_write(target, "wb", what="the figure") as stream:
        figure.savefig(stream, dpi=110, format=suffix)
