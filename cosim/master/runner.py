"""Run a scenario end to end: load, check contracts, build the execution, run, write, report.

`run_scenario` is the public entry point (also used by the sweep engine). Output folder
layout: ``summary.json``, ``results.csv``, ``results.npy``, ``*.png`` plots, ``scenario.toml``
(the scenario as run) and ``report.html`` (cosim.master.run_report).
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import tempfile
import time as wallclock
from fractions import Fraction
from pathlib import Path
from typing import Callable, Mapping, Sequence

from cosim.master.contracts import CONTRACTS, check_contract
from cosim.master.errors import ContractError, ScenarioError, SimulationError
from cosim.master.execution import Execution, FixedStepAlgorithm, RunReport, split_name
from cosim.master.results import write_csv, write_npy
from cosim.master.run_report import write_run_report
from cosim.master.scenario import Scenario, apply_overrides, load_scenario
from cosim.master.signals import make_signal
from cosim.master.slave import FmuSlave
from cosim.master.ssd import SystemStructure, read_ssd
from cosim.master.verdict import HEALTH_SIGNALS, health_checks, verdict


def base_step(steps_s: Mapping[str, float]) -> tuple[float, dict[str, int]]:
    """The largest base step of which every step is an integer multiple, and the multiples.

    Steps are taken as exact fractions of a nanosecond grid, so 0.002 and 0.001 give 0.001
    with multiples 2 and 1.
    """
    fractions = {name: Fraction(round(step * 1e9), 10**9) for name, step in steps_s.items()}
    numerator = math.gcd(*(f.numerator * (10**9 // f.denominator) for f in fractions.values()))
    base = Fraction(numerator, 10**9)
    return float(base), {name: int(f / base) for name, f in fractions.items()}


def component_sources(scenario: Scenario, system: SystemStructure) -> dict[str, Path]:
    """FMU path per component: the scenario's swap, or the `.ssd` source."""
    unknown = sorted(set(scenario.components) - set(system.components))
    if unknown:
        raise ScenarioError(f"{scenario.path}: components.{unknown[0]}: no such component in "
                            f"{system.path} (components: {', '.join(system.components)})")
    sources = {}
    for name, spec in system.components.items():
        source = Path(scenario.components.get(name, {}).get("source", spec.source))
        if not source.is_file():
            raise ScenarioError(f"component {name}: FMU {source} does not exist "
                                "(run `make setup` to build the FMUs)")
        sources[name] = source
    return sources


def component_steps(scenario: Scenario, system: SystemStructure) -> dict[str, float]:
    """Communication step per component: scenario override, else the `.ssd` annotation."""
    steps = {}
    for name, spec in system.components.items():
        step = scenario.components.get(name, {}).get("step_s", spec.step_s)
        if step is None:
            raise ScenarioError(f"{scenario.path}: components.{name}.step_s: missing, and "
                                f"{system.path} gives no rss6:Step for {name}")
        steps[name] = float(step)
    return steps


def contract_problems(slaves: Mapping[str, FmuSlave], system: SystemStructure) -> list[str]:
    """Contract and wiring problems of every component, each line naming component and FMU."""
    problems = []
    for name, slave in slaves.items():
        where = f"{name} ({slave.fmu_path.name})"
        if name in CONTRACTS:
            problems += [f"{where}: {p}" for p in check_contract(name, slave.variables())]
    for connection in system.connections:
        for end, causality in ((connection.source, "output"), (connection.target, "input")):
            component, variable = split_name(end)
            info = slaves[component].variables().get(variable)
            line = f"{component} ({slaves[component].fmu_path.name}): connection {connection.source} -> {connection.target}"
            if info is None:
                problems.append(f"{line}: no variable {variable}")
            elif info.causality != causality:
                problems.append(f"{line}: {variable} has causality {info.causality}, "
                                f"expected {causality}")
    return sorted(set(problems), key=problems.index)


def _parameters(scenario: Scenario, system: SystemStructure, slaves) -> dict[str, dict]:
    parameters = {name: dict(spec.parameters) for name, spec in system.components.items()}
    for key, value in scenario.parameters.items():
        component, variable = split_name(key)
        if component not in slaves:
            raise ScenarioError(f"{scenario.path}: parameters.{key}: no component {component!r}")
        if variable not in slaves[component].variables():
            raise ScenarioError(f"parameter {key}: {component} "
                                f"({slaves[component].fmu_path.name}) has no variable {variable!r}")
        parameters[component][variable] = json.dumps(value) if isinstance(value, (dict, list)) else value
    return parameters


