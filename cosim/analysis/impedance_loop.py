"""The impedance loop per task-space axis: M, D, K on the closed servo loop, sampled, delayed.

Position-based impedance, as ``controller/src/cascade.c`` runs it in COMPLIANT mode each
control period h:

1. measure (bus): the crank angles, rates and currents of the servo sample d periods ago;
   the currents carry the motor torque ``J q̈ + b_v q̇ − τ_load`` (real acceleration ÿ,
   viscous friction), ÿ as it was just before that sample's PID update;
2. estimate ``w = G_u^T (u − τ_actual)`` with u at zero pose acceleration: in COMPLIANT and
   RECOVERING the cascade sets the model acceleration to 0 (``wanted_pose``), not to the
   impedance layer's ë, so that u does not depend on last period's estimate. Along an axis
   the estimate is ``F − m ÿ − b ẏ``, m the axis' task-space inertia (robot and rotors,
   ``G_u^T M_a G_u``) and ``b = b_v (G_u^T G_u)_jj`` the motors' viscous friction along it;
3. the controller's first-order low-pass (``[controller.filter] current_time_constant`` T,
   on τ_actual and u alike, hence on w): ``w_k = (1 − a) w_{k−1} + a (F − m ÿ − b ẏ)_{k−d}``,
   ``a = 1 − e^{−h/T}`` (a = 1 with T = 0);
4. advance ``M ë + D ė + K e = w_k`` exactly over h (zero-order hold) and command the pose
   ``c_k = e_{k+1}``;
5. the command reaches the servos' PID after the command delay (zero in the co-simulation,
   :class:`BusDelays`); their closed loop (``servo_loop``, at ``pid_rate_hz``, with the load
   inertia the motors see for motion along the axis) moves the axis, and the force F loads
   them directly (their own compliance).

In z (period h), with ``Q(z)`` the low-pass, ``C(z)`` the layer (w to c) and
``(P_y, P_ẏ, P_ÿ)`` the servo path from command and force to position, rate and
acceleration::

    w = Q z^{-d} (F − m P_ÿ − b P_ẏ),   y = P_yc C w + P_yF F,
    L = Q z^{-d} (m P_ÿc + b P_ẏc) C.

Where the servos follow (``P_ÿc ≈ s²``, ``P_ẏc ≈ s``) the loop adds the robot to the layer:
the platform behaves as ``(M + m) ÿ + (D + b) ẏ + K y = F``, so the apparent mass and damping
are the layer's plus the robot's own (the apparent mode is ``√(K/(M + m))``). Further up,
the servo's lag, the delays and the low-pass lag the fed-back acceleration by more than
half a period and ``m ÿ`` becomes negative damping there; with ``|L| ≈ m/M`` a light M needs
D to outweigh it (``studies/stability_map.toml``). Coulomb friction (in the estimate a dead
band of about 1 N; for an oscillation an amplitude-dependent ``b``, which through the same
lags sustains small limit cycles just above that boundary) and the velocity terms of u are
left out.

The servo path: the discrete closed servo loop with the command delay as whole servo samples
in front, lifted to the controller period (input held over h, outputs sampled every h: ``A^n``,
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
from cosim.analysis.servo_loop import servo_closed_loop_with_rates

def measured_bus_cycle_s(robot: RobotParams) -> float:
    """The bus cycle (goal write, reads) that DynamixelBus.fmu reports for ``[bus]``, s."""
    from cosim.master.bus_fmu import BusDriver          # loads the FMU: only here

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

    The bus publishes at communication points (docs/bus.md): readings taken at a cycle's
    start reach ``position``/``current`` at the end of the first bus step that ends after
    the cycle time, so the controller uses them one period later (more if the cycle is
    longer than the period), under either coupling scheme. Goals reach
    ``dxl_goal_position`` at the end of the bus step that wrote them. The master's
    Gauss–Seidel order (controller → bus → plant in one tick, docs/master.md) hands that
    end-of-step value to the plant stepping in the same tick: a goal the controller computes
    in a period drives the servos' PID from that period's start (checked on a recording:
    ``plant.dxl_goal_position`` changes in the tick whose controller step produced the
    goal). The command delay is then zero; the SYNC_WRITE's wire time (about 0.2 ms) is not
    resolved. Under Jacobi every component reads what the others had before the tick: the
    bus writes the goal of the controller's previous step, and the plant reads it at its
    first tick after that bus step, so the command delay is one control period plus one
    plant step (3 ms with the default system).

    Attributes
    ----------
    command_s : float
        Controller output to servo goal.
    measurement_periods : int
        Whole control periods between the servo state and the controller's use of it.
    cycle_s : float
        The bus FMU's ``cycle_time``.
    algorithm : str
        The coupling scheme these delays are for.
    """

    command_s: float
    measurement_periods: int
    cycle_s: float
    algorithm: str = "gauss-seidel"


