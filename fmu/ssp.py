"""The closed loop as an SSP 1.0 system: ``hha build-ssp`` writes a ``.ssp`` archive.

The archive holds ``SystemStructure.ssd`` and, under ``resources/``, the plant FMU
(``HHA.fmu``, or ``MassDamper3.fmu`` for the demo plant) and the controller FMU
(``HHAController.fmu``). The SSD's one system ``closed_loop`` has two components,
``controller`` and ``plant``, whose connectors are every input and output of the FMUs
(with their units), and connections ``plant.q_i -> controller.q_i``,
``plant.dq_i -> controller.dq_i``, ``controller.tau_i -> plant.tau_i``. A parameter
binding on the system holds the parameter values (the paper's, Section 4) as an inline
parameter set named ``paper`` (``demo`` for the demo plant), parameter names
``controller.<variable>`` / ``plant.<variable>``; ``DefaultExperiment`` is 0..4 s.
The communication step of the loop is the controller's ``sample_period`` parameter
(SSP 1.0 has no element for a master's step).

The SSD validates against the SSP 1.0 schema that fmpy ships (``fmpy/ssp/schema``):
:func:`validate_ssd`. The archive is reproducible (sorted entries, fixed timestamps).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

from fmu.build import write_zip
from fmu.model_description import UNIT_EXPONENTS
from fmu.table_slave import Variable

SSD_NAME = "SystemStructure.ssd"
PLANTS: tuple[str, ...] = ("hha", "demo")

_NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
#: The namespace of the SSD's own elements (``System``, ``DefaultExperiment``, ...).
SSD_NAMESPACE = _NS["ssd"]
for _prefix, _uri in _NS.items():
    ET.register_namespace(_prefix, _uri)
_J = (1, 2, 3)
_FMU_TYPE = "application/x-fmu-sharedlibrary"


def _tag(prefix: str, name: str) -> str:
    return f"{{{_NS[prefix]}}}{name}"


def default_ssp_path(plant: str = "hha") -> Path:
    """``build/HHA_closed_loop.ssp`` (or ``build/MassDamper3_closed_loop.ssp``)."""
    from fmu.build import project_root

    stem = "HHA" if plant == "hha" else "MassDamper3"
    return project_root() / "build" / f"{stem}_closed_loop.ssp"


def demo_parameters() -> dict[str, Any]:
    """The demo loop: FSMC-ESO with its mass-damper-load nominal model set to the demo
    plant's default mass, damping and load (so the model matches the plant)."""
    from fmu.demo_plant_slave import DEFAULT_DAMPING, DEFAULT_LOAD, DEFAULT_MASS

    values: dict[str, Any] = {"controller.kind": 3, "controller.nominal_model": 2}
    for j, m, c, f in zip(_J, DEFAULT_MASS, DEFAULT_DAMPING, DEFAULT_LOAD, strict=True):
        values[f"controller.nominal_mass{j}"] = m
        values[f"controller.nominal_damping{j}"] = c
        values[f"controller.nominal_load{j}"] = f
    return values


def _table(plant: str) -> tuple[tuple[Variable, ...] | tuple[Any, ...], ...]:
    from fmu.controller_slave import VARIABLES as CONTROLLER
    from fmu.demo_plant_slave import VARIABLES as DEMO
    from fmu.hha_slave import VARIABLES as HHA

    return CONTROLLER, (HHA if plant == "hha" else DEMO)


