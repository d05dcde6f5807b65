"""The 3D panel's drawing: Foxglove ``SceneUpdate`` entities and their markers.

Everything is drawn in metres: in the fixed frame ``world`` (x, y on the
ground, z up) for the tasks, the plan and the finished flights; in the frame
``carrier`` for the carrier's body; in ``uav/N`` for a UAV being unloaded or
flying. Marker sizes scale with the field (:func:`marker_scale`), so that they
keep their size on the screen at the layout's camera distance; line widths are in
pixels (``scale_invariant``), so that a flight stays visible at any zoom. Colours
are RGBA in [0, 1], each meaning one thing. Poses turn by a heading in radians
about +z. Timestamps are the simulation's nanoseconds from the mission start
plus the fixed epoch (:mod:`dessim.trace.schema`).

Used by the trace writer only; the builders here make the messages, the writer
decides when they are written.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp

from dessim.plan import Stop
from dessim.scenario import Point3 as Point3D
from dessim.scenario import Scenario
from dessim.trace.schema import AIRBORNE_STATES, CARRIER_FRAME, WORLD, log_time_ns, uav_frame
from dessim.trace.site import site_entities

# --- colours (RGBA in [0, 1]) ----------------------------------------------------------------

GREY = Color(r=0.6, g=0.6, b=0.6, a=1.0)
WHITE = Color(r=0.95, g=0.95, b=0.95, a=1.0)
PLAN = Color(r=1.0, g=0.35, b=0.85, a=0.9)  # magenta: nothing else is
STOP = Color(r=0.9, g=0.6, b=0.1, a=1.0)
RANGE = Color(r=0.55, g=0.75, b=1.0, a=0.45)  # the active stop's range circle, an outline
CARRIER = Color(r=0.2, g=0.4, b=0.9, a=1.0)
FLYING = Color(r=0.2, g=0.8, b=1.0, a=1.0)
UNLOADING = Color(r=1.0, g=0.6, b=0.1, a=1.0)
ARRIVED = Color(r=0.2, g=0.85, b=0.3, a=1.0)
DEPLETED = Color(r=0.95, g=0.1, b=0.1, a=1.0)
RETURN = Color(r=0.6, g=0.4, b=1.0, a=1.0)  # a collect UAV's flight back to its recovery stop
SERVING = Color(r=0.75, g=1.0, b=0.3, a=1.0)  # a collect UAV serving its task (lime)
HOVERING = Color(r=0.8, g=0.55, b=1.0, a=1.0)  # waiting to land or landing (light violet)

#: Line widths in pixels (scale-invariant lines): the planned path, flights in
#: progress, finished flights, range circles.
PLAN_PX, FLYING_PX, FINISHED_PX, RANGE_PX = 3.0, 2.5, 2.0, 1.5
#: Fleets up to this size get labels naming the UAV's destination ("3 → T5"); larger
#: ones only its number, so that the labels of UAVs launched together stay readable.
DETAILED_LABELS_UP_TO = 10
#: Diameters (marker units) of a task's sphere and of the green one that covers it
#: once the task is reached (deploy) or served (collect).
TASK_SIZE, REACHED_SIZE = 1.2, 1.4


def stamp(ns: int) -> Timestamp:
    """The protobuf timestamp of ``ns`` nanoseconds after the mission start (epoch added)."""
    ns = log_time_ns(ns)
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def yaw(heading: float) -> Quaternion:
    """Rotation about +z by ``heading`` radians."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * heading), w=math.cos(0.5 * heading))


def pose(x: float, y: float, z: float, heading: float = 0.0) -> Pose:
    """A pose at (x, y, z) m turned by ``heading`` radians about +z."""
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=yaw(heading))


IDENTITY = Pose(
    position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
)


def point(p: Iterable[float]) -> Point3:
    x, y, z = p
    return Point3(x=x, y=y, z=z)


