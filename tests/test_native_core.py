"""The C plant core against the Python plant (issue #11): the same numbers.

The compiled step (``hha_plant/c``) mirrors ``hha_plant.rk4_step`` operation for
operation; the issue asks for max |dq| <= 1e-12 m and |dq'| <= 1e-10 m/s. On this
platform the two agree to the last bit, which the tests also record.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

import hha_plant as hp
from hha_plant import native_core

TOL_Q, TOL_DQ = 1e-12, 1e-10  # m, m/s (issue #11)


@pytest.fixture(scope="module")
def core(tmp_path_factory: pytest.TempPathFactory) -> native_core.NativeCore:
    """The plant step compiled into a shared library and loaded through ctypes."""
    from fmu.compiler import build_core_library

    path = tmp_path_factory.mktemp("core") / native_core.library_name()
    return native_core.load_core(build_core_library(path))


def c_step(core: native_core.NativeCore, plant, t: float, x: tuple, tau: tuple, h: float,
           substeps: int = 1) -> tuple[int, tuple]:  # fmt: skip
    state = (ctypes.c_double * 6)(*x)
    thrust = (ctypes.c_double * 3)(*tau)
    d = (ctypes.c_double * 3)()
    why = native_core.FailureStruct()
    code = core.step(ctypes.byref(plant), t, h, substeps, thrust, state, d, ctypes.byref(why))
    return code, tuple(state)


def reversal_profile(t: float, q0: tuple, p: hp.ArmParams) -> tuple[float, float, float]:
    """Open-loop thrust, N: the static balance at q0 plus sines at 3, 4 and 7 Hz of 8, 9
    and 6 N times the disturbance gain (at least 0.4), beyond the Coulomb force, so the
    tubes reverse, stick and break away again and again."""
    g = hp.gravity_vector(q0, p)
    d = hp.disturbance(q0, (0.0, 0.0, 0.0), p.disturbance_gain)
    a = max(p.disturbance_gain, 0.4)
    return (
        g[0] + d[0] + a * 8.0 * math.sin(2 * math.pi * 3 * t),
        g[1] + d[1] - a * 9.0 * math.sin(2 * math.pi * 4 * t + 1.0),
        g[2] + d[2] + a * 6.0 * math.sin(2 * math.pi * 7 * t + 2.0),
    )


@pytest.mark.parametrize("gain", [0.0, 0.3, 0.5, 1.0, 2.0])
@pytest.mark.parametrize("substeps", [1, 3])
def test_open_loop_profile_full_of_reversals(core, gain: float, substeps: int) -> None:
    """1 s at 1 ms (0.3 s without eq. (20): the held pose is unstable), each step from the
    same state through both cores."""
    p = hp.ArmParams(disturbance_gain=gain)
    plant = core.plant(p)
    q0 = (0.25, 0.15, 0.09)
    x_py = x_c = (*q0, 0.0, 0.0, 0.0)
    rows_py, rows_c = [x_py], [x_c]
    for n in range(1000 if gain else 300):
        t = n * 1e-3
        tau = reversal_profile(t, q0, p)
        r = hp.rk4_step(t, x_py[:3], x_py[3:], tau, 1e-3, p, substeps)
        x_py = (*r.q, *r.dq)
        code, x_c = c_step(core, plant, t, x_c, tau, 1e-3, substeps)
        assert code == native_core.STEP_OK
        rows_py.append(x_py)
        rows_c.append(x_c)
    py, c = np.array(rows_py), np.array(rows_c)
    assert np.abs(py[:, :3] - c[:, :3]).max() <= TOL_Q
    assert np.abs(py[:, 3:] - c[:, 3:]).max() <= TOL_DQ
    assert np.array_equal(py, c)  # in fact bit-identical
    if gain > 0:  # every tube reverses and sticks many times
        assert ((np.diff(np.sign(py[:, 3:]), axis=0) != 0).sum(axis=0) >= 9).all()
        assert ((py[:, 3:] == 0.0).sum(axis=0) >= 5).all()


def test_refusals_match_the_python_plant(core) -> None:
    """Leaving the stroke, and non-finite or bad arguments: the C core refuses what the
    Python plant refuses and leaves the state as it was."""
    p = hp.ArmParams()
    plant = core.plant(p)
    x = (0.314, 0.17, 0.1, 0.0, 0.0, 0.0)
    with pytest.raises(hp.StrokeRangeError):
        hp.rk4_step(0.0, x[:3], x[3:], (30000.0, 0.0, 0.0), 1e-3, p)
    code, after = c_step(core, plant, 0.0, x, (30000.0, 0.0, 0.0), 1e-3)
    assert code in (native_core.STEP_LEFT_STROKE, native_core.STEP_NOT_ASSEMBLED)
    assert after == x
    for tau, h, substeps in [((math.nan, 0, 0), 1e-3, 1), ((0, 0, 0), 0.0, 1),
                             ((0, 0, 0), math.inf, 1), ((0, 0, 0), 1e-3, 0)]:  # fmt: skip
        code, after = c_step(core, plant, 0.0, x, tau, h, substeps)
        assert code == native_core.STEP_BAD_ARGUMENT and after == x


@pytest.fixture(scope="module")
def paper_runs(hha_fmu_path: Path) -> dict[str, dict[str, np.ndarray]]:
    """The paper scenario (4 s, 1 ms) per controller through the pythonfmu FMU on its C
    core and on its Python core (``HHA_FMU_CORE=python``)."""
    import os

    from hha_ctrl.controllers import CONTROLLER_NAMES, make_controller
    from hha_experiments.cosim import CosimConfig, run_cosimulation

    runs: dict[str, dict[str, np.ndarray]] = {"c": {}, "python": {}}
    for core_name in runs:
        os.environ["HHA_FMU_CORE"] = core_name
        try:
            for name in CONTROLLER_NAMES:
                result = run_cosimulation(hha_fmu_path, make_controller(name), CosimConfig())
                runs[core_name][name] = result.data
        finally:
            del os.environ["HHA_FMU_CORE"]
    return runs


@pytest.mark.parametrize("controller", ["smc", "smc-eso", "fsmc-eso"])
def test_paper_scenario_c_core_equals_python_core(paper_runs, controller: str) -> None:
    c, py = paper_runs["c"][controller], paper_runs["python"][controller]
    assert len(c) == len(py) == 4001
    dq = np.array([[row[f"q{j}"] for j in (1, 2, 3)] for row in (c, py)])
    dv = np.array([[row[f"dq{j}"] for j in (1, 2, 3)] for row in (c, py)])
    assert np.abs(dq[0] - dq[1]).max() <= TOL_Q
    assert np.abs(dv[0] - dv[1]).max() <= TOL_DQ
    assert all(np.array_equal(c[n], py[n], equal_nan=True) for n in c.dtype.names)  # bitwise
    velocity = np.stack([py[f"dq{j}"] for j in (1, 2, 3)], axis=1)
    assert (np.diff(np.sign(velocity), axis=0) != 0).sum() > 10  # it reverses
    assert (velocity == 0.0).any()  # and sticks (the tubes start at rest)
