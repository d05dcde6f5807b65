"""The mission scenario: one carrier robot (CR), its UAVs and their 3D tasks, and its file.

Units throughout dessim: metres, seconds, radians (heading 0 = +x,
counter-clockwise positive). The carrier lives on the ground plane z = 0; a task
is a point (x, y, z) with z ≥ 0. The types here are frozen and already valid:
build them from YAML with :func:`load_scenario`, or in Python with
:meth:`Scenario.create`, which takes the file's sections as mappings, fills in the
file's defaults and runs the file's validation (one path for both).

Scenario files (YAML) follow the public contract of docs/formats.md. The pydantic
models here are the only place that knows the file layout and its defaults; they
refuse unknown keys, wrong types, non-finite numbers, non-positive speeds, fewer UAVs
than tasks and tasks that no ground point can reach. Dotted overrides
(``uav.range=15``) are applied to the raw mapping before validation, so they are
checked exactly like the file.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator

from dessim.boundary import (
    PrintableName,
    apply_assignments,
    load_yaml_mapping,
    parse_assignment,
    parse_yaml_mapping,
    validate_model,
)
from dessim.errors import InputError, short_repr
from dessim.files import write_text_atomic

UnloadMode = Literal["per_stop", "per_uav"]
ObstacleKind = Literal["building", "no_fly", "no_drive"]
BatteryModel = Literal["distance", "endurance"]
MissionKind = Literal["deploy", "collect"]

Point2 = tuple[float, float]
Point3 = tuple[float, float, float]


@dataclass(frozen=True)
class Obstacle:
    """A prism of the site (docs/formats.md "Obstacles"): a simple footprint polygon
    (x, y in m, either orientation) with optional holes, extruded from the ground to
    ``height`` m (``inf``: unbounded). ``kind``: ``building`` blocks the carrier and the
    UAVs below its height, ``no_fly`` the UAVs up to its height, ``no_drive`` the
    carrier only. The geometry is :mod:`dessim.obstacles`'."""

    polygon: tuple[Point2, ...]
    height: float
    kind: ObstacleKind = "building"
    holes: tuple[tuple[Point2, ...], ...] = ()


@dataclass(frozen=True)
class Frame:
    """The geodetic frame of a site imported from a map: the local east-north frame's
    origin (latitude, longitude in degrees) and the projection (a PROJ string), so that
    positions can be turned back into latitude and longitude."""

    origin: tuple[float, float]
    crs: str


@dataclass(frozen=True)
class CarrierSpec:
    """The ground carrier robot: start pose, speed limits and unloading."""

    start: Point2
    heading: float
    max_speed: float  # v_C^max, m/s
    acceleration: float  # a_C, m/s^2 (deceleration is the same)
    turn_rate: float  # ω_C, rad/s
    unload_time: float  # τ, s
    unload: UnloadMode
    uavs: int
    #: Whether the mission ends with the carrier back at ``start`` (any heading): the
    #: makespan is then at least the time it gets there after its last stop.
    return_to_start: bool = False
    #: Seconds to land and stow one UAV on the pad (collect missions).
    recover_time: float = 0.0
    #: Metres the carrier keeps from every obstacle that blocks it (a mitred offset).
    clearance: float = 0.0


@dataclass(frozen=True)
class UAVSpec:
    """Every UAV is the same: cruise speed v_R and range d_max on one battery."""

    speed: float  # v_R, m/s
    range: float  # d_max, m
    battery: BatteryModel
    #: Seconds each UAV serves its task airborne (collect missions): one number for
    #: every task, or one per task (a tuple of the scenario's task count).
    service_time: float | tuple[float, ...] = 0.0
    #: Metres a UAV keeps from every obstacle that blocks it, sideways and above.
    clearance: float = 0.0

    @property
    def endurance(self) -> float:
        """Seconds of flight on a full battery under the endurance model."""
        return self.range / self.speed


