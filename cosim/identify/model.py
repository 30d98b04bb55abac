"""The identification model: the measured drive torques are linear in the parameters,

    k i = Y(y, ẏ, ÿ) θ + Σ_i [coulomb_i tanh(q̇_i / s) + viscous_i q̇_i − offset_i] e_i,

θ the inertial parameters of the controller's reduced model in a linear (barycentric) form,
shared by the six legs as the controller's model is: the platform's mass, first moment m c
and inertia about its origin; the crank's moment of inertia about its axis (rotor included)
and first moment; the rod's mass, first moment and transverse inertia about its crank-side
joint. Y's columns come from the controller core's own expected torques
(``ControllerCore.expected_torques``), differenced over each parameter: u is exactly linear
in θ, so the central difference is the column to rounding. Pure: no I/O.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.core import ControllerCore
from models.params import RobotParams, load_robot

# name, unit, scale of the central difference
INERTIAL = [
    ("platform_mass", "kg"), ("platform_first_moment_x", "kg m"),
    ("platform_first_moment_y", "kg m"), ("platform_first_moment_z", "kg m"),
    ("platform_inertia_xx", "kg m²"), ("platform_inertia_yy", "kg m²"),
    ("platform_inertia_zz", "kg m²"), ("platform_inertia_xy", "kg m²"),
    ("platform_inertia_xz", "kg m²"), ("platform_inertia_yz", "kg m²"),
    ("crank_axis_inertia", "kg m²"), ("crank_first_moment", "kg m"),
    ("rod_mass", "kg"), ("rod_first_moment", "kg m"), ("rod_joint_inertia", "kg m²"),
]
DRIVES = [(f"{kind}_{leg}", unit) for kind, unit in (("coulomb", "N m"),
                                                      ("viscous", "N m s/rad"),
                                                      ("offset", "N m"))
          for leg in range(1, 7)]
NAMES = [name for name, _ in INERTIAL + DRIVES]
UNITS = dict(INERTIAL + DRIVES)
N_INERTIAL = len(INERTIAL)


def _skew_inertia(first_moment: np.ndarray, mass: float) -> np.ndarray:
    """m (|c|² 1 − c cᵀ) for c = first_moment / m: the parallel-axis term."""
    c = first_moment / mass
    return mass * (c @ c * np.eye(3) - np.outer(c, c))


def _tensor(values) -> np.ndarray:
    xx, yy, zz, xy, xz, yz = values
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def inertial_parameters(robot: RobotParams) -> np.ndarray:
    """θ (15) of a robot's inertial keys."""
    m = robot["inertia.platform.mass"]
    h = m * robot.array("inertia.platform.com")
    inertia_origin = _tensor(robot["inertia.platform.inertia"]) + _skew_inertia(h, m)
    crank_m, crank_c = robot["inertia.crank.mass"], robot["inertia.crank.com_along"]
    rotor = robot["motor.rotor_inertia"] * robot["motor.gear_ratio"] ** 2
    crank_axis = robot.array("inertia.crank.inertia")[1] + crank_m * crank_c ** 2 + rotor
    rod_m, rod_c = robot["inertia.rod.mass"], robot["inertia.rod.com_along"]
    rod_joint = robot["inertia.rod.inertia_transverse"] + rod_m * rod_c ** 2
    return np.array([m, *h, inertia_origin[0, 0], inertia_origin[1, 1], inertia_origin[2, 2],
                     inertia_origin[0, 1], inertia_origin[0, 2], inertia_origin[1, 2],
                     crank_axis, crank_m * crank_c, rod_m, rod_m * rod_c, rod_joint])


def drive_parameters(robot: RobotParams) -> np.ndarray:
    """Coulomb (6), viscous (6) and offset (6) as the controller has them."""
    return np.concatenate([robot.array("controller.friction.coulomb"),
                           robot.array("controller.friction.viscous"),
                           -robot.array("controller.torque_offset")])


def robot_keys(theta: np.ndarray, nominal: RobotParams) -> dict:
    """The robot.toml keys of θ (15 inertial, then optionally the 18 drive parameters):
    COM and inertia about the COM from the first moments. Of the crank only combinations
    are in the model: its mass and own inertia stay the nominal robot's, and the moment of
    inertia about the axis beyond them is the rotor's (N² J_rotor, 96 % of it nominally)."""
    theta = np.asarray(theta, dtype=float)
    m, h = theta[0], theta[1:4]
    inertia_com = _tensor(theta[4:10]) - _skew_inertia(h, m)
    crank_m = nominal["inertia.crank.mass"]
    crank_c = theta[11] / crank_m
    crank_own = nominal.array("inertia.crank.inertia")[1]
    rotor = (theta[10] - crank_own - crank_m * crank_c ** 2) / nominal["motor.gear_ratio"] ** 2
    rod_m = theta[12]
    rod_c = theta[13] / rod_m
    keys = {
        "inertia.platform.mass": float(m),
        "inertia.platform.com": (h / m).tolist(),
        "inertia.platform.inertia": [inertia_com[0, 0], inertia_com[1, 1], inertia_com[2, 2],
                                     inertia_com[0, 1], inertia_com[0, 2], inertia_com[1, 2]],
        "inertia.crank.com_along": float(crank_c),
        "motor.rotor_inertia": float(rotor),
        "inertia.rod.mass": float(rod_m),
        "inertia.rod.com_along": float(rod_c),
        "inertia.rod.inertia_transverse": float(theta[14] - rod_m * rod_c ** 2),
    }
    if theta.size > N_INERTIAL:
        drives = theta[N_INERTIAL:]
        keys["controller.friction.coulomb"] = drives[0:6].tolist()
        keys["controller.friction.viscous"] = drives[6:12].tolist()
        keys["controller.torque_offset"] = (-drives[12:18]).tolist()
    keys["inertia.platform.inertia"] = [float(v) for v in keys["inertia.platform.inertia"]]
    return keys


