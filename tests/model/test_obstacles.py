"""Obstacles: hand-computed legs and flights, refusals, and property checks on random fields.

The hand-computed cases use a 4 m × 5 m box [8, 12] × [−2, 3] between (0, 0) and (20, 0):
around its lower side the leg is two √68 m segments and one 4 m segment, each a
rest-to-rest drive with a turn of atan(2/8) at the start and at both corners.
"""

from __future__ import annotations

import heapq
import itertools
import json
import math

import numpy as np
import pytest
import shapely
import shapely.affinity
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString, Polygon

from dessim.batch import evaluate_block
from dessim.errors import InputError
from dessim.kinematics import PolylineLeg, drive_time, polyline_leg, turn_time
from dessim.noise import FactorBlock
from dessim.obstacles import LENGTH, CarrierField, FlightField, carrier_field, path_length
from dessim.plan import Plan, Stop
from dessim.plan_check import check_plan
from dessim.scenario import CarrierSpec, Obstacle, Scenario, UAVSpec, parse_scenario_text
from dessim.schedule import evaluate
from dessim.simulation import simulate
from dessim.site import ObstacleSite, site_of

BOX = Obstacle(((8.0, -2.0), (12.0, -2.0), (12.0, 3.0), (8.0, 3.0)), math.inf, "building")


def carrier(**changes: object) -> CarrierSpec:
    values: dict[str, object] = {
        "start": (0.0, 0.0),
        "heading": 0.0,
        "max_speed": 2.0,
        "acceleration": 1.0,
        "turn_rate": 1.0,
        "unload_time": 1.0,
        "unload": "per_stop",
        "uavs": 1,
    }
    values.update(changes)
    return CarrierSpec(**values)  # type: ignore[arg-type]


def site_with(obstacles: tuple[Obstacle, ...], **changes: object) -> ObstacleSite:
    scenario = Scenario(
        "box",
        carrier(**changes),
        UAVSpec(5.0, 100.0, "distance"),
        ((20.0, 0.0, 0.0),),
        obstacles=obstacles,
    )
    site = site_of(scenario)
    assert isinstance(site, ObstacleSite)
    return site


def test_leg_around_one_box_with_both_turns() -> None:
    site = site_with((BOX,))
    leg = site.carrier_leg((0.0, 0.0), (20.0, 0.0), 0.0, 2.0, 1.0, 1.0)
    assert isinstance(leg, PolylineLeg)
    assert leg.path == [(0.0, 0.0), (8.0, -2.0), (12.0, -2.0), (20.0, 0.0)]
    theta = math.atan2(2.0, 8.0)
    assert leg.distance == pytest.approx(2 * math.sqrt(68.0) + 4.0, rel=1e-12)
    # Three turns of θ at 1 rad/s; drives √68/2 + 2 (twice) and 4/2 + 2 (v²/a = 4 m).
    assert leg.turn_time == pytest.approx(3 * theta, rel=1e-12)
    assert leg.duration == pytest.approx(3 * theta + math.sqrt(68.0) + 4.0 + 4.0, rel=1e-12)
    assert leg.heading == pytest.approx(theta)


def test_least_time_differs_from_shortest() -> None:
    # Facing the upper corner with a slow turn (0.1 rad/s): the upper side is 0.6 m longer
    # (0.3 s of driving) but saves 0.38 rad of turning (3.8 s).
    heading = math.atan2(3.0, 8.0)
    site = site_with((BOX,), heading=heading, turn_rate=0.1)
    path = site.carrier_path((0.0, 0.0), (20.0, 0.0), heading)
    assert path == [(0.0, 0.0), (8.0, 3.0), (12.0, 3.0), (20.0, 0.0)]
    lower = [(0.0, 0.0), (8.0, -2.0), (12.0, -2.0), (20.0, 0.0)]
    assert path_length(lower) < path_length(path)
    fast = polyline_leg(path, heading, 2.0, 1.0, 0.1).duration
    slow = polyline_leg(lower, heading, 2.0, 1.0, 0.1).duration
    assert fast == pytest.approx(2 * math.atan2(3.0, 8.0) / 0.1 + math.sqrt(73.0) + 8.0, rel=1e-12)
    assert slow > fast


