"""MCAP event traces of one simulated mission, for Foxglove and Lichtblick.

A :class:`TraceWriter` is one more observer of the SimPy model: it sees the
event stream only. The motion between events is rebuilt by
:class:`dessim.trace.replay.Replay` from the leg profiles
(:class:`dessim.kinematics.LegProfile`) and the UAV launch data, sampled at a
fixed simulation rate (10 Hz by default) plus at every event; the writer turns
each sample into messages. Messages use Foxglove's well-known protobuf schemas
(``foxglove.SceneUpdate``, drawn by :mod:`dessim.trace.scene`;
``foxglove.FrameTransforms``, ``foxglove.Log``) and the small ``dessim.*``
protobuf schemas of :mod:`dessim.trace.schema` with numeric fields for plots.
Positions are metres in the fixed frame ``world`` (x, y on the ground, z up);
headings radians. The epoch is the mission start: a message's log time,
publish time and header timestamp are all the simulation time in integer
nanoseconds, ``round(t · 1e9)``, never wall-clock time, so the same scenario,
plan and seed give byte-identical files. docs/traces.md lists the topics.
"""

from __future__ import annotations

import contextlib
import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any

import yaml
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.Point3_pb2 import Point3
from foxglove_schemas_protobuf.SceneEntity_pb2 import SceneEntity
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from foxglove_schemas_protobuf.Vector3_pb2 import Vector3
from google.protobuf.timestamp_pb2 import Timestamp
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from mcap_protobuf.schema import register_schema

from dessim.errors import InputError
from dessim.events import Event
from dessim.files import atomic_write
from dessim.mission import NO_RECOVERY, MissionModel
from dessim.noise import NoiseSpec
from dessim.plan import Plan, Prediction, plan_json_text
from dessim.scenario import Point3 as Point3D
from dessim.scenario import Scenario, scenario_to_mapping
from dessim.simulation import Outcome
from dessim.trace import scene
from dessim.trace.replay import (
    MIN_RATE_HZ,
    MOVING_PHASES,
    Replay,
    Sample,
    UAVTrack,
    sampling_period_ns,
    uav_index,
)
from dessim.trace.schema import (
    ATTACHMENT_MEDIA_TYPES,
    ATTACHMENT_NOISE,
    ATTACHMENT_PLAN,
    ATTACHMENT_SCENARIO,
    CARRIER_FRAME,
    CARRIER_PHASES,
    EPOCH,
    EPOCH_NS,
    TOPIC_CARRIER_SCENE,
    TOPIC_CARRIER_STATUS,
    TOPIC_DONE_SCENE,
    TOPIC_EVENTS,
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
    log_time_ns,
    message_classes,
    to_nanoseconds,
    uav_frame,
    uav_status_topic,
)

_LEVELS = {"depleted": Log.WARNING, "lost": Log.WARNING, "fault": Log.WARNING, "end": Log.INFO}
_STATE_CODES = {state: code for code, state in enumerate(UAV_STATES)}
_PHASE_CODES = {phase: code for code, phase in enumerate(CARRIER_PHASES)}
_DEBUG_KINDS = frozenset({"leg", "turn", "accelerate", "cruise", "decelerate", "depart"})


