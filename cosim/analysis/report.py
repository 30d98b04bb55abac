"""``rss6 analyse``: figures of both loops, stability maps, plots and the Markdown report.

Computation first (:func:`servo_figures`, :func:`impedance_figures`, the maps: pure
functions of the robot), then I/O at the edge (:func:`plot_*`, :func:`write_report`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import json
import math
from pathlib import Path

import control as ct
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt      # noqa: E402  (after the headless backend)
import numpy as np                   # noqa: E402

from cosim.analysis.agreement import StepComparison                           # noqa: E402
from cosim.analysis.impedance_loop import (AxisImpedance, BusDelays,          # noqa: E402
                                           axis_impedances, design_impedance,
                                           estimator_closed_loop, estimator_loop,
                                           impedance_closed_loop)
from cosim.analysis.inertia import LoadInertiaRange                           # noqa: E402
from cosim.analysis.margins import (bandwidth_rad_s, is_stable, loop_margins,  # noqa: E402
                                    pole_figures, pole_near, with_delay)
from cosim.analysis.servo_loop import (design_servo_gains, servo_closed_loop,  # noqa: E402
                                       servo_open_loop, with_gain_registers)
from models.mx64 import MotorConstants, ServoConstants                        # noqa: E402
from models.params import RobotParams                                         # noqa: E402

AXES = ("x", "y", "z", "roll", "pitch", "yaw")
IMPEDANCE_GAIN_MARGIN_TARGET = 3.0
MAX_MEASUREMENT_PERIODS = 25          # scan of the impedance loop's measurement delay


def _finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def servo_figures(robot: RobotParams, inertias: LoadInertiaRange) -> dict:
    """Servo loop at the worst inertia, with the parameter file's gains, and the gain design."""
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    worst = inertias.largest_kgm2
    closed = servo_closed_loop(motor, servo, worst)
    poles = pole_figures(closed)
    margins = loop_margins(servo_open_loop(motor, servo, worst))
    step = ct.step_info(closed, np.arange(0.0, 2.0, servo.pid_period_s), final_output=1.0)
    span = np.linspace(inertias.smallest_kgm2, worst, 5)
    design = design_servo_gains(motor, servo, span,
                                robot["controller.trajectory.angular_frequency"])
    return {
        "p_gain_register": robot["servo.p_gain_register"],
        "i_gain_register": robot["servo.i_gain_register"],
        "d_gain_register": robot["servo.d_gain_register"],
        "pid_rate_hz": servo.pid_rate_hz,
        "load_inertia_kgm2": worst, "rotor_inertia_kgm2": motor.reflected_inertia_kgm2,
        "smallest_load_inertia_kgm2": inertias.smallest_kgm2,
        "worst_pose": inertias.worst_pose.tolist(), "worst_leg": inertias.worst_leg + 1,
        "damping_ratio": poles.damping_ratio,
        "dominant_damping_ratio": poles.dominant_damping_ratio,
        "dominant_natural_frequency_rad_s": poles.dominant_natural_frequency_rad_s,
        "gain_margin": _finite_or_none(margins.gain_margin),
        "phase_margin_deg": margins.phase_margin_deg,
        "gain_crossover_rad_s": margins.gain_crossover_rad_s,
        "delay_limit_s": margins.delay_limit_s,
        "bandwidth_rad_s": bandwidth_rad_s(closed),
        "step_overshoot_percent": float(step["Overshoot"]),
        "step_settling_time_s": float(step["SettlingTime"]),
        "critically_damped": bool(poles.damping_ratio >= 1.0),
        "design": {"p_gain_register": design.p_register, "i_gain_register": design.i_register,
                   "d_gain_register": design.d_register,
                   "tracking_error_ratio": design.tracking_error_ratio,
                   "tracking_frequency_rad_s":
                       robot["controller.trajectory.angular_frequency"],
                   "parameter_file_uses_it": bool(
                       (design.p_register, design.i_register, design.d_register)
                       == (robot["servo.p_gain_register"], robot["servo.i_gain_register"],
                           robot["servo.d_gain_register"]))},
    }


def measurement_delay_limit_s(motor: MotorConstants, servo: ServoConstants,
                              axis: AxisImpedance, delays: BusDelays,
                              period_s: float) -> float:
    """Largest measurement delay (whole control periods) with a stable impedance loop.

    inf if stable up to ``MAX_MEASUREMENT_PERIODS``; 0 if unstable already at one period.
    """
    for periods in range(1, MAX_MEASUREMENT_PERIODS + 1):
        if not is_stable(impedance_closed_loop(motor, servo, axis, delays.command_s, periods,
                                               period_s)):
            return (periods - 1) * period_s
    return math.inf


