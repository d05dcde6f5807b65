"""Layouts fitted to a trace, and what the viewer showed: status curves, clamped energy, epoch.

Every layout is generated from a real trace written through the SimPy model and
read back with the mcap reader; every series it names is checked against the
topics and fields that trace holds.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from dessim.generate import random_scenario
from dessim.scenario import load_scenario
from dessim.simulation import Outcome
from dessim.trace import TOPIC_EVENTS, TOPIC_FLEET, fleet_energy_path, uav_status_topic
from dessim.trace.layout import (
    UAV_ROWS,
    grid_spacing,
    layout_text,
    mission_extent,
    mission_layout,
    palette,
    projects_inside,
    three_d_aspect,
    trace_layout,
)
from dessim.trace.schema import CARRIER_PHASES, EPOCH_NS, UAV_STATES, clean_energy
from planners import make_plan
from tests.helpers import FIG7
from tests.trace.traces import Read, read_all, write

CONFIG = FIG7.parents[2] / "configs" / "foxglove-layout.json"


def _panels(node: Any, config: dict[str, Any]) -> list[str]:
    """Every panel id the mosaic shows, tabs opened."""
    if isinstance(node, str):
        if node.startswith("Tab!"):
            return [node] + [
                p for tab in config[node]["tabs"] for p in _panels(tab["layout"], config)
            ]
        return [node]
    return _panels(node["first"], config) + _panels(node["second"], config)


def _series(layout: dict[str, Any]) -> list[str]:
    return [
        path["value"]
        for panel, settings in layout["configById"].items()
        if panel.startswith(("Plot", "StateTransitions"))
        for path in settings["paths"]
    ]


#: A message path with a filter on an array's elements (Foxglove's and Lichtblick's syntax).
_FILTERED = re.compile(r"(/[^.]+)\.(\w+)\[:\]\{(\w+)==(\d+)\}\.(\w+)")


def _check_layout(layout: dict[str, Any], read: Read) -> None:
    """Every panel placed and configured and titled for both viewers; every series traced."""
    config = layout["configById"]
    assert sorted(_panels(layout["layout"], config)) == sorted(config)
    for settings in config.values():
        assert settings["foxglovePanelTitle"] == settings["lichtblickPanelTitle"] != ""
        assert "title" not in settings
    for value in _series(layout):
        filtered = _FILTERED.fullmatch(value)
        if filtered:  # topic.array[:]{key==N}.field: some message has the element N
            topic, array, key, number, field = filtered.groups()
            elements = [e for _, _, m in read.messages[topic] for e in getattr(m, array)]
            assert any(getattr(e, key) == int(number) for e in elements), value
            assert field in elements[0].DESCRIPTOR.fields_by_name, value
            continue
        topic, field = value.split(".")
        assert topic in read.messages, value
        assert field in read.messages[topic][0][2].DESCRIPTOR.fields_by_name, value
    three_d = config["3D!mission"]
    assert (three_d["followMode"], three_d["followTf"]) == ("follow-none", "world")
    scenes = {t for t in read.messages if t.startswith("/scene/")}  # those with messages
    assert scenes <= set(three_d["topics"]) and all(
        t.startswith("/scene/") for t in three_d["topics"]
    )


@pytest.fixture(scope="module")
def trace25(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Read]:
    scenario = random_scenario(25, 5)
    plan = make_plan(scenario, "nearest", {}).plan
    path = tmp_path_factory.mktemp("trace25") / "run.mcap"
    write(path, scenario, plan, seed=1, rate=2.0)
    return path, read_all(path)


def test_a_25_uav_layout_names_every_uav(trace25: tuple[Path, Read]) -> None:
    path, read = trace25
    layout = trace_layout(path)
    _check_layout(layout, read)
    series = _series(layout)
    for uav in range(25):
        # the battery series: the fleet topic filtered to the UAV
        assert series.count(fleet_energy_path(uav)) == 1
        # the state rows: once each, with the carrier's phase in every group
        assert series.count(f"{uav_status_topic(uav)}.state_code") == 1
    config = layout["configById"]
    # more UAVs than legend rows fit: battery plots in groups, one tab each, every
    # legend row visible in its panel (30 px a row, under a title bar and the tabs)
    plots = [p for p in config if p.startswith("Plot!batteries")]
    sizes = [len(config[p]["paths"]) for p in plots]
    assert len(plots) > 1 and sum(sizes) == 25 and len(set(sizes[:-1])) == 1
    right = layout["layout"]["second"]
    battery_px = right["splitPercentage"] / 100 * 880
    assert max(sizes) * 30 + 30 + 32 <= battery_px
    assert [t["layout"] for t in config["Tab!batteries"]["tabs"]] == plots
    titles = [t["title"] for t in config["Tab!batteries"]["tabs"]]
    assert titles[0] == f"Energy 0–{sizes[0] - 1}" and titles[-1] == f"Energy {25 - sizes[-1]}–24"
    states = [p for p in config if p.startswith("StateTransitions!")]
    assert len(states) == math.ceil(25 / UAV_ROWS)
    assert all(len(config[p]["paths"]) <= UAV_ROWS + 1 for p in states)
    assert series.count("/carrier/status.phase_code") == len(states)


def test_the_figure_7_example_is_the_generators(
    fig7_trace: tuple[Path, Outcome, Read],
) -> None:
    """configs/foxglove-layout.json is the generated layout of the Figure 7 trace (nearest)."""
    path, _, read = fig7_trace
    layout = trace_layout(path)
    assert CONFIG.read_text() == layout_text(layout)
    _check_layout(layout, read)
    config = layout["configById"]
    # six UAVs: one plot and one state panel, tall enough for its 7 rows at 1000 px
    assert [p for p in config if p.startswith(("Plot!b", "StateTransitions"))] == [
        "Plot!batteries0",
        "StateTransitions!states0",
    ]
    assert len(config["StateTransitions!states0"]["paths"]) == 7
    right = layout["layout"]["second"]
    states_share = 1 - right["splitPercentage"] / 100
    assert states_share * 880 >= 7 * 64 + 30
    assert config["3D!mission"]["scene"]["transforms"]["enablePreloading"] is True


def test_layout_is_fitted_to_the_extent(tmp_path: Path) -> None:
    """A field far from the origin: the camera aims at its centre, the grid covers it."""
    base = random_scenario(8, 2, size=400.0)
    tasks = tuple((x + 5000.0, y - 3000.0, z) for x, y, z in base.tasks)
    carrier = dataclasses.replace(
        base.carrier, start=(base.carrier.start[0] + 5000.0, base.carrier.start[1] - 3000.0)
    )
    scenario = dataclasses.replace(base, tasks=tasks, carrier=carrier)
    plan = make_plan(scenario, "nearest", {}).plan
    path = tmp_path / "far.mcap"
    write(path, scenario, plan, rate=1.0)
    layout = trace_layout(path)
    three_d = layout["configById"]["3D!mission"]
    x0, y0, x1, y1 = mission_extent(scenario, plan)
    assert all(x0 <= t[0] <= x1 and y0 <= t[1] <= y1 for t in scenario.tasks)
    camera = three_d["cameraState"]
    cx, cy, _ = camera["targetOffset"]
    assert (cx, cy) == pytest.approx((0.5 * (x0 + x1), 0.5 * (y0 + y1)), abs=1e-5)
    # the whole extent (its corners on the ground and at the highest task) is in view
    # of the tilted camera, which frames it tightly (10 % nearer and it is not)
    top = max(t[2] for t in scenario.tasks)
    corners = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (0.0, top)]
    aim = (cx, cy, 0.0)
    distance, phi = camera["distance"], camera["phi"]
    assert projects_inside(corners, aim, distance, phi, three_d_aspect())
    assert not projects_inside(corners, aim, 0.9 * distance, phi, three_d_aspect())
    assert camera["far"] > camera["distance"] > camera["near"] > 0
    grid = three_d["layers"]["grid-world"]
    gx, gy, _ = grid["position"]
    half = grid["size"] / 2
    assert gx - half <= x0 and x1 <= gx + half and gy - half <= y0 and y1 <= gy + half
    spacing = grid["size"] / grid["divisions"]
    assert spacing == grid_spacing(max(x1 - x0, y1 - y0))
    assert 5 <= grid["divisions"] <= 30


@given(st.floats(min_value=1e-3, max_value=1e7))
def test_grid_spacing_is_round(span: float) -> None:
    spacing = grid_spacing(span)
    mantissa = spacing / 10 ** math.floor(math.log10(spacing) + 1e-9)
    assert round(mantissa, 6) in (1.0, 2.0, 5.0)
    assert span / 10 <= spacing * (1 + 1e-9) and spacing < span / 2


# --- what the viewer showed ----------------------------------------------------------------


def _fleet_rows(read: Read, uav: int) -> list[tuple[int, Any]]:
    """UAV ``uav``'s elements of the fleet topic: (log ns, element), one per message at most."""
    rows = []
    for log, _, message in read.messages[TOPIC_FLEET]:
        mine = [e for e in message.uavs if e.uav == uav]
        assert len(mine) <= 1
        rows += [(log, e) for e in mine]
    return rows