@dataclass(frozen=True)
class Scenario:
    """A complete mission: the carrier, the UAVs and the tasks (0-based indices)."""

    name: str
    carrier: CarrierSpec
    uav: UAVSpec
    tasks: tuple[Point3, ...]
    #: ``deploy`` (the paper's mission: UAVs fly to their tasks and stay) or ``collect``
    #: (they serve their tasks and land on the carrier again at their recovery stops).
    mission: MissionKind = "deploy"
    #: The site's obstacles (none: the free plane, every result as without this key).
    obstacles: tuple[Obstacle, ...] = ()
    #: The geodetic frame of an imported site, or None.
    frame: Frame | None = None

    @classmethod
    def create(
        cls,
        tasks: Sequence[Sequence[float]],
        carrier: Mapping[str, Any],
        uav: Mapping[str, Any],
        name: str | None = None,
        mission: str | None = None,
        obstacles: Sequence[Mapping[str, Any]] | None = None,
    ) -> Scenario:
        """A validated scenario from the sections of a scenario file, given in Python.

        ``tasks`` are ``(x, y, z)`` in metres; ``carrier`` and ``uav`` take the
        keys of docs/formats.md (``max_speed``, ``acceleration``, ``turn_rate``,
        ``unload_time``; ``speed``, ``range``) with the file's defaults for the
        rest (start (0, 0), heading 0, ``per_stop`` unloading, one UAV per task,
        ``distance`` battery, a ``deploy`` mission). Bad values raise
        :class:`~dessim.errors.InputError` with the message a file would get, naming
        ``Scenario`` as the source.
        """
        data: dict[str, Any] = {
            "carrier": plain_data(carrier),
            "uav": plain_data(uav),
            "tasks": plain_data(tasks),
        }
        if name is not None:
            data["name"] = name
        if mission is not None:
            data["mission"] = mission
        if obstacles is not None:
            data["obstacles"] = plain_data(obstacles)
        return scenario_from_mapping(data, "Scenario")

    @property
    def task_count(self) -> int:
        return len(self.tasks)

    @cached_property
    def task_array(self) -> npt.NDArray[np.float64]:
        """Tasks as an (m, 3) float array (read-only)."""
        array = np.array(self.tasks, dtype=float).reshape(-1, 3)
        array.setflags(write=False)
        return array

    @property
    def is_collect(self) -> bool:
        return self.mission == "collect"

    @cached_property
    def service_times(self) -> tuple[float, ...]:
        """Each task's nominal service time (s), whether given once or per task."""
        value = self.uav.service_time
        if isinstance(value, tuple):
            return value
        return (float(value),) * self.task_count

    def with_range(self, new_range: float) -> Scenario:
        """The same scenario with another UAV range (used for planning margins)."""
        return dataclasses.replace(self, uav=dataclasses.replace(self.uav, range=new_range))


STRICT = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)

#: Physical bounds (docs/formats.md, "Bounds"), chosen so that no formula can overflow
#: or divide by a subnormal number: coordinates, heights and the range stay within a
#: continent, rates within (MIN_RATE, MAX_RATE]; products and squares of these stay far
#: below 1e308, and every time they give is finite.
MAX_COORDINATE = 1e7  # |x|, |y| of the start, the tasks and plan stops (m)
MAX_HEIGHT = 1e5  # task z (m)
MAX_RANGE = 1e7  # uav.range (m)
MIN_RATE = 1e-6  # speeds (m/s), acceleration (m/s²), turn rate (rad/s): the least
MAX_RATE = 1e5  # ... and the most
#: acceleration (m/s²) and turn rate (rad/s) may also be up to this, or infinite
#: (instantaneous motion: dessim.kinematics); v²/a and angle/ω stay finite and tiny.
MAX_INSTANT_RATE = 1e12
INF_SPELLINGS = frozenset({"inf", "+inf", ".inf", "+.inf", "infinity", "+infinity"})
MAX_UNLOAD_TIME = 1e6  # τ (s)
MAX_SERVICE_TIME = 1e6  # uav.service_time (s), each
MAX_RECOVER_TIME = 1e6  # carrier.recover_time (s)
MAX_HEADING = 1e4  # |heading| (rad)
MAX_CLEARANCE = 1e4  # carrier.clearance, uav.clearance (m)
MAX_OBSTACLES = 100_000  # obstacles in a scenario
MAX_VERTICES = 100_000  # vertices of one footprint ring, and holes of one footprint
#: Most tasks in a scenario, and most UAVs on the carrier.
MAX_TASKS = 1_000_000
MAX_UAVS = 10_000_000


