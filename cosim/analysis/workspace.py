"""The design-cylinder check (`rss6 workspace`) and the conditioning of G_u over it.

The requirement: at zero orientation, a right circular cylinder of
`workspace.cylinder_diameter` × `workspace.cylinder_height` centred on the home pose is
reachable with every joint inside its limits and no singularity. The check samples the
cylinder on hexagonal rings (about uniform in volume, boundary included), asks the controller core whether each
pose is feasible, and collects the condition number of G_u with rotation columns scaled by
`geometry.characteristic_length`. The global conditioning index (GCI) is the volume average of
1/cond over the cylinder.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller.core import ControllerCore, ControllerCoreError
from models.params import RobotParams, load_robot


@dataclass(frozen=True)
class WorkspaceReport:
    """Result of the cylinder check.

    Attributes
    ----------
    points_B : ndarray, shape (n, 3)
        Sampled platform positions in the base frame, m (zero orientation).
    cond_Gu : ndarray, shape (n,)
        Scaled condition number of G_u at each point; inf where infeasible.
    failures : list of str
        One message per infeasible point, naming the point and the reason.
    """

    points_B: np.ndarray
    cond_Gu: np.ndarray
    failures: list[str]
    max_cond_allowed: float

    @property
    def cylinder_reachable(self) -> bool:
        return not self.failures and bool(np.all(self.cond_Gu <= self.max_cond_allowed))

    @property
    def max_cond_Gu(self) -> float:
        return float(np.max(self.cond_Gu))

    @property
    def gci(self) -> float:
        """Average of 1/cond over the samples (about uniform in volume)."""
        return float(np.mean(1.0 / self.cond_Gu))

    def summary(self) -> dict:
        return {
            "cylinder_reachable": self.cylinder_reachable,
            "max_cond_Gu": self.max_cond_Gu,
            "min_cond_Gu": float(np.min(self.cond_Gu)),
            "gci": self.gci,
            "max_cond_allowed": self.max_cond_allowed,
            "n_points": int(len(self.points_B)),
            "n_infeasible": len(self.failures),
            "failures": self.failures[:20],
        }


def cylinder_samples(center_B: np.ndarray, diameter_m: float, height_m: float,
                     n_rings: int = 5, n_heights: int = 11) -> np.ndarray:
    """Points of a cylinder about ``center_B``, about equal area per sample in every disc.

    Ring j of ``n_rings`` (j = 1..n) sits at radius R·j/n and holds 6·j points (a hexagonal
    pattern: each sample stands for about the same area); the outermost ring lies on the
    mantle, the first and last discs on the end faces. Returns (n, 3), m.
    """
    radius = 0.5 * diameter_m
    heights = center_B[2] + np.linspace(-0.5 * height_m, 0.5 * height_m, n_heights)
    disc = [np.zeros(2)]
    for ring in range(1, n_rings + 1):
        ring_radius = radius * ring / n_rings
        angles = np.linspace(0.0, 2.0 * np.pi, 6 * ring, endpoint=False)
        disc.extend(ring_radius * np.column_stack([np.cos(angles), np.sin(angles)]))
    disc_xy = np.asarray(disc) + center_B[:2]
    return np.array([[x, y, z] for z in heights for x, y in disc_xy])


def check_cylinder(robot: RobotParams, n_rings: int = 5, n_heights: int = 11) -> WorkspaceReport:
    """Sample the design cylinder and check every pose with the controller core."""
    core = ControllerCore(robot)
    home = robot.home_pose
    points = cylinder_samples(home[:3], robot["workspace.cylinder_diameter"],
                              robot["workspace.cylinder_height"], n_rings, n_heights)
    conds = np.full(len(points), np.inf)
    failures: list[str] = []
    for index, point in enumerate(points):
        pose = np.concatenate([point, np.zeros(3)])
        try:
            conds[index] = core.check_pose(pose)
        except ControllerCoreError as error:
            failures.append(f"({point[0]:+.4f}, {point[1]:+.4f}, {point[2]:.4f}) m: {error}")
    return WorkspaceReport(points, conds, failures, robot["workspace.max_cond_Gu"])


def plot_report(report: WorkspaceReport, path: Path) -> None:
    """Scatter of the sampled cylinder coloured by cond(G_u), and its histogram."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure = plt.figure(figsize=(13, 4.8))
    # 3D view, a gap for its z label, its colour bar, a gap for the bar's label, the
    # histogram: nothing overlaps
    grid = figure.add_gridspec(1, 5, width_ratios=(1.0, 0.12, 0.035, 0.3, 0.9), wspace=0.05)
    axes_3d = figure.add_subplot(grid[0, 0], projection="3d")
    finite = np.isfinite(report.cond_Gu)
    scatter = axes_3d.scatter(*(report.points_B[finite] * 1e3).T, c=report.cond_Gu[finite],
                              cmap="viridis", s=10)
    if not finite.all():
        axes_3d.scatter(*(report.points_B[~finite] * 1e3).T, c="red", marker="x", s=30,
                        label="infeasible")
        axes_3d.legend()
    axes_3d.set_xlabel("x [mm]")
    axes_3d.set_ylabel("y [mm]")
    axes_3d.set_zlabel("z [mm]")
    axes_3d.set_title("design cylinder, zero orientation")
    figure.colorbar(scatter, cax=figure.add_subplot(grid[0, 2]), label="cond(G_u), scaled")
    axes_hist = figure.add_subplot(grid[0, 4])
    axes_hist.hist(report.cond_Gu[finite], bins=30, color="tab:blue")
    axes_hist.axvline(report.max_cond_allowed, color="tab:red", linestyle="--",
                      label=f"limit {report.max_cond_allowed:g}")
    axes_hist.set_xlabel("cond(G_u)")
    axes_hist.set_ylabel("samples")
    verdict = "reachable" if report.cylinder_reachable else "NOT reachable"
    axes_hist.set_title(f"{verdict}: max cond {report.max_cond_Gu:.2f}, GCI {report.gci:.3f}")
    axes_hist.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(figure)
