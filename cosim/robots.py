"""The robots of a run: the plant's truth and the controller's nominal model.

Both FMUs take their robot through parameters, so a run can give them any robot file
without rebuilding: the plant loads ``robot_file`` with ``robot_overrides`` over it
(`models.params.load_robot`), the controller has one parameter per robot.toml key (lists as
1-based ``key[i]``; fmus/controller/generate.py and controller/src/cascade.c's settings
table). `rss6 run --robot FILE` sets the truth and the nominal model, `--nominal FILE` the
nominal model alone; ``robot.<key>`` and ``nominal.<key>`` sets change one key of either
(the sweeps' mismatch studies set the truth this way, docs/sweeps.md). A file with every key
stands alone; a partial file is an overlay, merged over the run's robot (for `--nominal`)
or models/robot.toml (for `--robot`).
"""
from __future__ import annotations

import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

ROBOT_FILE_VARIABLES = ("robot_file", "robot_overrides")   # how the plant takes its robot
TRUTH_PREFIX, NOMINAL_PREFIX = "robot.", "nominal."         # sets of one key of either robot

from cosim.master.errors import ScenarioError
from models.params import (SCHEMA, ParameterError, RobotParams, check_parameter, flatten,
                           load_robot, parse_overrides)


@dataclass(frozen=True)
class RobotSource:
    """A robot as the plant loads it: a full robot file (None: models/robot.toml) and
    dotted-key overrides over it."""

    file: Path | None = None
    overrides: Mapping[str, Any] = field(default_factory=dict)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "RobotSource":
        return RobotSource(self.file, {**self.overrides, **overrides})

    def load(self) -> RobotParams:
        """The robot, validated (`ParameterError` names the file and the key)."""
        return load_robot(self.file, dict(self.overrides) or None)


def read_robot_file(path: str | Path, base: RobotSource = RobotSource()) -> RobotSource:
    """The robot of file `path`: the file alone if it has every robot.toml key, else its
    keys as overrides over `base` (an overlay). Checked as the plant will check it.

    Raises
    ------
    ParameterError
        The file is missing, not TOML, has an unknown key, or the robot is invalid; the
        message names the file and the key.
    """
    path = Path(path)
    try:
        flat = flatten(tomllib.loads(path.read_text()))
    except FileNotFoundError:
        raise ParameterError(f"{path}: robot file not found") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ParameterError(f"{path}: not a readable robot file ({error})") from None
    unknown = sorted(set(flat) - set(SCHEMA))
    if unknown:
        raise ParameterError(f"{path}: {unknown[0]}: unknown parameter (robot.toml keys only)")
    source = (RobotSource(path.resolve()) if set(SCHEMA) <= set(flat)
              else base.with_overrides(flat))
    try:
        source.load()
    except ParameterError as error:
        message = str(error)
        raise ParameterError(message if str(path) in message else f"{path}: {message}") from None
    return source


def plant_parameters(truth: RobotSource, given: Mapping[str, Any]) -> dict[str, str]:
    """The plant's ``robot_file`` and ``robot_overrides`` for `truth`, with overrides the
    run already gives the plant (`given`, a scenario's or ``--set``'s) kept beneath."""
    earlier = parse_overrides(str(given.get("robot_overrides", "")))
    file = truth.file if truth.file is not None else given.get("robot_file") or None
    return {"robot_file": str(file) if file else "",
            "robot_overrides": json.dumps({**earlier, **truth.overrides}, sort_keys=True)}


def controller_parameters(robot: RobotParams, variables: Mapping[str, Any]) -> dict[str, Any]:
    """Every robot.toml key of `robot` that the component has as a parameter (its
    `variables`: name -> VariableInfo), element by element for lists."""
    values: dict[str, Any] = {}
    for key, value in robot.values.items():
        names = ([(f"{key}[{i}]", item) for i, item in enumerate(value, 1)]
                 if isinstance(value, list) else [(key, value)])
        for name, item in names:
            info = variables.get(name)
            if info is not None and info.causality == "parameter":
                values[name] = item
    return values


