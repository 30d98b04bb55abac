"""The servo loop: MX-64T motor, gear and load inertia under the servo's discrete PID.

Built from ``models.mx64`` (its constants and its PID's difference equation), nothing retyped:

* plant, output side of the gear, voltage to joint angle::

      (J s^2 + (η N² k_t k_e / R + b_v) s) q = (η N k_t / R) V,   J = N² J_rotor + J_load

  (no inductance, no current or voltage saturation, Coulomb friction left out: the linear
  model holds for steps that keep the current below its limit);
* zero-order hold at ``servo.pid_rate_hz`` (the PID output is held for one sample);
* ``mx64.pid_update`` in z: ``pwm = Kp e + Ki T Σe + Kd (e_k − e_{k−1}) / T``, i.e.
  ``C(z) = Kp + Ki T z/(z − 1) + Kd (z − 1)/(T z)`` on tick errors, ``V = pwm / pwm_full_scale
  · supply_voltage``, and ``ticks = q · ticks_per_rev / 2π`` (servo sense; the direction
  sign cancels around the loop).

All functions return python-control systems in ticks (goal ticks in, present ticks out).
"""
from __future__ import annotations

import dataclasses
from typing import Sequence

import control as ct
import numpy as np
import scipy.signal

from cosim.analysis import AnalysisError
from cosim.analysis.margins import DEADBEAT_POLE_RADIUS
from models.mx64 import MotorConstants, ServoConstants, pid_gains


def with_gain_registers(servo: ServoConstants, p_register: int, i_register: int,
                        d_register: int) -> ServoConstants:
    """The servo constants with other P, I, D gain registers (e-manual scaling)."""
    for name, value in (("p_register", p_register), ("i_register", i_register),
                        ("d_register", d_register)):
        if int(value) != value or not 0 <= value <= 254:
            raise AnalysisError(f"with_gain_registers: {name} must be an integer in 0..254, "
                                f"got {value!r}")
    kp, ki, kd = pid_gains(int(p_register), int(i_register), int(d_register))
    return dataclasses.replace(servo, kp_pwm_per_tick=kp, ki_pwm_per_tick_s=ki,
                               kd_pwm_s_per_tick=kd)


def motor_plant(motor: MotorConstants, load_inertia_kgm2: float) -> ct.StateSpace:
    """Continuous plant, output side of the gear: ``[V, τ_load]`` to ``[q, q̇, q̈]``.

    Inputs: motor voltage (V) and an external torque on the crank (N·m, positive along q);
    states ``[q, q̇]``; outputs the angle (rad), its rate (rad/s) and
    ``q̈ = (η N k_t V/R + τ_load − d q̇)/J`` (rad/s²). The measured current carries
    ``J q̈ + b_v q̇ − τ_load`` (the motor torque), which is what the impedance loop needs.

    Parameters
    ----------
    motor : MotorConstants
    load_inertia_kgm2 : float
        Inertia of the robot seen by one motor about its axis, without the rotor.
    """
    if not load_inertia_kgm2 >= 0.0:
        raise AnalysisError(f"motor_plant: load_inertia_kgm2 must be >= 0, got {load_inertia_kgm2}")
    inertia_kgm2 = motor.reflected_inertia_kgm2 + load_inertia_kgm2
    damping_Nms = motor.emf_damping_Nms + motor.viscous_friction_Nms
    torque_per_volt = motor.torque_per_voltage_Nm_per_V
    inputs = np.array([[torque_per_volt, 1.0]]) / inertia_kgm2
    return ct.ss([[0.0, 1.0], [0.0, -damping_Nms / inertia_kgm2]],
                 np.vstack([np.zeros((1, 2)), inputs]),
                 [[1.0, 0.0], [0.0, 1.0], [0.0, -damping_Nms / inertia_kgm2]],
                 np.vstack([np.zeros((2, 2)), inputs]))


def _plant_ticks(motor: MotorConstants, servo: ServoConstants,
                 load_inertia_kgm2: float) -> ct.StateSpace:
    """The plant with the hold at ``pid_rate_hz``: ``[PWM units, N·m]`` to
    ``[ticks, ticks/s, ticks/s²]``."""
    volts_per_pwm = motor.supply_voltage_V / servo.pwm_full_scale
    scale_in = np.diag([volts_per_pwm, 1.0])
    return ct.c2d(servo.ticks_per_rad * motor_plant(motor, load_inertia_kgm2) * scale_in,
                  servo.pid_period_s, method="zoh")


def servo_pid(servo: ServoConstants) -> ct.TransferFunction:
    """The servo's PID ``mx64.pid_update`` in z: tick error to PWM units."""
    period_s = servo.pid_period_s
    kp, ki, kd = servo.kp_pwm_per_tick, servo.ki_pwm_per_tick_s, servo.kd_pwm_s_per_tick
    z = ct.tf([1.0, 0.0], [1.0], period_s)
    pid = kp + ki * period_s * z / (z - 1) + kd * (z - 1) / (period_s * z)
    return ct.minreal(pid, verbose=False) if ki == 0.0 else pid


