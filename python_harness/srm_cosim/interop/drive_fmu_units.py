"""The units of the drive FMU (issue 22, item 10): fmu_manipulation_toolbox's container declares
no UnitDefinitions and no unit on any variable, so an importer cannot tell omega_ref's rad/s from
rpm. After the container is made, its modelDescription.xml gets the embedded FMUs' unit
definitions (their union, DisplayUnits included) and, on each of its Real variables, the unit and
display unit of the embedded variable it stands for: `plant.X` / `controller.X` that FMU's X, an
output its FMU's output of that name, an input the first embedded input it feeds."""

from __future__ import annotations

import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from lxml import etree

DESCRIPTION = "modelDescription.xml"


def _description(fmu: Path) -> etree._Element:
    with zipfile.ZipFile(fmu) as archive:
        return etree.fromstring(archive.read(DESCRIPTION))


def _real_units(root: etree._Element) -> dict[tuple[str, str], dict[str, str]]:
    """(causality, name) -> the unit attributes of a Real variable (unit, displayUnit)."""
    found = {}
    for var in root.iter("ScalarVariable"):
        real = var.find("Real")
        if real is not None:
            attributes = {k: real.get(k) for k in ("unit", "displayUnit") if real.get(k)}
            found[(var.get("causality") or "local", var.get("name") or "")] = attributes
    return found


def _source(
    name: str, causality: str, inputs: Mapping[str, Sequence[tuple[str, str]]], units: Mapping[str, dict]
) -> tuple[str, str] | None:
    """The embedded (role, variable) a container variable stands for, or None."""
    role, _, rest = name.partition(".")
    if rest and role in units:
        return role, rest
    if causality == "input" and name in inputs:
        return inputs[name][0]
    owner = next((r for r in units if ("output", name) in units[r]), None)
    return (owner, name) if owner is not None else None


def with_units(fmu: Path, embedded: Mapping[str, Path], inputs: Mapping[str, Sequence[tuple[str, str]]]) -> None:
    """Rewrites the container `fmu` in place with the units of the `embedded` FMUs (role -> file)."""
    roots = {role: _description(path) for role, path in embedded.items()}
    units = {role: _real_units(root) for role, root in roots.items()}
    by_name = {role: {name: attrs for (_, name), attrs in table.items()} for role, table in units.items()}
    with zipfile.ZipFile(fmu) as archive:
        members = [(info, archive.read(info)) for info in archive.infolist()]
    root = etree.fromstring(next(data for info, data in members if info.filename == DESCRIPTION))
    definitions = etree.Element("UnitDefinitions")
    seen: set[str] = set()
    for role_root in roots.values():
        for unit in role_root.iterfind("UnitDefinitions/Unit"):
            if unit.get("name") not in seen:
                seen.add(unit.get("name") or "")
                definitions.append(unit)
    anchor = root.find("CoSimulation")  # FMI 2.0 orders UnitDefinitions right after the interface
    if anchor is not None:
        anchor.addnext(definitions)
    else:
        root.insert(0, definitions)
    for var in root.iter("ScalarVariable"):
        real = var.find("Real")
        source = _source(var.get("name") or "", var.get("causality") or "local", inputs, units)
        if real is None or source is None:
            continue
        for key, value in by_name[source[0]].get(source[1], {}).items():
            real.set(key, value)
    text = etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
        for info, data in members:
            archive.writestr(info, text if info.filename == DESCRIPTION else data)