# Recorded in every run where the system has them (besides the scenario's own [record]), so
# that any result folder can be animated and reported: the plant's true pose, cranks, loads,
# contact and obstacle, and the controller's estimate and mode (rss6 animate, report.html).
TRUTH_SIGNALS = (
    *(f"plant.pose[{i}]" for i in range(1, 7)),
    *(f"plant.joint_angle[{i}]" for i in range(1, 7)),
    *(f"plant.applied_wrench[{i}]" for i in range(1, 4)),
    "plant.ext_body", *(f"plant.ext_point[{i}]" for i in range(1, 4)),
    *(f"plant.contact_point[{i}]" for i in range(1, 4)),
    *(f"plant.contact_force[{i}]" for i in range(1, 4)),
    "plant.obstacle_kind", *(f"plant.obstacle_point[{i}]" for i in range(1, 4)),
    *(f"plant.obstacle_normal[{i}]" for i in range(1, 4)), "plant.obstacle_radius",
    *(f"controller.wrench_est[{i}]" for i in range(1, 4)), "controller.mode",
)


def recorded_signals(scenario: Scenario, slaves: Mapping[str, FmuSlave]) -> list[str]:
    """The scenario's recorded signals, then those the verdict reads (`HEALTH_SIGNALS`) and
    the `TRUTH_SIGNALS`, where the system has them."""
    def present(name: str) -> bool:
        component, variable = split_name(name)
        return component in slaves and variable in slaves[component].variables()

    extra = filter(present, (*HEALTH_SIGNALS, *TRUTH_SIGNALS))
    return list(dict.fromkeys([*scenario.record, *extra]))


def build_execution(scenario: Scenario, system: SystemStructure,
                    slaves: Mapping[str, FmuSlave], outside_steps_s: Mapping[str, float] = {}
                    ) -> tuple[Execution, int, FixedStepAlgorithm]:
    """Wire `slaves` per `system` and `scenario` into an execution; return it, the stop tick
    and the algorithm. `outside_steps_s`: steps of components outside the master (the plant
    behind ``--hardware``) that the base step divides too, so the record keeps its times."""
    steps = {**component_steps(scenario, system), **outside_steps_s}
    base_s, multiples = base_step(steps)
    stop_tick = round(scenario.stop_time_s / base_s)
    if abs(stop_tick * base_s - scenario.stop_time_s) > 1e-9:
        raise ScenarioError(f"{scenario.path}: stop_time_s {scenario.stop_time_s} is not a "
                            f"multiple of the base step {base_s}")
    execution = Execution(base_s)
    parameters = _parameters(scenario, system, slaves)
    for name, slave in slaves.items():
        execution.add_slave(slave, multiples[name], parameters[name])
    for connection in system.connections:
        execution.connect(connection.source, connection.target, connection.factor,
                          connection.offset)
    by_target: dict[str, list] = {}
    for spec in scenario.signals:
        by_target.setdefault(spec["target"], []).append(make_signal(spec))
    try:
        for target, functions in by_target.items():
            execution.add_signal(target, functions)
        every = max(multiples.values())
        if scenario.record_interval_s is not None:
            every = max(1, round(scenario.record_interval_s / base_s))
        execution.record(recorded_signals(scenario, slaves), every_ticks=every)
    except (KeyError, ValueError) as error:
        raise ScenarioError(f"{scenario.path}: {error.args[0] if error.args else error}") from error
    algorithm = FixedStepAlgorithm(scenario.algorithm, scenario.order)
    return execution, stop_tick, algorithm