def ssd_xml(
    plant: str = "hha",
    overrides: dict[str, Any] | None = None,
    plant_identifier: str | None = None,
    controller_identifier: str = "HHAController",
) -> bytes:
    """The SystemStructure.ssd of the loop with ``plant`` (``hha`` or ``demo``).

    Parameter values: every parameter's start value (the paper's) except Booleans left
    at their start value (fmpy 0.3.32's ``simulate_ssp`` reads any Boolean value as
    true), updated with ``overrides`` (``component.variable`` -> value) and, for the
    demo plant, :func:`demo_parameters`. The plant's FMU is ``resources/<its model
    identifier>.fmu`` (``plant_identifier``; default HHA or MassDamper3), the controller's
    ``resources/<controller_identifier>.fmu``.
    """
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    controller_vars, plant_vars = _table(plant)
    plant_fmu = f"{plant_identifier or ('HHA' if plant == 'hha' else 'MassDamper3')}.fmu"
    values = _parameter_values({"controller": controller_vars, "plant": plant_vars})
    values.update(demo_parameters() if plant == "demo" else {})
    values.update(overrides or {})
    root = ET.Element(_tag("ssd", "SystemStructureDescription"), {
        "version": "1.0", "name": f"{'HHA' if plant == 'hha' else 'MassDamper3'}_closed_loop",
        "description": "Sliding-mode controller FMU in closed loop with a plant FMU: "
        "q, dq from the plant to the controller, tau from the controller to the plant",
        "author": "hha-cosim developers", "license": "MIT", "generationTool": "hha build-ssp",
    })  # fmt: skip
    system = ET.SubElement(root, _tag("ssd", "System"), name="closed_loop")
    _parameter_binding(system, values, {"controller": controller_vars, "plant": plant_vars},
                       "paper" if plant == "hha" else "demo")  # fmt: skip
    elements = ET.SubElement(system, _tag("ssd", "Elements"))
    _component(elements, "controller", f"resources/{controller_identifier}.fmu", controller_vars,
               tuple(f"{p}{j}" for p in ("q", "dq") for j in _J))  # fmt: skip
    _component(elements, "plant", f"resources/{plant_fmu}", plant_vars,
               tuple(f"tau{j}" for j in _J))  # fmt: skip
    connections = ET.SubElement(system, _tag("ssd", "Connections"))
    for start, end, names in (
        ("plant", "controller", ("q", "dq")),
        ("controller", "plant", ("tau",)),
    ):
        for name in names:
            for j in _J:
                ET.SubElement(connections, _tag("ssd", "Connection"), {
                    "startElement": start, "startConnector": f"{name}{j}",
                    "endElement": end, "endConnector": f"{name}{j}"})  # fmt: skip
    _units(root, [*controller_vars, *plant_vars])
    ET.SubElement(root, _tag("ssd", "DefaultExperiment"), startTime="0.0", stopTime="4.0")
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _parameter_values(tables: dict[str, Any]) -> dict[str, Any]:
    values: dict[str, Any] = {}
    for component, variables in tables.items():
        for v in variables:
            if v.kind in ("fixed", "tunable") and v.start is not None:
                if _type_name(v) == "Boolean" and not v.start:
                    continue  # see ssd_xml: fmpy reads "false" as true
                values[f"{component}.{v.name}"] = v.start
    return values


def _type_name(var: Any) -> str:
    return getattr(var, "type_name", "Integer" if var.is_integer else "Real")


def _parameter_binding(system: ET.Element, values: dict[str, Any], tables: dict[str, Any],
                       name: str) -> None:  # fmt: skip
    by_name = {f"{c}.{v.name}": v for c, vs in tables.items() for v in vs}
    bindings = ET.SubElement(system, _tag("ssd", "ParameterBindings"))
    binding = ET.SubElement(bindings, _tag("ssd", "ParameterBinding"))
    pvalues = ET.SubElement(binding, _tag("ssd", "ParameterValues"))
    pset = ET.SubElement(pvalues, _tag("ssv", "ParameterSet"), version="1.0", name=name)
    params = ET.SubElement(pset, _tag("ssv", "Parameters"))
    for full_name, value in values.items():
        if full_name not in by_name:
            raise ValueError(f"unknown parameter {full_name!r} for the SSD")
        var = by_name[full_name]
        p = ET.SubElement(params, _tag("ssv", "Parameter"), name=full_name)
        kind = _type_name(var)
        if kind == "Real":
            ET.SubElement(p, _tag("ssv", "Real"), value=repr(float(value)), unit=var.unit)
        elif kind == "Integer":
            ET.SubElement(p, _tag("ssv", "Integer"), value=str(int(value)))
        else:
            ET.SubElement(p, _tag("ssv", "Boolean"), value="true" if value else "false")


def _component(elements: ET.Element, name: str, source: str, variables: Any,
               inputs: tuple[str, ...]) -> None:  # fmt: skip
    """A component with a connector per output and per connected input (fmpy 0.3.32
    wires an input connector without a connection to another connection's source)."""
    comp = ET.SubElement(elements, _tag("ssd", "Component"), name=name, type=_FMU_TYPE,
                         source=source)  # fmt: skip
    connectors = ET.SubElement(comp, _tag("ssd", "Connectors"))
    for v in variables:
        if v.kind != "output" and v.name not in inputs:
            continue
        c = ET.SubElement(connectors, _tag("ssd", "Connector"), name=v.name, kind=v.kind)
        kind = _type_name(v)
        attrs = {"unit": v.unit} if kind == "Real" else {}
        ET.SubElement(c, _tag("ssc", kind), attrs)


def _units(root: ET.Element, variables: list[Any]) -> None:
    used = [u for u in UNIT_EXPONENTS if any(getattr(v, "unit", None) == u for v in variables)]
    units = ET.SubElement(root, _tag("ssd", "Units"))
    for name in used:
        unit = ET.SubElement(units, _tag("ssc", "Unit"), name=name)
        ET.SubElement(
            unit, _tag("ssc", "BaseUnit"), {k: str(e) for k, e in UNIT_EXPONENTS[name].items()}
        )


