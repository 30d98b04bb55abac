"""Role contracts: the variables a plant, bus or controller must have (docs/contracts.md).

`check_contract(role, variables)` returns one line per missing or mismatched variable (FMPy's
validate style); `Execution`-building code refuses a component whose list is not empty before
the first step. Components may have more variables than their contract.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from cosim.master.slave import VariableInfo

N_LEGS = 6

# The controller role's `mode` output, by value (docs/contracts.md): the master reads these
# names in its verdict (cosim.master.verdict) and its plots.
MODE_NAMES = ("TRACKING", "COLLISION_STOP", "COMPLIANT", "RECOVERING", "FAULT")


@dataclass(frozen=True)
class Requirement:
    """One required variable: name, causality, type and unit (None: unitless register)."""

    name: str
    causality: str
    type: str
    unit: str | None = None


def _legs(base: str, causality: str, kind: str, unit: str | None = None) -> list[Requirement]:
    return [Requirement(f"{base}[{i}]", causality, kind, unit) for i in range(1, N_LEGS + 1)]


def _vector(base: str, causality: str, units: list[str]) -> list[Requirement]:
    return [Requirement(f"{base}[{i}]", causality, "Real", u) for i, u in enumerate(units, 1)]


_WRENCH_UNITS = ["N"] * 3 + ["N.m"] * 3
_POSE_UNITS = ["m"] * 3 + ["rad"] * 3
_REGISTERS = ("dxl_present_position", "dxl_present_speed", "dxl_present_load", "dxl_current")

CONTRACTS: dict[str, list[Requirement]] = {
    "controller": [
        *_legs("position", "input", "Real", "rad"),
        *_legs("velocity", "input", "Real", "rad/s"),
        *_legs("current", "input", "Real", "A"),
        Requirement("bus_ok", "input", "Boolean"),
        *_legs("goal_position", "output", "Real", "rad"),
        Requirement("mode", "output", "Integer"),
        *_vector("wrench_est", "output", _WRENCH_UNITS),
        *_vector("pose_cmd", "output", _POSE_UNITS),
        *_legs("tau_expected", "output", "Real", "N.m"),
        *_legs("tau_diff", "output", "Real", "N.m"),
    ],
    "bus": [
        *_legs("goal_position", "input", "Real", "rad"),
        *[r for base in _REGISTERS for r in _legs(base, "input", "Integer")],
        *_legs("position", "output", "Real", "rad"),
        *_legs("velocity", "output", "Real", "rad/s"),
        *_legs("current", "output", "Real", "A"),
        Requirement("bus_ok", "output", "Boolean"),
        Requirement("error_count", "output", "Integer"),
        Requirement("cycle_time", "output", "Real", "s"),
        *_legs("dxl_goal_position", "output", "Integer"),
    ],
    "plant": [
        *_legs("dxl_goal_position", "input", "Integer"),
        *_vector("ext_force", "input", ["N"] * 3),
        *_vector("ext_torque", "input", ["N.m"] * 3),
        Requirement("ext_body", "input", "Integer"),
        *_vector("ext_point", "input", ["m"] * 3),
        *[r for base in _REGISTERS for r in _legs(base, "output", "Integer")],
        *_vector("pose", "output", _POSE_UNITS),
        *_legs("joint_torque", "output", "Real", "N.m"),
        *_vector("true_wrench", "output", _WRENCH_UNITS),
        *_vector("contact_point", "output", ["m"] * 3),
        Requirement("constraint_error", "output", "Real", "m"),
    ],
}
ROLES = tuple(CONTRACTS)


def canonical_unit(unit: str | None) -> str | None:
    """One spelling per unit: ``N·m``, ``N m``, ``N*m`` and ``Nm`` all become ``N.m``."""
    if unit is None or unit == "":
        return None
    text = unit.strip().replace("·", ".").replace("*", ".").replace(" ", ".")
    return "N.m" if text == "Nm" else text


def check_contract(role: str, variables: Mapping[str, VariableInfo]) -> list[str]:
    """Every way `variables` fail the contract of `role`, one line each (empty: accepted)."""
    if role not in CONTRACTS:
        return [f"unknown role {role!r}; roles are {', '.join(ROLES)}"]
    problems = []
    for need in CONTRACTS[role]:
        have = variables.get(need.name)
        if have is None:
            problems.append(f"missing {need.causality} {need.name} ({need.type}"
                            f"{', ' + need.unit if need.unit else ''})")
            continue
        if have.causality != need.causality:
            problems.append(f"{need.name}: causality {have.causality}, expected {need.causality}")
        if have.type != need.type:
            problems.append(f"{need.name}: type {have.type}, expected {need.type}")
        elif need.unit is not None and canonical_unit(have.unit) != need.unit:
            problems.append(f"{need.name}: unit {have.unit!r}, expected {need.unit!r}")
    return problems
