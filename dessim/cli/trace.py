"""``dessim trace info | events | render``: inspect an MCAP trace without a viewer.

All three read the file back with the ``mcap`` reader (:mod:`dessim.trace.reader`);
times are printed in seconds from the mission start, the trace's epoch.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

#: Longest metadata value printed in full by ``trace info`` (longer ones: first line).
_SHORT_VALUE = 80


def _short(value: str, full: bool) -> str:
    if full or (len(value) <= _SHORT_VALUE and "\n" not in value):
        return value
    first = value.splitlines()[0] if value else ""
    return f"{first[:_SHORT_VALUE]}… ({len(value)} characters; --full shows all)"


def run_info(args: argparse.Namespace) -> int:
    from dessim.trace.reader import read_info

    info = read_info(args.trace)
    print(f"{info.path}: MCAP written by {info.library or 'an unknown library'}")
    print(
        f"time span: {info.start_ns / 1e9:.3f} s – {info.end_ns / 1e9:.3f} s "
        f"({info.duration:.3f} s; epoch = mission start), {info.message_count} messages"
    )
    channels = sorted(info.channels, key=lambda c: c.topic)
    uav_topics = [c for c in channels if c.topic.startswith("/uav/")]
    shown = [c for c in channels if not c.topic.startswith("/uav/")]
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


def register(subparsers: Any) -> None:
    trace = subparsers.add_parser("trace", help="inspect an MCAP trace (info, events, render)")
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

    render = commands.add_parser("render", help="a top view of the mission (PNG or GIF)")
    render.add_argument("trace", metavar="RUN.mcap")
    render.add_argument(
        "-o", "--output", required=True, metavar="mission.png|.gif", help="picture to write"
    )
    render.add_argument("--frames", type=int, default=60, help="GIF frames (default 60)")
    render.add_argument("--dpi", type=int, default=120, help="resolution (default 120)")
    render.set_defaults(handler=run_render)
