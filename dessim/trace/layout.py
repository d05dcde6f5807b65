"""Foxglove / Lichtblick layouts fitted to one trace: every UAV, the mission's extent, its size.

A layout is the JSON a viewer imports (layouts menu → import from file): a
``configById`` of panel settings and a ``layout`` mosaic of splits (fractions in
per cent), plus ``globalVariables``, ``userNodes`` and ``playbackConfig``. This
module builds one for a mission from what the trace holds (the scenario and
plan metadata, the number of UAV topics, the file's size and duration):

- a **3D** panel in the fixed frame ``world`` (follow-none), its camera aimed
  at the centre of the mission's extent (tasks, start and stops; metres) from the
  least distance at which the tilted perspective view shows all of it in the
  panel at 1600 × 1000 px (:func:`framing_distance`), a grid of round spacing (1,
  2 or 5 × 10^k m) covering it, and the transforms' axes, lines and labels hidden
  (every frame of the trace listed hidden: the viewers draw a yellow line from
  each frame to its parent otherwise);
- **battery plots** of every UAV's energy (fraction of a full battery, 0–1),
  read from the fleet topic filtered to the UAV,
  ``/uav/fleet.uavs[:]{uav==N}.energy`` (a message path filter, which the Plot
  panels of Foxglove and Lichtblick support), each UAV its own colour
  (:func:`palette`, no repeats up to the fleet size), the legend beside the plot:
  one Plot panel while every UAV's legend row fits its height, else a Tab panel of
  Plot panels of as many UAVs as fit (*groups*: ``Energy 0–8``, ``Energy 9–17``, …);
- **state rows** of every UAV's ``/uav/N/status.state_code`` with the carrier's
  ``/carrier/status.phase_code`` (enums: both viewers label a value with its
  name; each state has its own explicit colour, :data:`STATE_COLOURS`): at most
  :data:`UAV_ROWS` UAV rows and the carrier row per State Transitions panel,
  several in a Tab panel when the mission has more UAVs, and the panel's height
  set so that its rows fit a 1600 × 1000 px window (the panel draws each row 64
  px high, plus 30 px for the time axis, and scrolls what does not fit);
- a plot of the carrier's speed and the progress counts (a collect mission:
  UAVs stowed, lost, flying out and waiting to land, the landing queue) beside
  the Log panel, under the 3D panel.

Titles are written under both keys the viewers read: ``foxglovePanelTitle``
(Foxglove) and ``lichtblickPanelTitle`` (Lichtblick). Transform preloading
(the 3D panel keeps every ``/tf`` message in memory to seek instantly) is on
for traces up to :data:`PRELOAD_MAX_BYTES` and off above, where it would
exhaust the viewer's message cache. The playback speed is the smallest of
1, 2, 3 and 5 × that plays the mission in about two minutes.

docs/traces.md describes the layout; ``configs/foxglove-layout.json`` is the one
of the Figure 7 trace.
"""

from __future__ import annotations

import colorsys
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dessim.plan import Plan
from dessim.scenario import Point3 as Point3D
from dessim.scenario import Scenario
from dessim.trace.schema import (
    CARRIER_FRAME,
    CARRIER_PHASES,
    TOPIC_CARRIER_SCENE,
    TOPIC_CARRIER_STATUS,
    TOPIC_DONE_SCENE,
    TOPIC_FLEET,
    TOPIC_LOG,
    TOPIC_PATH_SCENE,
    TOPIC_PROGRESS,
    TOPIC_RANGE_SCENE,
    TOPIC_RECENT_SCENE,
    TOPIC_STATIC,
    TOPIC_TF,
    TOPIC_UAV_SCENE,
    UAV_STATES,
    WORLD,
    fleet_energy_path,
    uav_frame,
    uav_status_topic,
)

