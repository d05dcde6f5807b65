"""The front door for Python users: simulate a plan with noise drawn from a seed.

:func:`simulate` here is what ``dessim simulate`` runs: the factors of one
replication (carrier-speed, UAV-speed and unload-time multipliers, mean 1) are
drawn from ``numpy.random.default_rng(seed)`` by :func:`run_factors`, then the
SimPy model runs with them, so the same scenario, plan, noise and seed give the
same makespan (seconds) in Python and on the command line. A collect mission
(``mission: collect``) runs the collect model; its outcome's ``collect`` holds the
landings, losses and the carrier's waiting. The engine call
underneath, :func:`dessim.simulation.simulate` with explicit factors and
observers, is what the studies use.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np

from dessim.noise import NO_NOISE, Factors, NoiseSpec, draw_factors
from dessim.plan import Plan, PlanningResult
from dessim.plan_check import check_plan
from dessim.scenario import Scenario

if TYPE_CHECKING:
    from dessim.events import Observer
    from dessim.simulation import Outcome


def run_factors(noise: NoiseSpec | None, seed: int | None, task_count: int) -> Factors | None:
    """One run's factors from ``default_rng(seed)``; None (no draw at all) without noise."""
    spec = NO_NOISE if noise is None else noise
    if spec.is_deterministic and spec == NO_NOISE:
        return None
    return draw_factors(spec, np.random.default_rng(seed), task_count)


def simulate(
    scenario: Scenario,
    plan: Plan | PlanningResult,
    noise: NoiseSpec | None = None,
    seed: int | None = None,
    observers: Iterable[Observer] = (),
) -> Outcome:
    """Simulate one mission in SimPy, drawing its noise from ``seed``.

    ``plan`` is a :class:`~dessim.plan.Plan` or what ``make_plan`` returns; a
    plan that does not serve every task exactly once is refused
    (:class:`~dessim.errors.InputError` naming ``plan``). ``noise=None`` means
    none. ``seed=None`` takes fresh entropy (the command line's seed defaults
    to 0). ``observers`` see every event as it happens.
    """
    from dessim.simulation import simulate as run

    actual = plan.plan if isinstance(plan, PlanningResult) else plan
    check_plan(actual, scenario, "plan")
    return run(scenario, actual, run_factors(noise, seed, scenario.task_count), observers)
