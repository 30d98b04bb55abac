"""The 6-RSS plant: an Exudyn multibody model with six MX-64T servos, stepped from outside.

The model is built in redundant coordinates from the *true* robot: the platform, six cranks
and six rods are rigid bodies with their own Euler-parameter nodes; revolute joints tie the
cranks to the ground at the motors, spherical joints tie each rod to its crank and to the
platform. Each motor acts on its crank through a torsional spring-damper connector whose
torque and damping are refreshed every substep from the MX-64T model (``models.mx64``).
Model, assumptions and numbering: docs/plant.md.

:class:`Rss6PlantSim` is the stepping interface (``setup / do_step / get / set``) with the
variable names of the FMU (``fmus/plant``), usable and testable without FMI.
"""
from __future__ import annotations

import functools
import math
import re
from dataclasses import dataclass, field

import exudyn as exu
import numpy as np
from exudyn.rigidBodyUtilities import RigidBodyInertia

from models import mx64
from models.params import N_LEGS, RobotParams
from models.plant_variables import VARIABLES

N_BODIES = 1 + 2 * N_LEGS          # platform, six cranks, six rods
BODY_NONE, BODY_PLATFORM, BODY_FIRST_CRANK, BODY_FIRST_ROD = 0, 1, 2, 8
DRIVE_MODES = ("servo", "spring")


class PlantError(ValueError):
    """Bad input to the plant (variable name, value, body index, configuration)."""

    exit_status = 2     # the command line's status for bad input (rss6.cli)


