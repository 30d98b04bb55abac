"""`rss6 compare RESULT REFERENCE [--tolerances FILE.toml]`: which signals differ, and when.

Exit status: 0 they agree, 1 some signal differs, 2 a file or tolerance cannot be used.
"""
from __future__ import annotations

import argparse
import math
import tomllib
from pathlib import Path

from cosim.master.errors import ScenarioError


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("result", type=Path, help="results .csv or .npy (or a run's folder)")
    parser.add_argument("reference", type=Path, help="reference .csv or .npy")
    parser.add_argument("--tolerances", type=Path, metavar="FILE.toml",
                        help="a scenario TOML (its [compare] table) or a TOML of default_abs, "
                             "default_rel, signals")
    parser.add_argument("--abs", type=float, default=None, help="default absolute tolerance")
    parser.add_argument("--rel", type=float, default=None,
                        help="default tolerance relative to each signal's peak")


_TOLERANCE_KEYS = ("default_abs", "default_rel", "signals")


def load_tolerances(path: Path) -> dict:
    """The ``[compare]`` table of a scenario file (none: the defaults), or a TOML of just
    ``default_abs``, ``default_rel`` and ``signals`` (signal -> absolute tolerance).

    Raises
    ------
    ScenarioError
        Unreadable TOML, an unknown key, a tolerance that is not a non-negative number;
        naming the file and the key.
    """
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(f"{path}: cannot read tolerances ({error})") from None
    is_scenario = "compare" in data or "system" in data or "stop_time_s" in data
    table, where = (data.get("compare", {}), "compare.") if is_scenario else (data, "")
    if not isinstance(table, dict):
        raise ScenarioError(f"{path}: {where or 'the file'} must be a table")
    for key, value in table.items():
        if key not in _TOLERANCE_KEYS:
            raise ScenarioError(f"{path}: {where}{key}: unknown key (known: "
                                f"{', '.join(_TOLERANCE_KEYS)})")
        values = value.items() if key == "signals" and isinstance(value, dict) else [(None, value)]
        if key == "signals" and not isinstance(value, dict):
            raise ScenarioError(f"{path}: {where}signals: must be a table of signal = tolerance")
        for name, tolerance in values:
            if (isinstance(tolerance, bool) or not isinstance(tolerance, (int, float))
                    or not tolerance >= 0.0 or not math.isfinite(tolerance)):
                label = f"{where}{key}" + (f".{name!r}" if name else "")
                raise ScenarioError(f"{path}: {label}: must be a non-negative number, got "
                                    f"{tolerance!r}")
    return dict(table)


def run(args: argparse.Namespace) -> int:
    from cosim.master.results import compare, read_results

    result_path = args.result / "results.npy" if args.result.is_dir() else args.result
    tolerances = load_tolerances(args.tolerances) if args.tolerances else {}
    for option, key, value in (("--abs", "default_abs", args.abs),
                               ("--rel", "default_rel", args.rel)):
        if value is not None:
            if not (value >= 0.0 and math.isfinite(value)):
                raise ScenarioError(f"{option} {value}: must be a non-negative number")
            tolerances[key] = value
    differences = compare(read_results(result_path), read_results(args.reference), tolerances)
    if not differences:
        print(f"{result_path} agrees with {args.reference}")
        return 0
    print(f"{len(differences)} signal(s) differ from {args.reference}:")
    for difference in differences:
        print(f"  {difference}")
    return 1
