"""Failed runs are recorded with their error and parameters; a study resumes where it stopped."""
import csv

from cosim.sweep import load_study, run_study
from cosim.sweep.engine import JOURNAL_NAME

STUDY = """
[study]
name = "probe_resume"
scenario = "wrench_static"
runner = "cosim.sweep.probe:impedance_step"
samples = 2
seed = 5

[parameters.mass]
set = "probe.mass"
values = [1.0, 0.0, 2.0]

[parameters.damping]
set = "probe.damping"
uniform = [10.0, 50.0]

[figures]
peak_m = "peak_m"
"""


def load(tmp_path, text=STUDY):
    path = tmp_path / "study.toml"
    path.write_text(text)
    return load_study(path)


def rows(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_failed_run_is_a_row_with_its_error_and_parameters(tmp_path):
    study = load(tmp_path)
    result = run_study(study, tmp_path / "out")
    table = rows(result.table)
    assert [row["run_id"] for row in table] == [str(i) for i in range(6)]
    failed = [row for row in table if row["status"] == "failed"]
    assert [row["mass"] for row in failed] == ["0.0", "0.0"]
    assert all("ValueError" in row["error"] and "mass" in row["error"] for row in failed)
    assert all(row["peak_m"] == "" and row["damping"] != "" for row in failed)
    assert all(float(row["peak_m"]) > 0 for row in table if row["status"] == "ok")


def test_missing_figure_fails_the_run_naming_the_key(tmp_path):
    study = load(tmp_path, STUDY.replace('peak_m = "peak_m"', 'peak_m = "peak_mm"'))
    result = run_study(study, tmp_path / "out")
    assert len(result.failed) == 6
    ran = [r for r in result.failed if r["mass"] != 0.0]
    assert len(ran) == 4
    assert all("peak_mm" in r["error"] and "'peak_m'" in r["error"] for r in ran)


def test_resume_skips_finished_runs_and_retries_failed_ones(tmp_path):
    study = load(tmp_path)
    out = tmp_path / "out"
    complete = run_study(study, out)
    journal = out / JOURNAL_NAME
    lines = journal.read_text().splitlines()
    # an interrupted session: three records written, the fourth cut short by the crash
    journal.write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])
    resumed = run_study(study, out)
    assert resumed.executed == 4   # run 2 (failed) and runs 3 to 5
    assert resumed.table.read_text() == complete.table.read_text()
    again = run_study(study, out)
    assert again.executed == len(complete.failed) == 2
    assert again.table.read_text() == complete.table.read_text()


def test_changed_design_reruns_the_changed_runs_only(tmp_path):
    out = tmp_path / "out"
    run_study(load(tmp_path), out)
    changed = load(tmp_path, STUDY.replace("values = [1.0, 0.0, 2.0]", "values = [1.0, 0.0, 3.0]"))
    result = run_study(changed, out)
    assert result.executed == 2 + 2   # the two mass = 3.0 runs and the two failed ones
    assert [r["mass"] for r in result.records] == [1.0, 1.0, 0.0, 0.0, 3.0, 3.0]


def test_seeded_study_rerun_gives_an_identical_table(tmp_path):
    study = load(tmp_path)
    first = run_study(study, tmp_path / "first")
    second = run_study(load(tmp_path), tmp_path / "second")
    reseeded = run_study(load(tmp_path, STUDY.replace("seed = 5", "seed = 6")), tmp_path / "third")
    assert second.table.read_text() == first.table.read_text()
    assert reseeded.table.read_text() != first.table.read_text()


def test_changed_figures_or_fixed_sets_rerun_every_run(tmp_path):
    out = tmp_path / "out"
    run_study(load(tmp_path), out)
    more = STUDY.replace('peak_m = "peak_m"', 'peak_m = "peak_m"\nfinal_m = "final_m"')
    assert run_study(load(tmp_path, more), out).executed == 6
    longer = more + '\n[sets]\n"probe.steps" = 30000\n'
    result = run_study(load(tmp_path, longer), out)
    assert result.executed == 6
    assert all(r["final_m"] is not None for r in result.records if r["status"] == "ok")
