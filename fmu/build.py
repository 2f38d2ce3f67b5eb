"""Building ``HHA.fmu`` (FMI 2.0 co-simulation) with pythonfmu, reproducibly.

``build_fmu(dest)`` always builds; ``ensure_fmu(path)`` builds only when the FMU is
missing or older than its sources (``fmu/*.py``, ``fmu/README.md``, ``hha_plant/*.py``).

Steps: compile the plant's C step (``hha_plant/c``) for this platform into
``resources/binaries/<platform>/`` (the slave calls it through ctypes; without a C
compiler the FMU is built without it, runs the pure-Python plant, and a
``CoreWarning`` says so), stage the slave script (``fmu/hha_slave.py``) and the project
modules its imports reach (``runtime_modules``: ``fmu/table_slave.py`` and the plant
modules of ``hha_plant``; CLI and plotting modules stay out) in a temporary directory,
let pythonfmu's ``FmuBuilder`` package them (it adds its own Python sources and the FMI
shared libraries), put the Python code under names of its own (``private_names``: the
FMU then runs only what it carries, next to any other FMU in one process), complete the
modelDescription.xml (``fmu.model_description``), and write the final zip with sorted
entries, fixed timestamps and a GUID derived from the content, so the same sources
always give the same bytes. The file is written to a
temporary name and renamed, so a reader never sees half an FMU.
"""

from __future__ import annotations

import ast
import hashlib
import os
import re
import shutil
import sys
import tempfile
import uuid
import warnings
import zipfile
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

#: Model identifier (and file stem) of the FMU.
MODEL_IDENTIFIER = "HHA"

PACKAGE_DIR = Path(__file__).resolve().parent
_PLANT_DIR = PACKAGE_DIR.parent / "hha_plant"
_SLAVE_SCRIPT = PACKAGE_DIR / "hha_slave.py"
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # earliest zip timestamp: no build time in the file
_GUID_NAMESPACE = uuid.UUID("6f1d3a52-1f7e-5c1a-9a59-3e2f1c0b8d47")


def project_root() -> Path:
    """The source checkout containing ``fmu/`` if there is one, else the working directory."""
    root = PACKAGE_DIR.parent
    return root if (root / "pyproject.toml").is_file() else Path.cwd()


def default_fmu_path() -> Path:
    """``build/HHA.fmu`` under ``project_root()``."""
    return project_root() / "build" / f"{MODEL_IDENTIFIER}.fmu"


class CoreWarning(UserWarning):
    """The FMU was built without the compiled plant step (it runs the Python plant)."""


def source_files() -> list[Path]:
    """The files the FMU is built from; a newer one makes ``ensure_fmu`` rebuild."""
    files = sorted(PACKAGE_DIR.glob("*.py")) + sorted(_PLANT_DIR.glob("*.py"))
    files += sorted((_PLANT_DIR / "c").glob("*.[ch]")) + sorted((PACKAGE_DIR / "c").glob("*.[ch]"))
    readme = PACKAGE_DIR / "README.md"
    return [*files, readme] if readme.is_file() else files


def ensure_fmu(path: Path | None = None) -> Path:
    """Return the path of an up-to-date FMU, building it if missing or older than its
    sources. ``path`` defaults to ``default_fmu_path()``."""
    path = default_fmu_path() if path is None else Path(path)
    if path.is_file():
        newest = max(f.stat().st_mtime for f in source_files())
        if path.stat().st_mtime >= newest:
            return path
    return build_fmu(path)


def _stage_core(stage: Path, with_core: bool) -> Path | None:
    """Compile the plant step into ``stage/binaries/<platform>/``; the folder, or None
    (with a ``CoreWarning``) when there is no compiler or it is not wanted."""
    from fmu.compiler import CompilerNotFoundError, build_core_library
    from hha_plant.native_core import library_name, platform_tag

    if not with_core:
        return None
    folder = stage / "binaries"
    try:
        build_core_library(folder / platform_tag() / library_name())
    except CompilerNotFoundError as exc:
        warnings.warn(CoreWarning(f"{exc}; building {MODEL_IDENTIFIER}.fmu with the "
                                  "pure-Python plant only"), stacklevel=3)  # fmt: skip
        return None
    return folder


def build_fmu(dest: Path, with_core: bool = True) -> Path:
    """Build the plant FMU to ``dest`` (a ``.fmu`` file path; parent directories are
    created). ``with_core``: carry the compiled plant step for this platform (if a C
    compiler is found; otherwise a ``CoreWarning``). Returns ``dest``. Raises
    ``ValueError`` if ``dest`` does not end in ``.fmu``.
    """
    from fmu.hha_slave import VARIABLES

    with tempfile.TemporaryDirectory(prefix="hha_core_build_") as tmp:
        core = _stage_core(Path(tmp), with_core)
        return build_python_fmu(
            _SLAVE_SCRIPT, VARIABLES, runtime_modules(_SLAVE_SCRIPT), Path(dest),
            canHandleVariableCommunicationStepSize=True,
            resource_folders=[core] if core else [],
        )  # fmt: skip


