"""run_scenario and the CLI end to end on stub FMUs: files, summary, sets, swaps, failures."""
import json

import numpy as np
import pytest

from cosim import ScenarioError, SimulationError, run_scenario
from cosim.master.paths import DEFAULT_SYSTEM
from cosim.master.results import compare, read_results
from rss6.cli import main as rss6

SCENARIO = f'''description = "stub loop"
system = "{DEFAULT_SYSTEM}"
stop_time_s = 0.02

[[signals]]
target = "plant.ext_force[1]"
kind = "step"
at_s = 0.01
after = 2.0

[record]
interval_s = 0.002
signals = ["plant.pose[1]", "plant.ext_force[1]", "controller.mode", "bus.bus_ok",
           "plant.dxl_goal_position[1]", "controller.position[1]"]
'''


@pytest.fixture()
def scenario(tmp_path):
    path = tmp_path / "loop.toml"
    path.write_text(SCENARIO)
    return path


def test_run_writes_summary_results_and_plots(stubs, scenario, tmp_path):
    out = tmp_path / "out"
    summary = run_scenario(scenario, out, swaps=stubs)
    assert json.loads((out / "summary.json").read_text())["ticks"] == summary["ticks"] == 20
    assert summary["steps_s"] == {"controller": 0.002, "bus": 0.002, "plant": 0.001}
    assert 0.0 <= summary["master_overhead_fraction"] <= 1.0
    results = read_results(out / "results.npy")
    assert np.allclose(results["time"], np.arange(11) * 0.002)
    assert results["plant.ext_force[1]"].tolist() == [0.0] * 5 + [2.0] * 6
    assert results["bus.bus_ok"][1:].all()
    assert compare(read_results(out / "results.csv"), results) == []
    assert (out / "signals.png").stat().st_size > 0


def test_sets_reach_the_fmu_and_change_the_result(stubs, scenario, tmp_path):
    run_scenario(scenario, tmp_path / "a", swaps=stubs)
    run_scenario(scenario, tmp_path / "b", sets={"plant.gain": "0.05"}, swaps=stubs)
    differences = compare(read_results(tmp_path / "b" / "results.npy"),
                          read_results(tmp_path / "a" / "results.npy"))
    assert "plant.pose[1]" in {d.signal for d in differences}
    short = run_scenario(scenario, None, sets={"scenario.stop_time_s": "0.01"}, swaps=stubs)
    assert short["ticks"] == 10


def test_fmu_error_mid_run_keeps_results_and_names_step_and_time(stubs, scenario, tmp_path):
    out = tmp_path / "failed"
    with pytest.raises(SimulationError) as caught:
        run_scenario(scenario, out, sets={"plant.fail_at_s": "0.005"}, swaps=stubs)
    error = caught.value
    assert (error.component, error.step) == ("plant", 5)
    assert error.time_s == pytest.approx(0.005)
    assert error.results_path == out / "results.csv"
    assert "told to fail" in str(error)
    partial = read_results(out / "results.csv")
    assert partial["time"].tolist() == pytest.approx([0.0, 0.002, 0.004])
    assert json.loads((out / "summary.json").read_text())["step"] == 5


@pytest.mark.parametrize("text, message", [
    ("description = 'x'\nsystem = 'a.ssd'\nstop_time_s = [", "TOML syntax error"),
    ("description = 'x'\nsystem = 'a.ssd'\nstop_time_s = 1\nstoptime = 2", "stoptime: unknown key"),
    ("description = 'x'\nsystem = 'a.ssd'\n", "stop_time_s: missing"),
    ("description = 'x'\nsystem = 'a.ssd'\nstop_time_s = 'long'", "stop_time_s: must be a number"),
    ("description = 'x'\nsystem = 'a.ssd'\nstop_time_s = 1\n[[signals]]\ntarget = 'plant.ext_body'\n"
     "kind = 'step'\nat_s = 1", r"signals\[0\] \(plant.ext_body\): step signal lacks key\(s\) after"),
    ("description = 'x'\nsystem = 'a.ssd'\nstop_time_s = 1\nalgorithm = 'newton'", "algorithm: must be one of"),
    ("description = 'x'\nsystem = 'a.ssd'\nstop_time_s = 1\n[components.plant]\nstep = 1",
     "components.plant.step: unknown key"),
])
def test_malformed_scenarios_name_the_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        run_scenario(path)


def test_names_that_the_fmus_do_not_have(stubs, scenario, tmp_path):
    with pytest.raises(ScenarioError, match="has no variable 'stiffness'"):
        run_scenario(scenario, sets={"controller.stiffness": "1"}, swaps=stubs)
    bad = tmp_path / "bad_signal.toml"
    bad.write_text(SCENARIO.replace('target = "plant.ext_force[1]"', 'target = "plant.ext_force[4]"'))
    with pytest.raises(ScenarioError, match="ext_force\\[4\\]"):
        run_scenario(bad, swaps=stubs)
    with pytest.raises(ScenarioError, match="--swap bus=.*no such FMU"):
        run_scenario(scenario, swaps={"bus": tmp_path / "none.fmu"})


def test_realtime_mode_reports_overruns(stubs, scenario):
    summary = run_scenario(scenario, sets={"scenario.realtime": "true"}, swaps=stubs)
    assert summary["overruns"] >= 0 and summary["wall_time_s"] >= 0.02


def test_cli_run_compare_scenarios(stubs, scenario, tmp_path, capsys):
    swaps = [f"--swap={role}={path}" for role, path in stubs.items()]
    assert rss6(["run", str(scenario), "--out", str(tmp_path / "a"), "--no-progress", *swaps]) == 0
    assert rss6(["run", str(scenario), "--out", str(tmp_path / "b"), "--no-progress",
                 "--set", "bus.gain=0.2", *swaps]) == 0
    assert f"plots in {tmp_path / 'a'}" in capsys.readouterr().out
    assert rss6(["compare", str(tmp_path / "a"), str(tmp_path / "a" / "results.csv")]) == 0
    assert rss6(["compare", str(tmp_path / "b"), str(tmp_path / "a" / "results.csv")]) == 1
    printed = capsys.readouterr().out
    assert "controller.position[1]: differs from t = " in printed
    assert rss6(["scenarios"]) == 0
    listed = capsys.readouterr().out.splitlines()
    names = [line.split()[0] for line in listed]
    for name in ("track_circle", "track_heave", "id_check", "wrench_static", "collision",
                 "comply_platform", "comply_body"):
        assert name in names
