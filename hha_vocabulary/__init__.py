"""The project's vocabulary: the names and paper defaults every layer uses, in one place.

The lowest layer: the standard library only, so that the command line's ``--help``, the
FMU slaves (inside an FMU, without the project installed) and the C generators can read
it without numpy. Each name here is spelled once; the packages import it.

* the controllers and the numbers the controller FMUs' ``kind`` parameter gives them;
* the plant's tunable parameters (the plant FMUs' and the sweeps' names);
* the paper's scenario length and communication step (Section 4);
* the compiled-core switches ``HHA_CTRL_CORE`` and ``HHA_FMU_CORE``, read by one parser.
"""

from __future__ import annotations

import os
from collections.abc import Mapping

#: The controllers, in the order every table and figure lists them.
CONTROLLER_NAMES: tuple[str, ...] = ("smc", "smc-eso", "fsmc-eso")
#: The controller FMUs' ``kind`` parameter: 1 = SMC, 2 = SMC-ESO, 3 = FSMC-ESO.
CONTROLLER_KINDS: dict[str, int] = {name: k for k, name in enumerate(CONTROLLER_NAMES, 1)}
#: The plant's tunable parameters (the plant FMUs' variables and the sweeps' names):
#: payload at the hand (kg), scale on the structural masses (1), gain on eq. (20)'s
#: disturbance (1).
PLANT_TUNABLES: tuple[str, ...] = ("payload_mass", "mass_scale", "disturbance_gain")
#: The paper's scenario: 4 s (Section 4, Figs. 6-9).
PAPER_T_END = 4.0
#: The paper's communication step and controller sample period, 1 ms.
PAPER_STEP = 1e-3

#: The values of the compiled-core switches: ``auto`` (compiled if it loads, else the
#: Python reference, with a warning), ``c`` (compiled or a one-line error), ``python``.
CORE_CHOICES: tuple[str, ...] = ("auto", "c", "python")
#: Picks the controllers' core (the nominal model, the fuzzy hot path).
CTRL_CORE_VARIABLE = "HHA_CTRL_CORE"
#: Picks the plant step inside the pythonfmu plant FMU, read at ``fmi2Instantiate``.
FMU_CORE_VARIABLE = "HHA_FMU_CORE"


def core_choice(variable: str, environ: Mapping[str, str] | None = None) -> str:
    """The core the environment variable ``variable`` asks for: ``auto`` when unset or
    empty, else one of :data:`CORE_CHOICES` (any case, spaces stripped); a one-line
    ``ValueError`` naming the variable and the allowed values for anything else."""
    raw = (os.environ if environ is None else environ).get(variable, "")
    value = raw.strip().lower() or "auto"
    if value not in CORE_CHOICES:
        raise ValueError(
            f"{variable}={raw!r} is not a core; allowed: {', '.join(CORE_CHOICES)} (or unset)"
        )
    return value
