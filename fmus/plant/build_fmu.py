"""Build fmus/build/Rss6Plant.fmu from rss6_plant_fmu.py with pythonfmu (called by make).

Usage: ``python fmus/plant/build_fmu.py OUTPUT.fmu``
"""
import sys
import tempfile
from pathlib import Path

from pythonfmu import FmuBuilder

SCRIPT = Path(__file__).with_name("rss6_plant_fmu.py")


def main(output: str) -> int:
    target = Path(output).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rss6_plant_fmu_") as scratch:
        built = FmuBuilder.build_FMU(SCRIPT, dest=scratch)
        Path(built).replace(target)
    print(f"built {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
