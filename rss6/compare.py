"""`rss6 compare RESULT REFERENCE [--tolerances FILE.toml]`: which signals differ, and when."""
from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

from cosim.master.errors import CosimError, ScenarioError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("result", type=Path, help="results .csv or .npy (or a run's folder)")
    parser.add_argument("reference", type=Path, help="reference .csv or .npy")
    parser.add_argument("--tolerances", type=Path, metavar="FILE.toml",
                        help="a scenario TOML (its [compare] table) or a TOML of default_abs, "
                             "default_rel, signals")
    parser.add_argument("--abs", type=float, default=None, help="default absolute tolerance")
    parser.add_argument("--rel", type=float, default=None,
                        help="default tolerance relative to each signal's peak")


def load_tolerances(path: Path) -> dict:
    """The ``[compare]`` table of a scenario, or a whole tolerance TOML."""
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"{path}: cannot read tolerances ({error})") from error
    return dict(data.get("compare", data))


def run(args: argparse.Namespace) -> int:
    from cosim.master.results import compare, read_results

    try:
        result_path = args.result / "results.npy" if args.result.is_dir() else args.result
        tolerances = load_tolerances(args.tolerances) if args.tolerances else {}
        if args.abs is not None:
            tolerances["default_abs"] = args.abs
        if args.rel is not None:
            tolerances["default_rel"] = args.rel
        differences = compare(read_results(result_path), read_results(args.reference), tolerances)
    except CosimError as error:
        print(f"rss6 compare: {error}", file=sys.stderr)
        return 1
    if not differences:
        print(f"{result_path} agrees with {args.reference}")
        return 0
    print(f"{len(differences)} signal(s) differ from {args.reference}:")
    for difference in differences:
        print(f"  {difference}")
    return 1
