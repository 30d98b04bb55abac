"""`rss6 bench plant`: cost of a 1 ms plant step through Rss6Plant.fmu and standalone, and
through Rss6PlantMuJoCo.fmu (``mujoco_dostep_us``, ``mujoco_realtime_factor``, goal 50).

Both runs drive the same motion: the paper's circle (x = 0.025 sin 2t, y = 0.025 cos 2t
about the home pose) as goal ticks from the controller core's IK, precomputed so that only
the plant is timed. The FMU runs are a master's traffic per step through the master's own
FMU slave (``cosim.master.slave.FmuSlave``): set six goal registers, ``fmi2DoStep``, read the 24
servo registers (what the loop reads: ``fmu_step_us`` and ``ratio``); a second FMU run also
reads the truth (pose, twist, joint and motor torques) every step, as a recorder at 1 ms
would (``fmu_step_with_truth_us``, ``ratio_with_truth``). The standalone run is the same
Exudyn model in ONE ``SolveDynamic`` call with the servo update in its pre-step user
function (``Rss6PlantSim.solve_standalone``); it delivers neither registers nor truth.
The truth run also gives the inverse-dynamics mismatch at 2 rad/s that the plant tests only
report: true shaft torque against the core's u (rotor inertia excluded, as at the shaft),
and the current-derived motor torque against u with and without the rotor's inertia.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from controller.core import ControllerCore
from cosim.master.paths import PLANT_FMUS
from cosim.master.slave import FmuSlave
from models import mx64
from models.params import load_robot
from models.plant import Rss6PlantSim, rpy_rate_matrix

STEP_S = 1e-3
CIRCLE_RATE_RAD_S = 2.0
REPEATS = 3                 # interleaved FMU / standalone runs; the fastest of each is reported
FMU_PATH = PLANT_FMUS["exudyn"]
MUJOCO_REALTIME_TARGET = 50.0


def circle_pose(home_pose: np.ndarray, t: float) -> np.ndarray:
    pose = home_pose.copy()
    pose[0] += 0.025 * np.sin(CIRCLE_RATE_RAD_S * t)
    pose[1] += 0.025 * np.cos(CIRCLE_RATE_RAD_S * t)
    return pose


def _rms_pct(measured: np.ndarray, expected: np.ndarray) -> float:
    return float(100.0 * np.sqrt(np.mean((measured - expected) ** 2)) / np.abs(expected).max())


def run_fmu(goal_ticks: np.ndarray, read_truth: bool, fmu_path: Path = FMU_PATH
            ) -> tuple[float, float, dict[str, np.ndarray] | None]:
    """Wall and CPU time per step (s) of the FMU run, and its recorded truth if `read_truth`.

    The FMU is driven as the master drives it (``cosim.master.slave.FmuSlave``: value references
    resolved once into groups, one FMI call per group and type through the master's C
    calls, ``cosim.master._fmi_calls``), not through fmpy's list-building convenience calls.
    """
    pose = circle_pose(load_robot().home_pose, 0.0)
    slave = FmuSlave("bench", fmu_path)
    slave.setup(0.0, None, {f"start_pose[{k}]": float(pose[k - 1]) for k in range(1, 7)})
    slave.start()
    goals = slave.group([f"dxl_goal_position[{k}]" for k in range(1, 7)])
    registers = slave.group([f"{base}[{k}]" for base in (
        "dxl_present_position", "dxl_present_speed", "dxl_present_load", "dxl_current")
        for k in range(1, 7)])
    truth_names = ("pose", "twist", "joint_torque", "motor_torque")
    truth = slave.group([f"{base}[{k}]" for base in truth_names for k in range(1, 7)])
    recorded = np.empty((len(goal_ticks), len(truth)))
    try:
        start, start_cpu = time.perf_counter(), time.process_time()
        for k, step_goals in enumerate(goal_ticks.tolist()):
            slave.set(goals, step_goals)
            slave.do_step(k * STEP_S, STEP_S)
            slave.get(registers)
            if read_truth:
                recorded[k] = slave.get(truth)
        wall_s = (time.perf_counter() - start) / len(goal_ticks)
        cpu_s = (time.process_time() - start_cpu) / len(goal_ticks)
    finally:
        slave.end()
    if not read_truth:
        return wall_s, cpu_s, None
    return wall_s, cpu_s, {name: recorded[:, 6 * i:6 * i + 6] for i, name in enumerate(truth_names)}


def run_standalone(robot, goal_ticks: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Wall and CPU time per step (s) of one ``SolveDynamic`` of the motion, final pose."""
    plant = Rss6PlantSim(robot)
    plant.setup(circle_pose(robot.home_pose, 0.0))
    start, start_cpu = time.perf_counter(), time.process_time()
    plant.solve_standalone(goal_ticks, STEP_S)
    wall_s = (time.perf_counter() - start) / len(goal_ticks)
    cpu_s = (time.process_time() - start_cpu) / len(goal_ticks)
    return wall_s, cpu_s, plant.get("pose")