def servo_open_loop(motor: MotorConstants, servo: ServoConstants,
                    load_inertia_kgm2: float) -> ct.TransferFunction:
    """Discrete loop transfer function, tick error to present ticks, at ``pid_rate_hz``."""
    position = ct.tf(_plant_ticks(motor, servo, load_inertia_kgm2)[0, 0])   # PWM to ticks
    return servo_pid(servo) * ct.minreal(position, verbose=False)


def servo_closed_loop(motor: MotorConstants, servo: ServoConstants,
                      load_inertia_kgm2: float) -> ct.TransferFunction:
    """Discrete closed servo loop, goal ticks to present ticks (unit DC gain with I > 0)."""
    return ct.feedback(servo_open_loop(motor, servo, load_inertia_kgm2), 1)


def servo_closed_loop_with_rates(motor: MotorConstants, servo: ServoConstants,
                                 load_inertia_kgm2: float) -> ct.StateSpace:
    """Discrete closed servo loop: ``[goal ticks, load torque N·m]`` to
    ``[ticks, ticks/s, ticks/s²]``.

    Angle and rate are those at the sample instants. The acceleration is the one just
    before the sample's PID update, driven by the previous sample's PWM and load torque
    (both held over a servo sample): what the current read at that instant carries, since
    the plant's current register at t is ``(V − k_e N ω(t)) / R`` with the voltage the PID
    set one servo sample earlier. A goal reaches the PID at its sample (no feedthrough to
    any output).
    """
    plant = _plant_ticks(motor, servo, load_inertia_kgm2)
    dt = servo.pid_period_s
    states, inputs = plant.nstates, plant.ninputs
    # states [x, previous input]: the acceleration row reads the input held until now
    held = ct.ss(np.block([[plant.A, np.zeros((states, inputs))],
                           [np.zeros((inputs, states + inputs))]]),
                 np.vstack([plant.B, np.eye(inputs)]),
                 np.block([[plant.C[:2], np.zeros((2, inputs))],
                           [plant.C[2:], plant.D[2:]]]),
                 np.zeros((3, inputs)), dt)
    pid = ct.ss(servo_pid(servo))
    # error -> PWM on input 0, load torque passed through on input 1
    controller = ct.append(pid, ct.ss([], [], [], [[1.0]], dt))
    return ct.feedback(held * controller,
                       ct.ss([], [], [], [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], dt))


@dataclasses.dataclass(frozen=True)
class ServoGainDesign:
    """Result of :func:`design_servo_gains`.

    Attributes
    ----------
    p_register, i_register, d_register : int
        The chosen gain registers.
    tracking_error_ratio : float
        ``|S(e^{jωT})|`` at the tracking frequency and the largest inertia: tracking error
        amplitude per reference amplitude of a sinusoid.
    damping_ratio : float
        Smallest closed-loop damping ratio over the inertia range (>= 1 by construction).
    candidates : int
        Number of register combinations that met the damping requirement.
    """

    p_register: int
    i_register: int
    d_register: int
    tracking_error_ratio: float
    damping_ratio: float
    candidates: int


def _closed_loop_poles_and_sensitivity(motor: MotorConstants, servo: ServoConstants,
                                       load_inertia_kgm2: float, gains: np.ndarray,
                                       tracking_frequency_rad_s: float):
    """Closed-loop z-poles (n, 4) and ``|S|`` at the tracking frequency for many gains.

    ``gains`` (n, 3) are ``(Kp, Ki, Kd)`` in register units. The PID of :func:`servo_pid`
    over its common denominator ``z (z − 1)`` has numerator
    ``Kp z(z−1) + Ki T z² + Kd (z−1)²/T``; the characteristic polynomial is
    ``z(z−1)·den + num_plant·num_pid``. ``test_analysis_servo`` checks it against
    :func:`servo_closed_loop`.
    """
    period_s = servo.pid_period_s
    plant = servo_open_loop(motor, with_gain_registers(servo, 8, 0, 0), load_inertia_kgm2)
    # With Kp = 1 the open loop is the plant in ticks per PWM unit (2 poles, 1 zero).
    plant_num = np.atleast_1d(np.squeeze(plant.num[0][0]))
    plant_den = np.atleast_1d(np.squeeze(plant.den[0][0]))
    plant_num = np.concatenate([np.zeros(3 - plant_num.size), plant_num])  # degree 2 layout
    basis = np.array([[1.0, -1.0, 0.0], [period_s, 0.0, 0.0],
                      [1.0 / period_s, -2.0 / period_s, 1.0 / period_s]])
    pid_num = gains @ basis                                          # (n, 3)
    open_den = np.polymul([1.0, -1.0, 0.0], plant_den)               # (5,)
    characteristic = np.tile(open_den, (len(gains), 1))
    for k in range(3):
        for m in range(3):
            characteristic[:, k + m] += pid_num[:, k] * plant_num[m]
    companion = np.zeros((len(gains), 4, 4))
    companion[:, 0, :] = -characteristic[:, 1:] / characteristic[:, :1]
    companion[:, 1:, :-1] = np.eye(3)
    poles = np.linalg.eigvals(companion)
    z = np.exp(1j * tracking_frequency_rad_s * period_s)
    loop = (np.polyval(plant_num, z) * (pid_num @ np.array([z * z, z, 1.0]))
            / (np.polyval(open_den, z)))
    closed_num = characteristic - open_den                             # num_plant · num_pid
    return poles, np.abs(1.0 / (1.0 + loop)), closed_num, characteristic


