"""Run function of stability studies: the co-simulated outcome of a run and the stability
analysis's prediction for the same parameters, side by side.

:func:`impedance_stability` runs the scenario (a sustained push that puts the controller in
COMPLIANT mode), judges from the recorded wrench estimate whether the loop settled on the axes
whose impedance the run varies, and asks :mod:`cosim.analysis.impedance_loop` whether the
impedance loop of those axes is stable with the run's controller parameters. The study then reports how often the two agree.
"""
from __future__ import annotations

import re
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from models.params import SCHEMA, load_robot

from .engine import run_scenario

CONTROLLER_PREFIX = "controller."
IMPEDANCE_PREFIX = "controller.impedance."
SETTLE_WINDOW_FRACTION = 0.25       # over the last quarter of the run, the wrench estimate
WRENCH_STD_N = 1.0                  # of each judged axis has a standard deviation below this
WRENCH_STD_NM = 0.1                 # (forces) or this (moments). Settled runs show the
                                    # quantisation and friction floor, 0.12-0.9 N; unstable
                                    # loops grow into the drive's current limit, 41-56 N;
                                    # friction limit cycles near the boundary 1.1-7.3 N
                                    # (docs/sweeps.md, stability_map)
POSE_SIGNALS = [f"plant.pose[{i}]" for i in range(1, 7)]
WRENCH_SIGNALS = [f"controller.wrench_est[{i}]" for i in range(1, 7)]
_INDEXED = re.compile(r"^(?P<key>[^\[\]]+)\[(?P<index>\d+)\]$")


def controller_overrides(sets: Mapping[str, str]) -> dict[str, Any]:
    """Robot-file overrides equivalent to the run's controller parameters.

    The controller FMU's parameters are the robot file's keys (lists as 1-based ``key[i]``),
    so ``controller.controller.impedance.damping[1] = 40`` is entry 0 of
    ``controller.impedance.damping``. Entries not set keep their nominal values.
    """
    nominal = load_robot()
    overrides: dict[str, Any] = {}
    for name, text in sets.items():
        if not name.startswith(CONTROLLER_PREFIX):
            continue
        variable = name[len(CONTROLLER_PREFIX):]
        match = _INDEXED.match(variable)
        key = match["key"] if match else variable
        if key not in SCHEMA:
            continue                       # a controller input that is not a robot parameter
        if match:
            values = list(overrides.get(key, nominal[key]))
            values[int(match["index"]) - 1] = float(text)
            overrides[key] = values
        else:
            overrides[key] = float(text)
    return overrides


def impedance_axes(sets: Mapping[str, str]) -> list[int]:
    """The task-space axes (0-based: x, y, z, roll, pitch, yaw) whose impedance the run sets;
    all six if it sets none."""
    axes = set()
    for name in sets:
        match = _INDEXED.match(name[len(CONTROLLER_PREFIX):])
        if name.startswith(CONTROLLER_PREFIX + IMPEDANCE_PREFIX) and match:
            axes.add(int(match["index"]) - 1)
    return sorted(axes) if axes else list(range(6))


def predicted_stable(sets: Mapping[str, str], algorithm: str = "gauss-seidel",
                     plant_step_s: float | None = None) -> bool:
    """The analysis's verdict: the impedance loop of each axis the run sets
    (:func:`impedance_axes`) is stable at the home pose with the run's controller parameters
    and the bus's delays under the run's coupling scheme (`algorithm`, and the plant's step
    for Jacobi; :func:`cosim.analysis.impedance_loop.bus_delays`)."""
    from cosim.analysis.impedance_loop import axis_impedances, bus_delays, impedance_closed_loop
    from cosim.analysis.margins import is_stable
    from models.mx64 import MotorConstants, ServoConstants

    robot = load_robot(overrides=controller_overrides(sets))
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    delays = bus_delays(robot, algorithm, plant_step_s)
    period_s = robot["bus.control_period_s"]
    axes = axis_impedances(robot, robot.home_pose)
    return all(is_stable(impedance_closed_loop(motor, servo, axes[i], delays.command_s,
                                               delays.measurement_periods, period_s))
               for i in impedance_axes(sets))


def settled_window(results: np.ndarray, names: list[str]) -> np.ndarray:
    """The signals ``names`` over the last :data:`SETTLE_WINDOW_FRACTION` of the run, one
    column each."""
    missing = [name for name in names if name not in results.dtype.names]
    if missing:
        raise KeyError(f"the stability outcome needs the recorded signals {missing}")
    time_s = results["time"]
    window = time_s >= time_s[-1] - SETTLE_WINDOW_FRACTION * (time_s[-1] - time_s[0])
    return np.column_stack([results[name][window].astype(float) for name in names])


def settled_spread(results: np.ndarray) -> np.ndarray:
    """Peak-to-peak of each pose coordinate (m, m, m, rad, rad, rad) over the settling
    window, shape (6,)."""
    pose = settled_window(results, POSE_SIGNALS)
    return pose.max(axis=0) - pose.min(axis=0)


def settled_wrench_std(results: np.ndarray) -> np.ndarray:
    """Standard deviation of each wrench-estimate entry (N, N, N, N m, N m, N m) over the
    settling window, shape (6,): an oscillating loop shows in the estimate first."""
    return settled_window(results, WRENCH_SIGNALS).std(axis=0)


def impedance_stability(scenario: Path, sets: Mapping[str, str],
                        swaps: Mapping[str, Path]) -> dict[str, Any]:
    """One co-simulation and its predicted outcome: the run-function signature.

    Returns
    -------
    dict
        The master's summary (without plot paths), plus ``stable`` (on every axis of
        :func:`impedance_axes`, over the last quarter of the run, the wrench estimate's
        standard deviation stayed below :data:`WRENCH_STD_N` or :data:`WRENCH_STD_NM`: an
        oscillating or diverging loop shows there, a slow but steady approach to F/K does
        not), ``wrench_std_N`` (largest force deviation), ``settle_band_mm`` and
        ``settle_band_mrad`` (largest position and angle peak-to-peak, for the plots) and
        ``predicted_stable`` (:func:`predicted_stable`, for the run's coupling scheme and
        plant step).
    """
    with tempfile.TemporaryDirectory(prefix="rss6-stability-") as scratch:
        summary = dict(run_scenario(scenario, sets, swaps, out_dir=Path(scratch)))
        results = np.load(Path(scratch) / "results.npy")
    summary.pop("plots", None)
    spread, wrench_std = settled_spread(results), settled_wrench_std(results)
    axes = impedance_axes(sets)
    wrench_limits = np.array([WRENCH_STD_N] * 3 + [WRENCH_STD_NM] * 3)
    return {**summary, "stable": bool(np.all(wrench_std[axes] < wrench_limits[axes])),
            "settle_band_mm": 1e3 * float(spread[:3].max()),
            "settle_band_mrad": 1e3 * float(spread[3:].max()),
            "wrench_std_N": float(wrench_std[:3].max()),
            "predicted_stable": predicted_stable(sets, summary["algorithm"],
                                                 summary["steps_s"]["plant"])}