#: The marker size unit as a fraction of the mission's extent. The layout's camera
#: frames the extent (× 1.2) in the 3D panel's height, about 660 px at 1600 × 1000, so a
#: unit is about 660 / 1.2 / 40 ≈ 14 px there: a task sphere (0.8) about 11 px, the
#: carrier (2 × 1.2) about 27 × 16 px.
MARKER_FRACTION = 1.0 / 40.0


def _cube(side: float) -> Vector3:
    """The size of a marker ``side`` m along each axis."""
    return Vector3(x=side, y=side, z=side)


def marker_scale(scenario: Scenario) -> float:
    """Marker size unit in m: 2.5 % of the larger side of the tasks' and start's box (≥ 0.2 m)."""
    xs = [scenario.carrier.start[0]] + [t[0] for t in scenario.tasks]
    ys = [scenario.carrier.start[1]] + [t[1] for t in scenario.tasks]
    extent = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
    return max(0.2, extent * MARKER_FRACTION)


# --- static content --------------------------------------------------------------------------


def static_scene(scenario: Scenario, stops: Sequence[Stop], scale: float, ns: int) -> SceneUpdate:
    """The tasks, the start, the planned carrier path and the stops (their range circles are
    :func:`range_scene`, the active stop's only)."""
    s = scale
    now = stamp(ns)
    tasks = SceneEntity(timestamp=now, frame_id=WORLD, id="tasks")
    for q, task in enumerate(scenario.tasks):
        tasks.spheres.append(
            SpherePrimitive(
                pose=pose(*task),
                size=_cube(TASK_SIZE * s),
                color=GREY,
            )
        )
        tasks.texts.append(
            TextPrimitive(
                pose=pose(task[0], task[1], task[2] + 1.6 * s),
                billboard=True,
                font_size=14.0,
                scale_invariant=True,
                color=WHITE,
                text=f"T{q}",
            )
        )
    route = [(*scenario.carrier.start, 0.0)] + [
        (stop.position[0], stop.position[1], 0.0) for stop in stops
    ]
    if scenario.carrier.return_to_start:  # the planned drive back to the start
        route.append(route[0])
    plan = SceneEntity(timestamp=now, frame_id=WORLD, id="plan")
    plan.lines.append(
        LinePrimitive(
            type=LinePrimitive.LINE_STRIP,
            pose=pose(0.0, 0.0, 0.0),
            thickness=PLAN_PX,
            scale_invariant=True,
            points=[point(p) for p in route],
            color=PLAN,
        )
    )
    # the start: a white ring on the ground where the carrier sets out
    start = SceneEntity(timestamp=now, frame_id=WORLD, id="start")
    start.lines.append(circle(scenario.carrier.start, 1.2 * s, WHITE, PLAN_PX))
    start.texts.append(
        TextPrimitive(
            pose=pose(scenario.carrier.start[0], scenario.carrier.start[1] - 2.0 * s, 0.0),
            billboard=True,
            font_size=12.0,
            scale_invariant=True,
            color=WHITE,
            text="start",
        )
    )
    discs = SceneEntity(timestamp=now, frame_id=WORLD, id="stops")
    for index, stop in enumerate(stops):
        x, y = stop.position
        discs.cylinders.append(
            CylinderPrimitive(
                pose=pose(x, y, 0.05 * s),
                size=Vector3(x=1.0 * s, y=1.0 * s, z=0.1 * s),
                bottom_scale=1.0,
                top_scale=1.0,
                color=STOP,
            )
        )
        discs.texts.append(
            TextPrimitive(
                pose=pose(x, y - 1.4 * s, 0.0),
                billboard=True,
                font_size=12.0,
                scale_invariant=True,
                color=STOP,
                text=f"S{index}",
            )
        )
    # On a site with obstacles: the prisms, the legs' polylines, the flights' paths.
    return SceneUpdate(entities=[tasks, plan, start, discs, *site_entities(scenario, stops, now)])


