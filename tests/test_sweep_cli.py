"""`rss6 sweep` end to end on its own local Dask cluster: table, report, plots, exit codes."""
import csv
import json
import subprocess
import sys

STUDY = """
[study]
name = "probe_cli"
scenario = "wrench_static"
runner = "cosim.sweep.probe:impedance_step"
samples = 4
seed = 1

[parameters.delay]
set = "probe.delay_s"
values = [0.0, 0.03]

[parameters.damping]
set = "probe.damping"
uniform = [2.0, 80.0]

[figures]
overshoot_pct = "overshoot_pct"
stable = "stable"

[[plots]]
kind = "histogram"
figure = "overshoot_pct"

[[plots]]
kind = "scatter"
figure = "overshoot_pct"
x = "damping"
"""


def sweep(*args):
    return subprocess.run([sys.executable, "-m", "rss6.cli", "sweep", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def test_sweep_writes_table_report_and_plots(tmp_path):
    study = tmp_path / "probe_cli.toml"
    study.write_text(STUDY)
    out = tmp_path / "out"
    done = sweep(study, "--workers", 2, "--out", out)
    assert done.returncode == 0, done.stderr
    assert "dask dashboard: http://127.0.0.1:" in done.stdout
    assert "probe_cli: 8/8 runs (0 failed)" in done.stderr
    with (out / "results.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [row["run_id"] for row in rows] == [str(i) for i in range(8)]
    report = json.loads((out / "report.json").read_text())
    assert report["runs"] == report["succeeded"] == 8
    assert report["figures"]["overshoot_pct"]["count"] == 8
    assert sorted(p.name for p in out.glob("*.png")) == [
        "00_histogram_overshoot_pct.png", "01_scatter_overshoot_pct_damping.png"]
    again = sweep(study, "--workers", 1, "--out", out)   # resumed: nothing left to run
    assert again.returncode == 0, again.stderr
    assert "0 runs executed" in again.stdout and "8 resumed" in again.stdout


def test_malformed_study_exits_2_naming_the_entry(tmp_path):
    study = tmp_path / "bad.toml"
    study.write_text(STUDY.replace('set = "probe.damping"', 'set = "robot.inertia.rod.weight"'))
    done = sweep(study, "--out", tmp_path / "out")
    assert done.returncode == 2
    assert "inertia.rod.weight" in done.stderr and str(study) in done.stderr
    assert not (tmp_path / "out").exists()


def test_missing_scenario_of_a_master_study_exits_2_naming_it(tmp_path):
    study = tmp_path / "no_scenario.toml"
    study.write_text(STUDY.replace('runner = "cosim.sweep.probe:impedance_step"\n', "")
                     .replace('scenario = "wrench_static"', 'scenario = "no_such_scenario"'))
    done = sweep(study, "--workers", 1, "--out", tmp_path / "out")
    assert done.returncode == 2
    assert "no scenario file" in done.stderr and "no_such_scenario.toml" in done.stderr
    assert "dask dashboard" not in done.stdout   # stopped before starting a cluster