def bus_delays(robot: RobotParams, algorithm: str = "gauss-seidel",
               plant_step_s: float | None = None) -> BusDelays:
    """The delays of :class:`BusDelays` for a bus stepping at ``bus.control_period_s``.

    Parameters
    ----------
    algorithm : {"gauss-seidel", "jacobi"}
        The master's coupling scheme (``scenario.algorithm``).
    plant_step_s : float, optional
        The plant's step in the system, needed for ``"jacobi"``.
    """
    period_s = float(robot["bus.control_period_s"])
    if algorithm == "gauss-seidel":
        command_s = 0.0
    elif algorithm == "jacobi":
        if plant_step_s is None or not plant_step_s > 0.0:
            raise AnalysisError(f"bus_delays: the Jacobi scheme needs the plant's step, "
                                f"got {plant_step_s}")
        command_s = period_s + float(plant_step_s)
    else:
        raise AnalysisError(f"bus_delays: unknown algorithm {algorithm!r}; expected "
                            "'gauss-seidel' or 'jacobi'")
    cycle_s = measured_bus_cycle_s(robot)
    return BusDelays(command_s=command_s,
                     measurement_periods=max(1, math.ceil(cycle_s / period_s - 1e-9)),
                     cycle_s=cycle_s, algorithm=algorithm)


@dataclass(frozen=True)
class AxisImpedance:
    """One task-space axis: desired impedance, the robot seen along it, the estimate's filter.

    Attributes
    ----------
    mass, damping, stiffness : float
        M, D, K of the impedance layer on the axis (kg, N s/m, N/m or kg m², N m s/rad,
        N m/rad).
    task_inertia : float
        m, the robot's task-space inertia along the axis including rotors.
    servo_load_inertia_kgm2 : float
        Load inertia one motor sees when the platform moves along the axis (rotor excluded).
    joint_per_axis : float
        g, the equivalent servo's angle per unit of axis motion for a force along the axis:
        a force F loads it with F/g and its angle q is ``g y`` (``task_axis_inertias``).
    task_damping : float
        b, the motors' viscous friction along the axis, ``b_v (G_u^T G_u)_jj`` (N s/m or
        N m s/rad): the currents carry it, so the estimate contains ``−b ẏ``.
    estimate_time_constant_s : float
        T of the controller's low-pass on the torques (``[controller.filter]``), 0 = off.
    """

    mass: float
    damping: float
    stiffness: float
    task_inertia: float
    servo_load_inertia_kgm2: float
    joint_per_axis: float
    task_damping: float
    estimate_time_constant_s: float

    @property
    def apparent_natural_frequency_rad_s(self) -> float:
        """``√(K/(M + m))``: the impedance mode as the platform shows it (robot inertia added)."""
        return math.sqrt(self.stiffness / (self.mass + self.task_inertia))

    @property
    def apparent_damping_ratio(self) -> float:
        """``(D + b) / (2 √(K (M + m)))``: the damping ratio the platform shows where the
        servos follow (robot inertia and viscous friction added to the layer's)."""
        return ((self.damping + self.task_damping)
                / (2.0 * math.sqrt(self.stiffness * (self.mass + self.task_inertia))))

    def with_apparent_damping_ratio(self, damping_ratio: float) -> AxisImpedance:
        """The axis with the layer's D set so that :attr:`apparent_damping_ratio` is
        ``damping_ratio``.

        Raises
        ------
        AnalysisError
            If that needs a negative D (the robot's viscous friction alone exceeds it).
        """
        damping = (damping_ratio * 2.0 * math.sqrt(self.stiffness
                                                   * (self.mass + self.task_inertia))
                   - self.task_damping)
        if damping < 0.0:
            raise AnalysisError(f"apparent damping ratio {damping_ratio} is below what the "
                                f"robot's viscous friction ({self.task_damping:.3g}) gives")
        return dataclasses.replace(self, damping=damping)


