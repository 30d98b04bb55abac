"""`rss6 identify`: the identification model is the controller's own dynamics, the fit
recovers a perturbed robot from ideal data exactly and from the loop within the goal, and
the overlay it writes is what the controller takes."""
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cosim.identify.excitation import design, sample_trajectory
from cosim.identify.model import (N_INERTIAL, NAMES, consistency, drive_parameters,
                                  inertial_parameters, regressor, robot_keys,
                                  weighted_least_squares)
from cosim.identify.overlay import overlay_sets
from models.params import DEFAULT_ROBOT_FILE, load_robot

NOMINAL = load_robot()
PERTURBED = {"inertia.platform.mass": 0.385, "inertia.platform.inertia":
             [1.2e-3, 0.95e-3, 2.1e-3, 0.0, 0.0, 0.0], "inertia.rod.mass": 0.036,
             "inertia.crank.mass": 0.054}


def test_parameters_round_trip_through_the_robot_keys():
    theta = inertial_parameters(NOMINAL)
    keys = robot_keys(theta, NOMINAL)
    for key, value in keys.items():
        assert_allclose(value, NOMINAL[key], rtol=1e-12, atol=1e-15, err_msg=key)
    assert consistency(np.concatenate([theta, drive_parameters(NOMINAL)]), NOMINAL) == []


def test_a_negative_mass_or_an_impossible_inertia_is_reported():
    theta = inertial_parameters(NOMINAL)
    bad = theta.copy()
    bad[0] = -0.1
    assert any("platform mass" in p for p in consistency(bad, NOMINAL))
    bad = theta.copy()
    bad[4] = 10 * bad[6]          # I_xx > I_yy + I_zz
    assert any("triangle" in p or "definite" in p for p in consistency(bad, NOMINAL))


def ideal_samples(out, seed, n_waypoints=10):
    excitation = design(NOMINAL, out, n_waypoints=n_waypoints, candidates=2, seed=seed,
                        name=f"excitation_{seed}")
    samples = sample_trajectory(NOMINAL, excitation.waypoint_file, excitation.duration_s, 0.02)
    return samples, regressor(samples, NOMINAL, NOMINAL["controller.friction.speed_scale"])


@pytest.fixture(scope="module")
def ideal(tmp_path_factory):
    """A short excitation's ideal samples (the nominal model's torques) and its regressor."""
    return ideal_samples(tmp_path_factory.mktemp("excitation"), 3)


def test_the_regressor_times_the_parameters_is_the_controllers_expected_torque(ideal):
    samples, Y = ideal
    predicted = Y[:, :N_INERTIAL] @ inertial_parameters(NOMINAL)
    # the rod's axial inertia (3.2e-7 kg m², not a parameter) is the only part left out
    assert_allclose(predicted, samples.torque_Nm.reshape(-1), atol=2e-5)


def test_ideal_data_of_a_perturbed_robot_give_its_torques_back_on_another_trajectory(
        ideal, tmp_path):
    samples, Y = ideal
    truth = load_robot(overrides=PERTURBED)
    theta_true = np.concatenate([inertial_parameters(truth), 0.02 + 0.005 * np.arange(6),
                                 np.full(6, 0.012), 0.01 * np.arange(-3, 3)])
    theta_nominal = np.concatenate([inertial_parameters(NOMINAL), drive_parameters(NOMINAL)])
    fit = weighted_least_squares(Y, Y @ theta_true, theta_nominal)
    # two structural combinations are not identifiable (a rod's mass lumps into its ends:
    # platform mass, rod mass and first moment, crank first moment), the rest is
    assert fit.rank == len(NAMES) - 2
    assert "platform_mass" in fit.unidentified and "rod_mass" in fit.unidentified
    assert_allclose(fit.theta[N_INERTIAL:], theta_true[N_INERTIAL:], rtol=1e-6, atol=1e-9)
    _, Y_other = ideal_samples(tmp_path, 4, n_waypoints=8)
    assert_allclose(Y_other @ fit.theta, Y_other @ theta_true, atol=1e-8)


def test_overlay_keys_become_controller_parameters(tmp_path):
    from cosim.identify.overlay import write_overlay

    path = write_overlay(tmp_path / "identified.toml", {
        "inertia.platform.mass": 0.37, "controller.friction.coulomb": [0.03] * 6}, "# test")
    assert tomllib.loads(path.read_text())["inertia"]["platform"]["mass"] == 0.37
    sets = overlay_sets(path)
    assert sets["controller.inertia.platform.mass"] == "0.37"
    assert sets["controller.controller.friction.coulomb[6]"] == "0.03"


def rss6(*arguments, cwd=None):
    return subprocess.run([sys.executable, "-m", "rss6.cli", *arguments], capture_output=True,
                          text=True, cwd=cwd)


def test_identify_refuses_a_missing_robot_before_any_work(tmp_path):
    done = rss6("identify", "--robot", str(tmp_path / "none.toml"), "--out", str(tmp_path))
    assert done.returncode == 2 and "no such file" in done.stderr
    assert not (tmp_path / "identified.toml").exists()


def test_identify_through_the_loop_finds_a_perturbed_plant(tmp_path):
    robot_file = tmp_path / "perturbed.toml"
    text = DEFAULT_ROBOT_FILE.read_text()
    text = text.replace("mass = 0.35 ", "mass = 0.385 ")
    assert "mass = 0.385 " in text
    robot_file.write_text(text)
    out = tmp_path / "identify"
    done = rss6("identify", "--robot", str(robot_file), "--out", str(out))
    assert done.returncode == 0, done.stderr
    report = (out / "report.md").read_text()
    assert "condition number" in report and "validation_torques.png" in report
    summary = __import__("json").loads((out / "identify.json").read_text())
    assert summary["consistent"]
    assert (summary["validation_residual_pct_identified_max"]
            < summary["validation_residual_pct_nominal_max"])
    assert summary["validation_residual_pct_identified_max"] < 5.0
    overlay = tomllib.loads((out / "identified.toml").read_text())
    assert {"inertia", "controller", "motor"} == set(overlay)
    # the controller takes it as its nominal model
    done = rss6("run", "wrench_static", "--no-progress", "--out", str(tmp_path / "run"),
                "--set", "scenario.stop_time_s=0.4", "--nominal", str(out / "identified.toml"))
    assert done.returncode == 0, done.stderr
