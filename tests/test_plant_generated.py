"""The committed generated dynamics (Python and C) are exactly what the derivation script
produces."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from helpers import load_script

ROOT = Path(__file__).resolve().parent.parent


def test_regenerating_dynamics_gives_committed_files() -> None:
    module = load_script("derive_dynamics")
    files = module.generated_files()
    assert {p.relative_to(ROOT).as_posix() for p in files} == {
        "hha_plant/generated_dynamics.py", "hha_plant/c/hha_dynamics.c",
        "hha_plant/c/hha_dynamics.h",
    }  # fmt: skip
    for path, generated in files.items():
        assert generated == path.read_text(), f"{path.name}: run python scripts/derive_dynamics.py"


def test_c_sources_compile_warning_free(tmp_path: Path) -> None:
    """C99 under -Wall -Wextra -Werror (and -pedantic), the plant step and the FMI plumbing."""
    from fmu.native import fmi_headers_dir

    gcc = shutil.which("gcc")
    assert gcc is not None, "needs gcc"
    sources = [ROOT / "hha_plant/c/hha_dynamics.c", ROOT / "hha_plant/c/hha_step.c",
               *sorted((ROOT / "fmu/c").glob("*.c"))]  # fmt: skip
    for source in sources:
        subprocess.run(
            [gcc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-O2", "-c",
             f"-I{ROOT / 'hha_plant/c'}", f"-I{ROOT / 'fmu/c'}", f"-I{ROOT / 'hha_ctrl/c'}",
             f"-I{fmi_headers_dir()}",
             "-o", str(tmp_path / (source.stem + ".o")), str(source)],
            check=True, capture_output=True, text=True,
        )  # fmt: skip