def progress_bar(stream=sys.stderr):
    """A progress callback ``(tick, stop_tick)`` drawing one updating line on `stream`."""
    started = wallclock.perf_counter()
    last_drawn = [-1.0]

    def show(tick: int, stop_tick: int) -> None:
        elapsed = wallclock.perf_counter() - started
        if elapsed - last_drawn[0] < 0.25 and tick < stop_tick:
            return
        last_drawn[0] = elapsed
        fraction = tick / stop_tick
        left = elapsed / fraction - elapsed if fraction > 0 else float("nan")
        bar = "#" * int(30 * fraction)
        stream.write(f"\r[{bar:<30}] {100 * fraction:5.1f} %  {elapsed:6.1f} s, ~{left:5.1f} s left")
        if tick >= stop_tick:
            stream.write("\n")
        stream.flush()

    return show


def _write_results(results, out_dir: Path) -> Path:
    write_npy(results, out_dir / "results.npy")
    return write_csv(results, out_dir / "results.csv")


def provenance(scenario: Scenario, slaves: Mapping[str, FmuSlave],
               sets: Mapping[str, str] | None, swaps: Mapping[str, Path] | None) -> dict:
    """What ran: the scenario file, the command line's overrides, and every FMU's identity
    (file, model name, GUID, FMI version, generation tool and date) from its description."""
    fmus = {}
    for name, slave in slaves.items():
        description = slave.model_description
        fmus[name] = {"path": str(slave.fmu_path), "model_name": description.modelName,
                      "guid": description.guid, "fmi_version": description.fmiVersion,
                      "model_version": description.version,
                      "generation_tool": description.generationTool,
                      "generation_date": description.generationDateAndTime}
    return {"scenario_file": str(scenario.path),
            "overrides": {"set": dict(sets or {}),
                          "swap": {role: str(path) for role, path in (swaps or {}).items()}},
            "fmus": fmus}


def write_scenario_as_run(scenario: Scenario, sets: Mapping[str, str] | None,
                          swaps: Mapping[str, Path] | None, out_dir: Path) -> Path:
    """``out_dir/scenario.toml``: the scenario file's text, headed by the overrides it ran with."""
    header = [f"# {scenario.path}, as run by rss6"]
    header += [f"# --set {name}={value}" for name, value in (sets or {}).items()]
    header += [f"# --swap {role}={path}" for role, path in (swaps or {}).items()]
    path = out_dir / "scenario.toml"
    path.write_text("\n".join(header) + "\n" + scenario.path.read_text())
    return path


def summarize(scenario: Scenario, report: RunReport, steps_s: Mapping[str, float],
              extra_checks: Sequence[dict] = ()) -> dict:
    """The run's summary: scenario, timing figures and the scenario's pass figures;
    `extra_checks` (e.g. the hardware path's) join the verdict."""
    from cosim.master.figures import compute_figures

    in_steps = sum(report.step_wall_time_s.values())
    in_exchange = sum(report.exchange_wall_time_s.values())
    summary = {
        "scenario": scenario.name,
        "description": scenario.description,
        "stop_time_s": scenario.stop_time_s,
        "algorithm": scenario.algorithm,
        "steps_s": dict(steps_s),
        "ticks": report.ticks,
        "wall_time_s": report.wall_time_s,
        "realtime_factor": scenario.stop_time_s / report.wall_time_s if report.wall_time_s else None,
        "master_overhead_fraction": (1.0 - in_steps / report.wall_time_s
                                     if report.wall_time_s else None),
        "fmu_exchange_fraction": (in_exchange / report.wall_time_s
                                  if report.wall_time_s else None),
        "step_wall_time_s": report.step_wall_time_s,
        "exchange_wall_time_s": report.exchange_wall_time_s,
    }
    if scenario.realtime:
        summary["overruns"] = report.overruns
        summary["max_lateness_s"] = report.max_lateness_s
    figures = compute_figures(scenario.figures, report.results)
    checks = figures.pop("checks", []) + health_checks(report.results, scenario.expect,
                                                       shortened=_shortened(scenario))
    checks += list(extra_checks)
    summary.update(figures)
    summary["checks"] = checks
    summary["failed_checks"] = [c["name"] for c in checks if not c["passed"]]
    summary["passed"] = verdict(checks)
    return summary


def _shortened(scenario: Scenario) -> bool:
    declared = scenario.declared_stop_time_s
    return declared is not None and scenario.stop_time_s < declared - 1e-12


