"""Hypothesis strategies for scenarios, plans and noise factors."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import strategies as st

from dessim.noise import Factors
from dessim.plan import Plan, Stop
from dessim.scenario import CarrierSpec, Scenario, UAVSpec

coordinate = st.floats(-100.0, 100.0, allow_nan=False)
positive = st.floats(0.2, 20.0, allow_nan=False)


@st.composite
def scenarios(draw: st.DrawFn, max_tasks: int = 6) -> Scenario:
    """Random scenarios of 1..max_tasks tasks, either unload mode, either battery."""
    m = draw(st.integers(1, max_tasks))
    range_ = draw(st.floats(5.0, 40.0))
    spread = draw(st.sampled_from([2.0, 10.0, 30.0, 100.0]))  # small: groups can share a stop
    near = st.floats(-spread, spread, allow_nan=False)
    tasks = tuple((draw(near), draw(near), draw(st.floats(0.0, range_))) for _ in range(m))
    carrier = CarrierSpec(
        start=(draw(coordinate), draw(coordinate)),
        heading=draw(st.floats(-math.pi, math.pi)),
        max_speed=draw(positive),
        acceleration=draw(positive),
        turn_rate=draw(positive),
        unload_time=draw(st.floats(0.0, 10.0)),
        unload=draw(st.sampled_from(["per_stop", "per_uav"])),
        uavs=m,
    )
    uav = UAVSpec(
        speed=draw(positive),
        range=range_,
        battery=draw(st.sampled_from(["distance", "endurance"])),
    )
    return Scenario("hypothesis", carrier, uav, tasks)


@st.composite
def plans(draw: st.DrawFn, scenario: Scenario) -> Plan:
    """Any grouping and order of the tasks, stops anywhere near them (some out of range)."""
    m = scenario.task_count
    order = draw(st.permutations(range(m)))
    cuts = sorted(draw(st.sets(st.integers(1, max(m - 1, 1)), max_size=m - 1))) if m > 1 else []
    groups = [order[a:b] for a, b in zip([0, *cuts], [*cuts, m], strict=True) if order[a:b]]
    stops = []
    for group in groups:
        anchor = scenario.tasks[group[0]]
        reach = (scenario.uav.range**2 - anchor[2] ** 2) ** 0.5
        stretch = draw(st.sampled_from([0.5, 1.0, 1.0, 1.0, 1.3]))  # > 1: may run dry
        offset = draw(st.floats(0.0, 1.0)) * reach * stretch
        angle = draw(st.floats(-math.pi, math.pi))
        position = (anchor[0] + offset * math.cos(angle), anchor[1] + offset * math.sin(angle))
        if draw(st.booleans()):  # sometimes stop exactly where the carrier already is
            position = stops[-1].position if stops else scenario.carrier.start
        stops.append(Stop(position, tuple(group)))
    return Plan(scenario.name, "hypothesis", tuple(stops))


@st.composite
def factors(draw: st.DrawFn, task_count: int) -> Factors:
    """Positive factors, as the noise module would draw them."""

    def array() -> np.ndarray:
        return np.array([draw(st.floats(0.5, 1.5)) for _ in range(task_count)])

    return Factors(array(), array(), array())


@st.composite
def collect_missions(draw: st.DrawFn, max_tasks: int = 6) -> tuple[Scenario, Plan]:
    """A random collect mission and plan: launch groups at stops, each UAV recovered at its
    launch stop or a later one (rendezvous stops may launch nothing), service times, a
    landing time, and an endurance short enough that some UAVs hover dry."""
    m = draw(st.integers(1, max_tasks))
    speed = draw(st.floats(0.5, 10.0))
    endurance = draw(st.floats(5.0, 150.0))
    spread = draw(st.sampled_from([0.0, 5.0, 30.0]))  # 0: identical tasks, tied arrivals
    near = st.floats(-spread, spread, allow_nan=False)
    height = min(10.0, speed * endurance)
    tasks = tuple((draw(near), draw(near), draw(st.floats(0.0, height))) for _ in range(m))
    carrier = CarrierSpec(
        start=(draw(coordinate), draw(coordinate)),
        heading=draw(st.floats(-math.pi, math.pi)),
        max_speed=draw(positive),
        acceleration=draw(positive),
        turn_rate=draw(positive),
        unload_time=draw(st.sampled_from([0.0, 1.0, draw(st.floats(0.0, 10.0))])),
        unload=draw(st.sampled_from(["per_stop", "per_uav"])),
        uavs=m,
        return_to_start=draw(st.booleans()),
        recover_time=draw(st.sampled_from([0.0, 2.0, draw(st.floats(0.0, 10.0))])),
    )
    services = draw(
        st.one_of(
            st.sampled_from([0.0, 5.0]),
            st.tuples(*[st.floats(0.0, 30.0) for _ in range(m)]),
        )
    )
    uav = UAVSpec(speed=speed, range=speed * endurance, battery="endurance", service_time=services)
    scenario = Scenario("hypothesis", carrier, uav, tasks, mission="collect")
    count = draw(st.integers(1, 2 * m))
    positions = [(draw(near), draw(near)) for _ in range(count)]
    launch = [draw(st.integers(0, count - 1)) for _ in range(m)]
    recover = [draw(st.integers(launch[q], count - 1)) for q in range(m)]
    used = sorted(set(launch) | set(recover))
    renumber = {old: new for new, old in enumerate(used)}
    stops = []
    for old in used:
        tasks_here = draw(st.permutations([q for q in range(m) if launch[q] == old]))
        recover_here = draw(st.permutations([q for q in range(m) if recover[q] == old]))
        stops.append(Stop(positions[old], tuple(tasks_here), tuple(recover_here)))
    assert len(renumber) == len(stops)
    return scenario, Plan(scenario.name, "hypothesis", tuple(stops))


@st.composite
def collect_factors(draw: st.DrawFn, task_count: int) -> Factors:
    """Factors for a collect mission: every source, 2m legs, the return leg."""

    def array() -> np.ndarray:
        return np.array([draw(st.floats(0.5, 1.5)) for _ in range(task_count)])

    return Factors(array(), array(), array(), array(), draw(st.floats(0.5, 1.5)), array())
