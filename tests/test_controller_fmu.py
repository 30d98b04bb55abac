"""CascadeController.fmu: validation, parameters from robot.toml, FMU vs Python core, faults."""
import math

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy import extract
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy import calloc, free
from fmpy.util import read_csv, write_csv
from fmpy.validation import validate_fmu
from numpy.testing import assert_allclose, assert_array_equal

from controller.cascade import CascadeController, Mode
from controller.core import ControllerCore, model_from_robot
from models import mx64
from models.params import load_robot
from cosim.master.paths import FMU_BUILD_DIR
from test_monitor import IdealServoPlant
from cosim.master.scratch import scratch_folder

FMU = FMU_BUILD_DIR / "CascadeController.fmu"
ROBOT = load_robot()
PERIOD_S = ROBOT["bus.control_period_s"]
OUTPUT_ARRAYS = {"goal_position": "goal_position_rad", "wrench_est": "wrench_est",
                 "pose_cmd": "pose_cmd", "tau_expected": "tau_expected_Nm",
                 "tau_diff": "tau_diff_Nm"}


def names(prefix):
    return [f"{prefix}[{i}]" for i in range(1, 7)]


def test_fmu_validates_without_problems():
    assert validate_fmu(str(FMU)) == []


def test_every_variable_has_a_description_and_every_real_a_unit():
    for variable in read_model_description(str(FMU)).modelVariables:
        assert variable.description, variable.name
        if variable.type == "Real":
            assert variable.unit, variable.name


def test_parameter_start_values_equal_robot_toml():
    checked = 0
    for variable in read_model_description(str(FMU)).modelVariables:
        if variable.causality != "parameter":
            continue
        key, _, index = variable.name.partition("[")
        if key == "controller.trajectory.waypoint_file":
            assert variable.start == ""
            continue
        value = ROBOT[key]
        expected = value[int(index[:-1]) - 1] if index else value
        if isinstance(expected, str):
            assert variable.start == expected, variable.name
        else:
            assert float(variable.start) == float(expected), variable.name
        checked += 1
    assert checked > 100


def test_nominal_model_of_the_fmu_is_the_core_binding_s_and_the_plant_s_geometry():
    # One path from robot.toml to rss6_model (the settings table, rss6_cascade_model) for the
    # FMU's cascade and the Python binding; the plant derives its legs on its own
    # (models.params.derive_leg_geometry), and the two derivations agree.
    from_c = CascadeController(ROBOT).model()
    from_binding = model_from_robot(ROBOT)
    for field, _ in from_c._fields_:
        a, b = getattr(from_c, field), getattr(from_binding, field)
        if isinstance(a, (int, float)):
            assert a == b, field
        else:
            assert_array_equal(np.ctypeslib.as_array(a), np.ctypeslib.as_array(b), err_msg=field)
    for field in ("base_points_B", "motor_frames_B", "platform_anchors_P"):
        assert_allclose(np.ctypeslib.as_array(getattr(from_c, field)), getattr(ROBOT, field),
                        rtol=0, atol=1e-15, err_msg=field)
    assert from_c.crank_length_m == ROBOT["geometry.crank_length"]
    assert from_c.rod_length_m == ROBOT["geometry.rod_length"]


def _p_loop_stiffness_Nm_per_rad():
    # Static P-loop stiffness from the MX-64 model (models/mx64.py): PWM = Kp e,
    # V = PWM / pwm_full_scale * supply, tau = efficiency N k_t V / R.
    kp, _, _ = mx64.pid_gains(ROBOT["servo.p_gain_register"], 0, 0)
    motor = mx64.MotorConstants.from_robot(ROBOT)
    servo = mx64.ServoConstants.from_robot(ROBOT)
    return (kp / servo.pwm_full_scale * motor.supply_voltage_V
            / motor.resistance_ohm * ROBOT["motor.gear_efficiency"]
            * ROBOT["motor.gear_ratio"] * ROBOT["motor.torque_constant"]
            * servo.ticks_per_rad)


def test_goal_adds_the_servo_deflection_under_the_expected_torque():
    # A P-only servo (I register 0): the goal is IK plus the deflection u / K_P.
    stiffness_Nm_per_rad = _p_loop_stiffness_Nm_per_rad()
    core = ControllerCore(ROBOT)
    u, _ = core.expected_torques(ROBOT.home_pose, np.zeros(6), np.zeros(6))
    crank_angles = core.ik(ROBOT.home_pose)[6::3]
    for fraction in (0.0, 1.0):
        controller = CascadeController(
            ROBOT, overrides={"controller.deflection_compensation": fraction,
                              "servo.i_gain_register": 0})
        assert_allclose(controller.reset(), crank_angles + fraction * u / stiffness_Nm_per_rad,
                        rtol=0, atol=1e-12)


