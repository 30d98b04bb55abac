"""`rss6 animate RESULT_DIR [--out FILE] [--speed X]`: the robot's motion from a run's truth.

Each frame draws the robot (rss6.draw) from the recorded platform pose and crank angles
(``plant.pose``, ``plant.joint_angle``; without them the IK of the pose), the applied load as
an arrow at its point, the controller's estimated force at the platform centre, the
obstacle, the contact point and the contact force, the controller's mode as colour and text,
and the time; beside it the forces and the platform's displacement over the run with a
cursor. Rendered off-screen (Agg) into an MP4 (H.264 through imageio-ffmpeg's own ffmpeg)
or a GIF (Pillow). Frame k shows simulated time ``t0 + k·speed/fps``; the video lasts the
recorded span over `speed` (`frame_times`). In the run's folder the animation is named
``animation.mp4``/``.gif`` and the run's report.html is written again to embed it.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from controller.cascade import Mode
from models.params import RobotParams, load_robot
from rss6.draw import base_circle_mm, part_style, robot_points_B, robot_polylines, rotation_rpy

DEFAULT_FPS = {".mp4": 15, ".gif": 10}
FRAME_SIZE_PX = (960, 560)          # a multiple of 16 both ways: H.264 needs no padding
DPI = 100
MODE_COLOURS = {Mode.TRACKING: "tab:green", Mode.COLLISION_STOP: "goldenrod",
                Mode.COMPLIANT: "tab:purple", Mode.RECOVERING: "tab:brown", Mode.FAULT: "k"}
# arrows: the applied load ends at its point (it pushes there), the estimated force and the
# contact force start at theirs
APPLIED_COLOUR, ESTIMATE_COLOUR, CONTACT_COLOUR = "tab:red", "tab:cyan", "m"
ARROW_LONGEST_MM = 90.0             # the largest force of the run is drawn this long
BODY_PLATFORM, BODY_FIRST_CRANK, BODY_FIRST_ROD = 1, 2, 8   # plant ext_body numbering


class AnimationError(ValueError):
    """Bad input to `rss6 animate` (named in the message), found before rendering."""


def frame_times(start_s: float, end_s: float, speed: float, fps: float) -> np.ndarray:
    """Simulated times of the frames: the video lasts ``(end_s - start_s) / speed`` seconds
    at `fps` frames per second, so ``round(fps (end_s - start_s) / speed)`` frames (at least
    one), frame k at ``start_s + k speed / fps``."""
    count = max(1, round(fps * (end_s - start_s) / speed))
    return start_s + np.arange(count) * speed / fps


def _column(results: np.ndarray, name: str, default: float = 0.0) -> np.ndarray:
    if name in results.dtype.names:
        return results[name].astype(float)
    return np.full(len(results), default)


def _vectors(results: np.ndarray, base: str, count: int = 3) -> np.ndarray:
    return np.column_stack([_column(results, f"{base}[{i}]") for i in range(1, count + 1)])


def load_point_B(body: int, point_local_m: np.ndarray, pose: np.ndarray,
                 points_B: dict[str, np.ndarray]) -> np.ndarray | None:
    """Where the applied load acts, base frame, m: the platform's point `point_local_m`; on a
    crank or rod its middle (the point in that body's frame is not recorded); None: no body."""
    if body == BODY_PLATFORM:
        return pose[:3] + rotation_rpy(*pose[3:]) @ point_local_m
    if BODY_FIRST_CRANK <= body < BODY_FIRST_ROD:
        leg = body - BODY_FIRST_CRANK
        return 0.5 * (points_B["motors"][leg] + points_B["crank_tips"][leg])
    if BODY_FIRST_ROD <= body < BODY_FIRST_ROD + 6:
        leg = body - BODY_FIRST_ROD
        return 0.5 * (points_B["crank_tips"][leg] + points_B["platform_joints"][leg])
    return None


class RunTrack:
    """A run's recorded signals that the animation draws, sampled and held per frame."""

    def __init__(self, results: np.ndarray):
        if not all(f"plant.pose[{i}]" in results.dtype.names for i in range(1, 7)):
            raise AnimationError("the results have no plant.pose[1..6]: nothing to animate")
        self.time_s = results["time"].astype(float)
        self.pose = _vectors(results, "plant.pose", 6)
        self.crank_angles = (_vectors(results, "plant.joint_angle", 6)
                             if "plant.joint_angle[1]" in results.dtype.names else None)
        applied = ("plant.applied_wrench" if "plant.applied_wrench[1]" in results.dtype.names
                   else "plant.ext_force")
        self.applied_force_N = _vectors(results, applied)
        self.ext_body = _column(results, "plant.ext_body").astype(int)
        self.ext_point_m = _vectors(results, "plant.ext_point")
        self.contact_point_m = _vectors(results, "plant.contact_point")
        self.contact_force_N = _vectors(results, "plant.contact_force")
        self.estimated_force_N = _vectors(results, "controller.wrench_est")
        self.has_estimate = "controller.wrench_est[1]" in results.dtype.names
        self.mode = _column(results, "controller.mode", -1).astype(int)
        self.obstacle = {"kind": int(_column(results, "plant.obstacle_kind")[0]),
                         "point_m": _vectors(results, "plant.obstacle_point")[0],
                         "normal": _vectors(results, "plant.obstacle_normal")[0],
                         "radius_m": float(_column(results, "plant.obstacle_radius")[0])}

    def index(self, time_s: float) -> int:
        """The last record at or before `time_s`."""
        return max(0, int(np.searchsorted(self.time_s, time_s + 1e-12, side="right")) - 1)


def mode_name(mode: int) -> str:
    return Mode(mode).name if mode in Mode._value2member_map_ else "no mode recorded"


def mode_colour(mode: int) -> str:
    return MODE_COLOURS.get(mode, "0.4") if mode in Mode._value2member_map_ else "0.4"


class Scene:
    """The figure and its artists; `draw(k)` moves them to record k.

    Everything that does not move (axes, ticks, legends, the obstacle, the curves over time)
    is drawn once and kept as a bitmap; a frame restores it and draws only the moving
    artists on it (blitting: a few times faster than drawing the whole figure).
    """

    def __init__(self, robot: RobotParams, track: RunTrack, speed: float):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        self.plt, self.robot, self.track, self.speed = plt, robot, track, speed
        width, height = FRAME_SIZE_PX
        self.figure = plt.figure(figsize=(width / DPI, height / DPI), dpi=DPI)
        self.ax = self.figure.add_axes((-0.03, 0.03, 0.62, 0.9), projection="3d")
        grid = self.figure.add_gridspec(2, 1, left=0.65, right=0.98, top=0.93, bottom=0.09,
                                        hspace=0.4)
        self.ax_force = self.figure.add_subplot(grid[0])
        self.ax_move = self.figure.add_subplot(grid[1])
        peak = max(float(np.max(np.linalg.norm(f, axis=1), initial=0.0))
                   for f in (track.applied_force_N, track.contact_force_N,
                             track.estimated_force_N))
        self.mm_per_N = ARROW_LONGEST_MM / peak if peak > 0.0 else 0.0
        self._static_scene()
        self._time_panels()
        self.arrows: list = []
        self.moving = [*self.lines, self.contact, self.mode_text, self.time_text, *self.cursors]
        for artist in self.moving:
            artist.set_animated(True)
        self.figure.canvas.draw()
        self.background = self.figure.canvas.copy_from_bbox(self.figure.bbox)

    def points_mm(self, k: int) -> dict[str, np.ndarray]:
        angles = None if self.track.crank_angles is None else self.track.crank_angles[k]
        return {name: 1e3 * value for name, value in
                robot_points_B(self.robot, self.track.pose[k], angles).items()}

    def _static_scene(self) -> None:
        ax, track = self.ax, self.track
        ax.plot(*base_circle_mm(self.robot).T, color="0.6")
        points = self.points_mm(0)
        ax.scatter(*points["motors"].T, color="tab:red", s=25, label="MX-64T axis")
        self.lines = []
        seen = set()
        for part, line in robot_polylines(points):
            self.lines.append(ax.plot(*line.T, **part_style(part, part not in seen))[0])
            seen.add(part)
        self.lines[-1].set_label("platform, in the mode's colour")
        self._obstacle()
        self.contact = ax.scatter([], [], [], color=CONTACT_COLOUR, s=30, marker="o",
                                  label="contact point")
        for colour, label in ((APPLIED_COLOUR, "applied load"),
                              (ESTIMATE_COLOUR, "estimated force"),
                              (CONTACT_COLOUR, "contact force")):
            ax.plot([], [], color=colour, linewidth=2, label=label)
        reach = float(np.max(np.abs(np.vstack([p[:, :2] for p in points.values()
                                               if p.ndim == 2])))) + 20.0
        top = 1e3 * float(np.max(track.pose[:, 2])) + 60.0
        ax.set(xlim=(-reach, reach), ylim=(-reach, reach), zlim=(0.0, top),
               xlabel="x [mm]", ylabel="y [mm]", zlabel="z [mm]")
        ax.set_box_aspect((2 * reach, 2 * reach, top))
        ax.view_init(elev=22, azim=-60)
        ax.legend(loc="upper left", fontsize=7, ncol=2)
        scale = f"arrows: 10 N = {10 * self.mm_per_N:.0f} mm" if self.mm_per_N else "no forces"
        self.figure.text(0.01, 0.02, scale, fontsize=8, color="0.3")
        self.mode_text = self.figure.text(0.01, 0.955, "", fontsize=13, weight="bold")
        self.time_text = self.figure.text(0.36, 0.955, "", fontsize=12)

    def _obstacle(self) -> None:
        obstacle, ax = self.track.obstacle, self.ax
        if obstacle["kind"] == 2:      # sphere
            u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 16), np.linspace(0, np.pi, 9))
            r, c = 1e3 * obstacle["radius_m"], 1e3 * obstacle["point_m"]
            ax.plot_wireframe(c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
                              c[2] + r * np.cos(v), color="0.35", linewidth=0.6,
                              label="obstacle")
        elif obstacle["kind"] == 1:    # plane: a 160 mm square of it around its point
            normal = obstacle["normal"] / np.linalg.norm(obstacle["normal"])
            side = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
            side /= np.linalg.norm(side)
            other = np.cross(normal, side)
            a, b = np.meshgrid(np.linspace(-80, 80, 2), np.linspace(-80, 80, 2))
            c = 1e3 * obstacle["point_m"]
            ax.plot_surface(*(c[j] + a * side[j] + b * other[j] for j in range(3)),
                            color="0.5", alpha=0.3, label="obstacle")

    def _time_panels(self) -> None:
        track = self.track
        t = track.time_s
        applied = np.linalg.norm(track.applied_force_N + track.contact_force_N, axis=1)
        self.ax_force.plot(t, applied, color=APPLIED_COLOUR, label="|applied + contact|")
        if track.has_estimate:
            self.ax_force.plot(t, np.linalg.norm(track.estimated_force_N, axis=1), "--",
                               color=ESTIMATE_COLOUR, label="|estimated|")
        self.ax_force.set(ylabel="force [N]", title="forces, mode as background")
        changes = np.flatnonzero(np.diff(track.mode)) + 1
        for start, end in zip(np.r_[0, changes], np.r_[changes, len(t) - 1]):
            self.ax_force.axvspan(t[start], t[end], color=mode_colour(track.mode[start]),
                                  alpha=0.15, linewidth=0)
        for mode in dict.fromkeys(track.mode.tolist()):
            self.ax_force.fill_between([], [], color=mode_colour(mode), alpha=0.3,
                                       label=mode_name(mode))
        self.ax_force.legend(fontsize=6, loc="upper right")
        moved = 1e3 * (track.pose[:, :3] - track.pose[0, :3])
        for j, axis in enumerate("xyz"):
            self.ax_move.plot(t, moved[:, j], label=axis)
        self.ax_move.set(xlabel="t [s]", ylabel="displacement [mm]",
                         title="platform centre from its start")
        self.ax_move.legend(fontsize=7, loc="upper right", ncol=3)
        self.cursors = [ax.axvline(t[0], color="k", linewidth=1) for ax in
                        (self.ax_force, self.ax_move)]

    def _arrow(self, point_mm: np.ndarray, force_N: np.ndarray, colour: str,
               ends_at_point: bool = False) -> None:
        if np.linalg.norm(force_N) > 1e-9 and self.mm_per_N:
            length_mm = self.mm_per_N * force_N
            origin_mm = point_mm - length_mm if ends_at_point else point_mm
            self.arrows.append(self.ax.quiver(*origin_mm, *length_mm,
                                              color=colour, linewidth=2,
                                              arrow_length_ratio=0.25, animated=True))

    def draw(self, k: int, time_s: float) -> np.ndarray:
        """Move every artist to record k (at frame time `time_s`); return the RGB frame."""
        track = self.track
        points_mm = self.points_mm(k)
        mode = int(track.mode[k])
        for line, (part, polyline) in zip(self.lines, robot_polylines(points_mm)):
            line.set_data_3d(*polyline.T)
            if part == "platform":
                line.set_color(mode_colour(mode))
        for arrow in self.arrows:
            arrow.remove()
        self.arrows = []
        point = load_point_B(int(track.ext_body[k]), track.ext_point_m[k], track.pose[k],
                             {n: v / 1e3 for n, v in points_mm.items()})
        if point is not None:
            self._arrow(1e3 * point, track.applied_force_N[k], APPLIED_COLOUR, ends_at_point=True)
        if track.has_estimate:
            self._arrow(points_mm["platform_center"], track.estimated_force_N[k], ESTIMATE_COLOUR)
        touching = np.linalg.norm(track.contact_force_N[k]) > 0.0
        contact = 1e3 * track.contact_point_m[k]
        self.contact._offsets3d = (([contact[0]], [contact[1]], [contact[2]]) if touching
                                   else ([], [], []))
        if touching:
            self._arrow(contact, track.contact_force_N[k], CONTACT_COLOUR)
        self.mode_text.set_text(mode_name(mode))
        self.mode_text.set_color(mode_colour(mode))
        pace = "" if self.speed == 1.0 else f"   (×{self.speed:g} speed)"
        self.time_text.set_text(f"t = {time_s:6.3f} s{pace}")
        for cursor in self.cursors:
            cursor.set_xdata([time_s, time_s])
        canvas = self.figure.canvas
        canvas.restore_region(self.background)
        for artist in [*self.moving, *self.arrows]:
            if hasattr(artist, "do_3d_projection"):      # 3D collections project first
                artist.do_3d_projection()
            self.figure.draw_artist(artist)
        return np.ascontiguousarray(np.asarray(self.figure.canvas.buffer_rgba())[:, :, :3])

    def close(self) -> None:
        self.plt.close(self.figure)


