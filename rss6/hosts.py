"""`rss6 hosts [FMU ...] [--out FILE]`: every FMU in three FMI hosts, a pass/fail table.

The runs and the comparison are `cosim.master.hosts`; this module handles the arguments and
prints (and with --out writes) the markdown table of docs/fmus.md.
"""
from __future__ import annotations

import os
from pathlib import Path

from cosim.master.hosts import HOSTS, markdown, matrix, tool


def configure(parser) -> None:
    parser.add_argument("--out", type=Path, metavar="FILE",
                        help="also write the markdown table to FILE")
    parser.add_argument("fmus", nargs="*", type=Path, metavar="FMU",
                        help="FMUs to run (default: every FMU in fmus/build/ and fmus/build/fmi3/)")


def run(args) -> int:
    missing = [str(tool(host)) for host in HOSTS if not os.access(tool(host), os.X_OK)]
    if missing:
        print(f"rss6 hosts: the FMI hosts are missing: {', '.join(missing)}")
        return 2
    absent = [str(path) for path in args.fmus if not path.is_file()]
    if absent:
        print(f"rss6 hosts: no such FMU: {', '.join(absent)}")
        return 2
    rows = matrix(args.fmus or None)
    table = markdown(rows)
    print(table, end="")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(table)
        print(f"wrote {args.out}")
    return 0 if all(row.passed for row in rows) else 1
