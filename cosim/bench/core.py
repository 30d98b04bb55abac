"""`rss6 bench core`: rate of the full force-monitor computation (FK from the measured crank
angles, IK, G, g, RNEA, u, w_e, cond), in the native C loop (``build/bin/rss6_bench_core``)
and through the Python binding."""
from __future__ import annotations

import argparse
import ctypes
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from controller.core import ControllerCore, ControllerCoreError
from models.params import load_robot
from cosim.master.paths import BUILD_DIR

BENCH_BINARY = BUILD_DIR / "bin" / "rss6_bench_core"


def measured_state(core: ControllerCore, pose: np.ndarray) -> list[np.ndarray]:
    """A measured state near ``pose``: crank angles and rates, pose acceleration, drive torques
    (expected torques plus a 1 N push along x), and a pose guess 1 mm away."""
    pose_rate = np.array([0.02, -0.01, 0.015, 0.05, -0.04, 0.03])
    pose_acc = np.array([0.2, -0.1, 0.3, 0.5, 0.2, -0.4])
    G, _ = core.loop_jacobian(pose, pose_rate)
    G_u = G[6::3]
    u, _ = core.expected_torques(pose, pose_rate, pose_acc)
    tau_actual = u - np.linalg.solve(G_u.T, np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    guess = pose + np.array([1e-3, 0.0, 0.0, 0.0, 0.0, 0.0])
    return [core.ik(pose)[6::3], G_u @ pose_rate, pose_acc, tau_actual, guess]


def friction_state(robot) -> np.ndarray:
    """The controller's friction settings as the native loop reads them: Coulomb (6),
    viscous (6), speed scale."""
    return np.concatenate([robot.array("controller.friction.coulomb"),
                           robot.array("controller.friction.viscous"),
                           [robot["controller.friction.speed_scale"]]])


def native_rate(core: ControllerCore, state: list[np.ndarray], iterations: int,
                variant: str = "plain") -> dict:
    """Run the native loop on the core's model: the force monitor alone (``plain``), with
    the drives' friction (``friction``), or with friction and the momentum observer's
    update (``observer``); `state` ends with :func:`friction_state`.

    ``force_monitor_hz`` counts the loop's own CPU time (the rate on one core, whatever else
    the shared machine runs); ``force_monitor_wall_hz`` is the wall-clock rate.
    """
    if not BENCH_BINARY.exists():
        raise ControllerCoreError(f"{BENCH_BINARY} not found: run `make setup`")
    with tempfile.TemporaryDirectory() as directory:
        state_file = Path(directory) / "state.bin"
        state_file.write_bytes(ctypes.string_at(ctypes.addressof(core._model),
                                                ctypes.sizeof(core._model))
                               + np.concatenate(state).astype(np.float64).tobytes())
        output = subprocess.run([str(BENCH_BINARY), str(state_file), str(iterations), variant],
                                check=True, capture_output=True, text=True).stdout.split()
    figures = dict(zip(output[::2], (float(value) for value in output[1::2])))
    return {"force_monitor_hz": figures["iterations"] / figures["cpu_seconds"],
            "force_monitor_wall_hz": figures["iterations"] / figures["seconds"],
            "force_monitor_cpu_us": 1e6 * figures["cpu_seconds"] / figures["iterations"],
            "fk_iterations_mean": figures["fk_iterations_mean"],
            "native_iterations": int(figures["iterations"])}


def binding_rate(core: ControllerCore, state: list[np.ndarray], iterations: int) -> float:
    """Force-monitor calls per second through the Python binding (wall clock)."""
    crank_angles, crank_rates, pose_acc, tau_actual, guess = state[:5]
    start = time.perf_counter()
    for _ in range(iterations):
        guess = core.force_monitor(crank_angles, crank_rates, pose_acc, tau_actual, guess)["pose"]
    return iterations / (time.perf_counter() - start)


def measure(args: argparse.Namespace) -> dict:
    """Figures of `rss6 bench core` (``args.quick``: fewer repetitions)."""
    robot = load_robot()
    core = ControllerCore(robot)
    pose = robot.home_pose + np.array([0.01, -0.015, 0.02, 0.03, -0.02, 0.04])
    state = measured_state(core, pose) + [friction_state(robot)]
    iterations = 20_000 if args.quick else 500_000
    native = native_rate(core, state, iterations)
    variants = {variant: native_rate(core, state, iterations, variant)["force_monitor_hz"]
                for variant in ("friction", "observer")}
    python_iterations = 2_000 if args.quick else 20_000
    return {**native,
            "force_monitor_friction_hz": variants["friction"],
            "force_monitor_observer_hz": variants["observer"],
            "python_binding_hz": binding_rate(core, state, python_iterations),
            "python_iterations": python_iterations,
            "target_native_hz": 100_000.0,
            "meets_target": min(native["force_monitor_hz"], *variants.values()) >= 100_000.0}