def _rate() -> Any:
    return Field(ge=MIN_RATE, le=MAX_RATE)


class CarrierModel(BaseModel):
    model_config = STRICT

    start: list[Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]] = Field(
        default=[0.0, 0.0], min_length=2, max_length=2
    )
    heading: float = Field(default=0.0, ge=-MAX_HEADING, le=MAX_HEADING)
    max_speed: float = _rate()
    # ``.inf``: instantaneous (docs/formats.md); finite values within the rate bounds
    acceleration: float = Field(ge=MIN_RATE, allow_inf_nan=True)
    turn_rate: float = Field(ge=MIN_RATE, allow_inf_nan=True)

    @field_validator("acceleration", "turn_rate", mode="before")
    @classmethod
    def _inf_spelled(cls, value: Any) -> Any:
        # YAML 1.2 reads `.inf` as a float; `inf` (as --set users write it) is a string
        if isinstance(value, str) and value.strip().lower() in INF_SPELLINGS:
            return math.inf
        return value

    @field_validator("acceleration", "turn_rate")
    @classmethod
    def _rate_or_inf(cls, value: float) -> float:
        if math.isnan(value) or (math.isfinite(value) and value > MAX_INSTANT_RATE):
            raise ValueError(f"must be at most {MAX_INSTANT_RATE:g}, or .inf (instantaneous)")
        return value

    unload_time: float = Field(ge=0, le=MAX_UNLOAD_TIME)
    unload: Literal["per_stop", "per_uav"] = "per_stop"
    uavs: int | None = Field(default=None, ge=1, le=MAX_UAVS)
    return_to_start: bool = False
    recover_time: float = Field(default=0.0, ge=0, le=MAX_RECOVER_TIME)
    clearance: float = Field(default=0.0, ge=0, le=MAX_CLEARANCE)


_ServiceTime = Annotated[float, Field(ge=0, le=MAX_SERVICE_TIME)]


class UAVModel(BaseModel):
    model_config = STRICT

    speed: float = _rate()
    range: float = Field(ge=MIN_RATE, le=MAX_RANGE)
    battery: Literal["distance", "endurance"] = "distance"
    service_time: _ServiceTime | list[_ServiceTime] = 0.0
    clearance: float = Field(default=0.0, ge=0, le=MAX_CLEARANCE)


_Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE)]
_Vertex = Annotated[list[_Coordinate], Field(min_length=2, max_length=2)]
_Ring = Annotated[list[_Vertex], Field(min_length=3, max_length=MAX_VERTICES)]


class ObstacleModel(BaseModel):
    model_config = STRICT

    polygon: _Ring
    holes: list[_Ring] = Field(default=[], max_length=MAX_VERTICES)
    height: float = Field(gt=0, allow_inf_nan=True)
    kind: Literal["building", "no_fly", "no_drive"] = "building"

    @field_validator("height", mode="before")
    @classmethod
    def _inf_spelled(cls, value: Any) -> Any:
        if isinstance(value, str) and value.strip().lower() in INF_SPELLINGS:
            return math.inf
        return value

    @field_validator("height")
    @classmethod
    def _finite_or_inf(cls, value: float) -> float:
        if math.isnan(value) or (math.isfinite(value) and value > MAX_HEIGHT):
            raise ValueError(f"must be at most {MAX_HEIGHT:g} m, or .inf (unbounded)")
        return value

    def to_obstacle(self) -> Obstacle:
        def ring(points: list[list[float]]) -> tuple[Point2, ...]:
            return tuple((float(x), float(y)) for x, y in points)

        return Obstacle(
            ring(self.polygon), float(self.height), self.kind, tuple(ring(h) for h in self.holes)
        )


