"""Study files: validation names the wrong entry; the design is a seeded, reproducible grid."""
import json
import textwrap

import numpy as np
import pytest

from cosim.sweep import StudyError, design_runs, load_study, run_sets
from models.params import load_robot

STUDY = """
[study]
name = "probe_small"
scenario = "wrench_static"
samples = 4
seed = 11

[parameters.stiffness]
set = "probe.stiffness"
linspace = [200.0, 800.0, 3]

[parameters.platform_mass]
set = "robot.inertia.platform.mass"
scale = true
uniform = [0.9, 1.1]

[parameters.crank_inertia]
set = "robot.inertia.crank.inertia"
scale = true
normal = [1.0, 0.05]

[parameters.noise]
set = "bus.current_noise"
choice = [0, 1]

[parameters.fault_seed]
set = "bus.fault_seed"
integers = [1, 3]

[parameters.friction]
set = ["robot.motor.coulomb_friction", "robot.motor.viscous_friction"]
scale = true
values = [0.0, 1.0]

[figures]
overshoot_pct = "overshoot_pct"

[[plots]]
kind = "scatter"
figure = "overshoot_pct"
x = "stiffness"
"""


def write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_grid_times_samples_with_draws_in_bounds(tmp_path):
    study = load_study(write(tmp_path, STUDY))
    runs = design_runs(study)
    assert len(runs) == 3 * 2 * 4
    assert [r.run_id for r in runs] == list(range(24))
    assert [r.values["stiffness"] for r in runs] == [200.0] * 8 + [500.0] * 8 + [800.0] * 8
    assert [r.values["friction"] for r in runs] == ([0.0] * 4 + [1.0] * 4) * 3
    masses = np.array([r.values["platform_mass"] for r in runs])
    assert np.all((masses >= 0.9) & (masses < 1.1)) and len(set(masses)) == 24
    assert {r.values["noise"] for r in runs} <= {0, 1}
    assert {r.values["fault_seed"] for r in runs} == {1, 2, 3}   # both bounds drawn


def test_seeded_draws_repeat_and_a_new_seed_changes_them(tmp_path):
    first = design_runs(load_study(write(tmp_path, STUDY)))
    again = design_runs(load_study(write(tmp_path, STUDY)))
    reseeded = design_runs(load_study(write(tmp_path, STUDY.replace("seed = 11", "seed = 12"))))
    assert [r.values for r in first] == [r.values for r in again]
    assert ([r.values["platform_mass"] for r in first]
            != [r.values["platform_mass"] for r in reseeded])


def test_robot_targets_become_scaled_plant_overrides(tmp_path):
    study = load_study(write(tmp_path, STUDY))
    run = design_runs(study)[5]
    nominal = load_robot()
    sets = run_sets(study, run, nominal.values)
    assert "plant.robot_overrides" not in sets     # the truth goes as robot.<key> sets
    overrides = {k.removeprefix("robot."): json.loads(v) for k, v in sets.items()
                 if k.startswith("robot.")}
    assert overrides["inertia.platform.mass"] == pytest.approx(
        nominal["inertia.platform.mass"] * run.values["platform_mass"])
    np.testing.assert_allclose(overrides["inertia.crank.inertia"],
                               nominal.array("inertia.crank.inertia") * run.values["crank_inertia"])
    assert sets["probe.stiffness"] == str(run.values["stiffness"])
    assert sets["bus.current_noise"] == str(run.values["noise"])
    assert run.values["friction"] == 1.0
    assert overrides["motor.coulomb_friction"] == nominal["motor.coulomb_friction"]
    assert overrides["motor.viscous_friction"] == nominal["motor.viscous_friction"]
    # the overrides are a valid perturbed robot for the plant's loader
    load_robot(overrides=overrides)


@pytest.mark.parametrize("change, named", [
    (("[parameters.stiffness]", "[parameters.stiffness"), "not valid TOML"),
    (('set = "robot.inertia.platform.mass"', 'set = "robot.inertia.platform.weight"'),
     "inertia.platform.weight"),
    (("uniform = [0.9, 1.1]", "uniform = [1.1, 0.9]"), "platform_mass.uniform"),
    (("normal = [1.0, 0.05]", "gamma = [1.0, 0.05]"), "gamma"),
    (('scenario = "wrench_static"', 'scenery = "wrench_static"'), "scenery"),
    (("linspace = [200.0, 800.0, 3]", "linspace = [200.0, 800.0]"), "stiffness.linspace"),
    (('x = "stiffness"', 'x = "damping"'), "plots[0].x"),
    (('figure = "overshoot_pct"\nx', 'figure = "peak"\nx'), "plots[0].figure"),
    (("samples = 4", "samples = 0"), "study.samples"),
    (("integers = [1, 3]", "integers = [1.5, 3]"), "fault_seed.integers"),
    (("seed = 11", 'seed = 11\nrunner = "cosim.sweep.probe:no_such_function"'), "study.runner"),
    (("overshoot_pct = \"overshoot_pct\"", "stiffness = \"overshoot_pct\""), "stiffness"),
])
def test_malformed_study_names_the_entry(tmp_path, change, named):
    old, new = change
    assert old in STUDY
    path = write(tmp_path, STUDY.replace(old, new, 1))
    with pytest.raises(StudyError, match=str(path)) as raised:
        load_study(path)
    assert named in str(raised.value)


def test_missing_study_file_is_named(tmp_path):
    with pytest.raises(StudyError, match="no such study file"):
        load_study(tmp_path / "absent.toml")
