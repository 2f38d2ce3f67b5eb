"""Finding the C compilers and compiling the C sources: the plant's (for both FMUs) and the
controllers' compiled cores inside the packages (``hha build-core``), for this host or, with
a cross compiler, for another FMI platform (``win64`` with mingw-w64).

The host's compiler is ``$CC`` if set, else the first of ``gcc``, ``cc``, ``clang`` on PATH;
a cross compiler is the first of its :data:`PLATFORMS` entry's names on PATH. Every C file is
compiled as C99 with ``-Wall -Wextra -Werror`` and ``-ffp-contract=off`` (no fused
multiply-add, so the C core rounds exactly like the Python one), for every platform.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

#: The plant's C sources: generated dynamics and the hand-written step.
PLANT_C_DIR = Path(__file__).resolve().parent.parent / "hha_plant" / "c"
PLANT_C_SOURCES = ("hha_dynamics.c", "hha_step.c")
PLANT_C_HEADERS = ("hha_dynamics.h", "hha_step.h")
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off")
#: Added by ``sanitize=True`` (a test build: AddressSanitizer and UndefinedBehaviorSanitizer;
#: a process loading the library needs libasan first, e.g. through LD_PRELOAD).
SANITIZE_FLAGS = ("-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g")
_HOST_COMPILERS = ("gcc", "cc", "clang")


@dataclass(frozen=True)
class Platform:
    """How to compile a shared library for one FMI 2.0 platform (``binaries/<name>/``)."""

    name: str
    """FMI platform folder name: ``linux64``, ``win64``, ``darwin64``."""
    suffix: str
    """File name suffix of a shared library there: ``.so``, ``.dll``, ``.dylib``."""
    flags: tuple[str, ...]
    """Compiler and linker flags beyond :data:`CFLAGS` and ``-shared``."""
    libraries: tuple[str, ...]
    """Libraries linked after the sources (``-lm``)."""
    cross: tuple[str, ...] = ()
    """Cross compilers tried in order on PATH when this is not the host's platform; none:
    its binaries are built on such a host only."""
    install: str = ""
    """What to install for the cross compiler, one sentence."""


#: The platforms a native FMU can carry. win64: mingw-w64, libgcc linked statically and
#: mingw's own C99 printf family, so that the DLL imports only KERNEL32 and msvcrt (the
#: system's C runtime) and writes numbers as on Linux; no link timestamp and a fixed image
#: base, so that the same sources give the same bytes.
PLATFORMS: dict[str, Platform] = {
    "linux64": Platform("linux64", ".so", ("-fPIC",), ("-lm",)),
    "darwin64": Platform("darwin64", ".dylib", ("-fPIC",), ("-lm",)),
    "win64": Platform(
        "win64", ".dll",
        ("-D__USE_MINGW_ANSI_STDIO=1", "-static-libgcc", "-s", "-Wl,--no-insert-timestamp",
         "-Wl,--disable-auto-image-base"), (),
        cross=("x86_64-w64-mingw32-gcc", "x86_64-w64-mingw32-gcc-win32"),
        install="install mingw-w64 (Debian/Ubuntu: sudo apt-get install "
        "gcc-mingw-w64-x86-64; Fedora: sudo dnf install mingw64-gcc)",
    ),
}  # fmt: skip


class CompilerNotFoundError(RuntimeError):
    """No C compiler on this machine; the message says what to install."""


class CompileError(RuntimeError):
    """The compiler rejected the sources; the message holds its output."""


def host_platform() -> str:
    """FMI platform folder name of this host (``linux64``, ``win64``, ``darwin64``)."""
    from hha_plant.native_core import platform_tag

    return platform_tag()


def find_compiler() -> list[str]:
    """The host's compiler command (``$CC`` split like a shell would, or gcc / cc / clang)."""
    if os.environ.get("CC"):
        command = shlex.split(os.environ["CC"])
        if shutil.which(command[0]):
            return command
    for name in _HOST_COMPILERS:
        path = shutil.which(name)
        if path:
            return [path]
    raise CompilerNotFoundError(
        "no C compiler found (looked for $CC, gcc, cc, clang): install gcc "
        "(Debian/Ubuntu: sudo apt-get install gcc; Fedora: sudo dnf install gcc; "
        "macOS: xcode-select --install)"
    )


def platform_spec(platform: str) -> Platform:
    """The :data:`PLATFORMS` entry of ``platform`` (the host's platform is always known:
    one not in the table builds like linux64). Raises ``ValueError`` for another name."""
    if platform in PLATFORMS:
        return PLATFORMS[platform]
    if platform == host_platform():
        return Platform(platform, ".so", ("-fPIC",), ("-lm",))
    raise ValueError(f"unknown platform {platform!r} (known: {', '.join(PLATFORMS)})")


