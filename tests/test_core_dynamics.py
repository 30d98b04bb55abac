"""Controller core inverse dynamics against physics that does not use RNEA: the power
balance u·q̇_a = d(T + V)/dt along smooth trajectories (body velocities from finite
differences of the independent forward chain), and static torques by virtual work."""
import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from controller.core import ControllerCore
from test_core_kinematics import leg_chain, platform_rotation

# 8th-order central first derivative on offsets 1..4
STENCIL = np.array([4.0 / 5.0, -1.0 / 5.0, 4.0 / 105.0, -1.0 / 280.0])
STEP_S = 1e-3


def derivative(samples):
    """First derivative at the middle of 9 equally spaced samples (axis 0), step STEP_S."""
    offsets = np.arange(1, 5)
    return np.tensordot(STENCIL, samples[4 + offsets] - samples[4 - offsets], axes=1) / STEP_S


def bodies(robot, q):
    """Every moving body as (mass, COM in B, rotation to B, inertia about COM in its frame)."""
    ixx, iyy, izz, ixy, ixz, iyz = robot["inertia.platform.inertia"]
    rotation_P = platform_rotation(q[:6])
    result = [(robot["inertia.platform.mass"],
               q[:3] + rotation_P @ robot.array("inertia.platform.com"), rotation_P,
               np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))]
    crank_inertia = np.diag(robot.array("inertia.crank.inertia"))
    rod_inertia = np.diag([robot["inertia.rod.inertia_axial"],
                           robot["inertia.rod.inertia_transverse"],
                           robot["inertia.rod.inertia_transverse"]])
    for leg in range(6):
        theta1, theta2, theta3 = q[6 + 3 * leg:9 + 3 * leg]
        tip, rod_end = leg_chain(robot, leg, (theta1, theta2, theta3))
        motor_frame = robot.motor_frames_B[leg]
        # crank frame: x along the crank, y the motor axis y_m (turns about -y_m by theta1)
        crank_frame = motor_frame @ Rotation.from_euler("y", -theta1).as_matrix()
        crank_com = (robot.base_points_B[leg]
                     + robot["inertia.crank.com_along"] * crank_frame[:, 0])
        # rod frame: U-joint outer frame, x along the rod
        rod_frame = motor_frame @ Rotation.from_euler(
            "YZ", [-(theta1 + theta2), theta3]).as_matrix()
        rod_com = tip + (robot["inertia.rod.com_along"] / robot["geometry.rod_length"]
                         * (rod_end - tip))
        result.append((robot["inertia.crank.mass"], crank_com, crank_frame, crank_inertia))
        result.append((robot["inertia.rod.mass"], rod_com, rod_frame, rod_inertia))
    return result


def potential_energy(robot, q):
    gravity = robot.array("gravity.vector")
    return sum(-mass * gravity @ com for mass, com, _, _ in bodies(robot, q))


def total_energy_rate(robot, core, q_grid):
    """d(T + V)/dt at the centre of a 17-sample grid of q(t), from body velocities."""
    rotor_inertia = robot["motor.rotor_inertia"] * robot["motor.gear_ratio"] ** 2
    states = [bodies(robot, q) for q in q_grid]
    energies = []
    for centre in range(4, 13):
        window = slice(centre - 4, centre + 5)
        energy = potential_energy(robot, q_grid[centre])
        crank_rates = derivative(q_grid[window, 6::3])
        energy += 0.5 * rotor_inertia * crank_rates @ crank_rates
        for body in range(len(states[0])):
            mass, _, rotation, inertia = states[centre][body]
            samples = range(centre - 4, centre + 5)
            velocity = derivative(np.array([states[k][body][1] for k in samples]))
            rotation_rate = derivative(np.array([states[k][body][2] for k in samples]))
            spin = rotation_rate @ rotation.T
            omega_B = np.array([spin[2, 1], spin[0, 2], spin[1, 0]])
            omega_body = rotation.T @ omega_B
            energy += 0.5 * mass * velocity @ velocity + 0.5 * omega_body @ inertia @ omega_body
        energies.append(energy)
    return derivative(np.array(energies))


def trajectory(t, amplitude, frequency, phase, home):
    """y(t) = home + A sin(ω t + φ) per axis, with its first two derivatives."""
    angle = frequency * t + phase
    return (home + amplitude * np.sin(angle), amplitude * frequency * np.cos(angle),
            -amplitude * frequency ** 2 * np.sin(angle))


