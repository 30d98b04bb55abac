"""Fixtures shared by the test files: the default robot and a controller core built on it."""
import pytest

from controller.core import ControllerCore
from models.params import load_robot


@pytest.fixture(scope="module")
def robot():
    """The default robot (models/robot.toml)."""
    return load_robot()


@pytest.fixture(scope="module")
def core(robot):
    """The controller core with the default robot as its nominal model."""
    return ControllerCore(robot)