def platform_compiler(platform: str) -> list[str]:
    """The compiler command that builds for ``platform``: the host's for the host's
    platform, else the platform's cross compiler. Raises ``ValueError`` for an unknown
    platform (:func:`platform_spec`) and :class:`CompilerNotFoundError` (one line: what to install)
    when no compiler for it is found."""
    target = platform_spec(platform)
    if platform == host_platform():
        return find_compiler()
    for name in target.cross:
        path = shutil.which(name)
        if path:
            return [path]
    if not target.cross:
        raise CompilerNotFoundError(
            f"no cross compiler for {platform} is known on {host_platform()}: build its "
            f"binary on {platform} (from the FMU's sources/)"
        )
    raise CompilerNotFoundError(
        f"no cross compiler for {platform} found (looked for {', '.join(target.cross)}): "
        f"{target.install}"
    )


def available_platforms() -> tuple[str, ...]:
    """The platforms this machine can compile for: the host's first (when a compiler is
    found), then each other platform of :data:`PLATFORMS` whose cross compiler is on PATH."""
    found = []
    for name in sorted(PLATFORMS, key=lambda n: n != host_platform()):
        try:
            platform_compiler(name)
        except CompilerNotFoundError:
            continue
        found.append(name)
    return tuple(found)


def compile_for_platform(sources: Sequence[Path], dest: Path, include: Sequence[Path] = (),
                         platform: str | None = None, sanitize: bool = False) -> Path:  # fmt: skip
    """Compile ``sources`` into the shared library ``dest`` for ``platform`` (default: the
    host's) with :data:`CFLAGS`, the platform's flags and ``-shared`` (and
    :data:`SANITIZE_FLAGS` with ``sanitize``: the host's platform only). The library is
    linked under its final file name (a DLL records it) in a temporary folder beside
    ``dest`` and renamed into place, so a process loading ``dest`` meanwhile sees the old
    library or the new one, never half of one."""
    target = platform_spec(platform or host_platform())
    if sanitize and target.name != host_platform():
        raise ValueError(f"a sanitized build is for this host only, not {target.name}")
    compiler = platform_compiler(target.name)
    flags = (*CFLAGS, *(SANITIZE_FLAGS if sanitize else ()), *target.flags)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{dest.name}.", dir=dest.parent) as tmp:
        partial = Path(tmp) / dest.name
        command = [
            *compiler, *flags, "-shared", *(f"-I{d}" for d in include),
            "-o", str(partial), *(str(s) for s in sources), *target.libraries,
        ]  # fmt: skip
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise CompileError(f"{shlex.join(command)} failed:\n{run.stdout}{run.stderr}")
        os.chmod(partial, 0o755)
        os.replace(partial, dest)
    return dest


def compile_shared(sources: Sequence[Path], dest: Path, include: Sequence[Path] = ()) -> Path:
    """Compile ``sources`` into the shared library ``dest`` for this host
    (:func:`compile_for_platform`)."""
    return compile_for_platform(sources, dest, include)


def build_core_library(dest: Path) -> Path:
    """The plant step alone (``hha_plant/c``) as a shared library for ctypes, at ``dest``."""
    return compile_shared([PLANT_C_DIR / s for s in PLANT_C_SOURCES], dest, [PLANT_C_DIR])


def package_cores() -> list[tuple[Path, list[Path], list[Path]]]:
    """The compiled cores the packages load (library, sources, include folders): the plant
    step and nominal model (``hha_plant.compiled.CORE_LIBRARY``), the fuzzy hot path
    (``hha_ctrl.native.FUZZY_LIBRARY``) and the whole control law in C
    (``hha_ctrl.native_law.CONTROLLER_LIBRARY``)."""
    from hha_ctrl import native, native_law
    from hha_plant import compiled

    return [
        (compiled.CORE_LIBRARY, [PLANT_C_DIR / s for s in PLANT_C_SOURCES], [PLANT_C_DIR]),
        (native.FUZZY_LIBRARY, list(native.FUZZY_SOURCES), [native.SOURCE_DIR]),
        (
            native_law.CONTROLLER_LIBRARY,
            list(native_law.LAW_C_FILES),
            list(native_law.INCLUDE_DIRS),
        ),
    ]


def build_package_cores(
    force: bool = False, extra: Sequence[tuple[Path, Sequence[Path], Sequence[Path]]] = ()
) -> list[tuple[Path, bool]]:
    """Compile every :func:`package_cores` library (then each of ``extra``: library,
    sources, include folders, as a layer above the packages adds its own) that is missing or
    was built from other sources (all of them with ``force``), each with the digest record of
    its sources (``hha_plant.compiled.digest_record``): ``(library, rebuilt)`` per library."""
    from hha_plant.compiled import build_inputs, digest_record, library_problem, sources_digest

    out = []
    for library, sources, include in [*package_cores(), *extra]:
        every = build_inputs(sources, include)
        stale = force or library_problem(library, every) is not None
        if stale:
            compile_shared(sources, library, include)
            digest_record(library).write_text(sources_digest(every) + "\n", encoding="utf-8")
        out.append((library, stale))
    return out
