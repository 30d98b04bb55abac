"""Dynamixel MX-64T servo model: motor constants, register conversions, the servo's PID.

Pure NumPy, no exudyn and no state of its own: every function maps arrays to arrays, so the
plant (``models.plant``), the stability analysis (python-control) and the tests share one
set of equations and constants.

Quantities on the *joint side* follow docs/conventions.md: joint angle q about −y_m (rad),
drive torque τ on the crank (N·m), joint-side current i (A, positive when it produces a
positive τ), joint-side voltage V (V). The *servo side* is register units in the servo's own
sense: ``servo sense = direction · joint sense``.

Model (output side of the 200:1 gear, N = gear ratio)::

    V   = direction · (pwm / pwm_full_scale) · supply_voltage
    i   = clip((V − k_e · N · ω) / R, ±current_limit)          (no inductance, see docs/plant.md)
    τ_m = η · N · k_t · i                                        (motor torque at the shaft)
    τ_f = −coulomb · sign(ω) − viscous · ω                       (output-side friction)
    the rotor adds N² · J_rotor to the crank's inertia about its axis.

Servo PID (e-manual): ``pwm = Kp·e + Ki·∫e dt + Kd·de/dt`` with ``e = goal − present`` in
ticks, ``Kp = P/8``, ``Ki = I·1000/2048``, ``Kd = D·4/1000``, run at ``servo.pid_rate_hz`` on
the quantised present position, output clipped to ``±pwm_full_scale``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from models.params import RobotParams

RPM_TO_RAD_S = 2.0 * math.pi / 60.0
DIRECTION_BIT = 1024          # bit 10 of present speed and present load
MAGNITUDE_MAX = 1023          # largest magnitude of present speed and present load
CURRENT_ZERO = 2048           # current register value for zero current
REGISTER_MAX = 4095           # position and current registers are 12 bit


@dataclass(frozen=True)
class MotorConstants:
    """MX-64T motor and gear constants, from the ``[motor]`` section.

    Attributes
    ----------
    gear_ratio : float
        N, motor turns per output turn.
    supply_voltage_V, resistance_ohm : float
        Supply voltage and armature resistance.
    torque_constant_Nm_per_A : float
        Motor-side k_t, equal to the back-EMF constant k_e in V·s/rad.
    gear_efficiency : float
        η, output torque = η · N · k_t · i.
    rotor_inertia_kgm2 : float
        Motor-side rotor inertia.
    current_limit_A : float
        Largest current magnitude the driver delivers.
    coulomb_friction_Nm, viscous_friction_Nms : float
        Output-side friction.
    """

    gear_ratio: float
    supply_voltage_V: float
    resistance_ohm: float
    torque_constant_Nm_per_A: float
    gear_efficiency: float
    rotor_inertia_kgm2: float
    current_limit_A: float
    coulomb_friction_Nm: float
    viscous_friction_Nms: float

    @classmethod
    def from_robot(cls, robot: RobotParams) -> "MotorConstants":
        """Read the ``[motor]`` section of a validated robot."""
        return cls(
            gear_ratio=float(robot["motor.gear_ratio"]),
            supply_voltage_V=float(robot["motor.supply_voltage"]),
            resistance_ohm=float(robot["motor.resistance"]),
            torque_constant_Nm_per_A=float(robot["motor.torque_constant"]),
            gear_efficiency=float(robot["motor.gear_efficiency"]),
            rotor_inertia_kgm2=float(robot["motor.rotor_inertia"]),
            current_limit_A=float(robot["motor.current_limit"]),
            coulomb_friction_Nm=float(robot["motor.coulomb_friction"]),
            viscous_friction_Nms=float(robot["motor.viscous_friction"]))

    @property
    def torque_per_current_Nm_per_A(self) -> float:
        """Output-shaft torque per ampere, η · N · k_t."""
        return self.gear_efficiency * self.gear_ratio * self.torque_constant_Nm_per_A

    @property
    def back_emf_Vs_per_rad(self) -> float:
        """Back-EMF per output-shaft speed, k_e · N."""
        return self.torque_constant_Nm_per_A * self.gear_ratio

    @property
    def torque_per_voltage_Nm_per_V(self) -> float:
        """Output torque per volt at standstill (unsaturated), η · N · k_t / R."""
        return self.torque_per_current_Nm_per_A / self.resistance_ohm

    @property
    def emf_damping_Nms(self) -> float:
        """Output-side damping of the back-EMF with the voltage held, η N² k_t k_e / R."""
        return self.torque_per_voltage_Nm_per_V * self.back_emf_Vs_per_rad

    @property
    def reflected_inertia_kgm2(self) -> float:
        """Rotor inertia seen at the output shaft, N² · J_rotor."""
        return self.gear_ratio ** 2 * self.rotor_inertia_kgm2

    @property
    def stall_torque_Nm(self) -> float:
        """Torque at the current limit, η · N · k_t · current_limit."""
        return self.torque_per_current_Nm_per_A * self.current_limit_A


@dataclass(frozen=True)
class ServoConstants:
    """Register mapping and PID settings of the six servos, from the ``[servo]`` section.

    Attributes
    ----------
    zero_offset_ticks, direction : ndarray, shape (6,)
        ``ticks = zero_offset_ticks + direction · q · ticks_per_rev / (2π)``.
    ticks_per_rev : int
    pid_rate_hz : float
        Sample rate of the servo's position loop (an assumption, documented in robot.toml).
    pwm_full_scale : float
        PID output that means the full supply voltage.
    kp_pwm_per_tick, ki_pwm_per_tick_s, kd_pwm_s_per_tick : float
        PID gains in register units (from the gain registers, e-manual scaling).
    speed_unit_rad_s : float
        Present speed LSB in rad/s at the output shaft.
    load_unit_fraction : float
        Present load LSB as a fraction of the stall torque.
    current_unit_A : float
        Current register LSB.
    """

    zero_offset_ticks: np.ndarray
    direction: np.ndarray
    ticks_per_rev: int
    pid_rate_hz: float
    pwm_full_scale: float
    kp_pwm_per_tick: float
    ki_pwm_per_tick_s: float
    kd_pwm_s_per_tick: float
    speed_unit_rad_s: float
    load_unit_fraction: float
    current_unit_A: float

    @classmethod
    def from_robot(cls, robot: RobotParams) -> "ServoConstants":
        """Read the ``[servo]`` section of a validated robot."""
        kp, ki, kd = pid_gains(robot["servo.p_gain_register"], robot["servo.i_gain_register"],
                               robot["servo.d_gain_register"])
        return cls(
            zero_offset_ticks=robot.array("servo.zero_offset_ticks"),
            direction=robot.array("servo.direction"),
            ticks_per_rev=int(robot["servo.ticks_per_rev"]),
            pid_rate_hz=float(robot["servo.pid_rate_hz"]),
            pwm_full_scale=float(robot["servo.pwm_full_scale"]),
            kp_pwm_per_tick=kp, ki_pwm_per_tick_s=ki, kd_pwm_s_per_tick=kd,
            speed_unit_rad_s=float(robot["servo.speed_unit_rpm"]) * RPM_TO_RAD_S,
            load_unit_fraction=float(robot["servo.load_unit_fraction"]),
            current_unit_A=float(robot["servo.current_unit_A"]))

    @property
    def ticks_per_rad(self) -> float:
        return self.ticks_per_rev / (2.0 * math.pi)

    @property
    def pid_period_s(self) -> float:
        return 1.0 / self.pid_rate_hz


def pid_gains(p_register: int, i_register: int, d_register: int) -> tuple[float, float, float]:
    """PID gains in register units from the gain registers (MX e-manual scaling).

    Returns
    -------
    kp_pwm_per_tick, ki_pwm_per_tick_s, kd_pwm_s_per_tick : float
        ``P/8``, ``I·1000/2048``, ``D·4/1000``.
    """
    return p_register / 8.0, i_register * 1000.0 / 2048.0, d_register * 4.0 / 1000.0


def _limit(value, lower: float, upper: float) -> np.ndarray:
    """``np.clip`` without its per-call overhead (called several times per plant step)."""
    return np.minimum(np.maximum(value, lower), upper)


# ---------------------------------------------------------------- register conversions

def joint_to_ticks(q_rad: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Unquantised servo ticks for joint angles q (shape (6,)), no clipping."""
    return servo.zero_offset_ticks + servo.direction * np.asarray(q_rad) * servo.ticks_per_rad