#: UAV rows per State Transitions panel (plus the carrier's phase row).
UAV_ROWS = 6
#: Traces up to this size (bytes) have the 3D panel preload every transform.
PRELOAD_MAX_BYTES = 256 * 2**20
#: The window a layout is sized for (px) and the panel heights of the viewer (px): a
#: state row, the state panel's time axis, a panel's title bar, a Tab panel's tab bar,
#: a Plot legend's row (Lichtblick's PlotLegendRow: 30 px).
WINDOW_WIDTH, WINDOW_HEIGHT = 1600, 1000
_LAYOUT_HEIGHT = WINDOW_HEIGHT - 120  # app bar and playback controls
_SIDEBAR_PX = 320  # the viewer's side bar (panel settings, topics), open by default
_ROW_PX, _AXIS_PX, _PANEL_PX, _TAB_PX, _LEGEND_ROW_PX = 64, 30, 30, 32, 30
#: The mosaic: the left column's share of the width and the 3D panel's share of its
#: height (per cent); under the 3D panel the progress plot beside the log.
_LEFT_PERCENT, _THREE_D_PERCENT = 55, 70
#: Fewest UAVs per battery plot, however little room the legend has.
MIN_SERIES_PER_PLOT = 4
#: Playback speeds offered, and the playback time aimed at (s).
_SPEEDS = (1, 2, 3, 5)
_PLAYBACK_SECONDS = 120.0
#: The camera: vertical field of view and tilt from straight down (degrees), and the
#: share of the panel's half-height (and half-width) the extent may fill.
_FOVY = 45.0
_PHI = 35.0
_FILL = 0.8

#: The first UAV colours (then :func:`palette` picks more, none repeated).
_PALETTE = (
    "#4e98e2",
    "#f5774d",
    "#61cbff",
    "#b1b0ff",
    "#edcc61",
    "#f2a7d0",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
)

#: Explicit colours of the UAV states and the carrier's phases in the state rows, each
#: its own (Foxglove's ``customStates``; Lichtblick colours an enum by its value, which
#: gives each value its own colour too, docs/traces.md).
STATE_COLOURS: dict[str, str] = {
    "carried": "#8c8c8c",
    "unloading": "#f5a623",
    "flying": "#33ccff",
    "arrived": "#2ca02c",
    "depleted": "#e02020",
    "serving": "#b8f03c",
    "returning": "#9966ff",
    "waiting": "#d9b3ff",
    "landing": "#ff66cc",
    "stowed": "#1f7a4d",
    "lost": "#8b0000",
}
PHASE_COLOURS: dict[str, str] = {
    "idle": "#8c8c8c",
    "turn": "#edcc61",
    "accelerate": "#7fb2f0",
    "cruise": "#2f6fd6",
    "decelerate": "#1c3f80",
    "stopped": "#d9d9d9",
    "unloading": "#f5a623",
    "recovering": "#9966ff",
    "done": "#4d4d4d",
}

_SCENE_TOPICS = (
    TOPIC_STATIC,
    TOPIC_CARRIER_SCENE,
    TOPIC_UAV_SCENE,
    TOPIC_PATH_SCENE,
    TOPIC_DONE_SCENE,
    TOPIC_RECENT_SCENE,
    TOPIC_RANGE_SCENE,
)


def _titled(title: str, config: dict[str, Any]) -> dict[str, Any]:
    """A panel's settings with its title under the keys Foxglove and Lichtblick read."""
    return {"foxglovePanelTitle": title, "lichtblickPanelTitle": title, **config}


def mission_extent(scenario: Scenario, plan: Plan) -> tuple[float, float, float, float]:
    """The ground box (x_min, y_min, x_max, y_max) in m of the tasks, the start, the stops
    and the site's obstacles (the whole site is framed)."""
    xs = [scenario.carrier.start[0], *(t[0] for t in scenario.tasks)]
    ys = [scenario.carrier.start[1], *(t[1] for t in scenario.tasks)]
    xs += [stop.position[0] for stop in plan.stops]
    ys += [stop.position[1] for stop in plan.stops]
    for obstacle in scenario.obstacles:
        xs += [x for x, _ in obstacle.polygon]
        ys += [y for _, y in obstacle.polygon]
    return min(xs), min(ys), max(xs), max(ys)


def grid_spacing(span: float) -> float:
    """A round grid spacing (1, 2 or 5 × 10^k m) giving about 10 cells over ``span`` m."""
    raw = max(span, 1e-3) / 10.0
    power = 10.0 ** math.floor(math.log10(raw))
    for step in (1.0, 2.0, 5.0, 10.0):
        if raw <= step * power * (1 + 1e-9):
            return step * power
    return 10.0 * power  # pragma: no cover (the loop always returns)


