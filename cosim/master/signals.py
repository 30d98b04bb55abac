"""Scenario input signals: functions of time built from a scenario's ``[[signals]]`` tables.

Each kind is a pure function of ``t_s``; `make_signal` checks the keys a table gives and names
the one that is missing or unknown.

Kinds and keys (times in s, values in the target variable's unit):

=========  ===========================================================================
constant   ``value``
step       ``at_s``, ``before`` (default 0), ``after``
ramp       ``start_s``, ``end_s``, ``from`` (default 0), ``to``; held outside the ramp
pulse      ``start_s``, ``width_s``, ``amplitude``, ``base`` (default 0)
sine       ``amplitude``, ``omega_rad_s``, ``phase_rad`` (0), ``offset`` (0), ``start_s`` (0)
table      ``times_s``, ``values``, ``interpolation`` = "linear" (default) or "hold"
=========  ===========================================================================
"""
from __future__ import annotations

import math
from typing import Callable, Mapping

import numpy as np

Signal = Callable[[float], float]

_KEYS = {
    "constant": ({"value"}, set()),
    "step": ({"at_s", "after"}, {"before"}),
    "ramp": ({"start_s", "end_s", "to"}, {"from"}),
    "pulse": ({"start_s", "width_s", "amplitude"}, {"base"}),
    "sine": ({"amplitude", "omega_rad_s"}, {"phase_rad", "offset", "start_s"}),
    "table": ({"times_s", "values"}, {"interpolation"}),
}


def constant(value: float) -> Signal:
    return lambda t_s: value


def step(at_s: float, after: float, before: float = 0.0) -> Signal:
    return lambda t_s: after if t_s >= at_s else before


def ramp(start_s: float, end_s: float, to: float, from_: float = 0.0) -> Signal:
    if not end_s > start_s:
        raise ValueError("ramp needs end_s > start_s")
    slope = (to - from_) / (end_s - start_s)
    return lambda t_s: from_ + slope * (min(max(t_s, start_s), end_s) - start_s)


def pulse(start_s: float, width_s: float, amplitude: float, base: float = 0.0) -> Signal:
    return lambda t_s: base + amplitude if start_s <= t_s < start_s + width_s else base


def sine(amplitude: float, omega_rad_s: float, phase_rad: float = 0.0, offset: float = 0.0,
         start_s: float = 0.0) -> Signal:
    """``offset + amplitude * sin(omega (t - start) + phase)`` from `start_s`, held before."""
    return lambda t_s: offset + amplitude * math.sin(omega_rad_s * (max(t_s, start_s) - start_s)
                                                     + phase_rad)


def table(times_s, values, interpolation: str = "linear") -> Signal:
    times = np.asarray(times_s, dtype=float)
    data = np.asarray(values, dtype=float)
    if times.ndim != 1 or times.shape != data.shape or len(times) < 1:
        raise ValueError("table needs times_s and values of the same length (at least 1)")
    if np.any(np.diff(times) <= 0.0):
        raise ValueError("table times_s must increase strictly")
    if interpolation == "linear":
        return lambda t_s: float(np.interp(t_s, times, data))
    if interpolation == "hold":
        return lambda t_s: float(data[max(0, int(np.searchsorted(times, t_s, side="right")) - 1)])
    raise ValueError(f"table interpolation must be 'linear' or 'hold', got {interpolation!r}")


def make_signal(spec: Mapping[str, object]) -> Signal:
    """Build a signal from a table with ``kind`` and that kind's keys (module docstring).

    Raises
    ------
    ValueError
        Unknown kind, a missing or unknown key, or an inconsistent value; the message names it.
    """
    kind = spec.get("kind")
    if kind not in _KEYS:
        raise ValueError(f"kind must be one of {', '.join(_KEYS)}, got {kind!r}")
    required, optional = _KEYS[kind]
    given = set(spec) - {"kind", "target"}
    missing = sorted(required - given)
    unknown = sorted(given - required - optional)
    if missing:
        raise ValueError(f"{kind} signal lacks key(s) {', '.join(missing)}")
    if unknown:
        raise ValueError(f"{kind} signal has unknown key(s) {', '.join(unknown)}")
    arguments = {("from_" if k == "from" else k): spec[k] for k in given}
    for k, v in arguments.items():
        if k not in ("times_s", "values", "interpolation") and not isinstance(v, (int, float)):
            raise ValueError(f"{kind} signal key {k} must be a number, got {v!r}")
    return {"constant": constant, "step": step, "ramp": ramp, "pulse": pulse, "sine": sine,
            "table": table}[kind](**arguments)
