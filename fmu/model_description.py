"""Completing pythonfmu 0.7's modelDescription.xml for the HHA FMU (FMI 2.0).

pythonfmu writes the variables, the CoSimulation capabilities, LogCategories and the
DefaultExperiment, but no ``unit`` attributes, no ``UnitDefinitions``, no ``min``/
``max``, an empty ``ModelStructure/InitialUnknowns`` (wrong for outputs with
``initial="calculated"``) and ``Outputs`` without ``dependencies``. It also writes a
random GUID and the build time. This module rewrites those parts from the slave's
variable table (``fmu.table_slave.Variable``) so the file describes the FMU completely
and the build is reproducible.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

from fmu.table_slave import Variable

AnyVariable = Variable

#: SI base-unit exponents of every unit the FMU uses (FMI 2.0 ``BaseUnit`` attributes).
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "1": {},
    "m/s2": {"m": 1, "s": -2},
    "1/s": {"s": -1},
    "rad/s": {"rad": 1, "s": -1},
    "s": {"s": 1},
    "N.s/m": {"kg": 1, "s": -1},
}

# Order of the children of <fmiModelDescription> in the FMI 2.0 schema.
_CHILD_ORDER = (
    "ModelExchange", "CoSimulation", "UnitDefinitions", "TypeDefinitions", "LogCategories",
    "DefaultExperiment", "VendorAnnotations", "ModelVariables", "ModelStructure",
)  # fmt: skip


def complete_model_description(
    xml: bytes,
    variables: Sequence[AnyVariable],
    guid: str,
    version: str | None = None,
    generation_date: str | None = None,
) -> bytes:
    """Return ``xml`` (pythonfmu's modelDescription.xml) completed for the HHA FMU.

    ``guid`` replaces pythonfmu's random one; ``generationDateAndTime`` is dropped unless
    ``generation_date`` (ISO 8601) is given; ``version`` sets the model version.
    Raises ``ValueError`` if the XML's variables do not match ``variables``.
    """
    root = ET.fromstring(xml)
    root.set("guid", guid)
    if generation_date is None:
        root.attrib.pop("generationDateAndTime", None)
    else:
        root.set("generationDateAndTime", generation_date)
    if version is not None:
        root.set("version", version)

    scalars = root.findall("ModelVariables/ScalarVariable")
    names = [sv.get("name") for sv in scalars]
    expected = [v.name for v in variables]
    if names != expected:
        raise ValueError(f"modelDescription variables {names} do not match {expected}")
    index = {v.name: i + 1 for i, v in enumerate(variables)}  # FMI indices are 1-based
    for sv, var in zip(scalars, variables, strict=True):
        if sv.get("valueReference") != str(index[var.name] - 1):
            raise ValueError(f"{var.name}: valueReference {sv.get('valueReference')} expected "
                             f"{index[var.name] - 1}")  # fmt: skip
        _complete_type_element(sv, var)

    _replace_child(root, _unit_definitions(variables))
    _replace_child(root, _model_structure(variables, index))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _complete_type_element(sv: ET.Element, var: AnyVariable) -> None:
    type_name = var.type_name
    type_element = sv.find(type_name)
    if type_element is None:
        raise ValueError(f"{var.name}: pythonfmu wrote no <{type_name}> element")
    # pythonfmu writes start with 16 significant digits; 17 (repr) round-trip exactly.
    start = None if var.start is None else _number(var.start)
    attrib: dict[str, str] = {}
    if var.unit is not None:
        attrib["unit"] = var.unit
    if var.min is not None:
        attrib["min"] = _number(var.min)
    if var.max is not None:
        attrib["max"] = _number(var.max)
    if start is not None:
        attrib["start"] = start
    type_element.attrib.clear()
    type_element.attrib.update(attrib)


def _number(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value) if isinstance(value, int) else repr(float(value))


def _unit_definitions(variables: Sequence[AnyVariable]) -> ET.Element:
    used = [u for u in UNIT_EXPONENTS if any(v.unit == u for v in variables)]
    unknown = {v.unit for v in variables if v.unit is not None} - set(used)
    if unknown:
        raise ValueError(f"no base-unit definition for unit(s) {sorted(unknown)}")
    element = ET.Element("UnitDefinitions")
    for name in used:
        unit = ET.SubElement(element, "Unit", name=name)
        ET.SubElement(unit, "BaseUnit", {k: str(e) for k, e in UNIT_EXPONENTS[name].items()})
    return element


def _model_structure(variables: Sequence[AnyVariable], index: dict[str, int]) -> ET.Element:
    """Outputs with no direct feedthrough (``dependencies=""``: each output at a
    communication point is a function of the state only, not of the inputs set at that
    point) and InitialUnknowns with the parameters each output's initial value uses."""
    element = ET.Element("ModelStructure")
    outputs = ET.SubElement(element, "Outputs")
    initial = ET.SubElement(element, "InitialUnknowns")
    for var in variables:
        if var.kind == "calculated":  # a calculatedParameter: an initial unknown too
            ET.SubElement(initial, "Unknown", index=str(index[var.name]), dependencies="")
        if var.kind != "output":
            continue
        ET.SubElement(outputs, "Unknown", index=str(index[var.name]), dependencies="")
        deps = sorted(index[name] for name in var.initial_dependencies)
        ET.SubElement(initial, "Unknown", index=str(index[var.name]),
                      dependencies=" ".join(str(d) for d in deps))  # fmt: skip
    return element


def _replace_child(root: ET.Element, new: ET.Element) -> None:
    """Put ``new`` in place of the child of the same tag, or where the schema orders it."""
    old = root.find(new.tag)
    if old is not None:
        root.insert(list(root).index(old), new)
        root.remove(old)
        return
    rank = _CHILD_ORDER.index(new.tag)
    position = sum(1 for child in root if _CHILD_ORDER.index(child.tag) < rank)
    root.insert(position, new)
