"""Results on disk and their comparison with a reference.

Results are NumPy structured arrays: ``time`` (s) and one field per ``component.variable``.
They are written as CSV (header = field names) and as ``.npy`` (compact, exact, typed).
`compare` interpolates a result onto the reference's times and returns, per signal beyond its
tolerance, where and by how much it differs (a list of problems, empty when they agree).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from cosim.master.errors import ScenarioError

DEFAULT_ABS = 1e-6
DEFAULT_REL = 1e-3
CSV_CHUNK_ROWS = 4096   # rows made Python objects at a time when writing CSV


def write_csv(results: np.ndarray, path: Path, significant_digits: int | None = None) -> Path:
    """Write `results` as CSV with a header row of field names.

    Floats are written exactly (``repr``) unless `significant_digits` is given (references
    use 9: far below any comparison tolerance, a third of the size).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    number = repr if significant_digits is None else (lambda v: f"{v:.{significant_digits}g}")
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(results.dtype.names)
        for start in range(0, len(results), CSV_CHUNK_ROWS):
            for row in results[start:start + CSV_CHUNK_ROWS].tolist():
                writer.writerow([number(float(v)) if isinstance(v, float) else
                                 int(v) if isinstance(v, bool) else v for v in row])
    return path


def write_npy(results: np.ndarray, path: Path) -> Path:
    """Write `results` as a NumPy ``.npy`` structured array."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, results, allow_pickle=False)
    return path


def read_results(path: str | Path) -> np.ndarray:
    """Read a result written by `write_csv` (``.csv``) or `write_npy` (``.npy``).

    Raises
    ------
    ScenarioError
        Missing file, unknown suffix, a file that is empty, truncated, not numeric or not a
        structured array, or one without a ``time`` column; the message names the file
        (and the line of a bad CSV row).
    """
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"{path}: no such result file")
    if path.suffix == ".npy":
        try:
            data = np.load(path, allow_pickle=False)
        except (ValueError, OSError, EOFError) as error:
            raise ScenarioError(f"{path}: not a readable .npy result ({error})") from None
    elif path.suffix == ".csv":
        data = _read_csv(path)
    else:
        raise ScenarioError(f"{path}: results are .csv or .npy, not {path.suffix!r}")
    if data.dtype.names is None or "time" not in data.dtype.names:
        raise ScenarioError(f"{path}: no 'time' column")
    if len(data) == 0:
        raise ScenarioError(f"{path}: no rows")
    return data


def _read_csv(path: Path) -> np.ndarray:
    try:
        with path.open(newline="") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise ScenarioError(f"{path}: not a readable CSV result ({error})") from None
    if not rows:
        raise ScenarioError(f"{path}: empty (expected a header row of signal names)")
    names, table = rows[0], []
    if len(set(names)) != len(names) or not all(names):
        raise ScenarioError(f"{path}: the header row has empty or repeated signal names")
    for line, row in enumerate(rows[1:], 2):
        if len(row) != len(names):
            raise ScenarioError(f"{path}: line {line} has {len(row)} values, the header "
                                f"{len(names)} names (truncated?)")
        try:
            table.append([float(v) for v in row])
        except ValueError:
            bad = next(v for v in row if not _is_number(v))
            raise ScenarioError(f"{path}: line {line}: {bad!r} is not a number") from None
    data = np.zeros(len(table), dtype=[(n, np.float64) for n in names])
    for i, name in enumerate(names):
        data[name] = [row[i] for row in table]
    return data


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class Difference:
    """One signal that differs from the reference beyond its tolerance."""

    signal: str
    first_time_s: float | None
    max_error: float
    max_error_time_s: float | None
    tolerance: float

    def __str__(self) -> str:
        if self.first_time_s is None:
            return f"{self.signal}: missing from the result"
        return (f"{self.signal}: differs from t = {self.first_time_s:.6g} s, largest error "
                f"{self.max_error:.3g} at t = {self.max_error_time_s:.6g} s "
                f"(tolerance {self.tolerance:.3g})")


def compare(result: np.ndarray, reference: np.ndarray,
            tolerances: Mapping[str, object] | None = None) -> list[Difference]:
    """Signals of `result` that differ from `reference` (empty list: they agree).

    Parameters
    ----------
    result, reference : structured arrays with a ``time`` field
    tolerances : mapping, optional
        ``default_abs``, ``default_rel`` and ``signals`` (name -> absolute tolerance). A
        sample agrees when ``|r - ref| <= abs + rel * max|ref|`` (rel scales with the signal's
        peak, so a sine's zero crossings are not held to a tighter bound than its peak).
        Only the reference's times inside the result's time span are compared, so a
        shortened run is compared with the reference's first part.
    """
    tolerances = dict(tolerances or {})
    default_abs = float(tolerances.get("default_abs", DEFAULT_ABS))
    default_rel = float(tolerances.get("default_rel", DEFAULT_REL))
    per_signal = dict(tolerances.get("signals", {}))
    times = reference["time"]
    inside = (times >= result["time"][0] - 1e-12) & (times <= result["time"][-1] + 1e-12)
    times = times[inside]
    differences = []
    for name in reference.dtype.names:
        if name == "time":
            continue
        if name not in result.dtype.names:
            differences.append(Difference(name, None, np.inf, None, 0.0))
            continue
        expected = reference[name][inside].astype(float)
        actual = np.interp(times, result["time"], result[name].astype(float))
        tolerance = float(per_signal.get(name, default_abs)) + default_rel * float(
            np.max(np.abs(expected), initial=0.0))
        error = np.abs(actual - expected)
        bad = np.flatnonzero(~(error <= tolerance))
        if bad.size:
            worst = int(np.nanargmax(np.where(np.isnan(error), np.inf, error)))
            differences.append(Difference(name, float(times[bad[0]]), float(error[worst]),
                                          float(times[worst]), tolerance))
    return differences


def decimate(results: np.ndarray, interval_s: float) -> np.ndarray:
    """Rows of `results` on a grid of `interval_s` (for small committed references)."""
    ticks = np.round(results["time"] / interval_s)
    on_grid = np.flatnonzero(np.abs(results["time"] - ticks * interval_s) < 1e-9)
    _, first = np.unique(ticks[on_grid], return_index=True)
    return results[on_grid[first]]
