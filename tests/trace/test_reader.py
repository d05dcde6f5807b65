"""Reading traces back: summary, messages, metadata, the event table, and damaged files.

A file that cannot be read is an :class:`InputError` naming it with a reason
(the command line exits 2), whatever the damage.
"""

from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

import pytest

from dessim.errors import InputError
from dessim.simulation import Outcome
from dessim.trace import TOPIC_EVENTS, TOPIC_TF
from dessim.trace.reader import (
    EVENT_COLUMNS,
    iter_messages,
    read_events,
    read_info,
    read_metadata,
)
from dessim.trace.schema import EPOCH_NS
from tests.trace.traces import Read


def test_info_counts_every_message(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    path, _, read = fig7_trace
    info = read_info(path)
    assert info.path == str(path) and info.library == read.library
    counts = {c.topic: c.messages for c in info.channels}
    assert counts == {topic: len(rows) for topic, rows in read.messages.items()} | {
        topic: 0 for topic in counts if topic not in read.messages
    }
    assert info.message_count == sum(len(rows) for rows in read.messages.values())
    assert {c.topic: c.schema for c in info.channels if c.topic in read.schemas} == read.schemas
    assert {c.encoding for c in info.channels} == {"protobuf"}
    assert info.metadata == read.metadata
    assert info.duration == (info.end_ns - info.start_ns) / 1e9


def test_messages_and_metadata(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    path, _, read = fig7_trace
    tf = list(iter_messages(path, [TOPIC_TF]))
    assert {m.topic for m in tf} == {TOPIC_TF}
    assert [m.log_time_ns - EPOCH_NS for m in tf] == read.times(TOPIC_TF)
    assert all(m.schema == "foxglove.FrameTransforms" for m in tf)
    # each read decodes with classes of its own: compare the bytes
    assert [m.message.SerializeToString() for m in tf] == [
        message.SerializeToString() for _, _, message in read.messages[TOPIC_TF]
    ]
    every = list(iter_messages(path))
    times = [m.log_time_ns for m in every]
    assert times == sorted(times)
    assert len(every) == sum(len(rows) for rows in read.messages.values())
    assert read_metadata(path) == read.metadata


def test_event_table(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    path, outcome, _ = fig7_trace
    events = read_events(path)
    assert tuple(events.columns) == EVENT_COLUMNS
    assert list(events["time"]) == [e.time for e in outcome.events]
    assert [str(t) for t in events[["uav", "task", "stop"]].dtypes] == ["Int64"] * 3
    arrivals = events[events["kind"] == "arrival"]
    assert sorted(arrivals["uav"]) == [u.uav for u in outcome.uavs]


def _check_error(error: InputError, path: Path) -> None:
    assert error.source == str(path)
    # a reason is given (protobuf's own may hold "()", as in "invalid name: empty part ()")
    assert error.problem and not error.problem.endswith(" ()"), error.problem


def test_not_mcap_files(tmp_path: Path) -> None:
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    text = tmp_path / "notes.mcap"
    text.write_text("not an mcap file\n")
    for path in (empty, text, tmp_path / "missing.mcap", tmp_path):
        for read in (read_info, read_metadata, read_events):
            with pytest.raises(InputError) as caught:
                read(path)
            _check_error(caught.value, path)


def test_no_events_is_not_a_dessim_trace(tmp_path: Path) -> None:
    from mcap.writer import Writer

    path = tmp_path / "other.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        writer.finish()  # type: ignore[no-untyped-call]
    assert read_info(path).message_count == 0
    with pytest.raises(InputError, match="no messages on /events") as caught:
        read_events(path)
    _check_error(caught.value, path)


def test_any_damage_is_an_input_error(
    fig7_trace: tuple[Path, Outcome, Read], tmp_path: Path
) -> None:
    """Truncations, overwritten bytes, flipped bits: read or an InputError, nothing else."""
    data = fig7_trace[0].read_bytes()
    rng = random.Random(0)
    path = tmp_path / "damaged.mcap"
    failures = 0
    for trial in range(90):
        damaged = bytearray(data)
        if trial % 3 == 0:
            damaged = damaged[: rng.randrange(8, len(data))]
        elif trial % 3 == 1:
            at = rng.randrange(8, len(data) - 16)
            damaged[at : at + 8] = bytes(rng.randrange(256) for _ in range(8))
        else:
            damaged[rng.randrange(8, len(data))] ^= 0xFF
        path.write_bytes(bytes(damaged))
        for read in (read_info, read_metadata, read_events):
            try:
                read(path)
            except InputError as error:
                _check_error(error, path)
                failures += 1
    assert failures > 90


def test_reading_needs_no_writer(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    """The reader imports neither the writer nor the scene and registers no dessim schema."""
    code = (
        "import sys\n"
        "from google.protobuf import descriptor_pool\n"
        "from dessim.trace.reader import read_events\n"
        f"read_events({str(fig7_trace[0])!r})\n"
        "loaded = sorted(m for m in sys.modules if m.startswith('dessim.trace'))\n"
        "try:\n"
        "    descriptor_pool.Default().FindFileByName('dessim/trace.proto')\n"
        "    registered = True\n"
        "except KeyError:\n"
        "    registered = False\n"
        "print(loaded, registered)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.split() == [
        "['dessim.trace',",
        "'dessim.trace.reader',",
        "'dessim.trace.schema']",
        "False",
    ]


def test_events_topic_is_read(fig7_trace: tuple[Path, Outcome, Read]) -> None:
    path, outcome, read = fig7_trace
    decoded = list(iter_messages(path, [TOPIC_EVENTS]))
    assert [m.message.kind for m in decoded] == [e.kind for e in outcome.events]
    assert [m.message.SerializeToString() for m in decoded] == [
        message.SerializeToString() for _, _, message in read.messages[TOPIC_EVENTS]
    ]
