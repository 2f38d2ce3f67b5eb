"""The whole control law in C (hha_ctrl/c/hha_controller.c) against the Python the
controller FMU runs (fmu/controller_slave.py's HHAController, i.e.
SlidingModeController.step): the same doubles on closed loops and random states, the
same messages for refused parameters and inputs.

One part is not bit-identical, by construction: the zero-order-hold observer matrices.
Python takes them from scipy.linalg.expm (a Pade approximant of the 5 x 5 augmented
matrix); C uses the closed form of the bandwidth-form observer (a triple pole). Measured
against a 50-digit mpmath expm, relative to each row's largest entry, C's entries are
within 3e-15, scipy's within 2e-14 (at the paper's w0 = 80 rad/s, h = 1 ms: C within 1
ulp of every entry, scipy up to 611 ulps off one;
test_zoh_matrices_match_an_exact_expm_and_scipy). So the ZOH loops are
compared twice: bit for bit with scipy's matrices given to C
(hha_controller_set_observer_matrices), and with C's own matrices within a bound.
The spectral radii of the step checks (numpy.linalg.eigvals in Python) are computed
differently in C; the checks decide the same and the printed radius may differ in its
4th decimal (test_the_step_checks_decide_like_python).
"""

from __future__ import annotations

import ctypes
import math
import os
import re
import shutil
import struct
import subprocess
from pathlib import Path
from typing import Any

import pytest
from helpers import load_script
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from fmu.controller_slave import CONTROLLER_OUTPUTS, VARIABLES, HHAController, build_controller
from hha_ctrl import native, native_law
from hha_ctrl.config import apply_overrides
from hha_ctrl.controllers import SlidingModeController
from hha_ctrl.eso import bandwidth_gains, continuous_matrices, discretize
from hha_ctrl.fuzzy import FuzzyScheduler, fuzzy_spec
from hha_ctrl.native_law import HELD, OK, CompiledController
from hha_plant import PAPER_INITIAL_POSITION, ArmParams, rk4_step
from hha_plant.compiled import core_library
from hha_plant.native_core import FailureStruct

#: Like tests/test_ctrl_native.py: a run that asks for the Python reference alone
#: (``HHA_CTRL_CORE=python``, the mutation tests) has no compiled law to hold to it.
pytestmark = pytest.mark.skipif(
    os.environ.get(native.CORE_ENVIRONMENT_VARIABLE, "").strip().lower() == "python",
    reason="HHA_CTRL_CORE=python: the compiled cores are not built in this run",
)
ROOT = Path(__file__).resolve().parent.parent
H = 1e-3
_Q, _DQ = ("q1", "q2", "q3"), ("dq1", "dq2", "dq3")
_REF = tuple(f"{p}{j}" for p in ("qd", "dqd", "ddqd") for j in (1, 2, 3))
FIXED = {v.name: v for v in VARIABLES if v.kind == "fixed"}


def _bits(values: Any) -> tuple[bytes, ...]:
    return tuple(struct.pack("<d", float(x)) for x in values)


def _same(a: Any, b: Any) -> bool:
    """Bit-identical doubles (so also 0.0 vs -0.0 and NaN payloads count)."""
    return _bits(a) == _bits(b)


def _slave(values: dict[str, Any]) -> tuple[HHAController, str | None]:
    """The Python controller FMU's slave with ``values`` set, initialized."""
    slave = HHAController(instance_name="law", resources=".", visible=False)
    if values:
        slave.write(tuple(values), tuple(values.values()))
    return slave, slave._initialize()


def _python_matrices(slave: HHAController) -> list[tuple[float, ...]]:
    """The observer's (Ad, Bd) per joint as hha_controller.h's 15 numbers."""
    return [(*o.ad[0], *o.ad[1], *o.ad[2], *o.bd[0], *o.bd[1], *o.bd[2])
            for o in slave._controller.observer.joints]  # type: ignore[union-attr]  # fmt: skip


