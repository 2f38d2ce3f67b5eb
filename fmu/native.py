"""The native plant FMU (model identifier ``HHA_native``): FMI 2.0 Co-Simulation in C.

No Python at run time: the binary is the generated dynamics and the step of
``hha_plant/c`` plus the FMI functions of ``fmu/c/hha_fmi2.c``, compiled against
the FMI 2.0 headers fmpy ships (its ``c-code`` folder). Its variables, names, units,
causalities, start values and value references are those of the pythonfmu FMU: both
come from ``fmu.hha_slave.VARIABLES``. The C side reads them from
``fmu/c/hha_model.h``, which ``python -m fmu.native`` generates from that table and
``hha_plant.ArmParams`` (``--check`` compares; a test regenerates it byte for byte).

``build_native_fmu(dest, platforms=None)`` writes the FMU: ``binaries/<platform>/
HHA_native.<so|dll|dylib>`` for each platform (default :func:`default_platforms`: this
host's and every one a cross compiler is found for, e.g. ``win64`` with mingw-w64),
``sources/`` with every C file (listed in ``<SourceFiles>`` so an importer can rebuild
the binary), ``modelDescription.xml`` and the documentation. Default path
``build/HHA_native.fmu``, next to ``build/HHA.fmu``: the two model identifiers differ, so
both FMUs can be loaded side by side. Every native FMU is written by one function,
:func:`package_native_fmu`, so each carries the same platforms; :data:`NATIVE_FMUS` lists
them (for the tests that run every native FMU on every platform).
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from functools import partial
from pathlib import Path
from typing import Any

from fmu.compiler import (
    PLANT_C_DIR,
    PLANT_C_HEADERS,
    PLANT_C_SOURCES,
    available_platforms,
    compile_for_platform,
    host_platform,
    platform_compiler,
    platform_spec,
)

#: Model identifier (and file stem) of the native FMU.
NATIVE_MODEL_IDENTIFIER = "HHA_native"
#: Model identifier of the native floor FMU (the same FMI plumbing on an empty plant).
FLOOR_MODEL_IDENTIFIER = "HHA_native_floor"
FLOOR_SOURCE = "hha_floor_step.c"

_NATIVE_DIR = Path(__file__).resolve().parent / "c"
MODEL_HEADER = _NATIVE_DIR / "hha_model.h"
FMI_SOURCE = "hha_fmi2.c"
#: The FMI 2.0 layer every native FMU is built on, and its header.
SLAVE_SOURCE = "fmi2_slave.c"
SLAVE_FILES = (SLAVE_SOURCE, "fmi2_slave.h")
_GUID_NAMESPACE = uuid.UUID("0c6f0f3e-6b8e-5d0c-9f0e-6a1c3b7d2e59")
#: ArmParams fields the coefficient formulas of hha_fmi2.c read (all but the tunables).
_PARAM_FIELDS = (
    "l0", "l1", "l2", "l3", "l5", "l6", "l10", "l11", "l15", "l30", "rho2", "rho3", "rho4",
    "rho_wrist", "m9", "g", "incline", "orbit_spacing", "forearm_motor_offset",
    "motor3_mass", "motor3_inertia", "hand_crank_angle",
)  # fmt: skip
#: The variable fields the interface GUID hashes (the table's type and discreteness are
#: implied by its kind and unit here; a new field changes the GUID only when added).
_GUID_FIELDS = ("name", "kind", "unit", "description", "start", "min", "max",
                "initial_dependencies")  # fmt: skip
#: Tag of the native plant's serialized FMU state (fmu/c/fmi2_slave.c's layout).
NATIVE_STATE_FORMAT = "hha-native-fmu-state/3"


def default_native_fmu_path() -> Path:
    """``build/HHA_native.fmu`` under the project root (next to ``build/HHA.fmu``)."""
    from fmu.build import project_root

    return project_root() / "build" / f"{NATIVE_MODEL_IDENTIFIER}.fmu"


def native_source_files() -> list[Path]:
    """The files the native FMU is built from; a newer one makes ``ensure_native_fmu``
    rebuild."""
    here = Path(__file__).resolve().parent
    python = [here / n for n in ("native.py", "hha_slave.py", "model_description.py")]
    return sorted([*PLANT_C_DIR.glob("*.[ch]"), *_NATIVE_DIR.glob("*.[ch]"), *python,
                   here / "README.md"])  # fmt: skip


def ensure_native_fmu(path: Path | None = None) -> Path:
    """The path of an up-to-date native FMU (default ``default_native_fmu_path()``),
    built if missing, older than its sources or without a binary for one of
    :func:`default_platforms` (a cross compiler installed since)."""
    path = default_native_fmu_path() if path is None else Path(path)
    if path.is_file():
        newest = max(f.stat().st_mtime for f in native_source_files() if f.is_file())
        if path.stat().st_mtime >= newest and set(default_platforms()) <= set(
                fmu_platforms(path)):  # fmt: skip
            return path
    return build_native_fmu(path)


def default_platforms() -> tuple[str, ...]:
    """The platforms a native FMU is built for by default: this host's, then every other
    one a cross compiler is found for (``fmu.compiler.available_platforms``)."""
    host = host_platform()
    return (host, *(p for p in available_platforms() if p != host))


def missing_platforms() -> dict[str, str]:
    """The platforms with a known cross compiler (``fmu.compiler.PLATFORMS``) that
    :func:`default_platforms` leaves out, each with the one-line reason (what to install)."""
    from fmu.compiler import PLATFORMS, CompilerNotFoundError

    out = {}
    for name in (n for n, p in PLATFORMS.items() if p.cross and n != host_platform()):
        try:
            platform_compiler(name)
        except CompilerNotFoundError as exc:
            out[name] = str(exc)
    return out


def check_platforms(platforms: Sequence[str]) -> tuple[str, ...]:
    """``platforms`` without repeats, in order, each known and compilable here: raises
    ``ValueError`` for an empty list or an unknown name and
    ``fmu.compiler.CompilerNotFoundError`` for a platform without a compiler."""
    chosen = tuple(dict.fromkeys(platforms))
    if not chosen:
        raise ValueError("no platform given")
    for name in chosen:
        platform_compiler(name)
    return chosen


def fmu_platforms(path: Path) -> tuple[str, ...]:
    """The platforms the FMU at ``path`` carries a binary for (``binaries/<platform>/``)."""
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
    return tuple(sorted({n.split("/")[1] for n in names
                         if n.startswith("binaries/") and n.count("/") == 2}))  # fmt: skip


def interface_guid() -> str:
    """GUID of the native FMU: a hash of its interface (variables and plant defaults), so
    the binary and modelDescription.xml of one build always agree."""
    from fmu.hha_slave import VARIABLES
    from hha_plant import ArmParams

    text = json.dumps(
        {"variables": [{k: getattr(v, k) for k in _GUID_FIELDS} for v in VARIABLES],
         "params": {f.name: getattr(ArmParams(), f.name) for f in fields(ArmParams) if f.init}},
        sort_keys=True,
    )  # fmt: skip
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, hashlib.sha256(text.encode()).hexdigest())) + "}"


def _c_double(value: float) -> str:
    text = repr(float(value))
    return text if any(ch in text for ch in ".en") else text + ".0"


def variables_header(prefix: str, source: str, identifier: str, guid: str, state_format: str,
                     variables: Sequence[Any], extra: Sequence[str] = ()) -> str:  # fmt: skip
    """The text of a generated model header for ``fmu/c/fmi2_slave.h``: the model
    identifier, GUID and state format, ``<prefix>_VR_<NAME>`` for every value reference and
    the variable table ``<prefix>_VARIABLES`` (value reference = position), then ``extra``
    lines. ``source`` names the Python table in the header's comment."""
    guard = f"{prefix}_MODEL_H" if prefix == "HHA" else f"{prefix}_VARIABLES_H"
    lines = [
        f"/* Generated by fmu/native.py from {source}.",
        " * Do not edit: run python -m fmu.native. The value reference of a variable is its",
        " * position in the table, as in the pythonfmu FMU. */",
        f"#ifndef {guard}", f"#define {guard}", "", '#include "fmi2_slave.h"', "",
        f'#define {prefix}_MODEL_IDENTIFIER "{identifier}"',
        f'#define {prefix}_GUID "{guid}"',
        f'#define {prefix}_STATE_FORMAT "{state_format}"',
        f"#define {prefix}_N_VARIABLES {len(variables)}",
        *(f"#define {prefix}_VR_{v.name.upper()} {vr}" for vr, v in enumerate(variables)),
        "", f"static const fmi2s_variable {prefix}_VARIABLES[{prefix}_N_VARIABLES] = {{",
    ]  # fmt: skip
    for v in variables:
        start = 0.0 if v.start is None or isinstance(v.start, str) else float(v.start)
        lines.append(
            f'    {{"{v.name}", FMI2S_{v.kind.upper()}, \'{v.type_name[0]}\', "{v.unit or ""}", '
            f"{_c_double(start)}}},"
        )
    return "\n".join([*lines, "};", *extra, "", "#endif", ""])


