"""MCAP event traces of one simulated mission, for Foxglove and Lichtblick.

A :class:`TraceWriter` is one more observer of the SimPy model: it sees the
event stream only and rebuilds the motion between events from the leg profiles
(:class:`dessim.kinematics.LegProfile`) and the UAV launch data, sampled at a
fixed simulation rate (10 Hz by default) plus at every event. Messages use
Foxglove's well-known protobuf schemas (``foxglove.SceneUpdate``,
``foxglove.FrameTransform``, ``foxglove.Log``) and a few small ``dessim.*``
protobuf schemas with numeric fields for plots. Positions are metres in the
fixed frame ``world`` (x, y on the ground, z up); headings radians. The epoch
is the mission start: a message's log time, publish time and header timestamp
are all the simulation time in integer nanoseconds, ``round(t · 1e9)``, never
wall-clock time, so the same scenario, plan and seed give byte-identical files.
docs/traces.md lists the topics.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import IO, Any

import yaml
from foxglove_schemas_protobuf.ArrowPrimitive_pb2 import ArrowPrimitive
from foxglove_schemas_protobuf.Color_pb2 import Color
from foxglove_schemas_protobuf.CubePrimitive_pb2 import CubePrimitive
from foxglove_schemas_protobuf.CylinderPrimitive_pb2 import CylinderPrimitive
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.Pose_pb2 import Pose
from foxglove_schemas_protobuf.Quaternion_pb2 import Quaternion
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.SpherePrimitive_pb2 import SpherePrimitive
from foxglove_schemas_protobuf.TextPrimitive_pb2 import TextPrimitive
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.schema import register_schema

from dessim.errors import InputError
from dessim.events import Event
from dessim.kinematics import LegProfile, flight_position
from dessim.noise import NoiseSpec
from dessim.plan import Plan, Prediction, plan_json_text
from dessim.scenario import Point3 as Point3D
from dessim.scenario import Scenario
from dessim.scenario_file import scenario_to_mapping
from dessim.simulation import Outcome

#: The fixed frame and the child frames of the transform tree.
WORLD = "world"
CARRIER_FRAME = "carrier"

TOPIC_STATIC = "/scene/static"
TOPIC_CARRIER_SCENE = "/scene/carrier"
TOPIC_UAV_SCENE = "/scene/uavs"
TOPIC_PATH_SCENE = "/scene/paths"
TOPIC_DONE_SCENE = "/scene/done"
TOPIC_RECENT_SCENE = "/scene/recent"
TOPIC_TF = "/tf"
TOPIC_CARRIER_STATUS = "/carrier/status"
TOPIC_PROGRESS = "/mission/progress"
TOPIC_LOG = "/log"
TOPIC_EVENTS = "/events"

#: Written into the MCAP header and the ``run`` metadata record.
EPOCH = "simulation time: 0 ns = mission start (t = 0 s); log_time = round(t * 1e9)"

#: UAV states, in the order they occur (the state-transitions panel shows them).
UAV_STATES: tuple[str, ...] = ("carried", "unloading", "flying", "arrived", "depleted")


def uav_frame(uav: int) -> str:
    return f"uav/{uav}"


def uav_status_topic(uav: int) -> str:
    return f"/uav/{uav}/status"


def to_nanoseconds(seconds: float) -> int:
    """Simulation seconds → integer nanoseconds from the mission start (the trace epoch)."""
    return round(seconds * 1e9)


# --- the dessim.* protobuf schemas (numeric fields for Plot and state panels) ---------------

_PROTO_FILE = "dessim/trace.proto"
_SCHEMA_FIELDS: dict[str, tuple[tuple[str, str], ...]] = {
    "Event": (
        ("timestamp", "timestamp"),
        ("time", "double"),
        ("kind", "string"),
        ("entity", "string"),
        ("data_json", "string"),
    ),
    "UAVStatus": (
        ("timestamp", "timestamp"),
        ("uav", "uint32"),
        ("task", "uint32"),
        ("state", "string"),
        ("state_code", "uint32"),
        ("energy", "double"),
        ("x", "double"),
        ("y", "double"),
        ("z", "double"),
    ),
    "CarrierStatus": (
        ("timestamp", "timestamp"),
        ("x", "double"),
        ("y", "double"),
        ("heading", "double"),
        ("speed", "double"),
        ("phase", "string"),
        ("leg", "int32"),
    ),
    "MissionProgress": (
        ("timestamp", "timestamp"),
        ("carried", "uint32"),
        ("unloading", "uint32"),
        ("flying", "uint32"),
        ("arrived", "uint32"),
        ("depleted", "uint32"),
    ),
}


def _message_classes() -> dict[str, Any]:
    """Build (once) the protobuf classes of the ``dessim.*`` schemas in the default pool."""
    field_type = descriptor_pb2.FieldDescriptorProto
    kinds = {
        "double": field_type.TYPE_DOUBLE,
        "string": field_type.TYPE_STRING,
        "uint32": field_type.TYPE_UINT32,
        "int32": field_type.TYPE_INT32,
    }
    pool = descriptor_pool.Default()
    try:
        pool.FindFileByName(_PROTO_FILE)
    except KeyError:
        proto = descriptor_pb2.FileDescriptorProto(
            name=_PROTO_FILE,
            package="dessim",
            syntax="proto3",
            dependency=[timestamp_pb2.DESCRIPTOR.name],
        )
        for name, schema_fields in _SCHEMA_FIELDS.items():
            message = proto.message_type.add(name=name)
            for number, (field_name, kind) in enumerate(schema_fields, start=1):
                entry = message.field.add(
                    name=field_name, number=number, label=field_type.LABEL_OPTIONAL
                )
                if kind == "timestamp":
                    entry.type = field_type.TYPE_MESSAGE
                    entry.type_name = ".google.protobuf.Timestamp"
                else:
                    entry.type = kinds[kind]
        pool.Add(proto)
    return {
        name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"dessim.{name}"))
        for name in _SCHEMA_FIELDS
    }


_CLASSES = _message_classes()
EventMessage = _CLASSES["Event"]
UAVStatus = _CLASSES["UAVStatus"]
CarrierStatus = _CLASSES["CarrierStatus"]
MissionProgress = _CLASSES["MissionProgress"]


# --- colours (RGBA in [0, 1]) ----------------------------------------------------------------

_GREY = Color(r=0.6, g=0.6, b=0.6, a=1.0)
_WHITE = Color(r=0.95, g=0.95, b=0.95, a=1.0)
_PLAN = Color(r=0.9, g=0.9, b=0.3, a=0.8)
_STOP = Color(r=0.9, g=0.6, b=0.1, a=1.0)
_RANGE = Color(r=0.3, g=0.6, b=1.0, a=0.08)
_CARRIER = Color(r=0.2, g=0.4, b=0.9, a=1.0)
_FLYING = Color(r=0.2, g=0.8, b=1.0, a=1.0)
_UNLOADING = Color(r=1.0, g=0.6, b=0.1, a=1.0)
_ARRIVED = Color(r=0.2, g=0.85, b=0.3, a=1.0)
_DEPLETED = Color(r=0.95, g=0.1, b=0.1, a=1.0)

_LEVELS = {"depleted": Log.WARNING, "end": Log.INFO}
_DEBUG_KINDS = frozenset({"leg", "turn", "accelerate", "cruise", "decelerate", "depart"})
_MOVING_PHASES = frozenset({"turn", "accelerate", "cruise", "decelerate"})


def _stamp(ns: int) -> Timestamp:
    return Timestamp(seconds=ns // 1_000_000_000, nanos=ns % 1_000_000_000)


def _yaw(heading: float) -> Quaternion:
    """Rotation about +z by ``heading`` radians."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * heading), w=math.cos(0.5 * heading))


