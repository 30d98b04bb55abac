"""``rss6 analyse [--out DIR]``: stability of the servo and impedance loops, report (Markdown
and HTML) and JSON."""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from cosim.analysis import report
from cosim.analysis.agreement import impedance_step_agreement, servo_step_agreement
from cosim.analysis.impedance_loop import axis_impedances, bus_delays
from cosim.analysis.inertia import load_inertia_range
from cosim.analysis.page import write_analysis_page
from cosim.master.execution import ALGORITHMS
from cosim.master.paths import DEFAULT_SYSTEM
from cosim.master.ssd import read_ssd
from models.params import load_robot
from cosim.master.paths import REPO_ROOT

SERVO_MAP_P_REGISTERS = np.arange(8, 255, 8)
SERVO_MAP_DELAYS_S = np.arange(0.0, 0.061, 0.002)
IMPEDANCE_MAP_STIFFNESS_FACTORS = np.geomspace(0.1, 10.0, 9)
IMPEDANCE_MAP_DAMPING_RATIOS = np.array([0.2, 0.4, 0.7, 1.0, 1.5, 2.0, 3.0, 5.0])


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "out" / "analysis",
                        help="folder for report.md, report.html, analysis.json and the PNG figures "
                             "(default out/analysis)")
    parser.add_argument("--robot", type=Path, default=None,
                        help="parameter file (default models/robot.toml)")
    parser.add_argument("--algorithm", choices=ALGORITHMS, default="gauss-seidel",
                        help="the master's coupling scheme the loop delays are for "
                             "(default gauss-seidel, the scenarios' default; jacobi adds a "
                             "control period and a plant step to the command)")


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    out_dir = args.out
    out_dir.mkdir(parents=True, exist_ok=True)
    inertias = load_inertia_range(robot)
    plant_step_s = read_ssd(DEFAULT_SYSTEM).components["plant"].step_s
    delays = bus_delays(robot, args.algorithm, plant_step_s)
    print("servo loop ...", flush=True)
    servo = report.servo_figures(robot, inertias)
    print("impedance loops ...", flush=True)
    impedance = report.impedance_figures(robot, delays)
    print("agreement with simulation (plant, then co-simulation) ...", flush=True)
    servo_step = servo_step_agreement(robot)
    with tempfile.TemporaryDirectory(prefix="rss6-analyse-") as scratch:
        impedance_step = impedance_step_agreement(robot, Path(scratch),
                                                  algorithm=args.algorithm)
    figures = {"servo": servo, "impedance": impedance,
               "sim_agreement": {"servo": servo_step.figures(),
                                 "impedance": impedance_step.figures(),
                                 "passed": servo_step.passed and impedance_step.passed}}
    print("stability maps and plots ...", flush=True)
    plots = [(name, name) for name in report.plot_servo_loop(robot, inertias.largest_kgm2,
                                                             out_dir)]
    plots.append((report.plot_impedance_bode(robot, delays, out_dir), "impedance loops"))
    report.plot_step(servo_step, "servo goal step, leg 1 at home", "present position [ticks]",
                     1.0, out_dir / "servo_step.png")
    report.plot_step(impedance_step, "impedance: 5 N step along x", "x deviation [mm]", 1e3,
                     out_dir / "impedance_step.png")
    plots += [("servo_step.png", "servo step"), ("impedance_step.png", "impedance step")]
    servo_map = report.servo_stability_map(robot, inertias.largest_kgm2,
                                           SERVO_MAP_P_REGISTERS, SERVO_MAP_DELAYS_S)
    report.plot_map([servo_map], SERVO_MAP_P_REGISTERS, SERVO_MAP_DELAYS_S * 1e3,
                    ["servo loop, worst inertia"], "P gain register", "added loop delay [ms]",
                    ("unstable", "stable", "critically damped"),
                    [(robot["servo.p_gain_register"], 0.0)], out_dir / "servo_map.png")
    axes = axis_impedances(robot, robot.home_pose)
    impedance_maps = [report.impedance_stability_map(robot, axis, delays,
                                                     IMPEDANCE_MAP_STIFFNESS_FACTORS,
                                                     IMPEDANCE_MAP_DAMPING_RATIOS)
                      for axis in axes]
    report.plot_map(impedance_maps, np.log10(IMPEDANCE_MAP_STIFFNESS_FACTORS),
                    IMPEDANCE_MAP_DAMPING_RATIOS,
                    [f"{name}: M = {axis.mass:.3g}" for name, axis in zip(report.AXES, axes)],
                    "log10(K / K_default)", "apparent ζ = (D + b) / 2√(K(M + m))",
                    ("unstable", "stable", f"GM ≥ {report.IMPEDANCE_GAIN_MARGIN_TARGET:g}"),
                    [(0.0, axis.apparent_damping_ratio) for axis in axes],
                    out_dir / "impedance_map.png")
    plots += [("servo_map.png", "servo stability map"),
              ("impedance_map.png", "impedance stability maps")]
    path = report.write_report(figures, plots, out_dir)
    page = write_analysis_page(out_dir)
    print(f"wrote {path}, {page} and {out_dir / 'analysis.json'}; sim agreement passed: "
          f"{figures['sim_agreement']['passed']}")
    return 0
