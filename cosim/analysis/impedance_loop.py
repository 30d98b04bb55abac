"""The impedance loop per task-space axis: M, D, K on the closed servo loop, sampled, delayed.

Position-based impedance (docs/controller.md): each control period h the impedance layer
advances ``M ë + D ė + K e = w`` exactly (zero-order hold on w), the pose ``y_hold + e`` goes
through IK to the servos, whose closed loop (``servo_loop``) tracks it after the bus delay.
The loop closes through the wrench estimate: the controller's expected torques use the
impedance layer's own acceleration ë, the measured currents carry the real one ÿ, so

    w = F + m (ë − ÿ),   y = P e,

with m the axis' task-space inertia (robot and rotors, ``G_u^T M_a G_u``) and P the servo
loop seen from the axis. In z (period h): ``e = F_imp w``, accelerations as backward second
differences ``Δ² = (z − 1)² / (h z)²``, so the closed loop from the applied force to the
platform is ``y/F = P F_imp / (1 − m Δ² (1 − P) F_imp)``. With a perfect servo (P = 1) it is
exactly the designed impedance.

P: the servo's discrete closed loop at ``pid_rate_hz`` with the bus delay as whole servo
samples in front, lifted to the controller period (input held over h, output sampled every
h: ``A^n``, ``Σ A^k B``), which is exact for the sampled loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from cosim.analysis import AnalysisError
from cosim.analysis.margins import is_stable, with_delay
from models.mx64 import MotorConstants, ServoConstants
from models.params import RobotParams
from cosim.analysis.servo_loop import servo_closed_loop

# Bus packets (reference/dynamixel-mx64.md): SYNC_WRITE of a 2-byte goal position to 6
# servos, one BULK_READ of 6 entries, one status packet per servo. The read spans the control
# table from present position (36) to current (68, 2 bytes).
SYNC_WRITE_BYTES = 8 + 6 * 3
BULK_READ_BYTES = 4 + 3 * 6 + 3
STATUS_OVERHEAD_BYTES = 6
READ_SPAN_BYTES = 69 - 36 + 1
BITS_PER_BYTE = 10            # 8N1


def bus_cycle_time_s(robot: RobotParams) -> float:
    """One bus cycle (goal write, bulk read, six status replies) from ``[bus]``, s."""
    n_servos = len(robot["servo.ids"])
    n_bytes = SYNC_WRITE_BYTES + BULK_READ_BYTES + n_servos * (STATUS_OVERHEAD_BYTES
                                                                + READ_SPAN_BYTES)
    return (n_bytes * BITS_PER_BYTE / robot["bus.baud_rate_bps"]
            + n_servos * robot["bus.return_delay_s"])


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
    """

    mass: float
    damping: float
    stiffness: float
    task_inertia: float
    servo_load_inertia_kgm2: float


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
    """P: commanded to reached axis position at the controller period, bus delay included."""
    factor = period_s / servo.pid_period_s
    if abs(factor - round(factor)) > 1e-9:
        raise AnalysisError(f"controller period {period_s} s is not a whole number of servo "
                            f"periods ({servo.pid_period_s} s)")
    closed = servo_closed_loop(motor, servo, axis.servo_load_inertia_kgm2)
    return lift(with_delay(closed, delay_s), int(round(factor)))


def impedance_filter(axis: AxisImpedance, period_s: float) -> ct.TransferFunction:
    """F_imp: wrench to deviation, ``1 / (M s² + D s + K)`` with a zero-order hold."""
    return ct.c2d(ct.tf([1.0], [axis.mass, axis.damping, axis.stiffness]), period_s, "zoh")


def estimator_feedback(axis: AxisImpedance, servo_path: ct.LTI) -> ct.LTI:
    """``m Δ² (1 − P)``: the wrench estimate's dependence on the deviation command."""
    h = servo_path.dt
    second_difference = ct.tf([1.0, -2.0, 1.0], [h * h, 0.0, 0.0], h)
    return axis.task_inertia * second_difference * (1 - servo_path)


def impedance_closed_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                          delay_s: float, period_s: float) -> ct.LTI:
    """Applied force to platform deviation ``y/F`` of one axis (discrete, period h)."""
    servo_path = servo_as_seen_by_axis(motor, servo, axis, delay_s, period_s)
    deviation = ct.feedback(impedance_filter(axis, period_s),
                            estimator_feedback(axis, servo_path), sign=1)
    return servo_path * deviation


def impedance_open_loop(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                        delay_s: float, period_s: float) -> ct.LTI:
    """Loop transfer ``L = −m Δ² (1 − P) F_imp`` (closed loop ``1/(1 + L)``)."""
    servo_path = servo_as_seen_by_axis(motor, servo, axis, delay_s, period_s)
    return -1 * estimator_feedback(axis, servo_path) * impedance_filter(axis, period_s)


def impedance_delay_limit_s(motor: MotorConstants, servo: ServoConstants, axis: AxisImpedance,
                            period_s: float, max_delay_s: float) -> float:
    """Largest bus delay (whole servo samples) with a stable loop; inf if stable to ``max_delay_s``."""
    n_max = int(math.floor(max_delay_s / servo.pid_period_s + 1e-9))
    for n in range(n_max + 1):
        loop = impedance_closed_loop(motor, servo, axis, n * servo.pid_period_s, period_s)
        if not is_stable(loop):
            if n == 0:
                raise AnalysisError("impedance loop is unstable without any bus delay")
            return (n - 1) * servo.pid_period_s
    return math.inf