def _round(value: float) -> float:
    """A coordinate for the JSON: 6 significant decimals, no -0."""
    return round(value, 6) + 0.0


def three_d_aspect() -> float:
    """Width over height of the 3D panel's drawing area at 1600 × 1000 px (the mosaic's),
    with the viewer's side bar open (Lichtblick opens it with a file: 320 px)."""
    width = (WINDOW_WIDTH - _SIDEBAR_PX) * _LEFT_PERCENT / 100.0
    height = _LAYOUT_HEIGHT * _THREE_D_PERCENT / 100.0 - _PANEL_PX
    return width / height


def camera_axes(phi: float) -> tuple[Point3D, Point3D, Point3D]:
    """The camera's right, up and forward unit vectors in ``world`` for a tilt of ``phi``
    degrees from straight down, azimuth 0 (the viewers' camera: it sits on the −y side of
    its target, +x to the right of the screen)."""
    p = math.radians(phi)
    return (1.0, 0.0, 0.0), (0.0, math.cos(p), math.sin(p)), (0.0, math.sin(p), -math.cos(p))


def projects_inside(
    points: Sequence[Point3D], target: Point3D, distance: float, phi: float, aspect: float
) -> bool:
    """Whether every point falls within :data:`_FILL` of the view of a camera at
    ``distance`` m from ``target``, tilted ``phi`` degrees, field of view :data:`_FOVY`."""
    right, up, forward = camera_axes(phi)
    camera = tuple(t - distance * f for t, f in zip(target, forward, strict=True))
    half = math.tan(math.radians(_FOVY) / 2.0) * _FILL
    for point in points:
        d = [a - b for a, b in zip(point, camera, strict=True)]
        depth = sum(a * b for a, b in zip(d, forward, strict=True))
        if depth <= 0.0:
            return False
        x = sum(a * b for a, b in zip(d, right, strict=True)) / depth
        y = sum(a * b for a, b in zip(d, up, strict=True)) / depth
        if abs(y) > half or abs(x) > half * aspect:
            return False
    return True


def framing_distance(
    points: Sequence[Point3D], target: Point3D, phi: float, aspect: float
) -> float:
    """The least camera distance (m, within 0.1 %) at which every point is in view."""
    low, high = 1e-3, 1.0
    while not projects_inside(points, target, high, phi, aspect):
        low, high = high, 2.0 * high
    while high - low > 1e-3 * high:
        middle = 0.5 * (low + high)
        if projects_inside(points, target, middle, phi, aspect):
            high = middle
        else:
            low = middle
    return high


def frame_ids(uavs: int) -> list[str]:
    """Every transform frame of a trace with ``uavs`` UAVs: world, the carrier, each UAV."""
    return [WORLD, CARRIER_FRAME, *(uav_frame(u) for u in range(uavs))]