def test_flight_around_a_tall_building() -> None:
    flights = FlightField((BOX,), 0.0)
    path = flights.path((0.0, 0.0), (20.0, 0.0, 6.0), 100.0)
    assert path is not None
    track = 2 * math.sqrt(68.0) + 4.0
    assert [p[:2] for p in path] == [(0.0, 0.0), (8.0, -2.0), (12.0, -2.0), (20.0, 0.0)]
    assert path_length(path) == pytest.approx(math.hypot(track, 6.0), rel=1e-12)
    # The climb is spread evenly over the ground track (the walls unfolded).
    assert path[1][2] == pytest.approx(6.0 * math.sqrt(68.0) / track, rel=1e-12)


def test_flight_over_a_low_building() -> None:
    slab = Obstacle(
        ((10.0, -1000.0), (20.0, -1000.0), (20.0, 1000.0), (10.0, 1000.0)), 5.0, "building"
    )
    flights = FlightField((slab,), 0.0)
    path = flights.path((0.0, 0.0), (30.0, 0.0, 2.0), 100.0)
    assert path is not None
    expected = [(0.0, 0.0, 0.0), (10.0, 0.0, 5.0), (20.0, 0.0, 5.0), (30.0, 0.0, 2.0)]
    assert np.asarray(path) == pytest.approx(np.asarray(expected), abs=1e-9)
    assert path_length(path) == pytest.approx(math.sqrt(125.0) + 10.0 + math.sqrt(109.0), rel=1e-12)
    # With a clearance of 1 m it flies 1 m higher, 1 m further out on each side.
    higher = FlightField((slab,), 1.0).path((0.0, 0.0), (30.0, 0.0, 2.0), 100.0)
    assert higher is not None
    expected = [(0.0, 0.0, 0.0), (9.0, 0.0, 6.0), (21.0, 0.0, 6.0), (30.0, 0.0, 2.0)]
    assert np.asarray(higher) == pytest.approx(np.asarray(expected), abs=1e-9)


SITE_YAML = """
name: site
carrier: {{start: [0, 0], max_speed: 2, acceleration: 1, turn_rate: 1, unload_time: 1}}
uav: {{speed: 5, range: 60}}
tasks: {tasks}
obstacles: {obstacles}
"""


def parse(tasks: str, obstacles: str) -> Scenario:
    return parse_scenario_text(SITE_YAML.format(tasks=tasks, obstacles=obstacles), "site.yaml")


def refusal(tasks: str, obstacles: str) -> str:
    with pytest.raises(InputError) as caught:
        parse(tasks, obstacles)
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_task_unreachable_because_of_a_no_fly_zone_is_refused() -> None:
    # No flying below 40 m over [-50, 50]²; the task hovers at 45 m over its middle. From
    # the edge the flight is at least 40 m up the wall plus √(50² + 5²) m across: > 60 m.
    zone = "[{polygon: [[-50, -50], [50, -50], [50, 50], [-50, 50]], height: 40, kind: no_fly}]"
    message = refusal("[[0, 0, 45]]", zone)
    assert message.startswith("site.yaml: tasks[0]:")
    assert "task 0" in message and "obstacle 0 (no_fly, 40.0 m high)" in message
    # A lower, smaller zone: a stop 23.8 m out flies over its 5 m ceiling.
    small = "[{polygon: [[-20, -20], [20, -20], [20, 20], [-20, 20]], height: 5, kind: no_fly}]"
    assert parse("[[0, 0, 45]]", small).obstacles


