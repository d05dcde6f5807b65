"""The planner registry: lazy built-ins, ``register()`` of a class or a ``"module:Class"``
spec, "did you mean", and no import cycle through the registry."""

from __future__ import annotations

import ast
import dataclasses
import importlib
import re
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import pytest

from dessim.errors import InputError
from dessim.plan import Stop
from dessim.scenario import Scenario
from planners import make_plan, planner_names, registry
from planners.base import PlannerParams
from planners.registry import BUILTINS, get_planner, register
from tests.helpers import ROOT, make_scenario

registry_module = importlib.import_module("planners.registry")  # the function shadows it
PLANNER_MODULES = (
    "planners.lee2016",
    "planners.nearest",
    "planners.tsp",
    "planners.refine",
    "planners.exact",
    "planners.baselines",
    "planners.stop_positions",
)


def forget(name: str) -> None:
    """Undo a test's :func:`register` (the registry has no public way: names are forever)."""
    registry_module._registered.pop(name, None)
    registry_module._loaded.pop(name, None)


def imported_after(code: str) -> set[str]:
    """The planner modules imported by ``code`` in a fresh interpreter."""
    names = repr(PLANNER_MODULES)
    probe = f"{code}\nimport sys\nprint(*sorted(m for m in sys.modules if m in {names}))"
    result = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT
    )
    return set(result.stdout.split())


def test_importing_planners_imports_no_planner() -> None:
    assert imported_after("import planners") == set()


def test_names_are_known_without_importing() -> None:
    assert imported_after("import planners\nassert 'exact' in planners.planner_names()") == set()


def test_asking_for_one_planner_imports_that_one() -> None:
    loaded = imported_after("import planners\nplanners.get_planner('nearest')")
    assert loaded == {"planners.nearest"}


def test_builtins_come_first_in_their_order() -> None:
    assert planner_names()[: len(BUILTINS)] == list(BUILTINS)
    assert [cls.name for cls in registry().values()][: len(BUILTINS)] == list(BUILTINS)


@dataclasses.dataclass(frozen=True)
class TinyParams(PlannerParams):
    pass


class TinyPlanner:
    """One stop under each task."""

    name: ClassVar[str] = "tiny"
    description: ClassVar[str] = "a stop under every task"
    Params: ClassVar[type[PlannerParams]] = TinyParams

    def stops(self, scenario: Scenario, params: PlannerParams) -> list[Stop]:
        return [Stop((t[0], t[1]), (q,)) for q, t in enumerate(scenario.tasks)]


def test_register_a_class() -> None:
    register("tiny-class", TinyPlanner)
    try:
        assert "tiny-class" in planner_names()
        result = make_plan(make_scenario([(5.0, 0.0, 3.0), (9.0, 4.0, 1.0)]), "tiny-class")
        assert [stop.tasks for stop in result.plan.stops] == [(0,), (1,)]
        assert result.plan.planner == "tiny-class"
    finally:
        forget("tiny-class")
    assert "tiny-class" not in planner_names()


def test_register_a_spec_string_loads_it_on_first_use() -> None:
    loaded = imported_after(
        "import planners\n"
        "planners.register('copy', 'planners.nearest:NearestPlanner')\n"
        "assert 'copy' in planners.planner_names()\n"
        "import sys; assert 'planners.nearest' not in sys.modules\n"
        "assert planners.get_planner('copy').name == 'nearest'"
    )
    assert loaded == {"planners.nearest"}


def test_register_a_spec_string_in_process() -> None:
    register("tiny-spec", "tests.planners.test_registry:TinyPlanner")
    try:
        assert type(get_planner("tiny-spec")) is TinyPlanner
    finally:
        forget("tiny-spec")


def test_register_refuses_a_taken_name_and_a_bad_spec() -> None:
    with pytest.raises(InputError, match=r"^name: planner 'lee2016' is already registered"):
        register("lee2016", TinyPlanner)
    with pytest.raises(InputError, match=r"^spec: expected 'module:Class'"):
        register("tiny-bad", "tests.planners.test_registry.TinyPlanner")
    assert "tiny-bad" not in planner_names()


def test_unknown_name_is_an_input_error_with_a_suggestion() -> None:
    with pytest.raises(InputError) as caught:
        get_planner("neerest")
    assert caught.value.source == "planner"
    assert str(caught.value).startswith("planner: unknown planner 'neerest' (known: lee2016")
    assert str(caught.value).endswith("did you mean 'nearest'?")


def _imports(path: Path) -> set[str]:
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            found.update(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


@pytest.mark.parametrize("module", ["refine", "exact", "baselines"])
def test_refine_and_exact_do_not_use_the_registry(module: str) -> None:
    imports = _imports(ROOT / "planners" / f"{module}.py")
    assert not {"planners.registry", "planners.get_planner"} & imports
    assert not any(name.startswith("planners.registry") for name in imports)


def test_no_command_line_flag_is_mentioned_in_planners() -> None:
    for path in sorted((ROOT / "planners").glob("*.py")):
        for number, line in enumerate(path.read_text().splitlines(), 1):
            assert not re.search(r"--[a-z]", line), f"{path.name}:{number}: {line.strip()}"
