"""The whole control law in C (``hha_ctrl/c/hha_controller.c``) through ctypes.

``hha_controller.c`` is the C twin of :class:`hha_ctrl.controllers.SlidingModeController`
as the controller FMU (``fmu/controller_slave.py``) builds it from its parameters and
steps it: SMC, SMC-ESO, FSMC-ESO, both ESO discretizations, every fuzzy preset with the
exact centroid, both nominal models, the paper trajectory or trajectory inputs, with the
FMU's messages for refused parameters and inputs. A native FMU compiles
:func:`law_sources`; ``hha build-core`` builds :data:`CONTROLLER_LIBRARY` for the tests
and for :class:`CompiledController` (standard library only).
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping, Sequence
from pathlib import Path

from hha_plant.compiled import SOURCE_DIR as PLANT_SOURCE_DIR
from hha_plant.compiled import build_inputs, load_library
from hha_plant.native_core import library_name

#: The control law's own C sources (with the generated tables).
SOURCE_DIR = Path(__file__).resolve().parent / "c"
LAW_C_FILES = (
    SOURCE_DIR / "hha_controller.c", SOURCE_DIR / "hha_controller_tables.c",
    SOURCE_DIR / "hha_fuzzy.c", PLANT_SOURCE_DIR / "hha_step.c",
    PLANT_SOURCE_DIR / "hha_dynamics.c",
)  # fmt: skip
#: Folders whose headers the sources include.
INCLUDE_DIRS = (SOURCE_DIR, PLANT_SOURCE_DIR)
#: Where ``hha build-core`` puts the compiled law.
CONTROLLER_LIBRARY = (
    Path(__file__).resolve().parent
    / "_build"
    / library_name().replace("hha_step", "hha_controller")
)
#: Return codes of hha_controller.h.
OK, ERROR, HELD, WARNING = 0, 1, 2, 3
_WHY = 1024


def law_sources() -> tuple[Path, ...]:
    """Every C file (sources and headers) the control law needs, for an FMU's ``sources/``:
    compile the ``.c`` ones with the folders of the ``.h`` ones on the include path."""
    headers = (SOURCE_DIR / "hha_controller.h", SOURCE_DIR / "hha_controller_tables.h",
               SOURCE_DIR / "hha_fuzzy.h", PLANT_SOURCE_DIR / "hha_step.h",
               PLANT_SOURCE_DIR / "hha_dynamics.h")  # fmt: skip
    return (*LAW_C_FILES, *headers)


_D3 = ctypes.c_double * 3


class Params(ctypes.Structure):
    """``hha_controller_params`` (layout checked against ``hha_controller_params_size``)."""

    _fields_ = [
        ("kind", ctypes.c_int), ("use_trajectory_inputs", ctypes.c_int),
        ("sample_period", ctypes.c_double), ("surface_gain", _D3), ("reaching_gain", _D3),
        ("switching_gain_smc", _D3), ("switching_gain_smc_eso", _D3), ("eso_bandwidth", _D3),
        ("eso_discretization", ctypes.c_int), ("boundary_layer", ctypes.c_double),
        ("fuzzy_reading", ctypes.c_int), ("fuzzy_shape", ctypes.c_int),
        ("fuzzy_defuzzification", ctypes.c_int), ("nominal_model", ctypes.c_int),
        ("nominal_payload_mass", ctypes.c_double), ("nominal_mass_scale", ctypes.c_double),
        ("nominal_mass", _D3), ("nominal_damping", _D3), ("nominal_load", _D3),
        ("fuzzy_scale", ctypes.c_double),
    ]  # fmt: skip


class Output(ctypes.Structure):
    """``hha_controller_output``."""

    _fields_ = [
        ("tau", _D3), ("S", _D3), ("z3", _D3), ("lambda_", _D3), ("e", _D3), ("qref", _D3),
        ("held_steps", ctypes.c_int), ("de", _D3), ("z1", _D3), ("z2", _D3),
    ]  # fmt: skip

    def fmu_outputs(self) -> tuple[float, ...]:
        """tau, S, z3, lambda, e, qref (joints 1..3 each): the FMU's real outputs, in order."""
        return (*self.tau, *self.S, *self.z3, *self.lambda_, *self.e, *self.qref)