def _pair(values: dict[str, Any], scipy_matrices: bool = True):
    slave, problem = _slave(values)
    assert problem is None, problem
    law = CompiledController(values)
    if scipy_matrices and slave._controller.observer is not None:  # type: ignore[union-attr]
        law.set_observer_matrices(_python_matrices(slave))
    return slave, law


def _fmu_step(slave: HHAController, t: float, q, dq, ref=None) -> tuple[str | None, tuple]:
    slave.write(_Q + _DQ, (*q, *dq))
    if ref is not None:
        slave.write(_REF, tuple(ref))
    problem = slave._compute(t, float(slave.value("sample_period")))
    return problem, (*slave.values(CONTROLLER_OUTPUTS), slave.value("held_steps"))


_ARM = ArmParams()


class _ArmPlant:
    """The HHA arm stepped by the compiled plant core (hha_plant/c/hha_step.c, the same
    doubles as hha_plant.rk4_step: tests/test_native_core.py), one RK4 step per h."""

    def __init__(self) -> None:
        core = core_library()
        assert not isinstance(core, str), core
        self._core, self._plant = core, core.plant(_ARM)
        self._x, self._tau = (ctypes.c_double * 6)(), (ctypes.c_double * 3)()
        self._d, self._why = (ctypes.c_double * 3)(), FailureStruct()

    def __call__(self, t: float, q, dq, tau):
        self._x[:], self._tau[:] = [*q, *dq], list(tau)
        code = self._core.step(ctypes.byref(self._plant), t, H, 1, ctypes.byref(self._tau),
                               ctypes.byref(self._x), ctypes.byref(self._d),
                               ctypes.byref(self._why))  # fmt: skip
        assert code == 0
        return tuple(self._x[0:3]), tuple(self._x[3:6])


def test_the_compiled_plant_steps_like_rk4_step() -> None:
    q, dq, tau = PAPER_INITIAL_POSITION, (0.01, -0.02, 0.03), (200.0, 98.0, 110.0)
    r = rk4_step(0.0, q, dq, tau, H, _ARM)
    q2, dq2 = _ArmPlant()(0.0, q, dq, tau)
    assert _same((*r.q, *r.dq), (*q2, *dq2))


def _mass_damper_plant(t: float, q, dq, tau):
    """A plant the mass-damper-load model does not know exactly (semi-implicit Euler)."""
    acc = tuple((tau[i] - 0.4 * dq[i] - 2.0) / 1.3 for i in range(3))
    dq2 = tuple(dq[i] + H * acc[i] for i in range(3))
    return tuple(q[i] + H * dq2[i] for i in range(3)), dq2


def _closed_loop(values: dict[str, Any], seconds: float, plant=None,
                 scipy_matrices: bool = True, reference=None) -> float:  # fmt: skip
    """Run the FMU slave in the loop, feed the C law the same q, dq; the largest
    |difference| of the outputs (asserting bit identity when it must be 0)."""
    slave, law = _pair(values, scipy_matrices)
    plant = plant or _ArmPlant()
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    worst = 0.0
    for n in range(round(seconds / H)):
        t = n * H
        ref = reference(t) if reference else None
        problem, python = _fmu_step(slave, t, q, dq, ref)
        code, out, why = law.step(t, q, dq, ref)
        assert problem is None and code == OK, (problem, why)
        c = (*out.fmu_outputs(), out.held_steps)
        worst = max(worst, max(abs(a - b) for a, b in zip(python, c, strict=True)))
        if scipy_matrices:
            assert _same(python, c), (t, python, c)
        q, dq = plant(t, q, dq, python[0:3])
    return worst


# ------------------------------------------------------------------ generated, built


def test_regenerating_the_tables_gives_the_committed_file() -> None:
    module = load_script("controller_tables")
    committed = (ROOT / "hha_ctrl" / "c" / "hha_controller_tables.c").read_text()
    assert module.generated() == committed, "run python scripts/controller_tables.py"