def render(results: np.ndarray, robot: RobotParams, out: Path, speed: float = 1.0,
           fps: float | None = None, progress=None) -> dict:
    """Write the animation of `results` to `out` (.mp4 or .gif); return its frame count,
    frame rate and duration. `progress` is called ``(frames done, frames)``."""
    out = Path(out)
    suffix = out.suffix.lower()
    fps = DEFAULT_FPS[suffix] if fps is None else fps
    track = RunTrack(results)
    times = frame_times(float(track.time_s[0]), float(track.time_s[-1]), speed, fps)
    scene = Scene(robot, track, speed)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        frames = (scene.draw(track.index(time_s), time_s) for time_s in times)
        if suffix == ".mp4":
            _write_mp4(frames, out, fps, len(times), progress)
        else:
            _write_gif(frames, out, fps, len(times), progress)
    finally:
        scene.close()
    return {"path": str(out), "frames": len(times), "fps": fps, "start_s": float(times[0]),
            "duration_s": len(times) / fps, "speed": speed,
            "simulated_s": float(track.time_s[-1] - track.time_s[0])}


def _write_mp4(frames, out: Path, fps: float, count: int, progress) -> None:
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(out), FRAME_SIZE_PX, fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=16,
                                         ffmpeg_log_level="error",
                                         output_params=["-movflags", "+faststart"])
    writer.send(None)
    try:
        for done, frame in enumerate(frames, 1):
            writer.send(frame.tobytes())
            if progress:
                progress(done, count)
    finally:
        writer.close()


