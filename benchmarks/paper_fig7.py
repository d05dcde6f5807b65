"""Reproduce the paper's Figure 7 and check its two-task optimality claim; rewrite docs/paper.md.

Run as ``.venv/bin/python -m benchmarks.paper_fig7``. Four generated regions of
docs/paper.md are rewritten between their markers, nothing else:

- ``fig7``: for d_max ∈ {7, 15, 25, 35} on data/scenarios/paper_fig7.yaml, the
  clusters (stops), carrier distance (m) and makespan (s) of ``lee2016`` beside
  the paper's statements, the same for ``nearest`` and ``tsp``, and the plan
  plots written to docs/figures/fig7_d*.png;
- ``fig7-start``: the start-pose search — the paper does not give the carrier's
  start, so a small set of natural poses is scored by how close ``lee2016`` comes
  to the paper's 201.24 m and 52.95 s at d_max = 7;
- ``tour-fallback``: the open-path solver's k-d leaf decomposition (used above
  1,000 points) against fast-tsp on the full matrix and against nearest neighbour;
- ``twotask-bruteforce``: on random two-task scenarios (the Fig. 3 rates), the
  makespan of ``lee2016`` (whose last two stops follow eq. 3–6) against a brute
  force over stop positions (a polar grid over each task's reach disc for both
  visiting orders and for a shared stop, refined by Nelder–Mead on the exact
  closed form), reported whatever it shows.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from benchmarks.common import replace_region, table
from dessim.kinematics import drive_times, turn_angles
from dessim.plan import Plan, Stop, flights_out_of_range
from dessim.plots import save_plan_figure
from dessim.scenario import CarrierSpec, Scenario, UAVSpec, load_scenario
from dessim.schedule import evaluate
from planners import make_plan, tour

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "paper.md"
FIGURES = ROOT / "docs" / "figures"
FIG7 = ROOT / "data" / "scenarios" / "paper_fig7.yaml"
RANGES = (7.0, 15.0, 25.0, 35.0)
PAPER_DISTANCE, PAPER_MAKESPAN = 201.24, 52.95
PAPER = {
    7.0: "6 clusters, 201.24 m, 52.95 s",
    15.0: "5 clusters (tasks of w3 and w4 merged); distance and makespan fall",
    25.0: "4 clusters (two more tasks merged); distance and makespan fall",
    35.0: "(plot only, no figures given)",
}
TOUR_SIZES = (1_001, 2_000, 5_000, 10_000)
TOUR_SEED = 7
FULL_COMPARISON_LIMIT = 2_000
TWO_TASK_CASES = 60
TWO_TASK_SEED = 2016


# --- Figure 7 ------------------------------------------------------------------------------


def fig7_scenario(
    range_: float, start: tuple[float, float] | None = None, heading: float | None = None
) -> Scenario:
    overrides = [f"uav.range={range_}"]
    if start is not None:
        overrides.append(f"carrier.start=[{start[0]}, {start[1]}]")
    if heading is not None:
        overrides.append(f"carrier.heading={heading}")
    return load_scenario(FIG7, overrides)


def describe_stops(plan: Plan) -> str:
    """Tasks per stop in visiting order, 1-based like the paper's w_α: ``w1{1} w2{3,5}``."""
    parts = []
    for number, stop in enumerate(plan.stops, start=1):
        tasks = ",".join(str(t + 1) for t in sorted(stop.tasks))
        parts.append(f"w{number}{{{tasks}}}")
    return " ".join(parts)


#: The lee2016 readings compared: the default open-path order and the closed-tour one.
ORDERS = ("tsp", "closed")


