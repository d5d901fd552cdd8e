#!/usr/bin/env python3
"""Writes the FMI 3.0 Co-Simulation model description of an FMU from its one XML source, the FMI 2.0
model description in modelDescription/<id>.xml, and the FMI 3.0 build description of its sources.

Scalars stay scalars with the same names and value references (Real -> Float64, Integer -> Int32,
Boolean, String), so whatever holds for the FMI 2.0 build holds for this one. What FMI 3.0 adds:
- the independent variable `time` (FMI 3.0 requires one), value reference TIME_VR;
- instantiationToken = the FMI 2.0 GUID;
- the controller's fixed period as `fixedInternalStepSize` (the start of its `Ts`), with
  canHandleVariableCommunicationStepSize as the FMI 2.0 description says;
- the plant's per-step statistics (described "over the last communication step") are
  variability="discrete": FMI 3.0 defines a discrete Co-Simulation output as one whose value
  changes only at communication points, which is exactly what a statistic of the last step is;
- ModelStructure by value reference (Output, InitialUnknown), dependencies as value references.

    python build_scripts/gen_fmi3_description.py modelDescription/SRMPlant.xml -o OUT_DIR
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gen_model_vars  # noqa: E402

# the independent variable of FMI 3.0, after the String range of gen_model_vars.VR_BASE
TIME_VR = 4000
TYPE_3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
# attributes of the FMI 2.0 type element that FMI 3.0 takes on the variable element as they are
TYPE_ATTRIBUTES = {
    "Real": ("quantity", "unit", "displayUnit", "relativeQuantity", "min", "max", "nominal", "unbounded"),
    "Integer": ("quantity", "min", "max"),
    "Boolean": (),
    "String": (),
}
VARIABLE_ATTRIBUTES = ("name", "valueReference", "description", "causality", "variability", "initial")
# the FMI 2.0 name of the layer, replaced in the sources of the FMI 3.0 build
FMI2_LAYER, FMI3_LAYER = "fmi2_cs.c", "fmi3_cs.c"
STEP_STATISTIC = "over the last communication step"


def step_statistic(sv: ET.Element) -> bool:
    """A plant output that summarises the last communication step (its description says so)."""
    return sv.get("causality") == "output" and STEP_STATISTIC in (sv.get("description") or "")


def fixed_period(root: ET.Element) -> str | None:
    """The start of the fixed parameter `Ts` of an FMU that cannot vary its step, else None."""
    cs = root.find("CoSimulation")
    if cs is None or cs.get("canHandleVariableCommunicationStepSize") != "false":
        return None
    for sv in root.findall("ModelVariables/ScalarVariable"):
        if sv.get("name") == "Ts" and sv.get("variability") == "fixed":
            return sv[0].get("start")
    return None


def _cosimulation(root: ET.Element) -> ET.Element:
    cs2 = root.find("CoSimulation")
    if cs2 is None:
        raise gen_model_vars.ModelDescriptionError("FMI 3.0 builds are made of Co-Simulation FMUs only")
    attributes = {
        "modelIdentifier": cs2.get("modelIdentifier", ""),
        "canHandleVariableCommunicationStepSize": cs2.get("canHandleVariableCommunicationStepSize", "false"),
    }
    period = fixed_period(root)
    if period is not None:
        attributes["fixedInternalStepSize"] = period
    attributes.update(
        {
            "canBeInstantiatedOnlyOncePerProcess": cs2.get("canBeInstantiatedOnlyOncePerProcess", "false"),
            "canGetAndSetFMUState": cs2.get("canGetAndSetFMUstate", "false"),
            "canSerializeFMUState": cs2.get("canSerializeFMUstate", "false"),
            "providesDirectionalDerivatives": "false",
            "providesAdjointDerivatives": "false",
            "providesPerElementDependencies": "false",
            "hasEventMode": "false",
            "providesIntermediateUpdate": "false",
            "canReturnEarlyAfterIntermediateUpdate": "false",
            "providesEvaluateDiscreteStates": "false",
        }
    )
    return ET.Element("CoSimulation", attributes)


def _variable(sv: ET.Element) -> ET.Element:
    type_2 = sv[0]
    attributes = {a: sv.get(a) for a in VARIABLE_ATTRIBUTES if sv.get(a) is not None}
    if type_2.tag == "Real" and step_statistic(sv):
        attributes["variability"] = "discrete"
    elif type_2.tag == "Real":
        attributes.setdefault("variability", "continuous")
    attributes.update({a: type_2.get(a) for a in TYPE_ATTRIBUTES[type_2.tag] if type_2.get(a) is not None})
    start = type_2.get("start")
    if start is not None and type_2.tag != "String":
        attributes["start"] = start
    element = ET.Element(TYPE_3[type_2.tag], attributes)
    if type_2.tag == "String" and start is not None:
        ET.SubElement(element, "Start", {"value": start})
    return element


def _model_structure(root: ET.Element) -> ET.Element:
    """Output and InitialUnknown by value reference; FMI 2.0 lists indices into ModelVariables."""
    vr_of = {k: sv.get("valueReference") for k, sv in enumerate(root.findall("ModelVariables/ScalarVariable"), 1)}
    structure = ET.Element("ModelStructure")
    for tag_2, tag_3 in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in root.findall(f"ModelStructure/{tag_2}/Unknown"):
            attributes = {"valueReference": vr_of[int(unknown.get("index", "0"))]}
            dependencies = unknown.get("dependencies")
            if dependencies is not None:
                attributes["dependencies"] = " ".join(vr_of[int(k)] for k in dependencies.split())
            kinds = unknown.get("dependenciesKind")
            if kinds is not None:
                attributes["dependenciesKind"] = kinds
            ET.SubElement(structure, tag_3, attributes)
    return structure


def model_description(root: ET.Element) -> ET.Element:
    """The FMI 3.0 model description of the FMI 2.0 one `root` (checked by gen_model_vars)."""
    head = {"fmiVersion": "3.0"}
    for name in ("modelName", "description", "author", "version", "copyright", "license", "generationTool"):
        if root.get(name) is not None:
            head[name] = root.get(name, "")
    head["instantiationToken"] = root.get("guid", "")
    head["variableNamingConvention"] = root.get("variableNamingConvention", "flat")
    md = ET.Element("fmiModelDescription", head)
    md.append(_cosimulation(root))
    for tag in ("UnitDefinitions", "LogCategories", "DefaultExperiment"):
        element = root.find(tag)
        if element is not None:
            md.append(element)  # the same markup in FMI 3.0 (a Unit's BaseUnit and DisplayUnits)
    variables = ET.SubElement(md, "ModelVariables")
    ET.SubElement(
        variables,
        "Float64",
        {
            "name": "time",
            "valueReference": str(TIME_VR),
            "causality": "independent",
            "variability": "continuous",
            "description": "Simulation time",
            "unit": "s",
        },
    )
    for sv in root.findall("ModelVariables/ScalarVariable"):
        variables.append(_variable(sv))
    md.append(_model_structure(root))
    return md


def source_files(root: ET.Element) -> list[str]:
    """The FMI 2.0 description's SourceFiles with the FMI 3.0 layer in place of the FMI 2.0 one."""
    names = [f.get("name", "") for f in gen_model_vars.interface(root).findall("SourceFiles/File")]
    return [FMI3_LAYER if n == FMI2_LAYER else n for n in names]


