"""Instantaneous carrier motion: ``acceleration`` and ``turn_rate`` set to infinity.

Legs run at constant v_max (d / v_max), turns take no time, no formula gives NaN, and
the closed form, the batch engine and the SimPy model agree to 1e-9 s; the lower bound
stays below the makespan; ``.inf``/``inf``/``1e9`` are accepted by ``--set``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.batch import evaluate_block
from dessim.cli import main
from dessim.kinematics import carrier_leg, drive_time, turn_time
from dessim.noise import FactorBlock
from dessim.plan import Plan, Stop
from dessim.scenario import Scenario, load_scenario
from dessim.schedule import evaluate
from dessim.simulation import simulate
from planners.bounds import lower_bound
from tests.strategies import plans, scenarios

INF = math.inf


def test_a_leg_at_infinite_acceleration_cruises_at_v_max() -> None:
    leg = carrier_leg((0.0, 0.0), (30.0, 40.0), 0.0, 5.0, INF, 2.0)
    assert leg.drive_time == pytest.approx(10.0, abs=1e-12)
    assert (leg.accelerate_time, leg.decelerate_time, leg.peak_speed) == (0.0, 0.0, 5.0)
    assert leg.turn_time == pytest.approx(math.atan2(40.0, 30.0) / 2.0)
    for t in (0.0, 1e-9, 5.0, 10.0):
        assert leg.distance_driven(t) == pytest.approx(5.0 * t)
        assert not math.isnan(leg.speed(t))
    assert leg.position(5.0) == pytest.approx((15.0, 20.0))
    assert drive_time(50.0, 5.0, INF) == 10.0


def test_a_turn_at_infinite_rate_takes_no_time() -> None:
    leg = carrier_leg((0.0, 0.0), (0.0, -10.0), math.pi / 2, 2.0, 1.0, INF)
    assert leg.turn_time == 0.0 and turn_time(0.0, 3.0, INF) == 0.0
    assert leg.heading_at(0.0) == leg.heading
    assert leg.drive_time == pytest.approx(drive_time(10.0, 2.0, 1.0))


@st.composite
def instantaneous(draw: st.DrawFn) -> tuple[Scenario, Plan]:
    scenario = draw(scenarios())
    which = draw(st.sampled_from(["acceleration", "turn_rate", "both"]))
    carrier = scenario.carrier
    if which in ("acceleration", "both"):
        carrier = dataclasses.replace(carrier, acceleration=INF)
    if which in ("turn_rate", "both"):
        carrier = dataclasses.replace(carrier, turn_rate=INF)
    carrier = dataclasses.replace(carrier, return_to_start=draw(st.booleans()))
    scenario = dataclasses.replace(scenario, carrier=carrier)
    return scenario, draw(plans(scenario))


@settings(max_examples=40, deadline=None)
@given(case=instantaneous())
def test_three_engines_agree_with_infinite_rates(case: tuple[Scenario, Plan]) -> None:
    scenario, plan = case
    closed = evaluate(scenario, plan)
    simulated = simulate(scenario, plan)
    m = scenario.task_count
    ones = np.ones((1, m))
    block = FactorBlock(ones, ones, ones, None, np.ones(1))
    batch = evaluate_block(scenario, plan, block)
    assert math.isfinite(closed.makespan)
    assert simulated.makespan == pytest.approx(closed.makespan, abs=1e-9)
    assert float(batch.makespan[0]) == pytest.approx(closed.makespan, abs=1e-9)
    for a, b in zip(simulated.uavs, closed.uavs, strict=True):
        assert a.launch == pytest.approx(b.launch, abs=1e-9)
    if closed.success:  # the bound holds for every plan that serves its tasks
        assert lower_bound(scenario) <= closed.makespan + 1e-9


def test_a_straight_plan_takes_distance_over_v_max(tmp_path: Path) -> None:
    scenario = Scenario(
        "line",
        dataclasses.replace(
            load_scenario(_write(tmp_path)).carrier, acceleration=INF, turn_rate=INF
        ),
        load_scenario(_write(tmp_path)).uav,
        ((10.0, 0.0, 0.0), (10.0, 10.0, 0.0)),
    )
    plan = Plan("line", "manual", (Stop((10.0, 0.0), (0,)), Stop((10.0, 10.0), (1,))))
    assert evaluate(scenario, plan).makespan == pytest.approx(20.0 / 2.0 + 0.0, abs=1e-9)


def _write(tmp_path: Path, acceleration: str = "1.0") -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(
        "carrier: {start: [0, 0], max_speed: 2.0, acceleration: "
        f"{acceleration}, turn_rate: 1.0, unload_time: 0}}\n"
        "uav: {speed: 1.0e5, range: 1.0}\ntasks: [[10, 0, 0], [10, 10, 0]]\n"
    )
    return path


@pytest.mark.parametrize("spelling", ["1e9", ".inf", "inf", ".Inf", "1.0e+9"])
def test_set_accepts_number_spellings(tmp_path: Path, spelling: str) -> None:
    out = tmp_path / "p.json"
    args = ["plan", str(_write(tmp_path)), "--set", f"carrier.acceleration={spelling}"]
    assert main([*args, "--set", f"carrier.turn_rate={spelling}", "-o", str(out)]) == 0
    assert out.is_file()


def test_scenario_file_reads_inf(tmp_path: Path) -> None:
    assert load_scenario(_write(tmp_path, ".inf")).carrier.acceleration == INF


@pytest.mark.parametrize("bad", ["-inf", ".nan", "1e13", "0"])
def test_bad_rates_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], bad: str
) -> None:
    args = ["plan", str(_write(tmp_path)), "--set", f"carrier.acceleration={bad}"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "carrier.acceleration" in err[0]


def test_trace_of_an_instantaneous_carrier_is_strict_json(tmp_path: Path) -> None:
    from mcap.reader import make_reader

    trace = tmp_path / "run.mcap"
    path = _write(tmp_path, ".inf")
    assert main(["simulate", str(path), "--planner", "tsp", "--trace", str(trace)]) == 0
    with trace.open("rb") as handle:
        for _, channel, message in make_reader(handle).iter_messages():
            assert b"Infinity" not in message.data, channel.topic
