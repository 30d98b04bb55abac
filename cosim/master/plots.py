"""PNG plots of a run, after the paper's figures 5-10, chosen by the scenario's figures kind.

Headless (Agg). Each function draws from the results array and returns the files written.
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

from cosim.master.contracts import MODE_NAMES


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _has(results, *names) -> bool:
    return all(n in results.dtype.names for n in names)


def _vector(base: str, size: int) -> list[str]:
    return [f"{base}[{i}]" for i in range(1, size + 1)]


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


def path_plot(results, out_dir: Path) -> list[Path]:
    """Commanded vs tracked platform path (paper fig. 5-6): x-y plane and z over time."""
    if not _has(results, *_vector("plant.pose", 3), *_vector("controller.pose_cmd", 3)):
        return []
    plt = _pyplot()
    fig, (ax_xy, ax_z) = plt.subplots(1, 2, figsize=(10, 4.5))
    ax_xy.plot(1e3 * results["controller.pose_cmd[1]"], 1e3 * results["controller.pose_cmd[2]"],
               "--", label="commanded")
    ax_xy.plot(1e3 * results["plant.pose[1]"], 1e3 * results["plant.pose[2]"], label="tracked")
    ax_xy.set(xlabel="x_B [mm]", ylabel="y_B [mm]", title="platform path", aspect="equal")
    ax_xy.legend()
    ax_z.plot(results["time"], 1e3 * results["controller.pose_cmd[3]"], "--", label="commanded")
    ax_z.plot(results["time"], 1e3 * results["plant.pose[3]"], label="tracked")
    ax_z.set(xlabel="t [s]", ylabel="z_B [mm]", title="height")
    ax_z.legend()
    return [_save(fig, out_dir / "path.png")]


def torque_plot(results, out_dir: Path) -> list[Path]:
    """Expected (controller) vs actual (plant) joint torques per leg (paper fig. 7)."""
    if not _has(results, *_vector("controller.tau_expected", 6), *_vector("plant.joint_torque", 6)):
        return []
    plt = _pyplot()
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for leg, ax in enumerate(axes.flat, 1):
        # the true torque under the expected one: it carries the servos' dither
        ax.plot(results["time"], results[f"plant.joint_torque[{leg}]"], color="tab:orange",
                alpha=0.5, lw=0.8, label="true")
        ax.plot(results["time"], results[f"controller.tau_expected[{leg}]"], "--",
                color="tab:blue", label="expected")
        ax.set(ylabel=f"τ{leg} [N·m]")
    axes[0, 0].legend()
    for ax in axes[-1]:
        ax.set(xlabel="t [s]")
    return [_save(fig, out_dir / "torques.png")]


def wrench_plot(results, out_dir: Path) -> list[Path]:
    """Estimated vs true platform wrench (paper fig. 8), forces and moments."""
    if not _has(results, *_vector("controller.wrench_est", 6), *_vector("plant.true_wrench", 6)):
        return []
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(11, 6), sharex=True)
    labels = ["F_x [N]", "F_y [N]", "F_z [N]", "m_x [N·m]", "m_y [N·m]", "m_z [N·m]"]
    for i, ax in enumerate(axes.flat, 1):
        ax.plot(results["time"], results[f"plant.true_wrench[{i}]"], label="true")
        ax.plot(results["time"], results[f"controller.wrench_est[{i}]"], "--", label="estimated")
        ax.set(ylabel=labels[i - 1])
    axes[0, 0].legend()
    return [_save(fig, out_dir / "wrench.png")]


def stages_plot(results, out_dir: Path) -> list[Path]:
    """The stages of a compliant motion (paper fig. 9): mode, force, displacement."""
    if not _has(results, "controller.mode", *_vector("plant.pose", 3)):
        return []
    plt = _pyplot()
    fig, (ax_mode, ax_force, ax_pos) = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    t = results["time"]
    ax_mode.step(t, results["controller.mode"], where="post")
    ax_mode.set(ylabel="mode", yticks=range(len(MODE_NAMES)), yticklabels=MODE_NAMES)
    for i, axis in enumerate("xyz", 1):
        if _has(results, f"plant.true_wrench[{i}]"):
            ax_force.plot(t, results[f"plant.true_wrench[{i}]"], label=f"F_{axis} true")
        if _has(results, f"controller.wrench_est[{i}]"):
            ax_force.plot(t, results[f"controller.wrench_est[{i}]"], "--", label=f"F_{axis} est.")
        ax_pos.plot(t, 1e3 * (results[f"plant.pose[{i}]"] - results[f"plant.pose[{i}]"][0]),
                    label=axis)
    ax_force.set(ylabel="force [N]")
    ax_force.legend(ncol=3, fontsize="small")
    ax_pos.set(xlabel="t [s]", ylabel="displacement [mm]")
    ax_pos.legend()
    return [_save(fig, out_dir / "stages.png")]


def contact_plot(results, out_dir: Path, point_P_m=(0.0, 0.0, 0.0)) -> list[Path]:
    """Path of the pushed point (`point_P_m` on the platform) against the applied force
    direction (paper fig. 10), in the base frame's x-y plane."""
    from cosim.master.figures import platform_point

    if not _has(results, *_vector("plant.pose", 6), *_vector("plant.ext_force", 3)):
        return []
    plt = _pyplot()
    contact = platform_point(results, point_P_m)
    force = np.column_stack([results[f"plant.ext_force[{i}]"] for i in (1, 2, 3)])
    moved = 1e3 * (contact - contact[0])
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(moved[:, 0], moved[:, 1], label="pushed point path")
    peak = int(np.argmax(np.linalg.norm(force, axis=1)))
    if np.linalg.norm(force[peak]) > 0.0:
        direction = force[peak] / np.linalg.norm(force[peak]) * max(1.0, np.abs(moved).max())
        ax.annotate("", xy=(direction[0], direction[1]), xytext=(0, 0),
                    arrowprops={"arrowstyle": "->", "color": "red"})
        ax.plot([], [], color="red", label="force direction")
    ax.set(xlabel="Δx_B [mm]", ylabel="Δy_B [mm]", aspect="equal", adjustable="datalim",
           title="pushed point vs force")
    ax.legend()
    return [_save(fig, out_dir / "contact.png")]