def test_flying_status_at_the_sampling_rate(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    """Energy is a curve: every 0.1 s in flight, falling at the launch's drain rate."""
    _, outcome, read = fig7_trace
    launches = {e.entity: e for _, _, e in read.messages[TOPIC_EVENTS] if e.kind == "launch"}
    flying_code = UAV_STATES.index("flying")
    for uav in outcome.uavs:
        rows = _fleet_rows(read, uav.uav)
        flying = [(log, e.energy) for log, e in rows if e.state_code == flying_code]
        launch = json.loads(launches[f"uav/{uav.uav}"].data_json)
        flight = (uav.arrival or 0.0) - uav.launch
        assert len(flying) >= math.floor(flight * 10)
        gaps = [b - a for (a, _), (b, _) in itertools.pairwise(flying)]
        assert max(gaps) <= 100_000_000
        energies = [energy for _, energy in flying]
        assert energies == sorted(energies, reverse=True) and energies[0] == 1.0
        for log, energy in flying:
            drained = 1.0 - launch["drain_rate"] * (log / 1e9 - uav.launch)
            assert energy == pytest.approx(drained, abs=1e-9)


def test_energies_are_clamped_and_clean(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    """Figure 7's flights use the whole range: the model's 2.2e-16 left is traced as 0."""
    _, outcome, read = fig7_trace
    assert any(0 < uav.energy_left < 1e-12 for uav in outcome.uavs)  # float noise in the model
    for uav in outcome.uavs:
        energies = [m.energy for _, _, m in read.messages[uav_status_topic(uav.uav)]]
        fleet = [e.energy for _, e in _fleet_rows(read, uav.uav)]
        assert all(0.0 <= e <= 1.0 and e == round(e, 9) for e in energies + fleet)
        assert energies[-1] == fleet[-1] == clean_energy(uav.energy_left)
        if uav.energy_left < 1e-9:
            assert energies[-1] == 0.0


@given(st.floats(allow_nan=False))
def test_clean_energy(energy: float) -> None:
    cleaned = clean_energy(energy)
    assert 0.0 <= cleaned <= 1.0 and math.copysign(1.0, cleaned) == 1.0
    assert abs(cleaned - min(1.0, max(0.0, energy))) <= 5e-10


def test_fixed_epoch(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    """The mission starts at 2000-01-01 00:00:00 UTC: a viewer's UTC clock reads t."""
    _, outcome, read = fig7_trace
    assert datetime.fromtimestamp(EPOCH_NS / 1e9, tz=UTC) == datetime(2000, 1, 1, tzinfo=UTC)
    assert read.metadata["run"]["epoch_ns"] == str(EPOCH_NS)
    # read_all takes the epoch off: the first message is at t = 0, the last at the makespan
    first = min(min(read.times(t)) for t in read.messages)
    last = max(max(read.times(t)) for t in read.messages)
    assert (first, last) == (0, round(outcome.makespan * 1e9))
    events = [m for _, _, m in read.messages[TOPIC_EVENTS]]
    assert [log for log, _, _ in read.messages[TOPIC_EVENTS]] == [
        round(e.time * 1e9) for e in events
    ]


def test_per_uav_status_at_state_changes_only(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    """/uav/N/status: t = 0, one message per state change and the final state again at
    the mission's end (so that the state row draws it as a bar); the samples are in
    /uav/fleet."""
    _, outcome, read = fig7_trace
    end = round(outcome.makespan * 1e9)
    for uav in outcome.uavs:
        rows = read.messages[uav_status_topic(uav.uav)]
        states = [m.state for _, _, m in rows]
        assert rows[0][0] == 0 and states[0] == "carried"
        assert rows[-1][0] == end
        changes = states[:-1] if states[-1] == states[-2] else states
        assert all(a != b for a, b in itertools.pairwise(changes)), states
    fleet_times = read.times(TOPIC_FLEET)
    assert fleet_times == sorted(set(fleet_times)) and fleet_times[0] == 0
    assert len(read.messages[TOPIC_FLEET][0][2].uavs) == len(outcome.uavs)  # t = 0: all


def test_a_trace_without_the_fleet_topic_plots_the_uav_topics() -> None:
    """Traces written before /uav/fleet: the battery series read /uav/N/status.energy."""
    scenario = random_scenario(3, 2)
    plan = make_plan(scenario, "nearest", {}).plan
    old = _series(mission_layout(scenario, plan, fleet=False))
    new = _series(mission_layout(scenario, plan))
    for uav in range(3):
        assert old.count(f"{uav_status_topic(uav)}.energy") == 1
        assert new.count(fleet_energy_path(uav)) == 1
        assert f"{uav_status_topic(uav)}.energy" not in new


# --- at a glance: colours, frames, sizes (issue 26) ------------------------------------------


def _state_paths(layout: dict[str, Any]) -> list[dict[str, Any]]:
    return [
        path
        for panel, settings in layout["configById"].items()
        if panel.startswith("StateTransitions")
        for path in settings["paths"]
    ]


def test_every_state_has_its_own_explicit_colour(trace25: tuple[Path, Read]) -> None:
    """State rows plot the enums, and every value of a row has a colour of its own."""
    path, read = trace25
    layout = trace_layout(path)
    rows = _state_paths(layout)
    assert len(rows) == 25 + math.ceil(25 / UAV_ROWS)
    for row in rows:
        names = CARRIER_PHASES if row["label"] == "carrier" else UAV_STATES
        custom = row["customStates"]
        assert custom["type"] == "discrete"
        states = custom["states"]
        assert [s["label"] for s in states] == list(names)
        assert [s["value"] for s in states] == [str(code) for code in range(len(names))]
        colours = [s["color"].lower() for s in states]
        assert len(set(colours)) == len(colours)
        assert all(re.fullmatch(r"#[0-9a-f]{6}", c) for c in colours)
    # the traced enums name the same states in the same order
    status = read.messages[uav_status_topic(0)][0][2]
    enum = status.DESCRIPTOR.fields_by_name["state_code"].enum_type
    assert [v.name for v in enum.values] == list(UAV_STATES)
    carrier = read.messages["/carrier/status"][0][2]
    enum = carrier.DESCRIPTOR.fields_by_name["phase_code"].enum_type
    assert [v.name for v in enum.values] == list(CARRIER_PHASES)
    assert {CARRIER_PHASES[m.phase_code] for _, _, m in read.messages["/carrier/status"]} == {
        m.phase for _, _, m in read.messages["/carrier/status"]
    }


def test_transform_frames_are_hidden(trace25: tuple[Path, Read]) -> None:
    """No axes, no yellow line from each frame to its parent, no frame labels: every
    frame the trace's /tf names is listed hidden."""
    path, read = trace25
    three_d = trace_layout(path)["configById"]["3D!mission"]
    frames = {
        name
        for _, _, message in read.messages["/tf"]
        for tf in message.transforms
        for name in (tf.parent_frame_id, tf.child_frame_id)
    }
    assert frames <= {key.removeprefix("frame:") for key in three_d["transforms"]}
    assert all(setting == {"visible": False} for setting in three_d["transforms"].values())
    settings = three_d["scene"]["transforms"]
    assert settings["showLabel"] is False and settings["lineColor"].lower() != "#ffff00"


@given(st.integers(min_value=1, max_value=300))
def test_palette_has_no_repeats(count: int) -> None:
    colours = palette(count)
    assert len(colours) == count == len({c.lower() for c in colours})


def test_battery_colours_do_not_repeat_across_the_fleet(trace25: tuple[Path, Read]) -> None:
    path, _ = trace25
    config = trace_layout(path)["configById"]
    colours = [
        series["color"]
        for panel, settings in config.items()
        if panel.startswith("Plot!batteries")
        for series in settings["paths"]
    ]
    assert len(colours) == 25 == len(set(colours))


def _static_sizes(read: Read) -> tuple[float, float]:
    """The task spheres' diameter and the stop discs' diameter of a trace (m)."""
    entities = {e.id: e for e in read.messages["/scene/static"][0][2].entities}
    (task,) = {s.size.x for s in entities["tasks"].spheres}
    (stop,) = {c.size.x for c in entities["stops"].cylinders}
    return task, stop


def test_marker_sizes_scale_with_the_extent(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path
) -> None:
    """Figure 7 and the same mission 10 times larger: the markers are 10 times larger
    too, so that both keep their size on the screen at the layout's camera distance
    (a task sphere at least 8 px of the 3D panel's height at 1600 × 1000); lines are
    drawn in pixels whatever the extent."""
    path, _, read = fig7_trace
    base = load_scenario(FIG7, [])
    large = dataclasses.replace(
        base,
        tasks=tuple((10 * x, 10 * y, 10 * z) for x, y, z in base.tasks),
        carrier=dataclasses.replace(
            base.carrier, start=(10 * base.carrier.start[0], 10 * base.carrier.start[1])
        ),
        uav=dataclasses.replace(base.uav, range=10 * base.uav.range),
    )
    plan = make_plan(large, "nearest", {}).plan
    large_path = tmp_path / "large.mcap"
    write(large_path, large, plan, rate=1.0)
    large_read = read_all(large_path)
    small_sizes, large_sizes = _static_sizes(read), _static_sizes(large_read)
    assert large_sizes == pytest.approx(tuple(10 * s for s in small_sizes))
    for trace, sizes in ((path, small_sizes), (large_path, large_sizes)):
        camera = trace_layout(trace)["configById"]["3D!mission"]["cameraState"]
        seen = 2 * camera["distance"] * math.tan(math.radians(camera["fovy"]) / 2)
        panel_px = 880 * 0.7 - 30
        assert sizes[0] / seen * panel_px >= 8
    for message in (
        m
        for topic in read.messages
        if topic.startswith("/scene/")
        for _, _, m in read.messages[topic]
    ):
        for entity in message.entities:
            for line in entity.lines:
                assert line.scale_invariant and line.thickness >= 1.5
