"""`rss6 virtual-robot --link PATH [--plant FMU] [--realtime | --lockstep] [--scenario FILE]`.

Six MX-64T servos on a pseudo-terminal, answering Dynamixel Protocol 1.0 from their control
tables (``models.mx64_firmware``), moved by a plant FMU (``cosim.virtual_robot``). Prints the
pty's path, serves until SIGINT/SIGTERM (or ``--duration``), then removes the link, prints
its report (plant time, host cycles, lateness in real time) and writes ``--record``.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cosim.master.paths import REPO_ROOT

DEFAULT_PLANT = REPO_ROOT / "fmus" / "build" / "Rss6Plant.fmu"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--link", required=True,
                        help="make this symlink to the pseudo-terminal (refused if the path exists)")
    parser.add_argument("--plant", type=Path, default=DEFAULT_PLANT, metavar="FMU",
                        help="an FMU of the plant role (docs/contracts.md); default "
                             "fmus/build/Rss6Plant.fmu")
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument("--realtime", dest="lockstep", action="store_false",
                       help="plant time follows the wall clock (default); the report says "
                            "how late it ran")
    clock.add_argument("--lockstep", dest="lockstep", action="store_true",
                       help="plant time is the wire time of the bytes (deterministic)")
    parser.add_argument("--scenario", metavar="FILE",
                        help="apply this scenario's loads, obstacle and plant parameters "
                             "(a name from `rss6 scenarios` or a TOML path)")
    parser.add_argument("--set", action="append", default=[], metavar="plant.NAME=VALUE",
                        help="a plant parameter, as `rss6 run --set`")
    parser.add_argument("--record", type=Path, metavar="FILE.npy",
                        help="write the scenario's recorded plant signals (plant time) here "
                             "on exit, and the report beside it as FILE.json")
    parser.add_argument("--no-plant", action="store_true",
                        help="no plant: the servos answer but do not move (protocol benchmarks)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="stop after S seconds of wall time (default: until SIGINT/SIGTERM)")


def _fail(message: str) -> int:
    print(f"virtual-robot: {message}", file=sys.stderr)
    return 2


def run(args: argparse.Namespace) -> int:
    from cosim.master.errors import CosimError
    from cosim.master.paths import resolve_scenario
    from cosim.master.scenario import load_scenario
    from cosim.virtual_robot import PlantError, PlantServos, VirtualRobot, make_servos, plant_setup
    from models.params import load_robot
    from rss6.servo_port import PortError, ServoPort, check_link, serve_until_signal

    sets = {}
    for item in args.set:
        name, eq, value = item.partition("=")
        if not eq or not name.startswith("plant."):
            return _fail(f"--set {item!r}: expected plant.NAME=VALUE")
        sets[name] = value
    try:
        check_link(args.link)
        if not args.no_plant and not args.plant.is_file():
            raise PlantError(f"--plant {args.plant}: no such FMU (run `make setup` to build it)")
        if args.record is not None and not args.record.parent.is_dir():
            raise PlantError(f"--record {args.record}: folder {args.record.parent} does not exist")
        scenario = load_scenario(resolve_scenario(args.scenario)) if args.scenario else None
        robot = load_robot()
        bus = make_servos(robot["servo.ids"], robot["bus.baud_rate_bps"], robot["bus.return_delay_s"])
        plant = None if args.no_plant else PlantServos(args.plant, plant_setup(scenario, sets))
    except (PortError, PlantError, CosimError, ValueError) as error:
        return _fail(str(error))
    except Exception as error:  # noqa: BLE001 - an FMU that fails to start: one line
        return _fail(f"--plant {args.plant}: {type(error).__name__}: {error}")
    robot_end = VirtualRobot(bus, plant, args.lockstep, robot["bus.control_period_s"])
    try:
        port = ServoPort(robot_end, link=args.link)
    except PortError as error:
        return _fail(str(error))
    try:
        serve_until_signal(port, args.duration)
    finally:
        report = robot_end.report()
        if plant is not None:
            if args.record is not None:
                import numpy as np
                np.save(args.record, plant.record_array())
            plant.end()
        if args.record is not None:
            args.record.with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n")
        print("virtual-robot: " + ", ".join(f"{k} {v:.6g}" if isinstance(v, float) else f"{k} {v}"
                                            for k, v in report.items()), file=sys.stderr)
    return 0
