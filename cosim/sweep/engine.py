"""Run a study's runs, one Dask task each, and keep every outcome.

Each run is one task: it looks up the FMUs its worker holds (shipped once per worker by
:class:`FmuShipment`), calls the run function, and returns a *record*: the run's id,
parameter values and figures, or its error. A failed run is a record too, never dropped.
Records are appended to a journal (``runs.jsonl``) as they arrive, so a study interrupted at
any point resumes where it stopped: a run whose record is in the journal with the same values
and status ``ok`` is not run again; failed runs are tried again.

The run function is ``run_one(scenario, sets, swaps) -> summary``, named by the study's
``runner``; the default calls the co-simulation master, :func:`cosim.run_scenario`. Any other
module-level function with that signature works (:mod:`cosim.sweep.stability` adds the
analysis's prediction; the tests and the benchmark use :mod:`cosim.sweep.probe`).
"""
from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Callable, Iterable, Mapping

from distributed import WorkerPlugin, as_completed, get_worker

from .design import Run

RunFunction = Callable[[Path, Mapping[str, str], Mapping[str, Path]], Mapping[str, Any]]
JOURNAL_NAME = "runs.jsonl"
FMU_PLUGIN_NAME = "rss6-fmus"
STATUS_OK = "ok"
STATUS_FAILED = "failed"


def run_scenario(scenario: Path, sets: Mapping[str, str], swaps: Mapping[str, Path],
                 out_dir: Path | None = None) -> Mapping[str, Any]:
    """The default run function: one co-simulation by the master, returning its summary
    (results and plots written to ``out_dir`` if given); ``robot.<key>`` sets are the
    plant's true robot, ``nominal.<key>`` the controller's model (`cosim.robots`)."""
    import cosim
    from cosim.robots import robot_setup, split_robot_sets

    sets, truth, nominal = split_robot_sets(sets)
    return cosim.run_scenario(scenario, out_dir=out_dir, sets=sets, swaps=swaps or None,
                              setup=robot_setup(truth_sets=truth, nominal_sets=nominal))


class FmuShipment(WorkerPlugin):
    """Dask worker plugin carrying FMU files to each worker once.

    The plugin holds the bytes of each FMU; Dask sends it to every worker when registered and
    to every worker that joins later. On set-up a worker writes each FMU into its local
    directory under the file's SHA-256 (skipped if already there), and tasks then find the
    local copies in :attr:`paths`. Tasks themselves carry no FMU bytes.

    Parameters
    ----------
    fmus : mapping
        Component name (as the master's ``swaps`` knows it) -> FMU file.
    """

    name = FMU_PLUGIN_NAME

    def __init__(self, fmus: Mapping[str, Path]):
        self.payload = {component: (Path(path).name, Path(path).read_bytes())
                        for component, path in fmus.items()}
        self.paths: dict[str, Path] = {}

    def setup(self, worker: Any) -> None:
        for component, (filename, data) in self.payload.items():
            digest = hashlib.sha256(data).hexdigest()[:16]
            target = Path(worker.local_directory) / FMU_PLUGIN_NAME / digest / filename
            if not target.exists():
                target.parent.mkdir(parents=True, exist_ok=True)
                partial = target.with_suffix(".part")
                partial.write_bytes(data)
                partial.replace(target)
            self.paths[component] = target


def scenario_fmus(scenario: Path) -> dict[str, Path]:
    """The FMU file of each component of a scenario's system (the scenario's swaps applied).

    Raises
    ------
    cosim.ScenarioError
        If the scenario, its system or one of its FMUs cannot be read.
    """
    from cosim.master.runner import component_sources
    from cosim.master.scenario import load_scenario
    from cosim.master.ssd import read_ssd

    loaded = load_scenario(scenario)
    return component_sources(loaded, read_ssd(loaded.system))


def fmu_variables(fmus: Mapping[str, Path]) -> dict[str, set[str]]:
    """The variable names of each component's FMU (from its modelDescription.xml).

    Raises
    ------
    ValueError
        Naming the component and the FMU whose model description cannot be read.
    """
    from fmpy import read_model_description

    variables = {}
    for component, path in fmus.items():
        try:
            description = read_model_description(str(path))
        except Exception as error:   # fmpy raises several kinds for a broken FMU
            raise ValueError(f"component {component}: cannot read {path}: {error}") from None
        variables[component] = {v.name for v in description.modelVariables}
    return variables


def unknown_targets(targets: Mapping[str, str], variables: Mapping[str, set[str]]) -> list[str]:
    """Problems with ``component.variable`` targets (``where -> target``) against the
    components' variables; ``scenario.*`` targets are the master's own and always pass."""
    problems = []
    for where, target in targets.items():
        component, _, variable = target.partition(".")
        if component == "scenario":
            continue
        if component not in variables:
            problems.append(f"{where}: '{target}': no component '{component}' "
                            f"(components: {sorted(variables)})")
        elif variable not in variables[component]:
            problems.append(f"{where}: '{target}': {component} has no variable '{variable}'")
    return problems


def current_worker() -> Any:
    """The Dask worker running this task, or None outside a worker."""
    try:
        return get_worker()
    except ValueError:
        return None


def shipped_fmus(worker: Any) -> dict[str, Path]:
    """The FMUs shipped to ``worker`` (none outside a worker or without a shipment)."""
    plugin = worker.plugins.get(FMU_PLUGIN_NAME) if worker is not None else None
    return dict(plugin.paths) if plugin is not None else {}


