"""The lean SimPy model: what it builds only when read, its cache, and its garbage.

A run without observers builds no event and no per-UAV result until they are read;
what it gives then equals, to the bit, what an observed run gives as it goes. A run
makes no reference cycles, which is what makes :func:`dessim.simulation.paused_gc`
safe. Speed itself is measured in ``benchmarks/simulation_cost.py``, not here.
"""

from __future__ import annotations

import gc
import itertools
import math
import types
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dessim.events import Event
from dessim.kinematics import carrier_leg, drive_phases_array
from dessim.mission import MODEL_CACHE_SIZE, MissionModel, mission_model
from dessim.noise import Factors
from dessim.plan import Plan, Stop
from dessim.simulation import paused_gc, simulate
from tests.helpers import make_scenario
from tests.strategies import factors, plans, scenarios

TASKS = [(3.0, 4.0, 2.0), (3.5, 4.5, 1.0), (20.0, -5.0, 3.0), (21.0, -4.0, 0.0)]


def _plan() -> Plan:
    return Plan("test", "manual", (Stop((3.0, 3.0), (0, 1)), Stop((19.0, -5.0), (3, 2))))


def _as_data(events: tuple[Event, ...] | list[Event]) -> list[tuple[float, str, str, Any]]:
    return [(e.time, e.kind, e.entity, dict(e.data)) for e in events]


@settings(max_examples=80, deadline=None)
@given(data=st.data())
def test_an_unobserved_run_gives_what_an_observed_run_gives(data: st.DataObject) -> None:
    scenario = data.draw(scenarios())
    plan = data.draw(plans(scenario))
    draws = data.draw(st.none() | factors(scenario.task_count))
    seen: list[Event] = []
    observed = simulate(scenario, plan, draws, [seen.append])
    quiet = simulate(scenario, plan, draws)
    assert "uavs" not in vars(quiet) and "raw_events" not in vars(quiet)  # nothing built yet
    assert quiet.failed_uavs == observed.failed_uavs
    assert (quiet.makespan, quiet.carrier_distance, quiet.success) == (
        observed.makespan,
        observed.carrier_distance,
        observed.success,
    )
    assert quiet.uavs == observed.uavs
    assert quiet.to_dict() == observed.to_dict()
    # The event log of the quiet run is a replay: the same events as the observer saw.
    assert _as_data(quiet.events) == _as_data(observed.events) == _as_data(seen)


def test_an_unobserved_run_records_nothing() -> None:
    scenario = make_scenario(TASKS, unload="per_uav")
    outcome = simulate(scenario, _plan())
    run = vars(outcome)["_run"]
    assert run.log == [] and not run.recording
    assert [e.kind for e in outcome.events][:2] == ["start", "leg"]  # replayed on demand
    assert run.log == []  # the replay is a run of its own


@pytest.mark.parametrize("unload", ["per_stop", "per_uav"])
@pytest.mark.parametrize("home", [False, True])
def test_the_timed_phases_are_those_of_the_leg_events(unload: str, home: bool) -> None:
    """The carrier's timeouts come from drive_phases_array, the leg events from the
    closed form's LegProfile: each phase event lasts until the next carrier event."""
    scenario = make_scenario(TASKS, unload=unload, return_to_start=home, unload_time=0.0)
    rng = np.random.default_rng(4)
    draws = Factors(rng.uniform(0.5, 1.5, 4), rng.uniform(0.5, 1.5, 4), rng.uniform(0.5, 1.5, 4))
    carrier = [e for e in simulate(scenario, _plan(), draws).events if e.entity == "carrier"]
    phases = ("turn", "accelerate", "cruise", "decelerate")
    checked = 0
    for event, following in itertools.pairwise(carrier):
        if event.kind in phases:
            assert following.time == event.time + event.data["duration"]
            checked += 1
    assert checked >= 4


