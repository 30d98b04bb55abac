"""`rss6 run SCENARIO --hardware PATH`: the same scenario through a real serial byte path.

The bus runs in serial mode on PATH; the plant leaves the master. Who is on PATH decides the
rest (docs/bus.md, "One scenario, either path"):

- nothing (PATH does not exist): the run starts ``rss6 virtual-robot --lockstep`` there with
  the scenario (its loads, obstacle and plant parameters), sets the bus to count wire time
  (``serial_wire_time``, the lock-step clock), and afterwards merges the virtual robot's
  recorded plant signals into the results by time, so every figure is computed as in the
  simulated-bus run;
- a device (real servos, or a virtual robot started apart): the bus measures wall time, the
  master runs in real time (as with ``scenario.realtime``: paced, overruns reported), the
  run applies no loads, and plant signals are not recorded (the summary says so).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cosim.master.errors import ScenarioError
from cosim.master.scenario import Scenario
from cosim.master.ssd import SystemStructure

SERIAL_TIMEOUT_S = 0.5      # lock-step: the virtual robot runs its plant inside the cycle
START_TIMEOUT_S = 60.0


@dataclass
class ServoEnd:
    """What serves PATH during a hardware run."""

    path: str
    process: subprocess.Popen | None = None      # the virtual robot this run started
    record_path: Path | None = None

    @property
    def started_here(self) -> bool:
        return self.process is not None


def wire_system(system: SystemStructure) -> SystemStructure:
    """The system without its plant: the plant is behind the serial line."""
    if "plant" not in system.components:
        raise ScenarioError(f"{system.path}: --hardware needs a component named plant to replace")
    components = {k: v for k, v in system.components.items() if k != "plant"}
    connections = [c for c in system.connections
                   if not (c.source.startswith("plant.") or c.target.startswith("plant."))]
    return replace(system, components=components, connections=connections)


def wire_scenario(scenario: Scenario, path: str, lockstep: bool) -> Scenario:
    """The scenario's master part: no plant parameters, signals or records; the bus in
    serial mode on `path`: wire time if `lockstep`, else wall time with the master paced
    to the wall clock (real servos move in real time)."""
    plant = lambda name: name.startswith("plant.")      # noqa: E731
    parameters = {k: v for k, v in scenario.parameters.items() if not plant(k)}
    parameters.update({"bus.serial_mode": True, "bus.serial_device": path,
                       "bus.serial_wire_time": lockstep})
    if lockstep:
        parameters["bus.serial_timeout"] = SERIAL_TIMEOUT_S
    order = [c for c in scenario.order if c != "plant"] if scenario.order else None
    return replace(scenario, parameters=parameters, order=order,
                   realtime=scenario.realtime or not lockstep,
                   components={k: v for k, v in scenario.components.items() if k != "plant"},
                   signals=[s for s in scenario.signals if not plant(s["target"])],
                   record=[r for r in scenario.record if not plant(r)])


def start_virtual_robot(scenario: Scenario, path: str, out_dir: Path, sets) -> ServoEnd:
    """Start ``rss6 virtual-robot --lockstep`` on `path` for `scenario`; wait for its pty.

    Raises
    ------
    ScenarioError
        It did not start (its one-line message is included).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    record = out_dir / "virtual_robot.npy"
    command = [sys.executable, "-m", "rss6.cli", "virtual-robot", "--link", path, "--lockstep",
               "--scenario", str(scenario.path), "--record", str(record)]
    plant_source = scenario.components.get("plant", {}).get("source")
    if plant_source is not None:
        command += ["--plant", str(plant_source)]
    command += [f"--set={k}={v}" for k, v in (sets or {}).items() if k.startswith("plant.")]
    # Its messages go to a file (a pipe nobody reads during the run could fill and stall it);
    # its own session keeps a terminal's Ctrl-C for the run, which then stops it.
    log = out_dir / "virtual_robot.log"
    with open(log, "w") as stderr:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=stderr, text=True,
                                   start_new_session=True)
    line = process.stdout.readline().strip()
    if not line.startswith("/dev/"):
        process.wait(timeout=START_TIMEOUT_S)
        message = log.read_text().strip().splitlines()
        raise ScenarioError(f"--hardware {path}: the virtual robot did not start: "
                            f"{message[-1] if message else 'no message'}")
    return ServoEnd(path, process, record)


def stop_servo_end(end: ServoEnd) -> dict:
    """Stop the virtual robot this run started (SIGTERM); its report, and how it ended."""
    if not end.started_here:
        return {}
    process = end.process
    died = process.poll()
    if died is None:
        process.send_signal(signal.SIGTERM)
        try:
            process.wait(timeout=START_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    report_path = end.record_path.with_suffix(".json")
    report = json.loads(report_path.read_text()) if report_path.is_file() else {}
    report["alive_until_the_end"] = died is None
    if died is not None:
        report["exit"] = f"died during the run (exit status {died})"
    return report


def merge_truth(results: np.ndarray, end: ServoEnd, recorded: list[str]) -> np.ndarray:
    """`results` with the plant columns of `recorded` from the virtual robot's record,
    matched by time; NaN where it has no row (it died, or never wrote its record)."""
    plant_names = [r for r in recorded if r.startswith("plant.")]
    truth = None
    if end.record_path is not None and end.record_path.is_file():
        truth = np.load(end.record_path)
    kinds = {name: results.dtype[name] for name in results.dtype.names}
    kinds.update({name: np.dtype(np.float64) for name in plant_names})
    order = ["time"] + [r for r in recorded if r in kinds] + \
        [n for n in results.dtype.names if n != "time" and n not in recorded]
    merged = np.zeros(len(results), dtype=[(name, kinds[name]) for name in order])
    for name in results.dtype.names:
        merged[name] = results[name]
    for name in plant_names:
        merged[name] = np.nan
    if truth is not None and len(truth):
        index = np.searchsorted(truth["time"], results["time"] - 1e-9)
        found = index < len(truth)
        found[found] = np.abs(truth["time"][index[found]] - results["time"][found]) < 1e-9
        for name in plant_names:
            merged[name][found] = truth[name][index[found]]
    return merged


def describe(end: ServoEnd, robot_report: dict) -> dict:
    """The summary's ``hardware`` entry: which path ran, whether loads were applied."""
    if end.started_here:
        return {"device": end.path, "servo_end": "virtual robot (lock-step), started by this run",
                "loads_applied": True, "plant_signals": "from the virtual robot's record",
                "virtual_robot": robot_report}
    return {"device": end.path, "servo_end": "a device already there (real servos, or a virtual "
            "robot started apart)", "loads_applied": False,
            "plant_signals": "not recorded: no plant in this run"}


def is_existing_device(path: str) -> bool:
    return os.path.exists(path)


def checks(end: ServoEnd, robot_report: dict) -> list[dict]:
    """``virtual_robot``: the virtual robot this run started served until the end."""
    from cosim.master.figures import check

    if not end.started_here:
        return []
    alive = bool(robot_report.get("alive_until_the_end"))
    return [check("virtual_robot", alive, True, None, alive, robot_report.get("exit"),
                  kind="health")]
