"""Named exceptions of the co-simulation master.

Each names the thing that is wrong: the file and key of a malformed scenario, every
mismatched variable of a refused component, the component, step and time of a failed run.
"""
from __future__ import annotations

from pathlib import Path


class CosimError(Exception):
    """Base class of every error the master raises on purpose."""

    exit_status = 2     # the command line's status (rss6.cli): bad input or configuration


class ScenarioError(CosimError):
    """A scenario TOML, an `.ssd` file or a `--set`/`--swap` option is malformed.

    The message names the file and the key (or line) that is wrong.
    """


class ContractError(CosimError):
    """A component does not satisfy its role's contract; raised before the first step.

    Attributes
    ----------
    problems : list of str
        One line per missing or mismatched variable.
    """

    def __init__(self, message: str, problems: list[str]):
        super().__init__(message + "\n" + "\n".join(f"  - {p}" for p in problems))
        self.problems = list(problems)


class InitializationError(CosimError):
    """A component refused its parameters while being set up, before the first step.

    The message names the component and carries its FMU's log lines (which name the
    parameter).
    """

    def __init__(self, component: str, reason: str):
        self.component = component
        self.reason = reason
        super().__init__(f"{component} refused its set-up before the first step: {reason}")


class SimulationError(CosimError):
    """A component failed during the run; the results recorded so far are kept.

    Attributes
    ----------
    component : str
        Name of the component whose call failed.
    step : int
        Base-step tick at which it failed.
    time_s : float
        Simulated time of that tick, s.
    reason : str
        The underlying error message (FMI status and the FMU's last log lines).
    results : numpy structured array or None
        Rows recorded before the failure.
    results_path : Path or None
        Where those rows were written (set by `run_scenario` when it has an output folder).
    """

    exit_status = 1     # a run that failed

    def __init__(self, component: str, step: int, time_s: float, reason: str,
                 results=None, results_path: Path | None = None):
        self.component = component
        self.step = step
        self.time_s = time_s
        self.reason = reason
        self.results = results
        self.results_path = results_path
        super().__init__(self._message())

    def _message(self) -> str:
        where = f"{self.component} failed at step {self.step} (t = {self.time_s:.6g} s): {self.reason}"
        if self.results_path is not None:
            where += f"; results so far written to {self.results_path}"
        return where

    def with_results_path(self, path: Path) -> "SimulationError":
        """Return the same error, now naming where the partial results were written."""
        return SimulationError(self.component, self.step, self.time_s, self.reason,
                               self.results, path)