def test_goal_offset_through_the_servo_pi_delivers_the_expected_torque_and_hands_it_to_the_integral():
    # With the servo's I gain, the PI output K_P e + K_I (integral of e) on the goal offsets
    # e = goal - IK must equal u in every period (the servo at the IK angles, at rest), and
    # the offset decays as the servo's integral takes the load (no over-correction at rest).
    stiffness_Nm_per_rad = _p_loop_stiffness_Nm_per_rad()
    kp, ki, _ = mx64.pid_gains(ROBOT["servo.p_gain_register"], ROBOT["servo.i_gain_register"],
                               0)
    assert ki > 0
    ki_Nm_per_rad_s = stiffness_Nm_per_rad * ki / kp
    core = ControllerCore(ROBOT)
    u, _ = core.expected_torques(ROBOT.home_pose, np.zeros(6), np.zeros(6))
    crank_angles = core.ik(ROBOT.home_pose)[6::3]
    controller = CascadeController(ROBOT, kind="hold",
                                   overrides={"controller.deflection_compensation": 1.0})
    assert controller._config.servo_integral_rate_per_s == pytest.approx(ki / kp, rel=1e-15)
    motor = mx64.MotorConstants.from_robot(ROBOT)
    assert controller._config.emf_damping_Nms == pytest.approx(motor.emf_damping_Nms, rel=1e-12)
    assert list(controller._config.friction.viscous_Nms) == [ROBOT["motor.viscous_friction"]] * 6
    goal = controller.reset()
    integral = np.zeros(6)
    offsets = []
    for _ in range(int(round(10.0 / PERIOD_S))):
        offset = goal - crank_angles
        integral += offset * PERIOD_S
        assert_allclose(stiffness_Nm_per_rad * offset + ki_Nm_per_rad_s * integral, u,
                        rtol=0, atol=1e-10)
        offsets.append(offset[0])
        goal = controller.step(crank_angles, np.zeros(6), u / ROBOT["controller.torque_per_current"][0])[
            "goal_position_rad"]
    assert offsets[0] > 0.99 * u[0] / stiffness_Nm_per_rad
    # Geometric decay with the PI's zero K_I / K_P: after 10 s, exp(-10 Ki/Kp) of the start.
    assert offsets[-1] == pytest.approx(offsets[0] * math.exp(-10.0 * ki / kp), rel=0.01)


def record_python_run(seconds):
    """Drive the Python cascade with the ideal plant and a push; inputs and outputs per step."""
    controller = CascadeController(ROBOT, kind="circle")
    plant = IdealServoPlant(noise_A=ROBOT["servo.current_unit_A"], seed=5)
    goal = controller.reset()
    inputs, outputs = [], []
    for k in range(int(round(seconds / PERIOD_S))):
        t = k * PERIOD_S
        force = np.array([0.0, 6.0, 0.0]) if 0.3 <= t < 0.6 else np.zeros(3)
        measured = plant.measure(goal, force)
        out = controller.step(*measured)
        goal = out["goal_position_rad"]
        inputs.append((t, *np.concatenate(measured)))
        outputs.append(out)
    return inputs, outputs


def test_fmu_on_recorded_inputs_equals_the_python_core(tmp_path):
    inputs, expected = record_python_run(1.0)
    columns = [("time", float)] + [(n, float) for p in ("position", "velocity", "current")
                                   for n in names(p)]
    csv_path = tmp_path / "inputs.csv"
    write_csv(str(csv_path), np.array(inputs, dtype=columns))
    result = simulate_fmu(str(FMU), stop_time=len(inputs) * PERIOD_S, step_size=PERIOD_S,
                          output_interval=PERIOD_S, input=read_csv(str(csv_path)),
                          start_values={"controller.trajectory.kind": "circle"},
                          output=[n for p in OUTPUT_ARRAYS for n in names(p)] + ["mode"])
    assert {Mode.COLLISION_STOP, Mode.COMPLIANT, Mode.RECOVERING} <= {o["mode"] for o in expected}
    # row k + 1 holds the outputs of the step that started at t_k
    rows = result[1:len(expected) + 1]
    assert_allclose(rows["mode"], [o["mode"] for o in expected], atol=0)
    for prefix, key in OUTPUT_ARRAYS.items():
        fmu_values = np.column_stack([rows[n] for n in names(prefix)])
        assert_allclose(fmu_values, [o[key] for o in expected], rtol=1e-9, atol=1e-12,
                        err_msg=prefix)


