"""The committed model descriptions (fmus/*/modelDescription.xml, kept beside their sources as
the Reference-FMUs keep theirs) are what the generators write from the variable tables and
models/robot.toml. After a change, `make model-descriptions` writes them anew."""
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

# FMU folder -> the generator's command, writing modelDescription.xml into the folder `out`
GENERATORS = {
    "bus": lambda out: ["fmus/bus/make_model_description.py", "--robot", "models/robot.toml",
                        "--xml", str(out / "modelDescription.xml"),
                        "--header", str(out / "bus_variables.h")],
    "controller": lambda out: ["fmus/controller/generate.py", "--out", str(out)],
    "plant": lambda out: ["fmus/plant/make_plant_fmu.py", "--out", str(out)],
    "plant_mujoco": lambda out: ["fmus/plant_mujoco/generate.py", "--out", str(out)],
}


@pytest.mark.parametrize("fmu", sorted(GENERATORS))
def test_committed_model_description_is_the_generated_one(fmu, tmp_path):
    out = tmp_path / fmu
    subprocess.run([sys.executable, *GENERATORS[fmu](out)], cwd=REPO_ROOT, check=True,
                   capture_output=True)
    committed = REPO_ROOT / "fmus" / fmu / "modelDescription.xml"
    assert committed.read_text() == (out / "modelDescription.xml").read_text(), (
        f"{committed.relative_to(REPO_ROOT)} differs from what its generator writes: run "
        "`make model-descriptions` and commit the result")