@pytest.fixture(scope="module")
def law_objects(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path]]:
    """law_sources() copied flat into one folder and compiled there (C99, -pedantic, -Wall
    -Wextra -Werror, no contraction, position independent): (folder, object files)."""
    gcc = shutil.which("gcc")
    assert gcc is not None, "needs gcc"
    folder = tmp_path_factory.mktemp("law")
    for source in native_law.law_sources():
        shutil.copy2(source, folder / source.name)
    sources = [folder / s.name for s in native_law.LAW_C_FILES]
    subprocess.run(
        [gcc, "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-O2",
         "-fPIC", f"-I{folder}", "-c", *map(str, sources)],
        check=True, capture_output=True, text=True, cwd=folder,
    )  # fmt: skip
    return folder, [s.with_suffix(".o") for s in sources]


def test_law_sources_alone_compile_warning_free(law_objects: tuple[Path, list[Path]]) -> None:
    """law_sources() is complete: built alone, into a library whose structs match."""
    folder, objects = law_objects
    library = folder / "law.so"
    subprocess.run(["gcc", "-shared", "-o", str(library), *map(str, objects), "-lm"], check=True)
    loaded = ctypes.CDLL(str(library))
    loaded.hha_controller_params_size.restype = ctypes.c_size_t
    assert loaded.hha_controller_params_size() == ctypes.sizeof(native_law.Params)


_HOST = r"""
#include <stdio.h>
#include "hha_controller.h"
/* The paper's FSMC-ESO at its start values, fed q, dq from stdin (t q1 q2 q3 dq1 dq2 dq3
 * per line); prints tau, S, z3, lambda, e, qref and held_steps as hex doubles. */
int main(void) {
    hha_controller_params p;
    static hha_controller c;
    hha_controller_output out;
    char why[512];
    double t, q[3], dq[3];
    hha_controller_default_params(&p);
    if (hha_controller_init(&c, &p, why, sizeof why)) return printf("init: %s\n", why), 1;
    while (scanf("%lf %lf %lf %lf %lf %lf %lf", &t, q, q + 1, q + 2, dq, dq + 1, dq + 2) == 7) {
        int code = hha_controller_step(&c, t, q, dq, NULL, &out, why, sizeof why);
        const double *v[6] = {out.tau, out.S, out.z3, out.lambda, out.e, out.qref};
        for (int i = 0; i < 6; i++) printf("%a %a %a ", v[i][0], v[i][1], v[i][2]);
        printf("%d %d\n", out.held_steps, code);
    }
    return 0;
}
"""


