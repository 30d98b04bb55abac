"""Design of experiments: the runs of a study, and the ``sets`` each run hands the master.

Grid parameters span a full factorial (file order, the last varying fastest); drawn
parameters are sampled ``samples`` times per grid point from one ``numpy.random.Generator``
seeded by the study, one parameter after another in file order, so the same study file always
gives the same runs. Pure functions.
"""
from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .study import ROBOT_PREFIX, Parameter, Study

ROBOT_OVERRIDES_SET = "plant.robot_overrides"


@dataclass(frozen=True)
class Run:
    """One run of a study.

    Attributes
    ----------
    run_id : int
        Position in the design (0-based), the row order of the results table.
    values : dict
        Parameter column -> value (a plain Python number, string or boolean).
    fingerprint : str
        Hash of what the run's result depends on in the study file (:func:`run_fingerprint`):
        a resumed study reuses a result only when it matches.
    """

    run_id: int
    values: dict[str, Any]
    fingerprint: str


def run_fingerprint(study: Study, values: dict[str, Any]) -> str:
    """Hash of a run's values and of the study entries that give them meaning: scenario path,
    runner, fixed sets, figures, each parameter's targets and scaling, the chosen plant. (Editing the
    scenario file itself is not seen: use a new output folder then.)"""
    context = {"scenario": str(study.scenario), "runner": study.runner, "sets": study.sets,
               "figures": study.figures, "values": values,
               "targets": {p.name: [list(p.targets), p.scale] for p in study.parameters}}
    if study.plant is not None:
        context["plant"] = study.plant
    text = json.dumps(context, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def grid_axis(parameter: Parameter) -> list[Any]:
    """The values of one grid parameter."""
    if parameter.kind == "values":
        return list(parameter.spec)
    start, stop, count = parameter.spec
    return np.linspace(start, stop, count).tolist()


def draw(parameter: Parameter, rng: np.random.Generator, count: int) -> list[Any]:
    """``count`` draws of one random parameter from ``rng``."""
    if parameter.kind == "uniform":
        return rng.uniform(*parameter.spec, size=count).tolist()
    if parameter.kind == "normal":
        return rng.normal(*parameter.spec, size=count).tolist()
    if parameter.kind == "integers":
        low, high = parameter.spec
        return rng.integers(low, high, size=count, endpoint=True).tolist()
    picks = rng.integers(0, len(parameter.spec), size=count)
    return [parameter.spec[int(index)] for index in picks]


def design_runs(study: Study) -> list[Run]:
    """Every run of the study, in table order.

    Returns
    -------
    list of Run
        ``n_grid_points * samples`` runs; grid points outer, draws inner.
    """
    grid = study.grid_parameters
    points = list(itertools.product(*(grid_axis(p) for p in grid)))
    count = len(points) * study.samples
    rng = np.random.default_rng(study.seed)
    draws = {p.name: draw(p, rng, count) for p in study.drawn_parameters}
    runs = []
    for run_id in range(count):
        point = dict(zip((p.name for p in grid), points[run_id // study.samples]))
        drawn = {name: values[run_id] for name, values in draws.items()}
        values = {p.name: {**point, **drawn}[p.name] for p in study.parameters}
        runs.append(Run(run_id=run_id, values=values,
                        fingerprint=run_fingerprint(study, values)))
    return runs


def _scaled(nominal: Any, factor: float) -> Any:
    if isinstance(nominal, list):
        return [item * factor for item in nominal]
    return nominal * factor


def run_sets(study: Study, run: Run, nominal_robot: Mapping[str, Any]) -> dict[str, str]:
    """The master's ``sets`` for one run.

    Parameters
    ----------
    study : Study
    run : Run
    nominal_robot : mapping
        Flat nominal robot parameters (``RobotParams.values``), the base of scaled targets.

    Returns
    -------
    dict
        The study's fixed ``sets``, then ``component.parameter -> str(value)`` for each
        parameter's targets; a ``robot.<key>`` target stays ``robot.<key>`` with its value
        as JSON: the plant's true robot, the controller keeping its nominal model
        (`cosim.robots`, the mechanism of ``rss6 run --robot``).
    """
    sets = dict(study.sets)
    for parameter in study.parameters:
        value = run.values[parameter.name]
        for target in parameter.targets:
            if target.startswith(ROBOT_PREFIX):
                key = target[len(ROBOT_PREFIX):]
                sets[target] = json.dumps(_scaled(nominal_robot[key], value)
                                          if parameter.scale else value)
            else:
                sets[target] = str(value)
    return sets
