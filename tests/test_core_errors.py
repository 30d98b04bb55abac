"""Controller core bad input: each failure is a named exception with a clear message."""
import ctypes

import numpy as np
import pytest

import controller.core as core_module
from controller.core import (BadModel, ControllerCore, ControllerCoreError, JointLimitViolation,
                             LibraryNotBuilt, NoConvergence, NonFiniteInput, NoState,
                             SingularConfiguration, UnreachablePose)
from models.params import DEFAULT_ROBOT_FILE, ParameterError, load_robot


def test_every_error_is_a_controller_core_error():
    for error in (BadModel, JointLimitViolation, LibraryNotBuilt, NoConvergence, NonFiniteInput,
                  NoState, SingularConfiguration, UnreachablePose):
        assert issubclass(error, ControllerCoreError)


def test_nan_pose_is_named(robot, core):
    pose = robot.home_pose.copy()
    pose[4] = np.nan
    zeros = np.zeros(6)
    for call in (lambda: core.ik(pose), lambda: core.check_pose(pose),
                 lambda: core.loop_jacobian(pose, zeros),
                 lambda: core.expected_torques(pose, zeros, zeros),
                 lambda: core.forward_kinematics(zeros, pose)):
        with pytest.raises(NonFiniteInput, match="RSS6_ERR_NONFINITE_INPUT at .*nan"):
            call()
    with pytest.raises(NonFiniteInput):
        core.force_monitor(zeros, zeros, zeros, np.full(6, np.inf), robot.home_pose)


def test_unreachable_pose_names_the_leg(robot, core):
    with pytest.raises(UnreachablePose, match=r"pose \[.*0\.6.*\], leg 1 \(elbow"):
        core.ik([0.0, 0.0, 0.6, 0.0, 0.0, 0.0])
    with pytest.raises(UnreachablePose, match=r"pose \[.*-0\.3.*\], leg \d \("):
        core.ik([0.0, -0.3, 0.25, 0.0, 0.0, 0.0])


def test_joint_limit_names_the_joint(robot):
    q = ControllerCore(robot).ik(robot.home_pose)
    crank_high_deg = np.degrees(q[6]) - 1.0  # home's crank angle just outside the range
    tight = ControllerCore(load_robot(
        overrides={"limits.crank_angle_deg": [-70.0, crank_high_deg]}))
    with pytest.raises(JointLimitViolation, match=r"leg 1 \(crank angle theta1\)"):
        tight.ik(robot.home_pose)
    with pytest.raises(JointLimitViolation):
        tight.check_pose(robot.home_pose)
    np.testing.assert_array_equal(tight.ik(robot.home_pose, check_limits=False), q)


def test_torsional_singularity_is_reported_with_its_condition(robot, core):
    # det G_u changes sign as the raised platform twists: bisect yaw to the singularity
    def actuated_determinant(yaw):
        G, _ = core.loop_jacobian([0.0, 0.0, 0.3, 0.0, 0.0, yaw], np.zeros(6))
        return np.linalg.det(G[6::3])

    low, high = 1.3, 1.5
    assert actuated_determinant(low) * actuated_determinant(high) < 0.0
    for _ in range(40):
        middle = 0.5 * (low + high)
        if actuated_determinant(low) * actuated_determinant(middle) <= 0.0:
            high = middle
        else:
            low = middle
    pose = np.array([0.0, 0.0, 0.3, 0.0, 0.0, low])
    with pytest.raises(SingularConfiguration, match="cond.* > singularity_cond_max") as caught:
        core.expected_torques(pose, np.zeros(6), np.zeros(6))
    assert caught.value.cond > 1e6
    with pytest.raises(SingularConfiguration):
        crank_angles = core.ik(pose, check_limits=False)[6::3]
        core.force_monitor(crank_angles, np.zeros(6), np.zeros(6), np.zeros(6), pose)


