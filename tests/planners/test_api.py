"""The planning API as a library: errors name arguments (never flags), parameters are
validated by pydantic (a mapping or a ``Params`` instance), and ``make_plan`` puts every
planner's stops in unloading order under per_uav."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar

import pytest

from dessim.errors import InputError
from dessim.kinematics import flight_distance
from dessim.plan import Stop
from dessim.scenario import Scenario
from planners import build_params, get_planner, make_plan
from planners.base import PlannerParams
from planners.lee2016 import Lee2016Params
from planners.refine import RefineParams
from planners.registry import register
from tests.helpers import make_scenario
from tests.planners.test_registry import TinyPlanner, forget


def fig3_like() -> Scenario:
    return make_scenario([(10.0, 0.0, 2.0), (12.0, 3.0, 1.0), (30.0, 5.0, 4.0)], range_=10.0)


def test_unknown_parameter_names_the_argument_and_the_field() -> None:
    with pytest.raises(InputError) as caught:
        make_plan(fig3_like(), "lee2016", {"margn": 0.1})
    error = caught.value
    assert error.source == "params" and error.path == ("margn",)
    assert str(error).startswith("params: margn: unknown parameter of lee2016 (known: ")
    assert "last_two, margin, order, split" in str(error)
    assert "--" not in str(error)


@pytest.mark.parametrize(
    ("planner", "params", "field", "text"),
    [
        ("nearest", {"margin": "lots"}, "margin", "must be float (got 'lots')"),
        ("nearest", {"margin": True}, "margin", "must be float (got True)"),
        ("refine", {"max_iterations": 1.5}, "max_iterations", "must be int (got 1.5)"),
        ("refine", {"seed": True}, "seed", "must be int (got True)"),
        ("lee2016", {"order": "random"}, "order", "must be one of 'tsp', 'nearest'"),
        ("lee2016", {"last_two": 1}, "last_two", "must be true or false (got 1)"),
    ],
)
def test_wrong_types_are_input_errors_on_the_field(
    planner: str, params: dict[str, Any], field: str, text: str
) -> None:
    with pytest.raises(InputError) as caught:
        make_plan(fig3_like(), planner, params)
    assert caught.value.source == "params"
    assert caught.value.field == field
    assert text in caught.value.problem
    assert "\n" not in str(caught.value) and "--" not in str(caught.value)


def test_out_of_range_values_are_refused_by_the_dataclass() -> None:
    with pytest.raises(InputError, match=r"^params: margin must be in \[0, 1\)"):
        make_plan(fig3_like(), "nearest", {"margin": 1})
    with pytest.raises(InputError, match=r"time_limit must be"):
        make_plan(fig3_like(), "refine", {"time_limit": -1})


def test_ints_widen_to_floats() -> None:
    typed = build_params(get_planner("nearest"), {"margin": 0})
    assert typed.margin == 0.0 and isinstance(typed.margin, float)


def test_a_margin_that_puts_a_task_out_of_reach_names_the_margin() -> None:
    with pytest.raises(InputError) as caught:
        make_plan(fig3_like(), "nearest", {"margin": 0.7})
    assert caught.value.source == "params" and caught.value.field == "margin"


def test_unknown_planner_suggests_a_name() -> None:
    with pytest.raises(InputError) as caught:
        make_plan(fig3_like(), "lee2061")
    assert caught.value.source == "planner"
    assert "unknown planner 'lee2061'" in str(caught.value)
    assert "did you mean 'lee2016'?" in str(caught.value)
    assert "--" not in str(caught.value)


def test_params_may_be_an_instance() -> None:
    scenario = fig3_like()
    by_mapping = make_plan(scenario, "lee2016", {"order": "nearest"})
    by_instance = make_plan(scenario, "lee2016", Lee2016Params(order="nearest"))
    assert by_instance.plan.stops == by_mapping.plan.stops
    assert by_instance.plan.params == by_mapping.plan.params


def test_an_instance_is_validated_like_a_mapping() -> None:
    with pytest.raises(InputError, match="order: must be one of"):
        make_plan(fig3_like(), "lee2016", Lee2016Params(order="bogus"))  # type: ignore[arg-type]
    with pytest.raises(InputError, match="RefineParams is not the parameters of lee2016"):
        make_plan(fig3_like(), "lee2016", RefineParams())


class _ShortestFirst(TinyPlanner):
    """A third-party planner that unloads shortest flight first from one stop."""

    name: ClassVar[str] = "test-shortest-first"

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        position = (scenario.tasks[0][0], scenario.tasks[0][1])
        tasks = sorted(
            range(scenario.task_count), key=lambda t: flight_distance(position, scenario.tasks[t])
        )
        return [Stop(position, tuple(tasks))]


@pytest.fixture
def shortest_first() -> Iterator[str]:
    """The planner above, registered for one test only."""
    register(_ShortestFirst.name, _ShortestFirst)
    yield _ShortestFirst.name
    forget(_ShortestFirst.name)


def _near_tasks(unload: str) -> Scenario:
    return make_scenario(
        [(10.0, 0.0, 1.0), (11.0, 1.0, 3.0), (9.0, 2.0, 2.0)], range_=10.0, unload=unload
    )


@pytest.mark.usefixtures("shortest_first")
def test_make_plan_unloads_longest_flight_first_under_per_uav() -> None:
    scenario = _near_tasks("per_uav")
    stop = make_plan(scenario, _ShortestFirst.name).plan.stops[0]
    flights = [flight_distance(stop.position, scenario.tasks[t]) for t in stop.tasks]
    assert flights == sorted(flights, reverse=True)


@pytest.mark.usefixtures("shortest_first")
def test_make_plan_keeps_the_planners_order_under_per_stop() -> None:
    scenario = _near_tasks("per_stop")
    stop = make_plan(scenario, _ShortestFirst.name).plan.stops[0]
    flights = [flight_distance(stop.position, scenario.tasks[t]) for t in stop.tasks]
    assert flights == sorted(flights)
