"""Helpers shared by the tests: paths into the repository and small hand-checkable scenarios."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path
from typing import Any

import yaml

from dessim.scenario import CarrierSpec, Scenario, UAVSpec

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "data" / "scenarios"
FIG3 = SCENARIOS / "paper_fig3.yaml"
FIG7 = SCENARIOS / "paper_fig7.yaml"


def make_scenario(
    tasks: list[tuple[float, float, float]],
    *,
    start: tuple[float, float] = (0.0, 0.0),
    heading: float = 0.0,
    max_speed: float = 10.0,
    acceleration: float = 5.0,
    turn_rate: float = 2.0,
    unload_time: float = 1.0,
    unload: str = "per_stop",
    speed: float = 2.0,
    range_: float = 30.0,
    battery: str = "distance",
    return_to_start: bool = False,
) -> Scenario:
    """A scenario with the paper's Fig. 3 rates unless told otherwise."""
    carrier = CarrierSpec(
        start=start,
        heading=heading,
        max_speed=max_speed,
        acceleration=acceleration,
        turn_rate=turn_rate,
        unload_time=unload_time,
        unload=unload,  # type: ignore[arg-type]
        uavs=len(tasks),
        return_to_start=return_to_start,
    )
    uav = UAVSpec(speed=speed, range=range_, battery=battery)  # type: ignore[arg-type]
    return Scenario("test", carrier, uav, tuple(tasks))


def fig7_with(**changes: object) -> dict[str, Any]:
    """The Fig. 7 scenario as a mapping with changes at ``a__b`` paths (None deletes)."""
    return scenario_with(FIG7, **changes)


def scenario_with(path: Path, **changes: object) -> dict[str, Any]:
    """A scenario file as a mapping with changes at ``a__b`` paths (None deletes)."""
    data: dict[str, Any] = json.loads(json.dumps(yaml.safe_load(path.read_text())))
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        node = data
        for part in parents:
            node = node[part]
        if value is None:
            del node[last]
        else:
            node[last] = value
    return data


def assert_refused(status: int, err: str, *fragments: str) -> None:
    """A CLI refusal as we promise it: exit code 2, one line on stderr naming every
    fragment, no traceback."""
    assert status == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def entries(top: Path, skip: Path | None = None) -> dict[str, tuple[int, str]]:
    """Every entry below ``top`` (but the folder ``skip``), links not followed: its mode
    and the SHA-256 of its bytes (of the link's text for a link; empty for others)."""
    found: dict[str, tuple[int, str]] = {}
    for folder, folders, names in os.walk(top, followlinks=False):
        folders[:] = [f for f in folders if Path(folder, f) != skip]
        for name in (*names, *folders):
            path = Path(folder, name)
            status = os.lstat(path)
            if stat.S_ISLNK(status.st_mode):
                content = os.readlink(path).encode()
            elif stat.S_ISREG(status.st_mode):
                content = path.read_bytes()
            else:
                content = b""
            found[path.relative_to(top).as_posix()] = (
                status.st_mode,
                hashlib.sha256(content).hexdigest(),
            )
    return found


def write_mcap(
    path: Path,
    attachments: tuple[tuple[str, bytes], ...] = (),
    metadata: dict[str, dict[str, str]] | None = None,
    library: str = "test",
) -> Path:
    """A minimal MCAP file with these attachments (name, bytes) and metadata records."""
    from mcap.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library=library)
        for name, data in attachments:
            writer.add_attachment(
                create_time=0, log_time=0, name=name, media_type="text/yaml", data=data
            )
        for name, record in (metadata or {}).items():
            writer.add_metadata(name, record)
        writer.finish()
    return path
