"""`rss6 bench controller`: doStep cost of CascadeController.fmu against Trivial.fmu.

Both FMUs are built on the same shared adaptor and called the same way through fmpy's
FMU2Slave. The controller is driven like a perfect servo would drive it (measured cranks at
the previous goal, currents of the nominal gravity load) while it tracks the paper's circle;
only the doStep calls are timed, interleaved with the trivial FMU's, so both see the same
machine load. Figures: median per-call time in µs and the ratio (target: at most 2), the
same for a second controller without the goal's feedforward (``deflection_compensation``
0), and the instructions of one control period of the controller (callgrind, the controller
alone; with ``--json FILE`` the callgrind file is kept as FILE with the suffix
``.callgrind``).
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from controller.cascade import CascadeController
from controller.core import ControllerCore
from models.params import load_robot
from cosim.master.paths import FMU_BUILD_DIR
from cosim.master.scratch import scratch_folder

TARGET_RATIO = 2.0


def _open(name: str, start_values: dict[str, str | float] | None = None):
    path = FMU_BUILD_DIR / f"{name}.fmu"
    description = read_model_description(str(path))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path), scratch_folder("rss6-bench-")),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    vrs = {v.name: v.valueReference for v in description.modelVariables}
    for key, value in (start_values or {}).items():
        if isinstance(value, str):
            slave.setString([vrs[key]], [value])
        else:
            slave.setReal([vrs[key]], [value])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, vrs


def _timed(call) -> float:
    start = time.perf_counter_ns()
    call()
    return (time.perf_counter_ns() - start) / 1000.0


class _PerfectServoDrive:
    """CascadeController.fmu tracking the circle, its measured cranks at its previous goals
    and its currents those of the nominal gravity load at home (a perfect servo). With
    `feedforward` False, `controller.deflection_compensation` is 0: the goals are the IK's
    crank angles and the command's drive torques are not evaluated."""

    def __init__(self, feedforward: bool = True):
        robot = load_robot()
        self.period_s = robot["bus.control_period_s"]
        settings = {} if feedforward else {"controller.deflection_compensation": 0.0}
        self.fmu, vrs = _open("CascadeController",
                              {"controller.trajectory.kind": "circle", **settings})
        names = lambda prefix: [vrs[f"{prefix}[{i}]"] for i in range(1, 7)]  # noqa: E731
        self.position, self.goal, self.mode = names("position"), names("goal_position"), \
            [vrs["mode"]]
        u, _ = ControllerCore(robot).expected_torques(robot.home_pose, np.zeros(6), np.zeros(6))
        gain = robot.array("controller.torque_per_current")
        offset = robot.array("controller.torque_offset")
        self.fmu.setReal(self.position,
                         list(CascadeController(robot, overrides=settings).reset()))
        self.fmu.setReal(names("current"), list((u - offset) / gain))

    def do_step(self, k: int) -> None:
        self.fmu.doStep(k * self.period_s, self.period_s)

    def follow(self) -> int:
        """The servo reaches the goals: they become the measured cranks. Returns the mode."""
        self.fmu.setReal(self.position, self.fmu.getReal(self.goal))
        return self.fmu.getInteger(self.mode)[0]

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def drive(steps: int) -> None:
    """The controller alone for `steps` periods (what `instructions_per_period` counts)."""
    controller = _PerfectServoDrive()
    for k in range(steps):
        controller.do_step(k)
        controller.follow()
    controller.close()


def instructions_per_period(steps: int, callgrind_file: Path) -> float:
    """Instructions of one control period of the controller (its `rss6_cascade_step`, the
    model work of a doStep without the FMI glue), counted by callgrind over `steps` periods
    of :func:`drive` (`callgrind_annotate --inclusive=yes FILE` breaks them down by
    function)."""
    subprocess.run(["valgrind", "--tool=callgrind", "--collect-atstart=no",
                    "--toggle-collect=rss6_cascade_step",
                    f"--callgrind-out-file={callgrind_file}", sys.executable, "-c",
                    f"from cosim.bench.controller import drive; drive({steps})"],
                   check=True, capture_output=True)
    for line in callgrind_file.read_text().splitlines():
        if line.startswith(("totals:", "summary:")):
            return int(line.split()[1]) / steps
    raise RuntimeError(f"{callgrind_file}: no instruction total")


def measure(args: argparse.Namespace) -> dict:
    steps = 2000 if args.quick else 20000
    controller, without_feedforward = _PerfectServoDrive(), _PerfectServoDrive(feedforward=False)
    trivial, trivial_vrs = _open("Trivial")
    controller_us, without_feedforward_us, trivial_us = [], [], []
    modes = set()
    for k in range(steps):
        controller_us.append(_timed(lambda: controller.do_step(k)))
        without_feedforward_us.append(_timed(lambda: without_feedforward.do_step(k)))
        trivial.setReal([trivial_vrs["u"]], [float(k)])
        trivial_us.append(_timed(lambda: trivial.doStep(k * controller.period_s,
                                                        controller.period_s)))
        modes.add(controller.follow())
        modes.add(without_feedforward.follow())
    controller.close()
    without_feedforward.close()
    trivial.terminate()
    trivial.freeInstance()
    dostep_us = statistics.median(controller_us)
    without_feedforward_dostep_us = statistics.median(without_feedforward_us)
    trivial_dostep_us = statistics.median(trivial_us)
    counted_steps = 200 if args.quick else 2000
    with tempfile.TemporaryDirectory(prefix="rss6-bench-") as folder:
        callgrind_file = (args.json.with_suffix(".callgrind") if args.json is not None
                          else Path(folder) / "controller.callgrind")
        callgrind_file.parent.mkdir(parents=True, exist_ok=True)
        instructions = instructions_per_period(counted_steps, callgrind_file)
    return {
        "dostep_us": dostep_us,
        "trivial_dostep_us": trivial_dostep_us,
        "ratio": dostep_us / trivial_dostep_us,
        "target_ratio": TARGET_RATIO,
        "meets_target": dostep_us / trivial_dostep_us <= TARGET_RATIO,
        "dostep_mean_us": statistics.fmean(controller_us),
        # the same without the goal's feedforward (deflection_compensation 0): what the
        # monitor, the command's check and its IK cost alone
        "dostep_without_feedforward_us": without_feedforward_dostep_us,
        "ratio_without_feedforward": without_feedforward_dostep_us / trivial_dostep_us,
        "trivial_dostep_mean_us": statistics.fmean(trivial_us),
        "steps": steps,
        "modes_seen": sorted(modes),
        "instructions_per_period": instructions,
        "instruction_count_steps": counted_steps,
    }