def constrain_platform_inertia(theta: np.ndarray) -> tuple[np.ndarray, str | None]:
    """θ with the platform's inertia about its COM moved onto the triangle inequality's
    boundary if the fit put it beyond (the nearest tensor with the same principal axes:
    the excess λ3 − λ1 − λ2 shared out by thirds), and a note saying so (None if inside).
    A flat plate, as the nominal platform is, sits on that boundary, so a fit's error
    crosses it about every other time."""
    theta = np.asarray(theta, dtype=float).copy()
    m, h = theta[0], theta[1:4]
    if m <= 0.0:
        return theta, None
    inertia_com = _tensor(theta[4:10]) - _skew_inertia(h, m)
    principal, axes = np.linalg.eigh(inertia_com)
    excess = principal[2] - principal[0] - principal[1]
    if excess <= 0.0:
        return theta, None
    shift = excess / 3.0 * (1.0 + 1e-9) + 1e-15
    moved = principal + shift * np.array([1.0, 1.0, -1.0])
    inertia_origin = axes @ np.diag(moved) @ axes.T + _skew_inertia(h, m)
    theta[4:10] = [inertia_origin[0, 0], inertia_origin[1, 1], inertia_origin[2, 2],
                   inertia_origin[0, 1], inertia_origin[0, 2], inertia_origin[1, 2]]
    note = (f"the platform's principal moments {np.array2string(principal, precision=5)} kg m² "
            f"broke the triangle inequality by {excess:.3g} kg m²; moved onto it: "
            f"{np.array2string(moved, precision=5)} kg m²")
    return theta, note


def consistency(theta: np.ndarray, nominal: RobotParams) -> list[str]:
    """Physical-consistency problems of θ, one line each ([] when consistent): positive
    masses, the platform's inertia about its COM positive definite with the triangle
    inequalities, non-negative crank and rod inertias, COMs within their links, friction
    not negative."""
    keys = robot_keys(theta, nominal)
    problems = []
    if keys["inertia.platform.mass"] <= 0.0:
        problems.append(f"platform mass {keys['inertia.platform.mass']:.4g} kg is not positive")
    else:
        principal = np.linalg.eigvalsh(_tensor(keys["inertia.platform.inertia"]))
        if principal.min() <= 0.0:
            problems.append(f"platform inertia about its COM is not positive definite "
                            f"(principal moments {np.array2string(principal, precision=4)} kg m²)")
        elif 2.0 * principal.max() > principal.sum() * (1.0 + 1e-9):
            problems.append("platform inertia breaks the triangle inequality "
                            f"(principal moments {np.array2string(principal, precision=4)} kg m²)")
    if keys["motor.rotor_inertia"] < 0.0:
        problems.append(f"rotor inertia {keys['motor.rotor_inertia']:.4g} kg m² (the crank's "
                        "axis inertia beyond the crank's own) is negative")
    if not 0.0 <= keys["inertia.crank.com_along"] <= nominal["geometry.crank_length"]:
        problems.append(f"crank COM {keys['inertia.crank.com_along']:.4g} m is off the crank")
    if keys["inertia.rod.mass"] <= 0.0:
        problems.append(f"rod mass {keys['inertia.rod.mass']:.4g} kg is not positive")
    else:
        if keys["inertia.rod.inertia_transverse"] < 0.0:
            problems.append(f"rod inertia about its COM {keys['inertia.rod.inertia_transverse']:.4g}"
                            " kg m² is negative")
        if not 0.0 <= keys["inertia.rod.com_along"] <= nominal["geometry.rod_length"]:
            problems.append(f"rod COM {keys['inertia.rod.com_along']:.4g} m is off the rod")
    if theta.size > N_INERTIAL:
        for name, value in zip(NAMES[N_INERTIAL:N_INERTIAL + 12], theta[N_INERTIAL:N_INERTIAL + 12]):
            if value < 0.0:
                problems.append(f"{name} {value:.4g} is negative")
    return problems


@dataclass
class Samples:
    """Measured motion and torques, one row per sample: pose, rate, acceleration (N, 6),
    crank rates (N, 6) and the drive torques from the currents, k i (N, 6)."""

    pose: np.ndarray
    pose_rate: np.ndarray
    pose_acc: np.ndarray
    crank_rate: np.ndarray
    torque_Nm: np.ndarray


