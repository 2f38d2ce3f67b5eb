"""The compiled plant step (``hha_plant/c``) through ctypes: standard library only.

``load_core(path)`` opens a shared library built from ``hha_plant/c/*.c`` (see
``fmu.native.build_core_library``) and returns a ``NativeCore`` whose ``step`` advances
the plant exactly as ``hha_plant.rk4_step`` does (same operations in the same order; the
tests hold the two together). The pythonfmu FMU carries such a library in its resources
and calls it once per communication step; without it the FMU runs ``rk4_step``.
``NativeCore.inverse_dynamics_of(p, fallback)`` is the controller's nominal model
``tau = M(q) a + C(q, q') q' + G(q)`` through the same library (``hha_inverse_dynamics``);
``hha_plant.compiled`` finds the package's own build of it.
"""

from __future__ import annotations

import ctypes
import platform
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # no import at run time: the FMU may load this file on its own
    from hha_plant.params import ArmParams

#: ``(q m, dq m/s, a m/s^2) -> tau N``, as ``hha_plant.inverse_dynamics_of`` returns.
ThrustFunction = Callable[[Sequence[float], Sequence[float], Sequence[float]], tuple[float, ...]]

#: Return codes of ``hha_step`` (``hha_plant/c/hha_step.h``).
STEP_OK, STEP_BAD_ARGUMENT, STEP_NOT_FINITE, STEP_LEFT_STROKE, STEP_NOT_ASSEMBLED = range(5)


class FailureStruct(ctypes.Structure):
    """``hha_failure`` of hha_step.h: joint (0-based), time (s), state (m, m/s)."""

    _fields_ = [("joint", ctypes.c_int), ("t", ctypes.c_double), ("x", ctypes.c_double * 6)]


def platform_tag() -> str:
    """FMI 2.0 platform folder name of this host (``linux64``, ``win64``, ``darwin64``),
    or ``sys.platform-machine`` for others."""
    bits = "64" if sys.maxsize > 2**32 else "32"
    names = {"linux": "linux", "win32": "win", "darwin": "darwin"}
    name = names.get(sys.platform)
    return f"{name}{bits}" if name else f"{sys.platform}-{platform.machine()}"


def library_name() -> str:
    """File name of the core library on this platform."""
    suffix = {"win32": ".dll", "darwin": ".dylib"}.get(sys.platform, ".so")
    return f"hha_step{suffix}"


class NativeCore:
    """The compiled ``hha_step`` of one loaded library.

    ``plant(p)`` gives the library's ``hha_plant`` for ``ArmParams`` ``p`` (opaque memory
    filled by ``hha_plant_set`` from ``p.coefficients``, the gain and the strokes).
    ``step(plant, t, h, substeps, tau, x, d, why)`` takes ctypes pointers (``byref``) to
    that plant, 3 thrusts (N), the 6-state (m, m/s, updated in place on success), 3
    disturbance outputs (N) and a ``FailureStruct``, and returns a ``STEP_*`` code.
    """

    def __init__(self, library: ctypes.CDLL, path: Path) -> None:
        self.path = path
        self._library = library
        self._size = library.hha_plant_size
        self._size.restype = ctypes.c_size_t
        self._size.argtypes = []
        self._set = library.hha_plant_set
        self._set.restype = None
        vector = ctypes.POINTER(ctypes.c_double)
        self._set.argtypes = [ctypes.c_void_p, vector, ctypes.c_double, vector, vector]
        self.step = library.hha_step
        self.step.restype = ctypes.c_int
        self.step.argtypes = [
            ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int,
            ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
        ]  # fmt: skip

    def plant(self, p: "ArmParams") -> ctypes.Array:  # noqa: UP037
        """The ``hha_plant`` of ``p`` as a ctypes buffer."""
        buffer = ctypes.create_string_buffer(self._size())
        coefficients = (ctypes.c_double * len(p.coefficients))(*p.coefficients)
        lo = (ctypes.c_double * 3)(*(r[0] for r in p.stroke_ranges))
        hi = (ctypes.c_double * 3)(*(r[1] for r in p.stroke_ranges))
        self._set(buffer, coefficients, p.disturbance_gain, lo, hi)
        return buffer

    def inverse_dynamics_of(self, p: "ArmParams", fallback: ThrustFunction) -> ThrustFunction:  # noqa: UP037
        """``hha_plant.inverse_dynamics_of(p)`` in C: the same doubles.

        The library's ``hha_inverse_dynamics`` computes tau when every q is inside its
        stroke and no floating-point exception is raised on the way; otherwise (a q
        outside a stroke or NaN, a math domain error, a division by zero, an overflow) it
        hands the call back and ``fallback`` (the Python ``inverse_dynamics_of(p)``)
        decides, so errors are Python's own (``check_in_stroke``'s ``ParameterError``
        naming the joint). The plant memory and the argument arrays are allocated here,
        once; a call copies 9 doubles in and 3 out."""
        plant = self.plant(p)
        motion = (ctypes.c_double * 9)()
        tau = (ctypes.c_double * 3)()
        call = self._library.hha_inverse_dynamics
        call.restype = ctypes.c_int
        args = (ctypes.byref(plant), ctypes.byref(motion), ctypes.byref(tau))

        def thrust(
            q: Sequence[float], dq: Sequence[float], a: Sequence[float]
        ) -> tuple[float, ...]:
            motion[0:3] = q
            motion[3:6] = dq
            motion[6:9] = a
            if call(*args):  # not HHA_ID_OK: Python raises or computes, as it always did
                return fallback(q, dq, a)
            return (tau[0], tau[1], tau[2])  # (faster than tuple(tau))

        return thrust


def load_core(path: Path | str) -> NativeCore:
    """Load the core library at ``path``; raises ``OSError`` if it cannot be loaded."""
    path = Path(path)
    library = ctypes.CDLL(str(path))
    return NativeCore(library, path)
