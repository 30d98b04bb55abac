"""The impedance loop per task-space axis: M, D, K on the closed servo loop, sampled, delayed.

Position-based impedance, as ``controller/src/cascade.c`` runs it each control period h:

1. measure (bus): pose y_k, and the currents, which carry the real acceleration ÿ_k;
2. estimate ``w_k = G_u^T (u − τ_actual)`` with u evaluated at the acceleration α_{k−1} the
   impedance layer assumed: along an axis ``w_k = F + m (α_{k−1} − ÿ_k)``, m the axis'
   task-space inertia (robot and rotors, ``G_u^T M_a G_u``);
3. advance ``M ë + D ė + K e = w_k`` exactly over h (zero-order hold), command the pose
   ``c_k = e_{k+1}`` and set ``α_k = (w_k − D ė_{k+1} − K e_{k+1}) / M``;
4. the command reaches the servos after the bus delay; their closed loop (``servo_loop``,
   at ``pid_rate_hz``, with the load inertia the motors see for motion along the axis)
   moves the axis.

In z (period h), with ``E(z) = z (zI − Φ)^{-1} Γ`` the filter's outputs for e and ė, and
``(P_y, P_a)`` the servo path from command to position and acceleration::

    w = F + m (z^{-1} A(z) − P_a(z) C(z)) w,   y = P_y(z) C(z) w,
    C = z F_e,   A = (1 − D z F_ė − K z F_e) / M.

With a perfect servo (P_y = 1, P_a = s² of the command) the loop reduces to the designed
impedance. Viscous friction's share of the estimate (``G_u^T b_v G_u``, about 1 % of D) and
the Coulomb friction are left out.

The servo path: the discrete closed servo loop with the bus delay as whole servo samples in
front, lifted to the controller period (input held over h, outputs sampled every h: ``A^n``,
``Σ A^k B``), exact for the sampled loop.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import control as ct
import numpy as np

from cosim.analysis import AnalysisError
from cosim.analysis.margins import is_stable, loop_margins, pole_near, with_delay
from models.mx64 import MotorConstants, ServoConstants
from cosim.analysis.inertia import task_axis_inertias
from models.params import RobotParams
from cosim.analysis.servo_loop import servo_closed_loop_with_acceleration

def measured_bus_cycle_s(robot: RobotParams) -> float:
    """The bus cycle (goal write, reads) that DynamixelBus.fmu reports for ``[bus]``, s."""
    from cosim.bus_fmu import BusDriver          # loads the FMU: only here

    parameters = {"baud_rate": int(robot["bus.baud_rate_bps"]),
                  "return_delay": float(robot["bus.return_delay_s"]),
                  "read_mode": str(robot["bus.read_mode"]),
                  "control_period": float(robot["bus.control_period_s"])}
    with BusDriver(parameters) as bus:
        bus.step(float(robot["bus.control_period_s"]))
        return float(bus.get("cycle_time"))


@dataclass(frozen=True)
class BusDelays:
    """How late the controller's commands and measurements are, as the co-simulation runs.

    The bus publishes at communication points (docs/bus.md): goals written in cycle k reach
    ``dxl_goal_position`` at the end of the first bus step that ends after the SYNC_WRITE,
    readings taken at the cycle's start reach the controller at the end of the first step
    after the cycle time. With the bus stepping at the control period both are one period.

    Attributes
    ----------
    command_s : float
        Controller output to servo goal.
    measurement_periods : int
        Whole control periods between the servo state and the controller's use of it.
    cycle_s : float
        The bus FMU's ``cycle_time``.
    """

    command_s: float
    measurement_periods: int
    cycle_s: float


def bus_delays(robot: RobotParams) -> BusDelays:
    """The delays of :class:`BusDelays` for a bus stepping at ``bus.control_period_s``."""
    period_s = float(robot["bus.control_period_s"])
    cycle_s = measured_bus_cycle_s(robot)
    return BusDelays(command_s=period_s,
                     measurement_periods=max(1, math.ceil(cycle_s / period_s - 1e-9)),
                     cycle_s=cycle_s)


@dataclass(frozen=True)
class AxisImpedance:
    """One task-space axis: desired impedance and the robot inertia seen along it.

    Attributes
    ----------
    mass, damping, stiffness : float
        M, D, K of the axis (kg, N s/m, N/m or kg m², N m s/rad, N m/rad).
    task_inertia : float
        m, the robot's task-space inertia along the axis including rotors.
    servo_load_inertia_kgm2 : float
        Load inertia one motor sees when the platform moves along the axis (rotor excluded).
    joint_per_axis : float
        g, the equivalent servo's angle per unit of axis motion for a force along the axis:
        a force F loads it with F/g and its angle q is ``g y`` (``task_axis_inertias``).
    """

    mass: float
    damping: float
    stiffness: float
    task_inertia: float
    servo_load_inertia_kgm2: float
    joint_per_axis: float


def axis_impedances(robot: RobotParams, pose: np.ndarray) -> list[AxisImpedance]:
    """The six axes at a pose, M, D, K from ``[controller.impedance]``."""
    task_inertia, load, joint_per_axis = task_axis_inertias(robot, pose)
    mass, damping, stiffness = (robot.array(f"controller.impedance.{key}")
                                for key in ("mass", "damping", "stiffness"))
    return [AxisImpedance(float(mass[j]), float(damping[j]), float(stiffness[j]),
                          float(task_inertia[j]), float(load[j]), float(joint_per_axis[j]))
            for j in range(6)]


def lift(sys: ct.LTI, factor: int) -> ct.StateSpace:
    """A discrete system with its input held for ``factor`` samples, sampled every ``factor``."""
    if int(factor) != factor or factor < 1:
        raise AnalysisError(f"lift: factor must be a positive integer, got {factor!r}")
    ss = ct.ss(sys)
    a_power = np.eye(ss.nstates)
    b_sum = np.zeros_like(ss.B)
    for _ in range(int(factor)):
        b_sum = b_sum + a_power @ ss.B
        a_power = a_power @ ss.A
    return ct.ss(a_power, b_sum, ss.C, ss.D, ss.dt * factor)


def servo_as_seen_by_axis(motor: MotorConstants, servo: ServoConstants,
                          axis: AxisImpedance, delay_s: float, period_s: float) -> ct.StateSpace:
    """Servo path of one axis at the controller period: ``[c, F]`` to ``[y, ÿ]``.

    c is the commanded axis deviation, F the applied force along the axis; y and ÿ the
    reached deviation and acceleration (axis units). The command passes the bus delay.
    """
    factor = period_s / servo.pid_period_s
    if abs(factor - round(factor)) > 1e-9:
        raise AnalysisError(f"controller period {period_s} s is not a whole number of servo "
                            f"periods ({servo.pid_period_s} s)")
    if not delay_s > 0.0:
        raise AnalysisError(f"delay_s must be positive (a command reaches the servos at the "
                            f"next servo sample at the earliest), got {delay_s}")
    closed = servo_closed_loop_with_acceleration(motor, servo, axis.servo_load_inertia_kgm2)
    command_delay = ct.append(with_delay(ct.ss([], [], [], [[1.0]], servo.pid_period_s),
                                         delay_s), ct.ss([], [], [], [[1.0]], servo.pid_period_s))
    ticks_per_axis = axis.joint_per_axis * servo.ticks_per_rad
    scale_in = np.diag([ticks_per_axis, 1.0 / axis.joint_per_axis])
    scale_out = np.eye(2) / ticks_per_axis
    return lift(scale_out * closed * command_delay * scale_in, int(round(factor)))


def impedance_filter(axis: AxisImpedance, period_s: float) -> ct.StateSpace:
    """The impedance layer: wrench w_k to ``[c_k, α_k]`` (commanded ``e_{k+1}`` and assumed ë).

    ``x_{k+1} = Φ x_k + Γ w_k`` (exact, zero-order hold), ``c_k = e_{k+1}``,
    ``α_k = (w_k − D ė_{k+1} − K e_{k+1}) / M``.
    """
    continuous = ct.ss([[0.0, 1.0], [-axis.stiffness / axis.mass, -axis.damping / axis.mass]],
                       [[0.0], [1.0 / axis.mass]], np.eye(2), np.zeros((2, 1)))
    discrete = ct.c2d(continuous, period_s, "zoh")
    phi, gamma = discrete.A, discrete.B
    after = np.vstack([np.array([[1.0, 0.0]]),
                       -np.array([[axis.stiffness, axis.damping]]) / axis.mass])
    feedthrough = np.array([[0.0], [1.0 / axis.mass]])
    return ct.ss(phi, gamma, after @ phi, after @ gamma + feedthrough, period_s)


def _periods_late(count: int, period_s: float) -> ct.StateSpace:
    return ct.ss(ct.tf([1.0], [1.0] + [0.0] * count, period_s))


def estimator_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                   command_delay_s: float, measurement_periods: int,
                   period_s: float) -> ct.LTI:
    """Loop transfer ``L = −m (z^{-1} A − z^{-d} P_ac C)`` of the wrench estimate.

    d is ``measurement_periods``; the estimate is ``w = z^{-d} (1 − m P_aF) F / (1 + L)``.
    """
    servo_path = servo_as_seen_by_axis(motor, servo, axis, command_delay_s, period_s)
    layer = impedance_filter(axis, period_s)          # one copy: w -> [c, α]
    per_output = ct.append(_periods_late(measurement_periods, period_s) * servo_path[1, 0],
                           _periods_late(1, period_s))
    combine = ct.ss([], [], [], [[axis.task_inertia, -axis.task_inertia]], period_s)
    return combine * per_output * layer


def estimator_closed_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                          command_delay_s: float, measurement_periods: int,
                          period_s: float) -> ct.StateSpace:
    """``1 / (1 + L)``: its poles are the loop's own (no duplicated filter modes)."""
    unit = ct.ss([], [], [], [[1.0]], period_s)
    return ct.feedback(unit, estimator_loop(motor, servo, axis, command_delay_s,
                                            measurement_periods, period_s))