#: Segments of a circle drawn as a line loop.
CIRCLE_SEGMENTS = 72


def circle(centre: Sequence[float], radius: float, colour: Color, px: float) -> LinePrimitive:
    """A circle of ``radius`` m on the ground around ``centre`` (x, y), ``px`` pixels wide."""
    x, y = centre[0], centre[1]
    points = [
        Point3(
            x=x + radius * math.cos(2.0 * math.pi * k / CIRCLE_SEGMENTS),
            y=y + radius * math.sin(2.0 * math.pi * k / CIRCLE_SEGMENTS),
            z=0.0,
        )
        for k in range(CIRCLE_SEGMENTS)
    ]
    return LinePrimitive(
        type=LinePrimitive.LINE_LOOP,
        pose=IDENTITY,
        thickness=px,
        scale_invariant=True,
        points=points,
        color=colour,
    )


def range_scene(position: Sequence[float] | None, radius: float, ns: int) -> SceneUpdate:
    """The range circle (radius d_max, m) of the stop the carrier is at; none while it drives."""
    entity = SceneEntity(timestamp=stamp(ns), frame_id=WORLD, id="range")
    if position is not None:
        entity.lines.append(circle(position, radius, RANGE, RANGE_PX))
    return SceneUpdate(entities=[entity])


def carrier_scene(aboard: int, scale: float, ns: int) -> SceneUpdate:
    """The carrier's body in its own frame, with the stack of the ``aboard`` UAVs it carries
    (not unloaded yet, or in a collect mission stowed again)."""
    s = scale
    body = SceneEntity(timestamp=stamp(ns), frame_id=CARRIER_FRAME, id="carrier", frame_locked=True)
    body.cubes.append(
        CubePrimitive(
            pose=pose(0.0, 0.0, 0.3 * s),
            size=Vector3(x=2.0 * s, y=1.2 * s, z=0.6 * s),
            color=CARRIER,
        )
    )
    body.arrows.append(
        ArrowPrimitive(
            pose=pose(0.0, 0.0, 0.7 * s),
            shaft_length=1.6 * s,
            shaft_diameter=0.15 * s,
            head_length=0.6 * s,
            head_diameter=0.4 * s,
            color=WHITE,
        )
    )
    if aboard:
        # the UAVs still carried ride on the deck as one stack (their frames appear at unload)
        height = 0.1 * s * min(aboard, 20)
        body.cubes.append(
            CubePrimitive(
                pose=pose(-0.4 * s, 0.0, 0.6 * s + 0.5 * height),
                size=Vector3(x=0.8 * s, y=0.8 * s, z=height),
                color=UNLOADING,
            )
        )
    body.texts.append(
        TextPrimitive(
            pose=pose(0.0, 0.0, 3.0 * s),  # above the labels of UAVs landing on it
            billboard=True,
            font_size=13.0,
            scale_invariant=True,
            color=WHITE,
            text=f"carrier: {aboard} UAV{'' if aboard == 1 else 's'} aboard",
        )
    )
    return SceneUpdate(entities=[body])


# --- dynamic content -------------------------------------------------------------------------


#: A UAV's marker colour by state (unloaded: on the deck; then in the air).
BODY_COLOURS = {
    "unloading": UNLOADING,
    "flying": FLYING,
    "serving": SERVING,
    "returning": RETURN,
    "waiting": HOVERING,
    "landing": HOVERING,
}


#: A UAV's detailed label by state (:func:`uav_label`); any other airborne state: flying out.
_LABELS = {
    "serving": "{uav} serving T{task}",
    "returning": "{uav} → {where}",
    "waiting": "{uav} waits at {where}",
    "landing": "{uav} lands at {where}",
}