def test_a_c_host_without_python_steps_like_the_fmu(law_objects: tuple[Path, list[Path]]) -> None:
    """law_sources() and a 20-line C main, run under ``env -i``: the FMU's outputs, bit for
    bit, on a paper-scenario loop (no Python, numpy or scipy in the C law)."""
    folder, objects = law_objects
    (folder / "host.c").write_text(_HOST)
    subprocess.run(
        ["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-ffp-contract=off", "-O2",
         f"-I{folder}", "-o", str(folder / "host"), str(folder / "host.c"),
         *map(str, objects), "-lm"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    slave, _ = _slave({})
    plant, lines, expected = _ArmPlant(), [], []
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    for n in range(300):
        lines.append(" ".join(repr(x) for x in (n * H, *q, *dq)))
        problem, python = _fmu_step(slave, n * H, q, dq)
        assert problem is None
        expected.append(python)
        q, dq = plant(n * H, q, dq, python[0:3])
    run = subprocess.run(
        ["env", "-i", str(folder / "host")], input="\n".join(lines) + "\n",
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    got = [row.split() for row in run.stdout.splitlines()]
    assert len(got) == len(expected)
    for row, python in zip(got, expected, strict=True):
        assert row[-1] == "0"
        c = (*(float.fromhex(x) for x in row[:18]), int(row[18]))
        assert _same(python, c)


def test_the_library_is_built_and_its_defaults_are_the_fmu_start_values() -> None:
    library = native_law.controller_library()
    assert not isinstance(library, str), library
    params = native_law.params_from_values(library, {})
    for name, var in FIXED.items():
        base, joint = name[:-1], name[-1]
        value = getattr(params, base)[int(joint) - 1] if joint in "123" and hasattr(
            params, base) else getattr(params, name)  # fmt: skip
        assert value == var.start, name
    assert params.fuzzy_scale == 1.0


# ------------------------------------------------------------- closed loops, bit for bit


@pytest.mark.parametrize("kind", [1, 2, 3])
def test_paper_scenario_closed_loop_is_bit_identical(kind: int) -> None:
    """The paper's three runs (4 s, h = 1 ms, Euler ESO, the default fuzzy preset)."""
    assert _closed_loop({"kind": kind}, 4.0) == 0.0


@pytest.mark.parametrize("kind", [1, 2, 3])
def test_zoh_closed_loop(kind: int) -> None:
    """ZOH: bit-identical with scipy's matrices; with C's own (closed form) the thrust
    differs by scipy's rounding only."""
    values = {"kind": kind, "eso_discretization": 2}
    assert _closed_loop(values, 1.0) == 0.0
    assert _closed_loop(values, 1.0, scipy_matrices=False) <= 1e-8  # N (2.8e-10 N over 4 s)


@pytest.mark.parametrize("reading", [1, 2, 3, 4])
@pytest.mark.parametrize("shape", [1, 2])
def test_every_fuzzy_preset_closed_loop_is_bit_identical(reading: int, shape: int) -> None:
    assert _closed_loop({"kind": 3, "fuzzy_reading": reading, "fuzzy_shape": shape}, 1.0) == 0.0


@pytest.mark.parametrize("kind", [1, 2, 3])
def test_mass_damper_load_model_closed_loop_is_bit_identical(kind: int) -> None:
    values = {"kind": kind, "nominal_model": 2, "nominal_mass1": 1.2, "nominal_mass2": 0.8,
              "nominal_mass3": 1.5, "nominal_damping1": 0.3, "nominal_load2": -1.5,
              "nominal_load3": 2.5, "boundary_layer": 0.05}  # fmt: skip
    assert _closed_loop(values, 1.0, plant=_mass_damper_plant) == 0.0


def test_trajectory_inputs_and_a_changed_arm_model_are_bit_identical() -> None:
    def reference(t: float) -> tuple[float, ...]:
        s, c = math.sin(2.0 * t), math.cos(2.0 * t)
        return (0.24 + 0.02 * s, 0.16 - 0.02 * c, 0.1 + 0.01 * s,
                0.04 * c, 0.04 * s, 0.02 * c, -0.08 * s, 0.08 * c, -0.04 * s)  # fmt: skip

    values = {"kind": 3, "use_trajectory_inputs": True, "nominal_payload_mass": 0.4,
              "nominal_mass_scale": 1.15, "fuzzy_reading": 1, "fuzzy_shape": 1}  # fmt: skip
    assert _closed_loop(values, 1.0, reference=reference) == 0.0


# ---------------------------------------------------------------- properties, random


_JOINT = st.tuples(st.floats(0.5, 100.0), st.floats(0.2, 50.0), st.floats(0.1, 60.0),
                   st.floats(0.1, 60.0), st.floats(5.0, 500.0))  # fmt: skip


@st.composite
def _parameters(draw: st.DrawFn) -> dict[str, Any]:
    values: dict[str, Any] = {
        "kind": draw(st.integers(1, 3)), "eso_discretization": draw(st.integers(1, 2)),
        "sample_period": draw(st.floats(1e-4, 4e-3)),
        "boundary_layer": draw(st.one_of(st.just(0.0), st.floats(1e-3, 1.0))),
        "fuzzy_reading": draw(st.integers(1, 4)), "fuzzy_shape": draw(st.integers(1, 2)),
        "nominal_model": draw(st.integers(1, 2)),
        "nominal_payload_mass": draw(st.floats(0.0, 2.0)),
        "nominal_mass_scale": draw(st.floats(0.5, 2.0)),
    }  # fmt: skip
    for j in (1, 2, 3):
        K, k, lam1, lam2, w = draw(_JOINT)
        values.update({f"surface_gain{j}": K, f"reaching_gain{j}": k,
                       f"switching_gain_smc{j}": lam1, f"switching_gain_smc_eso{j}": lam2,
                       f"eso_bandwidth{j}": w, f"nominal_mass{j}": draw(st.floats(0.2, 5.0)),
                       f"nominal_damping{j}": draw(st.floats(0.0, 10.0)),
                       f"nominal_load{j}": draw(st.floats(-20.0, 20.0))})  # fmt: skip
    return values


_STROKE = st.tuples(st.floats(0.185, 0.315), st.floats(0.085, 0.215), st.floats(0.04, 0.14))
_VELOCITY = st.tuples(*(st.floats(-2.0, 2.0),) * 3)


def _radius_free(message: str) -> str:
    return re.sub(r"spectral radius \d+\.\d{4}", "spectral radius R", message)


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_parameters(), st.lists(st.tuples(st.floats(0.0, 10.0), _STROKE, _VELOCITY),
                               min_size=1, max_size=4))  # fmt: skip
def test_random_gains_and_states_step_like_the_fmu(values: dict[str, Any], states: list) -> None:
    """Any accepted parameters, any measured states: the same outputs, bit for bit (ZOH
    with scipy's matrices); refused parameters: the same message."""
    slave, problem = _slave(values)
    try:
        law = CompiledController(values)
        refused = None
    except ValueError as exc:
        refused = str(exc)
    assert (problem is None) == (refused is None), (problem, refused)
    event("refused" if problem is not None else "accepted")
    if problem is not None:
        assert _radius_free(problem) == _radius_free(refused)  # type: ignore[arg-type]
        return
    if slave._controller.observer is not None:  # type: ignore[union-attr]
        law.set_observer_matrices(_python_matrices(slave))
    for t, q, dq in states:
        python_problem, python = _fmu_step(slave, t, q, dq)
        code, out, why = law.step(t, q, dq)
        assert python_problem is None and code == OK, (python_problem, why)
        assert _same(python, (*out.fmu_outputs(), out.held_steps))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 3), st.floats(0.0, 4.0), _STROKE, _VELOCITY)