def test_site_refusals_name_the_field() -> None:
    box = "{polygon: [[8, -2], [12, -2], [12, 3], [8, 3]], height: 10}"
    assert "tasks[0]: task 0 [10.0, 0.0, 5.0] is inside obstacle 0" in refusal(
        "[[10, 0, 5]]", f"[{box}]"
    )
    start = "[{polygon: [[-1, -1], [1, -1], [1, 1], [-1, 1]], height: 3}]"
    assert "carrier.start: the carrier starts at [0.0, 0.0], inside" in refusal(
        "[[10, 0, 5]]", start
    )
    bowtie = "[{polygon: [[0, 5], [2, 7], [2, 5], [0, 7]], height: 3}]"
    assert "obstacles[0].polygon: obstacle 0 is not simple" in refusal("[[10, 0, 5]]", bowtie)
    assert "obstacles[0].height" in refusal(
        "[[10, 0, 5]]", "[{polygon: [[5, 5], [6, 5], [6, 6]], height: 0}]"
    )
    assert "obstacles[0].kind" in refusal(
        "[[10, 0, 5]]", "[{polygon: [[5, 5], [6, 5], [6, 6]], height: 1, kind: tree}]"
    )
    assert "obstacles[0].polygon" in refusal(
        "[[10, 0, 5]]", "[{polygon: [[5, 5], [6, 5]], height: 1}]"
    )


def test_plan_with_a_stop_inside_an_obstacle_is_refused() -> None:
    scenario = parse(
        "[[20, 0, 5]]", "[{polygon: [[8, -2], [12, -2], [12, 3], [8, 3]], height: .inf}]"
    )
    assert scenario.obstacles[0].height == math.inf
    inside = Plan("site", "hand", (Stop((10.0, 0.0), (0,)),))
    with pytest.raises(
        InputError, match=r"stops\[0\]\.position: stop 0 at \[10.0, 0.0\] is inside"
    ):
        check_plan(inside, scenario, "plan.json")
    fine = Plan("site", "hand", (Stop((20.0, 0.0), (0,)),))
    check_plan(fine, scenario, "plan.json")
    schedule = evaluate(scenario, fine)
    assert schedule.carrier_distance == pytest.approx(2 * math.sqrt(68.0) + 4.0)


# Property checks on random fields ---------------------------------------------------------


@st.composite
def fields(draw: st.DrawFn, kinds: tuple[str, ...] = ("building",)) -> tuple[Obstacle, ...]:
    """1–5 random boxes and triangles in [10, 90]², overlapping at times, random heights."""
    count = draw(st.integers(1, 5))
    obstacles = []
    for _ in range(count):
        x, y = draw(st.floats(10, 80)), draw(st.floats(10, 80))
        w, h = draw(st.floats(2, 25)), draw(st.floats(2, 25))
        height = draw(st.sampled_from([3.0, 8.0, 15.0, math.inf]))
        kind = draw(st.sampled_from(kinds))
        if draw(st.booleans()):
            ring = ((x, y), (x + w, y), (x + w, y + h), (x, y + h))
        else:
            ring = ((x, y), (x + w, y + draw(st.floats(-5, 5))), (x + draw(st.floats(0, w)), y + h))
        obstacles.append(Obstacle(ring, height, kind))  # type: ignore[arg-type]
    return tuple(obstacles)


def union_of(obstacles: tuple[Obstacle, ...]) -> shapely.Geometry:
    return shapely.union_all([Polygon(o.polygon) for o in obstacles])


def free_point(draw: st.DrawFn, union: shapely.Geometry) -> tuple[float, float]:
    x, y = draw(st.floats(0, 100)), draw(st.floats(0, 100))
    assume(union.distance(shapely.Point(x, y)) > 1e-3)
    return (x, y)


