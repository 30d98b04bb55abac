"""Excitation for identification: rest-to-rest quintic segments through random waypoints
(the controller's ``waypoints`` trajectory, so the loop runs exactly what was designed),
the candidate whose base-parameter regressor is best conditioned chosen among several, each
checked inside the workspace (every sample feasible for the controller: reach, joint limits,
cone, singularity) and the drives' limits (crank speed, expected torque) on the nominal
model. Pure apart from writing the waypoint CSV the controller reads."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.cascade import CascadeController
from controller.core import ControllerCore, ControllerCoreError
from cosim.identify.model import Samples, regressor, weighted_least_squares
from models.params import RobotParams

# the box the waypoints are drawn from, about the home pose: x, y within a disc, z, angles
RADIUS_M = 0.03
HEAVE_M = 0.04
ANGLE_RAD = 0.12
SPEED_FRACTION = 0.6       # of the no-load crank speed at the supply voltage
TORQUE_FRACTION = 0.5      # of the stall torque (the current limit)
DESIGN_STEP_S = 0.05       # samples of a candidate's regressor


@dataclass
class Excitation:
    waypoint_file: Path
    duration_s: float         # the last waypoint's time
    condition: float          # of the design regressor (column-scaled, identifiable part)
    candidates: int


def _write_waypoints(path: Path, times_s: np.ndarray, poses: np.ndarray) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["t,x,y,z,roll,pitch,yaw"] + [",".join(repr(float(v)) for v in (t, *pose))
                                          for t, pose in zip(times_s, poses)]
    path.write_text("\n".join(lines) + "\n")
    return path


def sample_trajectory(robot: RobotParams, waypoint_file: Path, duration_s: float,
                      step_s: float) -> Samples:
    """The trajectory's poses, rates and accelerations every `step_s`, with the nominal
    model's crank rates and expected torques (as ideal measurements)."""
    controller = CascadeController(robot, waypoint_file=waypoint_file, kind="waypoints")
    core = ControllerCore(robot)
    rows = [controller.trajectory(t) for t in np.arange(0.0, duration_s, step_s)]
    pose, rate, acc = (np.array(column) for column in zip(*rows))
    crank_rate, torque = [], []
    for y, yd, ydd in zip(pose, rate, acc):
        core.check_pose(y)
        G, _ = core.loop_jacobian(y, yd)
        crank_rate.append(G[6::3] @ yd)
        torque.append(core.expected_torques(y, yd, ydd)[0])
    return Samples(pose, rate, acc, np.array(crank_rate), np.array(torque))


def within_limits(robot: RobotParams, samples: Samples) -> bool:
    stall_Nm = (robot["motor.gear_efficiency"] * robot["motor.gear_ratio"]
                * robot["motor.torque_constant"] * robot["motor.current_limit"])
    no_load_rad_s = robot["motor.supply_voltage"] / (robot["motor.torque_constant"]
                                                   * robot["motor.gear_ratio"])
    return bool(np.abs(samples.crank_rate).max() <= SPEED_FRACTION * no_load_rad_s
                and np.abs(samples.torque_Nm).max() <= TORQUE_FRACTION * stall_Nm)


def design(robot: RobotParams, out_dir: Path, n_waypoints: int = 40,
           segment_s: float = 0.5, candidates: int = 6, seed: int = 1,
           name: str = "excitation") -> Excitation:
    """The best-conditioned feasible candidate of `candidates` random waypoint sets,
    written to ``out_dir/<name>.csv``.

    Raises
    ------
    ValueError
        No candidate stays inside the workspace and the drives' limits.
    """
    rng = np.random.default_rng(seed)
    home = robot.home_pose
    speed_scale = robot["controller.friction.speed_scale"]
    best = None
    times_s = segment_s * np.arange(1, n_waypoints + 1)
    for candidate in range(candidates):
        radius = RADIUS_M * np.sqrt(rng.uniform(size=n_waypoints))
        azimuth = rng.uniform(0.0, 2.0 * np.pi, size=n_waypoints)
        poses = np.tile(home, (n_waypoints, 1))
        poses[:, 0] += radius * np.cos(azimuth)
        poses[:, 1] += radius * np.sin(azimuth)
        poses[:, 2] += rng.uniform(-HEAVE_M, HEAVE_M, size=n_waypoints)
        poses[:, 3:] += rng.uniform(-ANGLE_RAD, ANGLE_RAD, size=(n_waypoints, 3))
        poses[-1] = home                       # ends at rest where it started
        path = _write_waypoints(out_dir / f"{name}_candidate.csv", times_s, poses)
        try:
            samples = sample_trajectory(robot, path, times_s[-1], DESIGN_STEP_S)
        except ControllerCoreError:
            continue                           # a sample outside the workspace
        if not within_limits(robot, samples):
            continue
        Y = regressor(samples, robot, speed_scale)
        fit = weighted_least_squares(Y, samples.torque_Nm.reshape(-1), np.zeros(Y.shape[1]))
        if best is None or fit.condition < best[0]:
            best = (fit.condition, poses)
    if best is None:
        raise ValueError(f"identify: none of {candidates} excitation candidates stays inside "
                         "the workspace and the drives' limits")
    (out_dir / f"{name}_candidate.csv").unlink(missing_ok=True)
    path = _write_waypoints(out_dir / f"{name}.csv", times_s, best[1])
    return Excitation(path, float(times_s[-1]), float(best[0]), candidates)
