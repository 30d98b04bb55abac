"""The identification run: design, the loop, the fit, identified.toml, report.md, plots."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cosim.identify import loop
from cosim.identify.overlay import write_overlay
from cosim.identify.excitation import design
from cosim.identify.model import (N_INERTIAL, NAMES, UNITS, consistency,
                                  constrain_platform_inertia, drive_parameters,
                                  inertial_parameters, regressor, robot_keys,
                                  weighted_least_squares)
from models.params import load_robot


def true_parameters(truth) -> np.ndarray:
    """The plant's values in the fit's parameters (its friction's Coulomb level and viscous
    slope; no current offset). The plant's Coulomb friction is linear below 0.02 rad/s and
    constant above, the fit's a tanh: the levels compare, not the shapes."""
    drives = np.concatenate([np.full(6, truth["motor.coulomb_friction"]),
                             np.full(6, truth["motor.viscous_friction"]), np.zeros(6)])
    return np.concatenate([inertial_parameters(truth), drives])


def residual_pct(Y: np.ndarray, torque: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """RMS of measured minus predicted torque per motor, % of that motor's peak."""
    measured = torque.reshape(-1, 6)
    error = measured - (Y @ theta).reshape(-1, 6)
    return 100.0 * np.sqrt(np.mean(error ** 2, axis=0)) / np.abs(measured).max(axis=0)


def _plot(path: Path, time_s, measured, nominal, identified) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(6, 1, figsize=(9, 11), sharex=True)
    for leg, axis in enumerate(axes):
        axis.plot(time_s, measured[:, leg], "k", lw=1.0, label="measured k·i")
        axis.plot(time_s, nominal[:, leg], "tab:blue", lw=0.8, label="nominal model")
        axis.plot(time_s, identified[:, leg], "tab:red", lw=0.8, ls="--",
                  label="identified model")
        axis.set_ylabel(f"motor {leg + 1}\ntorque [N·m]")
        axis.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("time [s]")
    figure.suptitle("validation trajectory (not used for the fit): drive torques")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def identify(out_dir: Path, robot_file: Path | None, n_waypoints: int, seed: int,
             hardware: str | None = None) -> dict:
    """Design, run, fit, check, write; returns the summary (also ``identify.json``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    nominal = load_robot()
    truth = load_robot(robot_file) if robot_file is not None else nominal
    speed_scale = nominal["controller.friction.speed_scale"]
    theta_nominal = np.concatenate([inertial_parameters(nominal), drive_parameters(nominal)])
    sets = {}
    for name, waypoints, design_seed in (("excitation", n_waypoints, seed),
                                         ("validation", max(8, n_waypoints // 2), seed + 1000)):
        excitation = design(nominal, out_dir, waypoints, seed=design_seed, name=name,
                            candidates=6 if name == "excitation" else 1)
        results = loop.run_loop(out_dir, excitation, robot_file, name, hardware)
        samples, time_s = loop.measured_samples(results, nominal, excitation.duration_s)
        Y = regressor(samples, nominal, speed_scale)
        sets[name] = (excitation, samples, time_s, Y)
    excitation, samples, _, Y = sets["excitation"]
    fit = weighted_least_squares(Y, samples.torque_Nm.reshape(-1), theta_nominal)
    fit.theta, constrained = constrain_platform_inertia(fit.theta)
    problems = consistency(fit.theta, nominal)
    theta_true = true_parameters(truth)
    _, validation, time_val, Y_val = sets["validation"]
    torque_val = validation.torque_Nm.reshape(-1)
    residual_identified = residual_pct(Y_val, torque_val, fit.theta)
    residual_nominal = residual_pct(Y_val, torque_val, theta_nominal)
    plot = _plot(out_dir / "validation_torques.png", time_val, validation.torque_Nm,
                 (Y_val @ theta_nominal).reshape(-1, 6), (Y_val @ fit.theta).reshape(-1, 6))
    keys = robot_keys(fit.theta, nominal)
    if not problems:
        write_overlay(out_dir / "identified.toml", keys,
                          "# rss6 identify: the identified robot, an overlay of models/robot.toml "
                          "keys\n# (rss6 run SCENARIO --nominal identified.toml); report.md "
                          "says how it was found.")
    summary = {
        "consistent": not problems,
        "platform_inertia_constrained": constrained is not None,
        "regressor_condition": fit.condition,
        "design_condition": excitation.condition,
        "identifiable_combinations": fit.rank,
        "parameters": len(NAMES),
        "validation_residual_pct_identified_max": float(residual_identified.max()),
        "validation_residual_pct_nominal_max": float(residual_nominal.max()),
    }
    (out_dir / "identify.json").write_text(json.dumps(
        {**summary, "problems": problems, "unidentified": fit.unidentified,
         "identified": dict(zip(NAMES, fit.theta.tolist())),
         "true": dict(zip(NAMES, theta_true.tolist()))}, indent=2) + "\n")
    _report(out_dir / "report.md", summary, fit, theta_nominal, theta_true, problems,
            residual_identified, residual_nominal, plot, robot_file, excitation, constrained)
    return summary


def _report(path, summary, fit, theta_nominal, theta_true, problems, residual_identified,
            residual_nominal, plot, robot_file, excitation, constrained) -> None:
    rows = []
    for j, name in enumerate(NAMES):
        error = (f"{100.0 * (fit.theta[j] / theta_true[j] - 1.0):+.1f} %"
                 if abs(theta_true[j]) > 1e-12 else f"{fit.theta[j] - theta_true[j]:+.3g}")
        flag = " (not identifiable: nominal)" if name in fit.unidentified else ""
        rows.append(f"| {name}{flag} | {UNITS[name]} | {theta_nominal[j]:.5g} | "
                    f"{fit.theta[j]:.5g} | {theta_true[j]:.5g} | {error} |")
    lines = [
        "# rss6 identify", "",
        f"Robot identified: {robot_file or 'models/robot.toml'} (the plant's true robot; its "
        "values are the 'true' column); controller's starting model: models/robot.toml.", "",
        f"- Excitation: {excitation.waypoint_file.name}, rest-to-rest quintic segments through "
        f"random waypoints, the best-conditioned of {excitation.candidates} feasible candidates "
        f"(condition {summary['design_condition']:.1f} on the nominal model), "
        f"{excitation.duration_s:.1f} s.",
        f"- Regressor: {summary['parameters']} parameters ({N_INERTIAL} inertial in barycentric "
        f"form, Coulomb, viscous and offset per motor), {summary['identifiable_combinations']} "
        f"identifiable combinations; condition number of the column-scaled regressor "
        f"{summary['regressor_condition']:.1f}.",
        "- Fit: two-step weighted least squares (weights: each motor's residual std, "
        + ", ".join(f"{s * 1e3:.2f}" for s in fit.motor_std_Nm) + " mN·m).",
        "- Physical consistency: " + ("consistent (positive masses, the platform's inertia "
                                      "about its COM positive definite with the triangle "
                                      "inequalities, COMs on their links, friction ≥ 0)"
                                      if not problems else "NOT consistent: " + "; ".join(problems))
        + (f" (constrained: {constrained})" if constrained else ""),
        "", "| parameter | unit | nominal | identified | true | identified vs true |",
        "|---|---|---|---|---|---|", *rows, "",
        "## Validation (a second trajectory, not used for the fit)", "",
        "| motor | residual, nominal model [% of peak] | residual, identified [% of peak] |",
        "|---|---|---|",
        *[f"| {leg + 1} | {residual_nominal[leg]:.2f} | {residual_identified[leg]:.2f} |"
          for leg in range(6)], "",
        f"![validation torques]({Path(plot).name})", "",
    ]
    path.write_text("\n".join(lines))