def impedance_figures(robot: RobotParams, delays: BusDelays) -> dict:
    """Per-axis figures of the impedance loop with the parameter file's M, D, K."""
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    period_s = float(robot["bus.control_period_s"])
    axes = axis_impedances(robot, robot.home_pose)
    rows = {key: [] for key in ("damping_ratio", "natural_frequency_rad_s",
                                "least_damped_damping_ratio",
                                "least_damped_natural_frequency_rad_s", "design_damping_ratio",
                                "apparent_damping_ratio", "task_damping",
                                "dominant_natural_frequency_rad_s", "gain_margin",
                                "delay_limit_s", "delay_independent", "stable", "task_inertia",
                                "proposed_mass",
                                "proposed_damping", "bandwidth_rad_s")}
    for axis in axes:
        closed = impedance_closed_loop(motor, servo, axis, delays.command_s,
                                       delays.measurement_periods, period_s)
        stable = is_stable(closed)
        rows["stable"].append(stable)
        rows["task_inertia"].append(axis.task_inertia)
        rows["task_damping"].append(axis.task_damping)
        rows["design_damping_ratio"].append(
            axis.damping / (2.0 * math.sqrt(axis.stiffness * axis.mass)))
        rows["apparent_damping_ratio"].append(axis.apparent_damping_ratio)
        loop_closed = estimator_closed_loop(motor, servo, axis, delays.command_s,
                                            delays.measurement_periods, period_s)
        poles = pole_figures(loop_closed)
        rows["least_damped_damping_ratio"].append(poles.damping_ratio)
        rows["least_damped_natural_frequency_rad_s"].append(
            poles.least_damped_natural_frequency_rad_s)
        rows["dominant_natural_frequency_rad_s"].append(poles.dominant_natural_frequency_rad_s)
        mode_zeta, mode_wn = pole_near(loop_closed, axis.apparent_natural_frequency_rad_s)
        rows["damping_ratio"].append(mode_zeta)            # the impedance mode's
        rows["natural_frequency_rad_s"].append(mode_wn)
        if stable:
            loop = estimator_loop(motor, servo, axis, delays.command_s,
                                  delays.measurement_periods, period_s)
            margins = loop_margins(loop)
            rows["gain_margin"].append(_finite_or_none(margins.gain_margin))
            # |L| < 1 at every frequency: stable for any delay (small gain)
            rows["delay_independent"].append(not math.isfinite(margins.gain_crossover_rad_s))
            rows["delay_limit_s"].append(_finite_or_none(
                measurement_delay_limit_s(motor, servo, axis, delays, period_s)))
            rows["bandwidth_rad_s"].append(bandwidth_rad_s(closed))
        else:
            rows["gain_margin"].append(None)
            rows["delay_independent"].append(False)
            rows["delay_limit_s"].append(0.0)
            rows["bandwidth_rad_s"].append(None)
        proposal = design_impedance(motor, servo, axis, delays.command_s,
                                         delays.measurement_periods, period_s,
                                         IMPEDANCE_GAIN_MARGIN_TARGET)
        rows["proposed_mass"].append(proposal.mass)
        rows["proposed_damping"].append(proposal.damping)
    return {"axes": list(AXES), "period_s": period_s,
            "delay_scan_max_s": MAX_MEASUREMENT_PERIODS * period_s,
            "mass": [a.mass for a in axes], "damping": [a.damping for a in axes],
            "stiffness": [a.stiffness for a in axes],
            "coupling": delays.algorithm,
            "bus_cycle_time_s": delays.cycle_s, "command_delay_s": delays.command_s,
            "measurement_delay_s": delays.measurement_periods * period_s,
            "gain_margin_target": IMPEDANCE_GAIN_MARGIN_TARGET, **rows,
            "critically_damped": bool(all(z >= 1.0 - 1e-6 for z in rows["damping_ratio"])
                                      and all(rows["stable"]))}


@dataclass(frozen=True)
class StabilityMap:
    """A stability map over a grid (rows: y values, columns: x values).

    verdict : 0 unstable, 1 stable, 2 the better class (critically damped; gain margin at
        its target)
    margin : how far each cell is from the boundary, larger is safer (NaN: not defined,
        the loop is unstable)
    margin_label : what `margin` is, with its unit
    """

    verdict: np.ndarray
    margin: np.ndarray
    margin_label: str


def _pole_radius(closed: ct.LTI) -> float:
    return float(np.max(np.abs(np.atleast_1d(closed.poles()))))