def test_every_control_signal_matches_sliding_mode_controller_step(kind, t, q, dq) -> None:
    """de, z1, z2 (and the rest) against SlidingModeController.step's ControlSignals."""
    values = {name: var.start for name, var in FIXED.items()} | {"kind": kind}
    controller, _ = build_controller(values)
    law = CompiledController({"kind": kind})
    for step in range(3):
        s = controller.step(t + step * H, q, dq)
        code, out, _ = law.step(t + step * H, q, dq)
        assert code == OK
        observed = controller.observer is not None
        assert _same(s.thrust, out.tau) and _same(s.surface, out.S)
        assert _same(s.error, out.e) and _same(s.error_rate, out.de)
        assert _same(s.desired, out.qref) and _same(s.switching_gain, out.lambda_)
        assert _same(s.position_estimate, out.z1) and _same(s.velocity_estimate, out.z2)
        assert _same(s.disturbance_estimate if observed else (0.0,) * 3, out.z3)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 4), st.integers(1, 2), st.floats(0.05, 20.0),
       st.tuples(*(st.floats(-0.05, 0.05),) * 3), _VELOCITY)  # fmt: skip
def test_a_scaled_fuzzy_preset_matches_the_fuzzy_scale_override(reading, shape, scale, e, de):
    """fuzzy_scale (hha_ctrl.config's override, not an FMU parameter) scales the sets the
    same way."""
    values = {name: var.start for name, var in FIXED.items()}
    values |= {"fuzzy_reading": reading, "fuzzy_shape": shape, "nominal_model": 2}
    base, nominal = build_controller(values)
    config = apply_overrides(base.config, {"fuzzy_scale": scale})
    controller = SlidingModeController(config, H, base.trajectory, nominal)
    law = CompiledController({"fuzzy_reading": reading, "fuzzy_shape": shape,
                              "nominal_model": 2, "fuzzy_scale": scale})  # fmt: skip
    qd = controller.trajectory.evaluate(0.0)
    q = tuple(qd[0][i] - e[i] for i in range(3))
    dq = tuple(qd[1][i] - de[i] for i in range(3))
    s = controller.step(0.0, q, dq)
    code, out, why = law.step(0.0, q, dq)
    assert code == OK, why
    assert _same(s.switching_gain, out.lambda_) and _same(s.thrust, out.tau)


