"""``dessim plan``, ``simulate``, ``planners`` and ``validate``: one mission at a time.

Times are printed in seconds, distances in metres. The library is imported inside
each handler, so registering these commands costs nothing at start-up.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from dessim.cli import add_set_option, declare_paths, seed_number
from dessim.errors import InputError

if TYPE_CHECKING:
    from dessim.plan import Plan, PlanningResult
    from dessim.scenario import Scenario
    from dessim.simulation import Outcome

DEFAULT_PLANNER = "lee2016"


def _add_scenario_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (YAML)")
    add_set_option(parser)


def _add_planner_options(parser: argparse.ArgumentParser, default: str | None) -> None:
    parser.add_argument(
        "--planner",
        default=default,
        metavar="NAME",
        help=f"planner name (see `dessim planners`){f'; default {default}' if default else ''}",
    )
    parser.add_argument(
        "--param",
        dest="params",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="planner parameter, e.g. margin=0.05 (repeatable)",
    )


def _planner_params(texts: list[str]) -> dict[str, Any]:
    from dessim.boundary import parse_assignment

    return dict(parse_assignment(text, "params") for text in texts)


def _make_plan(scenario: Scenario, planner: str, params: list[str]) -> PlanningResult:
    from planners import make_plan

    return make_plan(scenario, planner, _planner_params(params))


def _plot(scenario: Scenario, plan: Plan, path: str) -> None:
    from dessim.plots import save_plan_figure

    save_plan_figure(scenario, plan, path)


def _proof_note(stats: Mapping[str, float]) -> str:
    """What a planner that reports a proof (``stats.proven``, e.g. exact) proved: its search
    finished or not, and the gap to the best bound it found."""
    if "proven" not in stats:
        return ""
    bound = stats.get("bound", float("nan"))
    gap = f"gap {100.0 * stats.get('gap', float('nan')):.2f} % to bound {bound:.2f} s"
    if stats["proven"] >= 1.0:
        return f", search complete ({gap})"
    return f", NOT PROVEN ({gap})"


def run_plan(args: argparse.Namespace) -> int:
    from dessim.plan import save_plan
    from dessim.scenario import load_scenario

    scenario = load_scenario(args.scenario, args.overrides)
    result = _make_plan(scenario, args.planner, args.params)
    plan, predicted = result.plan, result.prediction
    if args.plot:  # first: a bad picture path must not leave a plan file behind
        _plot(scenario, plan, args.plot)
    if args.output:
        save_plan(result, args.output)
    else:
        sys.stdout.write(result.to_json())
    lower = predicted.lower_bound if predicted.lower_bound is not None else float("nan")
    summary = (
        f"{plan.planner}: {len(plan.stops)} stops, makespan {predicted.makespan:.2f} s, "
        f"carrier distance {predicted.carrier_distance:.2f} m, "
        f"lower bound {lower:.2f} s"
    )
    summary += _proof_note(result.stats)
    if args.output:
        summary += f" -> {args.output}"
    print(summary, file=sys.stderr)
    return 0


def resolve_plan(args: argparse.Namespace, scenario: Scenario) -> PlanningResult:
    """The plan a simulate-like command uses: ``--plan FILE`` or planned with ``--planner``.

    A plan file is always re-evaluated for the scenario at hand; a prediction stored in
    the file that no longer matches (another scenario, changed ``--set`` values) is
    reported as a warning and replaced.
    """
    if args.plan and args.planner:
        raise InputError("plan", "give either --plan or --planner, not both")
    if not args.plan:
        return _make_plan(scenario, args.planner or DEFAULT_PLANNER, args.params)
    from dessim.plan import PlanningResult, flights_out_of_range, load_plan_file
    from dessim.plan_check import check_plan
    from planners import predict

    stored = load_plan_file(args.plan)
    plan = stored.plan
    if plan.scenario and plan.scenario != scenario.name:
        if not getattr(args, "allow_other_scenario", False):
            raise InputError(
                args.plan,
                f"the plan was made for scenario {plan.scenario[:80]!r}, not "
                f"{scenario.name[:80]!r} (--allow-other-scenario simulates it anyway)",
                ["scenario"],
            )
        print(
            f"warning: {args.plan}: the plan was made for scenario {plan.scenario[:80]!r}, "
            f"not {scenario.name[:80]!r}",
            file=sys.stderr,
        )
    check_plan(plan, scenario, args.plan)  # a collect plan: also its endurance, no noise
    too_long = [] if scenario.mission == "collect" else flights_out_of_range(plan, scenario)
    for task, distance in too_long:
        print(
            f"warning: {args.plan}: the flight to task {task} is {distance:.3f} m, beyond the "
            f"range {scenario.uav.range} m: it will run dry",
            file=sys.stderr,
        )
    prediction = predict(scenario, plan)
    old = stored.prediction
    if old is not None and not math.isclose(old.makespan, prediction.makespan, rel_tol=1e-9):
        print(
            f"warning: {args.plan}: the file predicts a makespan of {old.makespan:.3f} s; for "
            f"this scenario the plan's closed-form makespan is {prediction.makespan:.3f} s",
            file=sys.stderr,
        )
    return PlanningResult(plan, prediction, stored.stats)


def outcome_json(
    outcome: Outcome, scenario: Scenario, result: PlanningResult, seed: int
) -> dict[str, Any]:
    data = outcome.to_dict()
    data.update(
        {
            "scenario": scenario.name,
            "planner": result.plan.planner,
            "seed": seed,
            "predicted_makespan": result.prediction.makespan,
        }
    )
    if scenario.obstacles:  # the legs' and flights' polylines (dessim.paths)
        from dessim.paths import mission_paths

        data["paths"] = mission_paths(scenario, result.plan)
    return data


def _print_collect_outcome(outcome: Outcome, plan: Plan) -> None:
    summary = outcome.collect
    assert summary is not None
    verdict = "success" if outcome.success else f"FAILED ({summary.lost_uavs} UAVs lost)"
    print(
        f"{plan.planner}: makespan {outcome.makespan:.3f} s, carrier distance "
        f"{outcome.carrier_distance:.2f} m, {len(plan.stops)} stops, {summary.landed_uavs} "
        f"UAVs stowed, carrier waited {summary.carrier_wait_time:.3f} s, {verdict}"
    )
    print(
        f"{'uav':>4} {'task':>5} {'stop':>5} {'lands':>5} {'launch s':>10} {'stowed s':>10} "
        f"{'airtime':>7}"
    )
    for uav in summary.uavs:
        stowed = f"{uav.stowed:10.3f}" if uav.stowed is not None else f"{'lost@':>5}{uav.end:5.1f}"
        print(
            f"{uav.uav:>4} {uav.task:>5} {uav.stop:>5} {uav.recover_stop:>5} {uav.launch:10.3f} "
            f"{stowed} {uav.airtime_fraction:7.1%}"
        )


def _print_outcome(outcome: Outcome, plan: Plan) -> None:
    if outcome.collect is not None:
        _print_collect_outcome(outcome, plan)
        return
    verdict = "success" if outcome.success else f"FAILED ({outcome.failed_uavs} UAVs ran dry)"
    print(
        f"{plan.planner}: makespan {outcome.makespan:.3f} s, carrier distance "
        f"{outcome.carrier_distance:.2f} m, {len(plan.stops)} stops, {verdict}"
    )
    operations = getattr(outcome, "operations_line", None)
    if operations is not None:
        print(operations())
    print(
        f"{'uav':>4} {'task':>5} {'stop':>5} {'launch s':>10} {'arrival s':>10} {'energy left':>11}"
    )
    for uav in outcome.uavs:
        arrival = (
            f"{uav.arrival:10.3f}"
            if uav.arrival is not None
            else f"{'dry@':>4}{uav.failed_at:6.1f}"
        )
        print(
            f"{uav.uav:>4} {uav.task:>5} {uav.stop:>5} {uav.launch:10.3f} {arrival} "
            f"{uav.energy_left:11.1%}"
        )


def run_simulate(args: argparse.Namespace) -> int:
    from dessim.api import run_factors
    from dessim.noise import NO_NOISE, load_noise
    from dessim.scenario import load_scenario
    from dessim.simulation import run
    from policies import build_policy

    scenario = load_scenario(args.scenario, args.overrides)
    noise = load_noise(args.noise) if args.noise else NO_NOISE
    policy = build_policy(args.policy, _planner_params(args.policy_params), noise)
    result = resolve_plan(args, scenario)
    plan = result.plan
    factors = run_factors(noise, args.seed, scenario.task_count)
    observers = []
    trace = layout = None
    if args.trace:
        from dessim.trace import TraceWriter

        trace = TraceWriter(
            args.trace,
            scenario,
            plan,
            seed=args.seed,
            noise=noise,
            rate=args.trace_rate,
            prediction=result.prediction,
        )
        observers.append(trace.observe)
    try:
        outcome = run(scenario, plan, factors, policy, observers, noise)
        if trace is not None:
            trace.close(outcome)
            from dessim.files import is_stream
            from dessim.trace.layout import write_layout

            if not is_stream(args.trace):  # a device or FIFO cannot be read back
                layout = write_layout(args.trace)  # RUN.layout.json beside the trace
    except BaseException as error:  # an interrupted run leaves an existing trace unchanged
        if trace is not None:
            trace.abort(error)
        raise
    if args.json:
        print(json.dumps(outcome_json(outcome, scenario, result, args.seed), indent=2))
    else:
        _print_outcome(outcome, plan)
        if args.trace:
            where = f"its layout to {layout}" if layout else "no layout (not a regular file)"
            print(f"trace written to {args.trace}, {where}")
    return 0


def run_planners(args: argparse.Namespace) -> int:
    import dataclasses

    from planners import registry

    for name, planner in registry().items():
        print(f"{name:10} {planner.description}")
        if args.verbose:
            for param in dataclasses.fields(planner.Params):
                print(f"{'':12}{param.name} = {param.default!r}")
    return 0


#: The kinds of file ``validate`` checks (``--kind``), in the order it looks for them.
FILE_KINDS = ("plan", "study", "scenario", "noise")


def file_kind(data: dict[str, Any], path: Path) -> str:
    """What kind of file a mapping is, by its keys (never by the file's name): a plan has
    ``stops`` or ``planner``; a study ``planners``, ``scenarios``, a ``scenario`` without
    ``tasks``, …; a scenario ``tasks``, ``carrier`` or ``uav``; a noise file only noise
    sources and ``faults``. Otherwise an InputError asking for ``--kind``."""
    from dessim.noise import SOURCES

    keys = set(data)
    study = {"planners", "replications", "sweep", "scenarios", "design", "precision", "set"}
    if {"stops", "planner"} & keys:
        return "plan"
    if study & keys or ("scenario" in keys and "tasks" not in keys):
        return "study"
    if {"tasks", "carrier", "uav"} & keys:
        return "scenario"
    if keys <= {*SOURCES, "faults"}:
        return "noise"
    raise InputError(
        str(path),
        "cannot tell what kind of file this is (a plan has stops:, a study planners:, a "
        f"scenario tasks:, a noise file only {', '.join(SOURCES)}, faults); give --kind "
        f"({' | '.join(FILE_KINDS)})",
    )


def _read_mapping(path: Path) -> dict[str, Any]:
    """The file's top-level mapping: JSON when it is JSON (plans), else YAML."""
    from dessim.boundary import load_json_mapping, load_yaml_mapping, read_text

    if read_text(path).lstrip().startswith("{"):
        try:
            return load_json_mapping(path)
        except InputError:  # a YAML flow mapping ({name: x, …}) is YAML
            pass
    return load_yaml_mapping(path)


def _validate(path: Path, kind: str | None) -> str:
    from dessim.noise import noise_from_mapping
    from dessim.plan import load_plan
    from dessim.scenario import scenario_from_mapping

    data = _read_mapping(path) if kind in (None, "scenario", "noise") else {}
    if kind is None:
        kind = file_kind(data, path)
    if kind == "plan":
        plan = load_plan(path)
        return f"valid plan ({plan.planner}, {len(plan.stops)} stops, {len(plan.task_order)} tasks)"
    if kind == "study":
        from studies import load_study

        study = load_study(path)
        return f"valid study {study.name!r}"
    if kind == "scenario":
        scenario = scenario_from_mapping(data, str(path))
        return f"valid scenario {scenario.name!r} ({scenario.task_count} tasks)"
    noise = noise_from_mapping(data, str(path))
    kinds = ", ".join(noise.to_dict())
    return f"valid noise file ({kinds})"


def run_validate(args: argparse.Namespace) -> int:
    for name in args.files:
        print(f"{name}: {_validate(Path(name), args.kind)}")
    return 0


def register(subparsers: Any) -> None:
    plan = subparsers.add_parser("plan", help="plan a mission and write the plan JSON")
    _add_scenario_options(plan)
    _add_planner_options(plan, DEFAULT_PLANNER)
    plan.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan here")
    plan.add_argument("--plot", metavar="PLAN.png", help="draw the plan (3D and top view)")
    plan.set_defaults(handler=run_plan)
    declare_paths(plan, ["scenario"], ["output", "plot"])

    sim = subparsers.add_parser("simulate", help="simulate one mission in SimPy")
    _add_scenario_options(sim)
    _add_planner_options(sim, None)
    sim.add_argument("--plan", metavar="PLAN.json", help="simulate this plan file")
    sim.add_argument(
        "--allow-other-scenario",
        action="store_true",
        help="simulate a --plan made for a scenario of another name (with a warning)",
    )
    sim.add_argument("--noise", metavar="NOISE.yaml", help="noise specification (YAML)")
    sim.add_argument(
        "--seed", type=seed_number, default=0, help="random seed, 0 to 2**63 - 1 (default 0)"
    )
    sim.add_argument(
        "--trace",
        metavar="RUN.mcap",
        help="write an MCAP trace for Foxglove (and RUN.layout.json beside it)",
    )
    sim.add_argument(
        "--trace-rate", type=float, default=10.0, metavar="HZ", help="trace sampling rate (10)"
    )
    sim.add_argument(
        "--policy",
        default="open_loop",
        metavar="NAME",
        help="what the carrier does when things go wrong (see `dessim policies`; open_loop)",
    )
    sim.add_argument(
        "--policy-param",
        dest="policy_params",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="policy parameter, e.g. q=0.1 (repeatable)",
    )
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.set_defaults(handler=run_simulate)
    declare_paths(sim, ["scenario", "plan", "noise"], ["trace"])

    lister = subparsers.add_parser("planners", help="list the available planners")
    lister.add_argument("-v", "--verbose", action="store_true", help="show parameters")
    lister.set_defaults(handler=run_planners)

    validate = subparsers.add_parser("validate", help="check scenario, plan, noise or study files")
    validate.add_argument("files", nargs="+", metavar="FILE")
    validate.add_argument(
        "--kind",
        choices=FILE_KINDS,
        help="check every FILE as this kind (default: told by each file's keys)",
    )
    validate.set_defaults(handler=run_validate)
