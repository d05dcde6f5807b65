"""Reading dessim MCAP traces back: summary, metadata, decoded messages and the event log.

Everything goes through the ``mcap`` reader with the ``mcap-protobuf-support``
decoder, the same path the tests use, so what ``dessim trace info`` reports is
what a viewer gets. Times in the results are seconds from the mission start
unless a name ends in ``_ns``: those are log times, nanoseconds from the Unix
epoch, and the mission starts at the trace's ``epoch_ns`` (the ``run`` metadata;
:data:`dessim.trace.schema.EPOCH_NS`, or 0 in traces written before it).
Attachments (the scenario, plan and noise files) are listed by
:func:`read_info` and read whole by :func:`read_attachments`.

A file that cannot be read (missing, not MCAP, truncated, a damaged chunk or
message) raises :class:`dessim.errors.InputError` naming the file and saying why.
The schemas come from the file itself: reading needs no part of the writer.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import zstandard
from google.protobuf.message import DecodeError
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import McapReader, make_reader
from mcap.writer import MCAP0_MAGIC
from mcap_protobuf.decoder import DecoderFactory

from dessim.errors import InputError
from dessim.plan import Plan, plan_from_dict
from dessim.scenario import Scenario, parse_scenario_text
from dessim.trace.schema import TOPIC_EVENTS

EVENT_COLUMNS: tuple[str, ...] = ("time", "kind", "entity", "uav", "task", "stop", "data")


@dataclass(frozen=True)
class ChannelSummary:
    """One topic of a trace: its schema and how many messages it holds."""

    topic: str
    schema: str
    encoding: str
    messages: int


@dataclass(frozen=True)
class AttachmentSummary:
    """One attachment of a trace: its name, media type and size in bytes."""

    name: str
    media_type: str
    size: int


@dataclass(frozen=True)
class TraceInfo:
    """What ``dessim trace info`` prints: header, topics, message counts, span, metadata.

    ``start_ns`` and ``end_ns`` are log times (ns from the Unix epoch); ``epoch_ns`` is
    the log time of the mission start, so ``start`` and ``end`` are seconds from it.
    """

    path: str
    library: str
    profile: str
    channels: tuple[ChannelSummary, ...]
    message_count: int
    start_ns: int
    end_ns: int
    metadata: dict[str, dict[str, str]]
    attachments: tuple[AttachmentSummary, ...] = ()
    epoch_ns: int = 0

    @property
    def duration(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9

    @property
    def start(self) -> float:
        """The first message's time in seconds from the mission start."""
        return (self.start_ns - self.epoch_ns) / 1e9

    @property
    def end(self) -> float:
        """The last message's time in seconds from the mission start."""
        return (self.end_ns - self.epoch_ns) / 1e9


@dataclass(frozen=True)
class TraceAttachment:
    """An attachment read back whole: name, media type and bytes."""

    name: str
    media_type: str
    data: bytes


def epoch_of(path: str | Path, metadata: dict[str, dict[str, str]]) -> int:
    """The log time of a trace's mission start: ``run.epoch_ns``, 0 where it is absent."""
    text = metadata.get("run", {}).get("epoch_ns", "0")
    try:
        return int(text)
    except ValueError:
        raise InputError(
            str(path), f"run metadata: epoch_ns {text[:40]!r} is not an integer"
        ) from None


@dataclass(frozen=True)
class DecodedMessage:
    """One decoded message: its topic, schema name, log time (ns) and protobuf object."""

    topic: str
    schema: str
    log_time_ns: int
    publish_time_ns: int
    message: Any


def _open(path: str | Path) -> Any:
    path = Path(path)
    if not path.exists():
        raise InputError(str(path), "no such file")
    if path.is_dir():
        raise InputError(str(path), "is a directory, not an MCAP file")
    try:
        return path.open("rb")
    except OSError as error:
        raise InputError(str(path), f"cannot read: {error.strerror}") from None


#: What the mcap reader, its decompressors and the protobuf decoder raise on damaged bytes
#: (lz4 raises RuntimeError; a damaged length or string gives Overflow-, Type-, KeyError).
_DAMAGED: tuple[type[Exception], ...] = (
    McapError,
    DecodeError,
    zstandard.ZstdError,
    ValueError,
    EOFError,
    struct.error,
    KeyError,
    IndexError,
    TypeError,
    OverflowError,
    RuntimeError,
)


def _reason(error: Exception) -> str:
    """Why reading failed, never empty."""
    if isinstance(error, EndOfFile | EOFError):
        return "the file ends in the middle of a record (truncated?)"
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0]}" if text else type(error).__name__


def _damaged(path: str | Path, action: str, error: Exception) -> InputError:
    return InputError(str(path), f"damaged MCAP file: {action} failed ({_reason(error)})")


def _reader(stream: Any, path: str | Path) -> McapReader:
    if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
        raise InputError(str(path), "not an MCAP file (it does not start with the MCAP magic)")
    stream.seek(0)
    try:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        reader.get_header()
    except _DAMAGED as error:
        raise InputError(str(path), f"not an MCAP file ({_reason(error)})") from None
    return reader


