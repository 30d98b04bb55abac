"""Force monitor: collision vs interaction, recovery, hysteresis, full-body projection.

The cascade runs against an ideal servo plant built from the real controller core: the crank
angles follow the goal one period late, and the currents are what the nominal model needs
for that motion plus an external force (virtual work: tau = u - G_u^-T J_c^T F).
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from controller.cascade import (CascadeConfigurationError, CascadeController, CascadeFault,
                                Mode, Monitor)
from controller.core import ControllerCore
from models.params import load_robot

# The ideal servo plant below has no static deflection and no friction, so there is nothing
# to compensate and the controller models none (friction has its own tests,
# test_estimators.py); the monitor's timing is tested unfiltered (the filter has its own test).
ROBOT = load_robot(overrides={"controller.deflection_compensation": 0.0,
                              "controller.filter.current_time_constant": 0.0,
                              "controller.friction.coulomb": [0.0] * 6,
                              "controller.friction.viscous": [0.0] * 6})
PERIOD_S = ROBOT["bus.control_period_s"]
HOME = ROBOT.home_pose
CORE = ControllerCore(ROBOT)
NO_FORCE = np.zeros(3)


def rotation(pose):
    roll, pitch, yaw = pose[3:]
    cr, sr, cp, sp, cy, sy = (np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch),
                              np.cos(yaw), np.sin(yaw))
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


def point_B(pose, point_P):
    return pose[:3] + rotation(pose) @ point_P


def projected_wrench(pose, point_P, force_B):
    """J_c^T F with J_c = d(point)/dy by central differences (virtual work)."""
    jacobian = np.zeros((3, 6))
    for j in range(6):
        step = np.zeros(6)
        step[j] = 1e-7
        jacobian[:, j] = (point_B(pose + step, point_P) - point_B(pose - step, point_P)) / 2e-7
    return jacobian.T @ force_B


class IdealServoPlant:
    """Cranks at the last goal; currents of the nominal model plus an external force (and
    `friction(crank_rates)`, N m, the drives' friction, if given)."""

    def __init__(self, noise_A=0.0, seed=0, friction=None):
        self.history = [HOME.copy(), HOME.copy()]
        self.gain = ROBOT.array("controller.torque_per_current")
        self.offset = ROBOT.array("controller.torque_offset")
        self.noise_A = noise_A
        self.rng = np.random.default_rng(seed)
        self.friction = friction

    def measure(self, goal, force_B, point_P=np.zeros(3)):
        pose = CORE.forward_kinematics(goal, self.history[-1])
        rate = (pose - self.history[-1]) / PERIOD_S
        acc = (pose - 2 * self.history[-1] + self.history[-2]) / PERIOD_S ** 2
        self.history = [self.history[-1], pose]
        u, _ = CORE.expected_torques(pose, rate, acc)
        jacobian, _ = CORE.loop_jacobian(pose, rate)
        crank_jacobian = np.asarray(jacobian).reshape(24, 6)[6::3]
        tau = u - np.linalg.solve(crank_jacobian.T, projected_wrench(pose, point_P, force_B))
        if self.friction is not None:
            tau = tau + self.friction(crank_jacobian @ rate)
        current = (tau - self.offset) / self.gain
        current += self.rng.uniform(-self.noise_A, self.noise_A, 6)
        return goal, crank_jacobian @ rate, current


def run(controller, force_at, seconds, plant=None, point_P=np.zeros(3)):
    """Step the loop; force_at(t) gives the force in B. Returns the per-step outputs."""
    plant = plant or IdealServoPlant()
    goal = controller.reset()
    outputs = []
    for k in range(int(round(seconds / PERIOD_S))):
        out = controller.step(*plant.measure(goal, force_at(k * PERIOD_S), point_P))
        goal = out["goal_position_rad"]
        outputs.append(out)
    return outputs


def modes(outputs):
    return np.array([o["mode"] for o in outputs])


def first(outputs, mode):
    return int(np.argmax(modes(outputs) == mode))


def test_short_pulse_is_a_collision_and_halts():
    onset, width = 1.2, 0.02
    pulse = lambda t: np.array([10.0, 0, 0]) if onset <= t < onset + width else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="circle"), pulse, 2.0)
    k_onset = int(round(onset / PERIOD_S))
    k_stop = first(outputs, Mode.COLLISION_STOP)
    assert 0 <= (k_stop - k_onset) * PERIOD_S <= 0.02
    assert Mode.COMPLIANT not in modes(outputs)
    resume_ticks = int(round(ROBOT["controller.monitor.resume_time"] / PERIOD_S))
    stopped = outputs[k_stop:k_onset + resume_ticks]
    assert np.all(modes(stopped) == Mode.COLLISION_STOP)
    for out in stopped:
        assert_allclose(out["goal_position_rad"], stopped[0]["goal_position_rad"], atol=0)


