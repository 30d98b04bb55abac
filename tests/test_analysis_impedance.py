"""Impedance loop model: closed forms, cross-checks, physics, agreement with co-simulation."""
import dataclasses
import math

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.analysis import AnalysisError
from cosim.analysis.agreement import impedance_step_agreement
from cosim.analysis.impedance_loop import (axis_impedances, bus_delays, design_impedance,
                                           estimator_closed_loop, estimator_loop,
                                           impedance_closed_loop, lift,
                                           simulate_impedance_response)
from cosim.analysis.margins import is_stable, loop_margins, pole_near
from models.mx64 import MotorConstants, ServoConstants
from models.params import load_robot

@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def setup(robot):
    motor, servo = MotorConstants.from_robot(robot), ServoConstants.from_robot(robot)
    return motor, servo, bus_delays(robot), float(robot["bus.control_period_s"])


def test_static_compliance_is_one_over_k_on_every_axis(robot, setup):
    motor, servo, delays, period = setup
    for axis in axis_impedances(robot, robot.home_pose):
        closed = impedance_closed_loop(motor, servo, axis, delays.command_s,
                                       delays.measurement_periods, period)
        # The servo integrates its error away and the estimate's acceleration terms vanish.
        assert_allclose(np.real(closed.dcgain()) * axis.stiffness, 1.0, rtol=1e-6)


def test_stepped_simulation_equals_the_transfer_function(robot, setup):
    motor, servo, delays, period = setup
    axis = axis_impedances(robot, robot.home_pose)[0]
    time = np.arange(0.0, 0.8, period)
    force = np.where(time >= 0.1, 5.0, 0.0) + np.sin(7.0 * time)
    closed = impedance_closed_loop(motor, servo, axis, delays.command_s,
                                   delays.measurement_periods, period)
    expected = np.squeeze(ct.forced_response(closed, time, force).outputs)
    stepped = simulate_impedance_response(motor, servo, axis, delays.command_s,
                                          delays.measurement_periods, period, force, 0, 0)
    assert_allclose(stepped, expected, atol=1e-9 * np.max(np.abs(expected)))


def test_lifted_system_samples_the_held_response():
    fast = ct.c2d(ct.tf([30.0], [1.0, 4.0, 30.0]), 1e-3)
    held_input = np.repeat(np.random.default_rng(1).normal(size=40), 2)
    fast_out = np.squeeze(ct.forced_response(fast, np.arange(80) * 1e-3, held_input).outputs)
    slow_out = np.squeeze(ct.forced_response(lift(fast, 2), np.arange(40) * 2e-3,
                                             held_input[::2]).outputs)
    assert_allclose(slow_out, fast_out[::2], atol=1e-12)


def test_more_desired_mass_gives_more_gain_margin(robot, setup):
    motor, servo, delays, period = setup
    axis = axis_impedances(robot, robot.home_pose)[0]
    margins = []
    for factor in (1.0, 1.5, 2.0):
        heavier = dataclasses.replace(axis, mass=axis.mass * factor,
                                      damping=axis.damping * math.sqrt(factor))
        margins.append(loop_margins(estimator_loop(motor, servo, heavier, delays.command_s,
                                                   delays.measurement_periods,
                                                   period)).gain_margin)
    assert margins[0] < margins[1] < margins[2]


def test_the_robot_adds_its_own_inertia_to_the_desired_mass(robot, setup):
    # The controller's u assumes zero acceleration while compliant, so the estimate carries
    # the robot's inertial reaction: where the servos follow (a soft K, a slow mode) the
    # platform's mode is sqrt(K / (M + m)), not the layer's sqrt(K / M).
    motor, servo, delays, period = setup
    for axis in axis_impedances(robot, robot.home_pose)[::2]:           # x, z, pitch
        soft = dataclasses.replace(axis, stiffness=0.04 * axis.stiffness
                                   ).with_apparent_damping_ratio(0.3)    # a clear pair
        closed = estimator_closed_loop(motor, servo, soft, delays.command_s,
                                       delays.measurement_periods, period)
        _, mode_rad_s = pole_near(closed, soft.apparent_natural_frequency_rad_s)
        assert_allclose(mode_rad_s, math.sqrt(soft.stiffness / (soft.mass + soft.task_inertia)),
                        rtol=0.02)
        assert mode_rad_s < 0.93 * math.sqrt(soft.stiffness / soft.mass)


def test_a_light_mass_is_stable_with_enough_damping(robot, setup):
    # M a tenth of the robot's task inertia: the fed-back inertia, lagged by the servo, the
    # delay and the low-pass, is negative damping near 25 Hz, which D has to outweigh.
    motor, servo, delays, period = setup
    axis = dataclasses.replace(axis_impedances(robot, robot.home_pose)[0], mass=0.1,
                               stiffness=866.0)
    verdicts = [is_stable(impedance_closed_loop(motor, servo,
                                                dataclasses.replace(axis, damping=damping),
                                                delays.command_s, delays.measurement_periods,
                                                period))
                for damping in (2.0, 4.0, 10.0, 50.0)]
    assert verdicts == [False, False, True, True]


