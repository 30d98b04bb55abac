"""Scenario files: a TOML that names an `.ssd` system and says how to run it.

Keys (every path relative to the scenario file; times in s)::

    description = "one line for `rss6 scenarios`"
    system = "system.ssd"
    stop_time_s = 10.0
    algorithm = "gauss-seidel"            # or "jacobi"
    order = ["controller", "bus", "plant"]  # causal order (default: the .ssd's order)
    realtime = false                      # pace to the wall clock, report overruns
    [components.plant]                    # per component, all optional
    source = "../fmus/build/Rss6Plant.fmu"  # swap by path
    step_s = 0.001                        # overrides the .ssd's step annotation
    [parameters]                          # start values, "component.variable" = value
    "controller.K_x" = 200.0
    [[signals]]                           # input signals (cosim.master.signals for the kinds)
    target = "plant.ext_force[1]"
    kind = "pulse"
    start_s = 1.0
    width_s = 0.05
    amplitude = 5.0
    [record]
    interval_s = 0.01
    signals = ["plant.pose[1]", "controller.pose_cmd[1]"]
    [figures]                             # which pass figures to compute (cosim.master.figures)
    kind = "tracking"                     # its options follow (amplitude_m, settle_s, ...)
    also = ["id_check"]                   # further kinds, reported beside the verdict
    [compare]                             # regression tolerances against the reference
    default_abs = 1e-6
    signals = { "plant.pose[1]" = 1e-5 }
    [expect]                              # the run's health (cosim.master.verdict), all optional
    modes = ["TRACKING", "COLLISION_STOP", "RECOVERING", "TRACKING"]  # default ["TRACKING"]
    end_modes = ["TRACKING"]              # default: any but COMPLIANT and FAULT
    bus_fault_windows_s = [[1.0, 1.5]]    # bus_ok may be false here (default: nowhere)
    max_bus_errors = 0                    # bus error_count over the run (default 0)

`apply_overrides` applies ``--set`` (``component.parameter=value``, or ``scenario.KEY=value``
for any key above, checked as the file is) and ``--swap`` (``role=path.fmu``).
"""
from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from cosim.master.contracts import MODE_NAMES
from cosim.master.errors import ScenarioError
from cosim.master.execution import ALGORITHMS
from cosim.master.figures import figures_problem
from cosim.master.signals import make_signal

_TOP_KEYS = {"description", "system", "stop_time_s", "algorithm", "order", "realtime",
             "components", "parameters", "signals", "record", "figures", "compare",
             "expect"}
_COMPONENT_KEYS = {"source", "step_s"}
_RECORD_KEYS = {"interval_s", "signals"}
_COMPARE_KEYS = {"default_abs", "default_rel", "signals"}
_EXPECT_KEYS = {"modes", "end_modes", "bus_fault_windows_s", "max_bus_errors"}


@dataclass
class Expectations:
    """What a healthy run of the scenario looks like (``[expect]``; cosim.master.verdict checks it).

    modes : the controller's modes in the order the run should show them, repeats merged
    end_modes : the modes the run may end in
    bus_fault_windows_s : (start, end) intervals in which ``bus_ok`` may be false, s
    max_bus_errors : the bus's ``error_count`` allowed at the end of the run
    """

    modes: list[str] = field(default_factory=lambda: ["TRACKING"])
    end_modes: list[str] = field(
        default_factory=lambda: [m for m in MODE_NAMES if m not in ("COMPLIANT", "FAULT")])
    bus_fault_windows_s: list[tuple[float, float]] = field(default_factory=list)
    max_bus_errors: int = 0


@dataclass
class Scenario:
    """A loaded scenario; see the module docstring for what each field means."""

    name: str
    path: Path
    description: str
    system: Path
    stop_time_s: float
    algorithm: str = "gauss-seidel"
    order: list[str] | None = None
    realtime: bool = False
    components: dict[str, dict] = field(default_factory=dict)
    parameters: dict[str, object] = field(default_factory=dict)
    signals: list[dict] = field(default_factory=list)
    record_interval_s: float | None = None
    record: list[str] = field(default_factory=list)
    figures: dict = field(default_factory=dict)
    compare: dict = field(default_factory=dict)
    expect: Expectations = field(default_factory=Expectations)
    declared_stop_time_s: float | None = None  # the file's stop time (before --set)
    data: dict = field(default_factory=dict, repr=False)  # the parsed file, for --set


def _fail(path: Path, key: str, message: str) -> ScenarioError:
    return ScenarioError(f"{path}: {key}: {message}")


