"""SSP 1.0 system descriptions: write a :class:`~conedea.cosim.master.SystemSpec` as ``SystemStructure.ssd``,
pack it with its FMUs into an ``.ssp`` archive, and read one back.

The SSD holds the components (in the master's Gauss-Seidel order), their connectors (every input and
output, and the parameters bound; an enumeration connector names a definition in the SSD's
``ssd:Enumerations``, one per FMU enumeration type used), the connections, and the parameter values bound inline
(``ssd:ParameterBinding`` / ``ssv:ParameterSet``), so that another SSP tool opens the same system with
the same parameters. Reading uses fmpy's SSD reader, which validates against the SSP 1.0 schema;
unlike fmpy's ``simulate_ssp``, our master applies the bindings.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from fmpy import read_model_description
from fmpy.ssp.ssd import read_ssd

from conedea_plant import ConedeaError

from conedea.io import atomic_path
from conedea.cosim.master import ComponentSpec, Connection, SystemSpec, check_system

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)
FMU_TYPE = "application/x-fmu-sharedlibrary"
#: the name of the parameter set of every component (Ecos: ``init(parameter_set=PARAMETER_SET)``)
PARAMETER_SET = "conedea"


class SspError(ConedeaError, ValueError):
    """An SSP archive or SSD that cannot be read or written."""


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _value_text(kind: str, value: Any) -> str:
    if kind == "Boolean":
        return "true" if value else "false"
    if kind == "Real":
        return repr(float(value))
    return str(value)


class _Enumerations:
    """The SSD's enumeration definitions (``ssd:Enumerations``), one per FMU enumeration type a
    connector has: named like the FMU's type, or ``component.type`` when two components' types of
    that name differ."""

    def __init__(self):
        self.defs: dict[str, tuple] = {}

    def name(self, comp: str, var) -> str:
        declared = var.declaredType
        items = tuple((item.name, int(item.value)) for item in declared.items)
        for candidate in (declared.name, f"{comp}.{declared.name}"):
            if self.defs.setdefault(candidate, items) == items:
                return candidate
        raise SspError(f"'{comp}.{var.name}': two enumerations named {comp}.{declared.name} differ")

    def write(self, root: ET.Element) -> None:
        if not self.defs:
            return
        enums = ET.SubElement(root, _q("ssd", "Enumerations"))
        for name, items in self.defs.items():
            enum = ET.SubElement(enums, _q("ssc", "Enumeration"), {"name": name})
            for item, value in items:
                ET.SubElement(enum, _q("ssc", "Item"), {"name": item, "value": str(value)})


def ssd_xml(system: SystemSpec, sources: dict[str, str], stop_time: float | None = None) -> str:
    """The SSD text of ``system``; ``sources`` maps component names to their path in the archive."""
    descriptions = check_system(system)
    connected = {c.target for c in system.connections}
    root = ET.Element(_q("ssd", "SystemStructureDescription"), {"version": "1.0", "name": system.name})
    sys_el = ET.SubElement(root, _q("ssd", "System"), {"name": system.name})
    elements = ET.SubElement(sys_el, _q("ssd", "Elements"))
    enumerations = _Enumerations()
    for comp in system.components:
        variables = {v.name: v for v in descriptions[comp.name].modelVariables}
        el = ET.SubElement(elements, _q("ssd", "Component"),
                           {"name": comp.name, "type": FMU_TYPE, "source": sources[comp.name]})
        connectors = ET.SubElement(el, _q("ssd", "Connectors"))
        for v in descriptions[comp.name].modelVariables:
            # no connector for an input left unconnected: fmpy's simulate_ssp wires such a connector
            # to the connection before it (the DEA's F_ext got the driver's V)
            if v.causality == "parameter" and v.type == "Enumeration" and v.name in comp.start_values:
                continue  # bound only at its default (below): the FMU's own start applies
            if (v.causality == "output" or (v.causality == "input" and (comp.name, v.name) in connected)
                    or (v.causality == "parameter" and v.name in comp.start_values)):
                c = ET.SubElement(connectors, _q("ssd", "Connector"), {"name": v.name, "kind": v.causality})
                kind = {"name": enumerations.name(comp.name, v)} if v.type == "Enumeration" else {}
                ET.SubElement(c, _q("ssc", v.type), kind)  # an enumeration names its SSD definition
        if comp.start_values:
            bindings = ET.SubElement(el, _q("ssd", "ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd", "ParameterValues"))
            # one name for every component's set: Ecos applies the one set named at init
            pset = ET.SubElement(values, _q("ssv", "ParameterSet"), {"version": "1.0", "name": PARAMETER_SET})
            params = ET.SubElement(pset, _q("ssv", "Parameters"))
            for name, value in comp.start_values.items():
                kind = variables[name].type
                if kind == "Enumeration":
                    # SSP 1.0 binds an enumeration by item name against the SSD's own enumeration
                    # definitions; the FMUs' defaults need no binding, other values are refused
                    if int(value) != int(variables[name].start):
                        raise SspError(f"'{comp.name}.{name}' = {value}: an enumeration other than its "
                                       f"default ({variables[name].start}) cannot be bound in this SSD")
                    continue
                p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": name})
                attrs = {"value": _value_text(kind, value)}
                ET.SubElement(p, _q("ssv", kind), attrs)
    connections = ET.SubElement(sys_el, _q("ssd", "Connections"))
    for conn in system.connections:
        ET.SubElement(connections, _q("ssd", "Connection"), {
            "startElement": conn.source[0], "startConnector": conn.source[1],
            "endElement": conn.target[0], "endConnector": conn.target[1]})
    enumerations.write(root)
    if stop_time is not None:
        ET.SubElement(root, _q("ssd", "DefaultExperiment"), {"startTime": "0.0", "stopTime": repr(float(stop_time))})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def pack_ssp(system: SystemSpec, path: str | Path, stop_time: float | None = None) -> Path:
    """Write ``path`` (.ssp): ``SystemStructure.ssd`` and every FMU under ``resources/``."""
    path = Path(path)
    sources = {c.name: f"resources/{Path(c.fmu).name}" for c in system.components}
    text = ssd_xml(system, sources, stop_time)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(zipfile.ZipInfo("SystemStructure.ssd", (1980, 1, 1, 0, 0, 0)), text)
        for name in sorted(set(sources.values())):
            fmu = next(Path(c.fmu) for c in system.components if sources[c.name] == name)
            info = zipfile.ZipInfo(name, (1980, 1, 1, 0, 0, 0))  # fixed dates: a deterministic archive
            zf.writestr(info, fmu.read_bytes(), compress_type=zipfile.ZIP_STORED)
    return path


def _parse(kind: str, text: str) -> Any:
    if kind == "Real":
        return float(text)
    if kind == "Integer":
        return int(text)
    if kind == "Boolean":
        return text.strip().lower() in ("true", "1")
    return text


def read_ssp(path: str | Path, workdir: str | Path | None = None,
             overrides: dict[str, dict[str, Any]] | None = None) -> SystemSpec:
    """Read an ``.ssp`` archive into a :class:`SystemSpec` with the bound parameters as start values.

    The FMUs are extracted into ``workdir`` (a new temporary folder if None). ``overrides`` maps
    component names to start values that replace or add to the bindings.
    """
    path = Path(path)
    if not path.is_file():
        raise SspError(f"SSP archive {path} does not exist")
    try:
        ssd = read_ssd(str(path), validate=True)
    except Exception as exc:  # fmpy raises plain exceptions for schema violations
        raise SspError(f"{path} is not a valid SSP 1.0 archive: {exc}") from None
    workdir = Path(workdir) if workdir is not None else Path(tempfile.mkdtemp(prefix="conedea-ssp-"))
    workdir.mkdir(parents=True, exist_ok=True)
    components = []
    with zipfile.ZipFile(path) as zf:
        for element in ssd.system.elements:
            if element.source is None:
                raise SspError(f"component '{element.name}' of {path} has no source")
            target = workdir / Path(element.source).name
            with zf.open(element.source) as src:
                target.write_bytes(src.read())
            start: dict[str, Any] = {}
            for binding in element.parameterBindings:
                for pset in binding.parameterValues:
                    for p in pset.parameters:
                        start[p.name] = _parse(p.type, p.value)
            start.update((overrides or {}).get(element.name, {}))
            components.append(ComponentSpec(element.name, target, start))
    connections = tuple(Connection((c.startElement, c.startConnector), (c.endElement, c.endConnector))
                        for c in ssd.system.connections)
    return SystemSpec(ssd.system.name or path.stem, tuple(components), connections)