def impedance_closed_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                          command_delay_s: float, measurement_periods: int,
                          period_s: float) -> ct.StateSpace:
    """Applied force to platform deviation ``y/F`` of one axis (discrete, period h).

    ``y/F = P_yc C z^{-d} (1 − m P_aF) / (1 + L) + P_yF``: through the estimate and the
    impedance layer, plus the servos' own compliance to the force.
    """
    servo_path = servo_as_seen_by_axis(motor, servo, axis, command_delay_s, period_s)
    layer = impedance_filter(axis, period_s)
    unit = ct.ss([], [], [], [[1.0]], period_s)
    wrench_per_force = (estimator_closed_loop(motor, servo, axis, command_delay_s,
                                              measurement_periods, period_s)
                        * _periods_late(measurement_periods, period_s)
                        * (unit - axis.task_inertia * servo_path[1, 1]))
    return servo_path[0, 0] * layer[0, 0] * wrench_per_force + servo_path[0, 1]


def simulate_impedance_response(motor: MotorConstants, servo: ServoConstants,
                                axis: AxisImpedance, command_delay_s: float,
                                measurement_periods: int, period_s: float,
                                force: np.ndarray, engage_step: int) -> np.ndarray:
    """Axis deviation y_k under a force sequence, the impedance layer engaged from a step on.

    Before ``engage_step`` the controller holds its pose (the force monitor's stop: no
    wrench into the layer, assumed acceleration 0) and only the servos' compliance acts;
    from then on the loop of :func:`impedance_closed_loop` runs from rest. With
    ``engage_step = 0`` this is that system's forced response.
    """
    path = servo_as_seen_by_axis(motor, servo, axis, command_delay_s, period_s)
    layer = impedance_filter(axis, period_s)
    x_servo, x_layer = np.zeros(path.nstates), np.zeros(layer.nstates)
    assumed_acc, command = 0.0, 0.0
    measured = np.zeros(measurement_periods)      # F − m ÿ of the last d periods, oldest first
    deviation = np.empty(len(force))
    for k, force_k in enumerate(np.asarray(force, dtype=float)):
        reached, acc = path.C @ x_servo + path.D[:, 1] * force_k   # D[:, 0] = 0: bus delay
        deviation[k] = reached
        oldest, measured = measured[0], np.append(measured[1:], force_k - axis.task_inertia * acc)
        if k >= engage_step:
            wrench = oldest + axis.task_inertia * assumed_acc
            command, assumed_acc = layer.C @ x_layer + layer.D[:, 0] * wrench
            x_layer = layer.A @ x_layer + layer.B[:, 0] * wrench
        x_servo = path.A @ x_servo + path.B @ np.array([command, force_k])
    return deviation