def brute_force_shortest(
    union: shapely.Geometry, start: tuple[float, float], end: tuple[float, float]
) -> float:
    """A second implementation: every vertex of the union, visibility by shapely's
    ``covers`` on the free space, Dijkstra on lengths."""
    nodes = [start, end]
    for part in getattr(union, "geoms", [union]):
        for ring in [part.exterior, *part.interiors]:
            nodes.extend(tuple(c) for c in list(ring.coords)[:-1])
    free = shapely.box(-1e3, -1e3, 1e3, 1e3).difference(union.buffer(-1e-6, join_style="mitre"))
    best = {0: 0.0}
    queue = [(0.0, 0)]
    seen: set[int] = set()
    while queue:
        cost, node = heapq.heappop(queue)
        if node in seen:
            continue
        seen.add(node)
        if node == 1:
            return cost
        for other in range(len(nodes)):
            if other in seen or nodes[other] == nodes[node]:
                continue
            if not free.covers(LineString([nodes[node], nodes[other]])):
                continue
            total = cost + math.dist(nodes[node], nodes[other])
            if total < best.get(other, math.inf):
                best[other] = total
                heapq.heappush(queue, (total, other))
    return math.inf


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_carrier_paths_avoid_obstacles_and_equal_a_brute_force_graph(data: st.DataObject) -> None:
    obstacles = data.draw(fields())
    union = union_of(obstacles)
    start, end = free_point(data.draw, union), free_point(data.draw, union)
    assume(start != end)
    # Instantaneous motion: least time is shortest length, comparable with the brute force.
    field = carrier_field(obstacles, 0.0)
    found = field.least_cost_path(start, end, 0.0, LENGTH, math.inf)
    expected = brute_force_shortest(union, start, end)
    if found is None:
        assert expected == math.inf
        return
    assert path_length(found) == pytest.approx(expected, rel=1e-9)
    interior = union.buffer(-1e-6, join_style="mitre")
    for a, b in itertools.pairwise(found):
        assert not LineString([a, b]).intersects(interior)
    # With finite rates the least-time leg avoids the obstacles too, and costs no more
    # than the shortest path driven with its turns.
    scenario = Scenario(
        "field",
        carrier(start=start, turn_rate=0.5),
        UAVSpec(5.0, 100.0, "distance"),
        ((50.0, 50.0, 0.0),),
        obstacles=obstacles,
    )
    site = site_of(scenario)
    leg = site.carrier_leg(start, end, 0.0, 2.0, 1.0, 0.5)
    path = leg.path if isinstance(leg, PolylineLeg) else [leg.start, leg.end]
    for a, b in itertools.pairwise(path):
        assert not LineString([a, b]).intersects(interior)
    assert leg.duration <= polyline_leg(found, 0.0, 2.0, 1.0, 0.5).duration * (1 + 1e-12)
    # The leg time is the sum over its segments of the turn and the rest-to-rest drive.
    expected, heading = 0.0, 0.0
    for a, b in itertools.pairwise(path):
        bearing = math.atan2(b[1] - a[1], b[0] - a[0])
        expected += turn_time(heading, bearing, 0.5) + drive_time(math.dist(a, b), 2.0, 1.0)
        heading = bearing
    assert leg.duration == pytest.approx(expected, rel=1e-12)


def test_the_raster_discards_no_free_segment() -> None:
    # Rings with holes, rotated, grown: the graph with the raster's pre-filter is the
    # graph of every tangent pair tested exactly.
    rng = np.random.default_rng(3)
    discarded = 0
    for _ in range(10):
        shapes = []
        for _ in range(int(rng.integers(2, 7))):
            x, y = rng.uniform(0, 100, 2)
            w, h = rng.uniform(7, 30, 2)
            shape = shapely.box(x, y, x + w, y + h)
            if rng.random() < 0.5:
                shape = shape.difference(shapely.box(x + 2, y + 2, x + w - 2, y + h - 2))
            shape = shapely.affinity.rotate(shape, float(rng.uniform(0, 90)))
            shapes.append(shape.buffer(float(rng.choice([0.0, 1.0])), join_style="mitre"))
        field = CarrierField(shapes)
        tangent = field._tangency()
        i, j = np.nonzero(np.triu(tangent & tangent.T, 1))
        free = field.segments_free(field.nodes[i], field.nodes[j])
        expected = np.zeros_like(field.visible)
        expected[i[free], j[free]] = expected[j[free], i[free]] = True
        assert (field.visible == expected).all()
        discarded += len(i) - len(field._unsure(i, j, field.nodes[i], field.nodes[j])[0])
    assert discarded > 0  # the raster did prove segments blocked


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_flight_paths_enter_no_obstacle(data: st.DataObject) -> None:
    obstacles = data.draw(fields(("building", "no_fly")))
    union = union_of(obstacles)
    ground = free_point(data.draw, union)
    x, y = data.draw(st.floats(0, 100)), data.draw(st.floats(0, 100))
    task = (x, y, data.draw(st.floats(0, 30)))
    flights = FlightField(obstacles, data.draw(st.sampled_from([0.0, 1.0])))
    assume(flights.inside(task) is None)
    path = flights.path(ground, task, 500.0)
    if path is None:
        return
    assert path[0] == (ground[0], ground[1], 0.0) and path[-1] == task
    # Dense samples of every segment, against every grown prism eroded by 1 µm.
    for a, b in itertools.pairwise(path):
        s = np.linspace(0.0, 1.0, 2001)
        points = np.asarray(a)[None, :] + s[:, None] * (np.asarray(b) - np.asarray(a))[None, :]
        for prism in flights.prisms:
            eroded = prism.footprint.buffer(-1e-6, join_style="mitre")
            inside = shapely.contains_xy(eroded, points[:, 0], points[:, 1])
            assert not (inside & (points[:, 2] < prism.top - 1e-9)).any()
    assert path_length(path) >= math.dist((ground[0], ground[1], 0.0), task) - 1e-9


