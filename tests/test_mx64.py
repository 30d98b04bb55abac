"""MX-64T model: constants reproduce the datasheet, registers round-trip with their LSB, PID."""
import math

import numpy as np
import pytest

from models import mx64
from models.params import load_robot


@pytest.fixture(scope="module")
def constants():
    robot = load_robot()
    return robot, mx64.MotorConstants.from_robot(robot), mx64.ServoConstants.from_robot(robot)


def test_derived_constants_reproduce_stall_and_no_load_figures(constants):
    _, motor, _ = constants
    # Stall: full supply voltage at standstill gives the current limit and about 6 N m.
    stall_current = mx64.motor_current(np.array([motor.supply_voltage_V]), np.zeros(1), motor)[0]
    assert stall_current == pytest.approx(4.1, rel=1e-3)
    assert motor.torque_per_current_Nm_per_A * stall_current == pytest.approx(6.0, rel=2e-3)
    # No load: the speed where the back-EMF cancels the supply is 63 rpm.
    no_load_speed_rpm = motor.supply_voltage_V / motor.back_emf_Vs_per_rad * 60 / (2 * math.pi)
    assert no_load_speed_rpm == pytest.approx(63.0, rel=1e-3)
    assert motor.reflected_inertia_kgm2 == pytest.approx(200.0 ** 2 * 9e-8)


def test_position_register_round_trip_within_half_a_tick(constants):
    _, _, servo = constants
    q = np.linspace(-1.2, 1.3, 6)
    ticks = mx64.position_register(q, servo)
    assert ticks.dtype.kind == "i"
    back = mx64.ticks_to_joint(ticks, servo)
    np.testing.assert_array_less(np.abs(back - q), 0.5 / servo.ticks_per_rad + 1e-12)
    # The direction flips the servo's sense: equal joint angles, mirrored ticks.
    same = mx64.position_register(np.full(6, 0.3), servo)
    assert same[0] - 2048 == -(same[1] - 2048)
    assert mx64.position_register(np.full(6, 40.0), servo).max() == 4095


def test_speed_and_load_use_bit_10_for_the_negative_servo_sense(constants):
    _, motor, servo = constants
    qdot = np.array([0.5, 0.5, -0.5, -0.5, 0.0, 100.0])
    register = mx64.speed_register(qdot, servo)
    # Leg 0 (direction +1) positive, leg 1 (direction -1) negative servo sense.
    assert register[0] < 1024 and register[1] >= 1024 and register[2] >= 1024
    assert register[4] == 0 and register[5] & 1023 == 1023
    np.testing.assert_allclose(mx64.speed_from_register(register, servo)[:4], qdot[:4],
                               atol=0.5 * servo.speed_unit_rad_s)
    current = np.array([1.0, -2.0, 0.3, 0.0, -4.1, 4.1])
    load = mx64.load_register(current, motor, servo)
    np.testing.assert_allclose(mx64.load_from_register(load, motor, servo),
                               motor.torque_per_current_Nm_per_A * current,
                               atol=0.5e-3 * motor.stall_torque_Nm)


def test_current_register_quantisation_and_sign(constants):
    _, _, servo = constants
    current = np.array([0.0045 * 10, 0.0045 * 10, -1.0, 1.0, 0.002, 100.0])
    register = mx64.current_register(current, servo)
    assert register[0] == 2058 and register[1] == 2038      # direction -1 flips the sign
    assert register[4] == 2048 and register[5] == 0   # below half an LSB; saturated (sense -1)
    np.testing.assert_allclose(mx64.current_from_register(register, servo)[:4], current[:4],
                               atol=0.5 * servo.current_unit_A)


def test_pid_gains_follow_the_e_manual_scaling():
    assert mx64.pid_gains(32, 0, 0) == (4.0, 0.0, 0.0)
    kp, ki, kd = mx64.pid_gains(8, 2048, 250)
    assert (kp, ki, kd) == pytest.approx((1.0, 1000.0, 1.0))


def test_pid_output_saturates_and_integrates():
    servo = mx64.ServoConstants.from_robot(load_robot(overrides={
        "servo.p_gain_register": 16, "servo.i_gain_register": 64, "servo.d_gain_register": 1}))
    goal, present = np.full(6, 2100.0), np.full(6, 2048.0)
    integral, previous = np.zeros(6), np.zeros(6)
    pwm, integral, error = mx64.pid_update(goal, present, integral, previous, servo)
    period = servo.pid_period_s
    expected = (servo.kp_pwm_per_tick * 52 + servo.ki_pwm_per_tick_s * 52 * period
                + servo.kd_pwm_s_per_tick * 52 / period)
    np.testing.assert_allclose(pwm, expected)
    np.testing.assert_allclose(integral, 52 * period)
    pwm, _, _ = mx64.pid_update(np.full(6, 4000.0), present, integral, error, servo)
    np.testing.assert_allclose(pwm, servo.pwm_full_scale)