def _step_overshoot_percent(closed_num: np.ndarray, characteristic: np.ndarray,
                            n_samples: int) -> np.ndarray:
    """Step overshoot (%) of each closed loop ``closed_num / characteristic`` (rows)."""
    overshoot = np.empty(len(closed_num))
    step = np.ones(n_samples)
    for row, (num, den) in enumerate(zip(closed_num, characteristic)):
        response = scipy.signal.lfilter(num, den, step)
        final = num.sum() / den.sum()
        overshoot[row] = max(0.0, (response.max() - final) / final * 100.0)
    return overshoot


def _least_damping(poles_z: np.ndarray, period_s: float) -> np.ndarray:
    """Smallest damping ratio per row of z-poles (dead-beat poles at 0 left out)."""
    finite = np.abs(poles_z) > DEADBEAT_POLE_RADIUS
    s_poles = np.log(np.where(finite, poles_z, 1.0)) / period_s
    magnitude = np.abs(s_poles)
    with np.errstate(invalid="ignore", divide="ignore"):
        damping = np.where(magnitude > 0.0, -s_poles.real / magnitude, -1.0)
    unstable = np.any(np.abs(poles_z) >= 1.0, axis=1)
    damping = np.where(finite, damping, np.inf).min(axis=1)
    return np.where(unstable, -np.inf, damping)


def design_servo_gains(motor: MotorConstants, servo: ServoConstants,
                       load_inertias_kgm2: Sequence[float],
                       tracking_frequency_rad_s: float,
                       max_overshoot_percent: float = 1.0,
                       step_window_s: float = 2.0,
                       p_registers: Sequence[int] = range(1, 255),
                       i_registers: Sequence[int] = range(1, 255, 1),
                       d_registers: Sequence[int] = (0,)) -> ServoGainDesign:
    """Gain registers with the best tracking that stay critically damped or better.

    Over the register grid, keep the combinations whose closed-loop poles all have damping
    ratio >= 1 at every inertia in ``load_inertias_kgm2`` (the paper's critically damped
    joint loop), with integral action (I >= 1: no static error under gravity) and a goal
    step overshoot of at most ``max_overshoot_percent`` (simulated over ``step_window_s``):
    with the plant's integrator and the PID's, the loop is type 2, and a type-2 loop's step
    response always overshoots (the error integrates to zero), however real its poles; the
    PI zero sets how much. Among them take the smallest tracking error ``|S|`` at
    ``tracking_frequency_rad_s`` at the largest inertia. D defaults to 0: the derivative of
    the quantised position turns each tick flip into a ``4·D`` PWM spike, and the back-EMF
    already damps the loop.

    Raises
    ------
    AnalysisError
        If no combination meets the requirement.
    """
    grid = np.array(np.meshgrid(p_registers, i_registers, d_registers, indexing="ij"),
                    dtype=float).reshape(3, -1).T
    gains = np.column_stack(pid_gains(grid[:, 0], grid[:, 1], grid[:, 2]))
    least = np.full(len(grid), np.inf)
    error_at_largest = None
    for inertia in sorted(load_inertias_kgm2):
        poles, sensitivity, closed_num, characteristic = _closed_loop_poles_and_sensitivity(
            motor, servo, inertia, gains, tracking_frequency_rad_s)
        least = np.minimum(least, _least_damping(poles, servo.pid_period_s))
        error_at_largest = sensitivity
        admissible = np.nonzero(least >= 1.0)[0]
        overshoot = _step_overshoot_percent(closed_num[admissible], characteristic[admissible],
                                            int(round(step_window_s / servo.pid_period_s)))
        least[admissible[overshoot > max_overshoot_percent]] = -np.inf
    admissible = np.nonzero(least >= 1.0)[0]
    if admissible.size == 0:
        raise AnalysisError("design_servo_gains: no gain registers in the grid give a "
                            "critically damped loop with overshoot <= "
                            f"{max_overshoot_percent} % over the inertia range")
    best = admissible[np.argmin(error_at_largest[admissible])]
    p, i, d = (int(v) for v in grid[best])
    return ServoGainDesign(p_register=p, i_register=i, d_register=d,
                           tracking_error_ratio=float(error_at_largest[best]),
                           damping_ratio=float(least[best]), candidates=int(admissible.size))
