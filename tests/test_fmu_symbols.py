"""The C FMUs export only FMI functions, so several of them live in one process.

A host may load FMU binaries RTLD_GLOBAL (e.g. to let one FMU's libraries resolve another's);
a binary that exported its internals (`FMU_MODEL`, `fmu_log`, `rss6_*`) would then bind the
next FMU's calls to the first one's symbols (the controller used to read Trivial's model
table and refuse its own GUID).
"""
import json
import subprocess
import sys

import pytest

from cosim.master.paths import FMU_BUILD_DIR

C_FMUS = ("Trivial", "DynamixelBus", "CascadeController", "Rss6PlantMuJoCo")


def binary(name):
    return FMU_BUILD_DIR / name / "binaries" / "linux64" / f"{name}.so"


@pytest.mark.parametrize("name", C_FMUS)
def test_only_fmi2_functions_are_exported(name):
    listing = subprocess.run(["nm", "-D", "--defined-only", str(binary(name))],
                             capture_output=True, text=True, check=True).stdout
    exported = [line.split()[-1] for line in listing.splitlines() if line.strip()]
    assert exported and all(symbol.startswith("fmi2") for symbol in exported), exported


# Runs in a fresh process: loads `preload` RTLD_GLOBAL first (if any), then simulates the
# controller and the bus with fmpy and prints their last outputs.
_RUN = """
import ctypes, json, os, sys
from fmpy import simulate_fmu
if sys.argv[1]:
    ctypes.CDLL(sys.argv[1], mode=os.RTLD_GLOBAL | os.RTLD_NOW)
out = {}
for name, outputs in (("CascadeController", ["goal_position[1]", "pose_cmd[3]", "mode"]),
                      ("DynamixelBus", ["position[1]", "dxl_goal_position[2]", "bus_ok"])):
    result = simulate_fmu(os.path.join(sys.argv[2], name + ".fmu"), stop_time=0.05,
                          step_size=0.002, output=outputs)
    out[name] = [float(result[-1][n]) for n in outputs]
print(json.dumps(out))
"""


def _last_outputs(preload: str) -> dict:
    done = subprocess.run([sys.executable, "-c", _RUN, preload, str(FMU_BUILD_DIR)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.splitlines()[-1])


def test_two_c_fmus_loaded_rtld_global_in_one_process_give_their_own_results():
    alone = _last_outputs("")
    for preload in ("Trivial", "DynamixelBus"):
        assert _last_outputs(str(binary(preload))) == alone, preload
