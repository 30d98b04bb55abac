"""`rss6 draw`: a picture of the robot at a pose (PNG), as used in the README."""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from controller.core import ControllerCore, ControllerCoreError
from models.params import ParameterError, RobotParams, load_robot


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_BP = Rz(yaw) · Ry(pitch) · Rx(roll) (docs/conventions.md)."""
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def robot_points_B(robot: RobotParams, pose: np.ndarray,
                   crank_angles: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Motor points, crank tips and platform joints in the base frame for a pose, m.

    The crank angles are `crank_angles` (rad, e.g. a run's recorded ``joint_angle``), else
    the controller core's IK of the pose; the crank tips follow from
    ``c_i = b_i + l1 (cos θ1 x_m + sin θ1 z_m)``.
    """
    if crank_angles is None:
        crank_angles = ControllerCore(robot).ik(pose)[6::3]
    frames = robot.motor_frames_B
    crank_dirs = (np.cos(crank_angles)[:, None] * frames[:, :, 0]
                  + np.sin(crank_angles)[:, None] * frames[:, :, 2])
    crank_tips = robot.base_points_B + robot["geometry.crank_length"] * crank_dirs
    platform_joints = pose[:3] + robot.platform_anchors_P @ rotation_rpy(*pose[3:]).T
    return {"motors": robot.base_points_B, "crank_tips": crank_tips,
            "platform_joints": platform_joints, "platform_center": pose[:3]}


# line style per part of the robot (the README's picture and rss6 animate)
PART_STYLES = {"crank": {"color": "tab:orange", "linewidth": 4, "label": "crank (link 1)"},
               "rod": {"color": "tab:blue", "linewidth": 2, "label": "rod (link 2)"},
               "platform": {"color": "k", "linewidth": 2, "label": "platform"}}


def robot_polylines(points: dict[str, np.ndarray]) -> list[tuple[str, np.ndarray]]:
    """The robot as polylines (part, (n, 3) points) from `robot_points_B`'s points: six
    cranks, six rods and the platform's closed outline, in the points' unit."""
    lines = []
    for leg in range(6):
        lines.append(("crank", np.vstack([points["motors"][leg], points["crank_tips"][leg]])))
        lines.append(("rod", np.vstack([points["crank_tips"][leg],
                                        points["platform_joints"][leg]])))
    joints = points["platform_joints"]
    lines.append(("platform", np.vstack([joints, joints[:1]])))
    return lines


def part_style(part: str, first: bool) -> dict:
    """Matplotlib line style of a robot part; labelled on its first line only (legends)."""
    style = dict(PART_STYLES[part])
    if not first:
        style.pop("label")
    return style


def base_circle_mm(robot: RobotParams) -> np.ndarray:
    """The base plate's outline (100, 3) in mm, 30 mm outside the motor pairs."""
    radius = 1e3 * (robot["geometry.pair_radius"] + 0.03)
    circle = np.linspace(0.0, 2.0 * np.pi, 100)
    return np.column_stack([radius * np.cos(circle), radius * np.sin(circle), 0 * circle])


def draw_robot(robot: RobotParams, pose: np.ndarray, path: Path, title: str | None = None) -> None:
    """Write a PNG with a 3D view and a top view of the robot at ``pose``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = {name: value * 1e3 for name, value in robot_points_B(robot, pose).items()}
    figure = plt.figure(figsize=(11, 5))
    axes_3d = figure.add_subplot(1, 2, 1, projection="3d")
    axes_top = figure.add_subplot(1, 2, 2)
    axes_3d.plot(*base_circle_mm(robot).T, color="0.6")
    for axes, project in ((axes_3d, lambda p: p.T), (axes_top, lambda p: p[:, :2].T)):
        seen = set()
        for part, line in robot_polylines(points):
            axes.plot(*project(line), **part_style(part, part not in seen))
            seen.add(part)
        axes.scatter(*project(points["motors"]), color="tab:red", s=40, label="MX-64T axis")
    for leg, motor in enumerate(points["motors"]):
        axes_top.annotate(f"{leg + 1}", motor[:2], textcoords="offset points", xytext=(6, 6))
    axes_3d.set_xlabel("x [mm]")
    axes_3d.set_ylabel("y [mm]")
    axes_3d.set_zlabel("z [mm]")
    axes_3d.set_box_aspect((1, 1, 0.9))
    axes_top.set_aspect("equal")
    axes_top.set_xlabel("x [mm]")
    axes_top.set_ylabel("y [mm]")
    axes_top.set_title("top view, motors numbered")
    axes_top.legend(loc="lower right", fontsize=8)
    pose_text = ", ".join(f"{value:.3g}" for value in pose)
    figure.suptitle(title or f"rss6 6-RSS at pose [{pose_text}] (m, rad)")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = "Draw the robot at a pose; writes a PNG (default out/robot.png)."
    parser.add_argument("--pose", type=float, nargs=6, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                        help="platform pose, m and rad (default: the home pose)")
    parser.add_argument("--robot", type=Path, help="parameter file (default models/robot.toml)")
    parser.add_argument("--out", type=Path, default=Path("out/robot.png"), metavar="FILE")


def run(args: argparse.Namespace) -> int:
    robot = load_robot(args.robot)
    pose = np.asarray(args.pose, dtype=float) if args.pose else robot.home_pose
    shown = " ".join(f"{v:g}" for v in pose)
    if not np.all(np.isfinite(pose)):
        raise ParameterError(f"--pose {shown}: must be six finite numbers")
    try:
        draw_robot(robot, pose, args.out)
    except ControllerCoreError as error:   # a pose the robot cannot reach, or singular
        raise ParameterError(f"--pose {shown}: {str(error).split(': ', 1)[-1]}") from None
    print(f"wrote {args.out}")
    return 0