@pytest.mark.parametrize("voltage", [-12.0, -3.0, 0.0, 2.0, 12.0])
@pytest.mark.parametrize("speed", [-3.0, -0.01, 0.0, 0.005, 0.4, 5.0])
def test_linear_drive_is_exact_at_the_operating_speed(constants, voltage, speed):
    _, motor, _ = constants
    stiction = 0.02
    offset, damping = mx64.linear_drive(np.array([voltage]), np.array([speed]), motor, stiction)
    current = mx64.motor_current(np.array([voltage]), np.array([speed]), motor)
    exact = motor.torque_per_current_Nm_per_A * current \
        + mx64.friction_torque(np.array([speed]), motor, stiction)
    np.testing.assert_allclose(offset - damping * speed, exact, rtol=1e-12, atol=1e-12)
    assert damping[0] >= 0.0


def test_status_registers_equal_the_array_conversions(constants):
    _, motor, servo = constants
    rng = np.random.default_rng(3)
    # speeds past the 1023 LSB range, currents past the limit, exact zeros, both signs,
    # and values on the rounding boundaries (half an LSB)
    speeds = np.concatenate([rng.uniform(-15.0, 15.0, 594), np.zeros(6),
                             (np.arange(6) - 2.5) * servo.speed_unit_rad_s])
    currents = np.concatenate([rng.uniform(-6.0, 6.0, 594), np.zeros(6),
                               (np.arange(6) - 2.5) * servo.current_unit_A])
    bank = mx64.ServoBank(motor, servo, 0.02)
    for qdot, current in zip(speeds.reshape(-1, 6), currents.reshape(-1, 6)):
        speed, load, current_register = bank.status_registers(qdot.tolist(), current.tolist())
        assert speed == mx64.speed_register(qdot, servo).tolist()
        assert load == mx64.load_register(current, motor, servo).tolist()
        assert current_register == mx64.current_register(current, servo).tolist()
        sensed = current + rng.normal(0.0, 3 * servo.current_unit_A, 6)   # the current sense's
        with_sensed = bank.status_registers(qdot.tolist(), current.tolist(), sensed.tolist())
        assert with_sensed == (speed, load, mx64.current_register(sensed, servo).tolist())
    saturated = bank.status_registers([50.0] * 6, [-1e3] * 6)
    assert {v & mx64.MAGNITUDE_MAX for v in saturated[0]} == {mx64.MAGNITUDE_MAX}
    assert set(saturated[2]) <= {0, mx64.REGISTER_MAX}


def test_servo_bank_equals_the_array_servo_update(constants):
    _, motor, servo = constants
    bank = mx64.ServoBank(motor, servo, 0.02)
    rng = np.random.default_rng(5)
    for _ in range(200):
        goal = rng.integers(1500, 2600, 6)
        present = rng.integers(1500, 2600, 6)          # errors up to ±1100 ticks saturate
        integral = rng.uniform(-5.0, 5.0, 6)
        previous = rng.uniform(-50.0, 50.0, 6)
        expected = mx64.pid_update(goal, present, integral, previous, servo)
        got = bank.pid(goal.tolist(), present.tolist(), integral.tolist(), previous.tolist())
        for value, reference in zip(got, expected):
            assert value == reference.tolist()
        voltage = bank.voltage(got[0])
        assert voltage == mx64.joint_voltage(expected[0], motor, servo).tolist()
        # speeds inside and outside the stiction band, up to the no-load speed; zero
        qdot = rng.choice([0.0, 0.01, -0.015, 0.3, -2.0, 6.6], 6) * rng.uniform(0.5, 1.0, 6)
        qdot[rng.integers(0, 6)] = 0.0
        offsets, damping = mx64.linear_drive(np.array(voltage), qdot, motor, 0.02)
        assert bank.current(voltage, qdot.tolist()) == mx64.motor_current(
            np.array(voltage), qdot, motor).tolist()
        assert bank.linear_drive(voltage, qdot.tolist()) == (offsets.tolist(), damping.tolist())
    # the current-limited branch: full voltage against the motion gives the stall torque
    offsets, damping = bank.linear_drive([12.0, -12.0], [-1.0, 1.0])
    stall, coulomb = motor.stall_torque_Nm, motor.coulomb_friction_Nm
    assert offsets == [stall + coulomb, -stall - coulomb]
    assert damping == [motor.viscous_friction_Nms] * 2
    limit = motor.current_limit_A
    assert bank.current([12.0, -12.0], [-1.0, 1.0]) == [limit, -limit]
    reference = mx64.linear_drive(np.array([12.0, -12.0]), np.array([-1.0, 1.0]), motor, 0.02)
    assert (offsets, damping) == (reference[0].tolist(), reference[1].tolist())