def model_header() -> str:
    """The text of ``fmu/c/hha_model.h``."""
    from fmu.hha_slave import DEFAULT_SUBSTEPS, MAX_SUBSTEPS, VARIABLES
    from hha_plant import ArmParams

    p = ArmParams()
    extra = ["", f"#define HHA_DEFAULT_SUBSTEPS {DEFAULT_SUBSTEPS}",
             f"#define HHA_MAX_SUBSTEPS {MAX_SUBSTEPS}",
             f"#define HHA_N_REAL {sum(v.type_name == 'Real' for v in VARIABLES)}", "",
             "/* hha_plant.ArmParams() defaults: m, kg, kg/m, rad, m/s^2, kg m^2 */"]  # fmt: skip
    extra += [f"#define HHA_P_{n.upper()} {_c_double(getattr(p, n))}" for n in _PARAM_FIELDS]
    for j, (lo, hi) in enumerate(p.stroke_ranges, start=1):
        extra.append(f"#define HHA_P_Q{j}_LO {_c_double(lo)}")
        extra.append(f"#define HHA_P_Q{j}_HI {_c_double(hi)}")
    return variables_header("HHA", "fmu/hha_slave.py (VARIABLES) and hha_plant.ArmParams",
                            NATIVE_MODEL_IDENTIFIER, interface_guid(), NATIVE_STATE_FORMAT,
                            VARIABLES, extra)  # fmt: skip


