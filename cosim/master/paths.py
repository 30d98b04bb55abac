"""Where the scenarios and their references live."""
from __future__ import annotations

from pathlib import Path

from rss6.paths import REPO_ROOT

SCENARIO_DIR = REPO_ROOT / "scenarios"
REFERENCE_DIR = SCENARIO_DIR / "references"
DEFAULT_SYSTEM = SCENARIO_DIR / "system.ssd"


def resolve_scenario(name_or_path: str | Path) -> Path:
    """A scenario name (``track_circle``) or a path, as the path of its TOML."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        return path
    return SCENARIO_DIR / f"{name_or_path}.toml"