def build_python_fmu(
    script: Path,
    variables: Sequence[Any],
    packages: dict[str, list[Path]],
    dest: Path,
    canHandleVariableCommunicationStepSize: bool,
    resource_folders: Sequence[Path] = (),
) -> Path:
    """Package the pythonfmu slave ``script`` with the project ``packages`` (name -> the
    module files to bundle under ``resources/<name>/``) as an FMI 2.0 co-simulation FMU
    at ``dest``; ``variables`` is the slave's variable table (completes the
    modelDescription.xml); each of ``resource_folders`` is copied whole into
    ``resources/``. Reproducible: sorted entries, fixed timestamps, content GUID.
    """
    from pythonfmu import FmuBuilder

    dest = Path(dest)
    if dest.suffix != ".fmu":
        raise ValueError(f"dest must be a path ending in .fmu, got {str(dest)!r}")
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="hha_fmu_build_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        staged_script = stage / script.name
        shutil.copy2(script, staged_script)
        project_files = []
        for name, sources in sorted(packages.items()):
            folder = stage / name
            folder.mkdir()
            for source in sources:  # subpackages keep their folders
                target = folder / source.relative_to(PACKAGE_DIR.parent / name)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(source, target)
            project_files.append(folder)
        project_files += list(resource_folders)
        documentation = Path(tmp) / "documentation"
        documentation.mkdir()
        if (PACKAGE_DIR / "README.md").is_file():
            shutil.copy2(PACKAGE_DIR / "README.md", documentation / "README.md")
        raw = Path(tmp) / "raw.fmu"
        try:
            FmuBuilder.build_FMU(
                staged_script, dest=raw, project_files=project_files,
                documentation_folder=documentation, needsExecutionTool=True,
                canGetAndSetFMUstate=True, canSerializeFMUstate=True,
                canHandleVariableCommunicationStepSize=canHandleVariableCommunicationStepSize,
                canInterpolateInputs=False, canBeInstantiatedOnlyOncePerProcess=False,
            )  # fmt: skip
        finally:
            _forget_staged_modules(stage)
        _finalize(raw, variables, dest, script.stem, [*packages, "pythonfmu"])
    return dest


def _finalize(raw: Path, variables: Sequence[Any], dest: Path, script: str,
              bundled: Sequence[str]) -> None:  # fmt: skip
    """Complete pythonfmu's FMU ``raw`` (modelDescription.xml, content GUID, the modules
    under a name of their own, ``private_names``) into ``dest``."""
    from fmu.model_description import complete_model_description

    with zipfile.ZipFile(raw) as zf:
        entries = {name: zf.read(name) for name in zf.namelist() if not name.endswith("/")}
    entries = private_names(entries, script, bundled)
    xml_name = "modelDescription.xml"
    placeholder = "{00000000-0000-0000-0000-000000000000}"
    draft = complete_model_description(
        entries[xml_name], variables, guid=placeholder, version=project_version(),
        generation_date=_generation_date(),
    )  # fmt: skip
    digest = hashlib.sha256()
    for name in sorted(entries):
        content = draft if name == xml_name else entries[name]
        digest.update(name.encode() + b"\0" + hashlib.sha256(content).digest())
    guid = "{" + str(uuid.uuid5(_GUID_NAMESPACE, digest.hexdigest())) + "}"
    entries[xml_name] = draft.replace(placeholder.encode(), guid.encode())
    write_zip(entries, dest)