def _write_gif(frames, out: Path, fps: float, count: int, progress) -> None:
    from PIL import Image      # matplotlib's own image library

    images = []
    for done, frame in enumerate(frames, 1):
        images.append(Image.fromarray(frame).quantize(        # its own 255 colours, 7 ms
            colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE))
        if progress:
            progress(done, count)
    images[0].save(out, save_all=True, append_images=images[1:], duration=1000.0 / fps,
                   loop=0, optimize=False)


def _checked(args: argparse.Namespace) -> tuple[np.ndarray, Path]:
    """The results to animate and the output file, or AnimationError naming what is wrong."""
    from cosim.master.errors import ScenarioError
    from cosim.master.results import read_results

    folder = args.result_dir
    if not folder.is_dir():
        raise AnimationError(f"{folder}: no such result folder")
    source = next((folder / n for n in ("results.npy", "results.csv") if (folder / n).is_file()),
                  None)
    if source is None:
        raise AnimationError(f"{folder}: no results.npy or results.csv (a `rss6 run` folder)")
    if not (math.isfinite(args.speed) and args.speed > 0.0):
        raise AnimationError(f"--speed must be a positive number, got {args.speed}")
    out = args.out if args.out is not None else folder / "animation.mp4"
    if out.suffix.lower() not in DEFAULT_FPS:
        raise AnimationError(f"--out {out}: the animation is .mp4 or .gif")
    fps = args.fps if args.fps is not None else DEFAULT_FPS[out.suffix.lower()]
    if not (math.isfinite(fps) and fps > 0.0):
        raise AnimationError(f"--fps must be a positive number, got {fps}")
    if out.suffix.lower() == ".gif" and abs(100.0 / fps - round(100.0 / fps)) > 1e-9:
        raise AnimationError(f"--fps {fps:g}: a GIF's frames last whole hundredths of a "
                             "second, so its rate divides 100 (10, 20, 25, 50)")
    try:
        results = read_results(source)
    except ScenarioError as error:
        raise AnimationError(str(error)) from error
    RunTrack(results)        # the signals it needs
    return results, out