def plan_metadata(plan: Plan, prediction: Prediction | None) -> dict[str, str]:
    """The ``plan`` metadata record: the planner and the plan file's JSON without its stats.

    The stats hold wall-clock figures (``planning_seconds``): left out so that the
    same run always gives the same bytes. The one place that builds the plan JSON.
    """
    return {"planner": plan.planner, "json": plan_json_text(plan, prediction)}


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
    if kind in MOVING_PHASES:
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
    if kind == "serving":
        return f"{event.entity} serves task {d['task']}"
    if kind == "returning":
        return f"{event.entity} flies back from task {d['task']}"
    if kind == "waiting":
        return f"{event.entity} waits over stop {d['stop']} to land"
    if kind == "landing":
        return f"{event.entity} lands on the carrier at stop {d['stop']}"
    if kind == "stowed":
        return f"{event.entity} stowed at stop {d['stop']} with {d['energy_left']:.1%} energy left"
    if kind == "lost":
        x, y, z = d["position"]
        return f"{event.entity} lost: ran dry at ({x:.2f}, {y:.2f}, {z:.2f}) (task {d['task']})"
    if kind == "fault":  # an operated run: launch_failure, uav_failure, carrier_breakdown, …
        x, y, z = d["position"]
        return f"FAULT {d['fault']}: {event.entity} at ({x:.2f}, {y:.2f}, {z:.2f})"
    if kind == "action":
        return f"policy: {d['action']} (at {d['decision']})"
    if kind == "end":
        verdict = "success" if d.get("success") else f"FAILED, UAVs {d.get('failed')} ran dry"
        return f"mission end: makespan {d.get('makespan', event.time):.3f} s, {verdict}"
    return f"{kind} {event.entity} {json.dumps(_json_safe(dict(d)), sort_keys=True)}"


def _json_safe(value: Any) -> Any:
    """``value`` with every non-finite float as a string (``"inf"``): strict JSON, which
    Foxglove parses (an instantaneous carrier's legs carry ``acceleration: inf``)."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(item) for item in value]
    return value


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


# --- /tf at the byte level --------------------------------------------------------------
# The most frequent piece of a trace is one UAV's pose in the sample's FrameTransforms
# (every UAV in the air or being unloaded, at every sample). Building it as a protobuf
# object (copy the fixed part, set the stamp and the translation) costs more than the
# rest of the sample; it is assembled from bytes instead: the parts that do not change
# (frame names, rotation) serialised once per flight, the stamp once per sample, the
# translation packed. The result is the protobuf wire format of foxglove.FrameTransforms
# (fields in their numbered order), decoded like any other (tests/trace/test_replay.py
# checks every /tf pose against the replay, bit for bit).


_TRANSFORMS_TAG = scene.length_tag(FrameTransforms, "transforms")
_STAMP_TAG = scene.length_tag(FrameTransform, "timestamp")
_TRANSLATION_TAG = scene.length_tag(FrameTransform, "translation")
#: x, y, z of a foxglove.Vector3 (fields 1–3, 64-bit doubles): tag, value, tag, value, …
_VECTOR = scene.XYZ
_VECTOR_TAGS = tuple(Vector3.DESCRIPTOR.fields_by_name[a].number << 3 | 1 for a in "xyz")
_TRANSLATION_HEAD = _TRANSLATION_TAG + scene.varint(_VECTOR.size)


def _frame_parts(child: str, heading: float) -> tuple[bytes, bytes]:
    """The fixed parts of ``world → child`` in wire format: (frame names, rotation field)."""
    names = FrameTransform(parent_frame_id=WORLD, child_frame_id=child).SerializeToString()
    rotation = FrameTransform(rotation=scene.yaw(heading)).SerializeToString()
    return names, rotation


def _pose_element(stamp: bytes, parts: tuple[bytes, bytes], position: Point3D) -> bytes:
    """One transform of a FrameTransforms message, as its ``transforms`` field's bytes."""
    x, y, z = position
    names, rotation = parts
    body = b"".join(
        (
            stamp,
            names,
            _TRANSLATION_HEAD,
            _VECTOR.pack(_VECTOR_TAGS[0], x, _VECTOR_TAGS[1], y, _VECTOR_TAGS[2], z),
            rotation,
        )
    )
    return _TRANSFORMS_TAG + scene.varint(len(body)) + body


