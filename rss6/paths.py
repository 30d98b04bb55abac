"""Where the project's built artefacts live (the repository checkout, not site-packages)."""
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
BUILD_DIR = REPO_ROOT / "build"
FMU_BUILD_DIR = REPO_ROOT / "fmus" / "build"