def _expect(path: Path, key: str, value, kinds, what: str):
    kinds = kinds if isinstance(kinds, tuple) else (kinds,)
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise _fail(path, key, f"must be {what}, got {value!r}")
    return value


def load_scenario(path: str | Path) -> Scenario:
    """Read and check the scenario at `path`.

    Raises
    ------
    ScenarioError
        Unreadable file, TOML syntax error (with line and column), unknown or missing key,
        wrong type, a signal with bad keys; the message names the file and the key.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file (`rss6 scenarios` lists the "
                            "committed ones)") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: cannot read the scenario ({error})") from None
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{path}: TOML syntax error: {error}") from error
    return scenario_from_dict(data, path)


def scenario_from_dict(data: Mapping, path: Path) -> Scenario:
    """Check `data` (a parsed scenario file at `path`) and build the `Scenario`."""
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise _fail(path, unknown[0], f"unknown key (known: {', '.join(sorted(_TOP_KEYS))})")
    for key in ("description", "system", "stop_time_s"):
        if key not in data:
            raise _fail(path, key, "missing")
    description = _expect(path, "description", data["description"], str, "a string")
    system = path.parent / _expect(path, "system", data["system"], str, "a path string")
    stop = _positive(path, "stop_time_s", data["stop_time_s"])
    algorithm = data.get("algorithm", "gauss-seidel")
    if algorithm not in ALGORITHMS:
        raise _fail(path, "algorithm", f"must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}")
    order = data.get("order")
    if order is not None and not (isinstance(order, list) and all(isinstance(o, str) for o in order)):
        raise _fail(path, "order", "must be a list of component names")
    realtime = _expect(path, "realtime", data.get("realtime", False), bool, "true or false")

    components = {}
    for name, table in _expect(path, "components", data.get("components", {}), dict,
                               "a table").items():
        key = f"components.{name}"
        _expect(path, key, table, dict, "a table")
        bad = sorted(set(table) - _COMPONENT_KEYS)
        if bad:
            raise _fail(path, f"{key}.{bad[0]}", f"unknown key (known: {', '.join(sorted(_COMPONENT_KEYS))})")
        entry = {}
        if "source" in table:
            entry["source"] = path.parent / _expect(path, f"{key}.source", table["source"], str,
                                                    "a path string")
        if "step_s" in table:
            entry["step_s"] = _positive(path, f"{key}.step_s", table["step_s"])
        components[name] = entry

    parameters = dict(_expect(path, "parameters", data.get("parameters", {}), dict, "a table"))
    for name in parameters:
        if "." not in name:
            raise _fail(path, f"parameters.{name}", "must be named component.variable")

    signals = []
    for index, spec in enumerate(_expect(path, "signals", data.get("signals", []), list,
                                         "an array of tables ([[signals]])")):
        key = f"signals[{index}]"
        _expect(path, key, spec, dict, "a table")
        if not isinstance(spec.get("target"), str) or "." not in spec["target"]:
            raise _fail(path, f"{key}.target", "missing or not of the form component.variable")
        try:
            make_signal(spec)
        except (ValueError, TypeError) as error:
            raise _fail(path, f"{key} ({spec['target']})", str(error)) from error
        signals.append(dict(spec))

    record = _expect(path, "record", data.get("record", {}), dict, "a table")
    bad = sorted(set(record) - _RECORD_KEYS)
    if bad:
        raise _fail(path, f"record.{bad[0]}", f"unknown key (known: {', '.join(sorted(_RECORD_KEYS))})")
    recorded = record.get("signals", [])
    if not (isinstance(recorded, list) and all(isinstance(r, str) and "." in r for r in recorded)):
        raise _fail(path, "record.signals", "must be a list of component.variable names")
    repeated = sorted({r for r in recorded if recorded.count(r) > 1})
    if repeated:
        raise _fail(path, "record.signals", f"{repeated[0]} is listed more than once")
    interval = record.get("interval_s")
    if interval is not None:
        interval = _positive(path, "record.interval_s", interval)

    compare = _expect(path, "compare", data.get("compare", {}), dict, "a table")
    bad = sorted(set(compare) - _COMPARE_KEYS)
    if bad:
        raise _fail(path, f"compare.{bad[0]}", f"unknown key (known: {', '.join(sorted(_COMPARE_KEYS))})")
    figures = _expect(path, "figures", data.get("figures", {}), dict, "a table")
    problem = figures_problem(figures)
    if problem:
        raise _fail(path, f"figures.{problem[0]}", problem[1])

    return Scenario(path.stem, path, description, system, stop, algorithm, order, realtime,
                    components, parameters, signals, interval, list(recorded), dict(figures),
                    dict(compare), _expectations(path, data.get("expect", {})), stop,
                    copy.deepcopy(dict(data)))


def _positive(path: Path, key: str, value) -> float:
    """`value` as a positive finite number of seconds."""
    number = float(_expect(path, key, value, (int, float), "a number"))
    if not (number > 0.0 and math.isfinite(number)):
        raise _fail(path, key, f"must be a positive finite number, got {value!r}")
    return number


def _expectations(path: Path, table) -> Expectations:
    """The ``[expect]`` table, checked (`Expectations` for the keys)."""
    table = _expect(path, "expect", table, dict, "a table")
    bad = sorted(set(table) - _EXPECT_KEYS)
    if bad:
        raise _fail(path, f"expect.{bad[0]}", f"unknown key (known: {', '.join(sorted(_EXPECT_KEYS))})")
    expect = Expectations()
    for key in ("modes", "end_modes"):
        if key in table:
            modes = table[key]
            if not (isinstance(modes, list) and modes and all(m in MODE_NAMES for m in modes)):
                raise _fail(path, f"expect.{key}", f"must be a non-empty list of modes out of "
                            f"{', '.join(MODE_NAMES)}, got {modes!r}")
            setattr(expect, key, list(modes))
    windows = table.get("bus_fault_windows_s", [])
    if not (isinstance(windows, list) and all(
            isinstance(w, list) and len(w) == 2
            and all(isinstance(t, (int, float)) and not isinstance(t, bool) for t in w)
            and 0.0 <= w[0] <= w[1] < float("inf") for w in windows)):
        raise _fail(path, "expect.bus_fault_windows_s", "must be a list of [start_s, end_s] "
                    f"pairs with 0 <= start_s <= end_s, got {windows!r}")
    expect.bus_fault_windows_s = [(float(a), float(b)) for a, b in windows]
    errors = _expect(path, "expect.max_bus_errors", table.get("max_bus_errors", 0), int,
                     "a whole number")
    if errors < 0:
        raise _fail(path, "expect.max_bus_errors", f"must be >= 0, got {errors}")
    expect.max_bus_errors = errors
    return expect


def _set_value(text: str):
    """A ``--set`` value as the scenario file would give it: a TOML value (``2.5``,
    ``true``, ``nan``, ``[[1.0, 1.5]]``), else the text as a string."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(scenario: Scenario, sets: Mapping[str, str] | None = None,
                    swaps: Mapping[str, Path] | None = None) -> Scenario:
    """A copy of `scenario` with ``--set`` values and ``--swap`` FMUs applied.

    `sets` keys are ``component.parameter`` (values kept as strings; the runner checks and
    converts them by the variable's type) or ``scenario.<key>``: any key of the scenario
    file, dotted into its tables (``scenario.stop_time_s``, ``scenario.realtime``,
    ``scenario.components.plant.step_s``, ``scenario.expect.max_bus_errors``), its value
    read as TOML and checked as the file is.

    Raises
    ------
    ScenarioError
        Naming the ``--set NAME=VALUE`` or ``--swap ROLE=PATH`` and what is expected.
    """
    data = copy.deepcopy(scenario.data)
    parameters = {}
    for key, value in (sets or {}).items():
        where = f"--set {key}={value}"
        component, dot, variable = key.partition(".")
        if not dot or not variable or not component:
            raise ScenarioError(f"{where}: the name must be component.parameter or "
                                "scenario.KEY")
        if component != "scenario":
            parameters[key] = value
            continue
        *tables, leaf = variable.split(".")
        node = data
        for table in tables:
            node = node.setdefault(table, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"{where}: {table} is not a table of the scenario")
        node[leaf] = _set_value(value)
        try:
            scenario_from_dict(data, scenario.path)
        except ScenarioError as error:
            raise ScenarioError(f"{where}: {str(error).removeprefix(f'{scenario.path}: ')}"
                                ) from None
    result = scenario_from_dict(data, scenario.path)
    result.declared_stop_time_s = scenario.declared_stop_time_s
    result.parameters.update(parameters)
    for role, fmu in (swaps or {}).items():
        if not Path(fmu).is_file():
            raise ScenarioError(f"--swap {role}={fmu}: no such FMU file")
        result.components.setdefault(role, {})["source"] = Path(fmu).resolve()
    return result