def _python_fuzzy_spec(scheduler: FuzzyScheduler) -> native.FuzzySpec:
    """The struct hha_ctrl.fuzzy.compiled.fuzzy_spec fills from the scheduler's public
    hot-path table for its C hot path."""
    assert scheduler.hot_path is not None
    spec = fuzzy_spec(scheduler.hot_path)
    assert spec is not None
    return spec


def _c_fuzzy(law: CompiledController) -> native.FuzzySpec:
    offset = ctypes.sizeof(native_law.Params) + 8 * (3 + 45)
    return native.FuzzySpec.from_buffer_copy(law.snapshot(), offset)


@pytest.mark.parametrize("reading", [1, 2, 3, 4])
@pytest.mark.parametrize("shape", [1, 2])
def test_the_c_fuzzy_table_is_the_one_native_py_fills(reading: int, shape: int) -> None:
    """The hha_fuzzy struct C builds for a preset, field by field, is what
    hha_ctrl.fuzzy.compiled.fuzzy_spec fills from the Python scheduler's hot-path table."""
    slave, _ = _slave({"fuzzy_reading": reading, "fuzzy_shape": shape})
    python = _python_fuzzy_spec(slave._controller._scheduler)  # type: ignore[union-attr]
    c = _c_fuzzy(CompiledController({"fuzzy_reading": reading, "fuzzy_shape": shape}))
    for name, _ in native.FuzzySpec._fields_:
        a, b = getattr(python, name), getattr(c, name)
        if hasattr(a, "inv_step"):  # an input grid
            assert (a.lo, a.hi, a.inv_step, a.last) == (b.lo, b.hi, b.inv_step, b.last), name
        elif name == "rules":
            assert [list(r) for r in a] == [list(r) for r in b]
        elif isinstance(a, float | int):
            assert _same([a], [b]), name
        else:
            assert _same(a, b), name


@settings(max_examples=50, deadline=None)
@given(st.floats(1e-3, 1e3), st.floats(0.0, 1e3))
def test_arm_coefficients_match_arm_params(mass_scale: float, payload: float) -> None:
    library = native_law.controller_library()
    out = (ctypes.c_double * 28)()
    library.hha_ctrl_arm_coefficients(  # type: ignore[union-attr]
        ctypes.c_double(mass_scale), ctypes.c_double(payload), out
    )
    python = ArmParams().replace(mass_scale=mass_scale, payload_mass=payload).coefficients
    assert _same(python, out)


# ------------------------------------------------------------------- the ZOH matrices


def _exact_zoh(w: float, h: float) -> list[float]:
    import mpmath

    mpmath.mp.dps = 50
    a, b = continuous_matrices(bandwidth_gains(w))
    m = mpmath.zeros(5, 5)
    for i in range(3):
        for j in range(3):
            m[i, j] = mpmath.mpf(a[i][j]) * mpmath.mpf(h)
        for j in range(2):
            m[i, 3 + j] = mpmath.mpf(b[i][j]) * mpmath.mpf(h)
    e = mpmath.expm(m)
    return [float(e[i, j]) for i in range(3) for j in range(3)] + [
        float(e[i, 3 + j]) for i in range(3) for j in range(2)]  # fmt: skip


def _c_matrices(law: CompiledController) -> list[tuple[float, ...]]:
    offset = ctypes.sizeof(native_law.Params) + 8 * 3
    flat = struct.unpack_from("<45d", law.snapshot(), offset)
    return [flat[15 * j : 15 * j + 15] for j in range(3)]


@pytest.mark.parametrize(("w", "h"), [(80.0, 1e-3), (60.0, 1e-3), (80.0, 5e-3), (60.0, 1e-4),
                                      (300.0, 2e-3), (5.0, 1e-3)])  # fmt: skip
