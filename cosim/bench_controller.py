"""`rss6 bench controller`: doStep cost of CascadeController.fmu against Trivial.fmu.

Both FMUs are built on the same shared adaptor and called the same way through fmpy's
FMU2Slave. The controller is driven like a perfect servo would drive it (measured cranks at
the previous goal, currents of the nominal gravity load) while it tracks the paper's circle;
only the doStep calls are timed, interleaved with the trivial FMU's, so both see the same
machine load. Figures: median per-call time in µs and the ratio (target: at most 2).
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from controller.cascade import CascadeController
from controller.core import ControllerCore
from models.params import load_robot
from rss6.paths import FMU_BUILD_DIR

TARGET_RATIO = 2.0


def _open(name: str, start_values: dict[str, str] | None = None):
    path = FMU_BUILD_DIR / f"{name}.fmu"
    description = read_model_description(str(path))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path)),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    vrs = {v.name: v.valueReference for v in description.modelVariables}
    for key, value in (start_values or {}).items():
        slave.setString([vrs[key]], [value])
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, vrs


def _timed(call) -> float:
    start = time.perf_counter_ns()
    call()
    return (time.perf_counter_ns() - start) / 1000.0


def measure(args: argparse.Namespace) -> dict:
    robot = load_robot()
    period_s = robot["bus.control_period_s"]
    steps = 2000 if args.quick else 20000
    controller, vrs = _open("CascadeController", {"controller.trajectory.kind": "circle"})
    trivial, trivial_vrs = _open("Trivial")
    names = lambda prefix: [vrs[f"{prefix}[{i}]"] for i in range(1, 7)]  # noqa: E731
    home_goal = CascadeController(robot).reset()
    u, _ = ControllerCore(robot).expected_torques(robot.home_pose, np.zeros(6), np.zeros(6))
    gain, offset = robot.array("controller.torque_per_current"), robot.array("controller.torque_offset")
    controller.setReal(names("position"), list(home_goal))
    controller.setReal(names("current"), list((u - offset) / gain))
    controller_us, trivial_us = [], []
    modes = set()
    for k in range(steps):
        t = k * period_s
        controller_us.append(_timed(lambda: controller.doStep(t, period_s)))
        trivial.setReal([trivial_vrs["u"]], [float(k)])
        trivial_us.append(_timed(lambda: trivial.doStep(t, period_s)))
        controller.setReal(names("position"), controller.getReal(names("goal_position")))
        modes.add(controller.getInteger([vrs["mode"]])[0])
    for slave in (controller, trivial):
        slave.terminate()
        slave.freeInstance()
    dostep_us = statistics.median(controller_us)
    trivial_dostep_us = statistics.median(trivial_us)
    return {
        "dostep_us": dostep_us,
        "trivial_dostep_us": trivial_dostep_us,
        "ratio": dostep_us / trivial_dostep_us,
        "target_ratio": TARGET_RATIO,
        "meets_target": dostep_us / trivial_dostep_us <= TARGET_RATIO,
        "dostep_mean_us": statistics.fmean(controller_us),
        "trivial_dostep_mean_us": statistics.fmean(trivial_us),
        "steps": steps,
        "modes_seen": sorted(modes),
    }
