"""`rss6 bench TARGET [--json FILE]`: run one benchmark, print its figures, write JSON.

A target module exposes ``measure(args) -> dict`` of figures (numbers and booleans). The
options are common to all targets; a target is imported only when it runs.
"""
from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

from cosim.master.paths import PLANT_FMUS

# target -> (module, what it measures)
BENCHES: dict[str, tuple[str, str]] = {
    "core": ("cosim.bench.core", "controller core force monitor: native C loop and Python binding rates"),
    "bus": ("cosim.bench.bus", "Dynamixel codec encode+decode rate (native loop) and DynamixelBus.fmu doStep time"),
    "controller": ("cosim.bench.controller", "CascadeController.fmu doStep through fmpy vs Trivial.fmu (ratio, target <= 2)"),
    "sweep": ("cosim.bench.sweep", "sweep engine: 16-run study on 1 and 2 local Dask workers (speed-up, overhead)"),
    "plant": ("cosim.bench.plant", "Rss6Plant.fmu 1 ms step vs one standalone Exudyn SolveDynamic (ratio <= 1.3, >= 2x real time); Rss6PlantMuJoCo.fmu's step (>= 50x real time)"),
    "cosim": ("cosim.bench.master", "master: track_circle real-time factor, overhead outside doStep, vs fmpy's SSP run (--plant mujoco: on the MuJoCo plant)"),
    "plants-agree": ("cosim.bench.plants_agree", "every scenario on the Exudyn and the MuJoCo plant: verdicts, figures, crank/torque agreement, loop closure"),
}


def configure(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="target", metavar="TARGET", required=True)
    for name, (module_name, summary) in BENCHES.items():
        target_parser = sub.add_parser(name, help=summary, description=summary)
        target_parser.add_argument("--json", type=Path, metavar="FILE",
                                   help="also write the figures to FILE as JSON")
        target_parser.add_argument("--quick", action="store_true",
                                   help="fewer repetitions (a smoke run, figures less precise)")
        if name == "cosim":
            target_parser.add_argument("--plant", choices=sorted(PLANT_FMUS), default="exudyn",
                                       help="the plant FMU of the loop (default exudyn)")
        target_parser.set_defaults(_bench_module=module_name)


def run(args: argparse.Namespace) -> int:
    module = importlib.import_module(args._bench_module)
    figures = module.measure(args)
    width = max(len(key) for key in figures)
    for key, value in figures.items():
        shown = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"{key:<{width}}  {shown}")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