def three_d_panel(scenario: Scenario, plan: Plan, *, preload: bool, uavs: int) -> dict[str, Any]:
    """The 3D panel: world frame, camera framing the extent, a grid over it, every scene
    topic, the transforms' axes and lines hidden."""
    x0, y0, x1, y1 = mission_extent(scenario, plan)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    span = max(x1 - x0, y1 - y0, 1.0)
    spacing = grid_spacing(span)
    divisions = math.ceil(1.2 * span / spacing) + 1
    divisions += divisions % 2  # even: the lines fall on multiples of the spacing
    top = max([t[2] for t in scenario.tasks] + [0.0])
    corners = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (0.0, top)]
    distance = framing_distance(corners, (cx, cy, 0.0), _PHI, three_d_aspect())
    return _titled(
        "Mission (world frame, m)",
        {
            "cameraState": {
                "perspective": True,
                "distance": _round(distance),
                "phi": _PHI,
                "thetaOffset": 0,
                "targetOffset": [_round(cx), _round(cy), 0],
                "target": [0, 0, 0],
                "targetOrientation": [0, 0, 0, 1],
                "fovy": _FOVY,
                "near": _round(max(0.01, distance / 1000.0)),
                "far": _round(max(5000.0, 20.0 * distance)),
            },
            "followMode": "follow-none",
            "followTf": WORLD,
            "scene": {
                "enableStats": False,
                "transforms": {
                    # the frames are hidden below; if a user shows them, no labels
                    # (the scene labels the UAVs) and thin grey lines, not yellow ones
                    "showLabel": False,
                    "editable": False,
                    "enablePreloading": preload,
                    "lineWidth": 1,
                    "lineColor": "#7f7f7f",
                },
            },
            # every frame hidden: no axes, no line to its parent (the default, 2 px
            # yellow, drew a fan from the origin to every UAV), no label
            "transforms": {f"frame:{frame}": {"visible": False} for frame in frame_ids(uavs)},
            "topics": {topic: {"visible": True} for topic in _SCENE_TOPICS},
            "layers": {
                "grid-world": {
                    "visible": True,
                    "frameLocked": True,
                    "label": f"Grid (world, {spacing:g} m)",
                    "instanceId": "grid-world",
                    "layerId": "foxglove.Grid",
                    "frameId": WORLD,
                    "size": _round(divisions * spacing),
                    "divisions": divisions,
                    "lineWidth": 1,
                    "color": "#248eff",
                    "position": [
                        _round(round(cx / spacing) * spacing),
                        _round(round(cy / spacing) * spacing),
                        0,
                    ],
                    "rotation": [0, 0, 0],
                    "order": 1,
                }
            },
        },
    )


def palette(count: int) -> list[str]:
    """``count`` distinct colours (``#rrggbb``): the ten of :data:`_PALETTE`, then hues a
    golden angle apart at three lightnesses, skipping any already taken."""
    colours = list(_PALETTE[:count])
    taken = set(colours)
    k = 0
    while len(colours) < count:
        hue = (k * 0.618033988749895) % 1.0
        lightness = (0.55, 0.7, 0.42)[k % 3]
        r, g, b = colorsys.hls_to_rgb(hue, lightness, 0.75)
        colour = f"#{round(255 * r):02x}{round(255 * g):02x}{round(255 * b):02x}"
        if colour not in taken:
            taken.add(colour)
            colours.append(colour)
        k += 1
    return colours


def _series(value: str, label: str, colour: str) -> dict[str, Any]:
    return {
        "value": value,
        "enabled": True,
        "timestampMethod": "receiveTime",
        "label": label,
        "color": colour,
    }


def _plot(title: str, paths: list[dict[str, Any]], *, energy: bool) -> dict[str, Any]:
    """A Plot panel of ``paths`` against time, its legend beside the curves (never over
    them), wide enough for a label and the value at the playback time."""
    config: dict[str, Any] = {"paths": paths}
    if energy:
        config |= {"minYValue": 0, "maxYValue": 1}
    config |= {
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "left",
        "showPlotValuesInLegend": True,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 175 if energy else 190,
    }
    return _titled(title, config)


def _groups(count: int, size: int) -> list[range]:
    return [range(start, min(count, start + size)) for start in range(0, count, size)]


def _span(group: range) -> str:
    return f"{group[0]}" if len(group) == 1 else f"{group[0]}–{group[-1]}"


def battery_plot(group: range, colours: Sequence[str], *, fleet: bool = True) -> dict[str, Any]:
    """A Plot of the energy left of the UAVs of ``group``, UAV u drawn in ``colours[u]``.

    Each UAV's series reads the fleet topic filtered to that UAV
    (:func:`~dessim.trace.schema.fleet_energy_path`); ``fleet=False`` reads the
    per-UAV topics instead (traces written before the fleet topic, which had every
    flying UAV's status there at every sample).
    """
    paths = [
        _series(
            fleet_energy_path(u) if fleet else f"{uav_status_topic(u)}.energy",
            f"uav/{u}",
            colours[u],
        )
        for u in group
    ]
    return _plot(f"Energy {_span(group)} (fraction of a full battery)", paths, energy=True)


