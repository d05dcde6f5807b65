"""MCAP traces of simulated missions, for Foxglove and Lichtblick, and reading them back.

A trace is the event stream of one mission written as an MCAP file, with the
motion between events rebuilt and sampled (simulation seconds; log times are
integer nanoseconds from the mission start; metres in the fixed frame
``world``; radians). The package has one module per concern:

- :mod:`dessim.trace.schema`: topic names, frames, the epoch and the small
  ``dessim.*`` protobuf schemas (built on first use);
- :mod:`dessim.trace.replay`: the one replay of the event log into carrier and
  UAV states over time, and when they are sampled (pure Python);
- :mod:`dessim.trace.scene`: the 3D panel's Foxglove ``SceneUpdate`` markers;
- :mod:`dessim.trace.writer`: :class:`TraceWriter`, an observer of the SimPy model;
- :mod:`dessim.trace.reader`: ``read_info``, ``iter_messages``, ``read_metadata``,
  ``read_events`` (needs no part of the writer);
- :mod:`dessim.trace.render`: the top view as PNG or GIF, from a trace file.
- :mod:`dessim.trace.layout`: a Foxglove/Lichtblick layout fitted to a trace.

Importing this package is cheap: the public names below are loaded from their
module on first access, so protobuf, mcap, pandas and matplotlib are imported
only by what needs them. docs/traces.md describes the topics.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dessim.lazy import lazy_exports

if TYPE_CHECKING:
    from dessim.trace.layout import layout_path_for, mission_layout, trace_layout, write_layout
    from dessim.trace.reader import (
        EVENT_COLUMNS,
        AttachmentSummary,
        ChannelSummary,
        DecodedMessage,
        TraceAttachment,
        TraceInfo,
        iter_messages,
        read_attachments,
        read_events,
        read_info,
        read_metadata,
    )
    from dessim.trace.render import (
        RENDER_SUFFIXES,
        TraceData,
        load_trace,
        plot_mission,
        render_trace,
    )
    from dessim.trace.replay import Flight, Replay, Sample, leg_from_event
    from dessim.trace.schema import (
        CARRIER_FRAME,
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
        TOPIC_RECENT_SCENE,
        TOPIC_STATIC,
        TOPIC_TF,
        TOPIC_UAV_SCENE,
        UAV_STATES,
        WORLD,
        fleet_energy_path,
        to_nanoseconds,
        uav_frame,
        uav_status_topic,
    )
    from dessim.trace.writer import TraceWriter, describe_event

#: Public name → the module that defines it.
_EXPORTS: dict[str, str] = {
    **dict.fromkeys(
        (
            "CARRIER_FRAME",
            "EPOCH",
            "EPOCH_NS",
            "TOPIC_CARRIER_SCENE",
            "TOPIC_CARRIER_STATUS",
            "TOPIC_DONE_SCENE",
            "TOPIC_EVENTS",
            "TOPIC_FLEET",
            "TOPIC_LOG",
            "TOPIC_PATH_SCENE",
            "TOPIC_PROGRESS",
            "TOPIC_RECENT_SCENE",
            "TOPIC_STATIC",
            "TOPIC_TF",
            "TOPIC_UAV_SCENE",
            "UAV_STATES",
            "WORLD",
            "fleet_energy_path",
            "to_nanoseconds",
            "uav_frame",
            "uav_status_topic",
        ),
        ".schema",
    ),
    **dict.fromkeys(("Flight", "Replay", "Sample", "leg_from_event"), ".replay"),
    **dict.fromkeys(("TraceWriter", "describe_event"), ".writer"),
    **dict.fromkeys(
        ("layout_path_for", "mission_layout", "trace_layout", "write_layout"), ".layout"
    ),
    **dict.fromkeys(
        (
            "EVENT_COLUMNS",
            "AttachmentSummary",
            "ChannelSummary",
            "DecodedMessage",
            "TraceAttachment",
            "TraceInfo",
            "iter_messages",
            "read_attachments",
            "read_events",
            "read_info",
            "read_metadata",
        ),
        ".reader",
    ),
    **dict.fromkeys(
        ("RENDER_SUFFIXES", "TraceData", "load_trace", "plot_mission", "render_trace"), ".render"
    ),
}

__all__ = [
    "CARRIER_FRAME",
    "EPOCH",
    "EPOCH_NS",
    "EVENT_COLUMNS",
    "RENDER_SUFFIXES",
    "TOPIC_CARRIER_SCENE",
    "TOPIC_CARRIER_STATUS",
    "TOPIC_DONE_SCENE",
    "TOPIC_EVENTS",
    "TOPIC_FLEET",
    "TOPIC_LOG",
    "TOPIC_PATH_SCENE",
    "TOPIC_PROGRESS",
    "TOPIC_RECENT_SCENE",
    "TOPIC_STATIC",
    "TOPIC_TF",
    "TOPIC_UAV_SCENE",
    "UAV_STATES",
    "WORLD",
    "AttachmentSummary",
    "ChannelSummary",
    "DecodedMessage",
    "Flight",
    "Replay",
    "Sample",
    "TraceAttachment",
    "TraceData",
    "TraceInfo",
    "TraceWriter",
    "describe_event",
    "fleet_energy_path",
    "iter_messages",
    "layout_path_for",
    "leg_from_event",
    "load_trace",
    "mission_layout",
    "plot_mission",
    "read_attachments",
    "read_events",
    "read_info",
    "read_metadata",
    "render_trace",
    "to_nanoseconds",
    "trace_layout",
    "uav_frame",
    "uav_status_topic",
    "write_layout",
]  # the names of _EXPORTS, spelled out for the linters


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
