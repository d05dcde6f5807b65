"""dessim: carrier-robot deployment of energy-constrained UAVs, simulated.

The mission model (paper: "Efficient Deployment of Energy-constrained Unmanned
Aerial Vehicles in 3-dimensional Space", 2016): a ground carrier robot drives
to stops and unloads UAVs, each of which flies to one 3D task on one battery.
Units are metres, seconds and radians throughout.

This package is the front door for Python users::

    import dessim
    scenario = dessim.load_scenario("data/scenarios/paper_fig7.yaml")
    result = dessim.make_plan(scenario, "lee2016")
    noise = dessim.NoiseSpec(uav_speed=dessim.FactorDistribution("lognormal", 0.1))
    print(dessim.simulate(scenario, result, noise=noise, seed=1).makespan)

Every name is imported on first use (PEP 562), so ``import dessim`` is cheap;
``make_plan`` and ``predict`` come from the ``planners`` package.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from dessim.lazy import lazy_exports

if TYPE_CHECKING:
    from dessim.api import simulate
    from dessim.errors import InputError
    from dessim.noise import (
        NO_NOISE,
        FactorDistribution,
        Factors,
        NoiseSpec,
        draw_block,
        draw_factors,
        load_noise,
    )
    from dessim.plan import Plan, PlanningResult, Prediction, Stop, load_plan, save_plan
    from dessim.scenario import CarrierSpec, Scenario, UAVSpec, load_scenario
    from dessim.schedule import Schedule, evaluate
    from dessim.simulation import Outcome
    from dessim.version import __version__
    from planners import make_plan, predict

#: Exported name → the module that defines it.
_EXPORTS: dict[str, str] = {
    "CarrierSpec": "dessim.scenario",
    "FactorDistribution": "dessim.noise",
    "Factors": "dessim.noise",
    "InputError": "dessim.errors",
    "NO_NOISE": "dessim.noise",
    "NoiseSpec": "dessim.noise",
    "Outcome": "dessim.simulation",
    "Plan": "dessim.plan",
    "PlanningResult": "dessim.plan",
    "Prediction": "dessim.plan",
    "Scenario": "dessim.scenario",
    "Schedule": "dessim.schedule",
    "Stop": "dessim.plan",
    "UAVSpec": "dessim.scenario",
    "__version__": "dessim.version",
    "draw_block": "dessim.noise",
    "draw_factors": "dessim.noise",
    "evaluate": "dessim.schedule",
    "load_noise": "dessim.noise",
    "load_plan": "dessim.plan",
    "load_scenario": "dessim.scenario",
    "make_plan": "planners",
    "predict": "planners",
    "save_plan": "dessim.plan",
    "simulate": "dessim.api",
}

#: The same names as :data:`_EXPORTS` (tests/model/test_api.py checks).
__all__ = [
    "NO_NOISE",
    "CarrierSpec",
    "FactorDistribution",
    "Factors",
    "InputError",
    "NoiseSpec",
    "Outcome",
    "Plan",
    "PlanningResult",
    "Prediction",
    "Scenario",
    "Schedule",
    "Stop",
    "UAVSpec",
    "__version__",
    "draw_block",
    "draw_factors",
    "evaluate",
    "load_noise",
    "load_plan",
    "load_scenario",
    "make_plan",
    "predict",
    "save_plan",
    "simulate",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
