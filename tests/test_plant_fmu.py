"""Rss6Plant.fmu: valid FMI 2.0, runs under fmpy, matches the Python plant, reports bad input."""
import math
from ctypes import byref

import numpy as np
import pytest
from fmpy import calloc, extract, free, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

from models.params import load_robot
from models.plant import Rss6PlantSim
from cosim.master.paths import FMU_BUILD_DIR

FMU_PATH = FMU_BUILD_DIR / "Rss6Plant.fmu"


# fmpy's native logger proxy keeps ONE Python logger for the whole process (the last one
# registered). A per-test logger would be called after it is garbage collected (a crash in a
# later, unrelated FMU test), so the callbacks live as long as the process and route the
# messages to the newest Instance.
_MESSAGE_SINK: list[list] = []
_CALLBACKS: list = []


def _log_to_sink(environment, instance, status, category, message):
    if _MESSAGE_SINK:
        _MESSAGE_SINK[0].append((status, message.decode()))


def _process_callbacks():
    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_log_to_sink)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


class Instance:
    """An FMU2Slave with a logger that keeps the messages."""

    def __init__(self, tmp_path, strings=None, integers=None):
        self.description = read_model_description(FMU_PATH)
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.messages = []
        _MESSAGE_SINK[:] = [self.messages]
        callbacks = _process_callbacks()
        self.fmu = FMU2Slave(guid=self.description.guid,
                             unzipDirectory=extract(FMU_PATH, unzipdir=tmp_path / "unzip"),
                             modelIdentifier=self.description.coSimulation.modelIdentifier,
                             instanceName="plant")
        self.fmu.instantiate(callbacks=callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in (strings or {}).items():
            self.fmu.setString([self.refs[name]], [value])
        for name, value in (integers or {}).items():
            self.fmu.setInteger([self.refs[name]], [value])
        self.fmu.exitInitializationMode()

    def errors(self):
        return [text for status, text in self.messages if status >= 3]

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def test_fmu_validates_with_no_problems():
    assert FMU_PATH.exists(), "run `make setup` first"
    assert validate_fmu(str(FMU_PATH)) == []


def test_every_variable_has_a_description_and_every_real_a_unit():
    description = read_model_description(FMU_PATH)
    names = {v.name for v in description.modelVariables}
    for name in ("dxl_goal_position[6]", "ext_force[3]", "ext_body", "dxl_current[6]",
                 "pose[6]", "joint_torque[6]", "true_wrench[6]", "contact_point[3]",
                 "constraint_error", "robot_file", "robot_overrides", "substeps"):
        assert name in names
    for variable in description.modelVariables:
        assert variable.description
        if variable.type == "Real":
            assert variable.unit, variable.name


def test_simulate_fmu_matches_the_python_plant():
    result = simulate_fmu(str(FMU_PATH), stop_time=0.05, step_size=1e-3, output_interval=1e-3,
                          start_values={"substeps": 2},
                          output=["pose[3]", "joint_torque[1]", "constraint_error",
                                  "dxl_present_position[1]"])
    robot = load_robot()
    plant = Rss6PlantSim(robot, substeps=2)
    plant.setup(robot.home_pose)
    plant.advance(0.05, 1e-3)
    last = result[-1]
    assert last["time"] == pytest.approx(0.05)
    assert last["constraint_error"] < 1e-10
    assert last["pose[3]"] == pytest.approx(plant.get("pose[3]"), abs=1e-12)
    assert last["joint_torque[1]"] == pytest.approx(plant.get("joint_torque[1]"), rel=1e-6)
    assert last["dxl_present_position[1]"] == plant.get("dxl_present_position[1]")


@pytest.mark.parametrize("name, value, fragment", [
    ("ext_force[2]", math.nan, "ext_force[2]: must be finite"),
    ("dxl_goal_position[3]", 5000, "dxl_goal_position[3]: goal position register must be in 0..4095"),
    ("ext_body", 14, "ext_body: body index must be"),
])
def test_bad_input_is_logged_and_refused(tmp_path, name, value, fragment):
    instance = Instance(tmp_path)
    instance.fmu.doStep(0.0, 1e-3)
    setter = instance.fmu.setReal if isinstance(value, float) else instance.fmu.setInteger
    setter([instance.refs[name]], [value])
    with pytest.raises(FMICallException, match="error"):
        instance.fmu.doStep(1e-3, 1e-3)
    assert any(fragment in text for text in instance.errors()), instance.messages
    with pytest.raises(FMICallException, match="error"):        # the instance stays refused
        instance.fmu.doStep(1e-3, 1e-3)
    assert "not allowed in state" in instance.errors()[-1]
    instance.fmu.freeInstance()


@pytest.mark.parametrize("strings, fragment", [
    ({"robot_file": "/nonexistent/robot.toml"}, "parameter file not found"),
    ({"robot_overrides": "inertia.platform.mass=-1"}, "inertia.platform.mass"),
    ({"robot_overrides": "no.such.key=1"}, "no.such.key"),
    ({"robot_overrides": "{not json"}, "robot_overrides: not valid JSON"),
])
def test_bad_parameters_are_logged_and_refused(tmp_path, strings, fragment):
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode failed"):
        Instance(tmp_path, strings=strings)
    errors = [text for status, text in _MESSAGE_SINK[0] if status >= 3]
    assert any(fragment in text for text in errors), errors


def test_overrides_reach_the_true_robot(tmp_path):
    overrides = {"inertia.platform.mass": 0.7}
    instance = Instance(tmp_path, strings={"robot_overrides": '{"inertia.platform.mass": 0.7}'})
    plants = {}
    for key, robot in (("heavy", load_robot(overrides=overrides)), ("default", load_robot())):
        plants[key] = Rss6PlantSim(robot)
        plants[key].setup(robot.home_pose)
    for k in range(20):
        instance.fmu.doStep(k * 1e-3, 1e-3)
        for plant in plants.values():
            plant.do_step(k * 1e-3, 1e-3)
    z_fmu = instance.fmu.getReal([instance.refs["pose[3]"]])[0]
    instance.close()
    assert z_fmu == pytest.approx(plants["heavy"].get("pose[3]"), abs=1e-12)
    assert abs(z_fmu - plants["default"].get("pose[3]")) > 1e-5   # the heavier platform sags more


def test_the_fmu_steps_from_a_thread_that_is_not_the_interpreters_main_thread():
    # Python's lock is taken with the GILState API on whatever thread calls: a worker thread
    # (as a threaded master would use) must not wait for a lock its own thread holds
    import threading

    results = []
    worker = threading.Thread(target=lambda: results.append(simulate_fmu(
        str(FMU_PATH), stop_time=0.01, step_size=1e-3, output=["pose[3]"])), daemon=True)
    worker.start()
    worker.join(timeout=120)
    assert not worker.is_alive(), "the FMU hung in a worker thread"
    assert 0.2 < results[0][-1]["pose[3]"] < 0.3
