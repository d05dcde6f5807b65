"""dessim: carrier-robot deployment of energy-constrained UAVs, simulated.

The mission model: scenarios, plans, the closed-form schedule (paper eq. 1–2),
the SimPy discrete-event model, noise, traces and the command line.
"""

from importlib.metadata import PackageNotFoundError, version

from dessim.errors import InputError
from dessim.noise import Factors, NoiseSpec, draw_block, draw_factors, load_noise
from dessim.plan import Plan, Stop, load_plan, save_plan
from dessim.scenario import CarrierSpec, Scenario, UAVSpec
from dessim.scenario_file import load_scenario
from dessim.schedule import Schedule, evaluate
from dessim.simulation import Outcome, simulate

try:
    __version__ = version("dessim")
except PackageNotFoundError:  # running from a checkout that is not installed
    __version__ = "0.0.0+unknown"

__all__ = [
    "CarrierSpec",
    "Factors",
    "InputError",
    "NoiseSpec",
    "Outcome",
    "Plan",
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
    "save_plan",
    "simulate",
]
