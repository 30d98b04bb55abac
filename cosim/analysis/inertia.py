"""The robot's inertia as the motors see it, from the controller core's inverse dynamics.

At zero rate ``u(y, 0, ÿ) − u(y, 0, 0) = G_u^{-T} G^T M G ÿ`` (``expected_torques`` is
``G_u^{-T} G^T τ_ID``), so its columns for unit ``ÿ`` give ``G_u^{-T} M_y``; with
``ÿ = G_u^{-1} q̈_a`` the actuator-space inertia is ``M_a = G_u^{-T} M_y G_u^{-1}``. Its
diagonal entry i is the inertia motor i drives when the other motors hold still. The core is
built without the rotor so that ``M_a`` is the load only (the servo loop adds N² J_rotor).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.core import ControllerCore
from models.params import RobotParams
from cosim.analysis.workspace import cylinder_samples

ACTUATED_ROWS = slice(6, 24, 3)     # crank angles in q (docs/conventions.md)


def actuator_inertia_kgm2(core: ControllerCore, pose: np.ndarray) -> np.ndarray:
    """Actuator-space inertia matrix M_a (6, 6), kg·m², at a pose (rest)."""
    zero = np.zeros(6)
    G, _ = core.loop_jacobian(pose, zero)
    g_u = G[ACTUATED_ROWS]
    at_rest, _ = core.expected_torques(pose, zero, zero)
    torque_per_acc = np.column_stack([core.expected_torques(pose, zero, unit)[0] - at_rest
                                      for unit in np.eye(6)])          # G_u^{-T} M_y
    inertia = np.linalg.solve(g_u.T, torque_per_acc.T).T               # (G_u^{-T} M_y) G_u^{-1}
    return 0.5 * (inertia + inertia.T)


@dataclass(frozen=True)
class LoadInertiaRange:
    """Largest and smallest diagonal of M_a over the workspace cylinder.

    Attributes
    ----------
    largest_kgm2, smallest_kgm2 : float
        Extreme load inertias one motor sees (rotor not included).
    worst_pose, lightest_pose : ndarray, shape (6,)
        Poses where they occur.
    worst_leg : int
        0-based leg of the largest entry.
    """

    largest_kgm2: float
    smallest_kgm2: float
    worst_pose: np.ndarray
    lightest_pose: np.ndarray
    worst_leg: int


def load_inertia_range(robot: RobotParams, n_rings: int = 3, n_heights: int = 5
                       ) -> LoadInertiaRange:
    """Scan the workspace cylinder (zero orientation) for the extreme load inertias."""
    core = ControllerCore(robot, include_rotor_inertia=False)
    points = cylinder_samples(robot.home_pose[:3], robot["workspace.cylinder_diameter"],
                              robot["workspace.cylinder_height"], n_rings, n_heights)
    poses = np.column_stack([points, np.zeros((len(points), 3))])
    diagonals = np.array([np.diag(actuator_inertia_kgm2(core, pose)) for pose in poses])
    worst_index, worst_leg = np.unravel_index(np.argmax(diagonals), diagonals.shape)
    lightest_index = np.unravel_index(np.argmin(diagonals), diagonals.shape)[0]
    return LoadInertiaRange(largest_kgm2=float(diagonals.max()),
                            smallest_kgm2=float(diagonals.min()),
                            worst_pose=poses[worst_index], lightest_pose=poses[lightest_index],
                            worst_leg=int(worst_leg))


def task_axis_inertias(robot: RobotParams, pose: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What the servos see of each task-space axis at a pose.

    Returns
    -------
    task_inertia : ndarray, shape (6,)
        m_j = ``(G_u^T M_a G_u)_jj``, robot and rotors (kg or kg·m²).
    load_inertia_kgm2 : ndarray, shape (6,)
        ``(G_u^T M_a,load G_u)_jj / (G_u^T G_u)_jj``: the load inertia per motor for motion
        along the axis (rotor excluded).
    joint_per_axis : ndarray, shape (6,)
        ``g_j = 1 / √[(G_u^T G_u)^{-1}]_jj``: servos of stiffness k give the axis the
        stiffness ``g_j² k`` against a force along it (``(G_u^T G_u)^{-1} / k`` is the
        servos' compliance in task space; the other axes deflect freely).
    crank_rate_metric : ndarray, shape (6,)
        ``(G_u^T G_u)_jj``, the sum over the motors of (crank rate per axis rate)²: motors
        with viscous friction b_v (N·m·s/rad each) resist motion along the axis with
        ``b_v (G_u^T G_u)_jj`` (N·s/m or N·m·s/rad).
    """
    load_core = ControllerCore(robot, include_rotor_inertia=False)
    full_core = ControllerCore(robot, include_rotor_inertia=True)
    G, _ = load_core.loop_jacobian(pose, np.zeros(6))
    g_u = G[ACTUATED_ROWS]
    metric = g_u.T @ g_u
    task_inertia = np.diag(g_u.T @ actuator_inertia_kgm2(full_core, pose) @ g_u)
    load = np.diag(g_u.T @ actuator_inertia_kgm2(load_core, pose) @ g_u) / np.diag(metric)
    return (task_inertia, load, 1.0 / np.sqrt(np.diag(np.linalg.inv(metric))),
            np.diag(metric).copy())