def test_actuator_power_equals_energy_rate(robot, core):
    rng = np.random.default_rng(11)
    for _ in range(4):
        amplitude = np.concatenate([rng.uniform(0.005, 0.015, 3), rng.uniform(0.01, 0.03, 3)])
        frequency = rng.uniform(2.0, 6.0, 6)
        phase = rng.uniform(0.0, 2.0 * np.pi, 6)
        t0 = rng.uniform(0.0, 2.0)
        times = t0 + STEP_S * np.arange(-8, 9)
        q_grid = np.array([core.ik(trajectory(t, amplitude, frequency, phase,
                                              robot.home_pose)[0]) for t in times])
        pose, pose_rate, pose_acc = trajectory(t0, amplitude, frequency, phase, robot.home_pose)
        u, _ = core.expected_torques(pose, pose_rate, pose_acc)
        crank_rates = derivative(q_grid[4:13, 6::3])
        power = u @ crank_rates
        power_scale = np.abs(u * crank_rates).sum()
        assert power_scale > 0.05
        assert abs(total_energy_rate(robot, core, q_grid) - power) < 1e-8 * power_scale


def virtual_work_terms(robot, core, pose, step=1e-6):
    """∂V/∂y (6) and ∂θ1/∂y (6, 6) at the pose by central differences of IK and V."""
    potential_gradient = np.empty(6)
    crank_jacobian = np.empty((6, 6))
    for j in range(6):
        delta = np.zeros(6)
        delta[j] = step
        q_ahead, q_behind = core.ik(pose + delta), core.ik(pose - delta)
        potential_gradient[j] = (potential_energy(robot, q_ahead)
                                 - potential_energy(robot, q_behind)) / (2.0 * step)
        crank_jacobian[:, j] = (q_ahead[6::3] - q_behind[6::3]) / (2.0 * step)
    return potential_gradient, crank_jacobian


def test_static_torques_by_virtual_work(robot, core):
    rng = np.random.default_rng(12)
    for _ in range(5):
        pose = robot.home_pose + np.concatenate([rng.uniform(-0.02, 0.02, 3),
                                                 rng.uniform(-0.05, 0.05, 3)])
        potential_gradient, crank_jacobian = virtual_work_terms(robot, core, pose)
        u, _ = core.expected_torques(pose, np.zeros(6), np.zeros(6))
        # virtual work: u · δθ1 = δV for every δy
        assert_allclose(u, np.linalg.solve(crank_jacobian.T, potential_gradient), rtol=1e-7,
                        atol=1e-7 * np.abs(u).max())


def test_rnea_static_platform_weight(robot, core):
    q = core.ik(robot.home_pose)
    tau = core.rnea(q, np.zeros(24), np.zeros(24))
    weight = robot["inertia.platform.mass"] * robot.array("gravity.vector")
    assert_allclose(tau[:3], -weight, rtol=1e-14)


def test_rotor_inertia_adds_its_torque(robot):
    with_rotor, without_rotor = ControllerCore(robot), ControllerCore(robot, False)
    q = with_rotor.ik(robot.home_pose)
    qdd = np.zeros(24)
    qdd[6::3] = np.linspace(-2.0, 3.0, 6)
    difference = (with_rotor.rnea(q, np.zeros(24), qdd)
                  - without_rotor.rnea(q, np.zeros(24), qdd))
    expected = np.zeros(24)
    expected[6::3] = robot["motor.rotor_inertia"] * robot["motor.gear_ratio"] ** 2 * qdd[6::3]
    assert_allclose(difference, expected, rtol=1e-12, atol=1e-15)


def test_rnea_mass_matrix_is_symmetric_positive_definite(robot, core):
    # M e_k = ID(q, 0, e_k) - ID(q, 0, 0): a tree's mass matrix is symmetric positive definite
    q = core.ik(robot.home_pose + np.array([0.01, 0.02, -0.01, 0.04, -0.03, 0.05]))
    static = core.rnea(q, np.zeros(24), np.zeros(24))
    mass_matrix = np.column_stack([core.rnea(q, np.zeros(24), unit) - static
                                   for unit in np.eye(24)])
    assert_allclose(mass_matrix, mass_matrix.T, rtol=0, atol=1e-14 * np.abs(mass_matrix).max())
    assert np.linalg.eigvalsh(mass_matrix).min() > 0.0
    # the platform is its own chain: no inertial coupling to the legs in the tree
    assert_allclose(mass_matrix[:6, 6:], 0.0, rtol=0, atol=0)
