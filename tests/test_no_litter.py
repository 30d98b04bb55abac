"""No litter: a run, a failed run and a slice of the suite leave a private temp folder as
they found it (extracted FMUs, failed-run folders and scratch are removed when the process
ends). The machine's shared /tmp is not compared: other processes use it."""
import os
import subprocess
import sys

from cosim.master.paths import REPO_ROOT

FAILING_RUN = """
import sys
from cosim import SimulationError, run_scenario
try:
    run_scenario("scenarios/track_circle.toml", None, sets={{"scenario.stop_time_s": "0.05",
                 "plant.fail_at_s": "0.02"}}, swaps={{"plant": {plant!r}}})
except SimulationError as error:
    assert "rss6-failed-" in str(error.results_path), error
    print(error.results_path)
"""


def run_with_private_tmp(tmp_path, argv):
    private = tmp_path / "tmp"
    private.mkdir(exist_ok=True)
    env = {**os.environ, "TMPDIR": str(private)}
    done = subprocess.run(argv, cwd=REPO_ROOT, env=env, capture_output=True, text=True,
                          timeout=900)
    return done, sorted(p.name for p in private.iterdir())


def test_a_run_and_a_failed_run_leave_the_temp_folder_as_found(tmp_path, stubs):
    done, left = run_with_private_tmp(tmp_path, [
        sys.executable, "-m", "rss6.cli", "run", "collision", "--no-progress", "--out",
        str(tmp_path / "out"), "--set", "scenario.stop_time_s=0.02"])
    assert done.returncode == 0, done.stderr
    assert left == []
    done, left = run_with_private_tmp(tmp_path, [
        sys.executable, "-c", FAILING_RUN.format(plant=str(stubs["plant"]))])
    assert done.returncode == 0 and "rss6-failed-" in done.stdout, done.stderr
    assert left == []
    done, left = run_with_private_tmp(tmp_path, [
        sys.executable, "-m", "rss6.cli", "run", "collision", "--no-progress", "--out",
        str(tmp_path / "bad"), "--set", "bus.baud_rate=12345"])
    assert done.returncode == 2 and left == []


def test_a_slice_of_the_suite_leaves_the_temp_folder_as_found(tmp_path):
    done, left = run_with_private_tmp(tmp_path, [
        sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
        f"--basetemp={tmp_path / 'pytest'}", "tests/test_controller_fmu.py",
        "tests/test_trivial_fmu.py", "tests/test_bus_fmu.py", "tests/test_master_run.py"])
    assert done.returncode == 0, done.stdout[-3000:]
    assert left == []
