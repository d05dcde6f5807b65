"""``dessim study`` and ``dessim report``: a thin command line over the :mod:`studies` package.

A study runs planners × sweep cells × replications and writes its results
directory (runs, summary, plots, report); see docs/studies.md.
"""

from __future__ import annotations

import argparse
from typing import Any


def run_study_command(args: argparse.Namespace) -> int:
    from studies import load_study, run_study

    spec = load_study(args.study)
    run_study(
        spec,
        out=args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        force=args.force,
        allow_remote=args.allow_remote,
    )
    return 0


def run_report_command(args: argparse.Namespace) -> int:
    from studies import rebuild_report

    path = rebuild_report(args.directory, workers=args.workers)
    print(f"report written to {path}")
    return 0


def register(subparsers: Any) -> None:
    study = subparsers.add_parser(
        "study", help="run a Monte-Carlo study (planners × sweep × replications)"
    )
    study.add_argument("study", metavar="STUDY.yaml", help="study file (see docs/studies.md)")
    study.add_argument("--out", metavar="DIR", help="results directory (default results/NAME)")
    study.add_argument(
        "--workers", type=int, metavar="N", help="local worker processes (default: all cores)"
    )
    study.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask scheduler, e.g. tcp://HOST:8786 (overrides executor: in the file)",
    )
    study.add_argument(
        "--allow-remote",
        action="store_true",
        help="use the Dask scheduler the study file names (executor: tcp://...); its results "
        "are unpickled, so only for a scheduler you trust (see docs/studies.md)",
    )
    study.add_argument("--resume", action="store_true", help="continue an interrupted study in DIR")
    study.add_argument(
        "--force",
        action="store_true",
        help="start over: delete the files dessim wrote in DIR (its manifest lists them)",
    )
    study.set_defaults(handler=run_study_command)

    report = subparsers.add_parser("report", help="rebuild a study's report from its stored runs")
    report.add_argument("directory", metavar="DIR", help="a study's results directory")
    report.add_argument(
        "--workers", type=int, metavar="N", help="processes drawing plan plots (default: all cores)"
    )
    report.set_defaults(handler=run_report_command)