def test_zoh_matrices_match_an_exact_expm_and_scipy(w: float, h: float) -> None:
    """Against a 50-digit expm, relative to the largest entry of each row of Ad, Bd: C's
    closed form within 1e-14 (measured <= 2.9e-15; 1 ulp per entry at the paper's
    bandwidths), scipy's within 1e-13 (measured <= 2e-14, up to 611 ulps in an entry), so
    C and scipy agree to 1e-12."""
    law = CompiledController(
        {
            "kind": 2,
            "eso_discretization": 2,
            "sample_period": h,
            "eso_bandwidth1": w,
            "eso_bandwidth2": w,
            "eso_bandwidth3": w,
        }
    )
    c = _c_matrices(law)[0]
    o = discretize(bandwidth_gains(w), h, "zoh")
    scipy = (*o.ad[0], *o.ad[1], *o.ad[2], *o.bd[0], *o.bd[1], *o.bd[2])
    exact = _exact_zoh(w, h)
    for row in (range(0, 3), range(3, 6), range(6, 9), range(9, 11), range(11, 13),
                range(13, 15)):  # fmt: skip
        scale = max(abs(exact[i]) for i in row)
        for i in row:
            assert abs(c[i] - exact[i]) <= 1e-14 * scale
            assert abs(scipy[i] - exact[i]) <= 1e-13 * scale
            assert abs(c[i] - scipy[i]) <= 1e-12 * scale
    if (w, h) == (80.0, 1e-3):
        assert all(abs(a - b) <= math.ulp(b) for a, b in zip(c, exact, strict=True))


# ------------------------------------------------------------------ refusals, messages


def _bad_values(name: str) -> list[Any]:
    var = FIXED[name]
    if var.type_name == "Integer":
        return [var.min - 1, var.max + 1]
    if var.type_name != "Real":
        return []
    out = [math.nan, math.inf, -math.inf]
    if var.min is not None or name.startswith(("sample", "surface", "reaching", "switching",
                                                "eso_band", "nominal_mass")):  # fmt: skip
        out += [-1.5, -1e-300]
    if name.startswith(("sample", "surface", "reaching", "switching", "eso_band",
                        "nominal_mass")):  # fmt: skip
        out.append(0.0)
    return out


@pytest.mark.parametrize("name", sorted(FIXED))
def test_every_refused_parameter_gives_the_fmu_message(name: str) -> None:
    for bad in _bad_values(name):
        _, problem = _slave({name: bad})
        assert problem is not None
        with pytest.raises(ValueError) as caught:
            CompiledController({name: bad})
        assert str(caught.value) == problem, (name, bad)


@pytest.mark.parametrize("values", [
    {"kind": 2, "eso_bandwidth2": 2500.0},                     # Euler w0 h >= 2
    {"kind": 3, "eso_bandwidth1": 1e103},                      # w0^3 overflows
    {"kind": 1, "eso_bandwidth3": 1e-110},                     # w0^3 underflows to 0
    {"kind": 1, "sample_period": 0.2},                         # the SMC loop at a long step
    {"kind": 3, "surface_gain2": 900.0, "sample_period": 4e-3},  # the ESO loop
])  # fmt: skip
def test_observer_and_step_refusals_give_the_fmu_message(values: dict[str, Any]) -> None:
    _, problem = _slave(values)
    assert problem is not None
    with pytest.raises(ValueError) as caught:
        CompiledController(values)
    assert _radius_free(str(caught.value)) == _radius_free(problem)


def test_the_step_checks_decide_like_python() -> None:
    """Sample periods around the SMC loop's and the Euler ESO's limits: C accepts exactly
    what Python accepts (the radius printed may differ in the 4th decimal: <= 1e-3)."""
    for h in (0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35):
        for values in ({"kind": 1, "sample_period": h}, {"kind": 2, "sample_period": h / 50}):
            _, problem = _slave(values)
            try:
                CompiledController(values)
                refused = None
            except ValueError as exc:
                refused = str(exc)
            assert (problem is None) == (refused is None), (values, problem, refused)
            if problem is not None:
                ours = float(re.search(r"radius (\d+\.\d+)", refused).group(1))  # type: ignore[arg-type, union-attr]
                theirs = float(re.search(r"radius (\d+\.\d+)", problem).group(1))  # type: ignore[union-attr]
                assert abs(ours - theirs) <= 1e-3


