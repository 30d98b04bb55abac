"""A run's verdict: named checks of its health beside the scenario's pass figures.

`health_checks` reads the recorded results (pure functions of the results array and the
scenario's ``[expect]``, `cosim.master.scenario.Expectations`); `verdict` is the conjunction of
every check. Each check is a `cosim.master.figures.check` entry (docs/scenarios.md, "Checks").
The master always records the signals these checks read (`HEALTH_SIGNALS`).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from cosim.master.contracts import MODE_NAMES
from cosim.master.figures import check
from cosim.master.scenario import Expectations

MODE_SIGNAL = "controller.mode"
BUS_OK_SIGNAL = "bus.bus_ok"
BUS_ERRORS_SIGNAL = "bus.error_count"
HEALTH_SIGNALS = (MODE_SIGNAL, BUS_OK_SIGNAL, BUS_ERRORS_SIGNAL)
FAULT = MODE_NAMES.index("FAULT")


def _health(name, value, limit, unit, passed, detail=None) -> dict:
    return check(name, value, limit, unit, passed, detail, kind="health")


def mode_sequence(modes: np.ndarray) -> list[str]:
    """The modes in the order they occur, repeats merged (an unknown value as its number)."""
    values = [int(m) for k, m in enumerate(modes) if k == 0 or m != modes[k - 1]]
    return [MODE_NAMES[v] if 0 <= v < len(MODE_NAMES) else str(v) for v in values]


def _outside(time_s: np.ndarray, windows: Sequence[tuple[float, float]]) -> np.ndarray:
    inside = np.zeros(time_s.shape, dtype=bool)
    for start, end in windows:
        inside |= (time_s >= start - 1e-12) & (time_s <= end + 1e-12)
    return ~inside


def _interval_s(time_s: np.ndarray) -> float:
    return float(np.median(np.diff(time_s))) if time_s.size > 1 else 0.0


def bus_checks(results: np.ndarray, expect: Expectations) -> list[dict]:
    """``bus_ok``: time the bus was not ok outside the declared fault windows (recorded
    samples times the record interval), limit 0 s; ``bus_errors``: the bus's error count at
    the end of the run, limit ``max_bus_errors``."""
    checks = []
    t = results["time"]
    if BUS_OK_SIGNAL in results.dtype.names:
        bad = np.flatnonzero(~results[BUS_OK_SIGNAL].astype(bool)
                             & _outside(t, expect.bus_fault_windows_s))
        windows = ", ".join(f"{a:g}-{b:g} s" for a, b in expect.bus_fault_windows_s)
        detail = (f"bus_ok false from t = {t[bad[0]]:.6g} s" if bad.size else None)
        if detail and windows:
            detail += f" (outside the declared fault windows {windows})"
        checks.append(_health("bus_ok", bad.size * _interval_s(t), 0.0, "s", bad.size == 0,
                              detail))
    if BUS_ERRORS_SIGNAL in results.dtype.names:
        errors = int(np.max(results[BUS_ERRORS_SIGNAL])) if len(t) else 0
        checks.append(_health("bus_errors", errors, expect.max_bus_errors, None,
                              errors <= expect.max_bus_errors))
    return checks


def mode_checks(results: np.ndarray, expect: Expectations, shortened: bool) -> list[dict]:
    """``mode_sequence``: the modes as the scenario expects them (a run shortened below the
    scenario's stop time: the start of that sequence); ``end_mode``: one of the scenario's
    end modes; ``no_fault``: time in FAULT, limit 0 s (unless the scenario expects FAULT)."""
    if MODE_SIGNAL not in results.dtype.names or not len(results):
        return []
    modes = results[MODE_SIGNAL].astype(int)
    seen = mode_sequence(modes)
    wanted = expect.modes
    ok = seen == wanted[:len(seen)] if shortened else seen == wanted
    detail = None
    if not ok:
        at = next((k for k, (a, b) in enumerate(zip(seen, wanted)) if a != b),
                  min(len(seen), len(wanted)))
        changes = np.flatnonzero(np.diff(modes)) + 1
        when = (f" at t = {results['time'][changes[at - 1]]:.6g} s"
                if 0 < at <= changes.size else "")
        detail = (f"expected {' > '.join(wanted)}"
                  f"{' (or its start: the run is shortened)' if shortened else ''}, "
                  f"the run went {' > '.join(seen)}; first difference{when}")
    checks = [_health("mode_sequence", seen, wanted, None, ok, detail),
              _health("end_mode", seen[-1], expect.end_modes, None, seen[-1] in expect.end_modes)]
    fault_s = int(np.count_nonzero(modes == FAULT)) * _interval_s(results["time"])
    allowed = "FAULT" in wanted
    checks.append(_health("no_fault", fault_s, None if allowed else 0.0, "s",
                          allowed or fault_s == 0.0,
                          "the scenario expects FAULT" if allowed else None))
    return checks


def finite_checks(results: np.ndarray) -> list[dict]:
    """``finite_signals``: the number of recorded signals with a NaN or an infinity, limit 0."""
    bad = [name for name in results.dtype.names
           if results.dtype[name].kind == "f" and not np.all(np.isfinite(results[name]))]
    detail = None
    if bad:
        first = {name: float(results["time"][np.flatnonzero(~np.isfinite(results[name]))[0]])
                 for name in bad[:3]}
        detail = "; ".join(f"{n} from t = {t:.6g} s" for n, t in first.items())
        detail += f" (and {len(bad) - 3} more)" if len(bad) > 3 else ""
    return [_health("finite_signals", len(bad), 0, None, not bad, detail)]


def health_checks(results: np.ndarray, expect: Expectations, shortened: bool) -> list[dict]:
    """Every health check of a run's `results`."""
    return (bus_checks(results, expect) + mode_checks(results, expect, shortened)
            + finite_checks(results))


def verdict(checks: Sequence[dict]) -> bool:
    """``passed``: every check passed (and there was at least one)."""
    return bool(checks) and all(c["passed"] for c in checks)


def describe_failed(checks: Sequence[dict]) -> list[str]:
    """One line per failed check: name, value against limit, and its detail."""
    lines = []
    for c in checks:
        if c["passed"]:
            continue
        unit = f" {c['unit']}" if c.get("unit") else ""
        value, limit = c["value"], c["limit"]
        show = (lambda v: " > ".join(v) if isinstance(v, list) and c["name"] == "mode_sequence"
                else ", ".join(v) if isinstance(v, list)
                else f"{v:.6g}" if isinstance(v, float) else str(v))
        relation = ("expected" if isinstance(limit, (list, str)) else "limit")
        line = f"check failed: {c['name']} = {show(value)}{unit} ({relation} {show(limit)}{unit})"
        if c.get("detail"):
            line += f": {c['detail']}"
        lines.append(line)
    return lines