def axis_impedances(robot: RobotParams, pose: np.ndarray) -> list[AxisImpedance]:
    """The six axes at a pose, M, D, K from ``[controller.impedance]``."""
    task_inertia, load, joint_per_axis, crank_rate_metric = task_axis_inertias(robot, pose)
    mass, damping, stiffness = (robot.array(f"controller.impedance.{key}")
                                for key in ("mass", "damping", "stiffness"))
    viscous_Nms = MotorConstants.from_robot(robot).viscous_friction_Nms
    time_constant_s = float(robot["controller.filter.current_time_constant"])
    return [AxisImpedance(float(mass[j]), float(damping[j]), float(stiffness[j]),
                          float(task_inertia[j]), float(load[j]), float(joint_per_axis[j]),
                          float(viscous_Nms * crank_rate_metric[j]), time_constant_s)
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
    """Servo path of one axis at the controller period: ``[c, F]`` to ``[y, ẏ, ÿ]``.

    c is the commanded axis deviation, F the applied force along the axis; y, ẏ and ÿ the
    reached deviation, rate and acceleration (axis units). The command passes the bus delay.
    """
    factor = period_s / servo.pid_period_s
    if abs(factor - round(factor)) > 1e-9:
        raise AnalysisError(f"controller period {period_s} s is not a whole number of servo "
                            f"periods ({servo.pid_period_s} s)")
    if not delay_s >= 0.0:
        raise AnalysisError(f"delay_s must be non-negative, got {delay_s}")
    closed = servo_closed_loop_with_rates(motor, servo, axis.servo_load_inertia_kgm2)
    command_delay = ct.append(with_delay(ct.ss([], [], [], [[1.0]], servo.pid_period_s),
                                         delay_s), ct.ss([], [], [], [[1.0]], servo.pid_period_s))
    ticks_per_axis = axis.joint_per_axis * servo.ticks_per_rad
    scale_in = np.diag([ticks_per_axis, 1.0 / axis.joint_per_axis])
    scale_out = np.eye(3) / ticks_per_axis
    return lift(scale_out * closed * command_delay * scale_in, int(round(factor)))


def impedance_layer(axis: AxisImpedance, period_s: float) -> ct.StateSpace:
    """The impedance layer: wrench w_k to the commanded deviation ``c_k = e_{k+1}``.

    ``x_{k+1} = Φ x_k + Γ w_k`` (exact, zero-order hold), ``x = [e, ė]``.
    """
    continuous = ct.ss([[0.0, 1.0], [-axis.stiffness / axis.mass, -axis.damping / axis.mass]],
                       [[0.0], [1.0 / axis.mass]], np.eye(2), np.zeros((2, 1)))
    discrete = ct.c2d(continuous, period_s, "zoh")
    phi, gamma = discrete.A, discrete.B
    deviation = np.array([[1.0, 0.0]])
    return ct.ss(phi, gamma, deviation @ phi, deviation @ gamma, period_s)


def estimate_low_pass_weight(axis: AxisImpedance, period_s: float) -> float:
    """a of the controller's low-pass ``w_k = (1 − a) w_{k−1} + a w_raw``; 1 when it is off."""
    if axis.estimate_time_constant_s > 0.0:
        return 1.0 - math.exp(-period_s / axis.estimate_time_constant_s)
    return 1.0


def _periods_late(count: int, period_s: float) -> ct.StateSpace:
    return ct.ss(ct.tf([1.0], [1.0] + [0.0] * count, period_s))


def wrench_estimate(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                    command_delay_s: float, measurement_periods: int,
                    period_s: float) -> ct.StateSpace:
    """The controller's wrench estimate along the axis: ``[c, F]`` to w.

    ``w = Q z^{-d} (F − m ÿ − b ẏ)``, ÿ and ẏ through the servo path from the command and
    the force, Q the low-pass, d = ``measurement_periods``.
    """
    servo_path = servo_as_seen_by_axis(motor, servo, axis, command_delay_s, period_s)
    weight = estimate_low_pass_weight(axis, period_s)
    low_pass = ct.ss(ct.tf([weight, 0.0], [1.0, weight - 1.0], period_s))
    raw = (ct.ss([], [], [], [[0.0, -axis.task_damping, -axis.task_inertia]], period_s)
           * servo_path + ct.ss([], [], [], [[0.0, 1.0]], period_s))
    return low_pass * _periods_late(measurement_periods, period_s) * raw


def estimator_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                   command_delay_s: float, measurement_periods: int,
                   period_s: float) -> ct.LTI:
    """Loop transfer ``L = Q z^{-d} (m P_ÿc + b P_ẏc) C`` through the wrench estimate.

    d is ``measurement_periods``; the estimate is ``w = Q z^{-d} (1 − m P_ÿF − b P_ẏF) F
    / (1 + L)``.
    """
    estimate = wrench_estimate(motor, servo, axis, command_delay_s, measurement_periods,
                               period_s)
    return -1.0 * estimate[0, 0] * impedance_layer(axis, period_s)


