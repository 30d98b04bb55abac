"""Study files: load a study TOML, validate every entry, name the entry that is wrong.

A study names a scenario, the parameters to vary, the figures to collect from each run's
summary and the plots to draw. The format is documented in ``docs/sweeps.md``; in short::

    [study]
    name = "mismatch_wrench"
    scenario = "wrench_static"        # scenarios/<name>.toml, or a path
    samples = 100                     # random draws per grid point (1 if nothing is drawn)
    seed = 8
    runner = "cosim.sweep.engine:run_scenario"   # the default: one co-simulation per run
    plant = "mujoco"                  # optional: the plant FMU by name (cosim.master.paths.PLANT_FMUS)

    [parameters.crank_mass_scale]     # the key is the parameter's column in the table
    set = "robot.inertia.crank.mass"  # robot.<key>: the plant's true robot; else component.param
                                      # (or a list of such targets, all set to the value)
    scale = true                      # the value multiplies the nominal robot value
    uniform = [0.9, 1.1]              # or normal = [mean, std], integers = [low, high],
                                      # choice = [...] (drawn),
                                      # values = [...], linspace = [start, stop, count] (grid)
    [figures]
    error_pct = "max_error_pct"       # column = key of the run's summary

    [[plots]]
    kind = "histogram"                # histogram | scatter | stability
    figure = "error_pct"

This module is pure apart from reading the file.
"""
from __future__ import annotations

import importlib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from models.params import ParameterError, load_robot
from cosim.master.paths import PLANT_FMUS
from cosim.master.paths import REPO_ROOT

SCENARIO_DIR = REPO_ROOT / "scenarios"
ROBOT_PREFIX = "robot."
GRID_KINDS = ("values", "linspace")
DRAW_KINDS = ("uniform", "normal", "integers", "choice")
PLOT_KINDS = ("histogram", "scatter", "stability")
RESERVED_COLUMNS = ("run_id", "status", "error")
DEFAULT_RUNNER = "cosim.sweep.engine:run_scenario"
# runners that co-simulate the study's scenario (and so need it, and its FMUs on each worker)
SCENARIO_RUNNERS = (DEFAULT_RUNNER, "cosim.sweep.stability:impedance_stability")


