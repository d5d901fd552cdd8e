#!/usr/bin/env python3
"""Generates the C variable table of an FMU from its model description (modelDescription/<id>.xml).

The XML is the single source of truth for every variable: this script emits `model_vars.h` (slot
indices, counts, GUID) and `model_vars.c` (name, causality, variability and start of each slot),
and refuses a description whose value references are not dense per type or whose ModelStructure
does not list exactly the outputs.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

# Value references are dense per type from these bases, so a slot is vr - base.
VR_BASE = {"Real": 0, "Integer": 1000, "Boolean": 2000, "String": 3000}
C_CAUSALITY = {
    "parameter": "CAUS_PARAMETER",
    "input": "CAUS_INPUT",
    "output": "CAUS_OUTPUT",
    "local": "CAUS_LOCAL",
    "calculatedParameter": "CAUS_CALCULATED_PARAMETER",
}
C_VARIABILITY = {
    "constant": "VAR_CONSTANT",
    "fixed": "VAR_FIXED",
    "tunable": "VAR_TUNABLE",
    "discrete": "VAR_DISCRETE",
    "continuous": "VAR_CONTINUOUS",
}


class ModelDescriptionError(ValueError):
    """The model description is not usable as a source for the C tables."""


@dataclass(frozen=True)
class Variable:
    name: str
    vr: int
    type: str
    causality: str
    variability: str
    start: str | None
    index: int  # 1-based position in ModelVariables
    initial: str | None = None
    unit: str = ""  # as declared, for messages ("" for none)

    @property
    def c_name(self) -> str:
        """`duty[2]` -> `duty_2`, `a.b` -> `a_b`."""
        return re.sub(r"[^A-Za-z0-9_]", "_", self.name).strip("_")


def read_variables(xml_path: Path) -> tuple[ET.Element, list[Variable]]:
    root = ET.parse(xml_path).getroot()
    variables = []
    for index, sv in enumerate(root.find("ModelVariables"), start=1):
        type_el = sv[0]
        variables.append(
            Variable(
                name=sv.get("name"),
                vr=int(sv.get("valueReference")),
                type=type_el.tag,
                causality=sv.get("causality", "local"),
                variability=sv.get("variability", "continuous"),
                start=type_el.get("start"),
                index=index,
                initial=sv.get("initial")
                or ("exact" if type_el.get("start") is not None and sv.get("causality") == "output" else None),
                unit=type_el.get("unit") or "",
            )
        )
    return root, variables


def check(xml_path: Path, root: ET.Element, variables: list[Variable]) -> None:
    for type_name, base in VR_BASE.items():
        vrs = [v.vr for v in variables if v.type == type_name]
        if sorted(vrs) != list(range(base, base + len(vrs))):
            raise ModelDescriptionError(
                f"{xml_path}: {type_name} value references must be dense from {base}, got {sorted(vrs)}"
            )
    unknown_types = {v.type for v in variables} - set(VR_BASE)
    if unknown_types:
        raise ModelDescriptionError(f"{xml_path}: unsupported variable types {sorted(unknown_types)}")
    for v in variables:
        if v.causality in ("parameter", "input") and v.start is None:
            raise ModelDescriptionError(f"{xml_path}: {v.causality} '{v.name}' needs a start value")
    if root.find("ModelStructure") is None or root.find("ModelStructure/Outputs") is None:
        raise ModelDescriptionError(f"{xml_path}: ModelStructure/Outputs is missing")
    names = {}
    for v in variables:
        if v.c_name in names:
            raise ModelDescriptionError(
                f"{xml_path}: '{v.name}' and '{names[v.c_name]}' map to the same C name '{v.c_name}'"
            )
        names[v.c_name] = v.name
        if v.type == "Real" and v.start is not None and not math.isfinite(float(v.start)):
            raise ModelDescriptionError(f"{xml_path}: start value of '{v.name}' must be finite, got {v.start}")
    expected = [v.index for v in variables if v.causality == "output"]
    listed = [int(u.get("index")) for u in root.find("ModelStructure/Outputs")]
    if listed != expected:
        raise ModelDescriptionError(
            f"{xml_path}: ModelStructure/Outputs must list the output indices {expected}, got {listed}"
        )
    initial_el = root.find("ModelStructure/InitialUnknowns")
    initial = [int(u.get("index")) for u in initial_el] if initial_el is not None else []
    # FMI 2.0 3.2.2: outputs with initial "approx" or "calculated" (the default without a start),
    # calculated parameters and, of a Model Exchange FMU, the states and state derivatives whose
    # initial is not "exact"
    derivatives = [int(u.get("index")) for u in root.findall("ModelStructure/Derivatives/Unknown")]
    by_index = {v.index: v for v in variables}
    states = {int(el.get("derivative")) for el in root.findall("ModelVariables/ScalarVariable/Real[@derivative]")}
    continuous = {k for k in [*derivatives, *states] if k in by_index and by_index[k].initial != "exact"}
    expected_initial = [
        v.index
        for v in variables
        if (v.causality == "output" and v.initial != "exact")
        or v.causality == "calculatedParameter"
        or v.index in continuous
    ]
    if initial != expected_initial:
        raise ModelDescriptionError(
            f"{xml_path}: ModelStructure/InitialUnknowns must list {expected_initial}, got {initial}"
        )


def interface(root: ET.Element) -> ET.Element:
    """The <CoSimulation> element of the model description, else its <ModelExchange> (the test
    FMU AveragedPlantME); one of them names the model identifier and the source files."""
    element = root.find("CoSimulation")
    if element is None:
        element = root.find("ModelExchange")
    if element is None:
        raise ModelDescriptionError("the model description has neither CoSimulation nor ModelExchange")
    return element


def c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def c_starts(v: Variable) -> str:
    """The three start fields of VarInfo (real, integer/boolean, string); only one is used."""
    real, integer, string = "0.0", "0", '""'
    if v.type == "Real" and v.start is not None:
        real = repr(float(v.start))
    elif v.type == "Integer" and v.start is not None:
        integer = str(int(v.start))
    elif v.type == "Boolean":
        integer = "1" if (v.start or "false") in ("true", "1") else "0"
    elif v.type == "String":
        string = c_string(v.start or "")
    return f"{real}, {integer}, {string}"


def generate(xml_path: Path, out_dir: Path) -> None:
    root, variables = read_variables(xml_path)
    check(xml_path, root, variables)
    model_id = interface(root).get("modelIdentifier")
    guid = root.get("guid")
    prefix = {"Real": "V", "Integer": "VI", "Boolean": "VB", "String": "VS"}
    header = [
        f"/* Generated by build_scripts/gen_model_vars.py from {xml_path.name}: do not edit. */",
        "#ifndef MODEL_VARS_H",
        "#define MODEL_VARS_H",
        "",
        '#include "fmu_vars.h"',
        "",
        f'#define MODEL_IDENTIFIER_STRING "{model_id}"',
        f"#define MODEL_GUID {c_string(guid)}",
        "",
    ]
    source = [
        f"/* Generated by build_scripts/gen_model_vars.py from {xml_path.name}: do not edit. */",
        '#include "model_vars.h"',
        "",
    ]
    for type_name, base in VR_BASE.items():
        of_type = sorted((v for v in variables if v.type == type_name), key=lambda v: v.vr)
        upper = type_name.upper()
        header.append(f"#define N_{upper} {len(of_type)}")
        header.append(f"#define {upper}_VR_BASE {base}u")
        if of_type:
            header.append("enum {")
            header += [f"    {prefix[type_name]}_{v.c_name} = {v.vr - base}," for v in of_type]
            header.append("};")
        header.append(f"extern const VarInfo {upper}_VARS[];")
        header.append("")
        rows = [
            f"    {{{c_string(v.name)}, {C_CAUSALITY[v.causality]}, {C_VARIABILITY[v.variability]}, {c_starts(v)}, "
            f"{c_string(v.unit)}}},"
            for v in of_type
        ]
        if not rows:  # C forbids empty arrays; N_<TYPE> stays 0 so this row is never used
            rows = ['    {"", CAUS_LOCAL, VAR_CONSTANT, 0.0, 0, "", ""},']
        source.append(f"const VarInfo {upper}_VARS[] = {{")
        source += rows
        source += ["};", ""]
    categories = [c.get("name") for c in root.findall("LogCategories/Category")]
    if not categories:
        raise ModelDescriptionError(f"{xml_path}: LogCategories must name at least one category")
    header.append(f"#define N_LOG_CATEGORIES {len(categories)}")
    header.append("enum {")
    header += [f"    LOG_{re.sub(r'[^A-Za-z0-9_]', '_', name)} = {k}," for k, name in enumerate(categories)]
    header.append("};")
    header.append("extern const char *const LOG_CATEGORY_NAMES[];")
    source.append("const char *const LOG_CATEGORY_NAMES[] = {" + ", ".join(map(c_string, categories)) + "};")
    source.append("")
    header += ["", "#endif", ""]
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "model_vars.h").write_text("\n".join(header))
    (out_dir / "model_vars.c").write_text("\n".join(source))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("model_description", type=Path)
    parser.add_argument("-o", "--out-dir", type=Path, required=True)
    args = parser.parse_args(argv)
    try:
        generate(args.model_description, args.out_dir)
    except (ModelDescriptionError, ET.ParseError, OSError) as exc:
        print(f"gen_model_vars: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