def native_model_description(guid: str, floor: bool = False) -> bytes:
    """modelDescription.xml of the native FMU (the pythonfmu FMU's variables and
    attributes, completed by ``fmu.model_description``); ``floor``: of the floor FMU."""
    from fmu.hha_slave import FMI_ATTRIBUTES, HHA, VARIABLES

    info = {"modelName": "HHA", "description": HHA.description}
    if floor:
        info = {"modelName": FLOOR_MODEL_IDENTIFIER, "description": "The native FMU's FMI "
                "plumbing and variables on an empty plant (no work per step): the floor of "
                "hha bench"}  # fmt: skip
    return model_description_xml(
        HHA, FLOOR_MODEL_IDENTIFIER if floor else NATIVE_MODEL_IDENTIFIER, guid,
        [FLOOR_SOURCE, FMI_SOURCE, SLAVE_SOURCE] if floor else [*PLANT_C_SOURCES, FMI_SOURCE,
                                                                SLAVE_SOURCE],
        VARIABLES, lambda var: FMI_ATTRIBUTES[var.kind], variable_step=True, **info,
    )  # fmt: skip


def model_description_xml(slave: Any, identifier: str, guid: str, sources: Sequence[str],
                          variables: Sequence[Any], attributes: Any, variable_step: bool,
                          **info: str) -> bytes:  # fmt: skip
    """modelDescription.xml of a native FMU: ``slave``'s (the pythonfmu slave class)
    author, license, description and default experiment, ``variables`` with their
    ``attributes(var) -> (causality, variability, initial)``, ``sources`` as its
    SourceFiles, completed by ``fmu.model_description`` (units, bounds, structure).
    ``info`` overrides attributes of the root (modelName, description)."""
    from fmu.build import project_version
    from fmu.model_description import complete_model_description

    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": identifier, "guid": guid,
        "generationTool": "hha-cosim fmu.native", "variableNamingConvention": "structured",
        "description": slave.description, "author": slave.author, "license": slave.license,
    })  # fmt: skip
    for key, value in info.items():
        root.set(key, value)
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": identifier, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": str(variable_step).lower(),
        "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
    })  # fmt: skip
    files = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", name=name)
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusWarning", "fmi2Warning"), ("logStatusDiscard", "fmi2Discard"),
                       ("logStatusError", "fmi2Error"), ("logStatusFatal", "fmi2Fatal")):
        ET.SubElement(categories, "Category", name=name,
                      description=f"Log messages with {text} status.")  # fmt: skip
    ET.SubElement(categories, "Category", name="logAll", description="Log all messages.")
    de = slave.default_experiment
    ET.SubElement(root, "DefaultExperiment", startTime=repr(de.start_time),
                  stopTime=repr(de.stop_time), stepSize=repr(de.step_size))  # fmt: skip
    elements = ET.SubElement(root, "ModelVariables")
    for vr, var in enumerate(variables):
        causality, variability, initial = attributes(var)
        attrib = {"name": var.name, "valueReference": str(vr), "description": var.description,
                  "causality": causality, "variability": variability}  # fmt: skip
        if initial is not None:
            attrib["initial"] = initial
        ET.SubElement(ET.SubElement(elements, "ScalarVariable", attrib), var.type_name)
    ET.SubElement(root, "ModelStructure")
    return complete_model_description(ET.tostring(root), variables, guid=guid,
                                      version=project_version())  # fmt: skip


