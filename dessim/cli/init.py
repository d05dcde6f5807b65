"""``dessim init DIR``: a project folder with the paper's scenarios and the study configs.

Writes ``DIR/configs/*.yaml``, ``DIR/configs/foxglove-layout.json`` and
``DIR/data/scenarios/*.yaml``, so that ``dessim study DIR/configs/dmax_sweep.yaml``
runs outside the repository. Existing files are left alone (exit 2) unless
``--force`` is given.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from dessim.errors import InputError


def run_init(args: argparse.Namespace) -> int:
    from dessim.resources import example_files, write_examples

    root = Path(args.directory)
    if not args.force:
        existing = [root / name for name in example_files() if (root / name).exists()]
        if existing:
            more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
            raise InputError(str(existing[0]), f"already exists{more}; add --force to overwrite")
    written = write_examples(root, force=True)
    for path in written:
        print(path)
    print(
        f"{len(written)} files written; try: dessim study {root / 'configs' / 'dmax_sweep.yaml'}",
        file=sys.stderr,
    )
    return 0


def register(subparsers: Any) -> None:
    init = subparsers.add_parser(
        "init", help="write the paper's scenarios and the study configs into a new folder"
    )
    init.add_argument("directory", metavar="DIR", help="project folder (created if missing)")
    init.add_argument("--force", action="store_true", help="overwrite files that exist")
    init.set_defaults(handler=run_init)