class StudyError(ValueError):
    """A study file is malformed; the message names the file and the entry."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)


@dataclass(frozen=True)
class Parameter:
    """One varied parameter.

    Attributes
    ----------
    name : str
        Column name in the results table.
    targets : tuple of str
        What it sets, each ``robot.<dotted key>`` (the plant's true robot) or
        ``<component>.<parameter>`` (passed to the master's ``sets``); all get the same value.
    kind : str
        ``values`` or ``linspace`` (a grid axis), ``uniform``, ``normal``, ``integers``
        (both bounds included) or ``choice`` (drawn).
    spec : tuple
        The kind's arguments as written in the file.
    scale : bool
        For robot targets: the value multiplies the nominal value instead of replacing it.
    """

    name: str
    targets: tuple[str, ...]
    kind: str
    spec: tuple
    scale: bool = False

    @property
    def is_grid(self) -> bool:
        return self.kind in GRID_KINDS


@dataclass(frozen=True)
class Plot:
    """One plot to draw from the results table.

    Attributes
    ----------
    kind : str
        ``histogram`` (of ``figure``), ``scatter`` (``figure`` against parameter ``x``) or
        ``stability`` (outcome ``figure`` over the grid ``x`` by ``y`` with the predicted
        boundary).
    figure : str
        A figure column.
    x, y : str or None
        Parameter columns.
    """

    kind: str
    figure: str
    x: str | None = None
    y: str | None = None


@dataclass(frozen=True)
class Study:
    """A validated study.

    Attributes
    ----------
    name : str
        Study name (file stem by default), used for output names and task keys.
    scenario : Path
        The scenario file every run starts from.
    parameters : tuple of Parameter
        In file order.
    figures : dict
        Column name -> summary key.
    plots : tuple of Plot
    samples : int
        Random draws per grid point.
    seed : int
        Seed of the numpy Generator that makes the draws.
    sets : dict
        Fixed ``component.parameter -> value`` applied to every run.
    runner : str
        The run function, ``package.module:function`` with the signature
        ``run_one(scenario, sets, swaps) -> summary``; the co-simulation master by default.
    prediction : str or None
        For stability studies: the figure column that holds the analysis's predicted outcome
        of each run, compared with the co-simulated one.
    plant : str or None
        The plant by name (``cosim.master.paths.PLANT_FMUS``) instead of the scenario system's.
    source : Path or None
        The file it was read from.
    """

    name: str
    scenario: Path
    parameters: tuple[Parameter, ...]
    figures: dict[str, str]
    plots: tuple[Plot, ...] = ()
    samples: int = 1
    seed: int = 0
    sets: dict[str, str] = field(default_factory=dict)
    runner: str = DEFAULT_RUNNER
    prediction: str | None = None
    plant: str | None = None
    source: Path | None = None

    @property
    def grid_parameters(self) -> tuple[Parameter, ...]:
        return tuple(p for p in self.parameters if p.is_grid)

    @property
    def drawn_parameters(self) -> tuple[Parameter, ...]:
        return tuple(p for p in self.parameters if not p.is_grid)


def resolve_scenario(name_or_path: str, base_dir: Path) -> Path:
    """The scenario file a study names: ``scenarios/<name>.toml`` or a path (relative to the
    study file's folder, then to the repository)."""
    if "/" not in name_or_path and not name_or_path.endswith(".toml"):
        return SCENARIO_DIR / f"{name_or_path}.toml"
    path = Path(name_or_path)
    if path.is_absolute():
        return path
    beside = base_dir / path
    return beside if beside.exists() else REPO_ROOT / path


def resolve_runner(dotted: Any, where: str) -> Callable:
    """The run function a study names as ``package.module:function``.

    Raises
    ------
    StudyError
        If it cannot be imported or is not callable.
    """
    if not isinstance(dotted, str) or dotted.count(":") != 1:
        raise StudyError(f"{where}: must be 'package.module:function', got {dotted!r}")
    module_name, function_name = dotted.split(":")
    try:
        function = getattr(importlib.import_module(module_name), function_name)
    except (ImportError, AttributeError) as error:
        raise StudyError(f"{where}: cannot load {dotted!r}: {error}") from None
    if not callable(function):
        raise StudyError(f"{where}: {dotted!r} is not a function")
    return function


def _require(table: Mapping[str, Any], key: str, kind: type | tuple[type, ...], where: str) -> Any:
    if key not in table:
        raise StudyError(f"{where}: missing '{key}'")
    value = table[key]
    if isinstance(value, bool) and bool not in (kind if isinstance(kind, tuple) else (kind,)):
        raise StudyError(f"{where}.{key}: must be {_kind_name(kind)}, got {value!r}")
    if not isinstance(value, kind):
        raise StudyError(f"{where}.{key}: must be {_kind_name(kind)}, got {value!r}")
    return value


def _kind_name(kind: type | tuple[type, ...]) -> str:
    kinds = kind if isinstance(kind, tuple) else (kind,)
    return " or ".join(k.__name__ for k in kinds)


def _check_unknown(table: Mapping[str, Any], allowed: tuple[str, ...], where: str) -> None:
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise StudyError(f"{where}: unknown entr{'y' if len(unknown) == 1 else 'ies'} "
                         f"{unknown} (allowed: {list(allowed)})")


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f"{where}: must be a finite number, got {value!r}")
    return float(value)


def _parse_distribution(kind: str, spec: Any, where: str) -> tuple:
    if not isinstance(spec, list) or not spec:
        raise StudyError(f"{where}.{kind}: must be a non-empty list, got {spec!r}")
    if kind in ("values", "choice"):
        for item in spec:
            if not isinstance(item, (int, float, str, bool)):
                raise StudyError(f"{where}.{kind}: items must be numbers, strings or booleans, "
                                 f"got {item!r}")
        return tuple(spec)
    if kind == "linspace":
        if len(spec) != 3:
            raise StudyError(f"{where}.linspace: must be [start, stop, count], got {spec!r}")
        start, stop = (_number(v, f"{where}.linspace") for v in spec[:2])
        count = spec[2]
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise StudyError(f"{where}.linspace: count must be a whole number >= 1, got {count!r}")
        return (start, stop, count)
    if len(spec) != 2:
        names = "[mean, std]" if kind == "normal" else "[low, high]"
        raise StudyError(f"{where}.{kind}: must be {names}, got {spec!r}")
    if kind == "integers":
        if any(isinstance(v, bool) or not isinstance(v, int) for v in spec) or spec[0] > spec[1]:
            raise StudyError(f"{where}.integers: must be whole numbers [low, high] with "
                             f"low <= high, got {spec!r}")
        return tuple(spec)
    first, second = (_number(v, f"{where}.{kind}") for v in spec)
    if kind == "uniform" and not first < second:
        raise StudyError(f"{where}.uniform: low {first} must be below high {second}")
    if kind == "normal" and second < 0.0:
        raise StudyError(f"{where}.normal: std must be >= 0, got {second}")
    return (first, second)


def _parse_parameter(name: str, table: Any, where: str) -> Parameter:
    if not isinstance(table, dict):
        raise StudyError(f"{where}: must be a table, got {table!r}")
    _check_unknown(table, ("set", "scale") + GRID_KINDS + DRAW_KINDS, where)
    given = _require(table, "set", (str, list), where)
    targets = tuple(given) if isinstance(given, list) else (given,)
    if not targets or any(not isinstance(t, str) or "." not in t for t in targets):
        raise StudyError(f"{where}.set: must be 'robot.<key>' or '<component>.<parameter>', "
                         f"or a list of them, got {given!r}")
    kinds = [k for k in GRID_KINDS + DRAW_KINDS if k in table]
    if len(kinds) != 1:
        raise StudyError(f"{where}: needs exactly one of {list(GRID_KINDS + DRAW_KINDS)}, "
                         f"got {kinds}")
    scale = table.get("scale", False)
    if not isinstance(scale, bool):
        raise StudyError(f"{where}.scale: must be true or false, got {scale!r}")
    if scale and not all(t.startswith(ROBOT_PREFIX) for t in targets):
        raise StudyError(f"{where}.scale: only robot.<key> targets have a nominal value to scale")
    spec = _parse_distribution(kinds[0], table[kinds[0]], where)
    if kinds[0] in ("values", "choice"):
        sorts = {"boolean" if isinstance(v, bool) else "string" if isinstance(v, str)
                 else "number" for v in spec}
        if len(sorts) > 1:
            raise StudyError(f"{where}.{kinds[0]}: items must be all numbers, all strings or "
                             f"all booleans, got {', '.join(sorted(sorts))}: {list(spec)!r}")
        if scale and sorts != {"number"}:
            raise StudyError(f"{where}.{kinds[0]}: scale = true multiplies the nominal value, "
                             f"so the items must be numbers, got {list(spec)!r}")
    return Parameter(name=name, targets=targets, kind=kinds[0], spec=spec, scale=scale)


def _check_robot_targets(parameters: tuple[Parameter, ...], where: str) -> None:
    """Every robot target must name a parameter of models/robot.toml (checked by its loader)."""
    nominal = load_robot()
    for parameter in parameters:
        for target in parameter.targets:
            if not target.startswith(ROBOT_PREFIX):
                continue
            key = target[len(ROBOT_PREFIX):]
            try:
                value = nominal[key]
            except ParameterError:
                raise StudyError(f"{where}.{parameter.name}.set: '{key}' is not a robot "
                                 "parameter (see models/robot.toml)") from None
            if parameter.scale and isinstance(value, str):
                raise StudyError(f"{where}.{parameter.name}.scale: '{key}' is not numeric")


def _parse_plot(table: Any, columns: set[str], figures: set[str], where: str) -> Plot:
    if not isinstance(table, dict):
        raise StudyError(f"{where}: must be a table, got {table!r}")
    _check_unknown(table, ("kind", "figure", "x", "y"), where)
    kind = _require(table, "kind", str, where)
    if kind not in PLOT_KINDS:
        raise StudyError(f"{where}.kind: must be one of {list(PLOT_KINDS)}, got {kind!r}")
    figure = _require(table, "figure", str, where)
    if figure not in figures:
        raise StudyError(f"{where}.figure: '{figure}' is not a figure of this study "
                         f"(figures: {sorted(figures)})")
    needed = {"histogram": (), "scatter": ("x",), "stability": ("x", "y")}[kind]
    axes = {}
    for axis in ("x", "y"):
        if axis in needed:
            axes[axis] = _require(table, axis, str, where)
            if axes[axis] not in columns:
                raise StudyError(f"{where}.{axis}: '{axes[axis]}' is not a parameter of this "
                                 f"study (parameters: {sorted(columns)})")
        elif axis in table:
            raise StudyError(f"{where}.{axis}: a {kind} plot has no {axis} axis")
    return Plot(kind=kind, figure=figure, **axes)


def parse_study(document: Mapping[str, Any], source: Path | None = None) -> Study:
    """Validate a parsed study document.

    Parameters
    ----------
    document : mapping
        The TOML document.
    source : Path, optional
        Where it came from (names the study by default, and anchors relative scenario paths).

    Returns
    -------
    Study

    Raises
    ------
    StudyError
        Naming the first entry that is wrong.
    """
    origin = str(source) if source is not None else "study"
    _check_unknown(document, ("study", "parameters", "figures", "plots", "sets"), origin)
    head = document.get("study")
    if not isinstance(head, dict):
        raise StudyError(f"{origin}: missing [study] table")
    where = f"{origin}: study"
    _check_unknown(head, ("name", "scenario", "description", "samples", "seed", "prediction",
                          "runner", "plant"), where)
    name = head.get("name", source.stem if source is not None else None)
    if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
        raise StudyError(f"{where}.name: must be letters, digits, '_' or '-', got {name!r}")
    base_dir = source.parent if source is not None else REPO_ROOT
    scenario = resolve_scenario(_require(head, "scenario", str, where), base_dir)
    samples = head.get("samples", 1)
    seed = head.get("seed", 0)
    for key, value in (("samples", samples), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < (1 if key == "samples" else 0):
            raise StudyError(f"{where}.{key}: must be a whole number >= "
                             f"{1 if key == 'samples' else 0}, got {value!r}")

    table = document.get("parameters", {})
    if not isinstance(table, dict) or not table:
        raise StudyError(f"{origin}: [parameters] must hold at least one parameter table")
    parameters = tuple(_parse_parameter(key, value, f"{origin}: parameters.{key}")
                       for key, value in table.items())
    _check_robot_targets(parameters, f"{origin}: parameters")
    if not any(not p.is_grid for p in parameters) and samples != 1:
        raise StudyError(f"{where}.samples: {samples} draws per grid point, but no parameter "
                         "is drawn (use uniform, normal or choice, or samples = 1)")

    figures = document.get("figures")
    if not isinstance(figures, dict) or not figures:
        raise StudyError(f"{origin}: [figures] must map at least one column to a summary key")
    for column, key in figures.items():
        if not isinstance(key, str):
            raise StudyError(f"{origin}: figures.{column}: must be a summary key, got {key!r}")
    columns = [p.name for p in parameters] + list(figures)
    clashes = sorted({c for c in columns if columns.count(c) > 1 or c in RESERVED_COLUMNS})
    if clashes:
        raise StudyError(f"{origin}: column names {clashes} are used twice or reserved "
                         f"({list(RESERVED_COLUMNS)})")

    prediction = head.get("prediction")
    if prediction is not None and prediction not in figures:
        raise StudyError(f"{where}.prediction: '{prediction}' is not a figure of this study")

    plots_list = document.get("plots", [])
    if not isinstance(plots_list, list):
        raise StudyError(f"{origin}: plots must be an array of tables ([[plots]])")
    plots = tuple(_parse_plot(entry, {p.name for p in parameters}, set(figures),
                              f"{origin}: plots[{index}]")
                  for index, entry in enumerate(plots_list))
    if any(plot.kind == "stability" for plot in plots) and prediction is None:
        raise StudyError(f"{where}.prediction: a stability plot needs the predicted-outcome "
                         "figure to compare with")

    sets = document.get("sets", {})
    if not isinstance(sets, dict) or any(not isinstance(v, (str, int, float, bool))
                                         for v in sets.values()):
        raise StudyError(f"{origin}: [sets] must map component.parameter to plain values")
    runner = head.get("runner", DEFAULT_RUNNER)
    resolve_runner(runner, f"{where}.runner")
    plant = head.get("plant")
    if plant is not None and plant not in PLANT_FMUS:
        raise StudyError(f"{where}.plant: must be one of {sorted(PLANT_FMUS)}, got {plant!r}")
    return Study(name=name, scenario=scenario, parameters=parameters, figures=dict(figures),
                 plots=plots, samples=samples, seed=seed, runner=runner,
                 sets={key: str(value) for key, value in sets.items()},
                 prediction=prediction, plant=plant, source=source)


def load_study(path: str | Path) -> Study:
    """Read and validate a study file.

    Raises
    ------
    StudyError
        If the file is missing, is not TOML, or any entry is wrong (the message names it).
    """
    path = Path(path)
    try:
        document = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise StudyError(f"{path}: no such study file") from None
    except tomllib.TOMLDecodeError as error:
        raise StudyError(f"{path}: not valid TOML: {error}") from None
    return parse_study(document, source=path)
