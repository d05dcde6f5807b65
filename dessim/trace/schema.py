"""What a dessim trace holds: topic names, frames, the time epoch and the ``dessim.*`` schemas.

Positions are metres in the fixed frame ``world`` (x, y on the ground, z up);
headings radians. Times: the simulation works in seconds from the mission
start, and :func:`to_nanoseconds` turns them into integer nanoseconds
``round(t · 1e9)``; a message's log time, publish time and header timestamp are
those nanoseconds plus the fixed epoch :data:`EPOCH_NS` (the mission starts at
2000-01-01 00:00:00 UTC, so a viewer's UTC time of day reads the time since the
start; :func:`log_time_ns`), never wall-clock time.

Panels draw Foxglove's well-known protobuf schemas (``foxglove.SceneUpdate``,
``foxglove.FrameTransform``, ``foxglove.Log``); plots, state panels and the
event table read five small ``dessim.*`` protobuf schemas with numeric fields,
defined here in the file ``dessim/trace.proto``. Their classes are built on
first use (:func:`message_classes`), in protobuf's default descriptor pool:
importing this module loads no protobuf at all. docs/traces.md lists the topics.
"""

from __future__ import annotations

import functools
from typing import Any

#: The fixed frame and the child frames of the transform tree.
WORLD = "world"
CARRIER_FRAME = "carrier"

TOPIC_STATIC = "/scene/static"
TOPIC_CARRIER_SCENE = "/scene/carrier"
TOPIC_UAV_SCENE = "/scene/uavs"
TOPIC_PATH_SCENE = "/scene/paths"
TOPIC_DONE_SCENE = "/scene/done"
TOPIC_RECENT_SCENE = "/scene/recent"
TOPIC_RANGE_SCENE = "/scene/range"
TOPIC_TF = "/tf"
TOPIC_CARRIER_STATUS = "/carrier/status"
TOPIC_PROGRESS = "/mission/progress"
TOPIC_LOG = "/log"
TOPIC_EVENTS = "/events"
#: Every UAV in the air at a sample, in one ``dessim.FleetStatus`` (the battery plots).
TOPIC_FLEET = "/uav/fleet"

#: The log time of the mission start, t = 0: 2000-01-01T00:00:00Z in ns from the Unix
#: epoch. A fixed date (never the wall clock), so traces stay byte-identical, and at
#: midnight UTC, so that a viewer's UTC time of day is the time since the mission start.
EPOCH_NS = 946_684_800_000_000_000
EPOCH_ISO = "2000-01-01T00:00:00Z"

#: Written into the ``run`` metadata record (with ``epoch_ns``).
EPOCH = f"mission start (t = 0 s) = {EPOCH_ISO}; log_time = {EPOCH_NS} + round(t * 1e9) ns"

#: The files a trace embeds as MCAP attachments (besides the metadata records), by name:
#: the scenario file, the plan file (without its wall-clock stats) and the noise file.
ATTACHMENT_SCENARIO = "scenario.yaml"
ATTACHMENT_PLAN = "plan.json"
ATTACHMENT_NOISE = "noise.yaml"
ATTACHMENT_MEDIA_TYPES: dict[str, str] = {
    ATTACHMENT_SCENARIO: "application/yaml",
    ATTACHMENT_PLAN: "application/json",
    ATTACHMENT_NOISE: "application/yaml",
}

#: UAV states (the state-transitions panel shows them; ``state_code`` is the index).
#: A deploy mission: carried → unloading → flying → arrived | depleted. A collect
#: mission: carried → unloading → flying → serving → returning → waiting (hovering at
#: its recovery stop, in the landing queue) → landing → stowed, or lost when the
#: battery runs dry on the way. The collect states come last, so that a deploy
#: mission's codes are 0–4 whatever missions exist.
UAV_STATES: tuple[str, ...] = (
    "carried",
    "unloading",
    "flying",
    "arrived",
    "depleted",
    "serving",
    "returning",
    "waiting",
    "landing",
    "stowed",
    "lost",
)
#: States of a UAV in the air (its battery drains), and those in which it moves.
AIRBORNE_STATES = frozenset({"flying", "serving", "returning", "waiting", "landing"})
MOVING_STATES = frozenset({"flying", "returning"})
#: States in which a UAV's flight is over.
FINAL_STATES = frozenset({"arrived", "depleted", "stowed", "lost"})

