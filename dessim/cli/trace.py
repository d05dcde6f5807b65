"""``dessim trace info | events | render | layout | extract``: a trace without a viewer.

All read the file back with the ``mcap`` reader (:mod:`dessim.trace.reader`);
times are printed in seconds from the mission start. ``layout`` writes a
Foxglove/Lichtblick layout fitted to the trace (:mod:`dessim.trace.layout`);
``extract`` writes the scenario, plan and noise files embedded in the trace as
attachments, from which ``dessim simulate`` replays the same trace.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from dessim.cli import declare_paths

#: Longest metadata value printed in full by ``trace info`` (longer ones: first line).
_SHORT_VALUE = 80


def _short(value: str, full: bool) -> str:
    if full or (len(value) <= _SHORT_VALUE and "\n" not in value):
        return value
    first = value.splitlines()[0] if value else ""
    return f"{first[:_SHORT_VALUE]}… ({len(value)} characters; --full shows all)"


def run_info(args: argparse.Namespace) -> int:
    from dessim.trace.reader import read_info
    from dessim.trace.schema import is_uav_status_topic

    info = read_info(args.trace)
    print(f"{info.path}: MCAP written by {info.library or 'an unknown library'}")
    print(
        f"time span: {info.start:.3f} s – {info.end:.3f} s from the mission start "
        f"({info.duration:.3f} s), {info.message_count} messages"
    )
    if info.epoch_ns:
        from datetime import UTC, datetime

        start = datetime.fromtimestamp(info.epoch_ns // 1_000_000_000, tz=UTC)
        print(f"mission start at log time {info.epoch_ns} ns ({start:%Y-%m-%d %H:%M:%S} UTC)")
    channels = sorted(info.channels, key=lambda c: c.topic)
    uav_topics = [c for c in channels if is_uav_status_topic(c.topic)]
    shown = [c for c in channels if not is_uav_status_topic(c.topic)]
    if args.all_topics:
        shown, uav_topics = channels, []
    width = max((len(c.topic) for c in shown), default=5)
    print(f"{'topic':<{width}}  {'schema':<24} {'messages':>9}")
    for channel in shown:
        print(f"{channel.topic:<{width}}  {channel.schema:<24} {channel.messages:>9}")
    if uav_topics:
        schemas = sorted({c.schema for c in uav_topics})
        print(
            f"{'/uav/N/status':<{width}}  {', '.join(schemas):<24} "
            f"{sum(c.messages for c in uav_topics):>9}  ({len(uav_topics)} topics, one per UAV; "
            f"--all-topics lists them)"
        )
    for attachment in info.attachments:
        print(f"attachment {attachment.name} ({attachment.media_type}, {attachment.size:,} bytes)")
    for name, record in info.metadata.items():
        print(f"metadata {name}:")
        for key, value in record.items():
            print(f"  {key}: {_short(value, args.full)}")
    return 0


def run_events(args: argparse.Namespace) -> int:
    import pandas as pd

    from dessim.trace.reader import read_events

    events = read_events(args.trace)
    if args.kind:
        events = events[events["kind"].isin(args.kind)]
    if args.csv:
        from dessim.files import atomic_write

        with atomic_write(args.csv, "w", what="the table") as stream:
            events.to_csv(stream, index=False)
        print(f"{len(events)} events written to {args.csv}", file=sys.stderr)
        return 0
    with pd.option_context("display.max_rows", None, "display.width", 200):
        table = events.drop(columns=["data"]) if not args.data else events
        print(table.to_string(index=False, float_format=lambda v: f"{v:.3f}"))
    return 0


def run_render(args: argparse.Namespace) -> int:
    from dessim.trace.render import render_trace

    path = render_trace(args.trace, args.output, frames=args.frames, dpi=args.dpi)
    print(f"picture written to {path}")
    return 0


def run_layout(args: argparse.Namespace) -> int:
    from dessim.trace.layout import write_layout

    path = write_layout(args.trace, args.output)
    print(f"layout written to {path}")
    return 0


def run_extract(args: argparse.Namespace) -> int:
    from dessim.errors import InputError
    from dessim.files import atomic_write
    from dessim.trace.reader import read_attachments
    from dessim.trace.schema import ATTACHMENT_NOISE, ATTACHMENT_PLAN, ATTACHMENT_SCENARIO

    wanted = [
        (name, out)
        for name, out in (
            (ATTACHMENT_SCENARIO, args.scenario),
            (ATTACHMENT_PLAN, args.plan),
            (ATTACHMENT_NOISE, args.noise),
        )
        if out
    ]
    if not wanted:
        raise InputError("trace extract", "name at least one of --scenario, --plan, --noise")
    attachments = read_attachments(args.trace)
    for name, out in wanted:
        attachment = attachments.get(name)
        if attachment is None:
            raise InputError(args.trace, f"the trace has no attachment {name!r}")
        with atomic_write(out, "wb", what="the file") as stream:
            stream.write(attachment.data)
        print(f"{name} written to {out}")
    return 0


def register(subparsers: Any) -> None:
    trace = subparsers.add_parser(
        "trace", help="inspect an MCAP trace (info, events, render, layout, extract)"
    )
    commands = trace.add_subparsers(dest="trace_command", metavar="COMMAND")
    commands.required = True

    info = commands.add_parser("info", help="topics, message counts, time span and metadata")
    info.add_argument("trace", metavar="RUN.mcap")
    info.add_argument("--full", action="store_true", help="print long metadata values in full")
    info.add_argument(
        "--all-topics", action="store_true", help="list every per-UAV topic separately"
    )
    info.set_defaults(handler=run_info)

    events = commands.add_parser("events", help="the event log as a table")
    events.add_argument("trace", metavar="RUN.mcap")
    events.add_argument("--csv", metavar="OUT.csv", help="write the table as CSV instead")
    events.add_argument(
        "--kind", action="append", default=[], metavar="KIND", help="only events of this kind"
    )
    events.add_argument("--data", action="store_true", help="include the data column (JSON)")
    events.set_defaults(handler=run_events)
    declare_paths(events, ["trace"], ["csv"])

    render = commands.add_parser("render", help="a top view of the mission (PNG or GIF)")
    render.add_argument("trace", metavar="RUN.mcap")
    render.add_argument(
        "-o", "--output", required=True, metavar="mission.png|.gif", help="picture to write"
    )
    render.add_argument("--frames", type=int, default=60, help="GIF frames (default 60)")
    render.add_argument("--dpi", type=int, default=120, help="resolution (default 120)")
    render.set_defaults(handler=run_render)
    declare_paths(render, ["trace"], ["output"])

    layout = commands.add_parser(
        "layout", help="a Foxglove/Lichtblick layout fitted to the trace (JSON)"
    )
    layout.add_argument("trace", metavar="RUN.mcap")
    layout.add_argument(
        "-o", "--output", required=True, metavar="layout.json", help="layout file to write"
    )
    layout.set_defaults(handler=run_layout)
    declare_paths(layout, ["trace"], ["output"])

    extract = commands.add_parser(
        "extract", help="write the scenario, plan and noise files embedded in the trace"
    )
    extract.add_argument("trace", metavar="RUN.mcap")
    extract.add_argument("--scenario", metavar="SCENARIO.yaml", help="write the scenario here")
    extract.add_argument("--plan", metavar="PLAN.json", help="write the plan here")
    extract.add_argument("--noise", metavar="NOISE.yaml", help="write the noise file here")
    extract.set_defaults(handler=run_extract)
    declare_paths(extract, ["trace"], ["scenario", "plan", "noise"])
