"""The committed studies load, and every target they set exists in their scenario's FMUs."""
from pathlib import Path

import pytest

from cosim.sweep import StudyError, design_runs, load_study
from cosim.sweep.runner import check_scenario_targets
from cosim.master.paths import REPO_ROOT

STUDIES = REPO_ROOT / "studies"


@pytest.mark.parametrize("name, runs", [("mismatch_wrench", 100), ("faults_collision", 100),
                                        ("stability_map", 36)])
def test_committed_study_is_runnable(name, runs):
    study = load_study(STUDIES / f"{name}.toml")
    assert study.name == name
    assert len(design_runs(study)) == runs
    fmus = check_scenario_targets(study)
    assert set(fmus) == {"controller", "bus", "plant"}
    assert all(Path(path).is_file() for path in fmus.values())


def test_a_target_the_scenario_lacks_is_named_before_any_run(tmp_path):
    text = (STUDIES / "faults_collision.toml").read_text()
    bad = tmp_path / "faults_collision.toml"
    bad.write_text(text.replace('"bus.fault_corrupt_rate"', '"bus.fault_corruption"')
                   .replace('scenario = "collision"', f'scenario = "{REPO_ROOT}/scenarios/collision.toml"'))
    with pytest.raises(StudyError) as raised:
        check_scenario_targets(load_study(bad))
    message = str(raised.value)
    assert "parameters.corrupt_rate.set" in message and "fault_corruption" in message
    assert "loss_rate" not in message