@settings(max_examples=25, deadline=None)
@given(data=st.data(), mission=st.sampled_from(["deploy", "collect"]))
def test_engines_agree_on_obstacle_missions(data: st.DataObject, mission: str) -> None:
    obstacles = data.draw(fields(("building", "no_fly", "no_drive")))
    union = shapely.union_all([Polygon(o.polygon) for o in obstacles if o.kind != "no_fly"])
    fly = shapely.union_all([Polygon(o.polygon) for o in obstacles if o.kind != "no_drive"])
    m = data.draw(st.integers(1, 4))
    tasks = []
    for _ in range(m):
        x, y = free_point(data.draw, fly)
        tasks.append((x, y, data.draw(st.floats(0, 20))))
    start = free_point(data.draw, union)
    stops = [
        Stop(free_point(data.draw, union), (q,), (q,) if mission == "collect" else ())
        for q in range(m)
    ]
    uav = UAVSpec(5.0, 150.0, "endurance", service_time=3.0 if mission == "collect" else 0.0)
    scenario = Scenario(
        "field",
        carrier(start=start, uavs=m, return_to_start=data.draw(st.booleans())),
        uav,
        tuple(tasks),
        mission=mission,
        obstacles=obstacles,
    )  # type: ignore[arg-type]
    plan = Plan("field", "hand", tuple(stops))
    site = site_of(scenario)
    try:
        for stop in stops:
            site.carrier_leg(start, stop.position, 0.0, 2.0, 1.0, 1.0)
    except ValueError:
        assume(False)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    block = FactorBlock(
        rng.uniform(0.6, 1.4, (3, m)),
        rng.uniform(0.6, 1.4, (3, m)),
        rng.uniform(0.6, 1.4, (3, m)),
        rng.uniform(0.6, 1.4, (3, m)),
        rng.uniform(0.6, 1.4, 3),
    )
    result = evaluate_block(scenario, plan, block)
    for row in range(3):
        factors = block.row(row)
        schedule = evaluate(scenario, plan, factors)
        outcome = simulate(scenario, plan, factors)
        assert result.makespan[row] == pytest.approx(schedule.makespan, abs=1e-9)
        assert outcome.makespan == pytest.approx(schedule.makespan, abs=1e-9)
        assert outcome.carrier_distance == pytest.approx(schedule.carrier_distance, abs=1e-9)
        assert bool(result.success[row]) is schedule.success is outcome.success