def custom_states(names: Sequence[str], colours: dict[str, str]) -> dict[str, Any]:
    """Foxglove's per-value colours of a State Transitions series of an enum whose value
    ``k`` is ``names[k]``: one discrete state per value, labelled with its name."""
    return {
        "type": "discrete",
        "states": [
            {"value": str(code), "label": name, "color": colours[name]}
            for code, name in enumerate(names)
        ],
    }


def state_panel(group: range) -> dict[str, Any]:
    """State Transitions rows of the UAVs of ``group`` and the carrier's phase."""
    states = custom_states(UAV_STATES, STATE_COLOURS)
    paths = [
        {
            "value": f"{uav_status_topic(u)}.state_code",
            "enabled": True,
            "timestampMethod": "receiveTime",
            "label": f"uav/{u}",
            "customStates": states,
        }
        for u in group
    ]
    paths.append(
        {
            "value": f"{TOPIC_CARRIER_STATUS}.phase_code",
            "enabled": True,
            "timestampMethod": "receiveTime",
            "label": "carrier",
            "customStates": custom_states(CARRIER_PHASES, PHASE_COLOURS),
        }
    )
    return _titled(f"States {_span(group)} (and the carrier)", {"paths": paths, "isSynced": True})


def _tabbed(
    config: dict[str, Any], key: str, title: str, panels: Sequence[tuple[str, dict[str, Any]]]
) -> str:
    """Put ``panels`` (id, settings) into ``config``: one panel alone, or a Tab panel of
    them, each tab titled with its panel's title up to the unit (``Energy 0–8``): the
    tabs are what a viewer shows of a Tab panel, whose own title it does not draw."""
    for panel_id, settings in panels:
        config[panel_id] = settings
    if len(panels) == 1:
        return panels[0][0]
    tabs = [
        {"title": settings["foxglovePanelTitle"].split(" (")[0], "layout": panel_id}
        for panel_id, settings in panels
    ]
    tab_id = f"Tab!{key}"
    config[tab_id] = _titled(title, {"activeTabIdx": 0, "tabs": tabs})
    return tab_id


def playback_speed(duration: float) -> int:
    """The smallest of 1, 2, 3, 5 × that plays ``duration`` s in about two minutes."""
    for speed in _SPEEDS:
        if duration / speed <= _PLAYBACK_SECONDS:
            return speed
    return _SPEEDS[-1]