def binary_path(identifier: str, platform: str) -> str:
    """Where an FMU keeps its binary for ``platform``: ``binaries/win64/<id>.dll``, ..."""
    return f"binaries/{platform}/{identifier}{platform_spec(platform).suffix}"


def fmi_headers_dir() -> Path:
    """fmpy's FMI 2.0 headers (the ``c-code`` folder of the installed fmpy)."""
    import fmpy

    path = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (path / "fmi2Functions.h").is_file():
        raise FileNotFoundError(f"fmpy at {path.parent} ships no FMI 2.0 headers (c-code/)")
    return path


def package_native_fmu(dest: Path, identifier: str, sources: Mapping[str, bytes],
                       compiled: Sequence[str], model_description: bytes,
                       platforms: Sequence[str] | None = None,
                       sanitize: bool = False) -> Path:  # fmt: skip
    """Write a native FMU at ``dest`` (must end in ``.fmu``): ``sources`` (file name: text)
    into ``sources/``, the C files named in ``compiled`` compiled against them and fmpy's
    FMI headers into ``binaries/<platform>/<identifier>.<so|dll|dylib>`` for each of
    ``platforms`` (default :func:`default_platforms`; with ``sanitize``, a test build with
    ``fmu.compiler.SANITIZE_FLAGS``: the host's platform only), ``model_description`` and the
    documentation. Raises ``ValueError`` (bad path or platform) and
    ``fmu.compiler.CompilerNotFoundError`` (one line: what to install) when a platform has
    no compiler; nothing is written then."""
    from fmu.build import PACKAGE_DIR, write_zip

    dest = Path(dest)
    if dest.suffix != ".fmu":
        raise ValueError(f"dest must be a path ending in .fmu, got {str(dest)!r}")
    if platforms is None:
        platforms = [host_platform()] if sanitize else default_platforms()
    chosen = check_platforms(platforms)
    dest.parent.mkdir(parents=True, exist_ok=True)
    entries = {f"sources/{name}": content for name, content in sources.items()}
    with tempfile.TemporaryDirectory(prefix="hha_native_build_") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, content in sources.items():
            (src / name).write_bytes(content)
        for platform in chosen:
            binary = binary_path(identifier, platform)
            library = compile_for_platform([src / n for n in compiled], Path(tmp) / binary,
                                           [src, fmi_headers_dir()], platform,
                                           sanitize)  # fmt: skip
            entries[binary] = library.read_bytes()
    entries["modelDescription.xml"] = model_description
    entries["documentation/README.md"] = (PACKAGE_DIR / "README.md").read_bytes()
    write_zip(entries, dest)
    return dest