#: Most samples a trace takes (the mission's predicted makespan × the rate).
MAX_SAMPLES = 1_000_000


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
        self.prediction = prediction
        self.period_ns = sampling_period_ns(rate)
        if prediction is not None and prediction.makespan * rate > MAX_SAMPLES:
            most = MAX_SAMPLES / prediction.makespan
            advice = f"use at most {most:.3g} Hz" if most >= MIN_RATE_HZ else "too long to trace"
            raise InputError(
                "rate",
                f"{rate:g} Hz over the predicted {prediction.makespan:.6g} s of the mission "
                f"is more than {MAX_SAMPLES:,} samples: {advice}",
            )
        from dessim.version import __version__

        self.path = Path(path)
        self.scenario = scenario
        self.plan = plan
        classes = message_classes()
        self._event_message = classes["Event"]
        self._uav_status = classes["UAVStatus"]
        self._fleet_status = classes["FleetStatus"]
        self._carrier_status = classes["CarrierStatus"]
        self._mission_progress = classes["MissionProgress"]
        # written to a temporary file beside ``path`` that replaces it on close():
        # an interrupted run leaves an existing trace untouched (dessim.files)
        self._exit = contextlib.ExitStack()
        self._stream: IO[bytes] = self._exit.enter_context(
            atomic_write(self.path, "wb", what="the trace")
        )
        self._closed = False
        try:
            self._mcap = McapWriter(self._stream, compression=CompressionType.ZSTD)
            self._mcap.start(profile="", library=f"dessim/{__version__}")
            self._schemas: dict[str, int] = {}
            self._channels: dict[str, int] = {}
            self._sequence: dict[int, int] = {}
            self._closed = False

            # the state, rebuilt from the events; what is drawn of it, built once and copied
            self._replay = Replay(scenario, plan.task_order, self.period_ns)
            uavs = self._replay.uavs
            # world → uav/N, but for the pose: its fixed parts in wire format (_set_frame)
            self._frames: list[tuple[bytes, bytes]] = [(b"", b"") for _ in uavs]
            self._start_points = [Point3() for _ in uavs]
            # the same launch points in wire format, for the flying paths (scene.point_field)
            self._start_fields = [b"" for _ in uavs]
            self._bodies: dict[int, tuple[str, SceneEntity]] = {}
            self._done = scene.FinishedDrawing()
            self._recent = scene.FinishedDrawing()
            self._drawn = False  # something finished was drawn since the last event sample
            # collect missions: the stop each task's UAV lands at (for its label)
            self._recovery: dict[int, int] = {}
            if scenario.mission == "collect":
                model = MissionModel(scenario, plan)
                pairs = zip(model.tasks, model.recover_stops, strict=True)
                self._recovery = {task: stop for task, stop in pairs if stop != NO_RECOVERY}
            self._detailed = len(uavs) <= scene.DETAILED_LABELS_UP_TO
            self._last_progress_ns = -1
            self._progress: Any = None  # the last progress message written
            self._keyframe_every = max(8, math.isqrt(max(1, len(uavs))))
            self._last_counts: tuple[int, ...] = ()
            self._scale = scene.marker_scale(scenario)

            self._write_metadata(seed, noise, rate, __version__, dict(run or {}))
            self._register_channels()
            # the frames first: world → carrier at the start pose, before anything drawn
            # in them, so that a viewer opening the trace finds the frame world at t = 0
            first = FrameTransforms()
            start_x, start_y = scenario.carrier.start
            heading = scenario.carrier.heading
            _add_transform(first, scene.stamp(0), CARRIER_FRAME, start_x, start_y, 0.0, heading)
            self._write(TOPIC_TF, first, 0)
            self._write(TOPIC_STATIC, scene.static_scene(scenario, plan.stops, self._scale, 0), 0)
            self._write_carrier_scene(0)
            # the finished flights start empty: every scene topic has a message at t = 0
            for topic, entity in ((TOPIC_DONE_SCENE, "done"), (TOPIC_RECENT_SCENE, "recent")):
                empty = scene.finished_update(0, entity, self._done, self._scale)
                self._write_bytes(topic, empty, 0)
            for track in uavs:
                self._write_uav_status(0, track)
            self._write_fleet(0, uavs)
        except BaseException as error:
            self.abort(error)
            raise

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
            (TOPIC_RANGE_SCENE, SceneUpdate),
            (TOPIC_TF, FrameTransforms),
            (TOPIC_CARRIER_STATUS, self._carrier_status),
            (TOPIC_PROGRESS, self._mission_progress),
            (TOPIC_FLEET, self._fleet_status),
            (TOPIC_LOG, Log),
            (TOPIC_EVENTS, self._event_message),
        ):
            self._channel(topic, message_class)
        self._status_channels = [
            self._channel(uav_status_topic(track.uav), self._uav_status)
            for track in self._replay.uavs
        ]
        self._status = [
            self._uav_status(uav=track.uav, task=track.task) for track in self._replay.uavs
        ]
        self._status_ns = [-1 for _ in self._replay.uavs]  # each UAV's last status, ns
        self._fleet = self._fleet_status()
        self._fleet_channel = self._channels[TOPIC_FLEET]

    def _write(self, topic: str, message: Any, ns: int) -> None:
        self._write_bytes(topic, message.SerializeToString(), ns)

    def _write_bytes(self, topic: str, data: bytes, ns: int) -> None:
        channel = self._channels[topic]
        sequence = self._sequence[channel]
        self._sequence[channel] = sequence + 1
        time = log_time_ns(ns)
        self._mcap.add_message(
            channel_id=channel, log_time=time, data=data, publish_time=time, sequence=sequence
        )

    def _write_metadata(
        self, seed: int, noise: NoiseSpec, rate: float, version: str, run: dict[str, str]
    ) -> None:
        scenario_yaml = yaml.safe_dump(
            scenario_to_mapping(self.scenario), sort_keys=False, default_flow_style=None
        )
        plan = plan_metadata(self.plan, self.prediction)
        noise_yaml = yaml.safe_dump(noise.to_dict(), sort_keys=True, default_flow_style=None)
        self._mcap.add_metadata("scenario", {"name": self.scenario.name, "yaml": scenario_yaml})
        self._mcap.add_metadata("plan", plan)
        # the same files as attachments, so that viewers list them and `dessim trace
        # extract` gets them back: a trace is a complete, replayable record
        for name, text in (
            (ATTACHMENT_SCENARIO, scenario_yaml),
            (ATTACHMENT_PLAN, plan["json"]),
            (ATTACHMENT_NOISE, noise_yaml),
        ):
            self._mcap.add_attachment(
                create_time=0,
                log_time=EPOCH_NS,
                name=name,
                media_type=ATTACHMENT_MEDIA_TYPES[name],
                data=text.encode("utf-8"),
            )
        self._mcap.add_metadata(
            "run",
            {
                "planner": self.plan.planner,
                "seed": str(seed),
                "noise": json.dumps(noise.to_dict(), sort_keys=True),
                "rate_hz": repr(float(rate)),
                "dessim_version": version,
                "epoch": EPOCH,
                "epoch_ns": str(EPOCH_NS),
                "frame": f"{WORLD}: x, y metres on the ground, z up",
                **{str(key): str(value) for key, value in run.items()},
            },
        )

    # --- messages ------------------------------------------------------------------------

    def _write_carrier_scene(self, ns: int) -> None:
        aboard = self._replay.aboard
        self._write(TOPIC_CARRIER_SCENE, scene.carrier_scene(aboard, self._scale, ns), ns)

    def _write_uav_status(self, ns: int, track: UAVTrack) -> None:
        """The UAV's status now: one message object per UAV, updated and serialised.

        The most frequent message of a trace (every flying UAV at every sample), so it
        skips the generic path: the same bytes as a message built afresh.
        """
        message = self._status[track.uav]
        if message.state != track.state:
            message.state = track.state
            message.state_code = UAV_STATES.index(track.state)
        time = log_time_ns(ns)
        stamp = message.timestamp
        stamp.seconds, stamp.nanos = divmod(time, 1_000_000_000)
        message.energy = track.energy
        message.x, message.y, message.z = track.position
        channel = self._status_channels[track.uav]
        self._status_ns[track.uav] = ns
        sequence = self._sequence[channel]
        self._sequence[channel] = sequence + 1
        self._mcap.add_message(channel, time, message.SerializeToString(), time, sequence)

    def _write_fleet(self, ns: int, tracks: Iterable[UAVTrack]) -> None:
        """One ``/uav/fleet`` message: the status of every UAV of ``tracks`` (in that order).

        The battery plots' topic: every UAV in the air at every sample, in one message
        (one ``add_message`` per sample instead of one per flying UAV; the per-UAV
        topics are written at state changes only). One message object, cleared and
        refilled: the same bytes as a message built afresh.
        """
        message = self._fleet
        uavs = message.uavs
        del uavs[:]
        codes = _STATE_CODES
        for track in tracks:
            entry = uavs.add()
            entry.uav = track.uav
            entry.state_code = codes[track.state]
            entry.energy = track.energy
        if not uavs:
            return
        time = log_time_ns(ns)
        stamp = message.timestamp
        stamp.seconds, stamp.nanos = divmod(time, 1_000_000_000)
        channel = self._fleet_channel
        sequence = self._sequence[channel]
        self._sequence[channel] = sequence + 1
        self._mcap.add_message(channel, time, message.SerializeToString(), time, sequence)

    def _body(self, track: UAVTrack) -> SceneEntity:
        """The UAV's marker in its own frame, for its current state (built once per state)."""
        cached = self._bodies.get(track.uav)
        if cached is None or cached[0] != track.state:
            body = scene.uav_body(
                track.uav,
                track.task,
                track.state,
                self._scale,
                stop=self._recovery.get(track.task),
                detailed=self._detailed,
            )
            cached = self._bodies[track.uav] = (track.state, body)
        return cached[1]

    def _write_finished(self, ns: int) -> None:
        """Publish finished flights so that the latest message of each topic is complete.

        Viewers show only the newest message of a topic after a seek, so ``/scene/done``
        holds every flight finished up to its last keyframe and ``/scene/recent`` every
        one since: a keyframe every ~√m finishes keeps the total O(m^1.5), not O(m²).
        """
        if self._recent.count >= self._keyframe_every:
            self._done.extend(self._recent)
            self._recent = scene.FinishedDrawing()
            done = scene.finished_update(ns, "done", self._done, self._scale)
            self._write_bytes(TOPIC_DONE_SCENE, done, ns)
        recent = scene.finished_update(ns, "recent", self._recent, self._scale)
        self._write_bytes(TOPIC_RECENT_SCENE, recent, ns)

    def _write_progress(self, ns: int) -> None:
        """The counts of UAVs by state, when they change: as steps, not ramps.

        A Plot joins its points by straight lines, and neither viewer's Plot has a step
        option, so each change is preceded by the previous counts again 1 ns before it.
        """
        c = self._replay.counts
        counts = tuple(c.values())
        if counts == self._last_counts:
            return
        if self._last_counts and self._last_progress_ns < ns - 1:
            self._write_bytes(TOPIC_PROGRESS, self._progress_bytes(ns - 1), ns - 1)
        self._last_counts = counts
        self._last_progress_ns = ns
        self._progress = self._progress_message(ns)
        self._write(TOPIC_PROGRESS, self._progress, ns)

    def _progress_bytes(self, ns: int) -> bytes:
        """The last progress message again, stamped ``ns``."""
        message = self._progress
        stamp = message.timestamp
        stamp.seconds, stamp.nanos = divmod(log_time_ns(ns), 1_000_000_000)
        data: bytes = message.SerializeToString()
        return data

    def _progress_message(self, ns: int) -> Any:
        c = self._replay.counts
        return self._mission_progress(
            timestamp=scene.stamp(ns),
            carried=c["carried"],
            unloading=c["unloading"],
            flying=c["flying"],
            arrived=c["arrived"],
            depleted=c["depleted"],
            serving=c["serving"],
            returning=c["returning"],
            waiting=c["waiting"],
            landing=c["landing"],
            stowed=c["stowed"],
            lost=c["lost"],
        )

    def _write_sample(self, sample: Sample) -> None:
        """Write the state at one sample: the carrier and every live UAV, plus what changed."""
        ns = sample.ns
        stamp = scene.stamp(ns)
        x, y, heading, speed = sample.carrier
        if sample.carrier_status:
            self._write(
                TOPIC_CARRIER_STATUS,
                self._carrier_status(
                    timestamp=stamp,
                    x=x,
                    y=y,
                    heading=heading,
                    speed=speed,
                    phase=sample.phase,
                    leg=sample.leg,
                    phase_code=_PHASE_CODES[sample.phase],
                ),
                ns,
            )
        # one FrameTransforms per sample holding the carrier and every live UAV, so that
        # the newest /tf message alone places everything that is still moving; the
        # UAVs' poses assembled in wire format (_pose_element)
        transforms = FrameTransforms()
        _add_transform(transforms, stamp, CARRIER_FRAME, x, y, 0.0, heading)
        stamp_bytes = stamp.SerializeToString()
        stamp_field = _STAMP_TAG + scene.varint(len(stamp_bytes)) + stamp_bytes
        frames = self._frames
        data = b"".join(
            [transforms.SerializeToString()]
            + [_pose_element(stamp_field, frames[t.uav], t.position) for t in sample.live]
        )
        self._write_bytes(TOPIC_TF, data, ns)
        if sample.flying or sample.finished:
            # the flown part of every flight in progress, one line list for all
            starts = self._start_fields
            flights = [(starts[t.uav], t.position) for t in sample.flying]
            paths = scene.flying_paths_update(stamp, flights, self._scale)
            self._write_bytes(TOPIC_PATH_SCENE, paths, ns)
        if not sample.at_event:
            # every UAV in the air at the sampling rate, in one fleet message: the
            # battery plots are curves
            self._write_fleet(ns, sample.airborne)
        else:
            uavs = self._replay.uavs
            airborne = {track.uav for track in sample.airborne}
            self._write_fleet(ns, (uavs[uav] for uav in sorted(airborne.union(sample.changed))))
            # the per-UAV topics (state rows) at state changes only
            for uav in sorted(sample.changed):
                self._write_uav_status(ns, uavs[uav])
            if sample.changed:
                active = self._replay.active
                bodies = (self._body(active[uav]) for uav in sorted(active))
                self._write(TOPIC_UAV_SCENE, scene.uav_bodies(ns, bodies), ns)
            self._write_progress(ns)
            if sample.finished or self._drawn:
                self._write_finished(ns)
                self._drawn = False

    # --- events ----------------------------------------------------------------------------

    def _set_start(self, track: UAVTrack) -> None:
        """The flight now starting (launch, or the way back) starts at ``track.start``."""
        self._start_points[track.uav] = scene.point(track.start)
        self._start_fields[track.uav] = scene.point_field(track.start)

    def _set_frame(self, track: UAVTrack) -> None:
        """Fix the parts of the UAV's ``world → uav/N`` transform that do not change."""
        self._frames[track.uav] = _frame_parts(uav_frame(track.uav), track.heading)

    def _draw_event(self, event: Event, ns: int) -> None:
        """What an event (just applied to the replay) changes in the drawing, and its log lines."""
        d = event.data
        kind = event.kind
        uavs = self._replay.uavs
        while len(self._frames) < len(uavs):  # a spare UAV took the pad (dessim.simulation)
            track = uavs[len(self._frames)]
            self._frames.append((b"", b""))
            self._start_points.append(Point3())
            self._start_fields.append(b"")
            self._status_channels.append(
                self._channel(uav_status_topic(track.uav), self._uav_status)
            )
            self._status.append(self._uav_status(uav=track.uav, task=max(track.task, 0)))
            self._status_ns.append(-1)
        if kind == "unload":
            for uav in d["uavs"]:
                self._set_frame(uavs[uav])
            self._write_carrier_scene(ns)
        elif kind == "arrive":  # the range circle of the stop the carrier is at
            update = scene.range_scene(d["position"], self.scenario.uav.range, ns)
            self._write(TOPIC_RANGE_SCENE, update, ns)
        elif kind == "depart":
            self._write(TOPIC_RANGE_SCENE, scene.range_scene(None, 0.0, ns), ns)
        elif kind == "launch":
            track = uavs[uav_index(event.entity)]
            self._status[track.uav].task = track.task  # a spare learns its task at launch
            self._set_start(track)
            self._set_frame(track)
        elif kind in ("arrival", "depleted", "lost"):
            track = uavs[uav_index(event.entity)]
            self._drawn = True
            self._recent.add(
                scene.finished_flight(
                    track.uav,
                    track.task,
                    self._start_points[track.uav],
                    track.position,
                    kind == "arrival",
                    self._scale,
                )
            )
        elif kind == "serving":  # collect: at the task, the flight out is over
            track = uavs[uav_index(event.entity)]
            self._drawn = True
            self._recent.add(
                scene.outbound_leg(track.uav, self._start_points[track.uav], track.position)
            )
        elif kind == "returning":  # collect: served (the task turns green), the way back starts
            track = uavs[uav_index(event.entity)]
            self._drawn = True
            self._recent.add(scene.served_task(track.uav, track.start, self._scale))
            self._set_start(track)
            self._set_frame(track)
        elif kind == "waiting":  # collect: back over the recovery stop
            track = uavs[uav_index(event.entity)]
            self._drawn = True
            self._recent.add(
                scene.return_leg(track.uav, self._start_points[track.uav], track.position)
            )
        elif kind == "stowed":  # collect: back aboard, the carrier's count goes up
            self._write_carrier_scene(ns)
        stamp = scene.stamp(ns)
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
            self._event_message(
                timestamp=stamp,
                time=event.time,
                kind=kind,
                entity=event.entity,
                data_json=json.dumps(_json_safe(dict(d)), sort_keys=True, allow_nan=False),
            ),
            ns,
        )

    def observe(self, event: Event) -> None:
        """Record one event (called by the SimPy model, in time order)."""
        if self._closed:
            raise RuntimeError("the trace is closed")
        ns = to_nanoseconds(event.time)
        for sample in self._replay.advance(ns):
            self._write_sample(sample)
        self._replay.apply(event, ns)
        self._draw_event(event, ns)

    def close(self, outcome: Outcome) -> None:
        """Write the last sample, the outcome metadata and the MCAP summary; close the file."""
        if self._closed:
            return
        last = -1
        for sample in self._replay.finish():
            self._write_sample(sample)
            last = sample.ns
        if last >= 0:
            # every UAV's final state again at the end, so that the state rows draw it as
            # a bar to the mission's end rather than a label at its last change
            for track in self._replay.uavs:
                if self._status_ns[track.uav] < last:
                    self._write_uav_status(last, track)
        self._mcap.add_metadata(
            "outcome",
            {
                "makespan": repr(outcome.makespan),
                "success": str(outcome.success).lower(),
                "failed_uavs": str(outcome.failed_uavs),
                "json": json.dumps(outcome.to_dict(), sort_keys=True),
            },
        )
        try:
            self._mcap.finish()  # type: ignore[no-untyped-call]
        except BaseException as error:
            self.abort(error)
            raise
        self._closed = True
        self._exit.close()

    def abort(self, error: BaseException | None = None) -> None:
        """Drop the partial trace: the temporary file goes, an existing file at ``path`` stays."""
        if self._closed:
            return
        self._closed = True
        failure = error if error is not None else RuntimeError("trace aborted")
        self._exit.__exit__(type(failure), failure, failure.__traceback__)
