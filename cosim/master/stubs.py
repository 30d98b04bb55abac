"""Stub FMUs that satisfy (or deliberately break) a role's contract, for tests and swaps.

`build_stub_fmu` writes a small pythonfmu FMU whose variables follow `cosim.master.contracts`, with
units added to its modelDescription (pythonfmu has no unit attribute). Its dynamics are
trivial, bounded and deterministic: each step, every Real output becomes
``gain * sin(sum of the numeric inputs) + 0.001 * k`` (k its position), Integer outputs
``2048 + round(100 * that)``, Boolean
outputs true; inputs start at zero. A Real parameter ``fail_at_s`` (default -1: never) makes `do_step` raise at that
time, to exercise failure handling with a real FMU.
"""
from __future__ import annotations

import io
import re
import secrets
import subprocess
import sys
import zipfile
from pathlib import Path
from typing import Iterable, Mapping

from cosim.master.contracts import CONTRACTS, Requirement

_SCRIPT = '''
import math

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Boolean, Integer, Real

VARIABLES = {variables!r}


class {class_name}(Fmi2Slave):
    description = "rss6 stub {role}: contract variables with trivial dynamics"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {{}}
        self.gain = 0.1
        self.fail_at_s = -1.0
        kinds = {{"Real": Real, "Integer": Integer, "Boolean": Boolean}}
        starts = {{"Real": 0.0, "Integer": 2048, "Boolean": False}}
        kinds_zero = {{"Real": 0.0, "Integer": 0, "Boolean": False}}
        for name, causality, kind in VARIABLES:
            start = starts[kind] if causality == "output" else kinds_zero[kind]
            self.values[name] = start
            self.register_variable(kinds[kind](
                name, causality=getattr(Fmi2Causality, causality), start=start,
                initial=Fmi2Initial.exact if causality == "output" else None,
                variability=Fmi2Variability.discrete if kind != "Real" or causality == "input"
                else Fmi2Variability.continuous,
                getter=(lambda n=name: self.values[n]),
                setter=(lambda v, n=name: self.values.__setitem__(n, v))))
        self.register_variable(Real("gain", causality=Fmi2Causality.parameter, start=0.1,
                                    variability=Fmi2Variability.tunable))
        self.register_variable(Real("fail_at_s", causality=Fmi2Causality.parameter, start=-1.0,
                                    variability=Fmi2Variability.tunable))

    def do_step(self, current_time, step_size):
        if 0.0 <= self.fail_at_s <= current_time:
            raise RuntimeError(f"stub {role} told to fail at t = {{self.fail_at_s}} s")
        total = sum(float(self.values[n]) for n, c, k in VARIABLES if c == "input")
        k = 0
        for name, causality, kind in VARIABLES:
            if causality != "output":
                continue
            value = self.gain * math.sin(total) + 0.001 * k
            k += 1
            self.values[name] = (value if kind == "Real" else
                                 2048 + int(round(100 * value)) if kind == "Integer" else True)
        return True
'''


def stub_requirements(role: str, drop: Iterable[str] = (),
                      change: Mapping[str, Mapping[str, str]] | None = None,
                      extra: Iterable[Requirement] = ()) -> list[Requirement]:
    """The role's contract with `drop` removed, `change` applied (name -> {"causality",
    "type", "unit"}) and `extra` variables added."""
    dropped = set(drop)
    result = []
    for need in CONTRACTS[role]:
        if need.name in dropped:
            continue
        fields = {"name": need.name, "causality": need.causality, "type": need.type,
                  "unit": need.unit, **(change or {}).get(need.name, {})}
        result.append(Requirement(**fields))
    return result + list(extra)


def build_stub_fmu(role: str, dest_dir: str | Path, drop: Iterable[str] = (),
                   change: Mapping[str, Mapping[str, str]] | None = None,
                   extra: Iterable[Requirement] = ()) -> Path:
    """Build a stub FMU for `role` in `dest_dir` (see module docstring); return its path.

    Each build gets a unique module and class name, as pythonfmu runs every FMU's Python
    in the host interpreter. The build runs in a fresh interpreter: once a pythonfmu FMU
    has run in this one, ``import pythonfmu`` finds that FMU's bundled copy, which cannot
    build FMUs.
    """
    dest_dir = Path(dest_dir)
    dest_dir.mkdir(parents=True, exist_ok=True)
    token = secrets.token_hex(4)
    class_name = f"Rss6Stub{role.capitalize()}{token}"
    requirements = stub_requirements(role, drop, change, extra)
    script = dest_dir / f"{class_name}.py"
    script.write_text(_SCRIPT.format(
        variables=[(r.name, r.causality, r.type) for r in requirements],
        class_name=class_name, role=role))
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script),
                    "-d", str(dest_dir)], check=True, capture_output=True)
    fmu = dest_dir / f"{class_name}.fmu"
    _add_units(fmu, {r.name: r.unit for r in requirements if r.unit})
    return fmu


def _add_units(fmu: Path, units: Mapping[str, str]) -> None:
    """Write `units` (variable name -> unit) into the FMU's modelDescription.xml."""
    with zipfile.ZipFile(fmu) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    text = members["modelDescription.xml"].decode("utf-8")

    def with_unit(match: re.Match) -> str:
        block = match.group(0)
        name = re.search(r'name="([^"]+)"', block).group(1)
        if name in units:
            block = re.sub(r"<Real\b", f'<Real unit="{units[name]}"', block, count=1)
        return block

    text = re.sub(r"<ScalarVariable\b.*?</ScalarVariable>", with_unit, text, flags=re.S)
    definitions = "".join(f'<Unit name="{u}"/>' for u in sorted(set(units.values())))
    # FMI 2.0 order: UnitDefinitions before TypeDefinitions, LogCategories, DefaultExperiment
    first = min(text.find(tag) for tag in ("<TypeDefinitions", "<LogCategories",
                                            "<DefaultExperiment", "<VendorAnnotations",
                                            "<ModelVariables") if tag in text)
    text = text[:first] + f"<UnitDefinitions>{definitions}</UnitDefinitions>" + text[first:]
    members["modelDescription.xml"] = text.encode("utf-8")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in members.items():
            archive.writestr(name, data)
    fmu.write_bytes(buffer.getvalue())