def test_waypoint_file_is_an_fmu_parameter(tmp_path):
    path = tmp_path / "waypoints.csv"
    path.write_text("t,x,y,z,roll,pitch,yaw\n0.1,0.005,0,0.25,0,0,0\n")
    # No plant: the measured cranks sit at home and the monitor is made deaf.
    start_values = {"controller.trajectory.kind": "waypoints",
                    "controller.trajectory.waypoint_file": str(path),
                    "controller.monitor.force_threshold_on": 1e6,
                    "controller.monitor.force_threshold_off": 1e5,
                    "controller.monitor.moment_threshold_on": 1e6,
                    "controller.monitor.moment_threshold_off": 1e5}
    home_goal = CascadeController(ROBOT).reset()
    start_values.update(zip(names("position"), home_goal))
    result = simulate_fmu(str(FMU), stop_time=0.2, step_size=PERIOD_S,
                          start_values=start_values, output=["pose_cmd[1]", "mode"])
    assert np.all(result["mode"] == Mode.TRACKING)
    assert result["pose_cmd[1]"][-1] == pytest.approx(0.005, abs=1e-15)


def instantiate(messages, start_values=None, initialize=True):
    """An FMU2Slave whose log messages go to `messages`; start values set by name.

    Own callbacks, not simulate_fmu(logger=...): fmpy's logger proxy is process-wide and
    would keep calling this test's logger after it is gone.
    """
    description = read_model_description(str(FMU))
    variables = {v.name: v for v in description.modelVariables}

    def log(component, instance, status, category, message):
        messages.append(message.decode())

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(FMU), scratch_folder("rss6-test-")),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName="controller")
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    slave.keep_alive = (callbacks, log)
    slave.vrs = {name: v.valueReference for name, v in variables.items()}
    slave.setupExperiment(startTime=0.0)
    for name, value in (start_values or {}).items():
        setter = {"Real": slave.setReal, "Integer": slave.setInteger,
                  "String": slave.setString}[variables[name].type]
        setter([variables[name].valueReference], [value])
    if initialize:
        slave.enterInitializationMode()
        slave.exitInitializationMode()
    return slave


@pytest.mark.parametrize("name, value", [("controller.impedance.mass[2]", -1.0),
                                         ("controller.impedance.damping[5]", -0.1),
                                         ("controller.monitor.collision_window", 0.001),
                                         ("controller.trajectory.kind", "spiral")])
def test_bad_parameters_fail_initialisation_with_a_named_message(name, value):
    messages = []
    slave = instantiate(messages, {name: value}, initialize=False)
    slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    slave.freeInstance()
    assert name in " ".join(messages)


def test_a_1_ms_master_gets_the_samples_of_a_2_ms_master(tmp_path):
    """The 2 ms control period stays inside: at 1 ms steps the periods run at the same
    instants (every other step) and the outputs hold in between."""
    inputs, _ = record_python_run(0.7)
    columns = [("time", float)] + [(n, float) for p in ("position", "velocity", "current")
                                   for n in names(p)]
    csv_path = tmp_path / "inputs.csv"
    write_csv(str(csv_path), np.array(inputs, dtype=columns))
    outputs = [n for p in OUTPUT_ARRAYS for n in names(p)] + ["mode"]
    runs = {step: simulate_fmu(str(FMU), stop_time=len(inputs) * PERIOD_S, step_size=step,
                               output_interval=step, input=read_csv(str(csv_path)),
                               start_values={"controller.trajectory.kind": "circle"},
                               output=outputs)
            for step in (PERIOD_S, PERIOD_S / 2)}
    fine, coarse = runs[PERIOD_S / 2], runs[PERIOD_S]
    assert len(fine) == 2 * len(coarse) - 1
    assert {Mode.COLLISION_STOP, Mode.COMPLIANT} <= set(coarse["mode"])
    for name in outputs:
        assert_allclose(fine[name][::2], coarse[name], rtol=0, atol=0, err_msg=name)
        assert_allclose(fine[name][2::2], fine[name][1::2], rtol=0, atol=0, err_msg=name)


