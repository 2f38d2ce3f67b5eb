"""A minimal FMI 2.0 co-simulation master using only the Python standard library (ctypes).

Usage: python stdlib_host.py FMU_DIR STOP_TIME STEP_SIZE TAU1 TAU2 TAU3

Meant to run in a Python environment without numpy (fmpy needs numpy, so it cannot be
the host there). Loads FMU_DIR/binaries/linux64/<modelIdentifier>.so into this
interpreter, steps from 0 to STOP_TIME (s) at t = n * STEP_SIZE with constant thrust
(N) and prints one JSON object: the outputs at STOP_TIME, whether numpy is importable
in this environment and whether anything imported it.
"""

from __future__ import annotations

import ctypes
import importlib.util
import json
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

OUTPUTS = ("q1", "q2", "q3", "dq1", "dq2", "dq3", "D1", "D2", "D3")

LOGGER = ctypes.CFUNCTYPE(
    None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p
)
ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)


class CallbackFunctions(ctypes.Structure):
    """fmi2CallbackFunctions."""

    _fields_ = (
        ("logger", LOGGER),
        ("allocateMemory", ALLOCATE),
        ("freeMemory", FREE),
        ("stepFinished", ctypes.c_void_p),
        ("componentEnvironment", ctypes.c_void_p),
    )


def _declare(lib: ctypes.CDLL) -> None:
    """The prototypes of the FMI functions this host calls."""
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_char_p,
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_int,
    ]
    for name in ("fmi2SetupExperiment", "fmi2EnterInitializationMode",
                 "fmi2ExitInitializationMode", "fmi2SetReal", "fmi2GetReal", "fmi2DoStep",
                 "fmi2Terminate"):  # fmt: skip
        getattr(lib, name).restype = ctypes.c_int
    lib.fmi2SetupExperiment.argtypes = [
        ctypes.c_void_p,
        ctypes.c_int,
        ctypes.c_double,
        ctypes.c_double,
        ctypes.c_int,
        ctypes.c_double,
    ]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    for name in ("fmi2SetReal", "fmi2GetReal"):
        getattr(lib, name).argtypes = [
            ctypes.c_void_p,
            ctypes.c_void_p,
            ctypes.c_size_t,
            ctypes.c_void_p,
        ]
    for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
                 "fmi2FreeInstance"):  # fmt: skip
        getattr(lib, name).argtypes = [ctypes.c_void_p]


def main(argv: list[str]) -> int:
    """Run the FMU as described in the module docstring; returns the exit code."""
    fmu_dir = Path(argv[1]).resolve()
    stop_time, step = float(argv[2]), float(argv[3])
    tau = [float(x) for x in argv[4:7]]
    root = ET.parse(fmu_dir / "modelDescription.xml").getroot()
    identifier = root.find("CoSimulation").get("modelIdentifier")
    vr = {sv.get("name"): int(sv.get("valueReference")) for sv in root.iter("ScalarVariable")}

    lib = ctypes.CDLL(str(fmu_dir / "binaries" / "linux64" / f"{identifier}.so"))
    _declare(lib)
    real3 = ctypes.c_double * 3
    vr3 = ctypes.c_uint * 3
    messages: list[str] = []
    libc = ctypes.CDLL(None)
    callbacks = CallbackFunctions()
    callbacks.logger = LOGGER(lambda env, inst, status, cat, msg: messages.append(msg.decode()))
    callbacks.allocateMemory = ctypes.cast(libc.calloc, ALLOCATE)
    callbacks.freeMemory = ctypes.cast(libc.free, FREE)
    component = lib.fmi2Instantiate(b"stdlib_host", 1, root.get("guid").encode(),
                                    (fmu_dir / "resources").as_uri().encode(),
                                    ctypes.byref(callbacks), 0, 1)  # fmt: skip
    if not component:
        print(json.dumps({"error": "fmi2Instantiate failed", "messages": messages}))
        return 1
    statuses = []
    try:
        statuses.append(lib.fmi2SetupExperiment(component, 0, 0.0, 0.0, 1, stop_time))
        statuses.append(lib.fmi2EnterInitializationMode(component))
        statuses.append(lib.fmi2ExitInitializationMode(component))
        tau_vrs = vr3(*(vr[f"tau{j}"] for j in (1, 2, 3)))
        for n in range(round(stop_time / step)):
            statuses.append(lib.fmi2SetReal(component, tau_vrs, 3, real3(*tau)))
            statuses.append(lib.fmi2DoStep(component, n * step, step, 1))
        out_vrs = (ctypes.c_uint * len(OUTPUTS))(*(vr[name] for name in OUTPUTS))
        values = (ctypes.c_double * len(OUTPUTS))()
        statuses.append(lib.fmi2GetReal(component, out_vrs, len(OUTPUTS), values))
        statuses.append(lib.fmi2Terminate(component))
    finally:
        lib.fmi2FreeInstance(component)
    print(json.dumps({
        "time": round(stop_time / step) * step,
        "outputs": dict(zip(OUTPUTS, values, strict=True)),
        "worst_status": max(statuses),
        "messages": messages,
        "numpy_importable": importlib.util.find_spec("numpy") is not None,
        "numpy_imported": "numpy" in sys.modules,
        "plant_module": next((getattr(m, "__file__", None) for n, m in sys.modules.items()
                              if n.endswith("_modules.hha_plant")), None),  # the FMU's own
        "plain_hha_plant_imported": "hha_plant" in sys.modules,
        "python": sys.executable,
        "prefix": sys.prefix,
    }))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