#: The carrier's phases (``CarrierStatus.phase``; ``phase_code`` is the index): at
#: rest before its first leg (idle), turning and driving (turn, accelerate, cruise,
#: decelerate), at a stop (stopped), unloading, in a collect mission waiting at a stop
#: for its UAVs to land (recovering), and after the mission's end (done).
CARRIER_PHASES: tuple[str, ...] = (
    "idle",
    "turn",
    "accelerate",
    "cruise",
    "decelerate",
    "stopped",
    "unloading",
    "recovering",
    "done",
)

#: The enums of the ``dessim.*`` schemas: (message, enum name, value names), the code
#: being the index. The state panels plot these fields: both viewers label an enum's
#: value with its name, and Lichtblick colours a number by its value (a string by a
#: hash of it, which gave different states one colour).
SCHEMA_ENUMS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("UAVStatus", "State", UAV_STATES),
    ("CarrierStatus", "Phase", CARRIER_PHASES),
)


def uav_frame(uav: int) -> str:
    """The transform frame of UAV ``uav`` (launch order, 0-based)."""
    return f"uav/{uav}"


def uav_status_topic(uav: int) -> str:
    """The ``dessim.UAVStatus`` topic of UAV ``uav``."""
    return f"/uav/{uav}/status"


def is_uav_status_topic(topic: str) -> bool:
    """Whether ``topic`` is a per-UAV ``/uav/N/status`` topic (not ``/uav/fleet``)."""
    parts = topic.split("/")
    return len(parts) == 4 and parts[1] == "uav" and parts[2].isdigit() and parts[3] == "status"


def fleet_energy_path(uav: int) -> str:
    """The message path of UAV ``uav``'s energy in the fleet topic (Foxglove/Lichtblick syntax).

    ``/uav/fleet.uavs[:]{uav==N}.energy``: the filter keeps the element of the array
    whose ``uav`` is N, so a Plot series is that UAV's battery alone; a sample that
    does not hold the UAV (it is not in the air) gives the series no point.
    """
    return f"{TOPIC_FLEET}.uavs[:]{{uav=={uav}}}.energy"


def to_nanoseconds(seconds: float) -> int:
    """Simulation seconds → integer nanoseconds from the mission start."""
    return round(seconds * 1e9)


def log_time_ns(ns: int) -> int:
    """The log time (ns from the Unix epoch) of ``ns`` nanoseconds after the mission start."""
    return EPOCH_NS + ns


#: Fraction of a full battery below which energies are rounded (float noise: 2.2e-16 → 0).
ENERGY_DIGITS = 9


def clean_energy(energy: float) -> float:
    """An energy for the plots: clamped to [0, 1], rounded to :data:`ENERGY_DIGITS` digits."""
    return min(1.0, max(0.0, round(energy, ENERGY_DIGITS)))


# --- the dessim.* protobuf schemas (numeric fields for Plot and state panels) ---------------

PROTO_FILE = "dessim/trace.proto"

