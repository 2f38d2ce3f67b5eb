"""Argument types of the ``hha`` command line: bad input is refused while parsing.

Each is an ``argparse`` ``type=`` callable that returns the converted value or raises
``argparse.ArgumentTypeError`` with a one-line reason; the command line prints it as
``hha SUBCOMMAND: error: argument --NAME: REASON`` and exits with status 2, before any
work starts. Output paths are checked up front too (the nearest existing folder must be
a writable folder), so a long run never ends in an unwritable file; missing folders on
the way are created when the file is written. Standard library only: ``hha --help``
stays fast.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import zipfile
from pathlib import Path


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def _at_least(value: float, text: str, low: float, strict: bool = False, unit: str = "") -> float:
    """``value`` (read from ``text``) when it is >= ``low`` (> with ``strict``), else a
    one-line refusal naming the bound and its unit."""
    if value < low or (strict and value == low):
        raise argparse.ArgumentTypeError(
            f"must be {'>' if strict else '>='} {low:g}{unit}, got {text!r}"
        )
    return value


def positive_float(text: str) -> float:
    """A finite number > 0."""
    return _at_least(_number(text), text, 0.0, strict=True)


def nonnegative_float(text: str) -> float:
    """A finite number >= 0."""
    return _at_least(_number(text), text, 0.0)


def positive_int(text: str) -> int:
    """An integer >= 1."""
    return int(_at_least(nonnegative_int(text), text, 1))


def pixel_ratio(text: str) -> float:
    """A number from 0.1 to 4 (canvas pixels per CSS pixel)."""
    value = _number(text)
    if not 0.1 <= value <= 4:
        raise argparse.ArgumentTypeError(f"must be a number from 0.1 to 4, got {text!r}")
    return value


def stroke_position(text: str) -> float:
    """A finite number >= 0 (a slip-tube position, m; its stroke is checked later)."""
    return _at_least(_number(text), text, 0.0, unit=" m")


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    return int(_at_least(value, text, 0))


def port(text: str) -> int:
    """A TCP port, an integer in [0, 65535] (0 = any free port)."""
    value = nonnegative_int(text)
    if value > 65535:
        raise argparse.ArgumentTypeError(f"must be in [0, 65535], got {text!r}")
    return value


def nonempty(text: str) -> str:
    """Any text but the empty one."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must not be empty")
    return text


def _existing(text: str, folder: bool) -> Path:
    """The path ``text`` when it is an existing folder (``folder``) or file, else a one-line
    refusal saying what it is instead."""
    path = Path(nonempty(text))
    if not (path.is_dir() if folder else path.is_file()):
        other = path.exists() if folder else path.is_dir()
        what = "does not exist"
        if other:
            what = "is a file, not a folder" if folder else "is a folder, not a file"
        raise argparse.ArgumentTypeError(f"{text!r} {what}")
    return path


def input_file(text: str) -> Path:
    """An existing file."""
    return _existing(text, folder=False)


def input_dir(text: str) -> Path:
    """An existing folder."""
    return _existing(text, folder=True)


def _check_writable_ancestor(path: Path, text: str) -> None:
    """The nearest existing folder of ``path`` takes a new file (tried: a temporary file
    made and removed there, so that a folder which only looks writable, like ``/proc``
    to root, is refused too)."""
    ancestor = path.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir() or not os.access(ancestor, os.W_OK | os.X_OK):
        raise argparse.ArgumentTypeError(
            f"cannot write {text!r}: {ancestor} is not a writable folder"
        )
    try:
        with tempfile.TemporaryFile(dir=ancestor):
            pass
    except OSError as exc:
        raise argparse.ArgumentTypeError(
            f"cannot write {text!r}: {ancestor} takes no new files ({exc.strerror})"
        ) from None


def output_file(text: str) -> Path:
    """A file path that can be written (an existing file is replaced)."""
    path = Path(nonempty(text))
    if path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a folder, not a file")
    _check_writable_ancestor(path, text)
    return path


def output_dir(text: str) -> Path:
    """A folder that exists and is writable, or can be created."""
    path = Path(nonempty(text))
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is a file, not a folder")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise argparse.ArgumentTypeError(f"cannot write into {text!r}")
        return path
    _check_writable_ancestor(path, text)
    return path


#: Named plant FMU choices of ``--fmu`` (:data:`fmu.select.FMU_CHOICES`; a test holds the
#: two together; typed here so that ``hha --help`` does not import the FMU package).
FMU_CHOICES: tuple[str, ...] = ("native", "python")
#: The --fmu help text of every command that runs the plant.
FMU_HELP = (
    "'native' (build/HHA_native.fmu, the plant in C), 'python' (build/HHA.fmu, pythonfmu) "
    "or an FMU file with the plant's interface (default: the fastest available: native "
    "when it is built or a C compiler is found, else python)"
)


def add_fmu_option(
    parser: argparse.ArgumentParser, default: str | None = None, help: str = FMU_HELP
) -> None:
    """``--fmu FMU`` (type :func:`fmu_argument`) on ``parser``: the plant FMU a command
    runs, default the fastest available (``None``) unless ``default`` names one."""
    parser.add_argument("--fmu", type=fmu_argument, default=default, metavar="FMU", help=help)


def add_settings_option(parser: argparse.ArgumentParser, help: str) -> None:
    """``--settings FILE`` (an existing settings file, TOML) on ``parser``."""
    parser.add_argument("--settings", type=input_file, default=None, metavar="FILE", help=help)


def add_reading_option(parser: argparse.ArgumentParser, help: str) -> None:
    """``--reading READING[/SHAPE]`` (a fuzzy preset of Fig. 5(c)) on ``parser``."""
    parser.add_argument("--reading", type=nonempty, default=None, metavar="READING[/SHAPE]",
                        help=help)  # fmt: skip


def fmu_argument(text: str) -> str:
    """``argparse`` type of ``--fmu``: a name of :data:`FMU_CHOICES` or an existing file
    (refused while parsing, with a one-line reason)."""
    if text in FMU_CHOICES:
        return text
    path = Path(text)
    if not text.strip() or not path.is_file():
        raise argparse.ArgumentTypeError(
            f"no FMU file at {text!r} (give a .fmu file or one of {', '.join(FMU_CHOICES)})"
        )
    reason = _unreadable_fmu(path)
    if reason:
        raise argparse.ArgumentTypeError(f"{text!r} is not an FMU: {reason}")
    return text


def _unreadable_fmu(path: Path) -> str:
    """Why ``path`` cannot be an FMU (not a zip archive, no ``modelDescription.xml``),
    or "" when it can."""
    try:
        with zipfile.ZipFile(path) as zf:
            if "modelDescription.xml" not in zf.namelist():
                return "the archive has no modelDescription.xml"
    except zipfile.BadZipFile:
        return "not a zip archive"
    except OSError as exc:
        return f"cannot read it ({exc.strerror})"
    return ""


def platform_list(text: str) -> tuple[str, ...]:
    """``argparse`` type of ``--platforms``: comma-separated FMI platform names of
    ``fmu.compiler.PLATFORMS`` (refused while parsing, with a one-line reason; whether
    each has a compiler here is checked by the command)."""
    from fmu.compiler import PLATFORMS

    names = tuple(n.strip() for n in text.split(","))
    for name in names:
        if name not in PLATFORMS:
            raise argparse.ArgumentTypeError(
                f"unknown platform {name!r} (known: {', '.join(PLATFORMS)})")  # fmt: skip
    return names
