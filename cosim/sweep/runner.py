"""A whole study: design, resume, execute (in process or on Dask), journal, table, plots."""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from cosim.master.paths import PLANT_FMUS
from models.params import load_robot

from .design import ROBOT_OVERRIDES_SET, design_runs, run_sets
from .engine import (JOURNAL_NAME, STATUS_OK, Execution, FmuShipment, Progress,
                     drop_partial_record, execute_in_process, execute_on_client, fmu_variables,
                     pending_runs, read_journal, scenario_fmus, unknown_targets)
from .study import ROBOT_PREFIX, SCENARIO_RUNNERS, Study, StudyError, resolve_runner
from .table import TABLE_NAME, write_table


@dataclass(frozen=True)
class StudyResult:
    """What a study run left behind.

    Attributes
    ----------
    table : Path
        The results CSV.
    records : list of dict
        Every run's record, in design order (typed values, as in the journal).
    executed : int
        Runs executed now (the rest came from an earlier, resumed session).
    wall_s : float
        Wall time of the execution phase, s.
    """

    table: Path
    records: list[dict]
    executed: int
    wall_s: float

    @property
    def failed(self) -> list[dict]:
        return [record for record in self.records if record["status"] != STATUS_OK]


def check_scenario_targets(study: Study) -> dict[str, Path]:
    """Check, before any run, that the study's scenario exists and that every target it sets
    is a variable of the scenario's components; return the components' FMUs.

    Raises
    ------
    StudyError
        Naming the missing scenario, an FMU that cannot be read, or each parameter whose
        target no component has.
    """
    where = study.source or study.name
    if not study.scenario.is_file():
        raise StudyError(f"{where}: study.scenario: no scenario file {study.scenario}")
    fmus = scenario_fmus(study.scenario)
    if study.plant is not None:
        fmus["plant"] = PLANT_FMUS[study.plant]
    try:
        variables = fmu_variables(fmus)
    except ValueError as error:
        raise StudyError(f"{where}: scenario {study.scenario.name}: {error}") from None
    targets = {f"sets.{key}": key for key in study.sets}
    targets.update({f"parameters.{p.name}.set": target for p in study.parameters
                    for target in p.targets if not target.startswith(ROBOT_PREFIX)})
    if any(target.startswith(ROBOT_PREFIX) for p in study.parameters for target in p.targets):
        targets["robot.* targets"] = ROBOT_OVERRIDES_SET
    problems = unknown_targets(targets, variables)
    if problems:
        raise StudyError(f"{where}: targets the scenario {study.scenario.name} does not have:\n"
                         + "\n".join(f"  - {problem}" for problem in problems))
    return fmus


def run_study(study: Study, out_dir: Path, client: Any = None,
              progress: IO[str] | None = None) -> StudyResult:
    """Run every run of a study that has no result yet and write the results table.

    Each run calls the study's runner. A runner that co-simulates (:data:`SCENARIO_RUNNERS`)
    needs the scenario file, and on a cluster the scenario's FMUs are shipped to every worker
    once (:class:`~cosim.sweep.engine.FmuShipment`) and handed to the runner as ``swaps``.

    Parameters
    ----------
    study : Study
    out_dir : Path
        Holds the journal ``runs.jsonl`` and the table ``results.csv``; reusing it resumes.
    client : distributed.Client, optional
        Run on this Dask cluster; without it, run in this process one after the other.
    progress : text stream, optional
        Where to show progress (nothing is shown without it).

    Returns
    -------
    StudyResult

    Raises
    ------
    StudyError
        If the study's runner co-simulates and the scenario file does not exist or lacks a
        target (:func:`check_scenario_targets`).
    cosim.ScenarioError
        If the scenario's FMUs cannot be found for shipping.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    journal_path = out_dir / JOURNAL_NAME
    runs = design_runs(study)
    drop_partial_record(journal_path)
    journal = read_journal(journal_path)
    todo = pending_runs(runs, journal)
    nominal = load_robot().values
    sets = [run_sets(study, run, nominal) for run in todo]
    run_one = resolve_runner(study.runner, f"{study.name}: study.runner")
    execution = Execution(scenario=study.scenario, figures=study.figures, run_one=run_one)
    if study.runner in SCENARIO_RUNNERS:
        fmus = check_scenario_targets(study)
        if client is not None:
            client.register_plugin(FmuShipment(fmus), name=FmuShipment.name)
    records = (execute_in_process(execution, todo, sets) if client is None
               else execute_on_client(execution, todo, sets, client, study.name))
    shown = Progress(len(todo), study.name, progress) if progress is not None else None
    start_s = time.perf_counter()
    try:
        with journal_path.open("a") as journal_file:
            for record in records:
                journal_file.write(json.dumps(record) + "\n")
                journal_file.flush()
                journal[record["run_id"]] = record
                if shown is not None:
                    shown.update(record)
    finally:
        wall_s = time.perf_counter() - start_s
        current = [journal[run.run_id] for run in runs if run.run_id in journal
                   and journal[run.run_id]["fingerprint"] == run.fingerprint]
        table = write_table(out_dir / TABLE_NAME, study, current)
    return StudyResult(table=table, records=current, executed=len(todo), wall_s=wall_s)