def series_per_plot(panel_px: float, tabbed: bool) -> int:
    """UAVs per battery plot whose legend rows all fit a panel ``panel_px`` high."""
    room = panel_px - _PANEL_PX - (_TAB_PX if tabbed else 0)
    return max(MIN_SERIES_PER_PLOT, int(room // _LEGEND_ROW_PX))


def mission_layout(
    scenario: Scenario,
    plan: Plan,
    *,
    trace_bytes: int = 0,
    duration: float = 0.0,
    fleet: bool = True,
) -> dict[str, Any]:
    """The layout of a trace of ``plan`` on ``scenario`` (``trace_bytes`` long, ``duration`` s).

    ``fleet``: the trace has the ``/uav/fleet`` topic, which the battery plots read
    (:func:`battery_plot`).
    """
    uavs = len(plan.task_order)
    config: dict[str, Any] = {
        "3D!mission": three_d_panel(
            scenario, plan, preload=trace_bytes <= PRELOAD_MAX_BYTES, uavs=uavs
        )
    }
    # the right column: the state panel tall enough for its rows (in a 1600 × 1000 px
    # window), the battery plots above it with as many UAVs per plot as legend rows fit
    state_groups = _groups(uavs, UAV_ROWS) or [range(0)]
    rows = max(len(g) for g in state_groups) + 1
    needed = rows * _ROW_PX + _AXIS_PX + _PANEL_PX + (_TAB_PX if len(state_groups) > 1 else 0)
    bottom = min(0.8, needed / _LAYOUT_HEIGHT)
    battery_px = (1.0 - bottom) * _LAYOUT_HEIGHT
    per_plot = series_per_plot(battery_px, tabbed=False)
    if uavs > per_plot:
        per_plot = series_per_plot(battery_px, tabbed=True)
    colours = palette(uavs)
    batteries = _tabbed(
        config,
        "batteries",
        "Energy left (fraction of a full battery)",
        [
            (f"Plot!batteries{i}", battery_plot(g, colours, fleet=fleet))
            for i, g in enumerate(_groups(uavs, per_plot))
        ],
    )
    progress = [_series(f"{TOPIC_CARRIER_STATUS}.speed", "carrier speed (m/s)", "#1f4fbf")]
    if scenario.mission == "collect":
        title = "Carrier speed (m/s), UAVs stowed / lost / waiting to land"
        progress += [
            _series(f"{TOPIC_PROGRESS}.stowed", "UAVs stowed", "#2ca02c"),
            _series(f"{TOPIC_PROGRESS}.lost", "UAVs lost", "#d62728"),
            _series(f"{TOPIC_PROGRESS}.waiting", "landing queue", "#9467bd"),
            _series(f"{TOPIC_PROGRESS}.flying", "UAVs flying out", "#61cbff"),
        ]
    else:
        title = "Carrier speed (m/s) and UAVs arrived / ran dry"
        progress += [
            _series(f"{TOPIC_PROGRESS}.arrived", "UAVs arrived", "#2ca02c"),
            _series(f"{TOPIC_PROGRESS}.depleted", "UAVs ran dry", "#d62728"),
            _series(f"{TOPIC_PROGRESS}.flying", "UAVs flying", "#61cbff"),
        ]
    config["Plot!carrier"] = _plot(title, progress, energy=False)
    states = _tabbed(
        config,
        "states",
        "UAV states and the carrier's phase",
        [(f"StateTransitions!states{i}", state_panel(g)) for i, g in enumerate(state_groups)],
    )
    config["RosOut!log"] = _titled(
        "Event log", {"searchTerms": [], "minLogLevel": 2, "topicToRender": TOPIC_LOG}
    )
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": playback_speed(duration)},
        "layout": {
            "direction": "row",
            "first": {
                "direction": "column",
                "first": "3D!mission",
                "second": {
                    "direction": "row",
                    "first": "Plot!carrier",
                    "second": "RosOut!log",
                    "splitPercentage": 50,
                },
                "splitPercentage": _THREE_D_PERCENT,
            },
            "second": {
                "direction": "column",
                "first": batteries,
                "second": states,
                "splitPercentage": round(100.0 * (1.0 - bottom), 1),
            },
            "splitPercentage": _LEFT_PERCENT,
        },
    }


def layout_text(layout: dict[str, Any]) -> str:
    """The layout file's text: indented JSON, keys in the order built, a final newline."""
    return json.dumps(layout, indent=2, ensure_ascii=False) + "\n"


def trace_layout(path: str | Path) -> dict[str, Any]:
    """The layout fitted to the trace at ``path`` (read back with the mcap reader)."""
    from dessim.errors import InputError
    from dessim.trace.reader import read_info, trace_scenario_plan

    info = read_info(path)
    scenario, plan = trace_scenario_plan(path, info.metadata)
    topics = {c.topic for c in info.channels}
    missing = [u for u in range(len(plan.task_order)) if uav_status_topic(u) not in topics]
    if missing:
        raise InputError(
            str(path), f"not a dessim trace of its plan: no topic {uav_status_topic(missing[0])}"
        )
    if TOPIC_TF not in topics:
        raise InputError(str(path), f"not a dessim trace: no topic {TOPIC_TF}")
    size = Path(path).stat().st_size
    return mission_layout(
        scenario, plan, trace_bytes=size, duration=info.duration, fleet=TOPIC_FLEET in topics
    )


def layout_path_for(trace: str | Path) -> Path:
    """Where the layout of a trace ``RUN.mcap`` goes by default: ``RUN.layout.json`` beside it."""
    trace = Path(trace)
    stem = trace.name[: -len(".mcap")] if trace.name.endswith(".mcap") else trace.name
    return trace.with_name(f"{stem}.layout.json")


def write_layout(trace: str | Path, output: str | Path | None = None) -> Path:
    """Write the layout of ``trace`` to ``output`` (default :func:`layout_path_for`)."""
    from dessim.files import atomic_write

    target = Path(output) if output is not None else layout_path_for(trace)
    text = layout_text(trace_layout(trace))
    with atomic_write(target, "w", what="the layout") as stream:
        stream.write(text)
    return target