def private_names(
    entries: dict[str, bytes], script: str, bundled: Sequence[str]
) -> dict[str, bytes]:
    """The FMU's ``entries`` (zip name -> bytes) with its Python code under names no other
    FMU (nor this project's installation) uses, so that any number of FMUs load in one
    Python process in any order, each running the modules it carries.

    pythonfmu imports the slave module ``resources/<script>.py`` by its name
    (``resources/slavemodule.txt``) with ``resources`` at the front of ``sys.path``, and
    Python keeps one module per name per process: two FMUs carrying ``hha_plant`` would
    share the first one imported. So the slave module becomes ``<script>_<digest>`` and
    the ``bundled`` packages (the project's and pythonfmu) move into the package
    ``<script>_<digest>_modules``, every absolute import of them rewritten to it (relative
    imports stay); ``digest`` hashes the code, so two builds of different code differ too.
    """
    digest = hashlib.sha256()
    for name in sorted(entries):
        if name.endswith(".py") and name.startswith("resources/"):
            digest.update(name.encode() + b"\0" + hashlib.sha256(entries[name]).digest())
    module = f"{script}_{digest.hexdigest()[:12]}"
    package = f"{module}_modules"
    tops = set(bundled)
    out: dict[str, bytes] = {}
    for name, data in entries.items():
        parts = name.split("/")
        if name == f"resources/{script}.py":
            name = f"resources/{module}.py"
        elif name == "resources/slavemodule.txt":
            data = module.encode()
        elif len(parts) > 2 and parts[0] == "resources" and parts[1] in tops:
            name = "/".join(["resources", package, *parts[1:]])
        if name.endswith(".py") and name.startswith("resources/"):
            data = rewrite_imports(data, tops, package, name)
        out[name] = data
    out[f"resources/{package}/__init__.py"] = (
        b'"""The modules of one FMU, under a name of its own (fmu.build.private_names)."""\n'
    )
    return out


def rewrite_imports(source: bytes, tops: set[str], package: str, name: str = "?") -> bytes:
    """``source`` with each ``from <top>... import`` of a package in ``tops`` turned into
    ``from <package>.<top>... import``, nothing else changed. Raises ValueError for a
    plain ``import <top>`` (it binds the top-level name; use a from-import)."""
    lines = source.decode("utf-8").splitlines(keepends=True)
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import) and any(a.name.split(".")[0] in tops for a in node.names):
            raise ValueError(f"{name}:{node.lineno}: 'import {node.names[0].name}' of a bundled "
                             "package: write 'from ... import ...'")  # fmt: skip
        if not (isinstance(node, ast.ImportFrom) and node.level == 0 and node.module):
            continue
        if node.module.split(".")[0] not in tops:
            continue
        i, col = node.lineno - 1, node.col_offset
        line = lines[i]
        head = re.match(r"from\s+", line[col:])
        if head is None or not line[col + head.end():].startswith(node.module):
            raise ValueError(f"{name}:{node.lineno}: cannot rewrite this import")
        at = col + head.end()
        lines[i] = f"{line[:at]}{package}.{line[at:]}"
    return "".join(lines).encode("utf-8")


def _forget_staged_modules(stage: Path) -> None:
    """Undo pythonfmu's import side effects: its ``sys.path`` entry for the stage and the
    module objects it imported from there (so a later in-process FMU load is clean)."""
    stage_str = str(stage)
    sys.path[:] = [p for p in sys.path if p != stage_str]
    for name, module in list(sys.modules.items()):
        file = getattr(module, "__file__", None) or ""
        if file.startswith(stage_str):
            del sys.modules[name]


def project_version() -> str | None:
    try:
        from importlib.metadata import PackageNotFoundError, version
    except ImportError:  # pragma: no cover - always there on Python >= 3.8
        return None
    try:
        return version("hha-cosim")
    except PackageNotFoundError:
        return None


def _generation_date() -> str | None:
    """``SOURCE_DATE_EPOCH`` (reproducible-builds convention) as ISO 8601, else None."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if not epoch:
        return None
    return datetime.fromtimestamp(int(epoch), tz=UTC).strftime("%Y-%m-%dT%H:%M:%SZ")


def write_zip(entries: dict[str, bytes], dest: Path) -> None:
    """Write ``entries`` (name -> bytes) as a reproducible zip (sorted names, fixed date,
    mode 644) to ``dest``, atomically through a temporary file beside it."""
    tmp = dest.with_name(f".{dest.name}.{os.getpid()}.tmp")
    try:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name in sorted(entries):
                info = zipfile.ZipInfo(name, date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, entries[name])
        os.replace(tmp, dest)
    finally:
        tmp.unlink(missing_ok=True)


# ------------------------------------------------- the controller FMU and the demo plant

#: Model identifier (and file stem) of the controller FMU.
CONTROLLER_IDENTIFIER = "HHAController"
#: Model identifier (and file stem) of the demo plant FMU.
DEMO_PLANT_IDENTIFIER = "MassDamper3"
_PROJECT_PACKAGES = ("fmu", "hha_ctrl", "hha_plant", "hha_vocabulary")
_CONTROLLER_SCRIPT = PACKAGE_DIR / "controller_slave.py"
_DEMO_PLANT_SCRIPT = PACKAGE_DIR / "demo_plant_slave.py"


def runtime_modules(script: Path) -> dict[str, list[Path]]:
    """The project modules (of ``fmu``, ``hha_ctrl``, ``hha_plant``, ``hha_vocabulary``,
    subpackages included) that ``script``'s imports reach, transitively and with each
    package's ``__init__.py``: top-level package name -> sorted files. What an FMU built
    from ``script`` must carry."""
    root = PACKAGE_DIR.parent
    reached: set[Path] = set()
    todo = [Path(script)]
    while todo:
        path = todo.pop()
        if path in reached:
            continue
        reached.add(path)
        package = _package_of(path, root)
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            for parts in _project_imports(node, package):
                todo += _module_files(root, parts)
    out: dict[str, list[Path]] = {}
    for path in reached - {Path(script)}:
        out.setdefault(path.relative_to(root).parts[0], []).append(path)
    return {name: sorted(files) for name, files in sorted(out.items())}


def _package_of(path: Path, root: Path) -> list[str] | None:
    """The dotted package (as parts) that the file ``path`` lies in, if a project one."""
    parts = list(path.parent.relative_to(root).parts) if path.is_relative_to(root) else []
    return parts if parts and parts[0] in _PROJECT_PACKAGES else None


def _module_files(root: Path, parts: list[str]) -> list[Path]:
    """The files importing the module ``parts`` loads: each package's ``__init__.py`` on the
    way, and the module's own file (``a/b.py`` or ``a/b/__init__.py``) where there is one."""
    files = [root.joinpath(*parts[:n], "__init__.py") for n in range(1, len(parts) + 1)]
    files.append(root.joinpath(*parts[:-1], f"{parts[-1]}.py"))
    return [f for f in files if f.is_file()]


