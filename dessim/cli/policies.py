"""``dessim policies``: the policies a simulation or a study can run (docs/policies.md)."""

from __future__ import annotations

import argparse
from typing import Any


def run_policies(args: argparse.Namespace) -> int:
    from policies import registry

    for name, policy in registry().items():
        print(f"{name:10} {policy.description}")
    return 0


def register(subparsers: Any) -> None:
    lister = subparsers.add_parser(
        "policies", help="list the policies (what the carrier does when things go wrong)"
    )
    lister.set_defaults(handler=run_policies)