class FrameModel(BaseModel):
    model_config = STRICT

    origin: list[float] = Field(min_length=2, max_length=2)
    crs: str = Field(min_length=1, max_length=2000)

    @field_validator("origin")
    @classmethod
    def _latitude_longitude(cls, value: list[float]) -> list[float]:
        if not (-90.0 <= value[0] <= 90.0 and -180.0 <= value[1] <= 180.0):
            raise ValueError(f"must be [latitude, longitude] in degrees, got {value}")
        return value


class ScenarioModel(BaseModel):
    model_config = STRICT

    name: PrintableName = "scenario"
    mission: Literal["deploy", "collect"] = "deploy"
    carrier: CarrierModel
    uav: UAVModel
    tasks: Any = Field()
    obstacles: list[ObstacleModel] = Field(default=[], max_length=MAX_OBSTACLES)
    frame: FrameModel | None = None

    @field_validator("tasks", mode="plain")
    @classmethod
    def _tasks_are_xyz(cls, value: Any) -> Any:
        return check_tasks(value)

    def to_scenario(self) -> Scenario:
        c, u = self.carrier, self.uav
        carrier = CarrierSpec(
            start=(float(c.start[0]), float(c.start[1])),
            heading=float(c.heading),
            max_speed=float(c.max_speed),
            acceleration=float(c.acceleration),
            turn_rate=float(c.turn_rate),
            unload_time=float(c.unload_time),
            unload=c.unload,
            uavs=c.uavs if c.uavs is not None else len(self.tasks),
            return_to_start=c.return_to_start,
            recover_time=float(c.recover_time),
            clearance=float(c.clearance),
        )
        service = (
            tuple(float(v) for v in u.service_time)
            if isinstance(u.service_time, list)
            else float(u.service_time)
        )
        uav = UAVSpec(
            speed=float(u.speed),
            range=float(u.range),
            battery=u.battery,
            service_time=service,
            clearance=float(u.clearance),
        )
        frame = None
        if self.frame is not None:
            origin = (float(self.frame.origin[0]), float(self.frame.origin[1]))
            frame = Frame(origin, self.frame.crs)
        return Scenario(
            name=self.name,
            carrier=carrier,
            uav=uav,
            tasks=self.tasks,
            mission=self.mission,
            obstacles=tuple(o.to_obstacle() for o in self.obstacles),
            frame=frame,
        )


class _TaskError(ValueError):
    """A problem with one task: pydantic puts it at ``tasks``; the index is added after."""

    def __init__(self, index: int | None, message: str) -> None:
        super().__init__(message)
        self.index = index


def _is_real(value: Any) -> bool:
    return type(value) is float or (type(value) is int and abs(value) <= 2**1023)


def check_tasks(value: Any) -> tuple[tuple[float, float, float], ...]:
    """``tasks`` as tuples of floats, checked in one numpy pass: a list of at most
    :data:`MAX_TASKS` ``[x, y, z]`` lists of finite numbers with |x|, |y| ≤ MAX_COORDINATE
    and 0 ≤ z ≤ MAX_HEIGHT. A problem raises ``_TaskError`` naming the first bad task."""
    if not isinstance(value, list):
        raise _TaskError(None, f"must be a list of [x, y, z] tasks, not a {type(value).__name__}")
    if not value:
        raise _TaskError(None, "must list at least one task")
    if len(value) > MAX_TASKS:
        raise _TaskError(None, f"{len(value):,} tasks are more than the limit of {MAX_TASKS:,}")
    for index, task in enumerate(value):
        if type(task) is not list or len(task) != 3:
            if isinstance(task, list):
                raise _TaskError(index, f"must be [x, y, z], got {len(task)} numbers")
            raise _TaskError(index, f"must be a list [x, y, z], got {short_repr(task, 60)}")
        x, y, z = task
        if not (_is_real(x) and _is_real(y) and _is_real(z)):
            bad = next(v for v in task if not _is_real(v))
            raise _TaskError(index, f"must be [x, y, z] numbers, got {short_repr(bad, 60)}")
    array = np.asarray(value, dtype=float)
    finite = np.isfinite(array).all(axis=1)
    if not finite.all():
        index = int(np.argmin(finite))
        raise _TaskError(index, f"must be finite numbers, got {value[index]}")
    planar = (np.abs(array[:, :2]) <= MAX_COORDINATE).all(axis=1)
    if not planar.all():
        index = int(np.argmin(planar))
        raise _TaskError(index, f"|x| and |y| must be ≤ {MAX_COORDINATE:g} m, got {value[index]}")
    z = array[:, 2]
    if (z < 0).any():
        index = int(np.argmax(z < 0))
        raise _TaskError(index, f"z = {z[index]} < 0: tasks lie above the ground")
    if (z > MAX_HEIGHT).any():
        index = int(np.argmax(z > MAX_HEIGHT))
        raise _TaskError(index, f"z = {z[index]} m is above the limit of {MAX_HEIGHT:g} m")
    return tuple(map(tuple, array.tolist()))