def _torques(robot: RobotParams, samples: Samples) -> np.ndarray:
    core = ControllerCore(robot)
    return np.array([core.expected_torques(y, yd, ydd)[0] for y, yd, ydd in
                     zip(samples.pose, samples.pose_rate, samples.pose_acc)])


def regressor(samples: Samples, nominal: RobotParams, speed_scale_rad_s: float) -> np.ndarray:
    """Y (6 N, 33): rows motor-major within each sample (sample 0 motor 1..6, sample 1 ...).
    Inertial columns by central differences over each parameter: u is affine in θ, so the
    difference is the column to rounding at any base point, and the base is the nominal
    robot with the platform's zz inertia 10 % lower, so that every step stays a physical
    robot (the nominal platform, a flat plate, sits on the triangle inequality's edge)."""
    theta_base = inertial_parameters(nominal)
    theta_base[NAMES.index("platform_inertia_zz")] *= 0.9
    own = _flat_overrides(nominal)
    n = len(samples.pose)
    columns = np.zeros((n * 6, len(NAMES)))
    for j in range(N_INERTIAL):
        step = max(0.01 * abs(theta_base[j]),
                   1e-4 * theta_base[0] * nominal["geometry.crank_length"])
        torques = []
        for signed in (step, -step):
            theta = theta_base.copy()
            theta[j] += signed
            torques.append(_torques(load_robot(overrides={**own, **robot_keys(theta, nominal)}),
                                    samples))
        columns[:, j] = ((torques[0] - torques[1]) / (2.0 * step)).reshape(-1)
    legs = np.arange(6)
    for sample in range(n):
        rows = sample * 6 + legs
        rate = samples.crank_rate[sample]
        columns[rows, N_INERTIAL + legs] = np.tanh(rate / speed_scale_rad_s)
        columns[rows, N_INERTIAL + 6 + legs] = rate
        columns[rows, N_INERTIAL + 12 + legs] = 1.0
    return columns


def _flat_overrides(robot: RobotParams) -> dict:
    """The robot's own values (so a robot read from another file keeps them)."""
    return {key: robot[key] for key in robot.values}


@dataclass
class Fit:
    theta: np.ndarray            # all 33 parameters (unidentifiable directions at nominal)
    rank: int                    # identifiable combinations
    condition: float             # of the column-scaled regressor over its identifiable part
    unidentified: list[str]      # parameters with a large share in the null space
    motor_std_Nm: np.ndarray     # residual std per motor (the WLS weights' inverse)


def weighted_least_squares(Y: np.ndarray, torque: np.ndarray, theta_nominal: np.ndarray,
                           rank_tolerance: float = 1e-6) -> Fit:
    """Two-step weighted least squares (Gautier): least squares, then each motor's rows
    weighted by the inverse of its residual's standard deviation. The base (identifiable)
    parameters are the combinations of the column-scaled regressor with singular values
    above `rank_tolerance` of the largest; along the rest θ stays at its nominal value (a
    Tikhonov term of weight `rank_tolerance` towards the nominal model, so the solution is
    the least deviation from it). The friction parameters are bounded below by 0 (bounded
    least squares), the physical constraint the unconstrained fit can break."""
    from scipy.optimize import lsq_linear

    scale = np.linalg.norm(Y, axis=0)
    scale[scale == 0.0] = 1.0
    Ys = Y / scale
    residual_nominal = torque - Y @ theta_nominal
    lower = np.full(Y.shape[1], -np.inf)
    friction = slice(N_INERTIAL, N_INERTIAL + 12)
    lower[friction] = (0.0 - theta_nominal[friction]) * scale[friction]
    weights = np.ones(6)
    for _ in range(2):
        w = np.tile(weights, len(torque) // 6)
        weighted = Ys * w[:, None]
        s = np.linalg.svd(weighted, compute_uv=False)
        regularised = np.vstack([weighted, rank_tolerance * s[0] * np.eye(Y.shape[1])])
        target = np.concatenate([residual_nominal * w, np.zeros(Y.shape[1])])
        delta_scaled = lsq_linear(regularised, target, bounds=(lower, np.inf),
                                  method="bvls").x
        theta = theta_nominal + delta_scaled / scale
        motor_std = (torque - Y @ theta).reshape(-1, 6).std(axis=0)
        weights = 1.0 / np.maximum(motor_std, 1e-12)
    _, s, Vt = np.linalg.svd(weighted, full_matrices=False)
    rank = int(np.sum(s > rank_tolerance * s[0]))
    null_share = np.sum(Vt[rank:] ** 2, axis=0) if rank < len(s) else np.zeros(Y.shape[1])
    unidentified = [NAMES[j] for j in np.flatnonzero(null_share > 0.5)]
    return Fit(theta=theta, rank=rank, condition=float(s[0] / s[rank - 1]),
               unidentified=unidentified, motor_std_Nm=motor_std)
