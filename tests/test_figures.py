"""Scenario pass figures on synthetic results whose answer is known."""
import numpy as np
import pytest

from cosim.master.figures import compute_figures, id_check

INTERVAL_S = 0.001


def torque_results(expected_Nm, true_Nm, time_s) -> np.ndarray:
    names = ["time"] + [f"controller.tau_expected[{i}]" for i in range(1, 7)] \
        + [f"plant.joint_torque[{i}]" for i in range(1, 7)]
    results = np.zeros(time_s.size, dtype=[(name, float) for name in names])
    results["time"] = time_s
    for i in range(1, 7):
        results[f"controller.tau_expected[{i}]"] = expected_Nm
        results[f"plant.joint_torque[{i}]"] = true_Nm
    return results


@pytest.fixture
def slow_torque():
    time_s = np.arange(0.0, 4.0, INTERVAL_S)
    return time_s, 0.15 + 0.03 * np.sin(0.5 * time_s)


def test_servo_dither_is_reported_apart_from_the_model_error(slow_torque):
    time_s, smooth_Nm = slow_torque
    # a tick-sized limit cycle: square wave at 100 Hz, 5 mN.m
    dither_Nm = 0.005 * np.sign(np.sin(2 * np.pi * 100.0 * time_s + 0.1))
    figures = id_check(torque_results(smooth_Nm, smooth_Nm + dither_Nm, time_s),
                       settle_s=0.5, band_s=0.02)
    peak = figures["true_torque_peak_Nm"]
    assert figures["rms_diff_raw_pct"] == pytest.approx(100 * 0.005 / peak, rel=1e-2)
    assert figures["rms_diff_pct"] < 0.05 * figures["rms_diff_raw_pct"]
    assert figures["servo_dither_rms_Nm"] == pytest.approx(0.005, rel=5e-2)
    assert figures["passed"]


def test_a_model_error_in_the_band_still_fails(slow_torque):
    time_s, smooth_Nm = slow_torque
    wrong_Nm = smooth_Nm * 1.04 + 0.003 * np.sin(3.0 * time_s)   # 4 % gain, slow error
    figures = id_check(torque_results(wrong_Nm, smooth_Nm, time_s), settle_s=0.5, band_s=0.02)
    assert figures["rms_diff_pct"] == pytest.approx(figures["rms_diff_raw_pct"], rel=1e-3)
    assert figures["rms_diff_pct"] > 2.0
    assert not figures["passed"]


def test_a_record_too_coarse_for_the_band_is_named(slow_torque):
    time_s, smooth_Nm = slow_torque
    coarse = torque_results(smooth_Nm, smooth_Nm, time_s)[::10]
    figures = compute_figures({"kind": "id_check", "settle_s": 0.5, "band_s": 0.02}, coarse)
    assert not figures["passed"]
    assert "band_s" in figures["figures_error"] and "0.002" in figures["figures_error"]


def test_a_detection_exactly_at_the_goal_passes():
    # 1 ms ticks: onset at tick 1200, the mode leaves TRACKING at tick 1220 (20 ms), the
    # platform is at rest from the start; t - onset in floats is 20.000000000000018 ms
    time_s = np.arange(0, 1400) * 0.001
    results = np.zeros(time_s.size, dtype=[(n, float) for n in (
        "time", "controller.mode", "plant.pose[1]", "plant.pose[2]", "plant.pose[3]")])
    results["time"] = time_s
    results["controller.mode"][1220:] = 1
    figures = compute_figures({"kind": "collision", "onset_s": 1.2}, results)
    assert figures["detect_ms"] == 20.0
    assert figures["passed"]


def contact_results(contact_from_tick):
    """1 ms ticks, the mode leaving TRACKING at tick 650, at rest throughout; a contact force
    along -x from `contact_from_tick` on (None: no contact)."""
    time_s = np.arange(0, 900) * 0.001
    names = ["time", "controller.mode", "plant.pose[1]", "plant.pose[2]", "plant.pose[3]",
             "plant.contact_force[1]", "plant.contact_force[2]", "plant.contact_force[3]"]
    results = np.zeros(time_s.size, dtype=[(n, float) for n in names])
    results["time"] = time_s
    results["controller.mode"][650:] = 1
    if contact_from_tick is not None:
        results["plant.contact_force[1]"][contact_from_tick:] = -5.0
    return results


def test_an_obstacle_collision_counts_from_the_first_contact():
    figures = compute_figures({"kind": "collision", "onset_signal": "plant.contact_force"},
                              contact_results(633))
    assert figures["detect_ms"] == 17.0
    assert figures["passed"]
    late = compute_figures({"kind": "collision", "onset_signal": "plant.contact_force"},
                           contact_results(629))
    assert late["detect_ms"] == 21.0 and not late["passed"]


def test_collision_figures_name_a_missing_or_ambiguous_onset():
    no_contact = compute_figures({"kind": "collision", "onset_signal": "plant.contact_force"},
                                 contact_results(None))
    assert "no contact" in no_contact["figures_error"] and not no_contact["passed"]
    both = compute_figures({"kind": "collision", "onset_s": 0.6,
                            "onset_signal": "plant.contact_force"}, contact_results(633))
    assert "not both" in both["figures_error"]
    neither = compute_figures({"kind": "collision"}, contact_results(633))
    assert "onset_s or onset_signal" in neither["figures_error"]