def test_the_discretized_centroid_is_refused_with_a_clear_message() -> None:
    _, problem = _slave({"fuzzy_defuzzification": 2})
    assert problem is None  # Python runs it
    with pytest.raises(
        ValueError,
        match=r"fuzzy_defuzzification = 2 \(discretized\) is not "
        r"available in the C controller: only 1 = exact",
    ):
        CompiledController({"fuzzy_defuzzification": 2})


def test_refused_inputs_and_step_sizes_give_the_fmu_messages() -> None:
    values = {"kind": 3, "use_trajectory_inputs": True}
    slave, law = _pair(values)
    ref = (0.25, 0.15, 0.12, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    for index in range(15):
        for bad in (math.nan, math.inf, -math.inf):
            inputs = [*q, *dq, *ref]
            inputs[index] = bad
            problem, _ = _fmu_step(slave, 0.0, inputs[0:3], inputs[3:6], inputs[6:])
            code, _, why = law.step(0.0, inputs[0:3], inputs[3:6], inputs[6:])
            assert code == native_law.ERROR and why == problem
    code, _, why = law.step(0.0, q, dq, None)
    assert code == native_law.ERROR and "no qd, dqd, ddqd were given" in why
    slave.write(_Q + _DQ + _REF, (*q, *dq, *ref))
    assert law.check_step_size(1.5e-3) == slave._compute(0.0, 1.5e-3) is not None
    assert law.check_step_size(2e-3) is None  # a whole multiple: 2 samples
    assert law.check_step_size(H * (1 + 1e-12)) is None


@pytest.mark.parametrize(("model", "speed"), [(2, 1e308), (1, 1e200), (1, 1e154)])
def test_a_non_finite_thrust_is_refused_and_the_state_kept(model: int, speed: float) -> None:
    """Huge velocities overflow the nominal model's arithmetic: refused, as Python."""
    values = {"kind": 2, "nominal_model": model}
    slave, law = _pair(values)
    q = PAPER_INITIAL_POSITION
    problem, _ = _fmu_step(slave, 0.0, q, (speed, 0.0, 0.0))
    code, _, why = law.step(0.0, q, (speed, 0.0, 0.0))
    assert problem is not None and problem.startswith("the thrust is not finite")
    assert code == native_law.ERROR and why == problem
    for n in range(3):  # the observer was not started by the refused step: both agree
        problem, python = _fmu_step(slave, n * H, q, (0.01, 0.0, -0.01))
        code, out, _ = law.step(n * H, q, (0.01, 0.0, -0.01))
        assert problem is None and code == OK and _same(python, (*out.fmu_outputs(), 0))


def test_a_q_outside_the_arm_model_holds_the_thrust_like_the_fmu() -> None:
    slave, law = _pair({"kind": 3})
    q, dq = PAPER_INITIAL_POSITION, (0.0, 0.0, 0.0)
    for n, pose in enumerate([q, (0.5, 0.17, 0.1), (0.22, 0.17, math.nextafter(0.04, 0)), q]):
        problem, python = _fmu_step(slave, n * H, pose, dq)
        code, out, why = law.step(n * H, pose, dq)
        assert problem is None
        c = (*out.fmu_outputs(), out.held_steps)
        assert _same(python, c)
        if pose is not q:
            from hha_ctrl.nominal import measurement_problem

            assert code == HELD and why == measurement_problem(_ARM, pose)
    assert out.held_steps == 2


def test_a_snapshot_restores_the_state() -> None:
    law = CompiledController({"kind": 3})
    q, dq = PAPER_INITIAL_POSITION, (0.01, -0.02, 0.0)
    law.step(0.0, q, dq)
    saved = law.snapshot()
    first = [law.step(n * H, q, dq)[1].fmu_outputs() for n in range(1, 4)]
    law.restore(saved)
    again = [law.step(n * H, q, dq)[1].fmu_outputs() for n in range(1, 4)]
    assert first == again