def uav_label(uav: int, task: int, state: str, stop: int | None, detailed: bool) -> str:
    """A flying UAV's label: its number, and with ``detailed`` what it is doing
    (``3 → T5`` out, ``3 serving T5``, ``3 → S2`` back to its recovery stop S2,
    ``3 waits at S2``, ``3 lands at S2``)."""
    if not detailed:
        return str(uav)
    where = f"S{stop}" if stop is not None else "its stop"
    return _LABELS.get(state, "{uav} → T{task}").format(uav=uav, task=task, where=where)


def uav_body(
    uav: int, task: int, state: str, scale: float, *, stop: int | None = None, detailed: bool = True
) -> SceneEntity:
    """A UAV's marker in its own frame, coloured by its state, labelled in the air
    (:func:`uav_label`; ``stop`` is its recovery stop in a collect mission).

    No timestamp (the writer stamps a copy).
    """
    s = scale
    colour = BODY_COLOURS.get(state, FLYING)
    frame = uav_frame(uav)
    body = SceneEntity(frame_id=frame, id=frame, frame_locked=True)
    body.cubes.append(
        CubePrimitive(pose=IDENTITY, size=Vector3(x=0.6 * s, y=0.6 * s, z=0.2 * s), color=colour)
    )
    if state not in AIRBORNE_STATES:
        # on the deck: the carrier's label says how many are aboard (no overlapping labels)
        return body
    body.texts.append(
        TextPrimitive(
            pose=pose(0.0, 0.0, 0.6 * s),
            billboard=True,
            font_size=12.0,
            scale_invariant=True,
            color=colour,
            text=uav_label(uav, task, state, stop, detailed),
        )
    )
    return body


def uav_bodies(ns: int, bodies: Iterable[SceneEntity]) -> SceneUpdate:
    """Delete every UAV marker, then draw ``bodies`` stamped at ``ns`` (the complete set)."""
    now = stamp(ns)
    update = SceneUpdate()
    update.deletions.append(SceneEntityDeletion(timestamp=now, type=SceneEntityDeletion.ALL))
    entities = update.entities
    for body in bodies:
        entity = entities.add()
        entity.CopyFrom(body)
        entity.timestamp.CopyFrom(now)
    return update


def flying_paths(
    now: Timestamp, flights: Sequence[tuple[Point3, Point3D]], scale: float
) -> SceneEntity:
    """The flown part of every flight in progress, (launch point, position) pairs, as one list."""
    paths = SceneEntity(timestamp=now, frame_id=WORLD, id="flying")
    if flights:
        line = paths.lines.add(
            type=LinePrimitive.LINE_LIST,
            pose=IDENTITY,
            thickness=FLYING_PX,
            scale_invariant=True,
            color=FLYING,
        )
        points = line.points
        for start, (px, py, pz) in flights:
            points.append(start)
            points.add(x=px, y=py, z=pz)
    return paths


@dataclass(frozen=True)
class Finished:
    """A UAV whose flight is over, as drawn: its straight path and its end marker."""

    uav: int
    segment: tuple[Point3, ...]
    colour: Color
    spheres: tuple[SpherePrimitive, ...] = ()
    cubes: tuple[CubePrimitive, ...] = ()
    texts: tuple[TextPrimitive, ...] = ()


def finished_flight(
    uav: int, task: int, start: Point3, end: Point3D, arrived: bool, scale: float
) -> Finished:
    """The drawing of a flight that has just ended at ``end``, kept for every later keyframe."""
    s = scale
    if arrived:
        # the task marker turns green once its UAV is there
        sphere = SpherePrimitive(pose=pose(*end), size=_cube(REACHED_SIZE * s), color=ARRIVED)
        return Finished(uav, (start, point(end)), ARRIVED, (sphere,))
    # the UAV turns red where it ran dry
    cube = CubePrimitive(
        pose=pose(*end), size=Vector3(x=0.8 * s, y=0.8 * s, z=0.3 * s), color=DEPLETED
    )
    text = TextPrimitive(
        pose=pose(end[0], end[1], end[2] + 0.8 * s),
        billboard=True,
        font_size=13.0,
        scale_invariant=True,
        color=DEPLETED,
        text=f"uav/{uav} ran dry (task {task})",
    )
    return Finished(uav, (start, point(end)), DEPLETED, (), (cube,), (text,))