class RobotSetup:
    """The run's robots as start values, and the checks of robot parameters: a
    `cosim.master.runner.RunSetup`.

    Parameters
    ----------
    truth : the plant's robot (None: as the plant is built, models/robot.toml)
    nominal : the controller's model (None: as it is built, models/robot.toml)
    """

    def __init__(self, truth: RobotSource | None = None, nominal: RobotSource | None = None):
        self.truth, self.nominal = truth, nominal

    def start_values(self, given, variables):
        values = dict(given)
        plants = [name for name, table in variables.items()
                  if set(ROBOT_FILE_VARIABLES) <= set(table)]
        if self.nominal is not None:
            robot = self.nominal.load()
            for name, table in variables.items():
                if name not in plants:
                    for variable, value in controller_parameters(robot, table).items():
                        values.setdefault(f"{name}.{variable}", value)   # the scenario's win
        if self.truth is not None:
            if not plants:
                raise ScenarioError("--robot / robot.<key>: no component of this system takes "
                                    f"a robot ({' and '.join(ROBOT_FILE_VARIABLES)})")
            for name in plants:
                earlier = {v: given[f"{name}.{v}"] for v in ROBOT_FILE_VARIABLES
                           if f"{name}.{v}" in given}
                values.update({f"{name}.{v}": value for v, value in
                               plant_parameters(self.truth, earlier).items()})
        return values

    def check(self, parameters):
        """A parameter named after a robot.toml key (the controller's) within the robot
        schema, as the plant checks its robot file; a component's ``robot_file`` and
        ``robot_overrides`` loaded as the plant will load them."""
        for component, values in parameters.items():
            for variable, value in values.items():
                if variable.partition("[")[0] in SCHEMA:
                    try:
                        check_parameter(variable, value)
                    except ParameterError as error:
                        raise ScenarioError(
                            f"parameter {component}.{variable} = {value!r}: "
                            f"{str(error).removeprefix(f'{variable}: ')} (the robot "
                            "schema, as the plant checks it)") from None
            if any(v in values for v in ROBOT_FILE_VARIABLES):
                file, text = values.get("robot_file", ""), values.get("robot_overrides", "")
                try:
                    load_robot(file or None, parse_overrides(str(text)) or None)
                except ParameterError as error:
                    raise ScenarioError(f"{component} robot (robot_file = {file!r}, "
                                        f"robot_overrides = {text!r}): {error}") from None


def split_robot_sets(sets: Mapping[str, str]) -> tuple[dict[str, str], dict, dict]:
    """(the other sets, ``robot.<key>`` values, ``nominal.<key>`` values): a value is read
    as JSON (numbers, lists), else kept as text."""
    rest, truth, nominal = {}, {}, {}
    for name, text in sets.items():
        for prefix, table in ((TRUTH_PREFIX, truth), (NOMINAL_PREFIX, nominal)):
            if name.startswith(prefix):
                key = name[len(prefix):]
                if key not in SCHEMA:
                    raise ScenarioError(f"--set {name}={text}: {key!r} is not a robot.toml key")
                try:
                    table[key] = json.loads(text)
                except json.JSONDecodeError:
                    table[key] = text
                break
        else:
            rest[name] = text
    return rest, truth, nominal


def robot_setup(robot: str | Path | None = None, nominal: str | Path | None = None,
                truth_sets: Mapping[str, Any] | None = None,
                nominal_sets: Mapping[str, Any] | None = None) -> RobotSetup:
    """The run's robots from `robot` (a robot file or overlay: the plant's truth and the
    controller's model), `nominal` (a file or an overlay over the run's robot: the
    controller's model alone) and single keys of either (`split_robot_sets`).

    Raises
    ------
    ScenarioError
        Naming the option, the file and the key.
    """
    try:
        base = read_robot_file(robot) if robot is not None else None
        model = read_robot_file(nominal, base or RobotSource()) if nominal is not None else base
        truth = (base or RobotSource()).with_overrides(truth_sets) if truth_sets else base
        if nominal_sets:
            model = (model or RobotSource()).with_overrides(nominal_sets)
        for source, option in ((truth, "--robot / robot.<key>"), (model, "--nominal / nominal.<key>")):
            if source is not None:
                try:
                    source.load()
                except ParameterError as error:
                    raise ParameterError(f"{option}: {error}") from None
    except ParameterError as error:
        raise ScenarioError(str(error)) from None
    return RobotSetup(truth, model)