def test_collision_resumes_tracking_where_it_stopped():
    pulse = lambda t: np.array([0, 8.0, 0]) if 1.1 <= t < 1.12 else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="circle"), pulse, 1.8)
    k_stop = first(outputs, Mode.COLLISION_STOP)
    k_resume = k_stop + first(outputs[k_stop:], Mode.TRACKING)
    assert k_resume > k_stop
    step_m = np.linalg.norm(outputs[k_resume]["pose_cmd"] - outputs[k_resume - 1]["pose_cmd"])
    assert step_m < 2 * 0.025 * 2.0 * PERIOD_S


class SpringServoPlant(IdealServoPlant):
    """The ideal plant with compliant, damped servos: each period the platform moves a
    fraction `lag` of the way to the goal's pose plus compliance * F."""

    compliance_m_per_N = 1e-4
    lag = 0.3

    def __init__(self):
        super().__init__()
        self.pose = HOME.copy()

    def measure(self, goal, force_B, point_P=np.zeros(3)):
        target = CORE.forward_kinematics(goal, self.pose)
        target[:3] += self.compliance_m_per_N * force_B
        self.pose = self.pose + self.lag * (target - self.pose)
        return super().measure(CORE.ik(self.pose)[6::3], force_B, point_P)


def test_collision_stop_yields_while_the_force_lasts_then_holds_and_recovers_smoothly():
    # A 10 N push along x for 30 ms (shorter than the collision window) while tracking: the
    # stop follows the measured pose while the force is present (it gives way instead of
    # pulling back against it), holds where the force left the platform, and after
    # resume_time recovers to the pose held before the stop without a jump, then tracks.
    onset, width, force = 1.2, 0.03, np.array([10.0, 0.0, 0.0])
    pulse = lambda t: force if onset <= t < onset + width else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="circle"), pulse, 3.0, plant=SpringServoPlant())
    mode = modes(outputs)
    k_stop = first(outputs, Mode.COLLISION_STOP)
    k_recover = k_stop + first(outputs[k_stop:], Mode.RECOVERING)
    k_resume = k_recover + first(outputs[k_recover:], Mode.TRACKING)
    assert k_stop < k_recover < k_resume
    # the resume is not taken for another collision (a command step would set one off)
    assert np.all(mode[k_resume:] == Mode.TRACKING)
    assert np.all(mode[k_stop:k_recover] == Mode.COLLISION_STOP)
    hold = outputs[k_stop - 1]["pose_cmd"]
    k_gone = int(round((onset + width) / PERIOD_S)) + 2   # force off, measured one period late
    held = [o["pose_cmd"] for o in outputs[k_gone + 10:k_recover]]
    for pose in held:   # held still once the force is gone
        assert_allclose(pose, held[0], atol=0)
    displacement = held[0][:3] - hold[:3]
    spring = SpringServoPlant.compliance_m_per_N * force[0]
    assert displacement[0] > spring   # gave way beyond a stiff hold's deflection
    assert np.linalg.norm(displacement[1:]) < 0.3 * displacement[0]
    steps = [np.linalg.norm(outputs[k]["pose_cmd"][:3] - outputs[k - 1]["pose_cmd"][:3])
             for k in range(k_gone + 10, len(outputs))]
    assert max(steps) < 2 * 0.025 * 2.0 * PERIOD_S   # recovery and resume: no jump
    # recovered to the path where it was left: the command ran lead_time ahead of it
    lead_ticks = int(round(ROBOT["controller.trajectory.lead_time"] / PERIOD_S))
    path_at_stop = outputs[k_stop - 1 - lead_ticks]["pose_cmd"]
    assert_allclose(outputs[k_resume - 1]["pose_cmd"][:3], path_at_stop[:3],
                    atol=ROBOT["controller.monitor.recovery_tolerance_position"])


