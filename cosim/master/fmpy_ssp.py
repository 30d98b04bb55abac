"""fmpy's own SSP simulation of a system, and our master run with the same coupling scheme.

``fmpy.ssp.simulation.simulate_ssp`` steps every component with one step size, Jacobi style
(all step, then all connections are applied), with every connector at zero before the first
step, and records after each step under the step's *start* time. `simulate_with_fmpy` packs
the `.ssd` into an `.ssp` and runs it, returning rows on our convention (values at the step's
end time). `simulate_like_fmpy` runs the same system through our `Execution` with the same
scheme, so the two must agree to rounding. `simulate_alone_with_fmpy` runs one FMU by
itself under ``fmpy.simulate_fmu`` (the reference host of ``rss6 hosts``).
"""
from __future__ import annotations

import tempfile
import time as wallclock
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from cosim.master.execution import Execution, FixedStepAlgorithm
from cosim.master.slave import FmuSlave
from cosim.master.ssd import pack_ssp, read_ssd


def simulate_alone_with_fmpy(fmu: Path, step_s: float, stop_s: float,
                             names: list[str]) -> np.ndarray:
    """One FMU alone under ``fmpy.simulate_fmu`` with its start values: the outputs ``names``
    at every step, a structured array with ``time``."""
    from fmpy import simulate_fmu
    return simulate_fmu(str(fmu), step_size=step_s, output_interval=step_s, stop_time=stop_s,
                        output=names)


def simulate_with_fmpy(ssd_path: str | Path, stop_time_s: float, step_s: float,
                       sources: Mapping[str, Path] | None = None) -> tuple[np.ndarray, float]:
    """Run the system under fmpy's SSP simulation; return (results, wall time of the run, s).

    Result fields are ``time`` and every connector's ``component.connector``; row k holds the
    values at ``(k + 1) * step_s``.
    """
    from fmpy.ssp.simulation import simulate_ssp

    with tempfile.TemporaryDirectory(prefix="rss6-ssp-") as folder:
        ssp = pack_ssp(ssd_path, Path(folder) / "system.ssp", sources)
        started = wallclock.perf_counter()
        rows = simulate_ssp(str(ssp), stop_time=stop_time_s, step_size=step_s)
        wall_s = wallclock.perf_counter() - started
    rows["time"] = (np.arange(len(rows)) + 1) * step_s
    return rows, wall_s


def simulate_like_fmpy(ssd_path: str | Path, stop_time_s: float, step_s: float,
                       names: Sequence[str], sources: Mapping[str, Path] | None = None
                       ) -> np.ndarray:
    """Run the system through our master with fmpy's scheme, recording `names`; the rows
    after the first step, so row k is at ``(k + 1) * step_s`` as in `simulate_with_fmpy`."""
    system = read_ssd(ssd_path)
    execution = Execution(step_s)
    for name, spec in system.components.items():
        execution.add_slave(FmuSlave(name, (sources or {}).get(name, spec.source)), 1)
    for connection in system.connections:
        execution.connect(connection.source, connection.target, connection.factor,
                          connection.offset)
    execution.record(names)
    stop_tick = round(stop_time_s / step_s)
    # one tick more, so the last kept row carries the inputs exchanged after the last step
    report = execution.run(stop_tick + 1, FixedStepAlgorithm("jacobi", initial_outputs="zero"))
    return report.results[1:-1]
