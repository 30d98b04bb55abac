"""Run a scenario end to end: load, check contracts, build the execution, run, write, report.

`run_scenario` is the public entry point (also used by the sweep engine). Output folder
layout: ``summary.json``, ``results.csv``, ``results.npy``, ``*.png`` plots, ``scenario.toml``
(the scenario as run) and ``report.html`` (cosim.master.run_report).
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import re
import signal
import sys
import threading
import tempfile
import time as wallclock
from fractions import Fraction
from pathlib import Path
from typing import Callable, Mapping, Protocol, Sequence

from cosim.master.contracts import CONTRACTS, check_contract
from cosim.master.errors import (ContractError, CosimError, InitializationError, ScenarioError,
                          SimulationError)
from cosim.master.execution import Execution, FixedStepAlgorithm, RunReport, StopRequest, split_name
from cosim.master.figures import check
from cosim.master.results import write_csv, write_npy
from cosim.master.run_report import write_run_report
from cosim.master.scenario import Scenario, apply_overrides, load_scenario
from cosim.master.scratch import scratch_folder
from cosim.master.signals import make_signal
from cosim.master.slave import FmuSlave, VariableInfo
from cosim.master.ssd import SystemStructure, read_ssd
from cosim.master.verdict import HEALTH_SIGNALS, MODE_SIGNAL, health_checks, verdict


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
        raise ScenarioError(f"{scenario.path}: components.{unknown[0]} (or --swap "
                            f"{unknown[0]}=...): no such component in "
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
        if not _on_grid(float(step)):
            raise ScenarioError(f"{scenario.path}: components.{name}.step_s = {step}: must "
                                f"be a whole number of nanoseconds ({_GRID_S} s or more)")
        steps[name] = float(step)
    return steps


_GRID_S = 1e-9   # steps and stop times are exact on a nanosecond grid (`base_step`)


def _on_grid(time_s: float) -> bool:
    return time_s >= _GRID_S and abs(time_s / _GRID_S - round(time_s / _GRID_S)) < 1e-6


def check_stop_time(scenario: Scenario, steps_s: Mapping[str, float]) -> None:
    """The stop time is at least one step of every component (a component that never
    steps would run nothing) and a whole number of base steps."""
    for name, step in steps_s.items():
        if scenario.stop_time_s < step - 1e-12:
            raise ScenarioError(f"{scenario.path}: stop_time_s = {scenario.stop_time_s:g} s "
                                f"is shorter than one step of {name} ({step:g} s)")
    base_s, _ = base_step(steps_s)
    if abs(round(scenario.stop_time_s / base_s) * base_s - scenario.stop_time_s) > 1e-9:
        raise ScenarioError(f"{scenario.path}: stop_time_s = {scenario.stop_time_s:g} s is "
                            f"not a multiple of the base step {base_s:g} s")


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


_TRUE, _FALSE = ("true", "1", "yes", "on"), ("false", "0", "no", "off")


def parameter_value(info, value):
    """`value` (from the scenario file, or a ``--set`` string) as the Python value of the
    FMI variable `info`'s type.

    Raises
    ------
    ValueError
        Saying what the type expects (a finite number, a whole number, true or false).
    """
    text = value.strip() if isinstance(value, str) else None
    if info.type == "String":
        return json.dumps(value) if isinstance(value, (dict, list)) else str(value)
    if info.type == "Boolean":
        if isinstance(value, bool):
            return value
        if text is not None and text.lower() in _TRUE + _FALSE:
            return text.lower() in _TRUE
        raise ValueError(f"must be true or false, got {value!r}")
    number = value
    if text is not None:
        try:
            number = int(text) if info.type == "Integer" else float(text)
        except ValueError:
            number = None
    if isinstance(number, bool) or not isinstance(number, (int, float)):
        raise ValueError(f"must be {'a whole' if info.type == 'Integer' else 'a finite'} "
                         f"number, got {value!r}")
    if not math.isfinite(number):
        raise ValueError(f"must be a finite number, got {value!r}")
    if info.type == "Integer":
        if float(number) != int(number):
            raise ValueError(f"must be a whole number, got {value!r}")
        return int(number)
    return float(number)


class RunSetup(Protocol):
    """What the host knows of the components' parameters that the master does not (the
    robot the plant and the controller take, `cosim.robots.RobotSetup`)."""

    def start_values(self, given: Mapping[str, object],
                     variables: Mapping[str, Mapping[str, VariableInfo]]) -> dict[str, object]:
        """The start values ``component.variable -> value`` from those `given` (the
        `.ssd`'s, the scenario's and ``--set``'s), with the host's added."""

    def check(self, parameters: Mapping[str, Mapping[str, object]]) -> None:
        """Refuse (`ScenarioError`) start values, typed per component, that a component
        would refuse when initialised."""


def _parameters(scenario: Scenario, system: SystemStructure, slaves,
                setup: RunSetup | None = None) -> dict[str, dict]:
    """Start values per component: the `.ssd`'s, then the scenario's and ``--set``'s (and
    the `setup`'s), each checked against its variable (it exists, is settable, has a value
    of its type), then by the `setup`."""
    parameters: dict[str, dict] = {name: {} for name in system.components}
    given = {f"{name}.{variable}": value for name, spec in system.components.items()
             for variable, value in spec.parameters.items()}
    given.update(scenario.parameters)
    if setup is not None:
        given = setup.start_values(given, {name: slave.variables()
                                           for name, slave in slaves.items()})
    for key, value in given.items():
        component, variable = split_name(key)
        if component not in slaves:
            raise ScenarioError(f"parameter {key}: no component {component!r} (components: "
                                f"{', '.join(slaves)})")
        info = slaves[component].variables().get(variable)
        if info is None:
            raise ScenarioError(f"parameter {key}: {component} "
                                f"({slaves[component].fmu_path.name}) has no variable {variable!r}")
        where = f"parameter {key} = {value!r}"
        if info.causality not in ("parameter", "input"):
            raise ScenarioError(f"{where}: {variable} is an {info.causality} of {component}, "
                                "not a parameter")
        try:
            parameters[component][variable] = parameter_value(info, value)
        except ValueError as error:
            raise ScenarioError(f"{where}: {error}") from None
    if setup is not None:
        setup.check(parameters)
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


def signal_units(slaves: Mapping[str, FmuSlave]) -> dict[str, str]:
    """The unit of every ``component.variable``: the declared one (Real), else the bracketed
    last word of the description (FMI 2.0 gives Integer and Boolean no unit attribute: the
    registers say ``[ticks]``); ``true/false`` for a Boolean, ``mode`` for the controller's
    modes, else ``1``."""
    units = {}
    for name, slave in slaves.items():
        for variable, info in slave.variables().items():
            unit = "true/false" if info.type == "Boolean" else info.unit
            bracket = re.search(r"\[([^\]]+)\]\s*$", info.description or "")
            if not unit and bracket:
                unit = bracket.group(1).split(",")[0].strip()
            units[f"{name}.{variable}"] = unit or ("mode" if f"{name}.{variable}" == MODE_SIGNAL
                                                   else "1")
    return units


def recorded_signals(scenario: Scenario, slaves: Mapping[str, FmuSlave]) -> list[str]:
    """The scenario's recorded signals, then those the verdict reads (`HEALTH_SIGNALS`) and
    the `TRUTH_SIGNALS`, where the system has them."""
    def present(name: str) -> bool:
        component, variable = split_name(name)
        return component in slaves and variable in slaves[component].variables()

    extra = filter(present, (*HEALTH_SIGNALS, *TRUTH_SIGNALS))
    return list(dict.fromkeys([*scenario.record, *extra]))


def build_execution(scenario: Scenario, system: SystemStructure,
                    slaves: Mapping[str, FmuSlave], outside_steps_s: Mapping[str, float] = {},
                    setup: RunSetup | None = None) -> tuple[Execution, int, FixedStepAlgorithm]:
    """Wire `slaves` per `system` and `scenario` into an execution; return it, the stop tick
    and the algorithm. `outside_steps_s`: steps of components outside the master (the plant
    behind ``--hardware``) that the base step divides too, so the record keeps its times."""
    steps = {**component_steps(scenario, system), **outside_steps_s}
    check_stop_time(scenario, steps)
    base_s, multiples = base_step(steps)
    stop_tick = round(scenario.stop_time_s / base_s)
    execution = Execution(base_s)
    parameters = _parameters(scenario, system, slaves, setup)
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


class OutputFolder:
    """A run's output folder: created (with the parents it needs) and checked writable
    before anything runs; `discard` removes what was created for it when the run stops
    before its first step.

    Raises
    ------
    ScenarioError
        The path is a file, lies under a file, or cannot be created or written.
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        missing = [p for p in (self.path, *self.path.parents) if not p.exists()]
        self._created = missing[-1] if missing else None
        if self.path.exists() and not self.path.is_dir():
            raise ScenarioError(f"--out {self.path}: is a file, not a folder")
        try:
            self.path.mkdir(parents=True, exist_ok=True)
            probe = tempfile.NamedTemporaryFile(dir=self.path, prefix=".rss6-write-check-")
            probe.close()
        except OSError as error:
            self.discard()
            raise ScenarioError(f"--out {self.path}: cannot be written "
                                f"({error.strerror or error})") from None

    def discard(self) -> None:
        """Remove the folders created for this run, if nothing was written into them."""
        if self._created is None:
            return
        for folder in sorted((p for p in [self.path, *self.path.parents]
                              if p == self._created or self._created in p.parents),
                             key=lambda p: len(p.parts), reverse=True):
            try:
                folder.rmdir()
            except OSError:
                return


