"""Trivial.fmu: the shared FMI adaptor (fmus/common) validates, runs and refuses bad calls."""
import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu
import pytest

from cosim.master.paths import FMU_BUILD_DIR

FMU = str(FMU_BUILD_DIR / "Trivial.fmu")


def test_validates_with_no_problems():
    assert validate_fmu(FMU) == []


def test_output_is_last_input():
    signal = np.array([(0.0, 1.0), (1.0, 3.0)], dtype=[("time", float), ("u", float)])
    result = simulate_fmu(FMU, input=signal, stop_time=1.0, step_size=0.25,
                          output_interval=0.25)
    # y at the end of the step from t to t + h is u(t) (linear input ramp 1 + 2 t).
    np.testing.assert_allclose(result["y"][1:], 1.0 + 2.0 * result["time"][:-1])


def _slave(tmp_path):
    md = read_model_description(FMU)
    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(FMU, str(tmp_path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    return slave


def test_illegal_calls_are_errors_not_crashes(tmp_path):
    slave = _slave(tmp_path)
    slave.instantiate()
    with pytest.raises(FMICallException):
        slave.doStep(0.0, 0.1)            # before initialization
    with pytest.raises(FMICallException):
        slave.setReal([2], [1.0])         # an output
    with pytest.raises(FMICallException):
        slave.getReal([99])               # unknown value reference
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.doStep(0.0, -0.1)           # negative step
    slave.setReal([1], [4.5])
    slave.doStep(0.0, 0.1)
    assert slave.getReal([2]) == [4.5]
    slave.terminate()
    with pytest.raises(FMICallException):
        slave.doStep(0.1, 0.1)            # after terminate
    slave.freeInstance()


def test_wrong_guid_is_refused(tmp_path):
    md = read_model_description(FMU)
    slave = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}",
                      unzipDirectory=extract(FMU, str(tmp_path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    with pytest.raises(Exception, match="Failed to instantiate"):
        slave.instantiate()
