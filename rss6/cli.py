"""The `rss6` command: one subcommand per job, each implemented in the package that owns it.

A subcommand module exposes ``configure(parser)`` and ``run(args) -> int``; it is imported
only when its command runs, so ``rss6 --help`` stays instant.
"""
from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys

# name -> (module, one line saying what the command produces)
COMMANDS: dict[str, tuple[str, str]] = {
    "bench": ("rss6.bench", "benchmarks: print figures and write --json (core, ...)"),
    "sweep": ("rss6.sweep", "parameter sweeps and Monte-Carlo studies on Dask: results.csv, report.json, plots, report.html"),
    "workspace": ("rss6.workspace", "check the design cylinder: writes workspace.png and workspace.json"),
    "draw": ("rss6.draw", "draw the robot at a pose: writes a PNG"),
    "run": ("rss6.run", "run a scenario: DIR/summary.json, results.csv/.npy, PNG plots, report.html"),
    "animate": ("rss6.animate", "animate a run from its recorded truth: RESULT_DIR/animation.mp4 (or .gif), into its report.html"),
    "identify": ("rss6.identify", "identify the robot through the loop: identified.toml (an overlay for rss6 run --nominal), report.md with the fit, its condition number, validation residuals, plots"),
    "compare": ("rss6.compare", "compare a result with a reference, per-signal tolerances"),
    "scenarios": ("rss6.scenarios", "list the committed scenarios, one line each"),
    "analyse": ("rss6.analyse", "stability of the servo and impedance loops: report.md, report.html, analysis.json, PNG figures"),
    "hosts": ("rss6.hosts", "run every FMU in fmus/build/ in fmusim, FMUComplianceChecker and fmpy at 1 and 2 ms: a pass/fail table (--out FILE writes it)"),
    "servo-emulator": ("rss6.servo_emulator", "emulate six MX-64 servos (Protocol 1.0) on a pseudo-terminal; prints its path"),
    "virtual-robot": ("rss6.virtual_robot", "six MX-64T servos on a pseudo-terminal moved by a plant FMU (lock-step or real time); prints its path"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rss6",
        description="Co-simulation workbench for sensorless full-body compliance of a 6-RSS "
                    "robot. Errors are one line on stderr; exit status 0 done, 1 a run or "
                    "check that failed, 2 bad input or configuration, 130 interrupted.",
        epilog="--debug (anywhere on the line): a traceback instead of the one-line error.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, (module_name, summary) in COMMANDS.items():
        command_parser = sub.add_parser(name, help=summary, description=summary)
        command_parser.set_defaults(_module=module_name)
    return parser


def _expected_status(error: BaseException) -> int | None:
    status = getattr(type(error), "exit_status", None)
    if isinstance(status, int):
        return status
    return 2 if isinstance(error, OSError) else None   # a path given that cannot be used


def exit_status(error: BaseException) -> int:
    """The exit status of an error that reached the command line: its class's
    ``exit_status`` (2 for bad input and configuration, 1 for a run that failed; an OSError
    2), 1 for anything else."""
    status = _expected_status(error)
    return 1 if status is None else status


def error_line(command: str, error: BaseException) -> str:
    """``rss6 COMMAND: message`` for an expected error (its message names the file, key or
    value); for an unexpected one, its type too and how to get the traceback."""
    message = str(error) or type(error).__name__
    if _expected_status(error) is None:
        message = (f"internal error, {type(error).__name__}: {message} "
                   "(rerun with --debug for the traceback)")
    return f"rss6 {command}: {message}"


def _quiet_stdout() -> None:
    """The reader of stdout went away (``rss6 scenarios | head -2``): send what is left
    nowhere, so the exit does not fail flushing it."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


INTERRUPTED = 130   # the shell's status for a command ended by SIGINT


def _terminate(number, frame):
    raise KeyboardInterrupt(signal.Signals(number).name)


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:       # before the command started: nothing to save
        print("rss6: interrupted", file=sys.stderr)
        return INTERRUPTED


def _main(argv: list[str] | None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    argv = [a for a in argv if a != "--debug"]
    parser = build_parser()
    # Parse the command name first, then let its module add its own options.
    known, _ = parser.parse_known_args(argv[:1] or ["--help"])
    module = importlib.import_module(known._module)
    command_parser = parser._subparsers._group_actions[0].choices[known.command]
    module.configure(command_parser)
    args = parser.parse_args(argv)
    # SIGTERM ends a command as SIGINT does (a run stops at its current step and saves what
    # it computed, rss6 run; anything else unwinds), so the exit handlers still clean up
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _run(known.command, module, args, debug)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(command: str, module, args: argparse.Namespace, debug: bool) -> int:
    """Run the command: an expected error is one line and its status (`exit_status`), an
    interrupt 130, a closed stdout nothing; a traceback only with `debug`."""
    try:
        status = int(module.run(args) or 0)
        sys.stdout.flush()
        return status
    except KeyboardInterrupt:
        print(f"rss6 {command}: interrupted", file=sys.stderr)
        return INTERRUPTED
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except Exception as error:  # noqa: BLE001 - the one error policy of the command line
        if debug:
            raise
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            _quiet_stdout()
        print(error_line(command, error), file=sys.stderr)
        return exit_status(error)


if __name__ == "__main__":
    sys.exit(main())
