"""Every FMU in fmus/build/ run by three FMI importers, results compared (`rss6 hosts`).

Hosts: fmpy (``simulate_fmu``, in this process: the reference), fmusim (the Modelica
Association's simulator, Rust) and FMUComplianceChecker (over FMI Library, C), both
prebuilt in ``../shared/tools/`` beside the checkout. Per FMU: ``fmusim validate``, then
each external host simulates with its defaults at each communication step. A run passes
when the host exits 0, prints no error and no warning, and every output it wrote equals
fmpy's at every common time (to the CSV's printed precision). The markdown table of
docs/fmus.md is :func:`markdown` of :func:`matrix`.
"""
from __future__ import annotations

import csv
import os
import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.master.fmpy_ssp import simulate_alone_with_fmpy
from cosim.master.paths import FMU_BUILD_DIR, REPO_ROOT

TOOLS_DIR = REPO_ROOT.parent / "shared" / "tools"
HOSTS = ("fmusim", "fmuCheck.linux64")
STEPS_S = (0.001, 0.002)
STOP_TIME_S = {"Rss6Plant": 0.02}      # the plant runs Exudyn: short
DEFAULT_STOP_TIME_S = 0.1
# The CSVs print 16-17 significant digits, but FMUComplianceChecker accumulates its time
# (t += h: 0.009000000000000001 after nine 1 ms steps) where fmpy computes k * h, and the
# plant's Exudyn step starts at the t it is given: 1.6e-10 apart at 1 ms, the others 0.
RELATIVE_TOLERANCE = 1e-9
TIMEOUT_S = 300
# a host's summary lines that count zero problems are not problems
_ZERO_COUNTS = re.compile(r"\b0 (warning\(s\) and error\(s\)|warning\(s\)|error\(s\))",
                          re.IGNORECASE)
_PROBLEM = re.compile(r"error|warning", re.IGNORECASE)


@dataclass
class HostRun:
    fmu: str
    host: str
    step_s: float | None   # None: validation
    passed: bool
    detail: str            # what failed, or the largest difference to fmpy


def fmus_in(folder: Path = FMU_BUILD_DIR) -> list[Path]:
    """The FMUs in fmus/build/ (FMI 2) and fmus/build/fmi3/ (FMI 3), sorted."""
    return sorted(folder.glob("*.fmu")) + sorted((folder / "fmi3").glob("*.fmu"))


def label(fmu: Path) -> str:
    """The FMU's name as the table shows it: its path under fmus/build/ (fmi3/Name.fmu)."""
    path = fmu.resolve()
    return str(path.relative_to(FMU_BUILD_DIR)) if path.is_relative_to(FMU_BUILD_DIR) \
        else path.name


def tool(host: str) -> Path:
    return TOOLS_DIR / host


def problems(output: str) -> list[str]:
    """The lines of a host's output that report an error or a warning."""
    return [line.strip() for line in output.splitlines()
            if _PROBLEM.search(_ZERO_COUNTS.sub("", line))]


def stop_time_s(fmu: Path) -> float:
    return STOP_TIME_S.get(fmu.stem, DEFAULT_STOP_TIME_S)


def host_command(host: str, fmu: Path, step_s: float, stop_s: float, out_csv: Path,
                 log: Path) -> list[str]:
    if host == "fmusim":
        return [str(tool(host)), "simulate", "--output-interval", repr(step_s), "--stop-time",
                repr(stop_s), "--output-file", str(out_csv), str(fmu)]
    return [str(tool(host)), "-h", repr(step_s), "-s", repr(stop_s), "-o", str(out_csv),
            "-e", str(log), str(fmu)]


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A host's result file as columns by name (booleans as 0/1)."""
    with open(path, newline="") as file:
        rows = list(csv.reader(file))
    words = {"true": 1.0, "false": 0.0}

    def number(text: str) -> float:
        word = text.strip().lower()
        return words[word] if word in words else float(word)

    columns = {name: [] for name in rows[0]}
    for row in rows[1:]:
        for name, text in zip(rows[0], row):
            columns[name].append(number(text))
    return {name: np.array(values) for name, values in columns.items()}