def estimator_closed_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                          command_delay_s: float, measurement_periods: int,
                          period_s: float) -> ct.StateSpace:
    """``1 / (1 + L)``: its poles are the loop's own (no duplicated layer modes)."""
    unit = ct.ss([], [], [], [[1.0]], period_s)
    return ct.feedback(unit, estimator_loop(motor, servo, axis, command_delay_s,
                                            measurement_periods, period_s))


def impedance_closed_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                          command_delay_s: float, measurement_periods: int,
                          period_s: float) -> ct.StateSpace:
    """Applied force to platform deviation ``y/F`` of one axis (discrete, period h).

    ``y/F = P_yc C Q z^{-d} (1 − m P_ÿF − b P_ẏF) / (1 + L) + P_yF``: through the estimate
    and the impedance layer, plus the servos' own compliance to the force.
    """
    servo_path = servo_as_seen_by_axis(motor, servo, axis, command_delay_s, period_s)
    estimate = wrench_estimate(motor, servo, axis, command_delay_s, measurement_periods,
                               period_s)
    wrench_per_force = estimator_closed_loop(motor, servo, axis, command_delay_s,
                                             measurement_periods, period_s) * estimate[0, 1]
    return (servo_path[0, 0] * impedance_layer(axis, period_s) * wrench_per_force
            + servo_path[0, 1])


