"""The native C twins of the pythonfmu table slaves: ``MassDamper3_native.fmu`` (the demo
plant, ``fmu/demo_plant_slave.py``) and ``HHAController_native.fmu`` (the controllers,
``fmu/controller_slave.py``).

Each is a model file in ``fmu/c`` on the FMI 2.0 layer ``fmu/c/fmi2_slave.c``, with its
variables in a header generated from the Python slave's ``VARIABLES`` table
(``python -m fmu.native`` writes every generated header, ``--check`` compares; a test
regenerates them byte for byte). The variables, value references, units, start values,
modelDescription.xml attributes and messages are those of the pythonfmu FMU; only the
model identifier (``<name>_native``), ``needsExecutionTool="false"`` and the GUID differ.
Both are built by ``fmu.native.package_native_fmu``, the one function that compiles a
native FMU's sources into ``binaries/<platform>/``.
"""

from __future__ import annotations

import hashlib
import json
import uuid
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

_NATIVE_DIR = Path(__file__).resolve().parent / "c"
_GUID_NAMESPACE = uuid.UUID("5b0e6f1a-2f7e-5c3d-8a41-9d2c7e1b4f60")


@dataclass(frozen=True)
class Twin:
    """One native twin of a pythonfmu table slave."""

    identifier: str
    """Model identifier and file stem of the native FMU."""
    module: str
    """The Python slave's module (its ``VARIABLES`` and slave class)."""
    slave_class: str
    """Name of the slave class in ``module`` (author, license, description, experiment)."""
    prefix: str
    """Prefix of the generated C names (``<prefix>_VR_...``)."""
    header: str
    """Generated variables header in ``fmu/c``."""
    model_source: str
    """The model's C file in ``fmu/c``."""
    state_format: str
    """Tag of the serialized FMU state."""
    variable_step: bool
    """``canHandleVariableCommunicationStepSize`` (as the pythonfmu FMU)."""
    extra_sources: tuple[tuple[Path, str], ...] = ()
    """Further (folder, C or header file) the model needs, e.g. the control law's."""

    def variables(self) -> tuple[Any, ...]:
        """The Python slave's ``VARIABLES`` table."""
        import importlib

        return importlib.import_module(self.module).VARIABLES

    def slave(self) -> Any:
        """The Python slave class."""
        import importlib

        return getattr(importlib.import_module(self.module), self.slave_class)


DEMO_PLANT = Twin(
    "MassDamper3_native", "fmu.demo_plant_slave", "MassDamper3", "MD3", "mass_damper3_variables.h",
    "mass_damper3.c", "hha-mass-damper3-native-state/2", True,
)  # fmt: skip
def _law_sources() -> tuple[tuple[Path, str], ...]:
    """The control law in C (``hha_ctrl.native_law``): its C files and every header of its
    include folders, as (folder, name)."""
    from hha_ctrl.native_law import INCLUDE_DIRS, LAW_C_FILES

    headers = sorted({h for d in INCLUDE_DIRS for h in d.glob("*.h")})
    return tuple((f.parent, f.name) for f in (*LAW_C_FILES, *headers))


CONTROLLER = Twin(
    "HHAController_native", "fmu.controller_slave", "HHAController", "CTRL",
    "hha_controller_variables.h", "hha_controller_fmu.c", "hha-controller-native-state/2",
    False, _law_sources(),
)  # fmt: skip
TWINS: dict[str, Twin] = {"demo-plant": DEMO_PLANT, "controller": CONTROLLER}


def twin_guid(twin: Twin) -> str:
    """GUID of a native twin: a hash of its identifier and variable table."""
    table = {"identifier": twin.identifier, "variables": [asdict(v) for v in twin.variables()]}
    text = json.dumps(table, sort_keys=True)
    return "{" + str(uuid.uuid5(_GUID_NAMESPACE, hashlib.sha256(text.encode()).hexdigest())) + "}"


def twin_header(twin: Twin) -> str:
    """The text of the twin's generated variables header."""
    from fmu.native import variables_header

    return variables_header(twin.prefix, f"{twin.module.replace('.', '/')}.py (VARIABLES)",
                            twin.identifier, twin_guid(twin), twin.state_format,
                            twin.variables())  # fmt: skip


def generated_headers() -> dict[Path, str]:
    """Every twin's header path and its generated text."""
    return {_NATIVE_DIR / t.header: twin_header(t) for t in TWINS.values()}


def twin_source_files(twin: Twin) -> list[Path]:
    """The files the twin is built from; a newer one makes ``ensure_twin_fmu`` rebuild."""
    here = Path(__file__).resolve().parent
    files = [_NATIVE_DIR / n for n in ("fmi2_slave.c", "fmi2_slave.h", twin.model_source,
                                       twin.header)]  # fmt: skip
    files += [folder / name for folder, name in twin.extra_sources]
    files += [here / "native_twins.py", here / "native.py", here / "model_description.py",
              here / f"{twin.module.rsplit('.', 1)[1]}.py", here / "table_slave.py",
              here / "README.md"]  # fmt: skip
    return files


def default_twin_path(twin: Twin) -> Path:
    """``build/<identifier>.fmu`` under the project root."""
    from fmu.build import project_root

    return project_root() / "build" / f"{twin.identifier}.fmu"


def build_twin_fmu(twin: Twin, dest: Path, platforms: Sequence[str] | None = None,
                   sanitize: bool = False) -> Path:  # fmt: skip
    """Compile and package the native twin at ``dest`` (ends in ``.fmu``) for
    ``platforms`` (default ``fmu.native.default_platforms``; ``sanitize``: the test build
    with the sanitizers, ``fmu.native.package_native_fmu``); raises
    ``fmu.compiler.CompilerNotFoundError`` without a C compiler."""
    from fmu.native import SLAVE_FILES, SLAVE_SOURCE, model_description_xml, package_native_fmu

    sources = {name: (_NATIVE_DIR / name).read_bytes()
               for name in (*SLAVE_FILES, twin.model_source, twin.header)}  # fmt: skip
    sources.update({name: (folder / name).read_bytes() for folder, name in twin.extra_sources})
    compiled = [twin.model_source, SLAVE_SOURCE,
                *(name for _, name in twin.extra_sources if name.endswith(".c"))]  # fmt: skip
    slave = twin.slave()

    def attributes(var: Any) -> tuple[str, str, str | None]:
        causality, variability, initial = var.registration()
        return causality.name, variability.name, None if initial is None else initial.name

    xml = model_description_xml(slave, twin.identifier, twin_guid(twin), compiled,
                                twin.variables(), attributes, twin.variable_step,
                                modelName=slave.__name__)  # fmt: skip
    return package_native_fmu(dest, twin.identifier, sources, compiled, xml, platforms,
                              sanitize)  # fmt: skip


def ensure_twin_fmu(twin: Twin, path: Path | None = None) -> Path:
    """An up-to-date native twin at ``path`` (default ``default_twin_path``), built when
    missing or older than its sources."""
    path = default_twin_path(twin) if path is None else Path(path)
    if path.is_file():
        newest = max(f.stat().st_mtime for f in twin_source_files(twin) if f.is_file())
        if path.stat().st_mtime >= newest:
            return path
    return build_twin_fmu(twin, path)
