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

**Stop structures** (:class:`StructureBounds`, missions of at most
:data:`STRUCTURE_MAX_TASKS` tasks). Every plan has a structure: the ordered groups
G_1 … G_k of the tasks its stops serve. For one structure and a time T, suppose a
plan of it finished before T; that is refuted from lower bounds alone:

- the carrier reaches stop i (at p_i) no earlier than a_i, the previous departure
  bound plus drive_time of the least distance between the regions that can hold
  p_{i−1} and p_i (each leg is driven rest to rest, eq. 3), plus the least turn
  between the two legs' possible directions (each region lies in a circle; a leg
  between circles of radii r, r' whose centres are D > r + r' apart points within
  asin((r + r')/D) of the centres' bearing; a stop's heading is its arrival leg's);
  a_i is also at least the stop's unloads so far plus drive_time of the straight
  distance from the start (subadditivity, as above);
- task q of G_i launches no earlier than a_i + τ and must arrive before T, so p_i
  lies within sqrt((v_R·(T − a_i − τ))² − z_q²) of q′ on the ground (and within its
  reach ρ_q): eq. (1)–(2) read backwards. The region of p_i is the intersection of
  these shrunk discs; it is empty when two of them are apart or v_R·(T − a_i − τ) ≤
  z_q. Shrinking the discs lengthens the gaps and turns, which raises a_i; the two
  are alternated :data:`SHRINK_ROUNDS` times, every figure valid at each step;
- per_uav: the stop's last UAV launches no earlier than a_i + |G_i|·τ;
- every task r not yet placed is reached no earlier than the last departure bound
  plus the drive to its (shrunk) disc, and no earlier than the unloads so far plus
  its per-task bound.

If any of these fails, no plan of that structure (or of any structure with that
prefix) finishes before T. The structure's bound is the largest T refuted (found by
bisection to :data:`BISECTION_TOLERANCE`); the mission's bound is the least
structure bound over every ordered partition into groups whose reach discs pairwise
meet, found by depth-first search that skips every prefix refuted at the best value
so far (:func:`structure_lower_bound`). Merely refuting T at a prefix is also what
``exact`` prunes with.

The carrier's return to its start (``return_to_start``) only makes a makespan
longer, so every bound holds with it too.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from dessim.kinematics import RANGE_TOLERANCE, drive_time, drive_times, reach_radii, turn_angles
from dessim.scenario import Scenario
from planners.linalg import arcsin, arctan2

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
        bearing = arctan2(dy, dx)
        theta = np.abs(turn_angles(np.asarray(carrier.heading), bearing))
        theta = np.where(gap > 0.0, theta, 0.0)
        edges = reach[:, None] * fractions[None, :]
        low, high = edges[:, :-1], edges[:, 1:]
        drive = drive_times(gap[:, None] - high, carrier.max_speed, carrier.acceleration)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(gap[:, None] > 0.0, high / gap[:, None], 1.0)
        slack = np.where(ratio < 1.0, arcsin(np.clip(ratio, 0.0, 1.0)), math.pi)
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
    bound = max(float(task_lower_bounds(scenario).max()), separated_tasks_bound(scenario))
    if scenario.task_count <= STRUCTURE_MAX_TASKS:
        bound = structure_lower_bound(scenario, bound)
    return bound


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


#: Missions of at most this many tasks get the stop-structure bound in :func:`lower_bound`.
STRUCTURE_MAX_TASKS = 7
#: Prefixes :meth:`StructureBounds.mission_bound` tests on cells before it gives up
#: (a pathological mission — many tasks sharing stops at no unloading cost — would
#: otherwise take minutes; the benchmark missions of m = 7 test at most about 6,000).
STRUCTURE_NODE_LIMIT = 40_000
#: Rounds of shrinking a stop's discs and raising its arrival bound (module docstring).
SHRINK_ROUNDS = 3
#: Width (s) of the bracket at which a structure bound's bisection stops; the lower end
#: (a refuted time) is the bound.
BISECTION_TOLERANCE = 1e-3
#: Cells per side of a stop's square in :meth:`StructureBounds.cells_refuted`.
CELLS = 10
#: How many times :meth:`StructureBounds.refined_refuted` halves the surviving cells.
REFINE_LEVELS = 3
#: Cells per side the refined test starts from.
REFINE_START = 4
#: The time a bisection starts from above the per-task bound when no better is known.
BISECTION_START = 2.0