def test_nonfinite_input_faults_holds_and_is_logged():
    messages = []
    slave = instantiate(messages)
    vrs = slave.vrs
    home_goal = slave.getReal([vrs[n] for n in names("goal_position")])
    slave.setReal([vrs[n] for n in names("position")], home_goal)
    slave.doStep(0.0, PERIOD_S)
    goal = slave.getReal([vrs[n] for n in names("goal_position")])
    slave.setReal([vrs["current[4]"]], [math.nan])
    with pytest.raises(FMICallException):
        slave.doStep(PERIOD_S, PERIOD_S)
    assert slave.getInteger([vrs["mode"]]) == [Mode.FAULT]
    assert slave.getReal([vrs[n] for n in names("goal_position")]) == goal
    assert "current[4]" in " ".join(messages)
    slave.terminate()
    slave.freeInstance()


def test_cascade_condition_is_the_frobenius_bound_of_the_exact_condition():
    # The cascade only needs cond(G_u) <= limits.singularity_cond_max: it reports the bound
    # |A|_F |A^-1|_F of the scaled G_u at the measured pose, which is >= the exact 2-norm
    # condition and <= 6 times it, and takes the exact SVD only above the limit.
    controller = CascadeController(ROBOT, kind="circle")
    plant = IdealServoPlant()
    core = ControllerCore(ROBOT)
    length = ROBOT["geometry.characteristic_length"]
    goal = controller.reset()
    for k in range(400):
        out = controller.step(*plant.measure(goal, np.zeros(3)))
        goal = out["goal_position_rad"]
        if k % 50 == 49:
            jacobian, _ = core.loop_jacobian(out["pose_measured"], np.zeros(6))
            scaled = np.asarray(jacobian).reshape(24, 6)[6::3].copy()
            scaled[:, 3:] /= length
            exact = np.linalg.cond(scaled)
            frobenius = np.linalg.norm(scaled) * np.linalg.norm(np.linalg.inv(scaled))
            assert out["cond"] == pytest.approx(frobenius, rel=1e-9)
            assert exact <= out["cond"] <= 6.0 * exact
            assert out["cond"] <= ROBOT["limits.singularity_cond_max"]


def test_fmu_waits_for_a_valid_measurement_without_fault_then_faults_as_before():
    # fmpy's SSP run: every connector zero at the first step (bus_ok false), then the bus's
    # reading of zero servo registers (0 ticks = -pi rad), which no pose explains
    messages = []
    slave = instantiate(messages)
    vrs = slave.vrs
    goal_vrs = [vrs[n] for n in names("goal_position")]
    input_vrs = [vrs[n] for p in ("position", "velocity", "current") for n in names(p)]
    start_goal = slave.getReal(goal_vrs)
    assert slave.getBoolean([vrs["waiting"]]) == [True]
    slave.setReal(input_vrs, [0.0] * 18)
    slave.setBoolean([vrs["bus_ok"]], [False])
    slave.doStep(0.0, PERIOD_S)
    slave.setBoolean([vrs["bus_ok"]], [True])
    slave.setReal(input_vrs[:6], [-math.pi] * 6)
    slave.doStep(PERIOD_S, PERIOD_S)
    assert slave.getBoolean([vrs["waiting"]]) == [True]
    assert slave.getInteger([vrs["mode"]]) == [Mode.TRACKING]
    assert slave.getReal(goal_vrs) == start_goal
    slave.setReal(input_vrs[:6], start_goal)
    slave.doStep(2 * PERIOD_S, PERIOD_S)
    assert slave.getBoolean([vrs["waiting"]]) == [False]
    assert slave.getInteger([vrs["mode"]]) == [Mode.TRACKING]
    assert not messages
    slave.setReal(input_vrs[:6], [-math.pi] * 6)
    with pytest.raises(FMICallException):
        slave.doStep(3 * PERIOD_S, PERIOD_S)
    assert slave.getInteger([vrs["mode"]]) == [Mode.FAULT]
    assert "cannot be explained by the model" in " ".join(messages)
    slave.terminate()
    slave.freeInstance()


def test_fmu_nonfinite_input_before_any_valid_measurement_faults():
    messages = []
    slave = instantiate(messages)
    vrs = slave.vrs
    slave.setBoolean([vrs["bus_ok"]], [False])
    slave.setReal([vrs["velocity[2]"]], [math.inf])
    with pytest.raises(FMICallException):
        slave.doStep(0.0, PERIOD_S)
    assert slave.getInteger([vrs["mode"]]) == [Mode.FAULT]
    assert "velocity[2]" in " ".join(messages)
    slave.terminate()
    slave.freeInstance()