def open_slave(name: str, fmu_path: Path) -> FmuSlave:
    """The component `name` from `fmu_path`, its zip and model description checked.

    Raises
    ------
    ScenarioError
        Naming the component and the file: not a zip (truncated, corrupt), no
        modelDescription.xml, XML that does not parse, no co-simulation, no binary for
        this platform.
    """
    import zipfile

    where = f"component {name}: {fmu_path}"
    try:
        with zipfile.ZipFile(fmu_path) as archive:
            names = set(archive.namelist())
            broken = archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError) as error:
        raise ScenarioError(f"{where}: not a readable FMU zip ({error})") from None
    if broken is not None:
        raise ScenarioError(f"{where}: {broken} in the zip is corrupt")
    if "modelDescription.xml" not in names:
        raise ScenarioError(f"{where}: no modelDescription.xml in the FMU")
    try:
        slave = FmuSlave(name, fmu_path)
    except Exception as error:  # noqa: BLE001 - fmpy raises many kinds on a bad description
        raise ScenarioError(f"{where}: modelDescription.xml unusable "
                            f"({type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''})"
                            ) from None
    from fmpy import platform, platform_tuple, sharedLibraryExtension

    identifier = slave.model_description.coSimulation.modelIdentifier
    folder = platform_tuple if slave.model_description.fmiVersion.startswith("3") else platform
    binary = f"binaries/{folder}/{identifier}{sharedLibraryExtension}"
    if binary not in names:
        raise ScenarioError(f"{where}: no {binary} in the FMU (the model description names "
                            f"{identifier!r})")
    return slave


