"""A small real run function for exercising the sweep engine without the co-simulation.

It simulates one task-space axis of the impedance layer, ``M ÿ + D ẏ + K y = F(t - delay)``,
answering a unit force step, by semi-implicit Euler at ``probe.step_s`` for ``probe.steps``
steps: a genuine computation whose cost is set by ``probe.steps`` and whose outcome depends on
every parameter. The tests and ``rss6 bench sweep`` use it where the subject is the engine
(scheduling, retries, resume, tables), not the robot. It has the run-function signature and
ignores the scenario and the swaps.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping

DEFAULTS = {"probe.mass": 1.0, "probe.stiffness": 400.0, "probe.damping": 40.0,
            "probe.delay_s": 0.0, "probe.step_s": 1e-4, "probe.steps": 20_000,
            "probe.crash": 0}
DIVERGED_M = 1e6   # a displacement beyond this ends the simulation as unstable


def impedance_step(scenario: Path, sets: Mapping[str, str],
                   swaps: Mapping[str, Path]) -> dict[str, Any]:
    """Step response of a delayed one-axis impedance: the run-function signature.

    Parameters
    ----------
    scenario : Path
        Ignored.
    sets : mapping
        ``probe.<name>`` -> value as text, for any of :data:`DEFAULTS` (mass kg, stiffness N/m,
        damping N s/m, delay_s s, step_s s, steps; crash: a nonzero exit status ends the
        process at once, as a segfaulting FMU would end its worker).
    swaps : mapping
        Ignored.

    Returns
    -------
    dict
        ``peak_m`` (largest displacement), ``final_m`` (displacement at the end),
        ``overshoot_pct`` (peak over the static 1/K, minus 100), ``stable`` (the end is
        within 1 % of 1/K over the last tenth of the run).

    Raises
    ------
    KeyError
        For a key that is not a probe parameter.
    ValueError
        For a non-positive mass, stiffness, step or step count.
    """
    unknown = sorted(set(sets) - set(DEFAULTS))
    if unknown:
        raise KeyError(f"not probe parameters: {unknown} (known: {sorted(DEFAULTS)})")
    values = {key: float(sets.get(key, default)) for key, default in DEFAULTS.items()}
    if values["probe.crash"]:
        os._exit(int(values["probe.crash"]))   # like a component that takes its process down
    mass_kg, stiffness_N_m = values["probe.mass"], values["probe.stiffness"]
    damping_Ns_m, step_s = values["probe.damping"], values["probe.step_s"]
    steps = int(values["probe.steps"])
    if min(mass_kg, stiffness_N_m, step_s, steps) <= 0:
        raise ValueError(f"probe: mass, stiffness, step_s and steps must be positive, got {values}")
    delay_steps = round(values["probe.delay_s"] / step_s)
    positions_m = [0.0]   # positions_m[n]: after step n; the force sees them delay_steps late
    velocity_m_s = 0.0
    for n in range(steps):
        seen = n - delay_steps
        seen_m = positions_m[seen] if seen >= 0 else 0.0
        seen_velocity_m_s = (seen_m - positions_m[seen - 1]) / step_s if seen >= 1 else 0.0
        force_N = 1.0 - stiffness_N_m * seen_m - damping_Ns_m * seen_velocity_m_s
        velocity_m_s += force_N / mass_kg * step_s
        positions_m.append(positions_m[-1] + velocity_m_s * step_s)
        if not abs(positions_m[-1]) < DIVERGED_M:
            break
    static_m = 1.0 / stiffness_N_m
    tail_m = positions_m[-max(1, steps // 10):]
    stable = len(positions_m) == steps + 1 and max(abs(p - static_m) for p in tail_m) < 0.01 * static_m
    peak_m = max(abs(p) for p in positions_m)
    return {"peak_m": peak_m, "final_m": positions_m[-1],
            "overshoot_pct": 100.0 * (peak_m / static_m - 1.0), "stable": stable}