@settings(max_examples=200, deadline=None)
@given(
    distance=st.lists(st.one_of(st.just(0.0), st.floats(1e-6, 1e4)), min_size=1, max_size=8),
    speed=st.floats(0.1, 50.0),
    acceleration=st.floats(0.1, 20.0),
    factor=st.floats(0.5, 1.5),
)
def test_drive_phases_of_many_legs_are_carrier_legs_phases(
    distance: list[float], speed: float, acceleration: float, factor: float
) -> None:
    speeds = np.full(len(distance), speed * factor)
    ramp, cruise = drive_phases_array(np.array(distance), speeds, acceleration)
    for d, r, c in zip(distance, ramp.tolist(), cruise.tolist(), strict=True):
        leg = carrier_leg((0.0, 0.0), (d, 0.0), 0.0, speed * factor, acceleration, 1.0)
        assert (r, c, r) == (leg.accelerate_time, leg.cruise_time, leg.decelerate_time)


def test_a_model_is_prepared_once_per_scenario_and_plan() -> None:
    scenario, plan = make_scenario(TASKS), _plan()
    model = mission_model(scenario, plan)
    assert mission_model(scenario, plan) is model
    equal_plan = Plan(plan.scenario, plan.planner, plan.stops)  # equal, but another object
    assert mission_model(scenario, equal_plan) is not model
    for _ in range(MODEL_CACHE_SIZE):
        mission_model(scenario, Plan(plan.scenario, plan.planner, plan.stops))
    assert mission_model(scenario, plan) is not model  # the oldest entry went first
    assert isinstance(model, MissionModel)


def _ours(obj: object) -> bool:
    """Whether ``obj`` belongs to the model or to SimPy (its type, or its code)."""
    if type(obj).__module__.split(".")[0] in ("dessim", "simpy"):
        return True
    code = None
    if isinstance(obj, types.FrameType):
        code = obj.f_code
    elif isinstance(obj, types.GeneratorType):
        code = obj.gi_code
    elif isinstance(obj, types.FunctionType | types.MethodType):
        code = getattr(obj, "__code__", None) or getattr(obj.__func__, "__code__", None)  # type: ignore[union-attr]
    name = "" if code is None else code.co_filename.replace("\\", "/")
    return "/dessim/" in name or "/simpy/" in name


def _cyclic_garbage(work: Callable[[], object]) -> list[object]:
    """The model's and SimPy's objects that ``work`` left in reference cycles."""
    gc.collect()
    gc.disable()
    gc.set_debug(gc.DEBUG_SAVEALL)
    try:
        work()
        gc.collect()
        return [obj for obj in gc.garbage if _ours(obj)]
    finally:
        gc.set_debug(0)
        gc.garbage.clear()
        gc.enable()


@pytest.mark.parametrize("unload", ["per_stop", "per_uav"])
@pytest.mark.parametrize("observed", [False, True])
def test_a_run_leaves_no_reference_cycles(unload: str, observed: bool) -> None:
    """Reference counting frees a whole run, so pausing the collector is safe."""
    scenario = make_scenario(TASKS, unload=unload, return_to_start=True, range_=3.1)
    plan = _plan()

    def run() -> None:
        seen: list[Event] = []
        outcome = simulate(scenario, plan, None, [seen.append] if observed else ())
        assert outcome.failed_uavs > 0  # a range of 3.1 m: one UAV runs dry
        assert len(outcome.uavs) == 4 and outcome.events[-1].kind == "end"

    simulate(scenario, plan)  # the model is prepared outside the probe
    assert _cyclic_garbage(run) == []


def test_the_cycle_probe_sees_a_cycle_through_a_run() -> None:
    scenario, plan = make_scenario(TASKS), _plan()

    def leaky() -> None:
        outcome = simulate(scenario, plan)
        vars(outcome)["_run"].outcome_again = outcome  # run → outcome → run

    assert _cyclic_garbage(leaky) != []


@pytest.mark.parametrize("enabled", [True, False])
def test_paused_gc_restores_the_collector(enabled: bool) -> None:
    (gc.enable if enabled else gc.disable)()
    try:
        with pytest.raises(ZeroDivisionError), paused_gc():
            assert not gc.isenabled()
            _ = 1 / 0
        assert gc.isenabled() is enabled
        with paused_gc():
            outcome = simulate(make_scenario(TASKS), _plan())
        assert gc.isenabled() is enabled
        assert math.isfinite(outcome.makespan)
    finally:
        gc.enable()