def test_stretched_leg_is_a_singular_leg_jacobian(robot, core):
    # at the edge of reach on the home vertical every leg stretches (theta2 -> 0)
    reachable, unreachable = robot.home_pose[2], 0.6
    for _ in range(80):
        middle = 0.5 * (reachable + unreachable)
        try:
            core.loop_jacobian([0.0, 0.0, middle, 0.0, 0.0, 0.0], np.zeros(6))
            reachable = middle
        except UnreachablePose:
            unreachable = middle
        except SingularConfiguration as error:
            assert "elbow angle theta2" in str(error)
            return
    pytest.fail(f"no singular leg Jacobian found up to z = {reachable}")


def test_condition_threshold_is_the_model_s(robot):
    cond = ControllerCore(robot).check_pose(robot.home_pose)
    strict = ControllerCore(load_robot(overrides={"limits.singularity_cond_max": 0.5 * cond + 0.5}))
    with pytest.raises(SingularConfiguration) as caught:
        strict.check_pose(robot.home_pose)
    assert caught.value.cond == pytest.approx(cond, rel=1e-12)


def test_forward_kinematics_from_an_unreachable_guess(robot, core):
    crank_angles = core.ik(robot.home_pose)[6::3]
    with pytest.raises(UnreachablePose, match=r"pose guess \[.*0\.6.*\], leg \d"):
        core.forward_kinematics(crank_angles, [0.0, 0.0, 0.6, 0.0, 0.0, 0.0])


def test_wrench_needs_an_evaluated_pose(robot):
    with pytest.raises(NoState, match="RSS6_ERR_NO_STATE"):
        ControllerCore(robot).estimate_wrench(np.zeros(6), np.zeros(6))


def test_wrong_shapes_are_named(core):
    with pytest.raises(ValueError, match="pose_rate: expected shape"):
        core.loop_jacobian(np.zeros(6), np.zeros(5))


def test_malformed_parameter_file_is_named(tmp_path):
    broken = tmp_path / "robot.toml"
    broken.write_text(DEFAULT_ROBOT_FILE.read_text().replace("rod_length = 0.22",
                                                             "rod_length = -0.22"))
    with pytest.raises(ParameterError, match="geometry.rod_length"):
        ControllerCore(load_robot(broken))


def test_parameters_invalid_for_the_c_model(robot):
    with pytest.raises(BadModel, match="not valid for the C controller model"):
        ControllerCore(load_robot(overrides={"limits.rod_tilt_deg": [-90.0, 35.0]}))


def test_missing_library_says_to_build(robot, monkeypatch, tmp_path):
    monkeypatch.setattr(core_module, "LIBRARY_PATH", tmp_path / "librss6ctl.so")
    with pytest.raises(LibraryNotBuilt, match="make setup"):
        ControllerCore(robot)


def test_the_model_mirror_is_checked_field_by_field():
    # Two fields of one size swapped, or an int read as a float: the sizes alone agree.
    lib = core_module.load_library()
    fields = list(core_module._Model._fields_)
    swapped = fields[:3] + [fields[4], fields[3]] + fields[5:]        # l1 and l2
    retyped = [(name, ctypes.c_float if name == "elbow" else kind) for name, kind in fields]
    for changed, name in ((swapped, "rod_length_m"), (retyped, "elbow")):
        mirror = type("Mirror", (ctypes.Structure,), {"_fields_": changed})
        assert ctypes.sizeof(mirror) == lib.rss6_model_size()
        with pytest.raises(ControllerCoreError, match=name):
            core_module.check_mirror(mirror, lib.rss6_model_layout(), "rss6_model")


def test_a_plain_mapping_of_robot_keys_configures_the_core(robot):
    pose = robot.home_pose + np.array([0.01, 0.0, 0.0, 0.0, 0.02, 0.0])
    np.testing.assert_array_equal(ControllerCore(dict(robot.values)).ik(pose),
                                  ControllerCore(robot).ik(pose))
