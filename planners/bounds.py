"""Lower bounds on the noiseless makespan: figures no plan can beat (seconds).

Two families of bounds, each proven below; :func:`lower_bound` is their maximum.

**Per task.** The UAV of task q launches from some ground point p after the
carrier has (i) turned, (ii) driven there and (iii) unloaded at least once (τ).
Write S for the start, h₀ the start heading, G = |S − q'| the ground distance to
the task's projection q', θ_q = |wrap(bearing(S→q') − h₀)|, z its height and
g = |p − q'| ≤ ρ = sqrt(d_max² − z²).

- Drive: the carrier's legs from S to p are straight, rest to rest; the drive
  time is concave in the length with value 0 at 0, hence subadditive, so the legs
  together take at least ``drive_time(|p − S|) ≥ drive_time(G − g)``.
- Turn: if p ≠ S, the headings the carrier drives on sweep a connected arc A that
  contains h₀; the total turning is at least the length of A. If that length is
  under π, the leg directions lie in a cone narrower than π, so the displacement
  p − S (a positive combination of them) has its bearing inside A, and the turning
  is at least |wrap(bearing(S→p) − h₀)|; if it is π or more it is at least that
  anyway. Every p within g < G of q' is seen from S within asin(g/G) of
  bearing(S→q'), so the turning takes at least max(0, θ_q − asin(g/G))/ω_C; for
  g ≥ G (p may be S itself) no turn is needed.
- Flight: at least sqrt(g² + z²)/v_R.

The three terms are monotone in g in opposite senses, so on each cell
[g_lo, g_hi] of a grid over [0, min(G, ρ)] the sum is bounded below by taking
the drive and turn at g_hi and the flight at g_lo; the minimum over the cells
bounds the arrival of q for every plan (points with g > G are covered by the
last cell, whose flight term is then the smaller one). The makespan is at
least the largest of these task bounds.

**Separated tasks.** Take a set I of k tasks whose reach discs (radius ρ_i around
q_i') are pairwise at least δ > 0 apart. No ground point reaches two of them, so
they are served from k distinct stops, and between two of those stops the
carrier drives at least δ; before the first, at least d₀ = min_i max(0, G_i − ρ_i).
By subadditivity again the driving takes at least drive_time(d₀) + (k−1)·drive_time(δ),
whatever happens in between. Unloading happens while the carrier stands still,
after its arrival and before it leaves:

- per_stop: each of the k stops costs τ, so the UAV launched at the last of them
  leaves at ≥ kτ + drive_time(d₀) + (k−1)·drive_time(δ) and flies at least
  min_{i∈I} z_i / v_R (its task is in I);
- per_uav: all m unloads precede the last launch, so the last UAV leaves at
  ≥ mτ + drive_time(d₀) + (k−1)·drive_time(δ) and flies at least min_q z_q / v_R.

I is chosen greedily for a few separations δ (multiples of d_max), and the best
of these bounds is kept; any choice of I gives a valid bound.

Every "within range" above uses d_max·(1 + RANGE_TOLERANCE), the range the plan
checker accepts, so the bounds hold for every plan it lets through.

**Collect missions** (:func:`collect_lower_bound`). A collect plan's carrier still
drives, turns and unloads before each launch exactly as above (a stop that launches
unloads; stops that only recover add driving and waiting, never less), so each
deployment bound still bounds the moment a UAV reaches its task. After that it
serves σ_q, flies back to a ground point (at least z_q / v_R) and lands (ρ), and the
makespan is at least the end of that landing:

- per task: task bound + σ_q + z_q/v_R + ρ;
- separated tasks: the UAV launched at the last of the k stops is one of I, so add
  min_{i∈I} (σ_i + z_i/v_R) + ρ (per_uav: min over every task);
- the landing pad: all m landings take turns on one pad, none starts before the
  earliest return min_q (task bound + σ_q + z_q/v_R), so the last ends m·ρ later.

The carrier's return to its start (``return_to_start``) only makes a makespan
longer, so every bound holds with it too.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dessim.kinematics import RANGE_TOLERANCE, drive_time, drive_times, reach_radii, turn_angles
from dessim.scenario import Scenario

FloatArray = npt.NDArray[np.float64]

GRID_CELLS = 256
#: Tasks per block in the vectorised per-task bound (caps memory at ~ 2 MB per array).
BLOCK = 1024
#: Separations δ tried by the separated-tasks bound, as multiples of d_max.
SEPARATIONS = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


def _checked_range(scenario: Scenario) -> float:
    """The longest flight the plan checker accepts."""
    return scenario.uav.range * (1.0 + RANGE_TOLERANCE)


def task_lower_bounds(scenario: Scenario) -> FloatArray:
    """Earliest possible arrival of every task's UAV, over every plan (an (m,) array)."""
    carrier, uav = scenario.carrier, scenario.uav
    tasks = np.asarray(scenario.task_array, dtype=float)
    checked = _checked_range(scenario)
    result = np.empty(len(tasks))
    fractions = np.linspace(0.0, 1.0, GRID_CELLS + 1)
    for begin in range(0, len(tasks), BLOCK):
        block = tasks[begin : begin + BLOCK]
        dx = block[:, 0] - carrier.start[0]
        dy = block[:, 1] - carrier.start[1]
        gap = np.hypot(dx, dy)
        z = block[:, 2]
        radius = reach_radii(z, checked, squared_range=checked**2)
        reach = np.minimum(gap, radius)
        bearing = np.arctan2(dy, dx)
        theta = np.abs(turn_angles(np.asarray(carrier.heading), bearing))
        theta = np.where(gap > 0.0, theta, 0.0)
        edges = reach[:, None] * fractions[None, :]
        low, high = edges[:, :-1], edges[:, 1:]
        drive = drive_times(gap[:, None] - high, carrier.max_speed, carrier.acceleration)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(gap[:, None] > 0.0, high / gap[:, None], 1.0)
        slack = np.where(ratio < 1.0, np.arcsin(np.clip(ratio, 0.0, 1.0)), math.pi)
        turn = np.maximum(theta[:, None] - slack, 0.0) / carrier.turn_rate
        flight = np.hypot(low, z[:, None]) / uav.speed
        result[begin : begin + BLOCK] = (drive + turn + flight).min(axis=1) + carrier.unload_time
    return result


