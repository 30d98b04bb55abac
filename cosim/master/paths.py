"""Where the checkout's built artefacts, scenarios and references live (the repository
checkout, not site-packages), and the plant FMUs by name."""
from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
BUILD_DIR = REPO_ROOT / "build"
FMU_BUILD_DIR = REPO_ROOT / "fmus" / "build"
SCENARIO_DIR = REPO_ROOT / "scenarios"
REFERENCE_DIR = SCENARIO_DIR / "references"
DEFAULT_SYSTEM = SCENARIO_DIR / "system.ssd"
# the plant FMUs a run, a study or a bench can choose by name (docs/plant.md)
PLANT_FMUS = {"exudyn": FMU_BUILD_DIR / "Rss6Plant.fmu",
              "mujoco": FMU_BUILD_DIR / "Rss6PlantMuJoCo.fmu"}


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A scenario name (``track_circle``) or a path, as the path of its TOML."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    return SCENARIO_DIR / f"{name_or_path}.toml"