def torque_mismatch(robot, truth: dict[str, np.ndarray]) -> dict[str, float]:
    """RMS torque mismatches (% of the peak of u) along the recorded motion."""
    poses = truth["pose"]
    rates = np.array([np.concatenate([tw[:3], np.linalg.solve(rpy_rate_matrix(p[3:]), tw[3:])])
                      for p, tw in zip(poses, truth["twist"])])
    accelerations = np.gradient(rates, STEP_S, axis=0)
    window = slice(len(poses) // 5, -1)
    expected = {}
    for rotor in (False, True):
        core = ControllerCore(robot, include_rotor_inertia=rotor)
        expected[rotor] = np.array([core.expected_torques(p, r, a)[0] for p, r, a in zip(
            poses[window], rates[window], accelerations[window])])
    return {
        "shaft_vs_u_rms_pct": _rms_pct(truth["joint_torque"][window], expected[False]),
        "current_vs_u_with_rotor_rms_pct": _rms_pct(truth["motor_torque"][window], expected[True]),
        "current_vs_u_without_rotor_rms_pct": _rms_pct(truth["motor_torque"][window],
                                                       expected[False]),
    }


def measure(args) -> dict:
    """Figures: wall and CPU time per step both ways, ratio, real-time factor, ID mismatch.

    Each time is the fastest of ``REPEATS`` interleaved runs (one with ``--quick``).
    ``ratio`` and ``realtime_factor`` are wall-clock figures; on a machine shared with
    other jobs the CPU figures and ``load_average_1min`` say how much of the wall time was
    this benchmark's. ``cpu_ratio_paired_median`` is the median over the interleaved pairs
    of each pair's CPU ratio: the fastest runs of the two kinds may come from different
    load phases, a pair's two runs are adjacent in time.
    """
    robot = load_robot()
    core = ControllerCore(robot)
    servo = mx64.ServoConstants.from_robot(robot)
    steps = 500 if args.quick else 2000
    goal_ticks = np.array([mx64.position_register(
        core.ik(circle_pose(robot.home_pose, (k + 1) * STEP_S))[6::3], servo)
        for k in range(steps)])
    repeats = 1 if args.quick else REPEATS
    fmu_runs, truth_runs, standalone_runs, same_motion = [], [], [], True
    mujoco_runs = []
    for _ in range(repeats):          # interleaved, so slow phases of other load hit all
        mujoco_wall_s, mujoco_cpu_s, _ = run_fmu(goal_ticks, False, PLANT_FMUS["mujoco"])
        mujoco_runs.append((mujoco_wall_s, mujoco_cpu_s))
        fmu_wall_s, fmu_run_cpu_s, _ = run_fmu(goal_ticks, read_truth=False)
        fmu_runs.append((fmu_wall_s, fmu_run_cpu_s))
        truth_wall_s, truth_cpu_s, truth = run_fmu(goal_ticks, read_truth=True)
        truth_runs.append((truth_wall_s, truth_cpu_s))
        wall_s, cpu_s, final_pose = run_standalone(robot, goal_ticks)
        standalone_runs.append((wall_s, cpu_s))
        same_motion &= bool(np.allclose(final_pose, truth["pose"][-1], atol=1e-9))
    fmu_step_s, fmu_cpu_s = (min(column) for column in zip(*fmu_runs))
    truth_step_s, truth_cpu_s = (min(column) for column in zip(*truth_runs))
    standalone_step_s, standalone_cpu_s = (min(column) for column in zip(*standalone_runs))
    ratio = fmu_step_s / standalone_step_s
    realtime_factor = STEP_S / fmu_step_s
    mujoco_step_s, mujoco_step_cpu_s = (min(column) for column in zip(*mujoco_runs))
    mujoco_truth = run_fmu(goal_ticks, True, PLANT_FMUS["mujoco"])[2]
    return {
        "steps": steps,
        "repeats": repeats,
        "fmu_step_us": fmu_step_s * 1e6,
        "standalone_step_us": standalone_step_s * 1e6,
        "ratio": ratio,
        "realtime_factor": realtime_factor,
        "fmu_step_with_truth_us": truth_step_s * 1e6,
        "ratio_with_truth": truth_step_s / standalone_step_s,
        "ratio_target_met": ratio <= 1.3,
        "realtime_target_met": realtime_factor >= 2.0,
        # CPU time of this process (all threads): the same figures less the other load
        "fmu_step_cpu_us": fmu_cpu_s * 1e6,
        "standalone_step_cpu_us": standalone_cpu_s * 1e6,
        "cpu_ratio": fmu_cpu_s / standalone_cpu_s,
        "cpu_ratio_paired_median": float(np.median(
            [fmu[1] / standalone[1] for fmu, standalone in zip(fmu_runs, standalone_runs)])),
        "cpu_ratio_with_truth_paired_median": float(np.median(
            [fmu[1] / standalone[1] for fmu, standalone in zip(truth_runs, standalone_runs)])),
        "load_average_1min": os.getloadavg()[0],
        "same_final_pose": same_motion,
        **{f"{key}_at_2rad_s": value for key, value in torque_mismatch(robot, truth).items()},
        # Rss6PlantMuJoCo.fmu with the loop's traffic (as fmu_step_us), and the largest
        # difference of its final platform position from the Exudyn plant's (truth runs)
        "mujoco_dostep_us": mujoco_step_s * 1e6,
        "mujoco_step_cpu_us": mujoco_step_cpu_s * 1e6,
        "mujoco_realtime_factor": STEP_S / mujoco_step_s,
        "mujoco_realtime_cpu_factor": STEP_S / mujoco_step_cpu_s,
        "mujoco_realtime_target_met": STEP_S / mujoco_step_s >= MUJOCO_REALTIME_TARGET,
        "mujoco_speedup_vs_exudyn_fmu": fmu_step_s / mujoco_step_s,
        "mujoco_final_pose_diff_m": float(np.abs(mujoco_truth["pose"][-1, :3]
                                                 - truth["pose"][-1, :3]).max()),
    }