def check_bus_cycle(scenario: Scenario, system: SystemStructure,
                    slaves: Mapping[str, FmuSlave], setup: RunSetup | None = None) -> None:
    """Refuse a simulated bus whose cycle is longer than its control period: every cycle
    would overrun and the controller would act on readings several periods old. The cycle
    is measured on the run's bus FMU with the run's bus parameters (one step), not
    estimated. Serial mode is not checked (its cycle is wall time)."""
    bus = slaves.get("bus")
    if bus is None or not {"cycle_time", "control_period"} <= set(bus.variables()):
        return
    parameters = _parameters(scenario, system, slaves, setup)["bus"]
    if bool(parameters.get("serial_mode", False)):
        return
    probe = FmuSlave("bus-cycle-check", bus.fmu_path)      # the run's bus FMU, FMI 2 or 3
    try:
        probe.setup(0.0, None, parameters)
        probe.start()
        period_s = float(probe.get(probe.group(["control_period"]))[0])
        probe.do_step(0.0, period_s)
        cycle_s = float(probe.get(probe.group(["cycle_time"]))[0])
    except Exception as error:  # noqa: BLE001 - the bus refusing its parameters
        said = "; ".join(line for line in probe.last_log().splitlines() if line.startswith("["))
        raise InitializationError("bus", said or f"{type(error).__name__}: {error}") from None
    finally:
        probe.end()
    if cycle_s > period_s:
        settings = ", ".join(f"{k} = {parameters[k]}" for k in ("baud_rate", "read_mode",
                                                               "return_delay")
                             if k in parameters)
        raise ScenarioError(f"bus: a cycle takes {1e3 * cycle_s:.3g} ms"
                            f"{' (' + settings + ')' if settings else ''}, longer than its "
                            f"control_period {1e3 * period_s:.3g} ms: every cycle would "
                            "overrun (a faster baud_rate, bulk reads or a longer period)")