def fig7_section() -> str:
    rows = []
    lee_rows = []
    for order in ORDERS:
        previous: tuple[float, float] | None = None
        for range_ in RANGES:
            scenario = fig7_scenario(range_)
            result = make_plan(scenario, "lee2016", {"order": order})
            plan = result.plan
            distance = result.prediction.carrier_distance
            makespan = result.prediction.makespan
            falls = (
                ""
                if previous is None
                else (
                    "both fall"
                    if distance < previous[0] and makespan < previous[1]
                    else "distance falls"
                    if distance < previous[0]
                    else "makespan falls"
                    if makespan < previous[1]
                    else "neither falls"
                )
            )
            previous = (distance, makespan)
            lee_rows.append(
                [
                    order + (" (default)" if order == "tsp" else ""),
                    f"{range_:g}",
                    len(plan.stops),
                    f"{distance:.2f}",
                    f"{makespan:.2f}",
                    falls,
                    describe_stops(plan),
                    PAPER[range_],
                ]
            )
            if order == "tsp":
                FIGURES.mkdir(parents=True, exist_ok=True)
                save_plan_figure(scenario, plan, FIGURES / f"fig7_d{int(range_)}.png")
    for range_ in RANGES:
        scenario = fig7_scenario(range_)
        for planner in ("lee2016", "nearest", "tsp"):
            result = make_plan(scenario, planner)
            rows.append(
                [
                    f"{range_:g}",
                    planner,
                    len(result.plan.stops),
                    f"{result.prediction.carrier_distance:.2f}",
                    f"{result.prediction.makespan:.2f}",
                    f"{result.prediction.lower_bound:.2f}",
                ]
            )
    seven = fig7_scenario(7.0)
    lines = [
        f"Scenario `data/scenarios/paper_fig7.yaml` (start {list(seven.carrier.start)}, heading "
        f"{seven.carrier.heading:.4g} rad), `lee2016` with its default parameters and with "
        "`--param order=closed`. Tasks are numbered 1–6 in the paper's order; `w1{2,5}` means "
        "the first stop serves tasks 2 and 5.",
        "",
        table(
            [
                "lee2016 order",
                "d_max (m)",
                "clusters",
                "distance (m)",
                "makespan (s)",
                "vs previous d_max",
                "stops {tasks}",
                "paper",
            ],
            lee_rows,
        ),
        "",
    ]
    for order in ORDERS:
        figures = make_plan(seven, "lee2016", {"order": order}).prediction.to_dict()
        lines += [
            f"`order={order}` at d_max = 7 m: distance {figures['carrier_distance']:.2f} m vs "
            f"the paper's {PAPER_DISTANCE} m "
            f"({100 * (figures['carrier_distance'] / PAPER_DISTANCE - 1):+.1f} %), makespan "
            f"{figures['makespan']:.2f} s vs {PAPER_MAKESPAN} s "
            f"({100 * (figures['makespan'] / PAPER_MAKESPAN - 1):+.1f} %).",
            "",
        ]
    lines += [
        "All three planners with their defaults (lower bound from `planners.bounds`):",
        "",
        table(
            ["d_max (m)", "planner", "stops", "distance (m)", "makespan (s)", "lower bound (s)"],
            rows,
        ),
        "",
        "Plan plots (`lee2016`, default order; 3D view and top view, d_max sphere/circle per "
        "stop):",
        "",
    ]
    lines += [f"![lee2016, d_max = {r:g} m](figures/fig7_d{int(r)}.png)" for r in RANGES]
    return "\n".join(lines)


@dataclass(frozen=True)
class StartPose:
    label: str
    start: tuple[float, float]
    heading: float


#: Spacing (m) of the candidate start points along the field's edges.
EDGE_STEP = 10.0


def candidate_poses() -> list[StartPose]:
    """Points every :data:`EDGE_STEP` m along the edges of the 100 m × 100 m field (corners
    included) and its centre; four axis headings and the heading towards the centre."""
    steps = [EDGE_STEP * k for k in range(int(100.0 / EDGE_STEP) + 1)]
    points = {(x, y) for x in steps for y in (0.0, 100.0)}
    points |= {(x, y) for x in (0.0, 100.0) for y in steps}
    points.add((50.0, 50.0))
    poses = []
    for x, y in sorted(points):
        headings = {"0": 0.0, "π/2": math.pi / 2, "π": math.pi, "−π/2": -math.pi / 2}
        if (x, y) != (50.0, 50.0):
            headings["to centre"] = math.atan2(50.0 - y, 50.0 - x)
        for name, heading in headings.items():
            poses.append(StartPose(f"({x:g}, {y:g}), {name}", (x, y), heading))
    return poses


