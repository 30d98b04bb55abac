"""Servo: a goal-tick step of all six servos (a heave) matches the linearised motor + PID model.

The linear model is one joint: the mechanism's inertia seen by each crank for a symmetric
heave (from the controller core's RNEA, rotor included) with the back-EMF damping, driven
by the MX PID in register units, sampled at the servo rate with a zero-order hold and solved
exactly. The plant runs without Coulomb friction and with an exact encoder, the two
nonlinearities the linear model leaves out.
"""
import numpy as np
import pytest
from scipy.linalg import expm

from controller.core import ControllerCore
from models import mx64
from models.params import load_robot
from models.plant import Rss6PlantSim

OUTPUT_STEP_S = 2.5e-4          # 4 outputs per PID period, to resolve the rise time
DURATION_S = 0.12


def heave_inertia_kgm2(robot) -> float:
    """Inertia each crank sees when all six cranks turn together at the home pose."""
    core = ControllerCore(robot, include_rotor_inertia=True)
    pose = robot.home_pose
    q = core.ik(pose)
    G, _ = core.loop_jacobian(pose, np.zeros(6))
    zero = np.zeros(24)
    gravity = core.rnea(q, zero, zero)
    mass_y = np.column_stack([G.T @ (core.rnea(q, zero, G[:, k]) - gravity) for k in range(6)])
    g_u_inverse = np.linalg.inv(G[6::3])
    per_leg = g_u_inverse.T @ mass_y @ g_u_inverse @ np.ones(6)
    np.testing.assert_allclose(per_leg, per_leg[0], rtol=1e-9)   # the heave is symmetric
    return float(per_leg[0])


def linear_step_response(robot, step_ticks: float, samples: int) -> np.ndarray:
    """Joint angle deviation (rad) of the linear servo model every OUTPUT_STEP_S."""
    motor = mx64.MotorConstants.from_robot(robot)
    servo = mx64.ServoConstants.from_robot(robot)
    inertia = heave_inertia_kgm2(robot)
    system = np.zeros((3, 3))
    system[0, 1] = 1.0
    system[1, 1] = -motor.emf_damping_Nms / inertia
    system[1, 2] = motor.torque_per_voltage_Nm_per_V / inertia
    transition = expm(system * OUTPUT_STEP_S)           # [θ, ω, V] with V held
    per_sample = int(round(servo.pid_period_s / OUTPUT_STEP_S))
    state = np.zeros(3)
    integral, previous = 0.0, 0.0
    angles = []
    for k in range(samples):
        if k % per_sample == 0:
            error = step_ticks - state[0] * servo.ticks_per_rad
            integral += error * servo.pid_period_s
            pwm = (servo.kp_pwm_per_tick * error + servo.ki_pwm_per_tick_s * integral
                   + servo.kd_pwm_s_per_tick * (error - previous) / servo.pid_period_s)
            previous = error
            state[2] = pwm / servo.pwm_full_scale * motor.supply_voltage_V
        state = transition @ state
        angles.append(state[0])
    return np.array(angles)


def rise_time_and_overshoot(response: np.ndarray, final: float) -> tuple[float, float]:
    """10-90 % rise time (s, interpolated) and overshoot (fraction of the final value)."""
    normalised = response / final
    assert normalised.max() >= 0.9, "the response never reaches 90 %"
    rising = slice(0, int(np.argmax(normalised >= 0.9)) + 1)
    times = OUTPUT_STEP_S * np.arange(1, len(response) + 1)
    t10, t90 = np.interp([0.1, 0.9], normalised[rising], times[rising])
    return t90 - t10, max(normalised.max() - 1.0, 0.0)


@pytest.mark.parametrize("overrides, step_ticks", [
    ({}, 100),                                  # the parameter file's gains
    ({"servo.p_gain_register": 254}, 24),       # stiff, underdamped, still unsaturated
])
def test_step_matches_linear_servo_model(overrides, step_ticks):
    robot = load_robot(overrides=overrides)
    servo = mx64.ServoConstants.from_robot(robot)
    plant = Rss6PlantSim(robot, friction=False, encoder_quantisation=False)
    plant.setup(robot.home_pose)
    plant.advance(0.2, 1e-3)                    # settle the sag under gravity
    before = plant.get("joint_angle")
    plant.set("dxl_goal_position", plant.get("dxl_goal_position") + servo.direction * step_ticks)
    samples = int(round(DURATION_S / OUTPUT_STEP_S))
    angles = []
    for _ in range(samples):
        plant.do_step(plant.time_s, OUTPUT_STEP_S)
        angles.append(plant.get("joint_angle") - before)
    response_plant = np.mean(angles, axis=1)
    response_linear = linear_step_response(robot, step_ticks, samples)
    final = step_ticks / servo.ticks_per_rad
    rise_plant, overshoot_plant = rise_time_and_overshoot(response_plant, final)
    rise_linear, overshoot_linear = rise_time_and_overshoot(response_linear, final)
    assert rise_plant == pytest.approx(rise_linear, rel=0.1)
    assert abs(overshoot_plant - overshoot_linear) <= 0.1 * max(overshoot_linear, 0.01)