def plain_data(value: Any) -> Any:
    """Python values as a YAML file would give them: mappings → dict, sequences → list.

    Tuples and numpy arrays become lists and numpy scalars Python numbers, so that
    the strict file validation accepts what a Python caller naturally passes.
    """
    if isinstance(value, Mapping):
        return {key: plain_data(item) for key, item in value.items()}
    if isinstance(value, str | bytes):
        return value
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return plain_data(value.tolist())
    if isinstance(value, Sequence):
        return [plain_data(item) for item in value]
    return value


def scenario_from_mapping(
    data: dict[str, Any],
    source: str,
    overrides: Sequence[tuple[str, Any]] = (),
) -> Scenario:
    """Validate a raw scenario mapping (after applying dotted overrides)."""
    data = apply_assignments(data, overrides, ScenarioModel, source)
    try:
        model = validate_model(ScenarioModel, data, source)
    except InputError as error:
        cause = _task_error(data)
        if error.path[:1] == ("tasks",) and cause is not None:
            field: list[str | int] = ["tasks"] if cause.index is None else ["tasks", cause.index]
            raise InputError(source, str(cause), field) from None
        raise
    range_ = model.uav.range
    z = np.asarray(model.tasks, dtype=float)[:, 2]
    if (z > range_).any():
        index = int(np.argmax(z > range_))
        raise InputError(
            source,
            f"task {index} is {z[index]} m high, above the UAV range {range_} m: "
            "no ground point reaches it",
            ["tasks", index],
        )
    uavs = model.carrier.uavs
    if uavs is not None and uavs < len(model.tasks):
        raise InputError(
            source, f"{uavs} UAVs are fewer than the {len(model.tasks)} tasks", ["carrier", "uavs"]
        )
    _check_mission(model, source)
    scenario = model.to_scenario()
    if scenario.obstacles:
        _check_site(scenario, source)
    return scenario


def _check_site(scenario: Scenario, source: str) -> None:
    """Footprints that are simple polygons, a carrier start outside what blocks it, and
    every task outside what blocks the UAVs and reachable from the carrier's free space
    (:func:`dessim.obstacles.task_problems`)."""
    from dessim.obstacles import footprint_problem, task_problems

    for index, obstacle in enumerate(scenario.obstacles):
        problem = footprint_problem(obstacle.polygon, obstacle.holes)
        if problem is not None:
            raise InputError(source, f"obstacle {index} {problem}", ["obstacles", index, "polygon"])
    found = task_problems(
        scenario.obstacles,
        scenario.carrier.clearance,
        scenario.uav.clearance,
        scenario.carrier.start,
        scenario.tasks,
        scenario.uav.range,
    )
    if found is not None:
        field, message = found
        raise InputError(source, message, field)