def test_the_parameter_file_has_gain_margin_and_the_design_damps_its_mode(robot, setup):
    motor, servo, delays, period = setup
    for axis in axis_impedances(robot, robot.home_pose):
        loop = estimator_loop(motor, servo, axis, delays.command_s, delays.measurement_periods,
                              period)
        assert loop_margins(loop).gain_margin >= 3.0
        designed = design_impedance(motor, servo, axis, delays.command_s,
                                    delays.measurement_periods, period, 3.0)
        assert (designed.mass, designed.stiffness) == (axis.mass, axis.stiffness)
        assert designed.apparent_damping_ratio >= 1.0
        closed = estimator_closed_loop(motor, servo, designed, delays.command_s,
                                       delays.measurement_periods, period)
        mode_damping, _ = pole_near(closed, designed.apparent_natural_frequency_rad_s)
        assert mode_damping >= 1.0 - 1e-6
        loop = estimator_loop(motor, servo, designed, delays.command_s,
                              delays.measurement_periods, period)
        assert loop_margins(loop).gain_margin >= 3.0


def test_design_raises_the_mass_when_no_damping_gives_the_margin(robot, setup):
    motor, servo, delays, period = setup
    light = dataclasses.replace(axis_impedances(robot, robot.home_pose)[2], mass=0.2)
    designed = design_impedance(motor, servo, light, delays.command_s,
                                delays.measurement_periods, period, 8.0)
    assert designed.mass > light.mass
    loop = estimator_loop(motor, servo, designed, delays.command_s,
                          delays.measurement_periods, period)
    assert loop_margins(loop).gain_margin >= 8.0


def test_loop_gain_below_one_means_stable_for_any_measurement_delay(robot, setup):
    motor, servo, delays, period = setup
    axis = axis_impedances(robot, robot.home_pose)[0]
    loop = estimator_loop(motor, servo, axis, delays.command_s, delays.measurement_periods,
                          period)
    assert math.isnan(loop_margins(loop).gain_crossover_rad_s)     # |L| < 1 everywhere
    assert is_stable(impedance_closed_loop(motor, servo, axis, delays.command_s, 20, period))


def test_slow_bus_costs_a_measurement_period():
    fast = bus_delays(load_robot())
    slow = bus_delays(load_robot(overrides={"bus.baud_rate_bps": 1000000,
                                            "bus.read_mode": "read"}))
    assert fast.cycle_s < slow.cycle_s
    assert fast.command_s == slow.command_s == 0.0        # Gauss-Seidel: same tick
    assert fast.measurement_periods == 1
    assert slow.measurement_periods == math.ceil(slow.cycle_s / 0.002)


def test_jacobi_delays_the_command_by_a_period_and_a_plant_step(robot):
    # the bus writes the goal of the controller's previous step and the plant reads it at its
    # first tick after that bus step; the measurement path is the same under both schemes
    seidel, jacobi = bus_delays(robot), bus_delays(robot, "jacobi", 0.001)
    assert jacobi.command_s == pytest.approx(robot["bus.control_period_s"] + 0.001)
    assert (jacobi.measurement_periods, jacobi.cycle_s) == (seidel.measurement_periods,
                                                            seidel.cycle_s)
    assert (seidel.algorithm, jacobi.algorithm) == ("gauss-seidel", "jacobi")
    with pytest.raises(AnalysisError, match="plant's step"):
        bus_delays(robot, "jacobi")
    with pytest.raises(AnalysisError, match="unknown algorithm 'euler'"):
        bus_delays(robot, "euler")


def test_bad_inputs_raise_named_errors(robot, setup):
    motor, servo, delays, period = setup
    axis = axis_impedances(robot, robot.home_pose)[0]
    with pytest.raises(AnalysisError, match="delay_s"):
        impedance_closed_loop(motor, servo, axis, -0.001, 1, period)
    with pytest.raises(AnalysisError, match="whole number"):
        impedance_closed_loop(motor, servo, axis, delays.command_s, 1, 0.0025)
    with pytest.raises(AnalysisError, match="design_impedance"):
        design_impedance(motor, servo, axis, delays.command_s, 1, period, 1e6,
                         mass_factors=np.array([1.0, 2.0]))


def test_impedance_step_prediction_agrees_with_the_co_simulation(robot, tmp_path):
    comparison = impedance_step_agreement(robot, tmp_path)
    assert comparison.passed, comparison.figures()