def ticks_to_joint(ticks: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Joint angles (rad) for servo ticks (shape (6,)), the inverse of :func:`joint_to_ticks`."""
    return (np.asarray(ticks, dtype=float) - servo.zero_offset_ticks) * servo.direction \
        / servo.ticks_per_rad


def position_register(q_rad: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Present position register (int, 0..4095): the encoder tick nearest q, saturated."""
    ticks = np.rint(joint_to_ticks(q_rad, servo))
    return _limit(ticks, 0, REGISTER_MAX).astype(np.int64)


def _signed_register(servo_sense_value: np.ndarray, unit: float) -> np.ndarray:
    """Magnitude in LSB (≤ 1023) plus bit 10 for the negative servo sense."""
    value = np.asarray(servo_sense_value, dtype=float)
    magnitude = np.minimum(np.rint(np.abs(value) / unit), MAGNITUDE_MAX).astype(np.int64)
    return magnitude + DIRECTION_BIT * ((value < 0.0) & (magnitude > 0))


def _signed_value(register: np.ndarray, unit: float) -> np.ndarray:
    register = np.asarray(register, dtype=np.int64)
    sign = np.where(register & DIRECTION_BIT, -1.0, 1.0)
    return sign * (register & MAGNITUDE_MAX) * unit


def speed_register(qdot_rad_s: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Present speed register (int): 0.114 rpm LSB, bit 10 set for the servo's negative sense."""
    return _signed_register(servo.direction * np.asarray(qdot_rad_s), servo.speed_unit_rad_s)


def speed_from_register(register: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Joint speed (rad/s) from the present speed register."""
    return servo.direction * _signed_value(register, servo.speed_unit_rad_s)


def load_register(current_A: np.ndarray, motor: MotorConstants,
                  servo: ServoConstants) -> np.ndarray:
    """Present load register (int) from the joint-side motor current.

    The load is the motor torque as a fraction of the stall torque (= current over the
    current limit), 0.1 % LSB, bit 10 set for the servo's negative sense.
    """
    fraction = servo.direction * np.asarray(current_A) / motor.current_limit_A
    return _signed_register(fraction, servo.load_unit_fraction)


def load_from_register(register: np.ndarray, motor: MotorConstants,
                       servo: ServoConstants) -> np.ndarray:
    """Joint-side motor torque (N·m) from the present load register."""
    return servo.direction * _signed_value(register, servo.load_unit_fraction) \
        * motor.stall_torque_Nm


def current_register(current_A: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Current register (int, 0..4095): ``2048 + servo-sense current / 4.5 mA``, saturated."""
    value = CURRENT_ZERO + np.rint(servo.direction * np.asarray(current_A) / servo.current_unit_A)
    return _limit(value, 0, REGISTER_MAX).astype(np.int64)


def current_from_register(register: np.ndarray, servo: ServoConstants) -> np.ndarray:
    """Joint-side current (A) from the current register."""
    return servo.direction * (np.asarray(register, dtype=float) - CURRENT_ZERO) \
        * servo.current_unit_A


# ---------------------------------------------------------------- servo PID and motor

def pid_update(goal_ticks: np.ndarray, present_ticks: np.ndarray,
               integral_tick_s: np.ndarray, previous_error_ticks: np.ndarray,
               servo: ServoConstants) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One sample of the servo's position PID, in register units.

    Parameters
    ----------
    goal_ticks, present_ticks : ndarray, shape (6,)
        Goal and (quantised) present position registers.
    integral_tick_s, previous_error_ticks : ndarray, shape (6,)
        PID state from the previous sample (zeros at start).
    servo : ServoConstants

    Returns
    -------
    pwm : ndarray, shape (6,)
        Output in PWM units, clipped to ``±pwm_full_scale`` (servo sense).
    integral_tick_s, error_ticks : ndarray, shape (6,)
        The new PID state. The integral is held where the output saturates (anti-windup).
    """
    error = np.asarray(goal_ticks, dtype=float) - np.asarray(present_ticks, dtype=float)
    period = servo.pid_period_s
    integral_new = integral_tick_s + error * period
    raw = (servo.kp_pwm_per_tick * error + servo.ki_pwm_per_tick_s * integral_new
           + servo.kd_pwm_s_per_tick * (error - previous_error_ticks) / period)
    saturated = np.abs(raw) > servo.pwm_full_scale
    integral_new = np.where(saturated, integral_tick_s, integral_new)
    pwm = _limit(raw, -servo.pwm_full_scale, servo.pwm_full_scale)
    return pwm, integral_new, error


def joint_voltage(pwm: np.ndarray, motor: MotorConstants, servo: ServoConstants) -> np.ndarray:
    """Joint-side motor voltage (V) for a servo-sense PWM output."""
    return servo.direction * np.asarray(pwm) / servo.pwm_full_scale * motor.supply_voltage_V


def motor_current(voltage_V: np.ndarray, qdot_rad_s: np.ndarray,
                  motor: MotorConstants) -> np.ndarray:
    """Joint-side current (A): ``(V − k_e N ω) / R`` clipped to the current limit."""
    current = (np.asarray(voltage_V) - motor.back_emf_Vs_per_rad * np.asarray(qdot_rad_s)) \
        / motor.resistance_ohm
    return _limit(current, -motor.current_limit_A, motor.current_limit_A)


def friction_torque(qdot_rad_s: np.ndarray, motor: MotorConstants,
                    stiction_speed_rad_s: float) -> np.ndarray:
    """Output-side friction torque (N·m) on the crank: Coulomb (regularised) plus viscous.

    The Coulomb part is linear, ``−coulomb · ω / stiction_speed``, for ``|ω|`` below
    ``stiction_speed_rad_s`` and ``−coulomb · sign(ω)`` above it.
    """
    qdot = np.asarray(qdot_rad_s, dtype=float)
    coulomb = -motor.coulomb_friction_Nm * _limit(qdot / stiction_speed_rad_s, -1.0, 1.0)
    return coulomb - motor.viscous_friction_Nms * qdot


def linear_drive(voltage_V: np.ndarray, qdot_rad_s: np.ndarray, motor: MotorConstants,
                 stiction_speed_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Motor plus friction torque, piecewise affine in ω about the present speed: ``τ = a − d·ω``.

    Piecewise exact: where the current is not saturated, the electrical torque is
    ``η N k_t (V − k_e N ω)/R`` (affine in ω); where it is, a constant. Coulomb friction
    is constant outside the stiction band and linear inside. The plant applies ``a − d·ω``
    with d treated implicitly, which keeps the stiff back-EMF damping stable at any step.

    Returns
    -------
    torque_offset_Nm, damping_Nms : ndarray, shape (6,)
        a (N·m) and d ≥ 0 (N·m·s/rad).
    """
    qdot = np.asarray(qdot_rad_s, dtype=float)
    unclipped = (np.asarray(voltage_V) - motor.back_emf_Vs_per_rad * qdot) / motor.resistance_ohm
    saturated = np.abs(unclipped) >= motor.current_limit_A
    offset = np.where(saturated,
                      np.sign(unclipped) * motor.stall_torque_Nm,
                      motor.torque_per_voltage_Nm_per_V * np.asarray(voltage_V))
    damping = np.where(saturated, 0.0, motor.emf_damping_Nms) + motor.viscous_friction_Nms
    in_band = np.abs(qdot) < stiction_speed_rad_s
    offset = offset - np.where(in_band, 0.0, motor.coulomb_friction_Nm * np.sign(qdot))
    damping = damping + np.where(in_band, motor.coulomb_friction_Nm / stiction_speed_rad_s, 0.0)
    return offset, damping


class ServoBank:
    """The servo update of :func:`pid_update`, :func:`joint_voltage` and :func:`linear_drive`,
    and the status registers of :func:`speed_register`, :func:`load_register` and
    :func:`current_register`, on lists of a few servos, with the constants looked up once.

    The same values (the same arithmetic element by element, or a form equal to it exactly:
    :meth:`status_registers`); for the plant's per-step servo update and outputs, where six
    values make NumPy's per-call overhead the whole cost.

    Parameters
    ----------
    motor : MotorConstants
    servo : ServoConstants
    stiction_speed_rad_s : float
        Width of the linear zone of the regularised Coulomb friction.
    """

    def __init__(self, motor: MotorConstants, servo: ServoConstants,
                 stiction_speed_rad_s: float) -> None:
        self.motor, self.servo = motor, servo
        self.direction = [float(d) for d in servo.direction]
        self.positive_sense = [d > 0.0 for d in self.direction]   # servo sense = joint sense
        self.period = servo.pid_period_s
        self.gains = (servo.kp_pwm_per_tick, servo.ki_pwm_per_tick_s, servo.kd_pwm_s_per_tick)
        self.pwm_full_scale = servo.pwm_full_scale
        self.supply_voltage = motor.supply_voltage_V
        self.back_emf = motor.back_emf_Vs_per_rad
        self.resistance = motor.resistance_ohm
        self.current_limit = motor.current_limit_A
        self.stall_torque = motor.stall_torque_Nm
        self.torque_per_voltage = motor.torque_per_voltage_Nm_per_V
        self.emf_damping = motor.emf_damping_Nms
        self.viscous = motor.viscous_friction_Nms
        self.coulomb = motor.coulomb_friction_Nm
        self.stiction_speed = float(stiction_speed_rad_s)
        self.speed_unit = servo.speed_unit_rad_s
        self.load_unit = servo.load_unit_fraction
        self.current_unit = servo.current_unit_A

    def pid(self, goal_ticks: list, present_ticks: list, integral_tick_s: list,
            previous_error_ticks: list) -> tuple[list, list, list]:
        """:func:`pid_update` on lists: (pwm, integral, error)."""
        kp, ki, kd = self.gains
        period, full = self.period, self.pwm_full_scale
        pwm_out, integral_out, error_out = [], [], []
        for goal, present, integral, previous in zip(goal_ticks, present_ticks, integral_tick_s,
                                                     previous_error_ticks):
            error = float(goal) - float(present)
            integral_new = integral + error * period
            raw = kp * error + ki * integral_new + kd * (error - previous) / period
            if abs(raw) > full:
                integral_new = integral
            pwm_out.append(full if raw > full else -full if raw < -full else raw)
            integral_out.append(integral_new)
            error_out.append(error)
        return pwm_out, integral_out, error_out

    def voltage(self, pwm: list) -> list:
        """:func:`joint_voltage` on a list."""
        full, supply = self.pwm_full_scale, self.supply_voltage
        return [direction * value / full * supply for direction, value in zip(self.direction, pwm)]

    def current(self, voltage_V: list, qdot_rad_s: list) -> list:
        """:func:`motor_current` on lists."""
        limit = self.current_limit
        currents = []
        for voltage, qdot in zip(voltage_V, qdot_rad_s):
            current = (voltage - self.back_emf * qdot) / self.resistance
            currents.append(limit if current > limit else -limit if current < -limit else current)
        return currents

    def linear_drive(self, voltage_V: list, qdot_rad_s: list) -> tuple[list, list]:
        """:func:`linear_drive` on lists: (torque offset a, damping d), τ = a − d·ω."""
        offsets, dampings = [], []
        for voltage, qdot in zip(voltage_V, qdot_rad_s):
            unclipped = (voltage - self.back_emf * qdot) / self.resistance
            if abs(unclipped) >= self.current_limit:
                offset = math.copysign(self.stall_torque, unclipped)
                damping = 0.0 + self.viscous
            else:
                offset = self.torque_per_voltage * voltage
                damping = self.emf_damping + self.viscous
            if abs(qdot) < self.stiction_speed:
                offset = offset - 0.0
                damping = damping + self.coulomb / self.stiction_speed
            else:
                offset = offset - self.coulomb * math.copysign(1.0, qdot)
                damping = damping + 0.0
            offsets.append(offset)
            dampings.append(damping)
        return offsets, dampings

    def status_registers(self, qdot_rad_s: list, current_A: list,
                         sensed_current_A: list | None = None) -> tuple[list, list, list]:
        """Present speed, present load and current registers of each servo in one pass.

        The values of :func:`speed_register`, :func:`load_register` and
        :func:`current_register`: with the direction d = ±1, ``|d·x| = |x|`` and
        ``round(d·x / u) = d·round(x / u)`` exactly (half-even rounding is symmetric), so
        the servo's sense only picks the direction bit and the current's sign. Non-finite
        input (``round`` raises) falls back to the array functions.

        Parameters
        ----------
        qdot_rad_s, current_A : list of float
            Joint speeds and joint-side motor currents, one per servo.
        sensed_current_A : list of float, optional
            The current as the servo's current sense reads it, for the current register
            (default ``current_A``; the plant adds its current-sense noise here).

        Returns
        -------
        speed, load, current : list of int
        """
        speed_unit, load_unit = self.speed_unit, self.load_unit
        limit, current_unit = self.current_limit, self.current_unit
        sensed_current_A = current_A if sensed_current_A is None else sensed_current_A
        speed_out, load_out, current_out = [], [], []
        try:   # (x < 0) == positive: x is negative in the servo's sense (x nonzero)
            for positive, speed, current, sensed in zip(self.positive_sense, qdot_rad_s,
                                                        current_A, sensed_current_A):
                magnitude = round(abs(speed) / speed_unit)
                speed_out.append((MAGNITUDE_MAX if magnitude > MAGNITUDE_MAX else magnitude)
                                 + (DIRECTION_BIT if magnitude and (speed < 0.0) == positive
                                    else 0))
                magnitude = round(abs(current) / limit / load_unit)
                load_out.append((MAGNITUDE_MAX if magnitude > MAGNITUDE_MAX else magnitude)
                                + (DIRECTION_BIT if magnitude and (current < 0.0) == positive
                                   else 0))
                current_lsb = round(sensed / current_unit)
                register = CURRENT_ZERO + current_lsb if positive else CURRENT_ZERO - current_lsb
                current_out.append(0 if register < 0 else REGISTER_MAX if register > REGISTER_MAX
                                   else register)
        except (ValueError, OverflowError):      # round() of NaN or infinity
            return (speed_register(qdot_rad_s, self.servo).tolist(),
                    load_register(current_A, self.motor, self.servo).tolist(),
                    current_register(sensed_current_A, self.servo).tolist())
        return speed_out, load_out, current_out