def largest_difference(host: dict[str, np.ndarray], reference: np.ndarray) -> tuple[float, str]:
    """Largest |host - fmpy| / max(1, |fmpy|) over the outputs and common times."""
    times = host["time"]
    rows = {round(float(t), 9): k for k, t in enumerate(reference["time"])}
    pairs = [(k, rows[round(float(t), 9)]) for k, t in enumerate(times)
             if round(float(t), 9) in rows]
    if not pairs:
        return np.inf, "no common time"
    worst, where = 0.0, ""
    mine, theirs = zip(*pairs)
    for name in reference.dtype.names:
        if name == "time" or name not in host:
            continue
        a = host[name][list(mine)].astype(float)
        b = reference[name][list(theirs)].astype(float)
        difference = np.abs(a - b) / np.maximum(1.0, np.abs(b))
        if difference.size and difference.max() > worst:
            worst, where = float(difference.max()), name
    return worst, where


def run_host(fmu: Path, host: str, step_s: float, env: dict | None = None,
             cwd: Path | None = None) -> HostRun:
    """One host simulating `fmu` at `step_s`, compared with fmpy."""
    fmu = fmu.resolve()
    stop_s = stop_time_s(fmu)
    with tempfile.TemporaryDirectory(prefix="rss6_hosts_") as scratch:
        out_csv, log = Path(scratch) / "out.csv", Path(scratch) / "check.log"
        try:
            done = subprocess.run(host_command(host, fmu, step_s, stop_s, out_csv, log),
                                  capture_output=True, text=True, timeout=TIMEOUT_S,
                                  cwd=cwd or scratch, env=env)
        except subprocess.TimeoutExpired:
            return HostRun(label(fmu), host, step_s, False, f"no result in {TIMEOUT_S} s (hang)")
        output = done.stdout + done.stderr + (log.read_text() if log.exists() else "")
        found = problems(output)
        if done.returncode != 0 or found or not out_csv.exists():
            first = found[0] if found else output.strip()[-300:]
            return HostRun(label(fmu), host, step_s, False,
                           f"exit {done.returncode}: {first}")
        result = read_csv(out_csv)
    names = [name for name in result if name != "time"]
    difference, name = largest_difference(result, simulate_alone_with_fmpy(fmu, step_s, stop_s, names))
    passed = difference <= RELATIVE_TOLERANCE
    return HostRun(label(fmu), host, step_s, passed,
                   f"{len(names)} outputs, largest difference to fmpy {difference:.1e}"
                   + (f" ({name})" if name else ""))


def validate(fmu: Path) -> HostRun:
    done = subprocess.run([str(tool("fmusim")), "validate", str(fmu.resolve())], capture_output=True,
                          text=True, timeout=TIMEOUT_S)
    found = problems(done.stdout + done.stderr)
    passed = done.returncode == 0 and not found
    return HostRun(label(fmu), "fmusim validate", None, passed,
                   "valid" if passed else f"exit {done.returncode}: {(found or [''])[0]}")


def hosts_for(fmu: Path) -> tuple[str, ...]:
    """FMUComplianceChecker knows FMI 1.0 and 2.0 only."""
    return HOSTS if fmu.parent.name != "fmi3" else ("fmusim",)


def matrix(fmus: list[Path] | None = None, progress=print) -> list[HostRun]:
    rows = []
    for fmu in fmus or fmus_in():
        rows.append(validate(fmu))
        progress(f"{label(fmu)}: {rows[-1].detail}")
        for host in hosts_for(fmu):
            for step_s in STEPS_S:
                rows.append(run_host(fmu, host, step_s))
                progress(f"{label(fmu)} {host} {step_s * 1e3:g} ms: "
                         f"{'pass' if rows[-1].passed else 'FAIL'} {rows[-1].detail}")
    return rows


def markdown(rows: list[HostRun]) -> str:
    lines = ["| FMU | host | step | result |", "|---|---|---|---|"]
    for row in rows:
        step = "" if row.step_s is None else f"{row.step_s * 1e3:g} ms"
        lines.append(f"| {row.fmu} | {row.host} | {step} | "
                     f"{'pass' if row.passed else '**FAIL**'}: {row.detail} |")
    return "\n".join(lines) + "\n"


def tools_present() -> bool:
    return all(os.access(tool(host), os.X_OK) for host in HOSTS)