@dataclass(frozen=True)
class PoseScore:
    """How one reading (``order``) from one pose matches the paper."""

    pose: StartPose
    order: str
    error: float  # |Δdistance|/201.24 + |Δmakespan|/52.95 at d_max = 7
    distance: float
    makespan: float
    counts: tuple[int, ...]
    merged: bool  # the tasks of w3 and w4 at d_max = 7 share one stop at 15
    falls: bool  # distance and makespan both fall from 7 to 15 to 25

    @property
    def narrative(self) -> bool:
        return self.counts == (6, 5, 4) and self.merged and self.falls


def score_pose(pose: StartPose, order: str) -> PoseScore:
    figures = [
        make_plan(fig7_scenario(r, pose.start, pose.heading), "lee2016", {"order": order})
        for r in (7.0, 15.0, 25.0)
    ]
    seven = figures[0].prediction
    error = abs(seven.carrier_distance / PAPER_DISTANCE - 1) + abs(
        seven.makespan / PAPER_MAKESPAN - 1
    )
    w3w4 = {t for stop in figures[0].plan.stops[2:4] for t in stop.tasks}
    merged = any(set(stop.tasks) == w3w4 for stop in figures[1].plan.stops)
    falls = all(
        getattr(b.prediction, key) < getattr(a.prediction, key)
        for a, b in itertools.pairwise(figures)
        for key in ("carrier_distance", "makespan")
    )
    counts = tuple(len(p.plan.stops) for p in figures)
    return PoseScore(
        pose, order, error, seven.carrier_distance, seven.makespan, counts, merged, falls
    )


def chosen_pose(scores: list[PoseScore]) -> PoseScore:
    """The selection rule: of the poses from which ``order=closed`` tells the whole
    narrative, the one closest to the paper's two figures at d_max = 7."""
    full = [s for s in scores if s.order == "closed" and s.narrative]
    return min(full or scores, key=lambda s: s.error)


def start_pose_section() -> str:
    poses = candidate_poses()
    scores = [score_pose(pose, order) for order in ORDERS for pose in poses]
    best = chosen_pose(scores)
    shown: list[PoseScore] = []
    for order in ORDERS:
        of_order = sorted((s for s in scores if s.order == order), key=lambda s: s.error)
        telling = [s for s in of_order if s.narrative]
        shown += of_order[:5] + [s for s in telling[:5] if s not in of_order[:5]]
    rows = [
        [
            s.order,
            s.pose.label,
            f"{s.distance:.2f}",
            f"{s.makespan:.2f}",
            f"{100 * s.error:.2f}",
            "/".join(str(c) for c in s.counts),
            s.merged,
            s.falls,
            s.narrative,
        ]
        for s in shown
    ]
    counts = {order: sum(1 for s in scores if s.order == order and s.narrative) for order in ORDERS}
    fit_only = min((s for s in scores if not s.narrative), key=lambda s: s.error)
    return "\n".join(
        [
            f"{len(poses)} candidate start poses (points every {EDGE_STEP:g} m along the field's "
            "edges and its centre; four axis headings and the heading towards the centre), each "
            "planned by `lee2016` in both readings at d_max = 7, 15 and 25 m. Error: "
            "|Δdistance|/201.24 + |Δmakespan|/52.95 at d_max = 7. "
            '"clusters": at d_max = 7/15/25; "w3+w4 merged": the tasks of the third and fourth '
            'stops at d_max = 7 share one stop at 15; "falls": distance and makespan both fall '
            'from 7 to 15 to 25; "narrative": all three, as the paper tells it. Per reading, '
            "the five best by error and the five best that tell the narrative.",
            "",
            table(
                [
                    "order",
                    "start, heading",
                    "distance (m)",
                    "makespan (s)",
                    "error (%)",
                    "clusters",
                    "w3+w4 merged",
                    "falls",
                    "narrative",
                ],
                rows,
            ),
            "",
            "Poses that tell the whole narrative: "
            + ", ".join(f"{counts[o]} of {len(poses)} with `order={o}`" for o in ORDERS)
            + f". Chosen (the scenario's pose): {best.pose.label} with `order={best.order}`, "
            f"error {100 * best.error:.2f} %. The best fit of the two figures alone, "
            f"without the narrative: {fit_only.pose.label} with `order={fit_only.order}`, "
            f"error {100 * fit_only.error:.2f} %.",
        ]
    )