def _wrap(angle: float) -> float:
    """|angle| reduced to [0, π]."""
    return abs(math.remainder(angle, math.tau))


def _bearing_cone(
    x0: float, y0: float, r0: float, x1: float, y1: float, r1: float
) -> tuple[float, float] | None:
    """The bearing of every segment from the circle (x0, y0, r0) to the circle (x1, y1, r1),
    as (centre bearing, half width), or None when the circles meet (any bearing)."""
    distance = math.hypot(x1 - x0, y1 - y0)
    if distance <= r0 + r1:
        return None
    return math.atan2(y1 - y0, x1 - x0), math.asin((r0 + r1) / distance)


Disc = tuple[float, float, float]


class Prefix(tuple[float, float, float, tuple[Disc, ...], tuple[float, float] | None]):
    """What the bounds know after a prefix of stops: (arrival bound at the last stop,
    its departure bound, the unloads so far, the shrunk discs of the last stop's tasks,
    the bearing cone of the leg into it or None)."""

    __slots__ = ()


class Cells(tuple[FloatArray, FloatArray, float, FloatArray]):
    """A stop's surviving cells: (centres x, centres y, half side, departure bounds)."""

    __slots__ = ()


class StructureBounds:
    """Refutes "a plan with these stops in this order finishes before T" (module docstring).

    Groups are bit masks of task indices. :meth:`root` is the state before the first
    stop, :meth:`child` adds one stop (None: refuted), :meth:`rest_refuted` checks the
    tasks not yet placed. Seconds and metres.
    """

    def __init__(self, scenario: Scenario) -> None:
        carrier, uav = scenario.carrier, scenario.uav
        tasks = np.asarray(scenario.task_array, dtype=float)
        checked = _checked_range(scenario)
        self.m = len(tasks)
        self.x = [float(v) for v in tasks[:, 0]]
        self.y = [float(v) for v in tasks[:, 1]]
        self.z = [float(v) for v in tasks[:, 2]]
        self.reach = [float(v) for v in reach_radii(tasks[:, 2], checked, squared_range=checked**2)]
        self.start = (float(carrier.start[0]), float(carrier.start[1]))
        self.heading = float(carrier.heading)
        self.max_speed, self.acceleration = carrier.max_speed, carrier.acceleration
        self.turn_rate = carrier.turn_rate
        self.tau = carrier.unload_time
        self.per_uav = carrier.unload == "per_uav"
        self.speed = uav.speed
        self.task_bound = [float(v) for v in task_lower_bounds(scenario)]
        self.members = {mask: _members(mask) for mask in range(1 << self.m)} if self.m <= 16 else {}

    def groups(self) -> list[int]:
        """Every group whose reach discs pairwise meet (a superset of the groups one ground
        point reaches), largest first."""
        found: list[int] = []
        ok = set()
        for mask in sorted(range(1, 1 << self.m), key=lambda s: (s.bit_count(), s)):
            group = self.members[mask]
            if len(group) > 1:
                if any((mask & ~(1 << q)) not in ok for q in group):
                    continue
                last = group[-1]
                if any(
                    math.hypot(self.x[q] - self.x[last], self.y[q] - self.y[last])
                    > self.reach[q] + self.reach[last]
                    for q in group[:-1]
                ):
                    continue
            ok.add(mask)
            found.append(mask)
        return sorted(found, key=lambda s: (-s.bit_count(), s))

    def root(self) -> Prefix:
        sx, sy = self.start
        return Prefix((0.0, 0.0, 0.0, ((sx, sy, 0.0),), (self.heading, 0.0)))

    def drive(self, distance: float) -> float:
        return drive_time(distance, self.max_speed, self.acceleration)

    def child(self, state: Prefix, mask: int, limit: float) -> Prefix | None:
        """The state after a next stop serving ``mask``, or None if no plan with this prefix
        finishes before ``limit``."""
        _, depart, unloaded, previous, cone = state
        group = self.members[mask]
        x, y, z, speed, tau = self.x, self.y, self.z, self.speed, self.tau
        radius = [self.reach[q] for q in group]
        stay = tau * len(group) if self.per_uav else tau
        if any(unloaded + self.task_bound[q] >= limit for q in group):
            return None
        sx, sy = self.start
        arrive = 0.0
        for _ in range(SHRINK_ROUNDS):
            gap = 0.0
            from_start = 0.0
            for q, r in zip(group, radius, strict=True):
                for px, py, pr in previous:
                    gap = max(gap, math.hypot(x[q] - px, y[q] - py) - pr - r)
                from_start = max(from_start, math.hypot(x[q] - sx, y[q] - sy) - r)
            turn = 0.0
            smallest = min(range(len(group)), key=radius.__getitem__)
            cx, cy, cr = x[group[smallest]], y[group[smallest]], radius[smallest]
            bx, by, br = min(previous, key=lambda disc: disc[2])
            into = _bearing_cone(bx, by, br, cx, cy, cr)
            if into is not None and cone is not None:
                turn = max(0.0, _wrap(into[0] - cone[0]) - into[1] - cone[1]) / self.turn_rate
            arrive = max(
                arrive,
                depart + self.drive(max(gap, 0.0)) + turn,
                unloaded + self.drive(max(from_start, 0.0)),
            )
            flight = speed * (limit - arrive - tau)
            for k, q in enumerate(group):
                if flight <= z[q]:
                    return None
                radius[k] = min(radius[k], math.sqrt(flight * flight - z[q] * z[q]))
            for k in range(1, len(group)):
                for j in range(k):
                    qk, qj = group[k], group[j]
                    if math.hypot(x[qk] - x[qj], y[qk] - y[qj]) > radius[k] + radius[j]:
                        return None
        if self.per_uav and speed * (limit - arrive - stay) <= min(z[q] for q in group):
            return None
        discs = tuple((x[q], y[q], r) for q, r in zip(group, radius, strict=True))
        smallest = min(range(len(group)), key=radius.__getitem__)
        bx, by, br = min(previous, key=lambda disc: disc[2])
        into = _bearing_cone(bx, by, br, x[group[smallest]], y[group[smallest]], radius[smallest])
        return Prefix((arrive, arrive + stay, unloaded + stay, discs, into))

    def rest_refuted(self, state: Prefix, remaining: int, limit: float) -> bool:
        """True if some task of ``remaining`` cannot arrive before ``limit`` after the prefix."""
        _, depart, unloaded, previous, _ = state
        x, y, z, speed, tau = self.x, self.y, self.z, self.speed, self.tau
        for r in self.members[remaining]:
            if unloaded + self.task_bound[r] >= limit:
                return True
            radius = self.reach[r]
            arrive = depart
            for _ in range(2):
                gap = max(math.hypot(x[r] - px, y[r] - py) - pr - radius for px, py, pr in previous)
                arrive = max(arrive, depart + self.drive(max(gap, 0.0)))
                flight = speed * (limit - arrive - tau)
                if flight <= z[r]:
                    return True
                radius = min(radius, math.sqrt(flight * flight - z[r] * z[r]))
        return False

    def structure_refuted(self, structure: list[int], limit: float, refined: bool = False) -> bool:
        """True if no plan with exactly these stops (in this order) finishes before ``limit``:
        refuted stop by stop (:meth:`child`), else on the cell grids (:meth:`cells_refuted`;
        ``refined``: then also :meth:`refined_refuted`, slower and tighter)."""
        state: Prefix | None = self.root()
        states = []
        for mask in structure:
            assert state is not None
            state = self.child(state, mask, limit)
            if state is None:
                return True
            states.append(state)
        if self.cells_refuted(structure, states, limit):
            return True
        return refined and self.refined_refuted(structure, states, limit)

    def cells_refuted(self, structure: list[int], states: list[Prefix], limit: float) -> bool:
        """True if :meth:`cells_child` refutes some prefix of ``structure`` (its ``states``
        from :meth:`child`)."""
        cells: Cells | None = None
        for mask, state in zip(structure, states, strict=True):
            cells = self.cells_child(cells, mask, state, limit)
            if cells is None:
                return True
        return False

    def cells_child(
        self, previous: Cells | None, mask: int, state: Prefix, limit: float
    ) -> Cells | None:
        """The next stop serving ``mask`` on a cell grid, or None if no plan of the prefix
        finishes before ``limit``. ``previous``: the last stop's cells (None: the start);
        ``state``: the next stop's state from :meth:`child`.

        The stop's square covers the smallest of its shrunk discs, cut into :data:`CELLS`²
        cells; a cell is dropped when it misses a shrunk disc. The carrier reaches a cell
        no earlier than E(cell): the least over the previous stop's cells of their
        departure bound + drive_time of the least distance between the two cells, and no
        earlier than the unloads so far plus drive_time from the start plus the least turn
        from the start heading (as for the per-task bound). A cell is dropped when a UAV
        launched there (after τ; per_uav the last after |G|·τ) cannot reach its task before
        ``limit`` even from the cell's nearest point. If every cell is dropped, no plan of
        the prefix finishes before ``limit``: the cells cover every point the stop can
        have, and every figure is a lower bound on it.
        """
        px, py, half = self._grid(state)
        terms = self._cell_terms(px, py, half, mask, state)
        if terms is None:
            return None
        px, py, arrive, deadline, stay = terms
        if previous is not None:
            arrive = np.maximum(arrive, self._reach_cells(previous, px, py, half))
        keep = arrive < deadline + limit
        if not keep.any():
            return None
        return Cells((px[keep], py[keep], half, arrive[keep] + stay))

    def _grid(self, state: Prefix, cells: int = 0) -> tuple[FloatArray, FloatArray, float]:
        """Cell centres covering the smallest shrunk disc of a stop (``cells`` per side,
        :data:`CELLS` by default), and their half side."""
        cells = cells or CELLS
        cx, cy, cr = min(state[3], key=lambda disc: disc[2])
        half = cr / cells
        offsets = (np.arange(cells) * 2.0 + 1.0 - cells) * half
        gx, gy = np.meshgrid(cx + offsets, cy + offsets)
        return gx.ravel(), gy.ravel(), half

    def _cell_terms(
        self, px: FloatArray, py: FloatArray, half: float, mask: int, state: Prefix
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, float] | None:
        """The cells of a stop that meet all its shrunk discs: (x, y, arrival bound from the
        start, latest arrival that lets every UAV of the stop arrive before the state's
        limit — given as the ``limit`` minus launch offsets and least flights — , stay).
        None when no cell is left. ``state``: the stop's state from :meth:`child`."""
        x, y, z = self.x, self.y, self.z
        sx, sy = self.start
        tau, speed = self.tau, self.speed
        group = self.members[mask]
        discs = state[3]
        stay = tau * len(group) if self.per_uav else tau
        unloaded = state[2] - stay
        flight_low = np.zeros(len(px))
        flight_least = np.full(len(px), math.inf)
        keep = np.ones(len(px), dtype=bool)
        for q, (_, _, r) in zip(group, discs, strict=True):
            ground = _square_gap(px, py, half, x[q], y[q], 0.0)
            keep &= ground <= r
            reach = np.hypot(ground, z[q]) / speed
            flight_low = np.maximum(flight_low, reach)
            flight_least = np.minimum(flight_least, reach)
        if not keep.any():
            return None
        px, py, flight_low, flight_least = px[keep], py[keep], flight_low[keep], flight_least[keep]
        centre = np.hypot(px - sx, py - sy)
        corner = half * math.sqrt(2.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            slack = np.where(centre > corner, arcsin(np.clip(corner / centre, 0.0, 1.0)), math.pi)
        theta = np.abs(turn_angles(np.asarray(self.heading), arctan2(py - sy, px - sx)))
        turn = np.maximum(theta - slack, 0.0) / self.turn_rate
        from_start = _square_gap(px, py, half, sx, sy, 0.0)
        arrive = unloaded + drive_times(from_start, self.max_speed, self.acceleration) + turn
        deadline = -(tau + flight_low)
        if self.per_uav:
            deadline = np.minimum(deadline, -(stay + flight_least))
        return px, py, arrive, deadline, stay

    def _leg_times(
        self,
        fx: FloatArray,
        fy: FloatArray,
        fhalf: float,
        tx: FloatArray,
        ty: FloatArray,
        thalf: float,
    ) -> FloatArray:
        """drive_time of the least distance between every cell (fx, fy) and every (tx, ty)."""
        legs = np.hypot(
            np.maximum(np.abs(tx[None, :] - fx[:, None]) - thalf - fhalf, 0.0),
            np.maximum(np.abs(ty[None, :] - fy[:, None]) - thalf - fhalf, 0.0),
        )
        return drive_times(legs, self.max_speed, self.acceleration)

    def _reach_cells(
        self, previous: Cells, px: FloatArray, py: FloatArray, half: float
    ) -> FloatArray:
        """The earliest arrival at each cell (px, py) from the previous stop's cells."""
        qx, qy, qhalf, depart = previous
        return np.asarray(
            (depart[:, None] + self._leg_times(qx, qy, qhalf, px, py, half)).min(axis=0)
        )

    def refined_refuted(self, structure: list[int], states: list[Prefix], limit: float) -> bool:
        """The cell test of the whole structure with a backward pass and finer cells.

        Forward, each surviving cell gets its earliest arrival E (as in :meth:`cells_child`);
        backward, its latest arrival L: the least of its own UAVs' deadline and, for all
        but the last stop, the latest over the next stop's cells of their L less the stay
        and the drive between the cells (a plan that ends before ``limit`` arrives at its
        next stop before that stop's L). A cell is kept while E < L. The survivors of every
        stop are then halved :data:`REFINE_LEVELS` times and tested again; a stop with no
        cell left refutes the structure.
        """
        grids = [self._grid(state, REFINE_START) for state in states]
        for level in range(REFINE_LEVELS + 1):
            cells: list[tuple[FloatArray, FloatArray, float, FloatArray, FloatArray, float]] = []
            previous: Cells | None = None
            for mask, state, (px, py, half) in zip(structure, states, grids, strict=True):
                terms = self._cell_terms(px, py, half, mask, state)
                if terms is None:
                    return True
                px, py, arrive, deadline, stay = terms
                deadline = deadline + limit
                if previous is not None:
                    arrive = np.maximum(arrive, self._reach_cells(previous, px, py, half))
                keep = arrive < deadline
                if not keep.any():
                    return True
                px, py, arrive, deadline = px[keep], py[keep], arrive[keep], deadline[keep]
                cells.append((px, py, half, arrive, deadline, stay))
                previous = Cells((px, py, half, arrive + stay))
            latest: FloatArray | None = None
            for k in range(len(cells) - 1, -1, -1):
                px, py, half, arrive, deadline, stay = cells[k]
                if latest is not None:
                    nx, ny, nhalf = cells[k + 1][0], cells[k + 1][1], cells[k + 1][2]
                    onward = (latest[None, :] - self._leg_times(px, py, half, nx, ny, nhalf)).max(
                        axis=1
                    ) - stay
                    deadline = np.minimum(deadline, onward)
                keep = arrive < deadline
                if not keep.any():
                    return True
                cells[k] = (px[keep], py[keep], half, arrive[keep], deadline[keep], stay)
                latest = deadline[keep]
            if level < REFINE_LEVELS:
                grids = []
                for px, py, half, _, _, _ in cells:
                    quarter = half / 2.0
                    grids.append(
                        (
                            np.concatenate(
                                [px - quarter, px - quarter, px + quarter, px + quarter]
                            ),
                            np.concatenate(
                                [py - quarter, py + quarter, py - quarter, py + quarter]
                            ),
                            quarter,
                        )
                    )
        return False

    def cells_rest_refuted(self, cells: Cells, state: Prefix, remaining: int, limit: float) -> bool:
        """True if some task of ``remaining`` cannot arrive before ``limit`` after the
        prefix whose last stop has ``cells``: the drive from the best cell to its reach
        disc, one τ and its height."""
        px, py, half, depart = cells
        for r in self.members[remaining]:
            gap = np.maximum(
                _square_gap(px, py, half, self.x[r], self.y[r], 0.0) - self.reach[r], 0.0
            )
            arrive = float((depart + drive_times(gap, self.max_speed, self.acceleration)).min())
            if arrive + self.tau + self.z[r] / self.speed >= limit:
                return True
        return False

    def structure_bound(
        self, structure: list[int], low: float, high: float, refined: bool = False
    ) -> float:
        """The largest time refuted for ``structure`` between ``low`` (assumed refuted or
        valid anyway) and ``high`` (found by bisection): no plan of it finishes earlier.
        ``refined``: as in :meth:`structure_refuted`."""
        if self.structure_refuted(structure, high, refined):
            return high
        while high - low > BISECTION_TOLERANCE:
            middle = 0.5 * (low + high)
            if self.structure_refuted(structure, middle, refined):
                low = middle
            else:
                high = middle
        return low

    def mission_bound(self, floor: float) -> float:
        """The least structure bound over every structure, at least ``floor`` (a valid
        bound already known): no plan of the mission finishes earlier.

        Depth first over ordered partitions into :meth:`groups`, largest groups first;
        a prefix is skipped when it is refuted at the least structure bound so far (the
        first complete structure sets it). Deterministic: the same scenario always
        gives the same figure. After :data:`STRUCTURE_NODE_LIMIT` prefixes tested on
        cells the search gives up and returns ``floor`` (a count, not a clock, so the
        figure does not depend on the machine).
        """
        groups = self.groups()
        best = math.inf
        tested = 0
        full = (1 << self.m) - 1
        stack: list[tuple[Prefix, Cells | None, int, list[int]]] = [(self.root(), None, full, [])]
        while stack:
            state, cells, remaining, structure = stack.pop()
            for mask in groups:
                if mask & remaining != mask:
                    continue
                child = self.child(state, mask, best)
                if child is None:
                    continue
                left = remaining & ~mask
                if left and self.rest_refuted(child, left, best):
                    continue
                tested += 1
                if tested > STRUCTURE_NODE_LIMIT:
                    return floor
                grid = self.cells_child(cells, mask, child, best)
                if grid is None or (left and self.cells_rest_refuted(grid, child, left, best)):
                    continue
                if left:
                    stack.append((child, grid, left, [*structure, mask]))
                    continue
                high = best
                if not math.isfinite(high):  # the first structure: double until not refuted
                    high = floor + BISECTION_START
                    while self.structure_refuted([*structure, mask], high):
                        high = floor + 2.0 * (high - floor)
                best = self.structure_bound([*structure, mask], floor, high)
                if best <= floor:
                    return floor
        return best if math.isfinite(best) else floor


def _square_gap(
    px: FloatArray, py: FloatArray, half: float, x: float, y: float, other_half: float
) -> FloatArray:
    """Least distance between the squares of half side ``half`` at (px, py) and the square
    of half side ``other_half`` at (x, y) (0 where they overlap)."""
    return np.asarray(
        np.hypot(
            np.maximum(np.abs(px - x) - half - other_half, 0.0),
            np.maximum(np.abs(py - y) - half - other_half, 0.0),
        )
    )


def _members(mask: int) -> tuple[int, ...]:
    return tuple(q for q in range(mask.bit_length()) if mask >> q & 1)


@functools.lru_cache(maxsize=64)
def structure_lower_bound(scenario: Scenario, floor: float = 0.0) -> float:
    """The stop-structure bound of a deploy mission (module docstring), at least ``floor``
    (cached: ``exact`` and the plan's prediction ask for the same scenario's)."""
    return StructureBounds(scenario).mission_bound(floor)