def test_paths_are_output(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    from dessim.cli import main

    folder = Path(str(tmp_path))
    source = folder / "box.yaml"
    source.write_text(
        SITE_YAML.format(
            tasks="[[20, 0, 5], [30, 0, 5]]",
            obstacles="[{polygon: [[8, -2], [12, -2], [12, 3], [8, 3]], height: .inf}]",
        ).replace("range: 60", "range: 6")
    )
    plan_file = folder / "plan.json"
    assert main(["plan", str(source), "--planner", "tsp", "-o", str(plan_file)]) == 0
    stops = json.loads(plan_file.read_text())["stops"]
    scenario = parse("[[20, 0, 5], [30, 0, 5]]", "[]")
    assert stops[0]["path"][0] == list(scenario.carrier.start)
    interior = Polygon(BOX.polygon).buffer(-1e-6)
    for stop in stops:
        assert stop["path"][-1] == stop["position"]
        assert not LineString(stop["path"]).intersects(interior)
    capsys.readouterr()
    assert main(["simulate", str(source), "--plan", str(plan_file), "--json"]) == 0
    paths = json.loads(capsys.readouterr().out)["paths"]
    assert [leg for leg in paths["legs"]] == [stop["path"] for stop in stops]
    assert {flight["task"] for flight in paths["flights"]} == {0, 1}


FIELD = """
name: field
carrier: {start: [0, 0], heading: 0, max_speed: 2, acceleration: 1, turn_rate: 1, unload_time: 1}
uav: {speed: 5, range: 25, clearance: 1}
tasks: [[20, 0, 5], [10, 8, 10], [30, 30, 10], [45, 5, 12], [15, 40, 3], [40, 45, 8]]
obstacles:
  - {polygon: [[8, -2], [12, -2], [12, 3], [8, 3]], height: .inf, kind: building}
  - {polygon: [[25, 20], [35, 20], [35, 28], [25, 28]], height: 20, kind: building}
  - {polygon: [[38, 0], [50, 0], [50, 10], [38, 10]], height: 30, kind: no_drive}
  - {polygon: [[10, 30], [20, 30], [20, 35], [10, 35]], height: 50, kind: no_fly}
"""


@pytest.mark.parametrize("planner", ["tsp", "nearest", "lee2016", "refine"])
def test_planners_are_feasible_with_obstacles(planner: str) -> None:
    from planners import make_plan

    scenario = parse_scenario_text(FIELD, "field.yaml")
    plan = make_plan(scenario, planner).plan
    check_plan(plan, scenario, "plan")
    site = site_of(scenario)
    assert isinstance(site, ObstacleSite)
    for stop in plan.stops:
        assert site.stop_problem(stop.position) is None
        assert all(site.reaches(stop.position, scenario.tasks[q]) for q in stop.tasks)
    schedule = evaluate(scenario, plan)
    assert schedule.success
    # A straight plan of the same stops would drive through the first building.
    assert schedule.carrier_distance >= sum(
        math.dist(a, b)
        for a, b in itertools.pairwise([scenario.carrier.start, *(s.position for s in plan.stops)])
    )


def test_refine_lowers_the_true_makespan_with_paths() -> None:
    from planners import make_plan

    scenario = parse_scenario_text(FIELD, "field.yaml")
    baseline = min(
        make_plan(scenario, p).prediction.makespan for p in ("lee2016", "tsp", "nearest")
    )
    result = make_plan(scenario, "refine", {"max_iterations": 60})
    # The prediction is the closed form with the site's legs and flights: what refine scores.
    assert result.prediction.makespan == evaluate(scenario, result.plan).makespan
    assert result.prediction.makespan < baseline
    site = site_of(scenario)
    assert isinstance(site, ObstacleSite)
    for stop in result.plan.stops:
        assert site.stop_problem(stop.position) is None
        assert all(site.reaches(stop.position, scenario.tasks[q]) for q in stop.tasks)


def test_exact_refuses_obstacles(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    from pathlib import Path

    from dessim.cli import main
    from planners import make_plan
    from tests.helpers import assert_refused

    scenario = parse_scenario_text(FIELD, "field.yaml")
    with pytest.raises(InputError, match="exact does not plan around obstacles"):
        make_plan(scenario, "exact")
    source = Path(str(tmp_path)) / "field.yaml"
    source.write_text(FIELD)
    status = main(["plan", str(source), "--planner", "exact"])
    assert_refused(status, capsys.readouterr().err, "exact does not plan around obstacles")