# --- The open-path solver's large-m fallback --------------------------------------------------


def tour_fallback_section() -> str:
    """Leaf decomposition against fast-tsp on the full matrix, and against nearest neighbour."""
    rows = []
    rng = np.random.default_rng(TOUR_SEED)
    for n in TOUR_SIZES:
        points = rng.uniform(0.0, 100.0 * math.sqrt(n / 1000.0), size=(n, 2))
        start = (0.0, 0.0)
        began = time.perf_counter()
        leaves = tour._path_by_leaves(points, start, tour.BUDGET_PER_POINT)
        leaf_seconds = time.perf_counter() - began
        leaf_length = tour.path_length(points, start, leaves)
        greedy = tour.path_length(points, start, tour.nearest_neighbour_path(points, start))
        full_length: float | None = None
        full_seconds: float | None = None
        if n <= FULL_COMPARISON_LIMIT:
            began = time.perf_counter()
            coords = np.vstack([np.asarray(start), points])
            full = np.asarray(tour._solve_matrix(coords, None, tour.BUDGET_PER_POINT)) - 1
            full_seconds = time.perf_counter() - began
            full_length = tour.path_length(points, start, full)
        rows.append(
            [
                n,
                f"{full_length:.1f}" if full_length is not None else "–",
                f"{full_seconds:.2f}" if full_seconds is not None else "–",
                f"{leaf_length:.1f}",
                f"{leaf_seconds:.2f}",
                f"{100 * (leaf_length / full_length - 1):+.1f} %" if full_length else "–",
                f"{100 * (leaf_length / greedy - 1):+.1f} %",
            ]
        )
    return "\n".join(
        [
            f"Uniform points at constant density (n points in a square of side 100·√(n/1000) m, "
            f"seed {TOUR_SEED}), open path from the corner; one core, wall-clock seconds of this "
            f"run. Above {tour.FULL_MATRIX_LIMIT} points `planners.tour.open_path` uses the k-d "
            f"leaves (≤ {tour.LEAF_SIZE} points each) — here both are run on every size where the "
            "full matrix fits.",
            "",
            table(
                [
                    "points",
                    "full matrix (m)",
                    "full (s)",
                    "k-d leaves (m)",
                    "leaves (s)",
                    "leaves vs full",
                    "leaves vs nearest neighbour",
                ],
                rows,
            ),
        ]
    )


# --- The two-task claim (Sec. 3.1 and 4.2) ----------------------------------------------------


def two_task_scenario(rng: np.random.Generator, index: int) -> Scenario:
    """Two tasks in the Fig. 3 space (50 × 50 × 30 m) with the Fig. 3 rates."""
    tasks = tuple(
        (float(rng.uniform(0, 50)), float(rng.uniform(0, 50)), float(rng.uniform(0, 30)))
        for _ in range(2)
    )
    top = max(t[2] for t in tasks)
    range_ = float(rng.uniform(top + 1.0, top + 25.0))
    carrier = CarrierSpec((0.0, 0.0), 0.0, 10.0, 5.0, 2.0, 1.0, "per_stop", 2)
    return Scenario(f"two-task-{index}", carrier, UAVSpec(2.0, range_, "distance"), tasks)


def _disc_grid(scenario: Scenario, task: int, rings: int = 14, spokes: int = 36) -> np.ndarray:
    x, y, z = scenario.tasks[task]
    radius = math.sqrt(max(scenario.uav.range**2 - z * z, 0.0))
    points = [(x, y)]
    for ring in range(1, rings + 1):
        r = radius * math.sqrt(ring / rings)
        for k in range(spokes):
            angle = math.tau * k / spokes
            points.append((x + r * math.cos(angle), y + r * math.sin(angle)))
    return np.array(points)