def configure(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Animate a run from its recorded truth: robot, applied load, estimated force, "
        "obstacle and contact, mode and time. Writes RESULT_DIR/animation.mp4 (or --out, "
        ".mp4 or .gif) and, in the run's folder, report.html again with the animation.")
    parser.add_argument("result_dir", type=Path, metavar="RESULT_DIR",
                        help="a `rss6 run` output folder (results.npy)")
    parser.add_argument("--out", type=Path, metavar="FILE",
                        help="animation file, .mp4 or .gif (default RESULT_DIR/animation.mp4)")
    parser.add_argument("--speed", type=float, default=1.0, metavar="X",
                        help="simulated seconds per video second (default 1; 0.5: slow motion)")
    parser.add_argument("--fps", type=float, metavar="N",
                        help="frames per second of the video (default 15 for MP4, 10 for GIF)")
    parser.add_argument("--robot", type=Path, help="parameter file (default models/robot.toml)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    try:
        results, out = _checked(args)
    except AnimationError as error:
        print(f"rss6 animate: {error}", file=sys.stderr)
        return 2
    from cosim.master.runner import progress_bar

    robot = load_robot(args.robot)
    made = render(results, robot, out, args.speed, args.fps,
                  progress=None if args.no_progress else progress_bar())
    print(f"wrote {out}: {made['frames']} frames at {made['fps']:g} fps, "
          f"{made['duration_s']:.3f} s for {made['simulated_s']:.3f} simulated s")
    folder = args.result_dir
    if (folder / "summary.json").is_file() and out.parent.resolve() == folder.resolve() \
            and out.stem == "animation":
        from cosim.master.run_report import write_run_report

        (folder / "animation.json").write_text(json.dumps(made, indent=2) + "\n")
        print(f"wrote {write_run_report(folder)} with the animation")
    return 0