def run_scenario(scenario: str | Path, out_dir: Path | None = None,
                 sets: Mapping[str, str] | None = None, swaps: Mapping[str, Path] | None = None,
                 progress: bool | Callable[[int, int], None] = False,
                 hardware: str | None = None, record: Sequence[str] = (),
                 record_interval_s: float | None = None, setup: RunSetup | None = None) -> dict:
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
    setup : start values and checks the host adds (`RunSetup`; `rss6 run` gives the run's
        robots, `cosim.robots.RobotSetup`)

    Raises
    ------
    ScenarioError
        Malformed scenario or system, unknown names, a parameter of the wrong type or out of
        its range, a missing or unreadable FMU, an output folder that cannot be written,
        a bus that cannot keep its control period; nothing was stepped.
    InitializationError
        A component refused its parameters when initialised; nothing was stepped.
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
    outside = {} if hardware is None else {"plant": component_steps(full, full_system)["plant"]}
    check_stop_time(loaded, {**component_steps(loaded, system), **outside})
    out = OutputFolder(Path(out_dir)) if out_dir is not None else None
    end = None
    try:
        slaves = {name: open_slave(name, path) for name, path in sources.items()}
        problems = contract_problems(slaves, system)
        if problems:
            refused = ", ".join(dict.fromkeys(p.split(":")[0] for p in problems))
            raise ContractError(f"scenario {loaded.name}: {refused} refused before the first "
                                f"step ({len(problems)} problems, each below)", problems)
        execution, stop_tick, algorithm = build_execution(loaded, system, slaves, outside, setup)
        check_bus_cycle(loaded, system, slaves, setup)
        ran = provenance(loaded, slaves, sets, swaps)
        with stop_on_signals() as stop:
            if hardware is not None:
                end = (wire.start_virtual_robot(full, hardware, out.path if out else scratch_folder("rss6-wire-"), sets) if lockstep
                    else wire.ServoEnd(hardware))
            try:
                report = execution.run(stop_tick, algorithm, realtime=loaded.realtime,
                                       progress=(progress if callable(progress)
                                                 else progress_bar() if progress else None),
                                       stop=stop)
            finally:
                servo_end_report = wire.stop_servo_end(end) if end is not None else None
            extra_checks = []
            if end is not None:
                plant = FmuSlave("plant", component_sources(full, full_system)["plant"])
                report.results = wire.merge_truth(
                    report.results, end, recorded_signals(full, {**slaves, "plant": plant}))
                extra_checks = wire.checks(end, servo_end_report)
            summary = summarize(full, report, component_steps(loaded, system), extra_checks)
            if end is not None:
                summary["hardware"] = wire.describe(end, servo_end_report)
            summary.update(ran)
            return _finish(full, summary, report, out, stop, sets, swaps, signal_units(slaves))
    except InitializationError:
        if out is not None:
            out.discard()
        raise
    except SimulationError as error:
        target = out.path if out is not None else scratch_folder("rss6-failed-")
        path = _write_results(error.results, target)
        failed = error.with_results_path(path)
        (target / "summary.json").write_text(json.dumps(
            {"scenario": loaded.name, "error": str(failed), "component": error.component,
             "step": error.step, "time_s": error.time_s, "passed": False, **ran},
            indent=2) + "\n")
        write_scenario_as_run(full, sets, swaps, target)
        write_run_report(target)
        raise failed from error
    except CosimError:
        if out is not None:
            out.discard()
        raise


def _finish(scenario: Scenario, summary: dict, report: RunReport, out: OutputFolder | None,
            stop: StopRequest, sets: Mapping[str, str] | None,
            swaps: Mapping[str, Path] | None, units: Mapping[str, str]) -> dict:
    """Write a run's results, plots, `summary` and report (an interrupted run's too: what it
    computed); a stop requested while this writes marks the summary interrupted at the run's
    end."""
    if out is not None:
        _write_results(report.results, out.path)
        from cosim.master.plots import make_plots
        problems: list[str] = []
        summary["plots"] = [str(p) for p in make_plots(scenario.figures, report.results,
                                                      out.path, problems, units)]
        if problems:
            summary.setdefault("warnings", []).extend(problems)
    marked = _mark_interrupted(summary, report, stop)
    if out is not None:
        while True:
            (out.path / "summary.json").write_text(json.dumps(summary, indent=2, default=float)
                                                   + "\n")
            if marked or not stop.requested:
                break
            marked = _mark_interrupted(summary, report, stop)
        write_scenario_as_run(scenario, sets, swaps, out.path)
        summary["report"] = str(write_run_report(out.path))
    return summary


def _mark_interrupted(summary: dict, report: RunReport, stop: StopRequest) -> bool:
    """Add ``interrupted_at_s`` and a failed ``completed`` check when a stop was requested."""
    if not stop.requested:
        return False
    at_s = report.interrupted_at_s if report.interrupted_at_s is not None else summary["stop_time_s"]
    summary["interrupted_at_s"] = at_s
    summary["interrupted_by"] = stop.reason
    summary["checks"].append(check("completed", at_s, summary["stop_time_s"], "s", False,
                                   f"stopped by {stop.reason} at t = {at_s:.6g} s",
                                   kind="health"))
    summary["failed_checks"].append("completed")
    summary["passed"] = False
    return True


@contextlib.contextmanager
def stop_on_signals(signals=(signal.SIGINT, signal.SIGTERM)):
    """Within: SIGINT and SIGTERM request a stop at the current step (`StopRequest`) instead
    of raising wherever the main thread is (an FMU's Python, a write of the results).
    Off the main thread (a Dask worker's) no handler can be set: nothing changes."""
    stop = StopRequest()
    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {number: signal.getsignal(number) for number in signals}

    def request(number, frame):
        stop.request(signal.Signals(number).name)

    for number in signals:
        signal.signal(number, request)
    try:
        yield stop
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
