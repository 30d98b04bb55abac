"""Current-sense noise (``plant.current_noise_A``, ``plant.noise_seed``): its standard
deviation, its reproducibility, and that it reaches the FMU through ``robot_overrides``."""
import math

import numpy as np
import pytest

from cosim.master.slave import FmuSlave
from models import mx64
from models.params import ParameterError, load_robot
from models.plant import Rss6PlantSim
from cosim.master.paths import FMU_BUILD_DIR

STEP_S = 1e-3
NOISE_A = 0.05            # about 11 register LSB: the quantisation adds 0.03 % to the spread
REGISTERS = ("dxl_present_position", "dxl_present_speed", "dxl_present_load", "dxl_current")


def _plant(robot, overrides=None):
    plant = Rss6PlantSim(load_robot(overrides=overrides) if overrides else robot)
    plant.setup(robot.home_pose)
    return plant


def _run(plant, steps, read_every=1):
    """{step: {output: values}} of the registers and motor torques, read every `read_every`."""
    readings = {}
    for k in range(steps):
        plant.do_step(k * STEP_S, STEP_S)
        if (k + 1) % read_every == 0:
            readings[k + 1] = {name: list(plant.output_values(name))
                               for name in REGISTERS + ("motor_torque", "pose")}
    return readings


def test_noise_has_the_stated_standard_deviation(robot):
    steps = 400
    readings = _run(_plant(robot, {"plant.current_noise_A": NOISE_A}), steps)
    motor = mx64.MotorConstants.from_robot(robot)
    servo = mx64.ServoConstants.from_robot(robot)
    registers = np.array([r["dxl_current"] for r in readings.values()])
    sensed_A = mx64.current_from_register(registers, servo)
    # the noise-free current: the truth output motor_torque is torque per current × current
    true_A = np.array([r["motor_torque"] for r in readings.values()]) \
        / motor.torque_per_current_Nm_per_A
    noise_A = (sensed_A - true_A).ravel()
    n = noise_A.size
    # quantisation (uniform, 4.5 mA wide) adds its variance to the noise's
    expected_sd = math.hypot(NOISE_A, servo.current_unit_A / math.sqrt(12.0))
    # five standard errors: of the mean sd/sqrt(n), of the sample sd about sd/sqrt(2n)
    assert abs(noise_A.mean()) < 5.0 * expected_sd / math.sqrt(n)
    assert abs(noise_A.std(ddof=1) / expected_sd - 1.0) < 5.0 / math.sqrt(2.0 * n)


def test_same_seed_same_sequence_whatever_is_read(robot):
    overrides = {"plant.current_noise_A": NOISE_A, "plant.noise_seed": 7}
    every_step = _run(_plant(robot, overrides), 60)
    every_third = _run(_plant(robot, overrides), 60, read_every=3)
    assert every_third == {k: every_step[k] for k in every_third}
    other_seed = _run(_plant(robot, {**overrides, "plant.noise_seed": 8}), 60)
    assert [r["dxl_current"] for r in other_seed.values()] \
        != [r["dxl_current"] for r in every_step.values()]


def test_noise_touches_only_the_current_register(robot):
    noisy = _run(_plant(robot, {"plant.current_noise_A": NOISE_A}), 30)
    quiet = _run(_plant(robot), 30)
    for k in quiet:
        for name in ("dxl_present_position", "dxl_present_speed", "dxl_present_load",
                     "motor_torque", "pose"):
            assert noisy[k][name] == quiet[k][name], (k, name)
    assert any(noisy[k]["dxl_current"] != quiet[k]["dxl_current"] for k in quiet)


@pytest.mark.parametrize("overrides, message", [
    ({"plant.current_noise_A": -0.01}, "plant.current_noise_A"),
    ({"plant.current_noise_A": float("inf")}, "plant.current_noise_A"),
    ({"plant.noise_seed": 0.5}, "plant.noise_seed"),
    ({"plant.noise_seed": -1}, "plant.noise_seed"),
])
def test_bad_noise_parameters_are_refused(overrides, message):
    with pytest.raises(ParameterError, match=message):
        load_robot(overrides=overrides)


def test_fmu_takes_the_noise_through_robot_overrides(robot):
    text = f"plant.current_noise_A={NOISE_A}; plant.noise_seed=3"
    python = _run(_plant(robot, {"plant.current_noise_A": NOISE_A, "plant.noise_seed": 3}), 20)
    slave = FmuSlave("plant", FMU_BUILD_DIR / "Rss6Plant.fmu")
    try:
        slave.setup(0.0, None, {"robot_overrides": text})
        slave.start()
        group = slave.group([f"dxl_current[{i}]" for i in range(1, 7)])
        for k in range(20):
            slave.do_step(k * STEP_S, STEP_S)
            assert slave.get(group) == python[k + 1]["dxl_current"], k
    finally:
        slave.end()
