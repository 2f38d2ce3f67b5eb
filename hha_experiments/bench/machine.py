"""What a benchmark ran on: the machine, the library versions, the controllers' cores."""

from __future__ import annotations

import os
import platform
import sys
from pathlib import Path

import numpy as np

from hha_ctrl.controllers import make_controller


def machine_info() -> dict[str, str]:
    """What the figures were measured on."""
    import fmpy
    import pythonfmu

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": str(os.cpu_count()),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "fmpy": fmpy.__version__,
        "pythonfmu": pythonfmu.__version__,
    }


def controller_core() -> str:
    from hha_ctrl.native import describe_cores

    return describe_cores(make_controller("fsmc-eso").cores)
