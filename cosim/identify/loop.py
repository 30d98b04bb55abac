"""The identification's runs through the loop: a scenario that drives the excitation with the
force monitor out of the way, and the measured samples the fit takes (FK of the measured
cranks, zero-phase low-pass, derivatives, decimation)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.master.paths import DEFAULT_SYSTEM

SYSTEM = DEFAULT_SYSTEM
RECORD_INTERVAL_S = 0.002
SETTLE_S = 0.5             # the servos load up and the first segment starts
FILTER_HZ = 8.0            # zero-phase low-pass on poses and torques (the excitation's band)
DECIMATE = 5               # fit every 5th filtered sample (10 ms)


def scenario_text(waypoint_file: Path, duration_s: float, robot_file: Path | None) -> str:
    """A scenario that runs the waypoints with the monitor's thresholds out of reach (the
    nominal model's estimate must not stop the excitation) and records the bus's readings."""
    signals = [f'"bus.{name}[{i}]"' for name in ("position", "velocity", "current")
               for i in range(1, 7)] + ['"controller.mode"']
    plant = f'"plant.robot_file" = "{robot_file}"\n' if robot_file is not None else ""
    return f'''description = "rss6 identify: excitation through the loop"
system = "{SYSTEM}"
stop_time_s = {duration_s + 0.5}

[parameters]
"controller.controller.trajectory.kind" = "waypoints"
"controller.controller.trajectory.waypoint_file" = "{waypoint_file}"
"controller.controller.monitor.force_threshold_on" = 1000.0
"controller.controller.monitor.force_threshold_off" = 900.0
"controller.controller.monitor.moment_threshold_on" = 1000.0
"controller.controller.monitor.moment_threshold_off" = 900.0
{plant}
[record]
interval_s = {RECORD_INTERVAL_S}
signals = [{", ".join(signals)}]
'''


def measured_samples(results: np.ndarray, robot, duration_s: float):
    """Poses by FK of the measured cranks, zero-phase low-passed and differentiated;
    crank rates from the filtered cranks; torques k i filtered the same way; decimated."""
    from scipy.signal import butter, filtfilt

    from controller.core import ControllerCore
    from cosim.identify.model import Samples

    core = ControllerCore(robot)
    cranks = np.column_stack([results[f"bus.position[{i}]"] for i in range(1, 7)])
    currents = np.column_stack([results[f"bus.current[{i}]"] for i in range(1, 7)])
    torque = currents * robot.array("controller.torque_per_current")
    guess = robot.home_pose
    poses = []
    for q in cranks:
        guess = core.forward_kinematics(q, guess)
        poses.append(guess)
    b, a = butter(4, FILTER_HZ * 2.0 * RECORD_INTERVAL_S)
    pose = filtfilt(b, a, np.array(poses), axis=0)
    crank = filtfilt(b, a, cranks, axis=0)
    torque = filtfilt(b, a, torque, axis=0)
    rate = np.gradient(pose, RECORD_INTERVAL_S, axis=0)
    acc = np.gradient(rate, RECORD_INTERVAL_S, axis=0)
    crank_rate = np.gradient(crank, RECORD_INTERVAL_S, axis=0)
    t = results["time"]
    keep = np.flatnonzero((t >= SETTLE_S) & (t <= duration_s))[::DECIMATE]
    return Samples(pose[keep], rate[keep], acc[keep], crank_rate[keep], torque[keep]), t[keep]


def run_loop(out_dir: Path, excitation, robot_file: Path | None, name: str,
             hardware: str | None = None) -> np.ndarray:
    """Run the excitation through the loop (the simulated bus, or the serial path on
    `hardware`) and return the recorded results."""
    from cosim.master.results import read_results
    from cosim.master.runner import run_scenario

    scenario = out_dir / f"{name}.toml"
    scenario.write_text(scenario_text(excitation.waypoint_file, excitation.duration_s,
                                      robot_file))
    run_scenario(scenario, out_dir / name, progress=True, hardware=hardware)
    return read_results(out_dir / name / "results.npy")
