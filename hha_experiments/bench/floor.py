"""The floor FMU of item 1: a trivial pythonfmu slave with the HHA FMU's 3 inputs and 9
outputs and no work per step (``hha_experiments/fixtures/floor_slave.py``), built here."""

from __future__ import annotations

from pathlib import Path

#: The trivial slave of item 1, a test fixture shipped inside this package.
FLOOR_SLAVE = "floor_slave.py"


def build_floor_fmu(dest_dir: Path) -> Path:
    """Build the trivial pythonfmu FMU of item 1 (``fixtures/floor_slave.py``, found
    through the package with importlib.resources) into ``dest_dir``."""
    from importlib.resources import as_file, files

    from pythonfmu.builder import FmuBuilder

    source = files("hha_experiments.fixtures") / FLOOR_SLAVE
    with as_file(source) as script:
        return Path(FmuBuilder.build_FMU(script, dest=dest_dir))
