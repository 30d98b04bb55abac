"""Servo loop model: physics, cross-checks of the vectorised design, agreement with the plant."""
import dataclasses
import math

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.analysis import AnalysisError
from cosim.analysis.agreement import servo_step_agreement
from cosim.analysis.inertia import actuator_inertia_kgm2, load_inertia_range
from cosim.analysis.margins import pole_figures
from cosim.analysis.servo_loop import (_closed_loop_poles_and_sensitivity, design_servo_gains,
                                       servo_closed_loop, servo_closed_loop_with_rates,
                                       with_gain_registers)
from controller.core import ControllerCore
from models.mx64 import MotorConstants, ServoConstants, pid_gains
from models.params import load_robot


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def motor(robot):
    return MotorConstants.from_robot(robot)


@pytest.fixture(scope="module")
def servo(robot):
    return ServoConstants.from_robot(robot)


def test_proportional_loop_matches_the_continuous_second_order_closed_form(motor, servo):
    load = 2.0e-3
    # Sampled 20 times faster than the servo does, the loop is continuous to ~0.2 %.
    p_only = dataclasses.replace(with_gain_registers(servo, 120, 0, 0), pid_rate_hz=20000.0)
    inertia = motor.reflected_inertia_kgm2 + load
    damping = motor.emf_damping_Nms + motor.viscous_friction_Nms
    stiffness = (p_only.kp_pwm_per_tick * motor.supply_voltage_V / p_only.pwm_full_scale
                 * motor.torque_per_voltage_Nm_per_V * p_only.ticks_per_rad)
    wn = math.sqrt(stiffness / inertia)
    zeta = damping / (2.0 * math.sqrt(stiffness * inertia))
    assert zeta < 1.0    # an underdamped pair, so both figures are pole figures of one pair
    figures = pole_figures(servo_closed_loop(motor, p_only, load))
    assert_allclose(figures.dominant_natural_frequency_rad_s, wn, rtol=5e-3)
    assert_allclose(figures.dominant_damping_ratio, zeta, rtol=5e-3)


def test_vectorised_closed_loop_poles_equal_python_control(motor, servo):
    registers = np.array([[64, 5, 0], [100, 200, 10], [20, 1, 3]], dtype=float)
    gains = np.column_stack(pid_gains(*registers.T))
    poles, _, _, _ = _closed_loop_poles_and_sensitivity(motor, servo, 1.5e-3, gains, 2.0)
    for row, (p, i, d) in enumerate(registers.astype(int)):
        expected = servo_closed_loop(motor, with_gain_registers(servo, p, i, d), 1.5e-3).poles()
        expected = expected[np.abs(expected) > 1e-9]
        found = poles[row][np.abs(poles[row]) > 1e-9]
        assert_allclose(np.sort_complex(found), np.sort_complex(expected), atol=1e-7)


def test_acceleration_is_the_one_the_current_carries_before_the_pid_update(motor, servo):
    # Goal step of S ticks at sample 0 from rest: the PID answers at once, but the current
    # read at a sample was driven by the previous sample's voltage. So the acceleration is 0
    # at sample 0 and, at sample 1, that of the voltage held since sample 0 decayed by the
    # back-EMF and viscous damping: (k_V V_0 / J) exp(-d T / J).
    load, step_ticks = 2.0e-3, 10.0
    closed = servo_closed_loop_with_rates(motor, servo, load)
    response = ct.forced_response(closed, np.arange(3) * servo.pid_period_s,
                                  np.vstack([np.full(3, step_ticks), np.zeros(3)]))
    acceleration = np.asarray(response.outputs)[2]
    inertia = motor.reflected_inertia_kgm2 + load
    damping = motor.emf_damping_Nms + motor.viscous_friction_Nms
    pwm_0 = (servo.kp_pwm_per_tick + servo.ki_pwm_per_tick_s * servo.pid_period_s
             + servo.kd_pwm_s_per_tick / servo.pid_period_s) * step_ticks
    volts_0 = pwm_0 / servo.pwm_full_scale * motor.supply_voltage_V
    expected_1 = (motor.torque_per_voltage_Nm_per_V * volts_0 / inertia
                  * math.exp(-damping * servo.pid_period_s / inertia) * servo.ticks_per_rad)
    assert acceleration[0] == 0.0
    assert_allclose(acceleration[1], expected_1, rtol=1e-9)


def test_rotor_adds_its_reflected_inertia_to_the_actuator_inertia(robot, motor):
    with_rotor = actuator_inertia_kgm2(ControllerCore(robot), robot.home_pose)
    without = actuator_inertia_kgm2(ControllerCore(robot, include_rotor_inertia=False),
                                    robot.home_pose)
    assert_allclose(with_rotor - without, motor.reflected_inertia_kgm2 * np.eye(6), atol=1e-9)
    assert np.all(np.linalg.eigvalsh(without) > 0.0)


def test_designed_gains_are_critically_damped_and_the_parameter_file_uses_them(robot, motor,
                                                                                servo):
    inertias = load_inertia_range(robot)
    span = np.linspace(inertias.smallest_kgm2, inertias.largest_kgm2, 5)
    design = design_servo_gains(motor, servo, span,
                                robot["controller.trajectory.angular_frequency"])
    chosen = with_gain_registers(servo, design.p_register, design.i_register,
                                 design.d_register)
    for inertia in span:
        closed = servo_closed_loop(motor, chosen, inertia)
        assert pole_figures(closed).damping_ratio >= 1.0 - 1e-9
        info = ct.step_info(closed, np.arange(0.0, 2.0, servo.pid_period_s), final_output=1.0)
        assert info["Overshoot"] <= 1.0 + 1e-6
    assert (design.p_register, design.i_register, design.d_register) == (
        robot["servo.p_gain_register"], robot["servo.i_gain_register"],
        robot["servo.d_gain_register"])


def test_servo_step_prediction_agrees_with_the_plant(robot):
    comparison = servo_step_agreement(robot, leg=0, step_ticks=100, hold_s=0.2, window_s=0.4)
    assert comparison.passed, comparison.figures()
    assert abs(comparison.simulated[-1] - 100.0) <= 5.0


def test_saturating_step_is_refused(robot):
    with pytest.raises(AnalysisError, match="saturates"):
        servo_step_agreement(robot, step_ticks=400)