def outbound_leg(uav: int, start: Point3, end: Point3D) -> Finished:
    """A collect UAV's flight out, over when it reaches its task (green, no marker: the task
    turns green when it is served, :func:`served_task`)."""
    return Finished(uav, (start, point(end)), ARRIVED)


def served_task(uav: int, task: Point3D, scale: float) -> Finished:
    """A collect task whose service is over: its marker turns green (no segment)."""
    s = scale
    sphere = SpherePrimitive(pose=pose(*task), size=_cube(REACHED_SIZE * s), color=ARRIVED)
    return Finished(uav, (), ARRIVED, (sphere,))


def return_leg(uav: int, start: Point3, end: Point3D) -> Finished:
    """A collect UAV's flight back from its task to its recovery stop (violet, no marker)."""
    return Finished(uav, (start, point(end)), RETURN)


# --- finished flights in wire format -------------------------------------------------------
# /scene/done is a keyframe of every finished flight (O(m) flights, written O(√m) times):
# copying each flight's primitives into a fresh protobuf object per keyframe was the
# largest cost of a big trace. Each flight is serialised once when it ends and appended
# to byte buffers (one per repeated field); a keyframe is the buffers joined. Protobuf's
# wire format allows it: a message is its fields' bytes in sequence, and a repeated field
# is its elements' fields one after the other, so the buffers decode to exactly the
# entity :func:`finished_entity` builds.


def varint(value: int) -> bytes:
    """Protobuf's base-128 varint of a non-negative integer."""
    if value < 0x80:
        return bytes((value,))
    out = bytearray()
    while value >= 0x80:
        out.append((value & 0x7F) | 0x80)
        value >>= 7
    out.append(value)
    return bytes(out)


def length_tag(message_class: Any, field: str) -> bytes:
    """The tag of the length-delimited (message or string) field ``field`` of a schema."""
    return varint(message_class.DESCRIPTOR.fields_by_name[field].number << 3 | 2)


def length_field(tag: bytes, payload: bytes) -> bytes:
    """A length-delimited field: its tag, the payload's length, the payload."""
    return tag + varint(len(payload)) + payload


_POINTS_TAG = length_tag(LinePrimitive, "points")
_COLORS_TAG = length_tag(LinePrimitive, "colors")
_CUBES_TAG = length_tag(SceneEntity, "cubes")
_SPHERES_TAG = length_tag(SceneEntity, "spheres")
_LINES_TAG = length_tag(SceneEntity, "lines")
_TEXTS_TAG = length_tag(SceneEntity, "texts")
ENTITIES_TAG = length_tag(SceneUpdate, "entities")


class FinishedDrawing:
    """Finished flights in wire format, grown as flights end (:func:`finished_update`).

    One byte buffer per repeated field of the entity: the line list's points and
    colours, and the entity's cubes, spheres and texts.
    """

    def __init__(self) -> None:
        self.points = bytearray()
        self.colors = bytearray()
        self.cubes = bytearray()
        self.spheres = bytearray()
        self.texts = bytearray()
        self.count = 0

    def add(self, item: Finished) -> None:
        """Append one finished flight (serialised once)."""
        for p in item.segment:
            self.points += length_field(_POINTS_TAG, p.SerializeToString())
        self.colors += length_field(_COLORS_TAG, item.colour.SerializeToString()) * len(
            item.segment
        )
        for buffer, tag, primitives in (
            (self.cubes, _CUBES_TAG, item.cubes),
            (self.spheres, _SPHERES_TAG, item.spheres),
            (self.texts, _TEXTS_TAG, item.texts),
        ):
            for primitive in primitives:
                buffer += length_field(tag, primitive.SerializeToString())
        self.count += 1

    def extend(self, other: FinishedDrawing) -> None:
        """Append every flight of ``other``, in its order."""
        self.points += other.points
        self.colors += other.colors
        self.cubes += other.cubes
        self.spheres += other.spheres
        self.texts += other.texts
        self.count += other.count


