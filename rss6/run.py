"""`rss6 run SCENARIO [--out DIR] [--swap ROLE=PATH.fmu] [--set NAME=VALUE]`."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.master.errors import CosimError
from cosim.master.paths import resolve_scenario


def _pairs(values: list[str], option: str) -> dict[str, str]:
    pairs = {}
    for item in values:
        name, eq, value = item.partition("=")
        if not eq or not name:
            raise SystemExit(f"rss6 run: {option} {item!r}: expected NAME=VALUE")
        pairs[name] = value
    return pairs


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("scenario", help="scenario name (see `rss6 scenarios`) or TOML path")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default out/<scenario>)")
    parser.add_argument("--swap", action="append", default=[], metavar="ROLE=PATH.fmu",
                        help="replace a component's FMU (checked against its role's contract)")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="set component.parameter (or scenario.stop_time_s)")
    parser.add_argument("--nominal", type=Path, default=None, metavar="FILE",
                        help="the controller's nominal model from an overlay of robot.toml "
                             "keys (rss6 identify's identified.toml), as controller parameters; "
                             "--set wins over it")
    parser.add_argument("--hardware", metavar="PATH",
                        help="the bus in serial mode on PATH with the plant behind it: real "
                             "servos (no loads applied), or, if nothing is at PATH, a lock-step "
                             "`rss6 virtual-robot` the run starts there with the scenario's loads")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--check", action="store_true",
                        help="exit with status 2 when the scenario's pass figures fail")
    parser.add_argument("--write-reference", type=float, default=None, metavar="INTERVAL_S",
                        help="also write the results, decimated to INTERVAL_S, as the "
                             "scenario's committed reference (scenarios/references/NAME.csv)")


def run(args: argparse.Namespace) -> int:
    from cosim.master.runner import run_scenario
    from cosim.master.verdict import describe_failed

    path = resolve_scenario(args.scenario)
    out = args.out if args.out is not None else Path("out") / path.stem
    swaps = {k: Path(v) for k, v in _pairs(args.swap, "--swap").items()}
    sets = _pairs(args.set, "--set")
    if args.nominal is not None:
        from cosim.identify.overlay import overlay_sets

        if not args.nominal.is_file():
            print(f"rss6 run: --nominal {args.nominal}: no such file", file=sys.stderr)
            return 1
        sets = {**overlay_sets(args.nominal), **sets}
    try:
        summary = run_scenario(path, out, sets, swaps,
                               progress=not args.no_progress, hardware=args.hardware)
    except CosimError as error:
        print(f"rss6 run: {error}", file=sys.stderr)
        return 1
    for key, value in summary.items():
        if isinstance(value, (int, float, bool, str)) and key != "description":
            print(f"{key:<26} {value:.6g}" if isinstance(value, float) and not isinstance(value, bool)
                  else f"{key:<26} {value}")
    for line in describe_failed(summary.get("checks", [])):
        print(line)
    if "hardware" in summary:
        entry = summary["hardware"]
        print(f"{'hardware':<26} {entry['servo_end']} on {entry['device']}; loads "
              f"{'applied' if entry['loads_applied'] else 'NOT applied'}")
    print(f"results, summary.json and plots in {out}/")
    if args.write_reference is not None:
        from cosim.master.paths import REFERENCE_DIR
        from cosim.master.results import decimate, read_results, write_csv

        reference = write_csv(decimate(read_results(out / "results.npy"), args.write_reference),
                              REFERENCE_DIR / f"{path.stem}.csv", significant_digits=9)
        print(f"reference written to {reference}")
    return 2 if args.check and summary.get("passed") is False else 0