def servo_stability_map(robot: RobotParams, load_inertia_kgm2: float,
                        p_registers: np.ndarray, delays_s: np.ndarray) -> StabilityMap:
    """Map over (P register, added loop delay): 0 unstable, 1 stable, 2 critically damped."""
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    verdict = np.zeros((len(delays_s), len(p_registers)), dtype=int)
    margin = np.zeros(verdict.shape)
    for column, p in enumerate(p_registers):
        gains = with_gain_registers(servo, int(p), robot["servo.i_gain_register"],
                                    robot["servo.d_gain_register"])
        loop = servo_open_loop(motor, gains, load_inertia_kgm2)
        for row, delay_s in enumerate(delays_s):
            closed = ct.feedback(with_delay(loop, delay_s), 1)
            margin[row, column] = 1.0 - _pole_radius(closed)
            if is_stable(closed):
                verdict[row, column] = 2 if pole_figures(closed).damping_ratio >= 1.0 else 1
    return StabilityMap(verdict, margin, "1 − largest closed-loop |z| (< 0: unstable)")


def impedance_stability_map(robot: RobotParams, axis: AxisImpedance, delays: BusDelays,
                            stiffness_factors: np.ndarray,
                            damping_ratios: np.ndarray) -> StabilityMap:
    """Map over (K, D) of one axis, M fixed: 0 unstable, 1 stable, 2 stable with GM >= target.

    K is ``factor · K_axis``; D is set for the given apparent damping ratios
    ``(D + b) / (2 √(K (M + m)))`` (:meth:`AxisImpedance.with_apparent_damping_ratio`).
    """
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    period_s = float(robot["bus.control_period_s"])
    verdict = np.zeros((len(damping_ratios), len(stiffness_factors)), dtype=int)
    margin = np.full(verdict.shape, np.nan)
    for column, factor in enumerate(stiffness_factors):
        stiffer = dataclasses.replace(axis, stiffness=axis.stiffness * factor)
        for row, zeta in enumerate(damping_ratios):
            candidate = stiffer.with_apparent_damping_ratio(float(zeta))
            if not is_stable(impedance_closed_loop(motor, servo, candidate, delays.command_s,
                                                   delays.measurement_periods, period_s)):
                continue
            loop = estimator_loop(motor, servo, candidate, delays.command_s,
                                  delays.measurement_periods, period_s)
            gain_margin = loop_margins(loop).gain_margin
            margin[row, column] = 20.0 * math.log10(gain_margin) if gain_margin > 0 else np.nan
            verdict[row, column] = 2 if gain_margin >= IMPEDANCE_GAIN_MARGIN_TARGET else 1
    return StabilityMap(verdict, margin, "gain margin of the estimator loop [dB]")


# ------------------------------------------------------------------ plots (I/O)

def plot_servo_loop(robot: RobotParams, load_inertia_kgm2: float, out_dir: Path) -> list[str]:
    """Bode and root locus of the servo loop at the worst inertia; returns the file names."""
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    loop = servo_open_loop(motor, servo, load_inertia_kgm2)
    plt.figure(figsize=(7, 6))
    ct.bode_plot(loop, omega_limits=(0.1, math.pi * servo.pid_rate_hz), display_margins=True,
                 title="servo loop L(z), worst inertia")
    plt.savefig(out_dir / "servo_bode.png", dpi=110)
    plt.close("all")
    plt.figure(figsize=(6, 6))
    ct.root_locus_plot(loop, title="servo loop root locus (z plane, gain on P)")
    plt.xlim(-1.2, 1.2)
    plt.ylim(-1.2, 1.2)
    plt.gca().set_aspect("equal")
    plt.savefig(out_dir / "servo_root_locus.png", dpi=110)
    plt.close("all")
    return ["servo_bode.png", "servo_root_locus.png"]


def plot_impedance_bode(robot: RobotParams, delays: BusDelays, out_dir: Path) -> str:
    """Bode of the estimator loop L of each axis."""
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    period_s = float(robot["bus.control_period_s"])
    loops = [estimator_loop(motor, servo, axis, delays.command_s, delays.measurement_periods,
                            period_s) for axis in axis_impedances(robot, robot.home_pose)]
    plt.figure(figsize=(7, 6))
    ct.bode_plot(loops, omega_limits=(0.1, math.pi / period_s), label=list(AXES),
                 title="impedance loops L(z) through the wrench estimate")
    plt.savefig(out_dir / "impedance_bode.png", dpi=110)
    plt.close("all")
    return "impedance_bode.png"