def _pose(x: float, y: float, z: float, heading: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw(heading))


_IDENTITY = Pose(
    position=Vector3(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
)


def _point(p: Iterable[float]) -> Point3:
    x, y, z = p
    return Point3(x=x, y=y, z=z)


def leg_from_event(data: Mapping[str, Any]) -> LegProfile:
    """The :class:`LegProfile` carried whole by a ``leg`` event."""
    values = {f.name: data[f.name] for f in fields(LegProfile)}
    values["start"] = (float(data["start"][0]), float(data["start"][1]))
    values["end"] = (float(data["end"][0]), float(data["end"][1]))
    return LegProfile(**values)


def describe_event(event: Event) -> str:
    """One readable line for the Log panel."""
    d = event.data
    kind = event.kind
    if kind == "start":
        return (
            f"mission start: scenario {d.get('scenario')}, planner {d.get('planner')}, "
            f"{d.get('stops')} stops, {d.get('uavs')} UAVs"
        )
    if kind == "leg":
        return (
            f"leg {d['leg']}: ({d['start'][0]:.2f}, {d['start'][1]:.2f}) -> "
            f"({d['end'][0]:.2f}, {d['end'][1]:.2f}), {d['distance']:.2f} m"
        )
    if kind in _MOVING_PHASES:
        return f"carrier {kind} for {d['duration']:.3f} s (leg {d['leg']})"
    if kind == "arrive":
        x, y = d["position"][0], d["position"][1]
        return f"carrier arrives at stop {d['stop']} ({x:.2f}, {y:.2f})"
    if kind == "unload":
        uavs = ", ".join(str(u) for u in d["uavs"])
        return f"unload UAV {uavs} at stop {d['stop']} ({d['duration']:.3f} s)"
    if kind == "depart":
        return f"carrier departs stop {d['stop']}"
    if kind == "launch":
        return (
            f"{event.entity} launches from stop {d['stop']} to task {d['task']} "
            f"at {d['speed']:.3f} m/s"
        )
    if kind == "arrival":
        return f"{event.entity} reaches task {d['task']} with {d['energy_left']:.1%} energy left"
    if kind == "depleted":
        x, y, z = d["position"]
        return f"{event.entity} ran dry at ({x:.2f}, {y:.2f}, {z:.2f}) before task {d['task']}"
    if kind == "end":
        verdict = "success" if d.get("success") else f"FAILED, UAVs {d.get('failed')} ran dry"
        return f"mission end: makespan {d.get('makespan', event.time):.3f} s, {verdict}"
    return f"{kind} {event.entity} {json.dumps(dict(d), sort_keys=True)}"


@dataclass(slots=True)
class _UAVTrack:
    """What the writer knows of one UAV so far (mutable, private to the writer)."""

    uav: int
    task: int
    state: str = "carried"
    launch_time: float = 0.0
    start: Point3D = (0.0, 0.0, 0.0)
    target: Point3D = (0.0, 0.0, 0.0)
    speed: float = 0.0
    position: Point3D = (0.0, 0.0, 0.0)
    heading: float = 0.0  # of the flight's ground track (0 for a vertical climb)
    energy: float = 1.0
    transform: FrameTransform = dataclasses.field(default_factory=FrameTransform)
    start_point: Point3 = dataclasses.field(default_factory=Point3)
    body: SceneEntity = dataclasses.field(default_factory=SceneEntity)
    body_state: str = ""

    def set_pose_template(self, heading: float) -> None:
        """Fix the parts of this UAV's ``world → uav/N`` transform that do not change."""
        self.heading = heading
        self.transform = FrameTransform(
            parent_frame_id=WORLD, child_frame_id=uav_frame(self.uav), rotation=_yaw(heading)
        )


@dataclass(frozen=True)
class _Finished:
    """A UAV whose flight is over, as drawn: its straight path and its end marker."""

    uav: int
    segment: tuple[Point3, Point3]
    colour: Color
    spheres: tuple[SpherePrimitive, ...] = ()
    cubes: tuple[CubePrimitive, ...] = ()
    texts: tuple[TextPrimitive, ...] = ()


class TraceWriter:
    """Write one mission's events as an MCAP trace; pass :meth:`observe` to ``simulate``.

    ``rate`` is the sampling rate in Hz of simulation time between events; ``run``
    adds entries (e.g. a study's cell and replication) to the ``run`` metadata
    record. Call :meth:`close` with the outcome once the simulation has returned.
    """

    def __init__(
        self,
        path: str | Path,
        scenario: Scenario,
        plan: Plan,
        *,
        seed: int,
        noise: NoiseSpec,
        rate: float = 10.0,
        run: Mapping[str, str] | None = None,
        prediction: Prediction | None = None,
    ) -> None:
        if not (math.isfinite(rate) and rate > 0.0):
            raise InputError("--trace-rate", f"must be a positive number of Hz, not {rate}")
        from dessim import __version__

        self.path = Path(path)
        self.scenario = scenario
        self.plan = plan
        self.prediction = prediction
        self.period_ns = max(1, round(1e9 / rate))
        try:
            self._stream: IO[bytes] = self.path.open("wb")
        except OSError as error:
            raise InputError(str(path), f"cannot write the trace: {error.strerror}") from None
        self._mcap = McapWriter(self._stream, compression=CompressionType.ZSTD)
        self._mcap.start(profile="", library=f"dessim/{__version__}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._closed = False

        # state rebuilt from the events
        self._leg: LegProfile | None = None
        self._leg_index = -1
        self._leg_start = 0.0
        self._phase = "idle"
        self._carrier_pose = (scenario.carrier.start[0], scenario.carrier.start[1])
        self._carrier_heading = scenario.carrier.heading
        aboard = (scenario.carrier.start[0], scenario.carrier.start[1], 0.0)
        self._uavs = [
            _UAVTrack(uav, task, position=aboard) for uav, task in enumerate(plan.task_order)
        ]
        self._active: dict[int, _UAVTrack] = {}  # unloading or flying
        self._changed: set[int] = set()  # UAVs whose state changed since the last sample
        self._finished_now: list[int] = []
        self._done: list[_Finished] = []
        self._recent: list[_Finished] = []
        self._keyframe_every = max(8, math.isqrt(max(1, len(self._uavs))))
        self._counts = dict.fromkeys(UAV_STATES, 0)
        self._counts["carried"] = len(self._uavs)
        self._last_counts: tuple[int, ...] = ()
        self._next_sample_ns = self.period_ns
        self._pending_ns: int | None = None
        self._last_sample_ns = -1
        self._scale = self._marker_scale()

        self._write_metadata(seed, noise, rate, __version__, dict(run or {}))
        self._register_channels()
        self._write_static(0)
        self._write_carrier_scene(0)
        for track in self._uavs:
            self._write_uav_status(0, track)

    # --- MCAP plumbing -------------------------------------------------------------------

    def _channel(self, topic: str, message_class: Any) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            name = message_class.DESCRIPTOR.full_name
            schema = self._schemas.get(name)
            if schema is None:
                schema = register_schema(self._mcap, message_class)
                self._schemas[name] = schema
            channel = self._mcap.register_channel(
                topic=topic, message_encoding=MessageEncoding.Protobuf, schema_id=schema
            )
            self._channels[topic] = channel
            self._sequence[channel] = 0
        return channel

    def _register_channels(self) -> None:
        for topic, message_class in (
            (TOPIC_STATIC, SceneUpdate),
            (TOPIC_CARRIER_SCENE, SceneUpdate),
            (TOPIC_UAV_SCENE, SceneUpdate),
            (TOPIC_PATH_SCENE, SceneUpdate),
            (TOPIC_DONE_SCENE, SceneUpdate),
            (TOPIC_RECENT_SCENE, SceneUpdate),
            (TOPIC_TF, FrameTransforms),
            (TOPIC_CARRIER_STATUS, CarrierStatus),
            (TOPIC_PROGRESS, MissionProgress),
            (TOPIC_LOG, Log),
            (TOPIC_EVENTS, EventMessage),
        ):
            self._channel(topic, message_class)
        for track in self._uavs:
            self._channel(uav_status_topic(track.uav), UAVStatus)

    def _write(self, topic: str, message: Any, ns: int) -> None:
        channel = self._channels[topic]
        sequence = self._sequence[channel]
        self._sequence[channel] = sequence + 1
        self._mcap.add_message(
            channel_id=channel,
            log_time=ns,
            data=message.SerializeToString(),
            publish_time=ns,
            sequence=sequence,
        )

    def _write_metadata(
        self, seed: int, noise: NoiseSpec, rate: float, version: str, run: dict[str, str]
    ) -> None:
        scenario_yaml = yaml.safe_dump(
            scenario_to_mapping(self.scenario), sort_keys=False, default_flow_style=None
        )
        self._mcap.add_metadata("scenario", {"name": self.scenario.name, "yaml": scenario_yaml})
        # the planner's statistics hold wall-clock figures (planning_seconds): left out so
        # that the same run always gives the same bytes
        plan_json = plan_json_text(self.plan, self.prediction)
        self._mcap.add_metadata("plan", {"planner": self.plan.planner, "json": plan_json})
        self._mcap.add_metadata(
            "run",
            {
                "planner": self.plan.planner,
                "seed": str(seed),
                "noise": json.dumps(noise.to_dict(), sort_keys=True),
                "rate_hz": repr(float(rate)),
                "dessim_version": version,
                "epoch": EPOCH,
                "frame": f"{WORLD}: x, y metres on the ground, z up",
                **{str(key): str(value) for key, value in run.items()},
            },
        )

    # --- static content --------------------------------------------------------------------

    def _marker_scale(self) -> float:
        xs = [self.scenario.carrier.start[0]] + [t[0] for t in self.scenario.tasks]
        ys = [self.scenario.carrier.start[1]] + [t[1] for t in self.scenario.tasks]
        extent = max(max(xs) - min(xs), max(ys) - min(ys), 1.0)
        return max(0.2, extent / 100.0)

    def _write_static(self, ns: int) -> None:
        s = self._scale
        stamp = _stamp(ns)
        tasks = SceneEntity(timestamp=stamp, frame_id=WORLD, id="tasks")
        for q, task in enumerate(self.scenario.tasks):
            tasks.spheres.append(
                SpherePrimitive(
                    pose=_pose(*task), size=Vector3(x=0.8 * s, y=0.8 * s, z=0.8 * s), color=_GREY
                )
            )
            tasks.texts.append(
                TextPrimitive(
                    pose=_pose(task[0], task[1], task[2] + 1.2 * s),
                    billboard=True,
                    font_size=14.0,
                    scale_invariant=True,
                    color=_WHITE,
                    text=f"T{q}",
                )
            )
        route = [(*self.scenario.carrier.start, 0.0)] + [
            (stop.position[0], stop.position[1], 0.0) for stop in self.plan.stops
        ]
        plan = SceneEntity(timestamp=stamp, frame_id=WORLD, id="plan")
        plan.lines.append(
            LinePrimitive(
                type=LinePrimitive.LINE_STRIP,
                pose=_pose(0.0, 0.0, 0.0),
                thickness=0.15 * s,
                points=[_point(p) for p in route],
                color=_PLAN,
            )
        )
        stops = SceneEntity(timestamp=stamp, frame_id=WORLD, id="stops")
        reach = 2.0 * self.scenario.uav.range
        for index, stop in enumerate(self.plan.stops):
            x, y = stop.position
            stops.cylinders.append(
                CylinderPrimitive(
                    pose=_pose(x, y, 0.05 * s),
                    size=Vector3(x=1.0 * s, y=1.0 * s, z=0.1 * s),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=_STOP,
                )
            )
            stops.spheres.append(
                SpherePrimitive(
                    pose=_pose(x, y, 0.0), size=Vector3(x=reach, y=reach, z=reach), color=_RANGE
                )
            )
            stops.texts.append(
                TextPrimitive(
                    pose=_pose(x, y, 0.8 * s),
                    billboard=True,
                    font_size=12.0,
                    scale_invariant=True,
                    color=_STOP,
                    text=f"S{index}",
                )
            )
        self._write(TOPIC_STATIC, SceneUpdate(entities=[tasks, plan, stops]), ns)

    def _write_carrier_scene(self, ns: int) -> None:
        s = self._scale
        aboard = self._counts["carried"]
        body = SceneEntity(
            timestamp=_stamp(ns), frame_id=CARRIER_FRAME, id="carrier", frame_locked=True
        )
        body.cubes.append(
            CubePrimitive(
                pose=_pose(0.0, 0.0, 0.3 * s),
                size=Vector3(x=2.0 * s, y=1.2 * s, z=0.6 * s),
                color=_CARRIER,
            )
        )
        body.arrows.append(
            ArrowPrimitive(
                pose=_pose(0.0, 0.0, 0.7 * s),
                shaft_length=1.6 * s,
                shaft_diameter=0.15 * s,
                head_length=0.6 * s,
                head_diameter=0.4 * s,
                color=_WHITE,
            )
        )
        if aboard:
            # the UAVs still carried ride on the deck as one stack (their frames appear at unload)
            height = 0.1 * s * min(aboard, 20)
            body.cubes.append(
                CubePrimitive(
                    pose=_pose(-0.4 * s, 0.0, 0.6 * s + 0.5 * height),
                    size=Vector3(x=0.8 * s, y=0.8 * s, z=height),
                    color=_UNLOADING,
                )
            )
        body.texts.append(
            TextPrimitive(
                pose=_pose(0.0, 0.0, 1.6 * s),
                billboard=True,
                font_size=13.0,
                scale_invariant=True,
                color=_WHITE,
                text=f"carrier ({aboard} UAVs aboard)",
            )
        )
        self._write(TOPIC_CARRIER_SCENE, SceneUpdate(entities=[body]), ns)

    # --- dynamic content -------------------------------------------------------------------

    def _carrier_state(self, t: float) -> tuple[float, float, float, float]:
        """Carrier x, y, heading and speed at time ``t`` (rebuilt from the current leg)."""
        leg = self._leg
        if leg is None or t >= self._leg_start + leg.duration:
            x, y = self._carrier_pose
            return x, y, self._carrier_heading, 0.0
        local = t - self._leg_start
        drive = local - leg.turn_time
        x, y = leg.position(drive)
        return x, y, leg.heading_at(local), leg.speed(drive)

    def _carrier_moving(self) -> bool:
        return self._phase in _MOVING_PHASES

    def _write_uav_status(self, ns: int, track: _UAVTrack) -> None:
        x, y, z = track.position
        self._write(
            uav_status_topic(track.uav),
            UAVStatus(
                timestamp=_stamp(ns),
                uav=track.uav,
                task=track.task,
                state=track.state,
                state_code=UAV_STATES.index(track.state),
                energy=track.energy,
                x=x,
                y=y,
                z=z,
            ),
            ns,
        )

    @staticmethod
    def _add_transform(
        message: Any, stamp: Timestamp, child: str, x: float, y: float, z: float, heading: float
    ) -> None:
        tf = message.transforms.add()
        tf.timestamp.CopyFrom(stamp)
        tf.parent_frame_id = WORLD
        tf.child_frame_id = child
        translation = tf.translation
        translation.x, translation.y, translation.z = x, y, z
        rotation = tf.rotation
        rotation.z, rotation.w = math.sin(0.5 * heading), math.cos(0.5 * heading)

    def _body(self, track: _UAVTrack) -> SceneEntity:
        """The UAV's marker in its own frame, for its current state (built once per state)."""
        if track.body_state != track.state:
            s = self._scale
            colour = _FLYING if track.state == "flying" else _UNLOADING
            frame = uav_frame(track.uav)
            body = SceneEntity(frame_id=frame, id=frame, frame_locked=True)
            body.cubes.append(
                CubePrimitive(
                    pose=_IDENTITY, size=Vector3(x=0.6 * s, y=0.6 * s, z=0.2 * s), color=colour
                )
            )
            body.texts.append(
                TextPrimitive(
                    pose=_pose(0.0, 0.0, 0.6 * s),
                    billboard=True,
                    font_size=12.0,
                    scale_invariant=True,
                    color=colour,
                    text=f"{frame} → T{track.task}",
                )
            )
            track.body, track.body_state = body, track.state
        return track.body

    def _uav_bodies(self, ns: int) -> SceneUpdate:
        """Every UAV being unloaded or flying, drawn in its own frame (replaces the last set)."""
        stamp = _stamp(ns)
        update = SceneUpdate()
        update.deletions.append(SceneEntityDeletion(timestamp=stamp, type=SceneEntityDeletion.ALL))
        entities = update.entities
        for uav in sorted(self._active):
            entity = entities.add()
            entity.CopyFrom(self._body(self._active[uav]))
            entity.timestamp.CopyFrom(stamp)
        return update

    def _finished(self, track: _UAVTrack, arrived: bool) -> _Finished:
        """The drawing of a flight that has just ended, kept for every later keyframe."""
        s = self._scale
        end = track.position
        if arrived:
            # the task marker turns green once its UAV is there
            sphere = SpherePrimitive(
                pose=_pose(*end), size=Vector3(x=1.0 * s, y=1.0 * s, z=1.0 * s), color=_ARRIVED
            )
            return _Finished(track.uav, (track.start_point, _point(end)), _ARRIVED, (sphere,))
        # the UAV turns red where it ran dry
        cube = CubePrimitive(
            pose=_pose(*end), size=Vector3(x=0.8 * s, y=0.8 * s, z=0.3 * s), color=_DEPLETED
        )
        text = TextPrimitive(
            pose=_pose(end[0], end[1], end[2] + 0.8 * s),
            billboard=True,
            font_size=13.0,
            scale_invariant=True,
            color=_DEPLETED,
            text=f"uav/{track.uav} ran dry (task {track.task})",
        )
        return _Finished(
            track.uav, (track.start_point, _point(end)), _DEPLETED, (), (cube,), (text,)
        )

    def _finished_entity(self, ns: int, entity_id: str, items: list[_Finished]) -> SceneEntity:
        """All finished flights of ``items`` in one entity: paths, reached tasks, dry UAVs."""
        entity = SceneEntity(timestamp=_stamp(ns), frame_id=WORLD, id=entity_id)
        if not items:
            return entity
        line = entity.lines.add(
            type=LinePrimitive.LINE_LIST, pose=_IDENTITY, thickness=0.08 * self._scale
        )
        line.points.extend(point for item in items for point in item.segment)
        line.colors.extend(item.colour for item in items for _ in item.segment)
        entity.spheres.extend(sphere for item in items for sphere in item.spheres)
        entity.cubes.extend(cube for item in items for cube in item.cubes)
        entity.texts.extend(text for item in items for text in item.texts)
        return entity

    def _write_finished(self, ns: int) -> None:
        """Publish finished flights so that the latest message of each topic is complete.

        Viewers show only the newest message of a topic after a seek, so ``/scene/done``
        holds every flight finished up to its last keyframe and ``/scene/recent`` every
        one since: a keyframe every ~√m finishes keeps the total O(m^1.5), not O(m²).
        """
        if len(self._recent) >= self._keyframe_every:
            self._done.extend(self._recent)
            self._recent = []
            entity = self._finished_entity(ns, "done", self._done)
            self._write(TOPIC_DONE_SCENE, SceneUpdate(entities=[entity]), ns)
        entity = self._finished_entity(ns, "recent", self._recent)
        self._write(TOPIC_RECENT_SCENE, SceneUpdate(entities=[entity]), ns)

    def _write_progress(self, ns: int) -> None:
        c = self._counts
        counts = tuple(c.values())
        if counts == self._last_counts:
            return
        self._last_counts = counts
        self._write(
            TOPIC_PROGRESS,
            MissionProgress(
                timestamp=_stamp(ns),
                carried=c["carried"],
                unloading=c["unloading"],
                flying=c["flying"],
                arrived=c["arrived"],
                depleted=c["depleted"],
            ),
            ns,
        )

    def _sample(self, ns: int, at_event: bool) -> None:
        """Write the state at ``ns``: the carrier and every live UAV, plus what changed."""
        t = ns / 1e9
        self._last_sample_ns = ns
        stamp = _stamp(ns)
        x, y, heading, speed = self._carrier_state(t)
        if at_event or self._carrier_moving():
            self._write(
                TOPIC_CARRIER_STATUS,
                CarrierStatus(
                    timestamp=stamp,
                    x=x,
                    y=y,
                    heading=heading,
                    speed=speed,
                    phase=self._phase,
                    leg=self._leg_index,
                ),
                ns,
            )
        # one FrameTransforms per sample holding the carrier and every live UAV, so that
        # the newest /tf message alone places everything that is still moving
        transforms = FrameTransforms()
        self._add_transform(transforms, stamp, CARRIER_FRAME, x, y, 0.0, heading)
        flying: list[_UAVTrack] = []
        poses = transforms.transforms
        live = [self._uavs[uav] for uav in self._finished_now]
        for track in self._active.values():
            if track.state == "flying":
                # straight flight at constant speed: the kinematics' flight_position
                travelled = track.speed * (t - track.launch_time)
                track.position = flight_position(track.start[:2], track.target, travelled)
                flying.append(track)
            live.append(track)
        for track in live:
            tf = poses.add()
            tf.CopyFrom(track.transform)
            tf.timestamp.CopyFrom(stamp)
            translation = tf.translation
            translation.x, translation.y, translation.z = track.position
        self._write(TOPIC_TF, transforms, ns)
        if flying or self._finished_now:
            # the flown part of every flight in progress, one line list for all
            paths = SceneEntity(timestamp=stamp, frame_id=WORLD, id="flying")
            if flying:
                line = paths.lines.add(
                    type=LinePrimitive.LINE_LIST,
                    pose=_IDENTITY,
                    thickness=0.08 * self._scale,
                    color=_FLYING,
                )
                points = line.points
                for track in flying:
                    points.append(track.start_point)
                    px, py, pz = track.position
                    points.add(x=px, y=py, z=pz)
            self._write(TOPIC_PATH_SCENE, SceneUpdate(entities=[paths]), ns)
        if at_event:
            for uav in sorted(self._changed):
                self._write_uav_status(ns, self._uavs[uav])
            if self._changed:
                self._write(TOPIC_UAV_SCENE, self._uav_bodies(ns), ns)
            self._write_progress(ns)
            if self._finished_now:
                self._write_finished(ns)
            self._changed.clear()
            self._finished_now = []

    def _advance(self, ns: int) -> None:
        """Write the pending event sample and the periodic samples strictly before ``ns``."""
        if self._pending_ns is not None and ns > self._pending_ns:
            self._sample(self._pending_ns, at_event=True)
            self._pending_ns = None
        if self._next_sample_ns >= ns:
            return
        if not (self._carrier_moving() or self._counts["flying"]):
            # nothing moves between these two events: no samples needed
            steps = (ns - self._next_sample_ns + self.period_ns - 1) // self.period_ns
            self._next_sample_ns += steps * self.period_ns
            return
        while self._next_sample_ns < ns:
            if self._next_sample_ns > self._last_sample_ns:
                self._sample(self._next_sample_ns, at_event=False)
            self._next_sample_ns += self.period_ns

    # --- events ----------------------------------------------------------------------------

    def _set_state(self, track: _UAVTrack, state: str) -> None:
        self._counts[track.state] -= 1
        self._counts[state] += 1
        track.state = state
        self._changed.add(track.uav)

    def _apply(self, event: Event, ns: int) -> None:
        d = event.data
        kind = event.kind
        if kind == "leg":
            self._leg = leg_from_event(d)
            self._leg_index = int(d["leg"])
            self._leg_start = event.time
            self._carrier_pose = self._leg.end
            self._carrier_heading = self._leg.heading
        elif kind in _MOVING_PHASES:
            self._phase = kind
        elif kind == "arrive":
            self._phase = "stopped"
        elif kind == "unload":
            self._phase = "unloading"
            x, y, heading, _ = self._carrier_state(event.time)
            for uav in d["uavs"]:
                track = self._uavs[uav]
                track.position = (x, y, 0.0)
                track.set_pose_template(heading)
                self._active[uav] = track
                self._set_state(track, "unloading")
            self._write_carrier_scene(ns)
        elif kind == "depart":
            self._phase = "stopped"
        elif kind == "launch":
            track = self._uavs[_uav_index(event.entity)]
            start = d["position"]
            target = d["target"]
            track.start = (float(start[0]), float(start[1]), float(start[2]))
            track.target = (float(target[0]), float(target[1]), float(target[2]))
            track.launch_time = event.time
            track.speed = float(d["speed"])
            track.position = track.start
            track.start_point = _point(track.start)
            dx, dy = track.target[0] - track.start[0], track.target[1] - track.start[1]
            track.set_pose_template(math.atan2(dy, dx) if (dx or dy) else 0.0)
            self._active[track.uav] = track
            self._set_state(track, "flying")
        elif kind in ("arrival", "depleted"):
            track = self._uavs[_uav_index(event.entity)]
            p = d["position"]
            track.position = (float(p[0]), float(p[1]), float(p[2]))
            track.energy = float(d["energy_left"]) if kind == "arrival" else 0.0
            self._set_state(track, "arrived" if kind == "arrival" else "depleted")
            self._active.pop(track.uav, None)
            self._finished_now.append(track.uav)
            self._recent.append(self._finished(track, kind == "arrival"))
        elif kind == "end":
            self._phase = "done"
        stamp = _stamp(ns)
        level = _LEVELS.get(kind, Log.DEBUG if kind in _DEBUG_KINDS else Log.INFO)
        if kind == "end" and not d.get("success", True):
            level = Log.ERROR
        self._write(
            TOPIC_LOG,
            Log(timestamp=stamp, level=level, message=describe_event(event), name=event.entity),
            ns,
        )
        self._write(
            TOPIC_EVENTS,
            EventMessage(
                timestamp=stamp,
                time=event.time,
                kind=kind,
                entity=event.entity,
                data_json=json.dumps(dict(d), sort_keys=True),
            ),
            ns,
        )

    def observe(self, event: Event) -> None:
        """Record one event (called by the SimPy model, in time order)."""
        if self._closed:
            raise RuntimeError("the trace is closed")
        ns = to_nanoseconds(event.time)
        self._advance(ns)
        self._apply(event, ns)
        self._pending_ns = ns

    def close(self, outcome: Outcome) -> None:
        """Write the last sample, the outcome metadata and the MCAP summary; close the file."""
        if self._closed:
            return
        if self._pending_ns is not None:
            self._sample(self._pending_ns, at_event=True)
            self._pending_ns = None
        self._mcap.add_metadata(
            "outcome",
            {
                "makespan": repr(outcome.makespan),
                "success": str(outcome.success).lower(),
                "failed_uavs": str(outcome.failed_uavs),
                "json": json.dumps(outcome.to_dict(), sort_keys=True),
            },
        )
        self._mcap.finish()  # type: ignore[no-untyped-call]
        self._stream.close()
        self._closed = True


def _uav_index(entity: str) -> int:
    return int(entity.rsplit("/", 1)[1])
