"""The package's own build of the compiled core, and the fastest nominal inverse dynamics.

``hha build-core`` (or ``scripts/setup.sh``, which runs it) compiles ``hha_plant/c`` into
:data:`CORE_LIBRARY`, ``hha_plant/_build/hha_step.so`` (``.dll``, ``.dylib`` elsewhere;
the folder is not in git). :func:`core_library` loads it once per process;
:func:`fastest_inverse_dynamics_of` gives ``inverse_dynamics_of(p)`` through it (the same
doubles, ``NativeCore.inverse_dynamics_of``) or, if it is missing, was built from other
C sources than those beside it (the record ``hha_step.so.sha256`` written with it holds
their digest) or cannot be loaded, the Python one with one :class:`CoreFallbackWarning`
saying why and how to build it. Which one runs is a choice of the caller (``core``): ``"auto"`` (the
compiled one when it loads), ``"c"`` (required: :class:`CoreUnavailableError` without it)
or ``"python"``. The controllers pass ``HHA_CTRL_CORE`` (:mod:`hha_ctrl.native`).
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple, TypeVar

from hha_plant.dynamics import Vector3, inverse_dynamics_of
from hha_plant.native_core import NativeCore, library_name
from hha_plant.params import ArmParams
from hha_vocabulary import CORE_CHOICES

#: Where the package's build of ``hha_plant/c`` lives (created by ``hha build-core``).
BUILD_DIR = Path(__file__).resolve().parent / "_build"
#: The compiled plant step and nominal model, ``hha_step.so`` on Linux.
CORE_LIBRARY = BUILD_DIR / library_name()
#: The C sources the library is built from.
SOURCE_DIR = Path(__file__).resolve().parent / "c"
#: The values a caller may ask for: the compiled core if it loads, it or an error, Python.
T = TypeVar("T")

#: How to (re)build the compiled cores; quoted by every warning and error.
BUILD_HINT = "build it with `hha build-core` (needs gcc; scripts/setup.sh runs it)"


class CoreFallbackWarning(UserWarning):
    """A compiled core is missing, stale or cannot be loaded: Python runs instead."""


class CoreUnavailableError(OSError):
    """The compiled core was required (``core="c"``) but cannot be used."""


def sources_digest(sources: Sequence[Path]) -> str:
    """SHA-256 over the names and contents of ``sources`` (in name order), hex."""
    digest = hashlib.sha256()
    for source in sorted(sources, key=lambda p: p.name):
        digest.update(source.name.encode() + b"\0" + hashlib.sha256(source.read_bytes()).digest())
    return digest.hexdigest()


def build_inputs(sources: Sequence[Path], include: Sequence[Path]) -> tuple[Path, ...]:
    """What a compiled core is built from, and its digest covers: the C ``sources`` and
    every header in the ``include`` folders, in name order."""
    return tuple(sorted({*sources, *(h for d in include for h in d.glob("*.h"))}))


def digest_record(library: Path) -> Path:
    """The file beside ``library`` that holds the digest of the sources it was built from."""
    return library.with_name(library.name + ".sha256")


def library_problem(path: Path, sources: Sequence[Path]) -> str | None:
    """Why the library at ``path`` cannot be used with ``sources``, or None: missing, or
    built from other contents than those of the sources that exist (by content, so a
    checkout that rewrites a file unchanged does not count; a copy without its sources,
    e.g. inside an FMU, is taken as it is)."""
    if not path.is_file():
        return f"{path} is missing"
    present = [s for s in sources if s.is_file()]
    if not present:
        return None
    record = digest_record(path)
    built_from = record.read_text(encoding="utf-8").strip() if record.is_file() else ""
    if built_from != sources_digest(present):
        return f"{path} was not built from the C sources beside it"
    return None


@functools.cache
def load_library(path: Path, sources: tuple[Path, ...]) -> ctypes.CDLL | str:
    """The library at ``path`` (loaded once per process and path), or why it cannot be."""
    problem = library_problem(path, sources)
    if problem is not None:
        return problem
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:
        return f"{path} cannot be loaded ({exc})"


def compiled_library(core: str, load: Callable[[], T | str], what: str) -> T | None:
    """The compiled library that runs ``what`` for the caller's ``core`` choice, or None
    (then Python runs). ``load()`` gives the loaded library or the string saying why there
    is none; it is not called for ``python``. Without a library: warns once per reason
    (``auto``), raises :class:`CoreUnavailableError` (``c``)."""
    if core not in CORE_CHOICES:
        raise ValueError(f"unknown core {core!r} for {what}; allowed: {', '.join(CORE_CHOICES)}")
    if core == "python":
        return None
    library = load()
    if isinstance(library, str):
        if core == "c":
            raise CoreUnavailableError(f"{what} must run compiled, but {library}; {BUILD_HINT}")
        warn_once(f"{what} runs in Python: {library}; {BUILD_HINT}")
        return None
    return library


@functools.cache
def warn_once(message: str) -> None:
    """One :class:`CoreFallbackWarning` per distinct ``message`` and process
    (``warn_once.cache_clear()`` forgets the ones given)."""
    warnings.warn(CoreFallbackWarning(message), stacklevel=4)


def core_library() -> NativeCore | str:
    """The package's compiled core (:data:`CORE_LIBRARY`), or why it cannot be used."""
    library = load_library(CORE_LIBRARY, tuple(sorted(SOURCE_DIR.glob("*.[ch]"))))
    return library if isinstance(library, str) else _core(library)


@functools.cache
def _core(library: ctypes.CDLL) -> NativeCore:
    return NativeCore(library, CORE_LIBRARY)


class InverseDynamics(NamedTuple):
    """A nominal model's thrust function and which implementation runs it."""

    thrust: Callable[[Vector3, Vector3, Vector3], Vector3]
    """``(q m, dq m/s, a m/s^2) -> tau N``, as :func:`hha_plant.inverse_dynamics_of`."""
    core: str
    """``"c"`` (the compiled :data:`CORE_LIBRARY`) or ``"python"``."""


def fastest_inverse_dynamics_of(p: ArmParams, core: str = "auto") -> InverseDynamics:
    """:func:`hha_plant.inverse_dynamics_of` ``(p)`` through the compiled core when ``core``
    allows it and the library is usable (see the module docstring), else the Python one.
    Both give the same doubles and raise the same errors."""
    python = inverse_dynamics_of(p)
    library = compiled_library(
        core, core_library, "the nominal model (hha_plant.inverse_dynamics_of)"
    )
    if library is None:
        return InverseDynamics(python, "python")
    return InverseDynamics(library.inverse_dynamics_of(p, python), "c")  # type: ignore[arg-type]
