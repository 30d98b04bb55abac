"""SSP System Structure Definition (`.ssd`): read the system, and pack it for fmpy's SSP run.

What is read: components (name, FMU source relative to the `.ssd` file, connectors with kind
and type, inline parameter values), connections (with optional linear transformation) and the
component's step size, which SSP has no attribute for and which rides in an annotation::

    <ssd:Annotations>
      <ssc:Annotation type="org.rss6.cosim"><rss6:Step size_s="0.001"/></ssc:Annotation>
    </ssd:Annotations>

A component's name is its role in the contract (``plant``, ``bus``, ``controller``); see
docs/master.md. `validate_ssd` returns the list of problems; `read_ssd` raises ScenarioError
with all of them, each naming the line.
"""
from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from lxml import etree

from cosim.master.errors import ScenarioError
from cosim.master.execution import Connection

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "rss6": "urn:rss6:cosim",
}
CONNECTOR_TYPES = ("Real", "Integer", "Boolean", "String")


@dataclass
class ComponentSpec:
    """One component of the system.

    Attributes
    ----------
    name : str
        Component (and role) name.
    source : Path
        The FMU, resolved against the `.ssd` file's folder.
    step_s : float or None
        Communication step from the annotation (None: the scenario must give it).
    connectors : dict of str -> (kind, type, unit)
    parameters : dict of str -> str
        Inline parameter values (as written; converted by the slave's variable type).
    """

    name: str
    source: Path
    step_s: float | None = None
    connectors: dict[str, tuple[str, str | None, str | None]] = field(default_factory=dict)
    parameters: dict[str, str] = field(default_factory=dict)


@dataclass
class SystemStructure:
    """A system read from an `.ssd` file: components in document order, connections."""

    name: str
    path: Path
    components: dict[str, ComponentSpec]
    connections: list[Connection]


def _parse(path: Path) -> etree._ElementTree:
    try:
        return etree.parse(str(path))
    except OSError as error:
        raise ScenarioError(f"{path}: cannot read the system file ({error})") from error
    except etree.XMLSyntaxError as error:
        raise ScenarioError(f"{path}: not well-formed XML: {error}") from error