@dataclass(frozen=True)
class Obstacle:
    """A rigid obstacle the platform and the links can hit (penalty contact).

    Attributes
    ----------
    kind : str
        ``"none"``, ``"plane"`` or ``"sphere"``.
    point_B : ndarray, shape (3,)
        A point of the plane, or the sphere's centre, m in B.
    normal_B : ndarray, shape (3,)
        The plane's outward normal (free side), unit vector in B (plane only).
    radius_m : float
        Sphere radius.
    stiffness_N_per_m, damping_Ns_per_m : float
        Penalty stiffness and damping of the contact force along the normal.
    """

    kind: str = "none"
    point_B: np.ndarray = field(default_factory=lambda: np.zeros(3))
    normal_B: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    radius_m: float = 0.0
    stiffness_N_per_m: float = 2.0e4
    damping_Ns_per_m: float = 20.0

    def __post_init__(self) -> None:
        if self.kind not in ("none", "plane", "sphere"):
            raise PlantError(f"obstacle kind: must be 'none', 'plane' or 'sphere', got {self.kind!r}")
        norm = float(np.linalg.norm(self.normal_B))
        if self.kind == "plane" and not norm > 0.0:
            raise PlantError("obstacle normal: must be a nonzero vector")
        if self.kind == "sphere" and not self.radius_m > 0.0:
            raise PlantError(f"obstacle radius: must be positive, got {self.radius_m}")
        if self.stiffness_N_per_m < 0.0 or self.damping_Ns_per_m < 0.0:
            raise PlantError("obstacle stiffness and damping: must not be negative")

    def penetration(self, points_B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Penetration depth (m, > 0 inside) and outward unit normal for each point (n, 3)."""
        if self.kind == "plane":
            normal = np.asarray(self.normal_B, float) / np.linalg.norm(self.normal_B)
            depth = -(points_B - self.point_B) @ normal
            return depth, np.broadcast_to(normal, points_B.shape)
        if self.kind == "sphere":
            offset = points_B - self.point_B
            distance = np.linalg.norm(offset, axis=1)
            normal = offset / np.maximum(distance, 1e-12)[:, None]
            return self.radius_m - distance, normal
        return np.full(len(points_B), -np.inf), np.zeros_like(points_B)


# ---------------------------------------------------------------- pure kinematics

def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R_BP = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch),
                              math.sin(pitch), math.cos(yaw), math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def rpy_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """[roll, pitch, yaw] of R = Rz Ry Rx (|pitch| < π/2)."""
    return np.array([math.atan2(rotation[2, 1], rotation[2, 2]),
                     math.asin(max(-1.0, min(1.0, -rotation[2, 0]))),
                     math.atan2(rotation[1, 0], rotation[0, 0])])


def rpy_rate_matrix(rpy: np.ndarray) -> np.ndarray:
    """E(y): ω_B = E · [roll_dot, pitch_dot, yaw_dot] for R = Rz Ry Rx."""
    _, pitch, yaw = rpy
    cp, sp, cy, sy = math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, -sy, 0.0], [sy * cp, cy, 0.0], [-sp, 0.0, 1.0]])


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for two 3-vectors (``np.cross`` costs several times more on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _ep_bilinear_maps() -> tuple[np.ndarray, np.ndarray]:
    """Constant maps from Euler-parameter products to rotation and angular velocity.

    ``R.flat = (p ⊗ p).flat @ ROTATION`` for a unit p (each entry of R is a quadratic form
    in p), and ``ω = 2 G(p) ṗ = (p ⊗ ṗ).flat @ ANGULAR``.
    """
    rotation = np.zeros((4, 4, 9))
    for (i, j), terms in {
            (0, 0): [(0, 0, 1), (1, 1, 1), (2, 2, -1), (3, 3, -1)],
            (1, 1): [(0, 0, 1), (1, 1, -1), (2, 2, 1), (3, 3, -1)],
            (2, 2): [(0, 0, 1), (1, 1, -1), (2, 2, -1), (3, 3, 1)],
            (0, 1): [(1, 2, 2), (0, 3, -2)], (1, 0): [(1, 2, 2), (0, 3, 2)],
            (0, 2): [(1, 3, 2), (0, 2, 2)], (2, 0): [(1, 3, 2), (0, 2, -2)],
            (1, 2): [(2, 3, 2), (0, 1, -2)], (2, 1): [(2, 3, 2), (0, 1, 2)]}.items():
        for a, b, weight in terms:
            rotation[a, b, 3 * i + j] += weight
    # G = [[-p1, p0, -p3, p2], [-p2, p3, p0, -p1], [-p3, -p2, p1, p0]] as (a, sign) per column
    g = [[(1, -1), (0, 1), (3, -1), (2, 1)],
         [(2, -1), (3, 1), (0, 1), (1, -1)],
         [(3, -1), (2, -1), (1, 1), (0, 1)]]
    angular = np.zeros((4, 4, 3))
    for row in range(3):
        for column, (a, sign) in enumerate(g[row]):
            angular[a, column, row] = 2.0 * sign
    return rotation.reshape(16, 9), angular.reshape(16, 3)


_EP_TO_ROTATION, _EP_TO_ANGULAR = _ep_bilinear_maps()


def _rotation_from_ep(ep: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) from Euler parameters (n, 4), normalised."""
    p = ep / np.sqrt((ep * ep).sum(axis=1))[:, None]
    return ((p[:, :, None] * p[:, None, :]).reshape(-1, 16) @ _EP_TO_ROTATION).reshape(-1, 3, 3)


def _angular_from_ep(ep: np.ndarray, ep_rate: np.ndarray) -> np.ndarray:
    """Global angular velocity (or, with ep_rate = p̈, acceleration) ω = 2 G(p) ṗ, (n, 3)."""
    return (ep[:, :, None] * ep_rate[:, None, :]).reshape(-1, 16) @ _EP_TO_ANGULAR


def _crank_maps(motor_frames_B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Constant maps from a crank's Euler-parameter products to its angle and rate (6 legs).

    With P = p ⊗ p, ``atan2(P.flat @ sine[n], P.flat @ cosine[n])`` is the crank angle
    (the crank's x axis against the motor frame's z and x; atan2 makes the normalisation of
    p irrelevant), stacked as ``angle_map`` (6, 16, 2); and ``p @ rate_map[n] @ ṗ`` is the
    angular rate about −y_m (``p̈`` in place of ṗ gives the acceleration), rate_map (6, 4, 4).
    """
    crank_x = _EP_TO_ROTATION[:, [0, 3, 6]]          # R[:, 0] as quadratic forms in p
    angle_map = np.stack([crank_x @ motor_frames_B[:, :, 2].T,
                          crank_x @ motor_frames_B[:, :, 0].T], axis=-1).transpose(1, 0, 2)
    rate_map = -(_EP_TO_ANGULAR @ motor_frames_B[:, :, 1].T).T.reshape(-1, 4, 4)
    return np.ascontiguousarray(angle_map), np.ascontiguousarray(rate_map)


def _rotation_about_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def crank_angles(robot: RobotParams, pose: np.ndarray) -> np.ndarray:
    """The crank angles θ1 (6,), rad about −y_m, that close every leg at ``pose`` (inverse
    kinematics in closed form, on the elbow branch ``geometry.elbow``).

    In motor frame i the rod end is v = M_iᵀ (p + R a_i − b_i) and the crank tip
    l1 (cos θ1, 0, sin θ1); |v − tip| = l2 gives v_x cos θ1 + v_z sin θ1 = k with
    k = (|v|² + l1² − l2²) / (2 l1), so θ1 = atan2(v_z, v_x) − elbow · acos(k / ρ),
    ρ = |(v_x, v_z)|.

    Raises
    ------
    PlantError
        A leg cannot reach its platform anchor at ``pose``.
    """
    l1, l2 = float(robot["geometry.crank_length"]), float(robot["geometry.rod_length"])
    elbow = float(robot["geometry.elbow"])
    anchors_B = pose[:3] + robot.platform_anchors_P @ rotation_rpy(*pose[3:6]).T
    angles = np.empty(N_LEGS)
    for leg in range(N_LEGS):
        v = robot.motor_frames_B[leg].T @ (anchors_B[leg] - robot.base_points_B[leg])
        rho = math.hypot(v[0], v[2])
        k = (v @ v + l1 * l1 - l2 * l2) / (2.0 * l1)
        if not (abs(v[1]) < l2 and abs(k) <= rho):
            raise PlantError(f"leg {leg + 1} cannot reach its platform anchor at pose "
                             + np.array2string(pose, precision=6, separator=", "))
        angle = math.atan2(v[2], v[0]) - elbow * math.acos(k / rho)
        angles[leg] = angle - 2.0 * math.pi if angle > math.pi else (
            angle + 2.0 * math.pi if angle <= -math.pi else angle)
    return angles


def crank_rate_rows(robot: RobotParams, pose: np.ndarray, cranks: np.ndarray) -> np.ndarray:
    """G_u (6, 6): θ̇1 = G_u ẏ, the crank rates per pose rate at ``pose`` with the cranks at
    ``cranks`` (rad, from :func:`crank_angles`).

    Each leg keeps |A − T| = l2 (A = p + R a the rod's platform end, T = b + l1 e1 the crank
    tip), so (A − T)·(Ȧ − l1 n1 θ̇1) = 0 with Ȧ = ṗ + ω × R a, ω = E ẏ_rot and n1 = ∂e1/∂θ1:
    the row is [dᵀ, (R a × d)ᵀ E] / (l1 d·n1), d = A − T.
    """
    l1 = float(robot["geometry.crank_length"])
    rotation, rate_e = rotation_rpy(*pose[3:6]), rpy_rate_matrix(pose[3:6])
    rows = np.empty((N_LEGS, 6))
    for leg in range(N_LEGS):
        frame = robot.motor_frames_B[leg]
        c, s = math.cos(cranks[leg]), math.sin(cranks[leg])
        along = c * frame[:, 0] + s * frame[:, 2]
        normal = -s * frame[:, 0] + c * frame[:, 2]
        anchor_offset = rotation @ robot.platform_anchors_P[leg]
        rod = pose[:3] + anchor_offset - robot.base_points_B[leg] - l1 * along
        rows[leg, :3] = rod
        rows[leg, 3:] = cross3(anchor_offset, rod) @ rate_e
        rows[leg] /= l1 * (rod @ normal)
    return rows


def body_frames(robot: RobotParams, pose: np.ndarray,
                cranks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Origins (13, 3) and rotations (13, 3, 3) of the body frames at ``pose`` with the
    cranks at ``cranks`` (rad).

    Body frames: platform = P; crank i: origin b_i, x along the crank, y = y_m; rod i:
    origin at the crank tip, x along the rod towards the platform, y normal to x in the
    plane of x and y_m. Order: platform, cranks 0..5, rods 0..5.
    """
    origins = np.zeros((N_BODIES, 3))
    rotations = np.zeros((N_BODIES, 3, 3))
    origins[0] = pose[0:3]
    rotations[0] = rotation_rpy(*pose[3:6])
    l1 = float(robot["geometry.crank_length"])
    for leg in range(N_LEGS):
        frame = robot.motor_frames_B[leg]
        crank = frame @ _rotation_about_y(-cranks[leg])
        tip = robot.base_points_B[leg] + l1 * crank[:, 0]
        anchor = origins[0] + rotations[0] @ robot.platform_anchors_P[leg]
        along = (anchor - tip) / np.linalg.norm(anchor - tip)
        side = frame[:, 1] - (frame[:, 1] @ along) * along
        side /= np.linalg.norm(side)
        origins[1 + leg], rotations[1 + leg] = robot.base_points_B[leg], crank
        origins[1 + N_LEGS + leg] = tip
        rotations[1 + N_LEGS + leg] = np.column_stack([along, side, np.cross(along, side)])
    return origins, rotations


def body_inertias(robot: RobotParams, rotor_inertia: bool = True) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(mass kg, COM in the body frame m, inertia about the COM in the body frame kg m²) per body.

    The crank carries the rotor's inertia reflected through the gear about its motor axis
    (body y) when ``rotor_inertia`` is true.
    """
    ixx, iyy, izz, ixy, ixz, iyz = robot["inertia.platform.inertia"]
    platform = (float(robot["inertia.platform.mass"]), robot.array("inertia.platform.com"),
                np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    crank_inertia = np.diag(robot.array("inertia.crank.inertia"))
    if rotor_inertia:
        crank_inertia += np.eye(3) * mx64.MotorConstants.from_robot(robot).reflected_inertia_kgm2
    crank = (float(robot["inertia.crank.mass"]),
             np.array([float(robot["inertia.crank.com_along"]), 0.0, 0.0]), crank_inertia)
    transverse = float(robot["inertia.rod.inertia_transverse"])
    rod = (float(robot["inertia.rod.mass"]), np.array([float(robot["inertia.rod.com_along"]), 0.0, 0.0]),
           np.diag([float(robot["inertia.rod.inertia_axial"]), transverse, transverse]))
    return [platform] + [crank] * N_LEGS + [rod] * N_LEGS


def projected_wrench(robot: RobotParams, pose: np.ndarray, g_u: np.ndarray, body: int,
                     point_B: np.ndarray, force_B: np.ndarray, torque_B: np.ndarray,
                     crank_tips_B: np.ndarray) -> np.ndarray:
    """A wrench on a moving body as the generalised force conjugate to ẏ (6,).

    Parameters
    ----------
    robot : RobotParams
    pose : ndarray, shape (6,)
        Platform pose y.
    g_u : ndarray, shape (6, 6)
        Actuated rows of G = ∂γ/∂y at ``pose`` (θ̇1 = G_u ẏ).
    body : int
        1 platform, 2..7 cranks, 8..13 rods (docs/plant.md).
    point_B, force_B, torque_B : ndarray, shape (3,)
        Point of application, force and torque, all in B.
    crank_tips_B : ndarray, shape (6, 3)
        Crank tip positions at ``pose``.

    Returns
    -------
    ndarray, shape (6,)
        ``[F; Eᵀ m]`` with F the force and m the moment about P's origin seen at the
        platform: Σ (force · point velocity + torque · body angular velocity) = wᵀ ẏ for
        every ẏ. A rod's spin is idle, so a torque about its axis projects to zero.
    """
    rotation_e = rpy_rate_matrix(pose[3:6])

    def at_platform(point: np.ndarray, force: np.ndarray, torque: np.ndarray) -> np.ndarray:
        moment = cross3(point - pose[:3], force) + torque
        return np.concatenate([force, rotation_e.T @ moment])

    if body == BODY_PLATFORM:
        return at_platform(point_B, force_B, torque_B)
    leg = (body - BODY_FIRST_CRANK) % N_LEGS
    axis = -robot.motor_frames_B[leg][:, 1]
    base = robot.base_points_B[leg]
    if body < BODY_FIRST_ROD:
        crank_power = cross3(axis, point_B - base) @ force_B + axis @ torque_B
        return g_u[leg] * crank_power
    tip = crank_tips_B[leg]
    anchor = pose[:3] + rotation_rpy(*pose[3:6]) @ robot.platform_anchors_P[leg]
    rod = anchor - tip
    length = np.linalg.norm(rod)
    # ω_perp = d × (v_A − v_C) / l, so ω_perp·X = (v_A − v_C)·(X × d)/l.
    share = cross3(cross3(point_B - tip, force_B) + torque_B, rod / length) / length
    crank_power = cross3(axis, tip - base) @ (force_B - share)
    return g_u[leg] * crank_power + at_platform(anchor, share, np.zeros(3))


# ---------------------------------------------------------------- variables

# name -> (size, is_integer), from the variable table
INPUTS: dict[str, tuple[int, bool]] = {
    base: (size, kind == "Integer") for base, causality, size, kind, *_ in VARIABLES
    if causality == "input"}
OUTPUTS: dict[str, tuple[int, bool]] = {
    base: (size, kind == "Integer") for base, causality, size, kind, *_ in VARIABLES
    if causality == "output"}
# Outputs are computed lazily, a group at a time, on the first read after a step: a master
# reads the servo registers every bus cycle and the truth only when it records.
OUTPUT_GROUP_OF = {
    "dxl_present_position": "registers", "dxl_present_speed": "registers",
    "dxl_present_load": "registers", "dxl_current": "registers",
    "pose": "platform", "twist": "platform",
    "joint_angle": "torques", "joint_torque": "torques", "motor_torque": "torques",
    "applied_wrench": "loads", "contact_point": "loads", "contact_force": "loads",
    "true_wrench": "true_wrench", "constraint_error": "constraint_error",
}
_OUTPUT_GROUPS = tuple(dict.fromkeys(OUTPUT_GROUP_OF.values()))
# the groups that read the ext_* inputs: computed before a new ext_* value replaces the old
_INPUT_READING_GROUPS = ("loads", "true_wrench")
_OUTPUT_DTYPES = {name: np.int64 if integer else float for name, (_, integer) in OUTPUTS.items()}
_INDEXED = re.compile(r"^(\w+)\[(\d+)\]$")


class _Stepper:
    """Exudyn's implicit solver stepped from outside, one ``SolveSteps`` call per step.

    ``InitializeSolver`` runs once; each step sets the solver's start and end time and calls
    ``SolveSteps`` for exactly one step. ``SolveSteps`` requests a Newton Jacobian update at
    its start (meant for the first step of a run); after the first step a pre-step user
    function withdraws that request, so modified Newton keeps its factorised Jacobian
    across steps and refreshes it only on its own criteria (slow contraction, divergence),
    exactly as inside one ``SolveDynamic``. Same Newton and Jacobian counts, same results.
    """

    def __init__(self, mbs, settings, start_s: float, step_s: float) -> None:
        self.step_s = step_s
        self._mbs, self._settings = mbs, settings
        integration = settings.timeIntegration
        integration.startTime, integration.endTime = start_s, start_s + step_s
        integration.numberOfSteps = 1
        mbs.SetPreStepUserFunction(0)
        self.solver = exu.MainSolverImplicitSecondOrder()
        if not self.solver.InitializeSolver(mbs, settings):
            raise PlantError("do_step: Exudyn solver could not be initialised")
        self._iteration = self.solver.it
        self._first = True

    def step(self, start_s: float) -> None:
        """One step of ``step_s`` from ``start_s`` (the present state)."""
        iteration = self._iteration
        iteration.startTime, iteration.endTime = start_s, start_s + self.step_s
        try:
            converged = self.solver.SolveSteps(self._mbs, self._settings)
        except Exception as error:
            raise PlantError(f"do_step: Exudyn solver failed: {error}") from None
        if not converged:
            raise PlantError("do_step: Exudyn solver did not converge")
        if self._first:                 # from now on keep the Jacobian between calls
            self._first = False
            convergence = self.solver.conv

            def keep_jacobian(mbs, time_s) -> bool:
                convergence.jacobianUpdateRequested = False
                return True

            self._mbs.SetPreStepUserFunction(keep_jacobian)


class Rss6PlantSim:
    """The plant, stepped from outside: ``setup(pose)``, then ``set`` / ``do_step`` / ``get``.

    Parameters
    ----------
    robot : RobotParams
        The true robot.
    substeps : int
        Exudyn steps per communication step.
    drive : str
        ``"servo"``: MX-64T motors under their PID. ``"spring"``: each motor replaced by a
        torsional spring-damper about its angle at the home pose (energy and statics checks).
    spring_stiffness_Nm_per_rad, spring_damping_Nms : float
        The spring drive's constants.
    rotor_inertia : bool
        Add the rotor's reflected inertia to the cranks.
    friction : bool
        Coulomb and viscous friction on (servo drive).
    spectral_radius : float
        Generalised-α spectral radius at infinite frequency; 1 is the non-dissipative
        trapezoidal rule.
    obstacle : Obstacle, optional
    stiction_speed_rad_s : float
        Width of the linear zone of the regularised Coulomb friction.
    encoder_quantisation : bool
        The servo PID sees whole ticks (the real encoder); False feeds it the exact angle
        in ticks (for comparisons with linear models). The registers are always quantised.

    Variables: ``INPUTS`` and ``OUTPUTS`` (FMI names, e.g. ``pose[3]`` or the whole
    ``pose``); ``ext_body`` numbering: 0 none, 1 platform, 2..7 cranks, 8..13 rods.
    The current register's sense noise comes from the robot's ``plant.current_noise_A``
    (standard deviation, A; 0 = off) and ``plant.noise_seed`` (docs/plant.md).
    """

    def __init__(self, robot: RobotParams, substeps: int = 1, drive: str = "servo",
                 spring_stiffness_Nm_per_rad: float = 50.0, spring_damping_Nms: float = 0.0,
                 rotor_inertia: bool = True, friction: bool = True, spectral_radius: float = 0.8,
                 obstacle: Obstacle | None = None, stiction_speed_rad_s: float = 0.02,
                 encoder_quantisation: bool = True) -> None:
        if int(substeps) != substeps or substeps < 1:
            raise PlantError(f"substeps: must be a positive integer, got {substeps!r}")
        if drive not in DRIVE_MODES:
            raise PlantError(f"drive: must be one of {DRIVE_MODES}, got {drive!r}")
        if not 0.0 <= spectral_radius <= 1.0:
            raise PlantError(f"spectral_radius: must be in [0, 1], got {spectral_radius}")
        self.robot = robot
        self.substeps = int(substeps)
        self.drive = drive
        self.spring_stiffness = float(spring_stiffness_Nm_per_rad)
        self.spring_damping = float(spring_damping_Nms)
        self.rotor_inertia = rotor_inertia
        self.spectral_radius = spectral_radius
        self.obstacle = obstacle or Obstacle()
        self.stiction_speed = float(stiction_speed_rad_s)
        self.encoder_quantisation = encoder_quantisation
        motor = mx64.MotorConstants.from_robot(robot)
        if not friction:
            motor = mx64.MotorConstants(**{**motor.__dict__, "coulomb_friction_Nm": 0.0,
                                           "viscous_friction_Nms": 0.0})
        self.motor = motor
        # the torque outputs' constants (properties of MotorConstants), looked up once
        self._shaft_rotor_inertia_kgm2 = motor.reflected_inertia_kgm2 if rotor_inertia else 0.0
        self._torque_per_current_Nm_per_A = motor.torque_per_current_Nm_per_A
        self.servo = mx64.ServoConstants.from_robot(robot)
        self._servo_bank = mx64.ServoBank(motor, self.servo, self.stiction_speed)
        self.inputs = {name: np.zeros(size, dtype=np.int64 if integer else float)
                       for name, (size, integer) in INPUTS.items()}
        self._values = {name: [0 if integer else 0.0] * size
                        for name, (size, integer) in OUTPUTS.items()}
        self._stale: set[str] = set()      # output groups not yet computed for this state
        self._refreshers = {"registers": self._register_outputs, "platform": self._platform_outputs,
                            "torques": self._torque_outputs, "loads": self._load_outputs,
                            "true_wrench": self._true_wrench_output,
                            "constraint_error": self._constraint_error_output}
        self._servo_values: tuple[list, list] | None = None   # rates and currents, per state
        self.current_noise_A = float(robot["plant.current_noise_A"])
        self.noise_seed = int(robot["plant.noise_seed"])
        self._current_noise_sample_A = [0.0] * N_LEGS   # this state's draw, one per servo
        self.time_s = 0.0
        self._mbs = None
        self._stepper = None

    # ------------------------------------------------------------ building

    def setup(self, start_pose: np.ndarray, start_time_s: float = 0.0) -> None:
        """Build the Exudyn model at rest in ``start_pose`` and initialise the solver.

        The goal positions start at the servos' present positions (the robot holds).
        """
        pose = np.asarray(start_pose, dtype=float)
        if pose.shape != (6,) or not np.all(np.isfinite(pose)):
            raise PlantError(f"start_pose: must be 6 finite numbers, got {start_pose!r}")
        try:
            self._crank_start = crank_angles(self.robot, pose)
            self._crank_home = crank_angles(self.robot, self.robot.home_pose)
        except PlantError as error:
            raise PlantError(f"start_pose: {error}") from None
        origins, rotations = body_frames(self.robot, pose, self._crank_start)
        self._build(origins, rotations)
        self.time_s = float(start_time_s)
        self._substep_count = 0
        self._pid_count = 0
        self._pid_integral = [0.0] * N_LEGS
        self._pid_error = [0.0] * N_LEGS
        self._pwm = [0.0] * N_LEGS
        self._read_state()
        self.inputs["dxl_goal_position"][:] = mx64.position_register(self._crank_angle, self.servo)
        self._pid_error = (self.inputs["dxl_goal_position"]
                           - self._present_ticks).astype(float).tolist()
        self._update_drives()
        self._external_loads()
        self._noise_rng = np.random.default_rng(self.noise_seed)
        self._new_state()

    def _build(self, origins: np.ndarray, rotations: np.ndarray) -> None:
        system = exu.SystemContainer()
        mbs = system.AddSystem()
        ground = mbs.CreateGround()
        gravity = self.robot.array("gravity.vector")
        self._nodes, com_local, bodies = [], [], []
        for index, (mass, com, inertia) in enumerate(body_inertias(self.robot, self.rotor_inertia)):
            rotation = rotations[index]
            created = mbs.CreateRigidBody(
                inertia=RigidBodyInertia(mass=mass, inertiaTensor=inertia),
                referencePosition=origins[index] + rotation @ com,
                referenceRotationMatrix=rotation, gravity=gravity, returnDict=True)
            bodies.append(created["bodyNumber"])
            self._nodes.append(created["nodeNumber"])
            com_local.append(com)
        inertias = body_inertias(self.robot, self.rotor_inertia)
        self._com_local = np.array(com_local)
        self._platform_com_local = tuple(self._com_local[0].tolist())
        self._masses = np.array([mass for mass, _, _ in inertias])
        self._inertias = np.array([inertia for _, _, inertia in inertias])
        self._drives = []
        for leg in range(N_LEGS):
            crank, rod = bodies[1 + leg], bodies[1 + N_LEGS + leg]
            axis = -self.robot.motor_frames_B[leg][:, 1]
            mbs.CreateRevoluteJoint(itemNumbers=[ground, crank], position=origins[1 + leg],
                                    axis=axis, show=False)
            mbs.CreateSphericalJoint(itemNumbers=[crank, rod], position=origins[1 + N_LEGS + leg],
                                     show=False)
            anchor = origins[0] + rotations[0] @ self.robot.platform_anchors_P[leg]
            mbs.CreateSphericalJoint(itemNumbers=[rod, bodies[0]], position=anchor, show=False)
            spring = self.drive == "spring"
            self._drives.append(mbs.CreateTorsionalSpringDamper(
                itemNumbers=[ground, crank], position=origins[1 + leg], axis=axis,
                stiffness=self.spring_stiffness if spring else 0.0,
                damping=self.spring_damping if spring else 0.0,
                offset=self._crank_home[leg] - self._crank_start[leg] if spring else 0.0,
                unlimitedRotations=False, show=False))
        self._damping_set = [float("nan")] * N_LEGS       # the connectors' damping as last set
        self._forces = [mbs.CreateForce(itemNumber=b, loadVector=[0.0, 0.0, 0.0], show=False)
                        for b in bodies]
        self._torques = [mbs.CreateTorque(itemNumber=b, loadVector=[0.0, 0.0, 0.0], show=False)
                         for b in bodies]
        mbs.Assemble()
        settings = exu.SimulationSettings()
        settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
        settings.linearSolver.reuseAnalyzedPattern = True
        settings.solution.file.write = False
        settings.solution.file.writeInitialValues = False
        settings.solution.sensors.writePeriod = 1e9
        settings.timeIntegration.verboseMode = 0
        settings.show.computationTime = False
        settings.timeIntegration.generalizedAlpha.spectralRadius = self.spectral_radius
        settings.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        settings.timeIntegration.newton.useModifiedNewton = True
        settings.timeIntegration.newton.modifiedNewtonContractivity = 0.1   # refresh the Jacobian sooner: fewer iterations
        settings.timeIntegration.newton.relativeTolerance = 1e-10
        settings.timeIntegration.newton.absoluteTolerance = 1e-12
        settings.timeIntegration.numberOfSteps = 1
        settings.timeIntegration.endTime = 1e-3
        self._system, self._mbs, self._settings = system, mbs, settings
        self._stepper = None
        ode2_index = np.array([mbs.GetNodeODE2Index(n) for n in self._nodes])
        self._state_columns = ode2_index[:, None] + np.arange(7)
        self._crank_ep_columns = self._state_columns[1:1 + N_LEGS, 3:].copy()
        reference = np.asarray(mbs.systemData.GetODE2Coordinates(
            configuration=exu.ConfigurationType.Reference))
        self._reference = reference[self._state_columns]
        self._applied_force = np.zeros((N_BODIES, 3))
        self._applied_torque = np.zeros((N_BODIES, 3))
        self._point_sets = self._define_point_sets()
        self._crank_maps = _crank_maps(self.robot.motor_frames_B)

    def _define_point_sets(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Body points used each step: (0-based body indices, points in the body frames).

        ``joints_a``/``joints_b``: the two sides of the 18 joints (revolute joint points on
        the crank against the ground points, crank tip against rod start, rod end against
        platform anchor). ``probes``: contact probes (platform centre and anchors, crank
        tips, rod midpoints). ``tips``: crank tips.
        """
        l1 = float(self.robot["geometry.crank_length"])
        l2 = float(self.robot["geometry.rod_length"])
        cranks = np.arange(1, 1 + N_LEGS)
        rods = cranks + N_LEGS
        zeros = np.zeros((N_LEGS, 3))
        along = np.zeros((N_LEGS, 3))
        along[:, 0] = 1.0
        anchors = self.robot.platform_anchors_P
        platform = np.zeros(N_LEGS, dtype=int)
        return {
            "joints_a": (np.concatenate([cranks, cranks, rods]),
                         np.concatenate([zeros, l1 * along, l2 * along])),
            "joints_b": (np.concatenate([rods, platform]), np.concatenate([zeros, anchors])),
            "probes": (np.concatenate([[0], platform, cranks, rods]),
                       np.concatenate([np.zeros((1, 3)), anchors, l1 * along, 0.5 * l2 * along])),
            "tips": (cranks, l1 * along),
        }

    def _points_B(self, key: str) -> np.ndarray:
        bodies, local = self._point_sets[key]
        com_local = self._com_local[bodies]
        return self._com_B[bodies] + np.einsum("nij,nj->ni", self._rot_B[bodies], local - com_local)

    # ------------------------------------------------------------ state

    def _read_state(self) -> None:
        """Read the ODE2 coordinates and velocities (two calls) and update the cranks.

        The servo update needs only the crank angles and rates; every body's position,
        rotation and velocities (loads, contact, energy, joint errors) are computed from the
        same coordinates on first use (:meth:`_body_state`).
        """
        data = self._mbs.systemData
        columns = self._state_columns
        self._coords = coords = self._reference + np.asarray(data.GetODE2Coordinates())[columns]
        self._rates = rates = np.asarray(data.GetODE2Coordinates_t())[columns]
        self._bodies = None
        ep = coords[1:1 + N_LEGS, 3:]
        angle_map, rate_map = self._crank_maps
        squares = (ep[:, :, None] * ep[:, None, :]).reshape(N_LEGS, 16)
        sine_cosine = np.einsum("ni,nik->nk", squares, angle_map)
        self._crank_angle = np.arctan2(sine_cosine[:, 0], sine_cosine[:, 1])
        self._crank_rate = np.einsum("ni,nij,nj->n", ep, rate_map, rates[1:1 + N_LEGS, 3:])
        self._present_ticks = mx64.position_register(self._crank_angle, self.servo)

    def _body_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """COM positions (13, 3), rotations (13, 3, 3), COM velocities and angular
        velocities (13, 3) in B of the present state, computed once per state."""
        if self._bodies is None:
            ep, rates = self._coords[:, 3:], self._rates
            self._bodies = (self._coords[:, :3], _rotation_from_ep(ep), rates[:, :3],
                            _angular_from_ep(ep, rates[:, 3:]))
        return self._bodies

    _com_B = property(lambda self: self._body_state()[0])
    _rot_B = property(lambda self: self._body_state()[1])
    _com_velocity_B = property(lambda self: self._body_state()[2])
    _omega_B = property(lambda self: self._body_state()[3])

    def _crank_acceleration(self) -> np.ndarray:
        """Crank angular accelerations (rad/s², about −y_m) at the present state."""
        accelerations = np.asarray(
            self._mbs.systemData.GetODE2Coordinates_tt())[self._crank_ep_columns]
        ep = self._coords[1:1 + N_LEGS, 3:]
        return np.einsum("ni,nij,nj->n", ep, self._crank_maps[1], accelerations)

    def body_point_B(self, body_index: int, point_local: np.ndarray) -> np.ndarray:
        """Position in B of a point given in a body frame (0-based body index)."""
        return self._com_B[body_index] + self._rot_B[body_index] @ (
            np.asarray(point_local) - self._com_local[body_index])

    def mechanical_energy_J(self) -> tuple[float, float, float]:
        """Kinetic, gravitational and drive-spring energy (J) of the present state.

        The spring term is the torsional springs of the ``"spring"`` drive (zero otherwise);
        gravity is measured from the base frame's origin.
        """
        masses = self._masses
        kinetic = 0.5 * float(masses @ (self._com_velocity_B ** 2).sum(axis=1))
        omega_body = np.einsum("nji,nj->ni", self._rot_B, self._omega_B)
        kinetic += 0.5 * float(np.einsum("ni,nij,nj->", omega_body, self._inertias, omega_body))
        gravity = -float(masses @ (self._com_B @ self.robot.array("gravity.vector")))
        spring = 0.0
        if self.drive == "spring":
            spring = 0.5 * self.spring_stiffness * float(
                ((self._crank_angle - self._crank_home) ** 2).sum())
        return kinetic, gravity, spring

    def _platform_state(self) -> tuple[list, list]:
        """Platform pose y and twist (origin velocity, angular velocity in B), 6 each.

        Scalar arithmetic on the platform's 7 + 7 coordinates (cheaper than array calls).
        """
        x, y, z, p0, p1, p2, p3 = self._coords[0].tolist()
        vx, vy, vz, d0, d1, d2, d3 = self._rates[0].tolist()
        # ω = 2 G(p) ṗ with the coordinates as they are (as for every body)
        wx = 2.0 * (-p1 * d0 + p0 * d1 - p3 * d2 + p2 * d3)
        wy = 2.0 * (-p2 * d0 + p3 * d1 + p0 * d2 - p1 * d3)
        wz = 2.0 * (-p3 * d0 - p2 * d1 + p1 * d2 + p0 * d3)
        scale = 1.0 / (p0 * p0 + p1 * p1 + p2 * p2 + p3 * p3)
        r00 = (p0 * p0 + p1 * p1 - p2 * p2 - p3 * p3) * scale
        r10 = 2.0 * (p1 * p2 + p0 * p3) * scale
        r20 = 2.0 * (p1 * p3 - p0 * p2) * scale
        r01 = 2.0 * (p1 * p2 - p0 * p3) * scale
        r11 = (p0 * p0 - p1 * p1 + p2 * p2 - p3 * p3) * scale
        r21 = 2.0 * (p2 * p3 + p0 * p1) * scale
        r02 = 2.0 * (p1 * p3 + p0 * p2) * scale
        r12 = 2.0 * (p2 * p3 - p0 * p1) * scale
        r22 = (p0 * p0 - p1 * p1 - p2 * p2 + p3 * p3) * scale
        cx, cy, cz = self._platform_com_local
        ox = -(r00 * cx + r01 * cy + r02 * cz)      # R · (−COM): COM to the frame origin
        oy = -(r10 * cx + r11 * cy + r12 * cz)
        oz = -(r20 * cx + r21 * cy + r22 * cz)
        pose = [x + ox, y + oy, z + oz, math.atan2(r21, r22),
                math.asin(max(-1.0, min(1.0, -r20))), math.atan2(r10, r00)]
        twist = [vx + wy * oz - wz * oy, vy + wz * ox - wx * oz, vz + wx * oy - wy * ox,
                 wx, wy, wz]
        return pose, twist

    # ------------------------------------------------------------ drive and loads

    def _update_drives(self) -> None:
        if self.drive == "spring":
            return
        period_count = self.servo.pid_rate_hz * self.time_s
        while self._pid_count <= period_count + 1e-9:
            measured_ticks = self._present_ticks if self.encoder_quantisation \
                else mx64.joint_to_ticks(self._crank_angle, self.servo)
            self._pwm, self._pid_integral, self._pid_error = self._servo_bank.pid(
                self.inputs["dxl_goal_position"].tolist(), measured_ticks.tolist(),
                self._pid_integral, self._pid_error)
            self._pid_count += 1
            self._voltage = self._servo_bank.voltage(self._pwm)
        offsets, damping = self._servo_bank.linear_drive(self._voltage, self._crank_rate.tolist())
        mbs, damping_set = self._mbs, self._damping_set
        for leg, (drive, offset, coefficient) in enumerate(zip(self._drives, offsets, damping)):
            mbs.SetObjectParameter(drive, "torque", -offset)
            if coefficient != damping_set[leg]:   # changes only at saturation and stiction
                mbs.SetObjectParameter(drive, "damping", coefficient)
                damping_set[leg] = coefficient
        self._drive_offset, self._drive_damping = offsets, damping

    def _external_loads(self) -> tuple[np.ndarray, np.ndarray]:
        """Force and torque (13, 3) about each COM from the scenario wrench and the obstacle.

        Also keeps the point of the scenario force and the contact (body, point, force)
        for the outputs.
        """
        force = np.zeros((N_BODIES, 3))
        torque = np.zeros((N_BODIES, 3))
        body = int(self.inputs["ext_body"][0])
        point_B = np.zeros(3)
        if body != BODY_NONE:
            point_B = self.body_point_B(body - 1, self.inputs["ext_point"])
            moment = self.inputs["ext_torque"] + cross3(
                point_B - self._com_B[body - 1], self.inputs["ext_force"])
            if body >= BODY_FIRST_ROD:   # the rod's spin is idle: drop the axial moment
                axis = self._rot_B[body - 1][:, 0]
                moment = moment - (moment @ axis) * axis
            force[body - 1] += self.inputs["ext_force"]
            torque[body - 1] += moment
        contacts = []
        if self.obstacle.kind != "none":
            probes = self._points_B("probes")
            owners = self._point_sets["probes"][0]
            depth, normal = self.obstacle.penetration(probes)
            for index in np.flatnonzero(depth > 0.0):
                owner = owners[index]
                velocity = self._com_velocity_B[owner] + cross3(
                    self._omega_B[owner], probes[index] - self._com_B[owner])
                magnitude = self.obstacle.stiffness_N_per_m * depth[index] \
                    - self.obstacle.damping_Ns_per_m * (velocity @ normal[index])
                if magnitude > 0.0:
                    contacts.append((owner + 1, probes[index], magnitude * normal[index]))
                    force[owner] += contacts[-1][2]
                    torque[owner] += cross3(probes[index] - self._com_B[owner], contacts[-1][2])
        self._contacts = contacts
        self._ext_point_B = point_B
        return force, torque

    def _apply_loads(self) -> None:
        if (self.inputs["ext_body"][0] == BODY_NONE and self.obstacle.kind == "none"
                and not self._applied_force.any() and not self._applied_torque.any()):
            return                     # nothing applied before, nothing to apply now
        force, torque = self._external_loads()
        for body in np.flatnonzero(np.any(force != self._applied_force, axis=1)):
            self._mbs.SetLoadParameter(self._forces[body], "loadVector", force[body].tolist())
        for body in np.flatnonzero(np.any(torque != self._applied_torque, axis=1)):
            self._mbs.SetLoadParameter(self._torques[body], "loadVector", torque[body].tolist())
        self._applied_force, self._applied_torque = force, torque

    # ------------------------------------------------------------ stepping

    def do_step(self, t: float, h: float) -> None:
        """Advance from ``t`` to ``t + h`` in ``substeps`` Exudyn steps.

        Raises
        ------
        PlantError
            ``setup`` was not called, t does not continue the plant's time, h is not positive,
            or the solver fails (the message says which).
        """
        if self._mbs is None:
            raise PlantError("do_step: setup(start_pose) must be called first")
        if not h > 0.0:
            raise PlantError(f"do_step: step size must be positive, got {h}")
        if abs(t - self.time_s) > 1e-9 * max(1.0, abs(t)):
            raise PlantError(f"do_step: t = {t} does not continue the plant's time {self.time_s}")
        substep = h / self.substeps
        start = t
        for k in range(self.substeps):
            self.time_s = start + k * substep
            self._update_drives()
            self._apply_loads()
            self._solve(self.time_s, substep)
            self._read_state()
        self.time_s = start + h
        self._new_state()

    def advance(self, duration_s: float, step_s: float) -> None:
        """``do_step`` repeatedly, ``round(duration_s / step_s)`` steps of ``step_s``."""
        start = self.time_s
        for k in range(int(round(duration_s / step_s))):
            self.do_step(start + k * step_s, step_s)

    def solve_standalone(self, goal_ticks: np.ndarray, step_s: float) -> None:
        """Run a whole goal sequence in ONE Exudyn ``SolveDynamic`` call (benchmark reference).

        The same model, drives and loads as :meth:`do_step` with one substep, but the
        servo update runs in Exudyn's pre-step user function instead of between calls.
        Only the final state is kept (outputs are updated at the end).

        Parameters
        ----------
        goal_ticks : ndarray, shape (n_steps, 6)
            Goal position registers for each step.
        step_s : float
            Exudyn step size.
        """
        if self._mbs is None:
            raise PlantError("solve_standalone: setup(start_pose) must be called first")
        goal_ticks = np.asarray(goal_ticks)
        start = self.time_s
        self._restart_from_present_state()

        def pre_step(mbs, end_time):
            index = min(int(round((end_time - start) / step_s)) - 1, len(goal_ticks) - 1)
            self.time_s = start + index * step_s
            self._read_state()
            self.inputs["dxl_goal_position"][:] = goal_ticks[index]
            self._update_drives()
            self._apply_loads()
            return True

        settings = self._settings
        settings.timeIntegration.startTime = start
        settings.timeIntegration.endTime = start + len(goal_ticks) * step_s
        settings.timeIntegration.numberOfSteps = len(goal_ticks)
        self._mbs.SetPreStepUserFunction(pre_step)
        self._mbs.SolveDynamic(settings, solverType=exu.DynamicSolverType.GeneralizedAlpha)
        self.time_s = start + len(goal_ticks) * step_s
        self._restart_from_present_state()
        self._read_state()
        self._new_state()

    def _solve(self, t: float, h: float) -> None:
        """One Exudyn step from t to t + h (see :class:`_Stepper`)."""
        if self._stepper is not None and abs(h - self._stepper.step_s) > 1e-12 * h:
            self._restart_from_present_state()
        if self._stepper is None:
            self._stepper = _Stepper(self._mbs, self._settings, t, h)
        self._stepper.step(t)

    def _restart_from_present_state(self) -> None:
        """Drop the stepping solver; the next solve starts from the present state."""
        self.close()
        data = self._mbs.systemData
        initial = exu.ConfigurationType.Initial
        data.SetODE2Coordinates(data.GetODE2Coordinates(), configuration=initial)
        data.SetODE2Coordinates_t(data.GetODE2Coordinates_t(), configuration=initial)
        data.SetAECoordinates(data.GetAECoordinates(), configuration=initial)
        data.SetDataCoordinates(data.GetDataCoordinates(), configuration=initial)

    def close(self) -> None:
        """Release the stepping solver (the model stays; a later step re-initialises it)."""
        if self._stepper is not None:
            self._stepper = None
            self._mbs.SetPreStepUserFunction(0)

    # ------------------------------------------------------------ outputs

    @property
    def outputs(self) -> dict[str, np.ndarray]:
        """All outputs of the present state by base name, as new arrays."""
        return {base: self.output(base) for base in OUTPUTS}

    def output(self, base: str) -> np.ndarray:
        """One output by base name (e.g. ``"pose"``) as a new array (int64 for registers)."""
        return np.array(self.output_values(base), dtype=_OUTPUT_DTYPES[base])

    def output_values(self, base: str) -> list:
        """One output by base name as a list of Python numbers, computing only its group.

        Outputs are computed lazily: a step only marks them stale, and a master reads a
        few of them. The list is the plant's own (do not modify); the next step replaces it.
        """
        group = OUTPUT_GROUP_OF[base]
        if group in self._stale:
            self._refresh(group)
        return self._values[base]

    def _refresh(self, group: str) -> None:
        """Compute one output group from the present state."""
        self._stale.discard(group)
        self._refreshers[group]()

    def _new_state(self) -> None:
        """A new output state (after setup or a step): every output group is stale.

        With current-sense noise on, this state's noise is drawn here, one value per servo,
        whether or not the registers are read: the sequence depends only on the seed and
        the number of steps.
        """
        self._stale = set(_OUTPUT_GROUPS)
        self._servo_values = None
        if self.current_noise_A > 0.0:
            self._current_noise_sample_A = self._noise_rng.normal(
                0.0, self.current_noise_A, N_LEGS).tolist()

    def _servo_state(self) -> tuple[list, list]:
        """Crank rates (rad/s) and joint-side motor currents (A) of the present state, as
        lists, computed once per state (the registers and the torques share them)."""
        if self._servo_values is None:
            rate = self._crank_rate.tolist()
            current = self._servo_bank.current(self._voltage, rate) if self.drive == "servo" \
                else [0.0] * N_LEGS
            self._servo_values = rate, current
        return self._servo_values

    def _register_outputs(self) -> None:
        """The servo registers: present position, speed, load and current."""
        values = self._values
        rate, current = self._servo_state()
        values["dxl_present_position"] = self._present_ticks.tolist()
        sensed = current if self.current_noise_A == 0.0 else [   # noise before quantisation
            i + noise for i, noise in zip(current, self._current_noise_sample_A)]
        (values["dxl_present_speed"], values["dxl_present_load"],
         values["dxl_current"]) = self._servo_bank.status_registers(rate, current, sensed)

    def _platform_outputs(self) -> None:
        self._values["pose"], self._values["twist"] = self._platform_state()

    def _torque_outputs(self) -> None:
        """Crank angles, true shaft torques and current-derived motor torques."""
        values = self._values
        rate, current = self._servo_state()
        values["joint_angle"] = self._crank_angle.tolist()
        reflected = self._shaft_rotor_inertia_kgm2
        acceleration = self._crank_acceleration().tolist()
        if self.drive == "servo":            # the connector's torque a − d·ω, less J·θ̈
            values["joint_torque"] = [offset - damping * w - reflected * a for
                                      offset, damping, w, a in zip(
                                          self._drive_offset, self._drive_damping, rate,
                                          acceleration)]
        else:
            connector_torque = (self.spring_stiffness * (self._crank_home - self._crank_angle)
                                - self.spring_damping * self._crank_rate).tolist()
            values["joint_torque"] = [torque - reflected * a
                                      for torque, a in zip(connector_torque, acceleration)]
        torque_per_current = self._torque_per_current_Nm_per_A
        values["motor_torque"] = [torque_per_current * i for i in current]

    def _load_outputs(self) -> None:
        """The scenario wrench as applied and the obstacle's contact force and point."""
        values = self._values
        if self._contacts:
            values["contact_force"] = sum((f for _, _, f in self._contacts), np.zeros(3)).tolist()
            values["contact_point"] = np.average(
                [p for _, p, _ in self._contacts], axis=0,
                weights=[np.linalg.norm(f) for _, _, f in self._contacts]).tolist()
        else:
            values["contact_force"] = values["contact_point"] = [0.0, 0.0, 0.0]
        values["applied_wrench"] = self.inputs["ext_force"].tolist() \
            + self.inputs["ext_torque"].tolist()

    def _true_wrench_output(self) -> None:
        self._values["true_wrench"] = self._true_wrench(
            np.array(self.output_values("pose"))).tolist()

    def _constraint_error_output(self) -> None:
        self._values["constraint_error"] = [self._constraint_error()]

    def _true_wrench(self, pose: np.ndarray) -> np.ndarray:
        """Scenario wrench plus contact force, projected on the platform."""
        loads = []
        body = int(self.inputs["ext_body"][0])
        if body != BODY_NONE and (self.inputs["ext_force"].any() or self.inputs["ext_torque"].any()):
            loads.append((body, self._ext_point_B, self.inputs["ext_force"], self.inputs["ext_torque"]))
        loads += [(body, point, force, np.zeros(3)) for body, point, force in self._contacts]
        if not loads:
            return np.zeros(6)
        g_u = crank_rate_rows(self.robot, pose, crank_angles(self.robot, pose))
        tips = self._points_B("tips")
        return sum(projected_wrench(self.robot, pose, g_u, b, p, f, m, tips) for b, p, f, m in loads)

    def _constraint_error(self) -> float:
        """Largest joint position mismatch (m) over the 6 revolute and 12 spherical joints."""
        side_b = np.concatenate([self.robot.base_points_B, self._points_B("joints_b")])
        return float(np.sqrt(((self._points_B("joints_a") - side_b) ** 2).sum(axis=1).max()))

    # ------------------------------------------------------------ get / set

    @staticmethod
    @functools.lru_cache(maxsize=None)
    def _lookup(name: str, inputs_only: bool) -> tuple[str, slice]:
        """(base name, slice) of an FMI variable name; raises PlantError for unknown names."""
        table = INPUTS if inputs_only else {**INPUTS, **OUTPUTS}
        match = _INDEXED.match(name)
        base, index = (match.group(1), int(match.group(2))) if match else (name, None)
        if base not in table:
            raise PlantError(f"{name}: no such plant {'input' if inputs_only else 'variable'}")
        size = table[base][0]
        if index is None:
            return base, slice(0, size)
        if not 1 <= index <= size:
            raise PlantError(f"{name}: index out of range 1..{size}")
        return base, slice(index - 1, index)

    def get(self, name: str) -> float | int | np.ndarray:
        """An output or input by FMI name: ``"pose[3]"`` (scalar) or ``"pose"`` (array)."""
        base, where = self._lookup(name, False)
        if base in OUTPUTS:
            values, spec = self.output(base)[where], OUTPUTS
        else:
            values, spec = self.inputs[base][where], INPUTS
        if "[" in name or spec[base][0] == 1:
            return values[0].item()
        return values.copy()

    def set(self, name: str, value) -> None:
        """Set an input by FMI name (scalar for ``"ext_force[2]"``, array for ``"ext_force"``).

        Raises
        ------
        PlantError
            Unknown name, wrong size, NaN or infinite value, goal ticks outside 0..4095 or
            not whole, ``ext_body`` outside 0..13.
        """
        base, where = self._lookup(name, True)
        if type(value) is list:          # e.g. the FMU's staged inputs: no array round trip
            values = [float(v) for v in value]
        elif isinstance(value, np.ndarray):
            values = np.asarray(value, dtype=float).ravel().tolist()
        else:
            values = [float(v) for v in np.ravel(value)] if np.ndim(value) else [float(value)]
        if len(values) != where.stop - where.start:
            raise PlantError(f"{name}: expected {where.stop - where.start} values, got {len(values)}")
        if not all(map(math.isfinite, values)):
            raise PlantError(f"{name}: must be finite, got {value!r}")
        if INPUTS[base][1] and not all(map(float.is_integer, values)):
            raise PlantError(f"{name}: must be whole numbers, got {value!r}")
        if base == "dxl_goal_position" and not 0 <= min(values) <= max(values) <= mx64.REGISTER_MAX:
            raise PlantError(f"{name}: goal position register must be in 0..4095, got {value!r}")
        if base == "ext_body" and not all(BODY_NONE <= v < BODY_FIRST_ROD + N_LEGS for v in values):
            raise PlantError(f"{name}: body index must be 0 (none), 1 (platform), 2..7 (cranks) "
                             f"or 8..13 (rods), got {value!r}")
        if base != "dxl_goal_position":
            for group in _INPUT_READING_GROUPS:   # the present outputs keep the inputs they saw
                if group in self._stale:
                    self._refresh(group)
        self.inputs[base][where] = values
