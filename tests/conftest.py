"""Fixtures shared by the test files: the default robot and a controller core built on it."""
import pytest

from controller.core import ControllerCore
from cosim.master.contracts import CONTRACTS
from cosim.master.stubs import build_stub_fmu
from models.params import load_robot


@pytest.fixture(scope="module")
def robot():
    """The default robot (models/robot.toml)."""
    return load_robot()


@pytest.fixture(scope="module")
def core(robot):
    """The controller core with the default robot as its nominal model."""
    return ControllerCore(robot)


@pytest.fixture(scope="session")
def stubs(tmp_path_factory):
    """One stub FMU per role that satisfies its contract (cosim.master.stubs), built once."""
    folder = tmp_path_factory.mktemp("stubs")
    return {role: build_stub_fmu(role, folder) for role in CONTRACTS}