#: Field names and types of each ``dessim.*`` message, numbered from 1 in this order.
#: A type ``repeated NAME`` is a repeated field of the message ``dessim.NAME``, a type
#: ``enum NAME`` a field of the message's own enum ``NAME`` (:data:`SCHEMA_ENUMS`).
SCHEMA_FIELDS: dict[str, tuple[tuple[str, str], ...]] = {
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
        ("state_code", "enum State"),
        ("energy", "double"),
        ("x", "double"),
        ("y", "double"),
        ("z", "double"),
    ),
    # one element of FleetStatus.uavs: a UAV in the air at one sample, what its battery
    # plot needs (the pose is in /tf; the task, state name and position are on the
    # per-UAV topic at every state change)
    "FleetUAV": (
        ("uav", "uint32"),
        ("state_code", "uint32"),
        ("energy", "double"),
    ),
    "FleetStatus": (
        ("timestamp", "timestamp"),
        ("uavs", "repeated FleetUAV"),
    ),
    "CarrierStatus": (
        ("timestamp", "timestamp"),
        ("x", "double"),
        ("y", "double"),
        ("heading", "double"),
        ("speed", "double"),
        ("phase", "string"),
        ("leg", "int32"),
        ("phase_code", "enum Phase"),
    ),
    "MissionProgress": (
        ("timestamp", "timestamp"),
        ("carried", "uint32"),
        ("unloading", "uint32"),
        ("flying", "uint32"),
        ("arrived", "uint32"),
        ("depleted", "uint32"),
        ("serving", "uint32"),
        ("returning", "uint32"),
        ("waiting", "uint32"),
        ("landing", "uint32"),
        ("stowed", "uint32"),
        ("lost", "uint32"),
    ),
}

#: Module attributes that name a message class (built on first access).
_CLASS_NAMES = {
    "EventMessage": "Event",
    "UAVStatus": "UAVStatus",
    "FleetStatus": "FleetStatus",
    "CarrierStatus": "CarrierStatus",
    "MissionProgress": "MissionProgress",
}


@functools.cache
def message_classes() -> dict[str, Any]:
    """The protobuf classes of the ``dessim.*`` schemas by message name, built on first call.

    The file is added to protobuf's default pool (once per process, or found there
    if it is already in), so that the classes, like Foxglove's, can be embedded in a
    trace with their dependency ``google/protobuf/timestamp.proto``.
    """
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

    field_type = descriptor_pb2.FieldDescriptorProto
    kinds = {
        "double": field_type.TYPE_DOUBLE,
        "string": field_type.TYPE_STRING,
        "uint32": field_type.TYPE_UINT32,
        "int32": field_type.TYPE_INT32,
    }
    pool = descriptor_pool.Default()
    try:
        pool.FindFileByName(PROTO_FILE)
    except KeyError:
        proto = descriptor_pb2.FileDescriptorProto(
            name=PROTO_FILE,
            package="dessim",
            syntax="proto3",
            dependency=[timestamp_pb2.DESCRIPTOR.name],
        )
        enums = {message: (enum, values) for message, enum, values in SCHEMA_ENUMS}
        for name, schema_fields in SCHEMA_FIELDS.items():
            message = proto.message_type.add(name=name)
            if name in enums:
                enum, values = enums[name]
                nested = message.enum_type.add(name=enum)
                for code, value in enumerate(values):
                    nested.value.add(name=value, number=code)
            for number, (field_name, kind) in enumerate(schema_fields, start=1):
                entry = message.field.add(
                    name=field_name, number=number, label=field_type.LABEL_OPTIONAL
                )
                if kind == "timestamp":
                    entry.type = field_type.TYPE_MESSAGE
                    entry.type_name = ".google.protobuf.Timestamp"
                elif kind.startswith("repeated "):
                    entry.label = field_type.LABEL_REPEATED
                    entry.type = field_type.TYPE_MESSAGE
                    entry.type_name = f".dessim.{kind.split()[1]}"
                elif kind.startswith("enum "):
                    entry.type = field_type.TYPE_ENUM
                    entry.type_name = f".dessim.{name}.{kind.split()[1]}"
                else:
                    entry.type = kinds[kind]
        pool.Add(proto)
    return {
        name: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"dessim.{name}"))
        for name in SCHEMA_FIELDS
    }


def __getattr__(name: str) -> Any:
    """``EventMessage``, ``UAVStatus``, ``FleetStatus``, ``CarrierStatus``, ``MissionProgress``.

    Built on first use.
    """
    message = _CLASS_NAMES.get(name)
    if message is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return message_classes()[message]