def task_lower_bound(scenario: Scenario, task: int) -> float:
    """Earliest possible arrival of the UAV of ``task``, over every plan."""
    return float(task_lower_bounds(scenario)[task])


def separated_tasks(scenario: Scenario, separation: float) -> npt.NDArray[np.intp]:
    """A greedy set of tasks whose reach discs are pairwise more than ``separation`` apart.

    Tasks are taken highest first (a higher minimum height helps the bound), ties
    by index; a task is kept when no kept task's disc comes within ``separation``.
    """
    tasks = np.asarray(scenario.task_array, dtype=float)
    ground = tasks[:, :2]
    checked = _checked_range(scenario)
    radius = reach_radii(tasks[:, 2], checked, squared_range=checked**2)
    tree = cKDTree(ground)
    widest = float(radius.max())
    blocked = np.zeros(len(tasks), dtype=bool)
    chosen: list[int] = []
    for task in np.lexsort((np.arange(len(tasks)), -tasks[:, 2])):
        if blocked[task]:
            continue
        chosen.append(int(task))
        near = np.asarray(
            tree.query_ball_point(ground[task], radius[task] + widest + separation), dtype=np.intp
        )
        gaps = np.hypot(*(ground[near] - ground[task]).T) - radius[near] - radius[task]
        blocked[near[gaps <= separation]] = True
    return np.asarray(chosen, dtype=np.intp)


def separated_tasks_bound(scenario: Scenario, after: FloatArray | None = None) -> float:
    """The best separated-tasks bound over :data:`SEPARATIONS` (see the module docstring);
    ``after`` (collect missions): each task's least time from reaching it to being back
    on the ground, added for the last-launched UAV (its least over the tasks it may be)."""
    carrier, uav = scenario.carrier, scenario.uav
    tasks = np.asarray(scenario.task_array, dtype=float)
    checked = _checked_range(scenario)
    radius = reach_radii(tasks[:, 2], checked, squared_range=checked**2)
    gap = np.hypot(tasks[:, 0] - carrier.start[0], tasks[:, 1] - carrier.start[1])
    best = 0.0
    for factor in SEPARATIONS:
        separation = factor * uav.range
        chosen = separated_tasks(scenario, separation)
        k = len(chosen)
        first = float(np.maximum(gap[chosen] - radius[chosen], 0.0).min())
        driving = drive_time(first, carrier.max_speed, carrier.acceleration) + (k - 1) * drive_time(
            separation, carrier.max_speed, carrier.acceleration
        )
        if carrier.unload == "per_stop":
            bound = k * carrier.unload_time + driving + float(tasks[chosen, 2].min()) / uav.speed
            if after is not None:
                bound += float(after[chosen].min())
        else:
            unloads = scenario.task_count * carrier.unload_time
            bound = unloads + driving + float(tasks[:, 2].min()) / uav.speed
            if after is not None:
                bound += float(after.min())
        best = max(best, bound)
    return best


def lower_bound(scenario: Scenario) -> float:
    """A makespan no plan of this scenario can beat (noiseless), in seconds."""
    if scenario.mission == "collect":
        return collect_lower_bound(scenario)
    return max(float(task_lower_bounds(scenario).max()), separated_tasks_bound(scenario))


def collect_lower_bound(scenario: Scenario) -> float:
    """The collect mission's bound (module docstring): a UAV's earliest arrival at its
    task, then service, the way down and the landing; and the landing pad's m turns."""
    tasks = np.asarray(scenario.task_array, dtype=float)
    service = np.asarray(scenario.service_times, dtype=float).reshape(len(tasks))
    rho = scenario.carrier.recover_time
    after = service + tasks[:, 2] / scenario.uav.speed  # serve, then at least straight down
    returns = task_lower_bounds(scenario) + after
    per_task = float(returns.max()) + rho
    pad = float(returns.min()) + len(tasks) * rho
    separated = separated_tasks_bound(scenario, after) + rho
    return max(per_task, pad, separated)