def signals_figure(results, units: Mapping[str, str] | None = None):
    """Every recorded numeric signal over time, one axis per unit (`units`: signal -> unit,
    ``1`` where unknown), the unit on the axis, the legend to the right of the data; the
    controller's modes by name. Returns the figure (None: nothing recorded)."""
    plt = _pyplot()
    units = dict(units or {})
    names = [n for n in results.dtype.names
             if n != "time" and results.dtype[n].kind in "biuf"]
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(units.get(name) or "1", []).append(name)
    if not groups:
        return None
    fig, axes = plt.subplots(len(groups), 1, figsize=(11, 1.2 + 1.9 * len(groups)),
                             sharex=True, squeeze=False)
    t = results["time"]
    for ax, (unit, members) in zip(axes[:, 0], groups.items()):
        for name in members:
            values = results[name].astype(float)
            if results.dtype[name].kind == "f":
                ax.plot(t, values, lw=1.0, label=name)
            else:                                     # registers, counts, flags, modes
                ax.step(t, values, where="post", lw=1.0, label=name)
        if unit == "mode":
            ax.set_yticks(range(len(MODE_NAMES)), MODE_NAMES, fontsize="x-small")
            ax.set_ylim(-0.5, len(MODE_NAMES) - 0.5)
        elif unit == "true/false":
            ax.set_yticks([0, 1], ["false", "true"])
            ax.set_ylim(-0.2, 1.2)
        ax.set_ylabel(f"[{unit}]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize="x-small", frameon=False, ncol=1 if len(members) <= 8 else 2)
    axes[-1, 0].set(xlabel="t [s]")
    fig.suptitle("recorded signals, one axis per unit", y=0.995)
    fig.tight_layout()
    return fig


def signals_plot(results, out_dir: Path, units: Mapping[str, str] | None = None) -> list[Path]:
    """`signals_figure` as ``signals.png``."""
    fig = signals_figure(results, units)
    if fig is None:
        return []
    path = Path(out_dir) / "signals.png"
    fig.savefig(path, dpi=110, bbox_inches="tight")
    _pyplot().close(fig)
    return [path]


PLOTS_BY_KIND = {
    "tracking": (path_plot,),
    "id_check": (torque_plot, path_plot),
    "wrench_static": (wrench_plot,),
    "wrench_bodies": (wrench_plot,),
    "collision": (stages_plot, path_plot),
    "comply": (stages_plot, contact_plot),
}


def make_plots(figures: Mapping[str, object], results: np.ndarray, out_dir: Path,
               problems: list[str] | None = None,
               units: Mapping[str, str] | None = None) -> list[Path]:
    """All plots for the scenario's figures kind, plus the all-signals plot.

    A plot that cannot be drawn from these results is left out and said in `problems` (the
    run and its other outputs stand).
    """
    out_dir = Path(out_dir)
    kinds = [str(figures.get("kind")), *figures.get("also", [])]
    plots = [signals_plot, *(p for k in kinds for p in PLOTS_BY_KIND.get(k, ()))]
    written: list[Path] = []
    for plot in dict.fromkeys(plots):
        try:
            if plot is contact_plot:
                written += plot(results, out_dir, figures.get("point_P_m", (0.0, 0.0, 0.0)))
            elif plot is signals_plot:
                written += plot(results, out_dir, units)
            else:
                written += plot(results, out_dir)
        except Exception as error:  # noqa: BLE001 - a plot is a view; the results stand
            _pyplot().close("all")
            if problems is not None:
                problems.append(f"{plot.__name__}: not drawn ({type(error).__name__}: {error})")
    return written