def test_tracking_resumes_from_rest_and_ramps_up_to_the_path_speed_over_blend_in_time():
    # After a stop the trajectory clock restarts at rest (quintic rate ramp over
    # blend_in_time) instead of at the circle's full speed a w (a speed step the plant's
    # monitor took for a second collision 14 ms after the resume).
    pulse = lambda t: np.array([0, 8.0, 0]) if 1.1 <= t < 1.12 else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="circle"), pulse, 3.4)
    k_stop = first(outputs, Mode.COLLISION_STOP)
    k_resume = k_stop + first(outputs[k_stop:], Mode.TRACKING)
    assert np.all(modes(outputs[k_resume:]) == Mode.TRACKING)
    position = np.array([o["pose_cmd"][:3] for o in outputs])
    speed = np.linalg.norm(np.diff(position, axis=0), axis=1) / PERIOD_S
    path_speed = 0.025 * 2.0
    ramp_ticks = int(round(ROBOT["controller.trajectory.blend_in_time"] / PERIOD_S))
    assert speed[k_resume:k_resume + 10].max() < 0.01 * path_speed
    assert speed[k_resume + ramp_ticks // 2] == pytest.approx(0.5 * path_speed, rel=0.05)
    assert_allclose(speed[k_resume + ramp_ticks + 5:], path_speed, rtol=0.01)
    # the path itself is unchanged: still the circle of radius a about home, once the ramp
    # has faded out what the recovery left within its tolerance
    radius = np.linalg.norm(position[k_resume:, :2] - HOME[:2], axis=1)
    tolerance_m = ROBOT["controller.monitor.recovery_tolerance_position"]
    assert_allclose(radius[:ramp_ticks], 0.025, atol=tolerance_m)
    assert_allclose(radius[ramp_ticks:], 0.025, rtol=1e-9)


def test_persistent_force_complies_then_recovers_to_the_pose_held_before():
    force = np.array([5.0, 0.0, 0.0])
    push = lambda t: force if 0.2 <= t < 1.7 else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="hold"), push, 3.6)
    sequence = [m for i, m in enumerate(modes(outputs)) if i == 0 or m != modes(outputs)[i - 1]]
    assert sequence == [Mode.TRACKING, Mode.COLLISION_STOP, Mode.COMPLIANT, Mode.RECOVERING,
                        Mode.TRACKING]
    k_comply = first(outputs, Mode.COMPLIANT)
    window = ROBOT["controller.monitor.collision_window"]
    assert abs(k_comply * PERIOD_S - (0.2 + window)) <= 2 * PERIOD_S
    stiffness = ROBOT.array("controller.impedance.stiffness")
    before_release = outputs[int(1.7 / PERIOD_S) - 1]
    assert_allclose(before_release["pose_cmd"] - HOME, np.r_[force, 0, 0, 0] / stiffness,
                    rtol=0, atol=2e-4)
    # the estimate also holds the robot's own inertial force while it still settles
    assert_allclose(before_release["wrench_est"], np.r_[force, 0, 0, 0], atol=1e-4 * 5.0)
    assert_allclose(outputs[-1]["pose_cmd"], HOME,
                    atol=ROBOT["controller.monitor.recovery_tolerance_position"])


@pytest.mark.parametrize("force", [np.array([0.0, -4.0, 0.0]), np.array([0.0, 0.0, -4.0])])
def test_force_off_centre_moves_its_point_along_the_force(force):
    point_P = np.array([0.1, 0.0, 0.0])
    push = lambda t: force if t >= 0.2 else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="hold"), push, 1.1, point_P=point_P)
    assert outputs[-1]["mode"] == Mode.COMPLIANT
    motion = point_B(outputs[-1]["pose_cmd"], point_P) - point_B(HOME, point_P)
    cosine = motion @ force / (np.linalg.norm(motion) * np.linalg.norm(force))
    assert cosine > np.cos(np.radians(10.0))
    assert np.linalg.norm(motion) > 0.005