def build_description(root: ET.Element) -> ET.Element:
    """sources/buildDescription.xml: what `fmpy compile` (and any FMI 3.0 tool) compiles."""
    model_id = gen_model_vars.interface(root).get("modelIdentifier", "")
    description = ET.Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = ET.SubElement(description, "BuildConfiguration", {"modelIdentifier": model_id})
    files = ET.SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for name in source_files(root):
        ET.SubElement(files, "SourceFile", {"name": name})
    return description


def _write(element: ET.Element, path: Path, comment: str) -> None:
    ET.indent(element, space="  ")
    text = ET.tostring(element, encoding="unicode")
    path.write_text(f'<?xml version="1.0" encoding="UTF-8"?>\n<!-- {comment} -->\n{text}\n', encoding="utf-8")


def generate(xml_path: Path, out_dir: Path) -> tuple[Path, Path]:
    """Writes out_dir/modelDescription.xml and out_dir/buildDescription.xml; returns both."""
    root, variables = gen_model_vars.read_variables(xml_path)
    gen_model_vars.check(xml_path, root, variables)
    if any(v.vr == TIME_VR for v in variables):
        raise gen_model_vars.ModelDescriptionError(f"{xml_path}: value reference {TIME_VR} is FMI 3.0's time")
    out_dir.mkdir(parents=True, exist_ok=True)
    written = out_dir / "modelDescription.xml", out_dir / "buildDescription.xml"
    note = f"Generated by build_scripts/gen_fmi3_description.py from {xml_path.name}: do not edit"
    _write(model_description(root), written[0], note)
    _write(build_description(root), written[1], note)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model_description", type=Path)
    parser.add_argument("-o", "--out-dir", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        generate(args.model_description, args.out_dir)
    except (gen_model_vars.ModelDescriptionError, ET.ParseError, OSError) as exc:
        print(f"gen_fmi3_description: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
