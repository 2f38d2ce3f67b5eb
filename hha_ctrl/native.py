"""The control law's compiled parts: which core runs (``HHA_CTRL_CORE``), and the fuzzy
scheduler's exact hot path in C.

A controller step has two hot spots with a C twin, both giving the same doubles as the
readable Python they mirror:

* the nominal model ``tau = M0(q) a + C0(q, q') q' + G0(q)`` of the arm:
  ``hha_plant.compiled.fastest_inverse_dynamics_of`` (the plant package's library,
  ``hha_plant/_build/hha_step.so``);
* the fuzzy scheduler's exact hot path (``hha_ctrl.fuzzy.hot_path``'s ``HotPathTable``
  with a partition or translate centroid): ``hha_ctrl/c/hha_fuzzy.c``, built into
  :data:`FUZZY_LIBRARY` (``hha_ctrl/_build/hha_fuzzy.so``), one call for three joints.
  This module holds the library and the ctypes mirror of its struct (:class:`FuzzySpec`);
  ``hha_ctrl.fuzzy.compiled.fuzzy_spec`` fills it from the hot path's public table, so
  this module imports nothing of ``hha_ctrl.fuzzy``.

Both libraries are built by ``hha build-core`` (``scripts/setup.sh`` runs it); the
folders are not in git. The environment variable :data:`CORE_ENVIRONMENT_VARIABLE`
(``HHA_CTRL_CORE``), read when a controller or scheduler is built, picks the core:
unset, empty or ``auto``: the compiled one where its library loads and was built from the
C sources beside it, else Python with one
``hha_plant.compiled.CoreFallbackWarning`` saying why; ``c``: compiled or a
``CoreUnavailableError``; ``python``: the Python reference everywhere. The scheduler and
the controller say which one runs (``FuzzyScheduler.core``, ``SlidingModeController.core``).
Standard library only (ctypes); the arrays a call uses are allocated once.
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Mapping
from pathlib import Path

from hha_plant.compiled import build_inputs, load_library
from hha_plant.native_core import library_name
from hha_vocabulary import CTRL_CORE_VARIABLE, core_choice

#: Picks the controllers' core: ``auto`` (default), ``c`` or ``python``.
CORE_ENVIRONMENT_VARIABLE = CTRL_CORE_VARIABLE
#: The C sources of :data:`FUZZY_LIBRARY`.
SOURCE_DIR = Path(__file__).resolve().parent / "c"
#: Where ``hha build-core`` puts the compiled fuzzy hot path.
BUILD_DIR = Path(__file__).resolve().parent / "_build"
FUZZY_LIBRARY = BUILD_DIR / library_name().replace("hha_step", "hha_fuzzy")
#: The C sources of :data:`FUZZY_LIBRARY` (with the headers of :data:`SOURCE_DIR`).
FUZZY_SOURCES = (SOURCE_DIR / "hha_fuzzy.c",)
#: ``HHA_FUZZY_MAX_SETS`` of hha_fuzzy.h: sets per variable the C struct holds.
MAX_SETS = 16
#: ``HHA_FUZZY_PARTITION``, ``HHA_FUZZY_TRANSLATE`` of hha_fuzzy.h.
PARTITION, TRANSLATE = 1, 2


def requested_core() -> str:
    """The core :data:`CORE_ENVIRONMENT_VARIABLE` asks for (``auto`` when unset or empty);
    a one-line ``ValueError`` for any other value (:func:`hha_vocabulary.core_choice`, the
    parser of both core switches)."""
    return core_choice(CORE_ENVIRONMENT_VARIABLE)


def overall_core(cores: Mapping[str, str]) -> str:
    """``"c"`` if every part in ``cores`` runs compiled, ``"python"`` if none does, else
    ``"mixed"``."""
    kinds = set(cores.values())
    return kinds.pop() if len(kinds) == 1 else "mixed"


def describe_cores(cores: Mapping[str, str]) -> str:
    """One line for a controller's ``cores``: ``c (nominal c, fuzzy c)``, ``python
    (nominal python; HHA_CTRL_CORE=python)``; an unmixed result names itself first."""
    overall = overall_core(cores)
    parts = ", ".join(f"{part} {kind}" for part, kind in cores.items())
    raw = os.environ.get(CORE_ENVIRONMENT_VARIABLE, "")
    setting = f"; {CORE_ENVIRONMENT_VARIABLE}={raw}" if raw else ""
    return f"{overall} ({parts}{setting})"


class FuzzyGrid(ctypes.Structure):
    """``hha_fuzzy_grid``: an ``hha_ctrl.fuzzy.InputGrid`` (min, max, 1/step, n - 2)."""

    _fields_ = [("lo", ctypes.c_double), ("hi", ctypes.c_double),
                ("inv_step", ctypes.c_double), ("last", ctypes.c_int)]  # fmt: skip


_Sets = ctypes.c_double * MAX_SETS


class FuzzySpec(ctypes.Structure):
    """``hha_fuzzy`` of hha_fuzzy.h (its layout is checked against ``hha_fuzzy_size``)."""

    _fields_ = [
        ("e", FuzzyGrid), ("r", FuzzyGrid), ("n_terms", ctypes.c_int), ("kind", ctypes.c_int),
        ("rules", (ctypes.c_int * MAX_SETS) * MAX_SETS),
        ("width", _Sets), ("p_coef", _Sets), ("q_coef", _Sets),
        ("gap", _Sets), ("gap_moment", _Sets), ("peaks", _Sets),
        *((name, ctypes.c_double) for name in
          ("wl", "wr", "inv_sum", "x_share", "lo", "hi", "inv_wl", "inv_wr")),
    ]  # fmt: skip


def fuzzy_library() -> ctypes.CDLL | str:
    """The compiled fuzzy hot path (:data:`FUZZY_LIBRARY`), or why it cannot be used."""
    library = load_library(FUZZY_LIBRARY, build_inputs(FUZZY_SOURCES, (SOURCE_DIR,)))
    if isinstance(library, str):
        return library
    library.hha_fuzzy_size.restype = ctypes.c_size_t
    if library.hha_fuzzy_size() != ctypes.sizeof(FuzzySpec):
        return f"{FUZZY_LIBRARY} does not match hha_ctrl/native.py's FuzzySpec"
    library.hha_fuzzy_lambda3.restype = ctypes.c_int
    return library