def test_noisy_currents_do_not_trigger():
    lsb_A = ROBOT["servo.current_unit_A"]
    outputs = run(CascadeController(ROBOT, kind="circle"), lambda t: NO_FORCE, 1.5,
                  plant=IdealServoPlant(noise_A=3 * lsb_A, seed=3))
    assert np.all(modes(outputs) == Mode.TRACKING)
    assert max(np.linalg.norm(o["wrench_est"][:3]) for o in outputs) > 0.1


def test_hysteresis_does_not_chatter():
    monitor = Monitor(ROBOT)
    on = ROBOT["controller.monitor.force_threshold_on"]
    off = ROBOT["controller.monitor.force_threshold_off"]
    rng = np.random.default_rng(7)
    middle, spread = (on + off) / 2, 0.45 * (on - off)
    pushed = [monitor.update([on + 1.0, 0, 0, 0, 0, 0]) for _ in range(100)]
    assert pushed[-1] == Mode.COMPLIANT
    noisy = middle + rng.uniform(-spread, spread, 2000)
    assert np.count_nonzero(np.diff(noisy > middle)) > 100  # a single threshold would chatter
    assert all(monitor.update([f, 0, 0, 0, 0, 0]) == Mode.COMPLIANT for f in noisy)
    quiet = off / 2 + rng.uniform(-0.4 * off, 0.4 * off, 200)
    seen = [monitor.update([f, 0, 0, 0, 0, 0]) for f in quiet]
    assert seen[-1] == Mode.RECOVERING
    assert np.count_nonzero(np.diff(np.array(seen)) != 0) == 1
    assert monitor.update([0.0] * 6, deviation_at_rest=True) == Mode.TRACKING


def test_noise_below_threshold_never_stops_tracking():
    monitor = Monitor(ROBOT)
    on = ROBOT["controller.monitor.force_threshold_on"]
    rng = np.random.default_rng(11)
    noise = rng.uniform(-0.55 * on, 0.55 * on, (3000, 3))  # |F| < 0.96 on
    assert all(monitor.update(np.r_[f, 0, 0, 0]) == Mode.TRACKING for f in noise)


def test_filtered_currents_detect_later_and_settle_to_the_same_estimate():
    force = np.array([0.0, 0.0, 6.0])
    push = lambda t: force if t >= 0.2 else NO_FORCE
    delays = []
    for time_constant in (0.0, 0.004):
        controller = CascadeController(
            ROBOT, kind="hold",
            overrides={"controller.filter.current_time_constant": time_constant})
        outputs = run(controller, push, 1.8)
        delays.append((first(outputs, Mode.COLLISION_STOP) - int(round(0.2 / PERIOD_S)))
                      * PERIOD_S)
        assert_allclose(outputs[-1]["wrench_est"], np.r_[force, 0, 0, 0], atol=1e-3)
    assert delays[0] < delays[1] <= 0.02


def test_infeasible_pose_is_clamped_and_reported():
    # A large sustained lift makes the compliant pose leave the workspace.
    lift = lambda t: np.array([0.0, 0.0, 80.0]) if t >= 0.2 else NO_FORCE
    outputs = run(CascadeController(ROBOT, kind="hold"), lift, 1.0)
    clamped = [o["clamped"] for o in outputs]
    assert not clamped[0] and clamped[-1]
    k = clamped.index(True)
    assert_allclose(outputs[-1]["pose_cmd"], outputs[k - 1]["pose_cmd"], atol=0)
    assert outputs[-1]["pose_cmd"][2] > HOME[2] + 0.05
    CORE.check_pose(outputs[-1]["pose_cmd"])  # the held pose is feasible (raises otherwise)


def test_nonfinite_input_latches_fault_and_holds():
    controller = CascadeController(ROBOT, kind="circle")
    plant = IdealServoPlant()
    goal = controller.reset()
    for _ in range(600):
        goal = controller.step(*plant.measure(goal, NO_FORCE))["goal_position_rad"]
    position, rate, current = plant.measure(goal, NO_FORCE)
    current[2] = np.nan
    with pytest.raises(CascadeFault, match="NONFINITE"):
        controller.step(position, rate, current)
    held = controller.step(*plant.measure(goal, NO_FORCE))
    assert held["mode"] == Mode.FAULT
    assert_allclose(held["goal_position_rad"], goal, atol=0)


