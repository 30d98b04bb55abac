"""Every committed scenario, shortened, against its committed reference result.

The references are the full-length runs decimated (`rss6 run NAME --write-reference`); a
shortened run is compared with the reference's first part, signal by signal, with the
scenario's ``[compare]`` tolerances, so a real change of behaviour fails here.
"""
import json

import numpy as np
import pytest

from cosim import run_scenario
from cosim.master.paths import REFERENCE_DIR, SCENARIO_DIR
from cosim.master.results import compare, read_results
from cosim.master.scenario import load_scenario

# simulated seconds per scenario in the tests: each past its settle time and its event
SHORTENED_S = {
    "track_circle": 1.7,
    "track_heave": 1.7,
    "id_check": 1.7,
    "wrench_static": 1.7,
    "collision": 1.4,
    "collision_obstacle": 0.9,
    "comply_platform": 1.2,
    "comply_body": 1.2,
    "wrench_bodies": 1.3,
}
PASS_FIGURES = {
    "tracking": ("rms_error_pct",),
    "id_check": ("rms_diff_pct",),
    "wrench_static": ("max_error_pct",),
    "collision": ("detect_ms", "stop_ms"),
    "comply": ("direction_error_deg", "return_error_mm"),
    "wrench_bodies": ("platform_3N_error_pct",),
}
PLOTS = {"tracking": "path.png", "id_check": "torques.png", "wrench_static": "wrench.png",
         "collision": "stages.png", "comply": "contact.png",
         "wrench_bodies": "wrench.png"}


def test_every_scenario_file_is_here_and_tested():
    assert sorted(p.stem for p in SCENARIO_DIR.glob("*.toml")) == sorted(SHORTENED_S)


@pytest.mark.parametrize("name", sorted(SHORTENED_S))
def test_scenario_matches_its_reference(name, tmp_path):
    scenario = load_scenario(SCENARIO_DIR / f"{name}.toml")
    summary = run_scenario(SCENARIO_DIR / f"{name}.toml", tmp_path,
                           sets={"scenario.stop_time_s": str(SHORTENED_S[name])})
    kind = scenario.figures["kind"]
    for figure in PASS_FIGURES[kind] + ("passed",):
        assert figure in summary
    assert json.loads((tmp_path / "summary.json").read_text())["passed"] == summary["passed"]
    # the shortened run is healthy: its mode sequence is the start of the expected one; a
    # compliance run cut while the force acts ends COMPLIANT, which fails as it should
    unhealthy = {c["name"]: c for c in summary["checks"] if c["kind"] == "health"
                 and not c["passed"]}
    if kind == "comply":
        assert unhealthy.pop("end_mode")["value"] == "COMPLIANT" and not summary["passed"]
    assert unhealthy == {}
    assert (tmp_path / PLOTS[kind]).stat().st_size > 0
    differences = compare(read_results(tmp_path / "results.npy"),
                          read_results(REFERENCE_DIR / f"{name}.csv"), scenario.compare)
    assert differences == [], "\n".join(str(d) for d in differences)


def test_a_heavier_platform_is_caught_as_a_change(tmp_path):
    name = "comply_platform"
    scenario = load_scenario(SCENARIO_DIR / f"{name}.toml")
    run_scenario(SCENARIO_DIR / f"{name}.toml", tmp_path, sets={
        "scenario.stop_time_s": "0.6",
        "plant.robot_overrides": '{"inertia.platform.mass": 0.7}'})
    differences = compare(read_results(tmp_path / "results.npy"),
                          read_results(REFERENCE_DIR / f"{name}.csv"), scenario.compare)
    assert "plant.pose[3]" in {d.signal for d in differences}


def test_the_collision_push_is_classified_as_a_collision(tmp_path):
    # The 30 ms push: COLLISION_STOP from its detection on, never COMPLIANT. The estimate
    # outlasts the push (filter decay, the platform's deceleration): 52 ms present on the
    # plant, which a 50 ms collision window took for an interaction.
    run_scenario(SCENARIO_DIR / "collision.toml", tmp_path,
                 sets={"scenario.stop_time_s": str(SHORTENED_S["collision"])})
    results = read_results(tmp_path / "results.npy")
    modes = results["controller.mode"].astype(int)
    changes = [int(m) for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]]
    assert changes == [0, 1]   # TRACKING, then COLLISION_STOP to the end of the shortened run
    stop_s = results["time"][modes == 1][0]
    assert 1.2 < stop_s < 1.22  # detected within 20 ms of the onset


def test_an_obstacle_on_the_path_is_detected_along_its_contact_force(tmp_path):
    # The circle runs a platform anchor into a sphere: detected within SPEC's 20 ms of the
    # first contact, at rest within 100 ms, and the estimate at the detection points along
    # the contact force (the filtered estimate still lags its size).
    summary = run_scenario(SCENARIO_DIR / "collision_obstacle.toml", tmp_path,
                           sets={"scenario.stop_time_s": str(SHORTENED_S["collision_obstacle"])})
    assert summary["detect_ms"] <= 20.0 and summary["stop_ms"] <= 100.0 and summary["passed"]
    results = read_results(tmp_path / "results.npy")
    k = int(np.flatnonzero(results["controller.mode"].astype(int) == 1)[0])
    estimate = np.array([results[f"controller.wrench_est[{i}]"][k] for i in (1, 2, 3)])
    contact = np.array([results[f"plant.contact_force[{i}]"][k] for i in (1, 2, 3)])
    assert np.linalg.norm(contact) > 0.0
    cosine = estimate @ contact / (np.linalg.norm(estimate) * np.linalg.norm(contact))
    assert cosine > np.cos(np.radians(15.0))