def _check_mission(model: ScenarioModel, source: str) -> None:
    """The keys of a collect mission: an endurance battery, service times for every task,
    and no collect-only keys on a deploy mission."""
    service, m = model.uav.service_time, len(model.tasks)
    if isinstance(service, list) and len(service) != m:
        raise InputError(
            source,
            f"lists {len(service)} service times for {m} tasks: give one number, or one per task",
            ["uav", "service_time"],
        )
    if model.mission == "collect":
        if model.uav.battery != "endurance":
            raise InputError(
                source,
                "a collect mission needs battery: endurance (a UAV drains its battery per "
                "second while it serves, flies back and hovers), not distance",
                ["uav", "battery"],
            )
        return
    collect_only: list[tuple[list[str | int], bool]] = [
        (["uav", "service_time"], service != 0.0 and service != [0.0] * m),
        (["carrier", "recover_time"], model.carrier.recover_time != 0.0),
    ]
    for field, used in collect_only:
        if used:
            raise InputError(
                source,
                "is only for a collect mission (mission: collect); a deploy mission's UAVs "
                "stay at their tasks",
                field,
            )


def _task_error(data: Any) -> _TaskError | None:
    try:
        check_tasks(data.get("tasks") if isinstance(data, dict) else None)
    except _TaskError as error:
        return error
    return None


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Load and validate a scenario file; ``overrides`` are ``KEY=VALUE`` strings."""
    path = Path(path)
    data = load_yaml_mapping(path)
    assignments = [parse_assignment(text) for text in overrides]
    return scenario_from_mapping(data, str(path), assignments)


def parse_scenario_text(text: str, source: str = "<scenario>") -> Scenario:
    """Validate scenario YAML given as text (used by tests and importers)."""
    return scenario_from_mapping(parse_yaml_mapping(text, source), source)


def scenario_to_mapping(scenario: Scenario) -> dict[str, Any]:
    """The scenario as the plain mapping of the file format.

    Keys added after the first release (``mission``, ``carrier.return_to_start``,
    ``carrier.recover_time``, ``uav.service_time``, the clearances, ``frame`` and
    ``obstacles``) appear only when
    they differ from their defaults, so a scenario that does not use them is written
    exactly as before.
    """
    c, u = scenario.carrier, scenario.uav
    carrier: dict[str, Any] = {
        "start": list(c.start),
        "heading": c.heading,
        "max_speed": c.max_speed,
        "acceleration": c.acceleration,
        "turn_rate": c.turn_rate,
        "unload_time": c.unload_time,
        "unload": c.unload,
        "uavs": c.uavs,
    }
    if c.return_to_start:
        carrier["return_to_start"] = True
    if c.recover_time != 0.0:
        carrier["recover_time"] = c.recover_time
    if c.clearance != 0.0:
        carrier["clearance"] = c.clearance
    uav: dict[str, Any] = {"speed": u.speed, "range": u.range, "battery": u.battery}
    if u.clearance != 0.0:
        uav["clearance"] = u.clearance
    if isinstance(u.service_time, tuple):
        uav["service_time"] = list(u.service_time)
    elif u.service_time != 0.0:
        uav["service_time"] = u.service_time
    data: dict[str, Any] = {"name": scenario.name}
    if scenario.mission != "deploy":
        data["mission"] = scenario.mission
    data.update({"carrier": carrier, "uav": uav, "tasks": [list(task) for task in scenario.tasks]})
    if scenario.frame is not None:
        data["frame"] = {"origin": list(scenario.frame.origin), "crs": scenario.frame.crs}
    if scenario.obstacles:
        data["obstacles"] = [obstacle_to_mapping(o) for o in scenario.obstacles]
    return data


def obstacle_to_mapping(obstacle: Obstacle) -> dict[str, Any]:
    """One obstacle as the file's mapping (holes only when it has some)."""
    data: dict[str, Any] = {
        "kind": obstacle.kind,
        "height": obstacle.height,
        "polygon": [list(p) for p in obstacle.polygon],
    }
    if obstacle.holes:
        data["holes"] = [[list(p) for p in hole] for hole in obstacle.holes]
    return data


def dump_scenario(scenario: Scenario, path: str | Path, comment: str = "") -> None:
    """Write a scenario file; ``comment`` lines go on top as YAML comments."""
    header = "".join(f"# {line}\n" if line else "#\n" for line in comment.splitlines())
    body = yaml.safe_dump(scenario_to_mapping(scenario), sort_keys=False, default_flow_style=None)
    write_text_atomic(path, header + body, what="the scenario")
