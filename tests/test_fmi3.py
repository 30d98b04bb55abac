"""The FMI 3.0 builds (fmus/build/fmi3/): the same models as the FMI 2.0 ones, same results.

The adaptor fmus/common/fmi3_cosim.c maps FMI 3.0 onto the FMI 2.0 one; the description is
converted (fmus/common/fmi3_model_description.py). fmusim runs them in tests/test_fmu_hosts.py.
"""
import json
import re
import subprocess
import sys

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from cosim.master.paths import FMU_BUILD_DIR, REPO_ROOT

NAMES = ("Trivial", "DynamixelBus", "CascadeController", "Rss6PlantMuJoCo")
HEADER = REPO_ROOT / "fmus" / "common" / "fmi3Functions.h"


def fmi3(name):
    return FMU_BUILD_DIR / "fmi3" / f"{name}.fmu"


@pytest.mark.parametrize("name", NAMES)
def test_the_binary_exports_every_fmi3_function_and_nothing_else(name):
    wanted = set(re.findall(r"FMI3_Export\s+\w+TYPE\s+(fmi3\w+);", HEADER.read_text()))
    binary = FMU_BUILD_DIR / "fmi3" / name / "binaries" / "x86_64-linux" / f"{name}.so"
    listing = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True,
                             text=True, check=True).stdout
    exported = {line.split()[-1] for line in listing.splitlines() if line.strip()}
    assert len(wanted) == 75 and exported == wanted


@pytest.mark.parametrize("name", NAMES)
def test_the_description_has_the_fmi2_variables_and_one_reference_per_variable(name):
    two = read_model_description(str(FMU_BUILD_DIR / f"{name}.fmu"))
    three = read_model_description(str(fmi3(name)))
    assert three.fmiVersion == "3.0" and three.guid == two.guid
    kinds = {"Float64": "Real", "Int32": "Integer"}
    variables = {v.name: (kinds.get(v.type, v.type), v.causality, v.unit)
                 for v in three.modelVariables if v.causality != "independent"}
    assert variables == {v.name: (v.type, v.causality, v.unit) for v in two.modelVariables}
    references = [v.valueReference for v in three.modelVariables]
    assert len(set(references)) == len(references)


@pytest.mark.parametrize("step_s", [0.001, 0.002])
@pytest.mark.parametrize("name", NAMES)
def test_fmpy_gets_the_fmi2_builds_outputs_bit_for_bit(name, step_s):
    outputs = [v.name for v in read_model_description(str(fmi3(name))).modelVariables
               if v.causality == "output"]
    runs = [simulate_fmu(str(path), stop_time=0.1, step_size=step_s, output_interval=step_s,
                         output=outputs)
            for path in (FMU_BUILD_DIR / f"{name}.fmu", fmi3(name))]
    assert len(runs[0]) == len(runs[1]) > 10
    for output in outputs:
        assert np.array_equal(runs[0][output], runs[1][output]), output


def _run(tmp_path, label, swaps):
    out = tmp_path / label
    command = [sys.executable, "-m", "rss6.cli", "run", "track_circle", "--no-progress",
               "--out", str(out), "--set", "scenario.stop_time_s=0.4"]
    for role, name in swaps:
        command += ["--swap", f"{role}={fmi3(name)}"]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=REPO_ROOT)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return json.loads((out / "summary.json").read_text()), np.load(out / "results.npy")


def test_the_master_runs_the_fmi3_controller_and_bus_with_the_fmi2_results(tmp_path):
    summary2, results2 = _run(tmp_path, "fmi2", [])
    summary3, results3 = _run(tmp_path, "fmi3", [("controller", "CascadeController"),
                                                 ("bus", "DynamixelBus")])
    timing = re.compile(r"wall|realtime|fraction|plots|fmus|overrides")   # not the outcome
    figures = {k: v for k, v in summary2.items() if not timing.search(k)}
    assert figures == {k: summary3[k] for k in figures}
    assert summary3["passed"] is summary2["passed"]
    assert results2.dtype == results3.dtype
    for name in results2.dtype.names:
        assert np.array_equal(results2[name], results3[name]), name