def plot_step(comparison: StepComparison, title: str, unit: str, scale: float,
              path: Path) -> None:
    """Predicted and simulated step responses on one axis."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(comparison.time_s, comparison.predicted * scale, label="predicted (python-control)")
    ax.plot(comparison.time_s, comparison.simulated * scale, "--", label="simulated")
    ax.set_xlabel("time after the step [s]")
    ax.set_ylabel(unit)
    ax.set_title(f"{title}: overshoot {comparison.predicted_overshoot_percent:.1f} / "
                 f"{comparison.simulated_overshoot_percent:.1f} %, settling "
                 f"{comparison.predicted_settling_s:.3f} / {comparison.simulated_settling_s:.3f} s",
                 fontsize=9)
    ax.grid(True)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_map(maps: list[StabilityMap], x_values: np.ndarray, y_values: np.ndarray,
             titles: list[str], x_label: str, y_label: str, legend: tuple[str, str, str],
             marks: list[tuple[float, float]], path: Path) -> None:
    """Stability maps side by side, coloured by their margin (green safe, yellow near the
    boundary, red beyond it; dark red where the loop is unstable and the margin undefined),
    the stability boundary drawn solid and the border of the better class (`legend[2]`)
    dashed; the parameter file's point marked. A panel whose range holds no boundary says
    so."""
    columns = min(3, len(maps))
    rows = math.ceil(len(maps) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(max(5.2 * columns, 8.0), 4.0 * rows + 0.4),
                             squeeze=False)
    colours = matplotlib.colormaps["RdYlGn"].copy()
    colours.set_bad("#67001f")
    for ax, stability, title, mark in zip(axes.flat, maps, titles, marks):
        margin, verdict = np.ma.masked_invalid(stability.margin), stability.verdict
        low = float(margin.min()) if margin.count() else -1.0
        high = float(margin.max()) if margin.count() else 1.0
        norm = matplotlib.colors.TwoSlopeNorm(vmin=min(low, -1e-3 * max(abs(high), 1e-9)),
                                              vcenter=0.0, vmax=max(high, 1e-9))
        mesh = ax.pcolormesh(x_values, y_values, margin, cmap=colours, norm=norm,
                             shading="nearest")
        notes = []
        for level, style, share in ((1, "-", (verdict >= 1).mean()),
                                    (2, "--", (verdict >= 2).mean())):
            if 0.0 < share < 1.0:
                ax.contour(x_values, y_values, (verdict >= level).astype(float), levels=[0.5],
                           colors="k", linewidths=1.8 if level == 1 else 1.0, linestyles=style)
            elif share == 1.0:
                notes.append("stable everywhere" if level == 1 else f"{legend[2]} everywhere")
            elif level == 1:
                notes.append("unstable everywhere")
        if notes:
            ax.text(0.02, 0.03, "; ".join(notes) + " in this range", transform=ax.transAxes,
                    fontsize=7, bbox={"facecolor": "white", "alpha": 0.8, "linewidth": 0})
        ax.plot(*mark, "k*", markersize=12)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        fig.colorbar(mesh, ax=ax).set_label(stability.margin_label, fontsize=8)
    for ax in list(axes.flat)[len(maps):]:
        ax.axis("off")
    handles = [matplotlib.lines.Line2D([], [], color="k", lw=1.8,
                                       label=f"{legend[0]} / {legend[1]} boundary"),
               matplotlib.lines.Line2D([], [], color="k", lw=1.0, ls="--",
                                       label=f"border of {legend[2]}"),
               matplotlib.lines.Line2D([], [], color="k", marker="*", ls="", markersize=10,
                                       label="the parameter file")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8)
    fig.tight_layout(rect=(0, 0.08 if rows == 1 else 0.05, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_report(figures: dict, plots: list[tuple[str, str]], out_dir: Path) -> Path:
    """``analysis.json`` (non-finite numbers as null) and ``report.md`` in ``out_dir``."""
    (out_dir / "analysis.json").write_text(json.dumps(_jsonable(figures), indent=2) + "\n")
    servo, imp, agree = figures["servo"], figures["impedance"], figures["sim_agreement"]
    fmt = lambda v, spec=".3g": "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)  # noqa: E731
    lines = [
        "# rss6 stability analysis", "",
        "Models, assumptions and method: docs/analysis.md. Numbers: analysis.json.", "",
        "## Servo loop (MX-64T under its PID, worst inertia of the workspace cylinder)", "",
        f"- gains P/I/D = {servo['p_gain_register']}/{servo['i_gain_register']}/"
        f"{servo['d_gain_register']} at {servo['pid_rate_hz']:.0f} Hz; load inertia "
        f"{servo['load_inertia_kgm2']:.4g} kg m² (leg {servo['worst_leg']}) + rotor "
        f"{servo['rotor_inertia_kgm2']:.3g} kg m²",
        f"- smallest closed-loop damping ratio {servo['damping_ratio']:.4f} "
        f"(critically damped: {servo['critically_damped']}); dominant pole "
        f"{servo['dominant_natural_frequency_rad_s']:.3g} rad/s, ζ "
        f"{servo['dominant_damping_ratio']:.3f}",
        f"- gain margin {fmt(servo['gain_margin'])}, phase margin "
        f"{servo['phase_margin_deg']:.1f}° at {servo['gain_crossover_rad_s']:.1f} rad/s, "
        f"delay limit {servo['delay_limit_s'] * 1e3:.1f} ms, bandwidth "
        f"{servo['bandwidth_rad_s']:.1f} rad/s",
        f"- goal step: overshoot {servo['step_overshoot_percent']:.2f} %, settling (2 %) "
        f"{servo['step_settling_time_s']:.3f} s",
        f"- gain design (all poles ζ ≥ 1 over the inertia range, overshoot ≤ 1 %, best "
        f"tracking at {servo['design']['tracking_frequency_rad_s']} rad/s): P/I/D = "
        f"{servo['design']['p_gain_register']}/{servo['design']['i_gain_register']}/"
        f"{servo['design']['d_gain_register']}, |S| = "
        f"{servo['design']['tracking_error_ratio']:.4f}; the parameter file uses it: "
        f"{servo['design']['parameter_file_uses_it']}", "",
        "## Impedance loop per axis (M, D, K on the closed servo loop, period "
        f"{imp['period_s'] * 1e3:.0f} ms, bus cycle {imp['bus_cycle_time_s'] * 1e6:.0f} µs: "
        f"command delay {imp['command_delay_s'] * 1e3:.0f} ms under the master's "
        f"{imp['coupling']} coupling, measurement delay "
        f"{imp['measurement_delay_s'] * 1e3:.0f} ms)", "",
        "m, b = the robot's task inertia and viscous friction along the axis, which the "
        "estimate adds to the layer's M and D; ζ apparent = (D + b) / 2√(K(M + m)); impedance "
        "mode = the closed-loop pole nearest √(K/(M + m)); least damped = the loop's least "
        "damped pole; GM = gain margin of the wrench-estimate loop; "
        f"delay limit = largest measurement delay with a stable loop (scanned to "
        f"{imp['delay_scan_max_s'] * 1e3:.0f} ms; 'any' = |L| < 1 everywhere, stable for "
        "every delay).", "",
        "| axis | M | D | K | m (robot) | b (robot) | ζ apparent | impedance mode ζ @ rad/s | "
        "least damped ζ @ rad/s | GM | delay limit s | proposed M | proposed D |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for j, name in enumerate(imp["axes"]):
        lines.append(
            f"| {name} | {imp['mass'][j]:.4g} | {imp['damping'][j]:.4g} | "
            f"{imp['stiffness'][j]:.4g} | {imp['task_inertia'][j]:.4g} | "
            f"{imp['task_damping'][j]:.3g} | {imp['apparent_damping_ratio'][j]:.3f} | "
            f"{imp['damping_ratio'][j]:.3f} @ {imp['natural_frequency_rad_s'][j]:.3g} | "
            f"{imp['least_damped_damping_ratio'][j]:.3f} @ "
            f"{imp['least_damped_natural_frequency_rad_s'][j]:.3g} | "
            f"{fmt(imp['gain_margin'][j])} | "
            f"{'any' if imp['delay_independent'][j] else fmt(imp['delay_limit_s'][j])} | "
            f"{imp['proposed_mass'][j]:.4g} | {imp['proposed_damping'][j]:.4g} |")
    lines += ["", f"- impedance modes critically damped (ζ ≥ 1 on every axis, stable): "
              f"{imp['critically_damped']} (the proposed M and D make them so)", "",
              "## Agreement with simulation", ""]
    for name in ("servo", "impedance"):
        part = agree[name]
        lines.append(
            f"- {name}: overshoot {part['predicted_overshoot_percent']:.2f} % predicted, "
            f"{part['simulated_overshoot_percent']:.2f} % simulated; settling "
            f"{part['predicted_settling_time_s']:.3f} s / {part['simulated_settling_time_s']:.3f} s; "
            f"passed: {part['passed']}")
    lines += [f"- all passed: {agree['passed']}", "", "## Figures", ""]
    lines += [f"![{caption}]({name})" + "\n" for name, caption in plots]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines) + "\n")
    return path