def simulate_impedance_response(motor: MotorConstants, servo: ServoConstants,
                                axis: AxisImpedance, command_delay_s: float,
                                measurement_periods: int, period_s: float,
                                force: np.ndarray, stop_step: int,
                                engage_step: int) -> np.ndarray:
    """Axis deviation y_k under a force sequence, with the force monitor's modes.

    The modes as ``cascade.c`` runs them (docs/controller.md): before ``stop_step`` the
    controller holds its pose (TRACKING a hold); from ``stop_step`` (COLLISION_STOP) it
    commands the pose it measures, d periods old, giving way to the force; from
    ``engage_step`` (COMPLIANT) the impedance layer runs, starting at rest at the pose the
    stop held last (the previous period's measurement). The estimate and its low-pass run
    throughout, as in the controller. With ``stop_step = engage_step = 0`` this is the
    forced response of :func:`impedance_closed_loop`.
    """
    if not 0 <= stop_step <= engage_step:
        raise AnalysisError(f"simulate_impedance_response: need 0 <= stop_step <= engage_step, "
                            f"got {stop_step} and {engage_step}")
    path = servo_as_seen_by_axis(motor, servo, axis, command_delay_s, period_s)
    layer = impedance_layer(axis, period_s)
    weight = estimate_low_pass_weight(axis, period_s)
    x_servo, x_layer = np.zeros(path.nstates), np.zeros(layer.nstates)
    command, estimate, stop_deviation = 0.0, 0.0, 0.0
    # what the controller reads d periods later: [deviation, F − m ÿ − b ẏ], oldest first
    measured = np.zeros((measurement_periods, 2))
    deviation = np.empty(len(force))
    for k, force_k in enumerate(np.asarray(force, dtype=float)):
        reached, rate, acc = path.C @ x_servo      # no feedthrough (servo_closed_loop_with_rates)
        deviation[k] = reached
        (measured_deviation, raw_estimate), measured = measured[0], np.vstack(
            [measured[1:], [reached, force_k - axis.task_inertia * acc
                            - axis.task_damping * rate]])
        estimate += weight * (raw_estimate - estimate)
        if k == engage_step:
            x_layer = np.array([stop_deviation, 0.0])
        if k >= engage_step:
            command = float(layer.C[0] @ x_layer + layer.D[0, 0] * estimate)
            x_layer = layer.A @ x_layer + layer.B[:, 0] * estimate
        elif k >= stop_step:
            command = stop_deviation = float(measured_deviation)
        x_servo = path.A @ x_servo + path.B @ np.array([command, force_k])
    return deviation


def design_impedance(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                     command_delay_s: float, measurement_periods: int, period_s: float,
                     gain_margin_target: float,
                     mass_factors: np.ndarray = np.arange(1.0, 6.01, 0.25),
                     damping_ratios: np.ndarray = np.arange(1.0, 2.001, 0.05)
                     ) -> AxisImpedance:
    """The smallest desired mass, then the smallest damping, that make the loop behave.

    K is kept (the static compliance is the user's choice). For each mass (a factor on the
    axis' M, smallest first) the apparent damping ratio ``(D + b) / (2 √(K (M + m)))``
    (:attr:`AxisImpedance.apparent_damping_ratio`) is raised from 1 until the closed loop's
    impedance mode (the pole nearest ``√(K/(M + m))``) is critically damped or better, as
    the paper requires (the servo's lag leaves it slightly below the apparent ratio); the
    first mass whose loop then has ``gain_margin_target`` is returned. The estimate feeds
    back the robot's inertia, ``|L| ≈ m / M`` beyond the servo's bandwidth, where the lag
    makes it negative damping: a light M needs a larger M or D for the margin.

    Raises
    ------
    AnalysisError
        If no mass and damping in the grids meet both requirements.
    """
    for factor in mass_factors:
        heavier = dataclasses.replace(axis, mass=axis.mass * float(factor))
        for zeta in damping_ratios:
            candidate = heavier.with_apparent_damping_ratio(float(zeta))
            loop_closed = estimator_closed_loop(motor, servo, candidate, command_delay_s,
                                                measurement_periods, period_s)
            if not is_stable(loop_closed):
                break
            mode_damping, _ = pole_near(loop_closed, candidate.apparent_natural_frequency_rad_s)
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
                        f"and apparent damping ratio up to {damping_ratios[-1]} give a "
                        f"critically damped impedance mode with a gain margin of "
                        f"{gain_margin_target}")