def impedance_delay_limit_s(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                            measurement_periods: int, period_s: float,
                            max_delay_s: float) -> float:
    """Largest command delay (whole servo samples, from one) with a stable loop.

    inf if the loop is stable for every delay up to ``max_delay_s``.

    Raises
    ------
    AnalysisError
        If the loop is unstable already at the shortest delay.
    """
    n_max = int(math.floor(max_delay_s / servo.pid_period_s + 1e-9))
    for n in range(1, n_max + 1):
        loop = impedance_closed_loop(motor, servo, axis, n * servo.pid_period_s,
                                     measurement_periods, period_s)
        if not is_stable(loop):
            if n == 1:
                raise AnalysisError("impedance loop is unstable already at the shortest "
                                    "command delay (one servo sample)")
            return (n - 1) * servo.pid_period_s
    return math.inf


def design_impedance(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                     command_delay_s: float, measurement_periods: int, period_s: float,
                     gain_margin_target: float,
                     mass_factors: np.ndarray = np.arange(1.0, 6.01, 0.25),
                     damping_ratios: np.ndarray = np.arange(1.0, 2.001, 0.05)
                     ) -> AxisImpedance:
    """The smallest desired mass, then the smallest damping, that make the loop behave.

    K is kept (the static compliance is the user's choice). For each mass (a factor on the
    axis' M, smallest first) the design damping ratio ``D / (2 √(K M))`` is raised from 1
    until the closed loop's impedance mode (the pole nearest ``√(K/M)``) is critically
    damped or better, as the paper requires; the first mass whose loop then has
    ``gain_margin_target`` is returned. The estimator's loop gain at high frequency is
    about m / M (the real acceleration no longer follows the assumed one), so M must
    exceed the robot's own task inertia m by the margin.

    Raises
    ------
    AnalysisError
        If no mass and damping in the grids meet both requirements.
    """
    for factor in mass_factors:
        mass = axis.mass * float(factor)
        for zeta in damping_ratios:
            candidate = dataclasses.replace(
                axis, mass=mass, damping=float(zeta) * 2.0 * math.sqrt(axis.stiffness * mass))
            loop_closed = estimator_closed_loop(motor, servo, candidate, command_delay_s,
                                                measurement_periods, period_s)
            if not is_stable(loop_closed):
                break
            mode_damping, _ = pole_near(loop_closed, math.sqrt(axis.stiffness / mass))
            if mode_damping >= 1.0 - 1e-6:
                break
        else:
            continue
        if not is_stable(loop_closed):
            continue
        loop = estimator_loop(motor, servo, candidate, command_delay_s, measurement_periods,
                              period_s)
        if loop_margins(loop).gain_margin >= gain_margin_target:
            return candidate
    raise AnalysisError(f"design_impedance: no mass up to {mass_factors[-1]} x {axis.mass} "
                        f"and damping ratio up to {damping_ratios[-1]} give a critically "
                        f"damped impedance mode with a gain margin of {gain_margin_target}")
