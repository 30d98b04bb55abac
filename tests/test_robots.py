"""The run's robots (cosim/robots.py): `rss6 run --robot FILE` gives the plant and the
controller one robot, `--nominal FILE` the controller another model, `robot.KEY` /
`nominal.KEY` sets one key of either (the sweeps' mismatch studies). Physics against
physics: with the pose held and no load, the controller's wrench estimate is the weight it
does not expect, -(m_true - m_nominal) g on the platform."""
import numpy as np
import pytest

from cosim.master.paths import SCENARIO_DIR
from cosim.master.results import read_results
from rss6.cli import main
from cosim.master.paths import REPO_ROOT

HOLD = SCENARIO_DIR / "wrench_static.toml"     # pose held, monitor off; the load starts at 0.5 s
NOMINAL_KG = 0.35
HEAVY_KG = 0.55
G = 9.81


def run(tmp_path, name, *options):
    out = tmp_path / name
    status = main(["run", str(HOLD), "--no-progress", "--out", str(out),
                   "--set", "scenario.stop_time_s=0.5", *map(str, options)])
    assert status == 0
    results = read_results(out / "results.npy")
    settled = results["time"] >= 0.2
    return results, float(np.mean(results["controller.wrench_est[3]"][settled]))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robots")
    (folder / "heavy_overlay.toml").write_text(f"[inertia.platform]\nmass = {HEAVY_KG}\n")
    full = (REPO_ROOT / "models" / "robot.toml").read_text()
    assert f"mass = {NOMINAL_KG}  " in full
    (folder / "heavy_full.toml").write_text(full.replace(f"mass = {NOMINAL_KG}  ",
                                                         f"mass = {HEAVY_KG}  ", 1))
    return folder


def test_a_mismatched_truth_shows_as_its_weight(tmp_path, files):
    _, nominal_N = run(tmp_path, "nominal")
    _, heavier_truth_N = run(tmp_path, "truth", "--set", f"robot.inertia.platform.mass={HEAVY_KG}")
    _, heavier_model_N = run(tmp_path, "model", "--nominal", files / "heavy_overlay.toml")
    weight_N = (HEAVY_KG - NOMINAL_KG) * G
    assert heavier_truth_N - nominal_N == pytest.approx(-weight_N, rel=0.1)
    assert heavier_model_N - nominal_N == pytest.approx(+weight_N, rel=0.1)


def test_one_robot_for_both_is_no_mismatch_and_an_overlay_is_its_full_file(tmp_path, files):
    _, nominal_N = run(tmp_path, "nominal")
    overlay, overlay_N = run(tmp_path, "overlay", "--robot", files / "heavy_overlay.toml")
    full, _ = run(tmp_path, "full", "--robot", files / "heavy_full.toml")
    assert abs(overlay_N - nominal_N) < 0.1 * (HEAVY_KG - NOMINAL_KG) * G
    for name in overlay.dtype.names:
        np.testing.assert_array_equal(overlay[name], full[name], err_msg=name)
    # and the plant did take the heavier platform: it sags more under its servos
    nominal = read_results(tmp_path / "nominal" / "results.npy")
    assert overlay["plant.pose[3]"][-1] < nominal["plant.pose[3]"][-1]


@pytest.mark.parametrize("options, words", [
    (["--robot", "/no/such/robot.toml"], ["/no/such/robot.toml", "not found"]),
    (["--robot", "{files}/bad.toml"], ["bad.toml", "inertia.platform.mass", "outside"]),
    (["--nominal", "{files}/unknown.toml"], ["unknown.toml", "inertia.platform.colour"]),
    (["--set", "robot.inertia.platform.colour=1"], ["robot.inertia.platform.colour", "not a robot.toml key"]),
    (["--set", "nominal.inertia.platform.mass=-1"], ["--nominal", "inertia.platform.mass", "outside"]),
])
def test_a_bad_robot_is_named_before_step_0(options, words, files, tmp_path, capsys):
    (files / "bad.toml").write_text("[inertia.platform]\nmass = -1.0\n")
    (files / "unknown.toml").write_text("[inertia.platform]\ncolour = 1\n")
    out = tmp_path / "out"
    status = main(["run", str(HOLD), "--no-progress", "--out", str(out),
                   *[o.replace("{files}", str(files)) for o in options]])
    err = capsys.readouterr().err
    assert status == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    for word in words:
        assert word in err, err
    assert not out.exists()