def controller_library() -> ctypes.CDLL | str:
    """The compiled law (:data:`CONTROLLER_LIBRARY`), or why it cannot be used."""
    library = load_library(CONTROLLER_LIBRARY, build_inputs(LAW_C_FILES, INCLUDE_DIRS))
    if isinstance(library, str):
        return library
    for name in ("size", "params_size", "state_size", "output_size"):
        getattr(library, f"hha_controller_{name}").restype = ctypes.c_size_t
    if (library.hha_controller_params_size() != ctypes.sizeof(Params)
            or library.hha_controller_output_size() != ctypes.sizeof(Output)):  # fmt: skip
        return f"{CONTROLLER_LIBRARY} does not match hha_ctrl/native_law.py's structs"
    for name in ("init", "step", "check_step_size"):
        getattr(library, f"hha_controller_{name}").restype = ctypes.c_int
    library.hha_controller_step.argtypes = [
        ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
        ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t,
    ]  # fmt: skip
    library.hha_controller_check_step_size.argtypes = [
        ctypes.c_void_p, ctypes.c_double, ctypes.c_char_p, ctypes.c_size_t]  # fmt: skip
    return library


def params_from_values(library: ctypes.CDLL, values: Mapping[str, object]) -> Params:
    """The FMU's start values with ``values`` (FMU parameter names, e.g. ``surface_gain2``,
    or ``fuzzy_scale``) applied; KeyError for an unknown name."""
    params = Params()
    library.hha_controller_default_params(ctypes.byref(params))
    arrays = {name for name, kind in Params._fields_ if kind is _D3}
    for name, value in values.items():
        base, joint = name[:-1], name[-1:]
        if base in arrays and joint in ("1", "2", "3"):
            getattr(params, base)[int(joint) - 1] = float(value)  # type: ignore[arg-type]
        elif name in dict(Params._fields_) and name not in arrays:
            setattr(params, name, value)
        else:
            raise KeyError(f"no controller parameter {name!r}")
    return params


class CompiledController:
    """One ``hha_controller`` in C, made from FMU parameter values (the rest at their start
    values). Raises ValueError with the C's message when init refuses them; a warning of
    init is in :attr:`warning`."""

    def __init__(self, values: Mapping[str, object] | None = None) -> None:
        library = controller_library()
        if isinstance(library, str):
            raise OSError(library)
        self._library = library
        self.params = params_from_values(library, values or {})
        self._memory = ctypes.create_string_buffer(library.hha_controller_size())
        why = ctypes.create_string_buffer(_WHY)
        code = library.hha_controller_init(self._memory, ctypes.byref(self.params), why, _WHY)
        if code == ERROR:
            raise ValueError(why.value.decode())
        self.warning = why.value.decode() if code == WARNING else None
        self._q, self._dq, self._ref = _D3(), _D3(), (ctypes.c_double * 9)()
        self._why = ctypes.create_string_buffer(_WHY)

    def step(
        self, t: float, q: Sequence[float], dq: Sequence[float],
        trajectory: Sequence[float] | None = None,
    ) -> tuple[int, Output, str]:  # fmt: skip
        """(code, outputs, message) of ``hha_controller_step`` at t (s) for q (m), dq (m/s)
        and, if given, (qd m, dqd m/s, ddqd m/s^2) x 3."""
        self._q[:], self._dq[:] = list(q), list(dq)
        ref = None
        if trajectory is not None:
            self._ref[:] = list(trajectory)
            ref = self._ref
        out = Output()
        code = self._library.hha_controller_step(
            self._memory, t, self._q, self._dq, ref, ctypes.byref(out), self._why, _WHY
        )
        return code, out, self._why.value.decode()

    def check_step_size(self, h: float) -> str | None:
        """None, or the FMU's message for a communication step h (s) != sample_period."""
        code = self._library.hha_controller_check_step_size(self._memory, h, self._why, _WHY)
        return self._why.value.decode() if code else None

    def set_observer_matrices(self, matrices: Sequence[Sequence[float]]) -> None:
        """Per joint the 15 numbers Ad (row by row) then Bd (row by row)."""
        flat = (ctypes.c_double * 45)(*(x for row in matrices for x in row))
        self._library.hha_controller_set_observer_matrices(self._memory, flat)

    def snapshot(self) -> bytes:
        """The whole controller (parameters, derived data, state) as bytes."""
        return self._memory.raw

    def restore(self, snapshot: bytes) -> None:
        """Go back to a :meth:`snapshot`."""
        ctypes.memmove(self._memory, snapshot, len(snapshot))
