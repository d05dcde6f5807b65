"""Compare two sets of golden outputs: how far the numbers moved, and whether plans kept
their structure.

``python -m tests.golden.compare OLD NEW`` (two ``expected`` folders) prints, for a
regeneration commit, the largest relative change of a makespan or position in the
plans and simulations, the largest absolute change of any other number, and every
plan whose structure changed (another number of stops, another order, other tasks at
a stop), with both makespans.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

WALL_CLOCK = ("planning_seconds",)


def _numbers(data: Any, path: str = "") -> dict[str, float]:
    found: dict[str, float] = {}
    if isinstance(data, dict):
        for key, value in data.items():
            if key not in WALL_CLOCK:
                found.update(_numbers(value, f"{path}.{key}"))
    elif isinstance(data, list):
        for index, value in enumerate(data):
            found.update(_numbers(value, f"{path}[{index}]"))
    elif isinstance(data, int | float) and not isinstance(data, bool):
        found[path] = float(data)
    return found


def _relative(old: float, new: float) -> float:
    if old == new:
        return 0.0
    scale = max(abs(old), abs(new))
    return abs(new - old) / scale if scale > 0 and math.isfinite(scale) else math.inf


def _structure(plan: dict[str, Any]) -> list[tuple[tuple[int, ...], tuple[int, ...]]]:
    return [(tuple(s["tasks"]), tuple(s.get("recover", ()))) for s in plan["stops"]]


#: The numbers whose relative change a regeneration reports (others, such as a charge
#: left near zero, have no meaningful relative change; their absolute change is shown).
MEASURED = ("makespan", "position")


def compare(old: Path, new: Path) -> tuple[float, str, float, str, list[str]]:
    """(largest relative change of a makespan or position, where, largest absolute change
    of any other number, where, plans whose structure changed)."""
    worst, where = 0.0, ""
    worst_other, where_other = 0.0, ""
    changed = []
    for path in sorted(old.rglob("*.json")):
        other = new / path.relative_to(old)
        if not other.exists() or path.name.endswith(".layout.json"):
            continue
        a, b = json.loads(path.read_text()), json.loads(other.read_text())
        numbers_a, numbers_b = _numbers(a), _numbers(b)
        for key in numbers_a.keys() & numbers_b.keys():
            name = f"{path.relative_to(old)}{key}"
            if any(word in key for word in MEASURED):
                change = _relative(numbers_a[key], numbers_b[key])
                if change > worst:
                    worst, where = change, name
            elif abs(numbers_b[key] - numbers_a[key]) > worst_other:
                worst_other, where_other = abs(numbers_b[key] - numbers_a[key]), name
        if path.parent.name == "plans" and _structure(a) != _structure(b):
            changed.append(
                f"{path.stem}: makespan {a['predicted']['makespan']} → {b['predicted']['makespan']}"
            )
    return worst, where, worst_other, where_other, changed


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    worst, where, other, where_other, changed = compare(Path(args[0]), Path(args[1]))
    print(f"largest relative change of a makespan or position: {worst:.3g} ({where or 'none'})")
    print(f"largest absolute change of any other number: {other:.3g} ({where_other or 'none'})")
    print("plans with another structure: " + ("; ".join(changed) if changed else "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
