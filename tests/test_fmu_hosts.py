"""Every FMU in fmus/build/ runs in fmusim and FMUComplianceChecker as in fmpy (rss6 hosts).

Each run: the host exits 0, prints no error and no warning, and its outputs equal fmpy's
``simulate_fmu`` with the same step and stop time. The plant FMU also runs from a copy in
another folder with the checkout's packages out of reach, and a host without its Python
gets fmi2Error with a message instead of a crash.
"""
import os
import shutil
import subprocess
import sys

import pytest

from cosim.master import hosts as fmu_hosts
from cosim.master.paths import FMU_BUILD_DIR, REPO_ROOT

pytestmark = pytest.mark.skipif(not fmu_hosts.tools_present(),
                                reason=f"no FMI hosts in {fmu_hosts.TOOLS_DIR}")
FMUS = fmu_hosts.fmus_in()
PLANT = FMU_BUILD_DIR / "Rss6Plant.fmu"
CASES = [(fmu, host, step) for fmu in FMUS for host in fmu_hosts.hosts_for(fmu)
         for step in fmu_hosts.STEPS_S]


def _id(case):
    fmu, host, step = case
    return f"{fmu.parent.name}/{fmu.stem}-{host}-{step * 1e3:g}ms"


@pytest.mark.parametrize("fmu", FMUS, ids=lambda f: f"{f.parent.name}/{f.stem}")
def test_fmusim_validates(fmu):
    row = fmu_hosts.validate(fmu)
    assert row.passed, row.detail


@pytest.mark.parametrize("case", CASES, ids=_id)
def test_host_runs_the_fmu_as_fmpy_does(case):
    row = fmu_hosts.run_host(*case)
    assert row.passed, row.detail


def test_problems_ignore_zero_counts_and_find_the_rest():
    assert fmu_hosts.problems("\t0 warning(s) and error(s)\n\t0 Error(s)\n0 Warning(s)") == []
    assert fmu_hosts.problems("[FMU][logStatusWarning] x\n\t2 Error(s)") == [
        "[FMU][logStatusWarning] x", "2 Error(s)"]


def _host_environment(**extra):
    """The user's environment without anything that points at the checkout or Python."""
    env = {key: value for key, value in os.environ.items()
           if not key.startswith(("PYTHON", "LD_", "VIRTUAL_ENV", "RSS6_"))}
    env["PATH"] = "/usr/bin:/bin"
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def moved_plant(tmp_path_factory):
    folder = tmp_path_factory.mktemp("elsewhere")
    return shutil.copy2(PLANT, folder / "Rss6Plant.fmu")


@pytest.mark.parametrize("host", fmu_hosts.HOSTS)
def test_a_copy_of_the_plant_runs_in_another_folder_in_a_bare_environment(host, moved_plant,
                                                                        tmp_path):
    row = fmu_hosts.run_host(moved_plant, host, 0.002, env=_host_environment(), cwd=tmp_path)
    assert row.passed, row.detail


def test_a_copy_of_the_plant_runs_in_fmpy_with_the_checkout_out_of_reach(moved_plant, tmp_path):
    # a fresh interpreter that cannot import the checkout's packages (its sys.path and the
    # editable install's finder removed): the FMU must bring its own
    script = (
        "import sys\n"
        f"sys.path = [p for p in sys.path if p and (not p.startswith({str(REPO_ROOT)!r})"
        " or p.startswith(sys.prefix))]\n"
        "sys.meta_path = [f for f in sys.meta_path if 'editable' not in repr(f).lower()]\n"
        "try:\n    import models\nexcept ImportError:\n    pass\n"
        "else:\n    sys.exit('the checkout is still importable')\n"
        "from fmpy import simulate_fmu\n"
        f"r = simulate_fmu({str(moved_plant)!r}, stop_time=0.01, step_size=0.001,"
        " output=['pose[3]'])\n"
        "assert 'models' not in sys.modules, 'the FMU left its modules in sys.modules'\n"
        "print(r[-1]['pose[3]'])\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          cwd=tmp_path, env=_host_environment(), timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert 0.2 < float(done.stdout.split()[-1]) < 0.3


@pytest.mark.parametrize("variable, value, message", [
    ("RSS6_PLANT_LIBPYTHON", "/nonexistent/libpython3.11.so", "cannot load the Python library"),
    ("RSS6_PLANT_PYTHONHOME", "/nonexistent", "no Python 3.11 standard library"),
    ("RSS6_PLANT_PYTHONPATH", "/nonexistent", "needs a Python with exudyn and numpy"),
])
def test_a_host_without_the_plants_python_gets_an_error_with_a_message(variable, value,
                                                                      message, tmp_path):
    done = subprocess.run(
        [str(fmu_hosts.tool("fmusim")), "simulate", "--stop-time", "0.01", "--output-file",
         str(tmp_path / "out.csv"), str(PLANT)],
        capture_output=True, text=True, timeout=120, env=_host_environment(**{variable: value}))
    assert done.returncode == 1, (done.returncode, done.stderr)    # an error, not a signal
    assert message in done.stdout + done.stderr
    assert "fmi2ExitInitializationMode" in done.stdout + done.stderr