def test_invalid_bus_measurements_are_skipped():
    controller = CascadeController(ROBOT, kind="hold")
    plant = IdealServoPlant()
    goal = controller.reset()
    for _ in range(100):
        position, rate, current = plant.measure(goal, np.array([20.0, 0, 0]))
        out = controller.step(position, rate, current, bus_ok=False)
        goal = out["goal_position_rad"]
    assert out["mode"] == Mode.TRACKING


@pytest.mark.parametrize("key, value, named", [
    ("controller.monitor.force_threshold_off", 5.0, "force_threshold_on"),
    ("controller.monitor.moment_threshold_off", 0.0, "moment_threshold_off"),
    ("controller.monitor.collision_window", 0.001, "collision_window"),
    ("controller.monitor.release_time", -1.0, "release_time")])
def test_bad_monitor_parameters_are_named(key, value, named):
    with pytest.raises(CascadeConfigurationError, match=named):
        CascadeController(ROBOT, overrides={key: value})


def test_forces_during_startup_are_ignored():
    monitor = Monitor(ROBOT)
    startup_ticks = int(round(ROBOT["controller.monitor.startup_time"] / PERIOD_S))
    weight = [0.0, 0.0, -6.0, 0.0, 0.0, 0.0]  # currents still at 0: the estimate shows weight
    assert all(monitor.update(weight) == Mode.TRACKING for _ in range(startup_ticks))
    assert [monitor.update(weight) for _ in range(10)][-1] == Mode.COLLISION_STOP


def test_waits_for_a_valid_measurement_holding_the_start_then_runs_as_if_started_then():
    # fmpy's SSP run starts every connector at zero: first no bus (bus_ok false), then the
    # bus's reading of zero servo registers (0 ticks = -pi rad), which no pose explains
    controller = CascadeController(ROBOT, kind="circle")
    start_goal = controller.reset()
    zeros, unreachable = np.zeros(6), np.full(6, -np.pi)
    for position, bus_ok in ((zeros, False), (unreachable, True), (unreachable, True)):
        out = controller.step(position, zeros, zeros, bus_ok=bus_ok)
        assert out["waiting"] and out["mode"] == Mode.TRACKING
        assert_allclose(out["goal_position_rad"], start_goal, atol=0)
        assert_allclose(out["pose_cmd"], HOME, atol=0)  # the trajectory clock has not started
        assert_allclose(out["wrench_est"], np.zeros(6), atol=0)
    # from the first valid measurement on it equals a controller that never waited
    fresh = CascadeController(ROBOT, kind="circle")
    fresh.reset()
    plants = [IdealServoPlant(), IdealServoPlant()]
    goals = [start_goal, start_goal]
    for _ in range(300):
        outs = [c.step(*p.measure(g, NO_FORCE)) for c, p, g in zip((controller, fresh), plants,
                                                                    goals)]
        assert not outs[0]["waiting"] and not outs[1]["waiting"]
        for key in ("goal_position_rad", "pose_cmd", "wrench_est", "tau_diff_Nm"):
            assert_allclose(outs[0][key], outs[1][key], atol=0, err_msg=key)
        assert outs[0]["mode"] == outs[1]["mode"]
        goals = [o["goal_position_rad"] for o in outs]
    assert not np.allclose(goals[0], start_goal)  # the circle moved the goals
    # once it has measured, an unexplainable reading latches FAULT exactly as before
    with pytest.raises(CascadeFault):
        controller.step(unreachable, zeros, zeros)
    assert controller.step(*plants[0].measure(goals[0], NO_FORCE))["mode"] == Mode.FAULT


def test_nonfinite_input_while_waiting_still_faults():
    controller = CascadeController(ROBOT, kind="hold")
    controller.reset()
    zeros = np.zeros(6)
    with pytest.raises(CascadeFault, match="NONFINITE"):
        controller.step(zeros, np.full(6, np.inf), zeros, bus_ok=False)
    assert controller.step(zeros, zeros, zeros, bus_ok=False)["mode"] == Mode.FAULT