def _project_imports(node: ast.AST, package: list[str] | None) -> list[list[str]]:
    """The modules (as dotted parts) of project packages an import may load; for ``from M
    import a`` both M and M.a (a may be a submodule)."""
    if isinstance(node, ast.Import):
        parts = [a.name.split(".") for a in node.names]
        return [p for p in parts if p[0] in _PROJECT_PACKAGES]
    if not isinstance(node, ast.ImportFrom):
        return []
    parts = (node.module or "").split(".") if node.module else []
    if node.level and package is not None:
        parts = [*package[: len(package) - node.level + 1], *parts]
    if not parts or parts[0] not in _PROJECT_PACKAGES:
        return []
    return [parts, *([*parts, a.name] for a in node.names)]


def default_controller_fmu_path() -> Path:
    """``build/HHAController.fmu`` under ``project_root()``."""
    return project_root() / "build" / f"{CONTROLLER_IDENTIFIER}.fmu"


def default_demo_plant_fmu_path() -> Path:
    """``build/MassDamper3.fmu`` under ``project_root()``."""
    return project_root() / "build" / f"{DEMO_PLANT_IDENTIFIER}.fmu"


def build_controller_fmu(dest: Path) -> Path:
    """Build the controller FMU (``HHAController``) to ``dest`` (ends in ``.fmu``)."""
    from fmu.controller_slave import VARIABLES

    return build_python_fmu(
        _CONTROLLER_SCRIPT, VARIABLES, runtime_modules(_CONTROLLER_SCRIPT), Path(dest),
        canHandleVariableCommunicationStepSize=False,
    )  # fmt: skip


def build_demo_plant_fmu(dest: Path) -> Path:
    """Build the demo plant FMU (``MassDamper3``) to ``dest`` (ends in ``.fmu``)."""
    from fmu.demo_plant_slave import VARIABLES

    return build_python_fmu(
        _DEMO_PLANT_SCRIPT, VARIABLES, runtime_modules(_DEMO_PLANT_SCRIPT), Path(dest),
        canHandleVariableCommunicationStepSize=True,
    )  # fmt: skip


def _ensure(path: Path, script: Path, builder: Any) -> Path:
    sources = [script, *(f for files in runtime_modules(script).values() for f in files),
               PACKAGE_DIR / "build.py", PACKAGE_DIR / "model_description.py"]  # fmt: skip
    if path.is_file() and path.stat().st_mtime >= max(f.stat().st_mtime for f in sources):
        return path
    return builder(path)


def ensure_controller_fmu(path: Path | None = None) -> Path:
    """An up-to-date controller FMU at ``path`` (default ``build/HHAController.fmu``),
    built when missing or older than the files it is made from."""
    path = default_controller_fmu_path() if path is None else Path(path)
    return _ensure(path, _CONTROLLER_SCRIPT, build_controller_fmu)


def ensure_demo_plant_fmu(path: Path | None = None) -> Path:
    """An up-to-date demo plant FMU at ``path`` (default ``build/MassDamper3.fmu``)."""
    path = default_demo_plant_fmu_path() if path is None else Path(path)
    return _ensure(path, _DEMO_PLANT_SCRIPT, build_demo_plant_fmu)