def validate_ssd(xml: bytes) -> list[str]:
    """Problems of ``xml`` against the SSP 1.0 SystemStructureDescription schema that
    fmpy ships; an empty list means valid."""
    import fmpy.ssp
    from lxml import etree

    schema_dir = Path(fmpy.ssp.__file__).parent / "schema"
    schema = etree.XMLSchema(file=str(schema_dir / "SystemStructureDescription.xsd"))
    document = etree.fromstring(xml)
    if schema.validate(document):
        return []
    return [f"line {e.line}: {e.message}" for e in schema.error_log]


def _check_interface(fmu_file: Path, component: str, xml: bytes) -> str:
    """The co-simulation model identifier of ``fmu_file``; raises ValueError unless it
    has every connector and parameter the SSD names for ``component``."""
    from fmpy import read_model_description

    try:
        md = read_model_description(str(fmu_file))
        names = {v.name for v in md.modelVariables}
        identifier = md.coSimulation.modelIdentifier
    except Exception as exc:  # not a zip, no or bad modelDescription.xml, no co-simulation
        raise ValueError(f"{fmu_file} is not a readable co-simulation FMU: {exc}") from exc
    root = ET.fromstring(xml)
    wanted = {
        c.get("name")
        for comp in root.iter(_tag("ssd", "Component")) if comp.get("name") == component
        for c in comp.iter(_tag("ssd", "Connector"))
    }  # fmt: skip
    wanted |= {p.get("name", "").split(".", 1)[1] for p in root.iter(_tag("ssv", "Parameter"))
               if p.get("name", "").startswith(f"{component}.")}  # fmt: skip
    missing = sorted(wanted - names)
    if missing:
        raise ValueError(f"{fmu_file} cannot be the {component} of this SSP: it has no "
                         f"variable(s) {', '.join(missing)}")  # fmt: skip
    return identifier


#: Model identifiers of the controller FMUs an SSP may hold (pythonfmu, native).
CONTROLLER_IDENTIFIERS = ("HHAController", "HHAController_native")


def loop_fmus(plant: str = "hha", python: bool = False) -> tuple[Path, Path]:
    """The up-to-date (controller, plant) FMUs of the loop with ``plant``: the native ones
    (no Python in them), or with ``python`` the pythonfmu ones; built when stale."""
    from fmu.build import ensure_controller_fmu, ensure_demo_plant_fmu, ensure_fmu

    if python:
        return ensure_controller_fmu(), ensure_fmu() if plant == "hha" else ensure_demo_plant_fmu()
    from fmu.native import ensure_native_fmu
    from fmu.native_twins import CONTROLLER, DEMO_PLANT, ensure_twin_fmu

    plant_fmu = ensure_native_fmu() if plant == "hha" else ensure_twin_fmu(DEMO_PLANT)
    return ensure_twin_fmu(CONTROLLER), plant_fmu


def build_ssp(
    dest: Path,
    plant: str = "hha",
    overrides: dict[str, Any] | None = None,
    fmus: tuple[Path, Path] | None = None,
) -> Path:
    """Write the ``.ssp`` archive of the loop with ``plant`` to ``dest``; returns ``dest``.

    ``fmus`` = (controller FMU, plant FMU) files to bundle; None = the up-to-date native
    FMUs of the ``build/`` directory (built when missing or stale): no Python in the SSP.
    The controller is ``HHAController`` or ``HHAController_native``.
    """

    dest = Path(dest)
    if dest.suffix != ".ssp":
        raise ValueError(f"dest must be a path ending in .ssp, got {str(dest)!r}")
    xml = ssd_xml(plant, overrides)
    problems = validate_ssd(xml)
    if problems:
        raise ValueError("the SSD does not validate: " + "; ".join(problems))
    if fmus is None:
        fmus = loop_fmus(plant, python=False)
    controller_id = _check_interface(Path(fmus[0]), "controller", xml)
    if controller_id not in CONTROLLER_IDENTIFIERS:
        raise ValueError(f"{fmus[0]} is not the controller FMU (model identifier "
                         f"{controller_id!r}, expected one of "
                         f"{CONTROLLER_IDENTIFIERS})")  # fmt: skip
    plant_id = _check_interface(Path(fmus[1]), "plant", xml)
    xml = ssd_xml(plant, overrides, plant_id, controller_id)
    entries = {
        SSD_NAME: xml,
        f"resources/{controller_id}.fmu": Path(fmus[0]).read_bytes(),
        f"resources/{plant_id}.fmu": Path(fmus[1]).read_bytes(),
    }
    dest.parent.mkdir(parents=True, exist_ok=True)
    write_zip(entries, dest)
    return dest