_COLOR_TAG = length_tag(LinePrimitive, "color")
#: x, y, z of a foxglove.Point3 or Vector3 (fields 1–3, doubles): tag, value, tag, value, …
XYZ = struct.Struct("<BdBdBd")
XYZ_TAGS = tuple(Point3.DESCRIPTOR.fields_by_name[a].number << 3 | 1 for a in "xyz")
_POINT_HEAD = _POINTS_TAG + varint(XYZ.size)


def point_field(p: Point3D) -> bytes:
    """A point of a line primitive's ``points``, in wire format."""
    tx, ty, tz = XYZ_TAGS
    return _POINT_HEAD + XYZ.pack(tx, p[0], ty, p[1], tz, p[2])


def flying_paths_update(
    now: Timestamp, flights: Sequence[tuple[bytes, Point3D]], scale: float
) -> bytes:
    """:func:`flying_paths` as a serialised ``SceneUpdate``; each flight's launch point is
    given as its :func:`point_field` bytes (made once per flight)."""
    entity = SceneEntity(timestamp=now, frame_id=WORLD, id="flying").SerializeToString()
    if flights:
        head = LinePrimitive(
            type=LinePrimitive.LINE_LIST, pose=IDENTITY, thickness=FLYING_PX, scale_invariant=True
        ).SerializeToString()
        tx, ty, tz = XYZ_TAGS
        pack, point_head = XYZ.pack, _POINT_HEAD
        points = b"".join(
            [
                part
                for start, (px, py, pz) in flights
                for part in (start, point_head, pack(tx, px, ty, py, tz, pz))
            ]
        )
        colour = length_field(_COLOR_TAG, FLYING.SerializeToString())
        entity += length_field(_LINES_TAG, b"".join((head, points, colour)))
    return length_field(ENTITIES_TAG, entity)


def finished_update(ns: int, entity_id: str, drawing: FinishedDrawing, scale: float) -> bytes:
    """A ``SceneUpdate`` of one entity with every flight of ``drawing``, serialised.

    The same message as ``SceneUpdate(entities=[finished_entity(…)])`` of those flights.
    """
    entity = SceneEntity(timestamp=stamp(ns), frame_id=WORLD, id=entity_id).SerializeToString()
    if drawing.count:
        line = LinePrimitive(
            type=LinePrimitive.LINE_LIST, pose=IDENTITY, thickness=FINISHED_PX, scale_invariant=True
        ).SerializeToString()
        lines = length_field(_LINES_TAG, b"".join((line, drawing.points, drawing.colors)))
        entity = b"".join((entity, drawing.cubes, drawing.spheres, lines, drawing.texts))
    return length_field(ENTITIES_TAG, entity)


def finished_entity(
    ns: int, entity_id: str, items: Sequence[Finished], scale: float
) -> SceneEntity:
    """All finished flights of ``items`` in one entity: paths, reached tasks, dry UAVs."""
    entity = SceneEntity(timestamp=stamp(ns), frame_id=WORLD, id=entity_id)
    if not items:
        return entity
    line = entity.lines.add(
        type=LinePrimitive.LINE_LIST, pose=IDENTITY, thickness=FINISHED_PX, scale_invariant=True
    )
    line.points.extend(p for item in items for p in item.segment)
    line.colors.extend(item.colour for item in items for _ in item.segment)
    entity.spheres.extend(sphere for item in items for sphere in item.spheres)
    entity.cubes.extend(cube for item in items for cube in item.cubes)
    entity.texts.extend(text for item in items for text in item.texts)
    return entity
