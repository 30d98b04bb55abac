"""Energy: lossless plant with spring drives conserves kinetic + gravity + spring energy."""
import numpy as np

from models.params import load_robot
from models.plant import Rss6PlantSim


def test_free_oscillation_conserves_energy():
    robot = load_robot()
    # Motors replaced by ideal springs about their home angles, no friction or electrics;
    # spectral radius 1 is the trapezoidal rule, which has no numerical dissipation.
    plant = Rss6PlantSim(robot, drive="spring", spring_stiffness_Nm_per_rad=20.0,
                         spring_damping_Nms=0.0, friction=False, spectral_radius=1.0)
    plant.setup(robot.home_pose + np.array([0.01, -0.005, 0.012, 0.05, -0.03, 0.04]))
    energy_start = sum(plant.mechanical_energy_J())
    energies, kinetic = [], []
    for _ in range(2000):
        plant.do_step(plant.time_s, 1e-3)
        parts = plant.mechanical_energy_J()
        energies.append(sum(parts))
        kinetic.append(parts[0])
    drift = np.abs(np.array(energies) - energy_start).max()
    # The energy that oscillates is the kinetic peak; measure against it, not against a datum.
    assert max(kinetic) > 0.05
    assert drift < 1e-3 * max(kinetic)
    assert plant.get("constraint_error") < 1e-10
