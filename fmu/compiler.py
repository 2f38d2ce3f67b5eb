"""Finding the C compiler and compiling the plant's C sources (for both FMUs).

The compiler is ``$CC`` if set, else the first of ``gcc``, ``cc``, ``clang`` on PATH.
Every C file is compiled as C99 with ``-Wall -Wextra -Werror`` and ``-ffp-contract=off``
(no fused multiply-add, so the C core rounds exactly like the Python one).
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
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
    """Compile ``sources`` into the shared library ``dest`` (``-shared -lm``)."""
    command = [
        *find_compiler(), *CFLAGS, "-shared", *(f"-I{d}" for d in include),
        "-o", str(dest), *(str(s) for s in sources), "-lm",
    ]  # fmt: skip
    dest.parent.mkdir(parents=True, exist_ok=True)
    run = subprocess.run(command, capture_output=True, text=True)
    if run.returncode != 0:
        raise CompileError(f"{shlex.join(command)} failed:\n{run.stdout}{run.stderr}")
    return dest


def build_core_library(dest: Path) -> Path:
    """The plant step alone (``hha_plant/c``) as a shared library for ctypes, at ``dest``."""
    return compile_shared([PLANT_C_DIR / s for s in PLANT_C_SOURCES], dest, [PLANT_C_DIR])
