"""A study of real co-simulations (the master, the three FMUs) on a local Dask cluster:
FMUs shipped to each worker once, same table as in process, model mismatch changes the figure."""
import csv
from pathlib import Path

from cosim.sweep import load_study, run_study
from cosim.sweep.cluster import dask_client
from cosim.sweep.engine import FMU_PLUGIN_NAME, scenario_fmus
from cosim.master.paths import REPO_ROOT

SCENARIO = f"""
description = "platform held at home, a 5 N push along x (a short wrench_static)"
system = "{REPO_ROOT / 'scenarios' / 'system.ssd'}"
stop_time_s = 0.06
[[signals]]
target = "plant.ext_body"
kind = "constant"
value = 1
[[signals]]
target = "plant.ext_force[1]"
kind = "step"
at_s = 0.01
after = 5.0
[record]
signals = [{", ".join(f'"{c}.{s}[{i}]"' for c, s in (("controller", "wrench_est"),
                                                     ("plant", "true_wrench"))
                      for i in range(1, 7))}]
[figures]
kind = "wrench_static"
settle_s = 0.04
"""

STUDY = """
[study]
name = "master_small"
scenario = "push.toml"

[parameters.platform_mass_scale]
set = "robot.inertia.platform.mass"
scale = true
values = [0.9, 1.1]

[parameters.crank_mass_scale]
set = "robot.inertia.crank.mass"
scale = true
values = [1.0, 1.1]

[figures]
error_pct = "max_error_pct"
true_force_N = "true_force_peak_N"
"""


def worker_fmus(dask_worker):
    plugin = dask_worker.plugins[FMU_PLUGIN_NAME]
    return {name: (str(path), path.is_file(), str(path).startswith(dask_worker.local_directory))
            for name, path in plugin.paths.items()}


def test_real_runs_on_a_local_cluster_match_in_process(tmp_path):
    (tmp_path / "push.toml").write_text(SCENARIO)
    (tmp_path / "study.toml").write_text(STUDY)
    study = load_study(tmp_path / "study.toml")
    here = run_study(study, tmp_path / "here")
    assert not here.failed, here.failed
    with dask_client(n_workers=2) as client:
        there = run_study(study, tmp_path / "there", client)
        shipped = client.run(worker_fmus)
    assert not there.failed, there.failed
    assert there.table.read_text() == here.table.read_text()
    expected = {name: Path(path).name for name, path in scenario_fmus(study.scenario).items()}
    assert set(expected) == {"controller", "bus", "plant"}
    for fmus in shipped.values():
        assert {name: Path(path).name for name, (path, _, _) in fmus.items()} == expected
        assert all(is_file and local for _, is_file, local in fmus.values())
    with there.table.open() as handle:
        rows = list(csv.DictReader(handle))
    assert all(float(row["true_force_N"]) == 5.0 for row in rows)
    # the plant's true robot differs per run, the controller's nominal model does not
    assert len({row["error_pct"] for row in rows}) == 4