def read_info(path: str | Path) -> TraceInfo:
    """Summarise a trace: topics with schemas and message counts, time span and metadata."""
    with _open(path) as stream:
        reader = _reader(stream, path)
        try:
            header = reader.get_header()
            summary = reader.get_summary()
            metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        except _DAMAGED as error:
            raise _damaged(path, "reading the summary", error) from None
    if summary is None or summary.statistics is None:
        raise InputError(str(path), "the MCAP file has no summary section (not written by dessim)")
    stats = summary.statistics
    schemas = {schema_id: schema.name for schema_id, schema in summary.schemas.items()}
    channels = tuple(
        ChannelSummary(
            topic=channel.topic,
            schema=schemas.get(channel.schema_id, "?") if channel.schema_id else "",
            encoding=channel.message_encoding,
            messages=stats.channel_message_counts.get(channel_id, 0),
        )
        for channel_id, channel in sorted(summary.channels.items())
    )
    attachments = tuple(
        AttachmentSummary(index.name, index.media_type, index.data_size)
        for index in summary.attachment_indexes
    )
    return TraceInfo(
        path=str(path),
        library=header.library,
        profile=header.profile,
        channels=channels,
        message_count=stats.message_count,
        start_ns=stats.message_start_time,
        end_ns=stats.message_end_time,
        metadata=metadata,
        attachments=attachments,
        epoch_ns=epoch_of(path, metadata),
    )


def iter_messages(
    path: str | Path, topics: Sequence[str] | None = None
) -> Iterator[DecodedMessage]:
    """Every message (or those of ``topics``), decoded with its schema, in log-time order."""
    with _open(path) as stream:
        reader = _reader(stream, path)
        try:
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=list(topics) if topics is not None else None
            ):
                yield DecodedMessage(
                    topic=channel.topic,
                    schema=schema.name if schema is not None else "",
                    log_time_ns=message.log_time,
                    publish_time_ns=message.publish_time,
                    message=decoded,
                )
        except _DAMAGED as error:
            raise _damaged(path, "reading the messages", error) from None


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """The metadata records of a trace by name (scenario, plan, run, outcome)."""
    with _open(path) as stream:
        reader = _reader(stream, path)
        try:
            return {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        except _DAMAGED as error:
            raise _damaged(path, "reading the metadata", error) from None


def read_attachments(path: str | Path) -> dict[str, TraceAttachment]:
    """Every attachment of a trace by name, its bytes read whole."""
    with _open(path) as stream:
        reader = _reader(stream, path)
        try:
            return {
                record.name: TraceAttachment(record.name, record.media_type, bytes(record.data))
                for record in reader.iter_attachments()
            }
        except _DAMAGED as error:
            raise _damaged(path, "reading the attachments", error) from None


def trace_scenario_plan(
    path: str | Path, metadata: dict[str, dict[str, str]] | None = None
) -> tuple[Scenario, Plan]:
    """The scenario and plan a trace was written for, from its metadata records."""
    if metadata is None:
        metadata = read_metadata(path)
    if "scenario" not in metadata or "plan" not in metadata:
        raise InputError(str(path), "not a dessim trace: no scenario/plan metadata records")
    try:
        scenario_text = metadata["scenario"]["yaml"]
    except KeyError:
        raise InputError(str(path), "scenario metadata: no scenario YAML") from None
    scenario = parse_scenario_text(scenario_text, f"{path}: scenario metadata")
    try:
        plan_data = json.loads(metadata["plan"]["json"])
    except (KeyError, ValueError) as error:
        raise InputError(str(path), f"plan metadata: no plan JSON ({error})") from None
    return scenario, plan_from_dict(plan_data, f"{path}: plan metadata")


def _optional_int(value: Any) -> Any:
    return int(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def read_events(path: str | Path) -> pd.DataFrame:
    """The mission's event log as a table, one row per event, in time order.

    Columns: ``time`` (s), ``kind``, ``entity``, ``uav``, ``task``, ``stop``
    (nullable integers where the event names them) and ``data`` (the event's
    fields as JSON).
    """
    rows: list[dict[str, Any]] = []
    for decoded in iter_messages(path, [TOPIC_EVENTS]):
        event = decoded.message
        try:
            data = json.loads(event.data_json) if event.data_json else {}
            entity = event.entity
            uav = int(entity.split("/")[1]) if entity.startswith("uav/") else None
        except (ValueError, IndexError) as error:
            raise _damaged(path, f"reading the event at {event.time} s", error) from None
        rows.append(
            {
                "time": event.time,
                "kind": event.kind,
                "entity": entity,
                "uav": uav,
                "task": _optional_int(data.get("task")),
                "stop": _optional_int(data.get("stop")),
                "data": event.data_json,
            }
        )
    if not rows:
        raise InputError(str(path), f"not a dessim trace: no messages on {TOPIC_EVENTS}")
    frame = pd.DataFrame(rows, columns=list(EVENT_COLUMNS))
    for column in ("uav", "task", "stop"):
        frame[column] = frame[column].astype("Int64")
    return frame