def _system_problems(path: Path, tree) -> tuple[list[str], SystemStructure | None]:
    problems: list[str] = []
    root = tree.getroot()
    if root.tag != f"{{{NS['ssd']}}}SystemStructureDescription":
        return [f"{path}:{root.sourceline}: root element is {root.tag}, expected "
                "ssd:SystemStructureDescription"], None
    system = root.find("ssd:System", NS)
    if system is None:
        return [f"{path}: no ssd:System element"], None
    components: dict[str, ComponentSpec] = {}
    for element in system.findall("ssd:Elements/ssd:Component", NS):
        line = f"{path}:{element.sourceline}"
        name, source = element.get("name"), element.get("source")
        if not name or not source:
            problems.append(f"{line}: ssd:Component needs name and source")
            continue
        if name in components:
            problems.append(f"{line}: component {name!r} defined twice")
            continue
        spec = ComponentSpec(name, (path.parent / source).resolve())
        for connector in element.findall("ssd:Connectors/ssd:Connector", NS):
            kind = connector.get("kind")
            if kind not in ("input", "output", "parameter", "calculatedParameter", "inout"):
                problems.append(f"{path}:{connector.sourceline}: connector "
                                f"{connector.get('name')!r} has kind {kind!r}")
            typed = [(t, connector.find(f"ssc:{t}", NS)) for t in CONNECTOR_TYPES]
            typed = [(t, e) for t, e in typed if e is not None]
            spec.connectors[connector.get("name")] = (
                kind, typed[0][0] if typed else None, typed[0][1].get("unit") if typed else None)
        for parameter in element.findall(
                "ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
                "ssv:ParameterSet/ssv:Parameters/ssv:Parameter", NS):
            values = [v for v in parameter if isinstance(v.tag, str)]
            if len(values) != 1 or values[0].get("value") is None:
                problems.append(f"{path}:{parameter.sourceline}: parameter "
                                f"{parameter.get('name')!r} needs one typed value")
                continue
            spec.parameters[parameter.get("name")] = values[0].get("value")
        for step in element.findall("ssd:Annotations/ssc:Annotation/rss6:Step", NS):
            try:
                spec.step_s = float(step.get("size_s"))
                if not spec.step_s > 0.0:
                    raise ValueError
            except (TypeError, ValueError):
                problems.append(f"{path}:{step.sourceline}: rss6:Step size_s must be a positive "
                                f"number, got {step.get('size_s')!r}")
        components[name] = spec
    connections = []
    for element in system.findall("ssd:Connections/ssd:Connection", NS):
        line = f"{path}:{element.sourceline}"
        ends = [(element.get(f"{end}Element"), element.get(f"{end}Connector"))
                for end in ("start", "end")]
        for (component, connector), wanted in zip(ends, ("output", "input")):
            if component not in components:
                problems.append(f"{line}: connection names unknown component {component!r}")
            elif connector not in components[component].connectors:
                problems.append(f"{line}: component {component!r} has no connector {connector!r}")
            elif components[component].connectors[connector][0] != wanted:
                problems.append(f"{line}: {component}.{connector} is "
                                f"{components[component].connectors[connector][0]}, "
                                f"a connection needs an {wanted} there")
        transformation = element.find("ssc:LinearTransformation", NS)
        if transformation is None:
            transformation = element.find("ssd:LinearTransformation", NS)
        factor = float(transformation.get("factor", 1.0)) if transformation is not None else 1.0
        offset = float(transformation.get("offset", 0.0)) if transformation is not None else 0.0
        connections.append(Connection(f"{ends[0][0]}.{ends[0][1]}", f"{ends[1][0]}.{ends[1][1]}",
                                      factor, offset))
    targets = [c.target for c in connections]
    for target in sorted({t for t in targets if targets.count(t) > 1}):
        problems.append(f"{path}: input {target} is the end of more than one connection")
    return problems, SystemStructure(system.get("name") or path.stem, path, components,
                                     connections)


def validate_ssd(path: str | Path) -> list[str]:
    """Problems of the `.ssd` file at `path` (empty when it is usable), each naming the line."""
    path = Path(path)
    try:
        tree = _parse(path)
    except ScenarioError as error:
        return [str(error)]
    return _system_problems(path, tree)[0]


def read_ssd(path: str | Path) -> SystemStructure:
    """Read the system at `path`.

    Raises
    ------
    ScenarioError
        The file is unreadable or has problems (all listed, each with its line).
    """
    path = Path(path)
    problems, system = _system_problems(path, _parse(path))
    if problems:
        raise ScenarioError(f"{path}: malformed system:\n" + "\n".join(problems))
    return system


def pack_ssp(ssd_path: str | Path, ssp_path: str | Path,
             sources: dict[str, Path] | None = None) -> Path:
    """Write an `.ssp` archive of the system for fmpy's own SSP simulation.

    The archive holds ``SystemStructure.ssd`` (the same document, component sources pointed
    at ``resources/<name>.fmu``) and the FMUs; `sources` replaces a component's FMU by path.
    """
    ssd_path, ssp_path = Path(ssd_path), Path(ssp_path)
    system = read_ssd(ssd_path)
    tree = _parse(ssd_path)
    with zipfile.ZipFile(ssp_path, "w", zipfile.ZIP_DEFLATED) as archive:
        for element in tree.getroot().findall("ssd:System/ssd:Elements/ssd:Component", NS):
            name = element.get("name")
            member = f"resources/{name}.fmu"
            archive.write((sources or {}).get(name, system.components[name].source), member)
            element.set("source", member)
        archive.writestr("SystemStructure.ssd", etree.tostring(tree, xml_declaration=True,
                                                                encoding="UTF-8"))
    return ssp_path