def _leg_times(
    scenario: Scenario, start: np.ndarray, heading: np.ndarray, end: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised turn + drive time of legs start→end and the heading on arrival."""
    carrier = scenario.carrier
    delta = end - start
    length = np.hypot(delta[..., 0], delta[..., 1])
    bearing = np.arctan2(delta[..., 1], delta[..., 0])
    turn = np.abs(turn_angles(heading, bearing)) / carrier.turn_rate
    drive = drive_times(length, carrier.max_speed, carrier.acceleration)
    moving = length > 0.0
    return np.where(moving, turn + drive, 0.0), np.where(moving, bearing, heading)


def _flight(scenario: Scenario, stops: np.ndarray, task: int) -> np.ndarray:
    x, y, z = scenario.tasks[task]
    return np.sqrt((stops[..., 0] - x) ** 2 + (stops[..., 1] - y) ** 2 + z * z)


def _plan(scenario: Scenario, stops: list[tuple[tuple[float, float], tuple[int, ...]]]) -> Plan:
    return Plan(scenario.name, "brute-force", tuple(Stop(p, t) for p, t in stops))


def brute_force(scenario: Scenario) -> tuple[float, str]:
    """Best makespan found over stop positions (grids, then Nelder–Mead on the closed form)
    and the structure that achieved it: "1 stop" or "2 stops"."""
    carrier, uav = scenario.carrier, scenario.uav
    tau, speed = carrier.unload_time, uav.speed
    start = np.asarray(carrier.start, dtype=float)
    heading0 = np.asarray(carrier.heading, dtype=float)
    candidates: list[Plan] = []
    for first, second in ((0, 1), (1, 0)):
        grid1, grid2 = _disc_grid(scenario, first), _disc_grid(scenario, second)
        t1, h1 = _leg_times(scenario, start[None, :], np.full(len(grid1), heading0), grid1)
        arrive1 = t1 + tau + _flight(scenario, grid1, first) / speed
        t2, _ = _leg_times(scenario, grid1[:, None, :], h1[:, None], grid2[None, :, :])
        arrive2 = (t1 + tau)[:, None] + t2 + tau + _flight(scenario, grid2, second)[None, :] / speed
        makespan = np.maximum(arrive1[:, None], arrive2)
        for flat in np.argsort(makespan, axis=None)[:3]:
            i, j = np.unravel_index(flat, makespan.shape)
            candidates.append(
                _plan(scenario, [(tuple(grid1[i]), (first,)), (tuple(grid2[j]), (second,))])
            )
    shared = np.vstack([_disc_grid(scenario, 0), _disc_grid(scenario, 1)])
    reach = np.maximum(_flight(scenario, shared, 0), _flight(scenario, shared, 1))
    shared = shared[reach <= uav.range]
    if len(shared):
        t, _ = _leg_times(scenario, start[None, :], np.full(len(shared), heading0), shared)
        one = (
            t + tau + np.maximum(_flight(scenario, shared, 0), _flight(scenario, shared, 1)) / speed
        )
        best = shared[int(np.argmin(one))]
        candidates.append(_plan(scenario, [((float(best[0]), float(best[1])), (0, 1))]))
    return min(
        (refine(scenario, plan), f"{len(plan.stops)} stop" + "s" * (len(plan.stops) > 1))
        for plan in candidates
    )


def refine(scenario: Scenario, plan: Plan) -> float:
    """Nelder–Mead over the stop coordinates; an out-of-range plan counts as infinitely slow."""
    x0 = np.array([c for stop in plan.stops for c in stop.position])

    def cost(x: np.ndarray) -> float:
        stops = tuple(
            Stop((float(x[2 * k]), float(x[2 * k + 1])), s.tasks) for k, s in enumerate(plan.stops)
        )
        candidate = Plan(plan.scenario, plan.planner, stops)
        if flights_out_of_range(candidate, scenario):
            return math.inf
        return evaluate(scenario, candidate).makespan

    result = minimize(
        cost, x0, method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-9, "maxiter": 4000}
    )
    return float(min(cost(x0), result.fun))


def two_task_section() -> str:
    rng = np.random.default_rng(TWO_TASK_SEED)
    rows = []
    gaps = []
    for index in range(TWO_TASK_CASES):
        scenario = two_task_scenario(rng, index)
        result = make_plan(scenario, "lee2016")
        plan = result.plan
        ours = result.prediction.makespan
        best, structure = brute_force(scenario)
        gap = ours / best - 1.0
        gaps.append(gap)
        arrivals = [u.arrival or 0.0 for u in evaluate(scenario, plan).uavs]
        together = len(plan.stops) == 2 and abs(arrivals[0] - arrivals[1]) < 1e-6
        rows.append((gap, index, len(plan.stops), together, ours, best, structure))
    gaps_array = np.array(gaps)
    worst = sorted(rows, reverse=True)[:8]
    two_stop = [r for r in rows if r[2] == 2]
    equal = [r for r in rows if r[3]]
    equal_gaps = np.array([r[0] for r in equal]) if equal else np.array([math.nan])
    best_two = sum(1 for r in rows if r[6] == "2 stops")
    summary = table(
        [
            "cases",
            "lee2016 within 0.1 %",
            "within 1 %",
            "median gap",
            "worst gap",
            "brute force worse (grid too coarse)",
        ],
        [
            [
                len(rows),
                int((gaps_array <= 1e-3).sum()),
                int((gaps_array <= 1e-2).sum()),
                f"{100 * float(np.median(gaps_array)):.2f} %",
                f"{100 * float(gaps_array.max()):.2f} %",
                int((gaps_array < -1e-6).sum()),
            ]
        ],
    )
    detail = table(
        [
            "case",
            "lee2016 stops",
            "equal arrival",
            "lee2016 (s)",
            "brute force (s)",
            "brute-force structure",
            "gap",
        ],
        [
            [i, stops, together, f"{ours:.3f}", f"{best:.3f}", structure, f"{100 * g:.2f} %"]
            for g, i, stops, together, ours, best, structure in worst
        ],
    )
    return "\n".join(
        [
            f"{len(rows)} random two-task scenarios (seed {TWO_TASK_SEED}): tasks uniform in the "
            "Fig. 3 space 50 × 50 × 30 m, d_max uniform in [z_max + 1, z_max + 25] m, the Fig. 3 "
            "rates (v_C^max 10 m/s, a_C 5 m/s², ω_C 2 rad/s, τ 1 s, v_R 2 m/s), start (0, 0) "
            "heading 0, per_stop unloading. "
            "Gap = lee2016 makespan / best brute-force makespan − 1.",
            "",
            summary,
            "",
            f"lee2016 used two stops in {len(two_stop)} cases and reached equal arrival (a root of "
            f"eq. 6 inside the bracket) in {len(equal)}; in those the median gap is "
            f"{100 * float(np.nanmedian(equal_gaps)):.2f} % and the worst "
            f"{100 * float(np.nanmax(equal_gaps)):.2f} %. The best plan found had two stops in "
            f"{best_two} cases. The eight largest gaps:",
            "",
            detail,
        ]
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-two-task", action="store_true", help="only the Figure 7 parts")
    args = parser.parse_args(argv)
    text = DOC.read_text(encoding="utf-8")
    text = replace_region(text, "fig7", fig7_section(), str(DOC))
    text = replace_region(text, "fig7-start", start_pose_section(), str(DOC))
    text = replace_region(text, "tour-fallback", tour_fallback_section(), str(DOC))
    if not args.skip_two_task:
        text = replace_region(text, "twotask-bruteforce", two_task_section(), str(DOC))
    DOC.write_text(text, encoding="utf-8")
    print(f"rewrote {DOC.relative_to(ROOT)} and docs/figures/fig7_d*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
