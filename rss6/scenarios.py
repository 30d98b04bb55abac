"""`rss6 scenarios`: the committed scenarios, one line each."""
from __future__ import annotations

import argparse

from cosim.master.errors import ScenarioError
from cosim.master.paths import SCENARIO_DIR


def configure(parser: argparse.ArgumentParser) -> None:
    pass


def run(args: argparse.Namespace) -> int:
    from cosim.master.scenario import load_scenario

    for path in sorted(SCENARIO_DIR.glob("*.toml")):
        try:
            line = load_scenario(path).description
        except ScenarioError as error:
            line = f"(malformed: {error})"
        print(f"{path.stem:<18} {line}")
    return 0
