"""Helpers of the trace tests: write a trace through the SimPy model, read every message back.

Every trace is a real file, read with ``mcap.reader`` and the
``mcap-protobuf-support`` decoder (the path ``dessim trace`` uses).
"""

from __future__ import annotations

import dataclasses
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from dessim.noise import NO_NOISE, FactorDistribution, NoiseSpec, draw_factors
from dessim.plan import Plan
from dessim.scenario import Scenario, load_scenario
from dessim.simulation import Outcome, simulate
from dessim.trace import TraceWriter
from dessim.trace.schema import EPOCH_NS
from planners import make_plan
from tests.helpers import FIG7


@dataclasses.dataclass
class Read:
    """Every message of a trace, decoded, grouped by topic: (log ns, publish ns, message).

    Times are ns from the mission start: the trace's log times less its epoch
    (``EPOCH_NS``, checked to be the ``run`` metadata's ``epoch_ns``).
    """

    schemas: dict[str, str]
    messages: dict[str, list[tuple[int, int, Any]]]
    metadata: dict[str, dict[str, str]]
    library: str

    def times(self, topic: str) -> list[int]:
        return [log for log, _, _ in self.messages[topic]]


def read_all(path: Path) -> Read:
    """Read a trace whole with the real mcap reader, checking each schema on the way."""
    schemas: dict[str, str] = {}
    messages: dict[str, list[tuple[int, int, Any]]] = defaultdict(list)
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            assert schema is not None and schema.encoding == "protobuf"
            assert decoded.DESCRIPTOR.full_name == schema.name
            schemas[channel.topic] = schema.name
            messages[channel.topic].append(
                (message.log_time - EPOCH_NS, message.publish_time - EPOCH_NS, decoded)
            )
        metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
        assert metadata["run"]["epoch_ns"] == str(EPOCH_NS)
        library = reader.get_header().library
    return Read(schemas, dict(messages), metadata, library)


def write(
    path: Path,
    scenario: Scenario,
    plan: Plan,
    *,
    noise: NoiseSpec = NO_NOISE,
    seed: int = 0,
    rate: float = 10.0,
) -> Outcome:
    """Simulate ``plan`` with a trace observer writing ``path``; the outcome."""
    factors = (
        None
        if noise == NO_NOISE
        else draw_factors(noise, np.random.default_rng(seed), scenario.task_count)
    )
    writer = TraceWriter(path, scenario, plan, seed=seed, noise=noise, rate=rate)
    outcome = simulate(scenario, plan, factors, [writer.observe])
    writer.close(outcome)
    return outcome


def endurance_failure() -> tuple[Scenario, Plan, NoiseSpec]:
    """Fig. 7 under the endurance battery with UAVs 20 % slower: the flights run dry."""
    scenario = load_scenario(FIG7, ["uav.battery=endurance"])
    plan = make_plan(scenario, "nearest", {}).plan
    slow = NoiseSpec(uav_speed=FactorDistribution("fixed", value=0.8))
    return scenario, plan, slow


def stamp_ns(message: Any) -> int:
    """A message's header timestamp in ns from the mission start (the epoch taken off)."""
    return int(message.timestamp.seconds) * 1_000_000_000 + int(message.timestamp.nanos) - EPOCH_NS
