"""The one place that decides which FMU file a command uses.

``resolve_fmu(choice)``: ``None`` or ``"python"`` is the pythonfmu plant FMU built from
this checkout (``build/HHA.fmu``, rebuilt by :func:`fmu.build.ensure_fmu` when missing or
older than its sources); anything else is the path of an FMU file, which must exist.
Only the command line (``hha_cli`` and each package's ``commands``) and the dashboard's
command call it: the experiments take the FMU path as an argument and never build one.
"""

from __future__ import annotations

from pathlib import Path

from hha_plant.validators import ParameterError

#: Named FMU choices ("python": the pythonfmu build of this checkout).
FMU_CHOICES: tuple[str, ...] = ("python",)
DEFAULT_FMU = "python"


def resolve_fmu(choice: str | Path | None = None) -> Path:
    """The FMU file for ``choice`` (a name of :data:`FMU_CHOICES`, a path, or None for
    :data:`DEFAULT_FMU`); raises :class:`hha_plant.ParameterError` for a missing file."""
    if choice is None or (isinstance(choice, str) and choice in FMU_CHOICES):
        from fmu.build import ensure_fmu

        return Path(ensure_fmu())
    path = Path(choice)
    if not path.is_file():
        raise ParameterError(
            "fmu", f"no FMU file at {path} (give a .fmu file or one of {FMU_CHOICES})"
        )
    return path


def fmu_argument(text: str) -> str:
    """``argparse`` type of ``--fmu``: a name of :data:`FMU_CHOICES` or an existing file
    (refused while parsing, with a one-line reason)."""
    import argparse

    if text in FMU_CHOICES:
        return text
    path = Path(text)
    if not text.strip() or not path.is_file():
        raise argparse.ArgumentTypeError(
            f"no FMU file at {text!r} (give a .fmu file or one of {', '.join(FMU_CHOICES)})"
        )
    return text