def run_scenario(scenario: str | Path, out_dir: Path | None = None,
                 sets: Mapping[str, str] | None = None, swaps: Mapping[str, Path] | None = None,
                 progress: bool | Callable[[int, int], None] = False,
                 hardware: str | None = None, record: Sequence[str] = (),
                 record_interval_s: float | None = None) -> dict:
    """Run the scenario file `scenario` and return its summary.

    Parameters
    ----------
    scenario : path of the scenario TOML
    out_dir : folder for summary.json, results.csv/.npy and plots (None: nothing written)
    sets : ``component.parameter`` -> value (or ``scenario.stop_time_s`` -> value)
    swaps : role -> FMU path
    progress : draw a progress bar on stderr (True), or call ``progress(tick, stop_tick)``
    hardware : a serial device or pty path: the bus in serial mode there, the plant behind
        it (`cosim.master.hardware`: a lock-step virtual robot started on it if nothing is there)
    record : signals recorded besides the scenario's own (e.g. for comparing two plants)
    record_interval_s : the recording interval instead of the scenario's

    Raises
    ------
    ScenarioError
        Malformed scenario or system, unknown names, missing FMU.
    ContractError
        A component fails its role's contract (all problems listed); nothing was stepped.
    SimulationError
        A component failed mid-run; results so far are written (``results_path``), to
        `out_dir` or, without one, to a fresh temporary folder.
    """
    loaded = apply_overrides(load_scenario(scenario), sets, swaps)
    if record or record_interval_s is not None:
        loaded = dataclasses.replace(
            loaded, record=list(dict.fromkeys([*loaded.record, *record])),
            record_interval_s=record_interval_s or loaded.record_interval_s)
    full = loaded
    system = full_system = read_ssd(loaded.system)
    if hardware is not None:
        from cosim.master import hardware as wire
        lockstep = not wire.is_existing_device(hardware)
        system = wire.wire_system(system)
        loaded = wire.wire_scenario(full, hardware, lockstep)
    sources = component_sources(loaded, system)
    slaves = {name: FmuSlave(name, path) for name, path in sources.items()}
    problems = contract_problems(slaves, system)
    if problems:
        raise ContractError(f"scenario {loaded.name}: components refused before the first step",
                            problems)
    outside = {} if hardware is None else {"plant": component_steps(full, full_system)["plant"]}
    execution, stop_tick, algorithm = build_execution(loaded, system, slaves, outside)
    out = Path(out_dir) if out_dir is not None else None
    ran = provenance(loaded, slaves, sets, swaps)
    end = None
    if hardware is not None:
        end = (wire.start_virtual_robot(full, hardware, out or Path(tempfile.mkdtemp(
            prefix="rss6-wire-")), sets) if lockstep else wire.ServoEnd(hardware))
    try:
        report = execution.run(stop_tick, algorithm, realtime=loaded.realtime,
                               progress=(progress if callable(progress)
                                         else progress_bar() if progress else None))
    except SimulationError as error:
        target = out if out is not None else Path(tempfile.mkdtemp(prefix="rss6-failed-"))
        target.mkdir(parents=True, exist_ok=True)
        path = _write_results(error.results, target)
        failed = error.with_results_path(path)
        (target / "summary.json").write_text(json.dumps(
            {"scenario": loaded.name, "error": str(failed), "component": error.component,
             "step": error.step, "time_s": error.time_s, "passed": False, **ran},
            indent=2) + "\n")
        write_scenario_as_run(full, sets, swaps, target)
        write_run_report(target)
        raise failed from error
    finally:
        servo_end_report = wire.stop_servo_end(end) if end is not None else None
    extra_checks = []
    if end is not None:
        plant = FmuSlave("plant", component_sources(full, full_system)["plant"])
        report.results = wire.merge_truth(report.results, end,
                                          recorded_signals(full, {**slaves, "plant": plant}))
        extra_checks = wire.checks(end, servo_end_report)
    summary = summarize(full, report, component_steps(loaded, system), extra_checks)
    if end is not None:
        summary["hardware"] = wire.describe(end, servo_end_report)
    summary.update(ran)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _write_results(report.results, out)
        from cosim.master.plots import make_plots
        summary["plots"] = [str(p) for p in make_plots(full.figures, report.results, out)]
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
        write_scenario_as_run(full, sets, swaps, out)
        summary["report"] = str(write_run_report(out))
    return summary
