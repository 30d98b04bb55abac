"""`rss6 bench plants-agree`: the MuJoCo plant against the Exudyn plant on every scenario.

Every committed scenario runs twice through the whole loop, once per plant (the same
controller and bus FMUs), and the figures compare the two:

- ``<scenario>_passed_exudyn``, ``<scenario>_passed_mujoco``: each verdict;
  ``<scenario>_<figure>_exudyn`` / ``_mujoco``: its pass figures (``FIGURES``).
- track_circle, recorded at 1 ms: ``crank_rms_rad`` (RMS over time and legs of the crank
  angle difference; target ≤ 1e-4), ``joint_torque_rms_pct_of_peak`` (RMS of the shaft-torque
  difference, % of the Exudyn plant's peak |torque|; target ≤ 1), the same after a 10 ms
  moving average (``..._10ms_...``: what the controller's 10 ms filter sees; the raw figure is
  the two plants' ±1-tick servo dither in different phases), ``joint_torque_max_pct_of_peak``.
- ``loop_closure_max_m``: the MuJoCo plant's largest ``constraint_error`` over all the runs
  (target ≤ 1e-6).
- ``wrench_static_max_error_pct_diff`` (target ≤ 0.2 percentage points),
  ``comply_platform_return_error_mm_diff`` (target ≤ 0.1 mm).
- ``realtime_factor_<plant>``: summed simulated over summed wall time of the runs.

``--quick`` shortens every run to 2 s (a smoke run: verdicts of shortened runs are not the
scenarios' verdicts).
"""
from __future__ import annotations

import csv
import tempfile
from pathlib import Path

import numpy as np

from cosim.master.paths import PLANT_FMUS, SCENARIO_DIR
from cosim.master.runner import run_scenario

MUJOCO_FMU = PLANT_FMUS["mujoco"]
PLANTS = {"exudyn": {}, "mujoco": {"plant": MUJOCO_FMU}}
# scenario -> its pass figures in summary.json
FIGURES = {
    "track_circle": ["rms_error_pct"], "track_heave": ["rms_error_pct"],
    "id_check": ["rms_diff_pct"], "wrench_static": ["max_error_pct", "mean_error_pct"],
    "collision": ["detect_ms", "stop_ms"], "collision_obstacle": ["detect_ms", "stop_ms"],
    "comply_platform": ["return_error_mm", "direction_error_deg"],
    "comply_body": ["direction_error_deg", "return_error_mm"],
}
LEGS = range(1, 7)
TRACKED = [f"plant.joint_angle[{i}]" for i in LEGS] + [f"plant.joint_torque[{i}]" for i in LEGS]


def _run(scenario: Path, swaps: dict, record: list[str], interval_s: float | None,
         stop_s: float | None) -> tuple[dict, dict[str, np.ndarray]]:
    """(summary, recorded signals by name) of one run."""
    with tempfile.TemporaryDirectory(prefix="rss6-agree-") as folder:
        sets = {"scenario.stop_time_s": str(stop_s)} if stop_s is not None else {}
        summary = run_scenario(scenario, Path(folder), sets, swaps, record=record,
                               record_interval_s=interval_s)
        with open(Path(folder) / "results.csv", newline="") as handle:
            rows = list(csv.DictReader(handle))
    return summary, {key: np.array([float(row[key]) for row in rows]) for key in rows[0]}


def _moving_average(values: np.ndarray, samples: int) -> np.ndarray:
    return np.convolve(values, np.ones(samples) / samples, mode="valid")


def tracking_agreement(signals: dict[str, dict[str, np.ndarray]], interval_s: float) -> dict:
    """Crank-angle and shaft-torque agreement of two runs recorded at ``interval_s``."""
    exudyn, mujoco = signals["exudyn"], signals["mujoco"]
    angle = np.array([exudyn[f"plant.joint_angle[{i}]"] - mujoco[f"plant.joint_angle[{i}]"]
                      for i in LEGS])
    torque = {name: np.array([run[f"plant.joint_torque[{i}]"] for i in LEGS])
              for name, run in signals.items()}
    peak = float(np.abs(torque["exudyn"]).max())
    window = max(1, int(round(0.01 / interval_s)))
    smoothed = np.array([_moving_average(torque["exudyn"][i], window)
                         - _moving_average(torque["mujoco"][i], window) for i in range(6)])
    difference = torque["exudyn"] - torque["mujoco"]
    return {
        "crank_rms_rad": float(np.sqrt((angle ** 2).mean())),
        "crank_max_rad": float(np.abs(angle).max()),
        "joint_torque_peak_Nm": peak,
        "joint_torque_rms_pct_of_peak": 100.0 * float(np.sqrt((difference ** 2).mean())) / peak,
        "joint_torque_10ms_rms_pct_of_peak": 100.0 * float(np.sqrt((smoothed ** 2).mean())) / peak,
        "joint_torque_max_pct_of_peak": 100.0 * float(np.abs(difference).max()) / peak,
    }


def measure(args) -> dict:
    """Run every committed scenario with both plants and compare (module docstring)."""
    stop_s = 2.0 if args.quick else None
    figures: dict = {}
    closure = 0.0
    simulated, wall = {name: 0.0 for name in PLANTS}, {name: 0.0 for name in PLANTS}
    for name, keys in FIGURES.items():
        scenario = SCENARIO_DIR / f"{name}.toml"
        tracked = name == "track_circle"
        record = TRACKED + ["plant.constraint_error"] if tracked else ["plant.constraint_error"]
        signals = {}
        for plant, swaps in PLANTS.items():
            summary, signals[plant] = _run(scenario, swaps, record, 0.001 if tracked else None,
                                           stop_s)
            figures[f"{name}_passed_{plant}"] = bool(summary["passed"])
            for key in keys:
                figures[f"{name}_{key}_{plant}"] = float(summary[key])
            simulated[plant] += float(summary["stop_time_s"])
            wall[plant] += float(summary["wall_time_s"])
        closure = max(closure, float(signals["mujoco"]["plant.constraint_error"].max()))
        if tracked:
            figures.update(tracking_agreement(signals, 0.001))
    figures["loop_closure_max_m"] = closure
    figures["wrench_static_max_error_pct_diff"] = abs(
        figures["wrench_static_max_error_pct_mujoco"] - figures["wrench_static_max_error_pct_exudyn"])
    figures["wrench_static_mean_error_pct_diff"] = abs(
        figures["wrench_static_mean_error_pct_mujoco"] - figures["wrench_static_mean_error_pct_exudyn"])
    figures["comply_platform_return_error_mm_diff"] = abs(
        figures["comply_platform_return_error_mm_mujoco"]
        - figures["comply_platform_return_error_mm_exudyn"])
    for plant in PLANTS:
        figures[f"realtime_factor_{plant}"] = simulated[plant] / wall[plant]
    figures["all_passed"] = all(figures[f"{n}_passed_{p}"] for n in FIGURES for p in PLANTS)
    return figures
