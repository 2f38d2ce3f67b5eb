"""Finding the C compiler and compiling the C sources: the plant's (for both FMUs) and the
controllers' compiled cores inside the packages (``hha build-core``).

The compiler is ``$CC`` if set, else the first of ``gcc``, ``cc``, ``clang`` on PATH.
Every C file is compiled as C99 with ``-Wall -Wextra -Werror`` and ``-ffp-contract=off``
(no fused multiply-add, so the C core rounds exactly like the Python one).
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

#: The plant's C sources: generated dynamics and the hand-written step.
PLANT_C_DIR = Path(__file__).resolve().parent.parent / "hha_plant" / "c"
PLANT_C_SOURCES = ("hha_dynamics.c", "hha_step.c")
PLANT_C_HEADERS = ("hha_dynamics.h", "hha_step.h")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off")


class CompilerNotFoundError(RuntimeError):
    """No C compiler on this machine; the message says what to install."""


class CompileError(RuntimeError):
    """The compiler rejected the sources; the message holds its output."""


def find_compiler() -> list[str]:
    """The compiler command (``$CC`` split like a shell would, or gcc / cc / clang)."""
    if os.environ.get("CC"):
        command = shlex.split(os.environ["CC"])
        if shutil.which(command[0]):
            return command
    for name in ("gcc", "cc", "clang"):
        path = shutil.which(name)
        if path:
            return [path]
    raise CompilerNotFoundError(
        "no C compiler found (looked for $CC, gcc, cc, clang): install gcc "
        "(Debian/Ubuntu: sudo apt-get install gcc; Fedora: sudo dnf install gcc; "
        "macOS: xcode-select --install)"
    )


def compile_shared(sources: Sequence[Path], dest: Path, include: Sequence[Path] = ()) -> Path:
    """Compile ``sources`` into the shared library ``dest`` (``-shared -lm``). The file
    is written under a temporary name and renamed into place, so a process loading
    ``dest`` meanwhile sees the old library or the new one, never half of one."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    fd, partial = tempfile.mkstemp(prefix=f".{dest.name}.", dir=dest.parent)
    os.close(fd)
    command = [
        *find_compiler(), *CFLAGS, "-shared", *(f"-I{d}" for d in include),
        "-o", partial, *(str(s) for s in sources), "-lm",
    ]  # fmt: skip
    try:
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise CompileError(f"{shlex.join(command)} failed:\n{run.stdout}{run.stderr}")
        os.chmod(partial, 0o755)
        os.replace(partial, dest)
    finally:
        if os.path.exists(partial):
            os.remove(partial)
    return dest


def build_core_library(dest: Path) -> Path:
    """The plant step alone (``hha_plant/c``) as a shared library for ctypes, at ``dest``."""
    return compile_shared([PLANT_C_DIR / s for s in PLANT_C_SOURCES], dest, [PLANT_C_DIR])


def package_cores() -> list[tuple[Path, list[Path], list[Path]]]:
    """The compiled cores the packages load (library, sources, include folders): the plant
    step and nominal model (``hha_plant.compiled.CORE_LIBRARY``) and the fuzzy hot path
    (``hha_ctrl.native.FUZZY_LIBRARY``)."""
    from hha_ctrl import native
    from hha_plant import compiled

    fuzzy_dir = native.SOURCE_DIR
    return [
        (compiled.CORE_LIBRARY, [PLANT_C_DIR / s for s in PLANT_C_SOURCES], [PLANT_C_DIR]),
        (native.FUZZY_LIBRARY, [fuzzy_dir / "hha_fuzzy.c"], [fuzzy_dir]),
    ]


def build_package_cores(force: bool = False) -> list[tuple[Path, bool]]:
    """Compile every :func:`package_cores` library that is missing or was built from other
    sources (all of them with ``force``), each with the digest record of its sources
    (``hha_plant.compiled.digest_record``): ``(library, rebuilt)`` per library."""
    from hha_plant.compiled import digest_record, library_problem, sources_digest

    out = []
    for library, sources, include in package_cores():
        every = sorted({*sources, *(h for d in include for h in d.glob("*.h"))})
        stale = force or library_problem(library, every) is not None
        if stale:
            compile_shared(sources, library, include)
            digest_record(library).write_text(sources_digest(every) + "\n", encoding="utf-8")
        out.append((library, stale))
    return out