def build_native_fmu(dest: Path, floor: bool = False, platforms: Sequence[str] | None = None,
                     sanitize: bool = False) -> Path:  # fmt: skip
    """Compile and package the native FMU at ``dest`` (must end in ``.fmu``) for
    ``platforms`` (default :func:`default_platforms`); ``floor``: the floor FMU
    ``HHA_native_floor`` instead (``fmu/c/hha_floor_step.c`` in place of the plant);
    ``sanitize``: the test build with the sanitizers (:func:`package_native_fmu`).
    Raises ``fmu.compiler.CompilerNotFoundError`` (one line: what to install) without a
    C compiler."""
    plant = [FLOOR_SOURCE] if floor else list(PLANT_C_SOURCES)
    sources = {name: (PLANT_C_DIR / name).read_bytes()
               for name in [*PLANT_C_SOURCES, *PLANT_C_HEADERS] if name not in (
                   PLANT_C_SOURCES if floor else ())}  # fmt: skip
    for name in [*([FLOOR_SOURCE] if floor else []), FMI_SOURCE, *SLAVE_FILES,
                 MODEL_HEADER.name]:  # fmt: skip
        sources[name] = (_NATIVE_DIR / name).read_bytes()
    identifier = FLOOR_MODEL_IDENTIFIER if floor else NATIVE_MODEL_IDENTIFIER
    description = native_model_description(interface_guid(), floor)
    return package_native_fmu(dest, identifier, sources, [*plant, FMI_SOURCE, SLAVE_SOURCE],
                              description, platforms, sanitize)  # fmt: skip


@dataclass(frozen=True)
class NativeFmu:
    """One native FMU this project builds."""

    identifier: str
    """Its model identifier (and file stem)."""
    role: str
    """``plant`` (inputs tau1..3 in N, outputs q1..3 in m, dq1..3 in m/s), ``floor`` (the
    same interface on an empty plant), ``controller`` (inputs q, dq; outputs tau) or
    ``demo-plant`` (the plant's interface on three mass-damper joints)."""
    build: Callable[..., Path]
    """``build(dest, platforms=None)`` writes it at ``dest`` and returns the path."""


#: Every native FMU, each built through :func:`package_native_fmu`.
def _twin_builder(name: str) -> Callable[..., Path]:
    """``build(dest, platforms=None)`` of the native twin ``name`` (``fmu.native_twins``)."""

    def build(dest: Path, platforms: Sequence[str] | None = None) -> Path:
        from fmu.native_twins import TWINS, build_twin_fmu

        return build_twin_fmu(TWINS[name], dest, platforms)

    return build


NATIVE_FMUS: tuple[NativeFmu, ...] = (
    NativeFmu(NATIVE_MODEL_IDENTIFIER, "plant", build_native_fmu),
    NativeFmu(FLOOR_MODEL_IDENTIFIER, "floor", partial(build_native_fmu, floor=True)),
    NativeFmu("HHAController_native", "controller", _twin_builder("controller")),
    NativeFmu("MassDamper3_native", "demo-plant", _twin_builder("demo-plant")),
)


def generated_headers() -> dict[Path, str]:
    """Every generated C header of the native FMUs and its text."""
    from fmu.native_twins import generated_headers as twin_headers

    return {MODEL_HEADER: model_header(), **twin_headers()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Generate the native FMUs' C headers (fmu/c/hha_model.h and the twins' "
        "variables headers)")  # fmt: skip
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    stale = 0
    for path, text in generated_headers().items():
        current = path.read_text() if path.exists() else ""
        if current == text:
            print(f"{path.name} is up to date")
        elif args.check:
            stale = 1
            sys.stdout.writelines(difflib.unified_diff(current.splitlines(True),
                                  text.splitlines(True), "committed", "generated"))  # fmt: skip
        else:
            path.write_text(text)
            print(f"wrote {path}")
    return stale


if __name__ == "__main__":
    raise SystemExit(main())