def collect_figures(summary: Mapping[str, Any], figures: Mapping[str, str]) -> dict[str, Any]:
    """Pick the study's figures out of a run summary.

    Raises
    ------
    KeyError
        Naming the summary key that is missing and the keys the summary has.
    """
    missing = [key for key in figures.values() if key not in summary]
    if missing:
        raise KeyError(f"summary has no {missing} (it has {sorted(summary)})")
    return {column: summary[key] for column, key in figures.items()}


def failed_record(run: Run, figures: Iterable[str], error: str, task_s: float = 0.0) -> dict:
    """The record of a run that produced no summary."""
    return {"run_id": run.run_id, "fingerprint": run.fingerprint, "status": STATUS_FAILED,
            **run.values, **{column: None for column in figures}, "error": error,
            "task_s": task_s}


def execute_run(run: Run, sets: Mapping[str, str], scenario: Path, figures: Mapping[str, str],
                run_one: RunFunction) -> dict:
    """One task: run the scenario with ``sets`` and return the run's record (never raises
    for a failing run; the error is in the record). Besides the table's columns a record
    holds ``fingerprint``, ``task_s`` (the run's own time, s), ``start_unix_s`` (when it
    started, s since the epoch) and ``worker`` (its address)."""
    worker = current_worker()
    where = {"worker": worker.address if worker is not None else "in-process",
             "start_unix_s": time.time()}
    start_s = time.perf_counter()
    try:
        summary = run_one(scenario, sets, shipped_fmus(worker))
        row = collect_figures(summary, figures)
    except Exception as error:  # a failed run is data: record it with its parameters
        return {**failed_record(run, figures, f"{type(error).__name__}: {error}",
                                time.perf_counter() - start_s), **where}
    return {"run_id": run.run_id, "fingerprint": run.fingerprint, "status": STATUS_OK,
            **run.values, **row, "error": "", "task_s": time.perf_counter() - start_s, **where}


def drop_partial_record(path: Path) -> None:
    """Cut a journal back to its last complete line (a crash may have left half a record)."""
    if path.exists():
        text = path.read_bytes()
        if text and not text.endswith(b"\n"):
            with path.open("r+b") as journal:
                journal.truncate(text.rfind(b"\n") + 1)


def read_journal(path: Path) -> dict[int, dict]:
    """The latest record of each run in a journal (empty if there is none).

    Raises
    ------
    ValueError
        Naming the line that is not a run record.
    """
    if not path.exists():
        return {}
    records: dict[int, dict] = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        try:
            record = json.loads(line)
            records[int(record["run_id"])] = record
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            raise ValueError(f"{path}:{number}: not a run record: {line[:80]!r}") from None
    return records


def pending_runs(runs: Iterable[Run], journal: Mapping[int, dict]) -> list[Run]:
    """Runs with no successful record for the same values."""
    def done(run: Run) -> bool:
        record = journal.get(run.run_id)
        return (record is not None and record["status"] == STATUS_OK
                and record["fingerprint"] == run.fingerprint)
    return [run for run in runs if not done(run)]


class Progress:
    """A one-line progress display on a text stream (at most one line per ``interval_s``)."""

    def __init__(self, total: int, label: str, stream: IO[str] | None = None,
                 interval_s: float = 1.0):
        self.total, self.label, self.interval_s = total, label, interval_s
        self.stream = stream if stream is not None else sys.stderr
        self.done = self.failed = 0
        self.start_s = self.shown_s = time.perf_counter()

    def update(self, record: Mapping[str, Any]) -> None:
        self.done += 1
        self.failed += record["status"] != STATUS_OK
        now_s = time.perf_counter()
        if now_s - self.shown_s >= self.interval_s or self.done == self.total:
            self.shown_s = now_s
            print(format_progress(self.label, self.done, self.total, self.failed,
                                  now_s - self.start_s), file=self.stream, flush=True)


def format_progress(label: str, done: int, total: int, failed: int, elapsed_s: float) -> str:
    """``label: done/total runs (failed), elapsed, estimated time left``."""
    left_s = elapsed_s / done * (total - done) if done else float("nan")
    return (f"{label}: {done}/{total} runs ({failed} failed), {elapsed_s:.1f} s elapsed, "
            f"~{left_s:.0f} s left")


@dataclass(frozen=True)
class Execution:
    """How a batch of runs is executed.

    Attributes
    ----------
    scenario : Path
    figures : dict
        Column -> summary key.
    run_one : callable
        The run function.
    """

    scenario: Path
    figures: Mapping[str, str]
    run_one: RunFunction


def execute_in_process(execution: Execution, runs: list[Run],
                       sets: list[Mapping[str, str]]) -> Iterable[dict]:
    """Run each run here, one after the other, yielding records as they finish."""
    for run, run_sets in zip(runs, sets):
        yield execute_run(run, run_sets, execution.scenario, execution.figures,
                          execution.run_one)


def execute_on_client(execution: Execution, runs: list[Run], sets: list[Mapping[str, str]],
                      client: Any, key_prefix: str) -> Iterable[dict]:
    """Submit one task per run to a Dask client, yielding records as they finish.

    A run whose task was lost with its worker is rescheduled by Dask on another worker
    (``distributed.scheduler.allowed-failures`` times); if it still cannot finish, its record
    says so.
    """
    by_key = {f"{key_prefix}-{run.run_id:06d}-{run.fingerprint}": run for run in runs}
    futures = client.map(execute_run, runs, sets, key=list(by_key), pure=False,
                         scenario=execution.scenario, figures=execution.figures,
                         run_one=execution.run_one)
    for future in as_completed(futures):
        run = by_key[future.key]
        try:
            record = future.result()
        except Exception as error:  # the task itself was lost (e.g. KilledWorker)
            record = failed_record(run, execution.figures,
                                   f"task lost: {type(error).__name__}: {error}")
        future.release()
        yield record
