"""The one place that decides which FMU file a command uses.

``resolve_fmu(choice)``: ``"native"`` is the native plant FMU built from this checkout
(``build/HHA_native.fmu``, rebuilt by :func:`fmu.native.ensure_native_fmu` when missing
or older than its sources); ``"python"`` the pythonfmu plant FMU (``build/HHA.fmu``,
:func:`fmu.build.ensure_fmu`); anything else is the path of an FMU file with the plant's
interface, which must exist. ``None`` is the fastest one available (:func:`default_choice`):
the native FMU when it can be built here (a C compiler) or is already built, else the
pythonfmu one. :func:`describe_fmu` says in one line which FMU a run uses; every command
prints it. Only the command line (``hha_cli``) calls these: the experiments take the FMU
path as an argument and never build one.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

from hha_plant.validators import ParameterError

#: Named FMU choices: "native" (HHA_native, C) and "python" (HHA, pythonfmu).
FMU_CHOICES: tuple[str, ...] = ("native", "python")
#: None: the fastest available (see ``default_choice``).
DEFAULT_FMU: str | None = None


def default_choice() -> str:
    """``"native"`` if the native FMU is built or a C compiler can build it, else
    ``"python"``: the fastest FMU available here."""
    from fmu.compiler import CompilerNotFoundError, find_compiler
    from fmu.native import default_native_fmu_path

    if default_native_fmu_path().is_file():
        return "native"
    try:
        find_compiler()
    except CompilerNotFoundError:
        return "python"
    return "native"


def resolve_fmu(choice: str | Path | None = DEFAULT_FMU) -> Path:
    """The FMU file for ``choice`` (a name of :data:`FMU_CHOICES`, a path, or None for the
    fastest available); raises :class:`hha_plant.ParameterError` (field ``fmu``) for a
    missing file or a native FMU that cannot be built here."""
    if choice is None:
        choice = default_choice()
    if choice == "python":
        from fmu.build import ensure_fmu

        return Path(ensure_fmu())
    if choice == "native":
        from fmu.compiler import CompileError, CompilerNotFoundError
        from fmu.native import ensure_native_fmu

        try:
            return Path(ensure_native_fmu())
        except (CompilerNotFoundError, CompileError) as exc:
            raise ParameterError("fmu", f"--fmu native: {exc}") from exc
    path = Path(choice)
    if not path.is_file():
        raise ParameterError(
            "fmu", f"no FMU file at {path} (give a .fmu file or one of {FMU_CHOICES})"
        )
    return path


def describe_fmu(path: Path | str, with_path: bool = True) -> str:
    """One line naming the FMU at ``path``: model identifier, kind, which plant step runs
    in it, and (``with_path``) the file, e.g. ``HHA_native (native C plant) at
    build/HHA_native.fmu``."""
    from hha_plant.native_core import library_name, platform_tag

    path = Path(path)
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            xml = zf.read("modelDescription.xml").decode("utf-8", "replace")
    except (OSError, KeyError, zipfile.BadZipFile):
        return f"{path} (not readable as an FMU)"
    identifier = _attribute(xml, "modelIdentifier") or "?"
    if "resources/slavemodule.txt" in names:
        core = f"resources/binaries/{platform_tag()}/{library_name()}" in names
        kind = f"pythonfmu, plant core {'c' if core else 'python'}"
    elif _attribute(xml, "needsExecutionTool") == "false":
        kind = "native C plant" if identifier.startswith("HHA_native") else "native"
    else:
        kind = "FMU"
    return f"{identifier} ({kind})" + (f" at {path}" if with_path else "")


def _attribute(xml: str, name: str) -> str | None:
    key = f'{name}="'
    start = xml.find(key)
    if start < 0:
        return None
    start += len(key)
    return xml[start:xml.find('"', start)]
