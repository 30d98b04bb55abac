"""Stability studies: controller parameters map onto the analysis's robot, the settled-motion
judgement, the analysis's prediction, and the agreement share of a study."""
import numpy as np
import pytest

from cosim.sweep.report import agreement_share
from cosim.sweep.stability import (POSE_SIGNALS, WRENCH_SIGNALS, WRENCH_STD_N,
                                   controller_overrides, impedance_axes, impedance_stability,
                                   predicted_stable, settled_spread, settled_wrench_std)
from models.params import load_robot
from cosim.master.paths import REPO_ROOT

MASS_X = "controller.controller.impedance.mass[1]"
DAMPING_X = "controller.controller.impedance.damping[1]"
STIFFNESS_X = "controller.controller.impedance.stiffness[1]"
PUSH = REPO_ROOT / "studies" / "scenarios" / "impedance_push.toml"


def test_controller_parameters_become_robot_overrides():
    nominal = load_robot()
    sets = {DAMPING_X: "40", "controller.controller.impedance.damping[3]": "90",
            "controller.controller.monitor.detect_time": "0.01", "bus.fault_seed": "3",
            "controller.bus_ok": "true"}
    overrides = controller_overrides(sets)
    expected = list(nominal["controller.impedance.damping"])
    expected[0], expected[2] = 40.0, 90.0
    assert overrides == {"controller.impedance.damping": expected,
                         "controller.monitor.detect_time": 0.01}
    assert impedance_axes(sets) == [0, 2]
    assert impedance_axes({"bus.fault_seed": "3"}) == list(range(6))


def pose_results(x_m):
    time_s = np.linspace(0.0, 1.0, x_m.size)
    names = POSE_SIGNALS + WRENCH_SIGNALS
    results = np.zeros(x_m.size, dtype=[("time", float)] + [(n, float) for n in names])
    results["time"] = time_s
    results["plant.pose[1]"] = x_m
    results["plant.pose[3]"] = 0.25
    results["controller.wrench_est[1]"] = 500.0 * x_m     # a stiff spring's estimate
    return results


def test_settled_spread_tells_decay_from_growth():
    t = np.linspace(0.0, 1.0, 501)
    decaying = 0.01 * (1 - np.exp(-8 * t) * np.cos(40 * t))
    growing = 0.001 * np.exp(3 * t) * np.sin(40 * t)
    assert settled_spread(pose_results(decaying))[0] < 1e-3
    assert settled_spread(pose_results(growing))[0] > 1e-3
    assert np.all(settled_spread(pose_results(growing))[1:] == 0.0)
    assert settled_wrench_std(pose_results(decaying))[0] < WRENCH_STD_N
    assert settled_wrench_std(pose_results(growing))[0] > WRENCH_STD_N
    with pytest.raises(KeyError, match="plant.pose"):
        settled_spread(pose_results(decaying)[["time", "plant.pose[1]"]])


def test_more_damping_stabilises_a_light_impedance():
    # desired mass a tenth of the robot's own task-space inertia along x: damping decides
    assert not predicted_stable({MASS_X: "0.1", DAMPING_X: "3"})
    assert predicted_stable({MASS_X: "0.1", DAMPING_X: "20"})


@pytest.mark.parametrize("damping_Ns_m, stable", [(4.0, False), (20.0, True)])
def test_co_simulated_push_settles_where_the_analysis_predicts(damping_Ns_m, stable):
    # One point on each side of the predicted boundary (D about 6 N s/m at K = 866 N/m):
    # the co-simulation either settles at the noise floor or oscillates in the drive's
    # current limit, and the analysis tells which.
    sets = {MASS_X: "0.1", STIFFNESS_X: "866.0", DAMPING_X: repr(damping_Ns_m),
            "scenario.stop_time_s": "1.2"}
    outcome = impedance_stability(PUSH, sets, {})
    assert outcome["stable"] is stable
    assert outcome["predicted_stable"] is stable
    assert (outcome["wrench_std_N"] < 0.5 * WRENCH_STD_N if stable
            else outcome["wrench_std_N"] > 10.0 * WRENCH_STD_N)


@pytest.mark.parametrize("algorithm, stable", [("gauss-seidel", True), ("jacobi", False)])
def test_the_prediction_follows_the_coupling_scheme(algorithm, stable):
    # K = 300 N/m, D = 8 N s/m: inside the stable region under Gauss-Seidel (boundary
    # D = 5.5), outside it under Jacobi, whose command arrives a period and a plant step
    # later (boundary D = 10.5); the co-simulation with each scheme does what the analysis
    # says for that scheme.
    sets = {MASS_X: "0.1", STIFFNESS_X: "300.0", DAMPING_X: "8.0",
            "scenario.stop_time_s": "1.2", "scenario.algorithm": algorithm}
    outcome = impedance_stability(PUSH, sets, {})
    assert outcome["stable"] is stable
    assert outcome["predicted_stable"] is stable


def test_agreement_share_counts_successful_runs_only():
    records = [{"status": "ok", "stable": True, "predicted": True},
               {"status": "ok", "stable": False, "predicted": True},
               {"status": "ok", "stable": False, "predicted": False},
               {"status": "failed", "stable": None, "predicted": None}]
    assert agreement_share(records, "stable", "predicted") == (2 / 3, 3)
    share, count = agreement_share(records[3:], "stable", "predicted")
    assert np.isnan(share) and count == 0
