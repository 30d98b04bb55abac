"""The MuJoCo plant against the Exudyn plant in the whole loop (docs/plant.md, agreement):
every scenario passes on it, and the two plants give the same motion, torques and figures.
(Shortened where the Exudyn run would be long; `rss6 bench plants-agree` runs them whole.)"""
import pytest

from cosim.bench.plants_agree import FIGURES, PLANTS, TRACKED, _run, tracking_agreement
from cosim.master.paths import SCENARIO_DIR


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_every_scenario_passes_on_the_mujoco_plant(name):
    summary, signals = _run(SCENARIO_DIR / f"{name}.toml", PLANTS["mujoco"],
                            ["plant.constraint_error"], None, None)
    assert summary["passed"], summary["failed_checks"]
    assert signals["plant.constraint_error"].max() < 1e-6      # the loops stay closed


def test_the_circle_moves_both_plants_alike():
    """2 s of track_circle at 1 ms: crank angles within 1e-4 rad RMS, shaft torques within
    1 % of their peak as the controller's 10 ms filter sees them (the raw samples differ by
    the two plants' servo dither, about 1 %: bounded at 1.3 %)."""
    signals = {plant: _run(SCENARIO_DIR / "track_circle.toml", swaps, TRACKED, 0.001, 2.0)[1]
               for plant, swaps in PLANTS.items()}
    agreement = tracking_agreement(signals, 0.001)
    assert agreement["crank_rms_rad"] < 1e-4
    assert agreement["joint_torque_10ms_rms_pct_of_peak"] < 1.0
    assert agreement["joint_torque_rms_pct_of_peak"] < 1.3


def test_the_static_wrench_is_estimated_alike():
    """wrench_static (2.5 s) on both plants: the estimate errors within a quarter (mean) and
    one (largest) percentage point. Both figures ride on the servos' ±1-tick dither and the
    cranks' stick-slip, which the two integrators put in different phases: measured 0.13
    and 0.58 points (docs/plant.md)."""
    runs = {plant: _run(SCENARIO_DIR / "wrench_static.toml", swaps, [], None, None)[0]
            for plant, swaps in PLANTS.items()}
    assert abs(runs["mujoco"]["mean_error_pct"] - runs["exudyn"]["mean_error_pct"]) < 0.25
    assert abs(runs["mujoco"]["max_error_pct"] - runs["exudyn"]["max_error_pct"]) < 1.0


def test_a_study_chooses_the_plant_by_name(tmp_path):
    """plant = "mujoco" in a study swaps the plant of every run (shipped to the workers as the
    run's FMU) and changes the runs' fingerprints; an unknown name is refused by name."""
    from cosim.master.paths import PLANT_FMUS
    from cosim.sweep import StudyError, design_runs, load_study
    from cosim.sweep.runner import check_scenario_targets

    text = ('[study]\nscenario = "wrench_static"\n{plant}\n[parameters.mass]\n'
            'set = "robot.inertia.platform.mass"\nvalues = [0.35]\n[figures]\n'
            'error_pct = "max_error_pct"\n')
    studies = {}
    for name, line in (("default", ""), ("mujoco", 'plant = "mujoco"')):
        (tmp_path / f"{name}.toml").write_text(text.format(plant=line))
        studies[name] = load_study(tmp_path / f"{name}.toml")
    assert studies["default"].plant is None and studies["mujoco"].plant == "mujoco"
    assert check_scenario_targets(studies["mujoco"])["plant"] == PLANT_FMUS["mujoco"]
    assert check_scenario_targets(studies["default"])["plant"].name == "Rss6Plant.fmu"
    assert design_runs(studies["mujoco"])[0].fingerprint != \
        design_runs(studies["default"])[0].fingerprint
    (tmp_path / "bad.toml").write_text(text.format(plant='plant = "bullet"'))
    with pytest.raises(StudyError, match="study.plant: must be one of"):
        load_study(tmp_path / "bad.toml")
