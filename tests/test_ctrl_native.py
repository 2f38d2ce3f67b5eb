"""The controllers' compiled cores against their Python references (``hha_ctrl.native``,
``hha_plant.compiled``): the nominal inverse dynamics and the fuzzy hot path in C give
the same doubles, refuse the same inputs with the same errors, leave the paper scenario's
runs unchanged, and the Python fallback works and says so."""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from helpers import skip_under_python_core
from hypothesis import given, settings
from hypothesis import strategies as st

from hha_ctrl import native, native_law
from hha_ctrl.config import CONTROLLER_NAMES
from hha_ctrl.controllers import make_controller
from hha_ctrl.fuzzy import (
    READINGS,
    SHAPES,
    FuzzyScheduler,
    FuzzySchedulerConfig,
    PartitionCentroid,
    fuzzy_spec,
)
from hha_ctrl.nominal import MassDamperLoad
from hha_plant import ArmParams, ParameterError, check_in_stroke, compiled, inverse_dynamics_of

pytestmark = skip_under_python_core("the Python reference alone was asked for")

P = ArmParams()
PYTHON = inverse_dynamics_of(P)


def _bits(values: tuple[float, ...]) -> list[str]:
    """Exact representation: tells -0.0 from 0.0 and shows nan."""
    return [float(v).hex() for v in values]


def _handed_back(q: object, dq: object, a: object) -> tuple[float, ...]:
    raise AssertionError(f"the C core handed q={q}, dq={dq}, a={a} back to Python")


@pytest.fixture(scope="module")
def c_thrust() -> object:
    """The compiled thrust alone: a hand-back to Python fails the test."""
    core = compiled.core_library()
    assert not isinstance(core, str), core
    return core.inverse_dynamics_of(P, _handed_back)


@pytest.fixture
def core_env() -> Iterator[None]:
    """Restore HHA_CTRL_CORE and the loaders' caches after a test that changes them."""
    saved = os.environ.get(native.CORE_ENVIRONMENT_VARIABLE)
    yield
    if saved is None:
        os.environ.pop(native.CORE_ENVIRONMENT_VARIABLE, None)
    else:
        os.environ[native.CORE_ENVIRONMENT_VARIABLE] = saved
    compiled.load_library.cache_clear()
    compiled.warn_once.cache_clear()


(LO1, HI1), (LO2, HI2), (LO3, HI3) = P.stroke_ranges
positions = st.tuples(*(st.floats(lo, hi) for lo, hi in P.stroke_ranges))
rates = st.tuples(*[st.floats(-3.0, 3.0)] * 3)
accelerations = st.tuples(*[st.floats(-2000.0, 2000.0)] * 3)


@settings(max_examples=400, deadline=None)
@given(positions, rates, accelerations)
def test_nominal_model_in_c_is_the_python_one_bit_for_bit(c_thrust, q, dq, a) -> None:
    assert _bits(c_thrust(q, dq, a)) == _bits(PYTHON(q, dq, a))


@pytest.mark.parametrize("joint", range(3))
@pytest.mark.parametrize("end", [0, 1])
def test_nominal_model_in_c_at_the_stroke_ends(joint: int, end: int, c_thrust) -> None:
    q = [0.25, 0.15, 0.09]
    q[joint] = P.stroke_ranges[joint][end]
    dq, a = (0.3, -0.2, 0.1), (50.0, -20.0, 10.0)
    assert _bits(c_thrust(tuple(q), dq, a)) == _bits(PYTHON(tuple(q), dq, a))


@pytest.mark.parametrize("joint", range(3))
@pytest.mark.parametrize("where", ["below", "above", "nan"])
def test_nominal_model_in_c_refuses_a_pose_outside_a_stroke_naming_the_joint(
    joint: int, where: str
) -> None:
    lo, hi = P.stroke_ranges[joint]
    q = [0.25, 0.15, 0.09]
    q[joint] = {"below": math.nextafter(lo, -1.0), "above": math.nextafter(hi, 1.0),
                "nan": math.nan}[where]  # fmt: skip
    thrust, core = compiled.fastest_inverse_dynamics_of(P, "c")
    assert core == "c"
    with pytest.raises(ParameterError) as raised:
        thrust(tuple(q), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert raised.value.field == f"q{joint + 1}"
    with pytest.raises(ParameterError) as expected:
        check_in_stroke(q, P)
    assert str(raised.value) == str(expected.value)


def test_a_floating_point_exception_hands_the_call_back_to_python() -> None:
    """dq = inf: C flags an invalid operation (inf - inf), Python's arithmetic gives nan
    without raising; the compiled thrust returns what Python gives."""
    calls = []

    def python(q, dq, a):
        calls.append(q)
        return PYTHON(q, dq, a)

    core = compiled.core_library()
    thrust = core.inverse_dynamics_of(P, python)  # type: ignore[union-attr]
    q, a = (0.25, 0.15, 0.09), (1.0, 2.0, 3.0)
    assert _bits(thrust(q, (math.inf, 0.0, 0.0), a)) == _bits(PYTHON(q, (math.inf, 0.0, 0.0), a))
    assert len(calls) == 1
    thrust(q, (0.1, 0.2, 0.3), a)
    assert len(calls) == 1  # a finite motion is computed in C


# --- the fuzzy hot path ------------------------------------------------------------------

PRESETS = [(r, s) for r in READINGS for s in SHAPES]


@pytest.fixture(scope="module")
def schedulers() -> dict[tuple[str, str], FuzzyScheduler]:
    return {p: FuzzyScheduler(FuzzySchedulerConfig.from_reading(*p)) for p in PRESETS}


def _python_lambdas(scheduler: FuzzyScheduler, e, de) -> tuple[float, ...]:
    return tuple(map(scheduler.hot_path.joint, e, de))  # the Python hot path itself


errors = st.tuples(*[st.floats(-0.045, 0.045)] * 3)
error_rates = st.tuples(*[st.floats(-2.5, 2.5)] * 3)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(PRESETS), errors, error_rates)
def test_fuzzy_hot_path_in_c_is_the_python_one_bit_for_bit(schedulers, preset, e, de) -> None:
    scheduler = schedulers[preset]
    assert scheduler.core == "c"
    assert _bits(scheduler.evaluate(e, de)) == _bits(_python_lambdas(scheduler, e, de))


EDGES_E = (-math.inf, -0.05, -0.03, -0.02, -0.01, -1e-300, 0.0, 0.005, 0.01, 0.03, 0.04, math.inf)
EDGES_DE = (-math.inf, -1.8, -1.2, -0.6, 0.0, 0.3, 0.6, 1.2, 1.8, 2.0, math.inf)


@pytest.mark.parametrize("preset", PRESETS, ids=["/".join(p) for p in PRESETS])
def test_fuzzy_hot_path_in_c_on_the_saturated_edges_and_the_peaks(preset, schedulers) -> None:
    """Inputs beyond the universes (saturated), at their ends, on every peak, in between."""
    scheduler = schedulers[preset]
    for e in EDGES_E:
        for de in EDGES_DE:
            es, des = (e, -e, 0.5 * e), (de, 0.0, -de)
            assert _bits(scheduler.evaluate(es, des)) == _bits(_python_lambdas(scheduler, es, des))


def test_fuzzy_hot_path_in_c_hands_a_nan_back_to_python(schedulers) -> None:
    scheduler = schedulers[("split-m2", "equal")]
    with pytest.raises(ValueError) as raised:
        scheduler.evaluate((0.0, math.nan, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(ValueError) as expected:
        _python_lambdas(scheduler, (0.0, math.nan, 0.0), (0.0, 0.0, 0.0))
    assert str(raised.value) == str(expected.value)


def test_fuzzy_schedulers_without_a_hot_path_run_python() -> None:
    discretized = FuzzyScheduler(FuzzySchedulerConfig(defuzzification="discretized"))
    assert discretized.core == "python"
    assert FuzzyScheduler().core == "c"


def test_the_c_struct_matches_the_library() -> None:
    library = native.fuzzy_library()
    assert not isinstance(library, str), library
    assert library.hha_fuzzy_size() == native.ctypes.sizeof(native.FuzzySpec)


@pytest.mark.parametrize("preset", PRESETS, ids=["/".join(p) for p in PRESETS])
def test_the_c_struct_holds_the_public_hot_path_table(preset, schedulers) -> None:
    """The binding copies the frozen table as it is: grids, rules, the closed form's
    coefficients (partition: per set and per pair; translate: peaks and widths)."""
    table = schedulers[preset].hot_path
    assert table is not None
    with pytest.raises(dataclasses.FrozenInstanceError):
        table.n_terms = 3  # type: ignore[misc]
    spec = fuzzy_spec(table)
    assert spec is not None and spec.n_terms == table.n_terms == 7
    for c_grid, grid in ((spec.e, table.error), (spec.r, table.rate)):
        assert (c_grid.lo, c_grid.hi, c_grid.inv_step, c_grid.last) == dataclasses.astuple(grid)
    assert [list(spec.rules[j][:7]) for j in range(7)] == [list(row) for row in table.rules]
    centroid = table.centroid
    if isinstance(centroid, PartitionCentroid):
        assert (preset[1], spec.kind) == ("neighbour", native.PARTITION)
        for name in ("width", "p_coef", "q_coef", "gap", "gap_moment"):
            values = getattr(centroid, name)
            assert tuple(getattr(spec, name)[: len(values)]) == values
    else:
        assert (preset[1], spec.kind) == ("equal", native.TRANSLATE)
        assert tuple(spec.peaks[:7]) == centroid.peaks
        for name in ("wl", "wr", "inv_sum", "x_share", "lo", "hi", "inv_wl", "inv_wr"):
            assert getattr(spec, name) == getattr(centroid, name)



# --- closed loops, cores, fallback ---------------------------------------------------------


def _paper_runs(fmu: Path) -> dict[str, np.ndarray]:
    from hha_experiments.cosim import CosimConfig, simulate

    return {name: simulate(name, fmu, CosimConfig(t_end=4.0)).data for name in CONTROLLER_NAMES}


def test_paper_scenario_unchanged_by_the_compiled_cores(native_fmu_path: Path, core_env) -> None:
    """Every column of every controller's paper-scenario run (4 s, 1 ms) through
    HHA_native: the compiled cores against the Python reference, to the bit."""
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "c"
    assert {make_controller(n).core for n in CONTROLLER_NAMES} == {"c"}
    fast = _paper_runs(native_fmu_path)
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "python"
    assert {make_controller(n).core for n in CONTROLLER_NAMES} == {"python"}
    reference = _paper_runs(native_fmu_path)
    for name in CONTROLLER_NAMES:
        assert len(fast[name]) == 4001
        for column in reference[name].dtype.names:
            assert np.array_equal(fast[name][column], reference[name][column], equal_nan=True), (
                name, column)  # fmt: skip


def test_controller_reports_its_cores(core_env) -> None:
    os.environ.pop(native.CORE_ENVIRONMENT_VARIABLE, None)
    assert make_controller("smc").cores == {"nominal": "c"}
    assert make_controller("fsmc-eso").cores == {"nominal": "c", "fuzzy": "c"}
    assert make_controller("fsmc-eso").core == "c"
    demo = make_controller("fsmc-eso", nominal=MassDamperLoad())
    assert demo.cores == {"nominal": "python", "fuzzy": "c"} and demo.core == "mixed"
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "python"
    assert make_controller("fsmc-eso").cores == {"nominal": "python", "fuzzy": "python"}
    assert native.describe_cores(make_controller("smc").cores) == (
        "python (nominal python; HHA_CTRL_CORE=python)")  # fmt: skip
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "fortran"
    with pytest.raises(ValueError, match="HHA_CTRL_CORE='fortran' is not a core; allowed: auto"):
        make_controller("smc")


def _point_libraries_at(folder: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Path, Path]:
    plant, fuzzy = folder / "hha_step.so", folder / "hha_fuzzy.so"
    monkeypatch.setattr(compiled, "CORE_LIBRARY", plant)
    monkeypatch.setattr(native, "FUZZY_LIBRARY", fuzzy)
    monkeypatch.setattr(native_law, "CONTROLLER_LIBRARY", folder / "hha_controller.so")
    compiled.load_library.cache_clear()
    compiled.warn_once.cache_clear()
    return plant, fuzzy


def test_missing_libraries_fall_back_to_python_and_say_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, core_env
) -> None:
    plant, fuzzy = _point_libraries_at(tmp_path, monkeypatch)
    os.environ.pop(native.CORE_ENVIRONMENT_VARIABLE, None)
    with pytest.warns(compiled.CoreFallbackWarning) as caught:
        controller = make_controller("fsmc-eso")
    messages = [str(w.message) for w in caught]
    assert any(f"{plant} is missing" in m and "hha build-core" in m for m in messages)
    assert any(f"{fuzzy} is missing" in m for m in messages)
    assert controller.cores == {"nominal": "python", "fuzzy": "python"}
    tau = controller.step(0.0, (0.22, 0.17, 0.10), (0.0, 0.0, 0.0)).thrust
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "python"
    assert tau == make_controller("fsmc-eso").step(0.0, (0.22, 0.17, 0.10), (0.0, 0.0, 0.0)).thrust
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "c"
    with pytest.raises(compiled.CoreUnavailableError, match=r"must run compiled, but .* missing"):
        make_controller("smc")


def test_a_library_built_from_other_sources_is_not_used(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, core_env
) -> None:
    built = compiled.CORE_LIBRARY
    plant, _ = _point_libraries_at(tmp_path, monkeypatch)
    shutil.copy2(built, plant)
    shutil.copy2(compiled.digest_record(built), compiled.digest_record(plant))
    os.environ.pop(native.CORE_ENVIRONMENT_VARIABLE, None)
    assert make_controller("smc").core == "c"  # the copy with its record loads
    compiled.load_library.cache_clear()
    compiled.digest_record(plant).write_text("0" * 64 + "\n")  # the sources changed since
    with pytest.warns(compiled.CoreFallbackWarning, match="not built from the C sources beside"):
        assert make_controller("smc").core == "python"
    compiled.load_library.cache_clear()
    compiled.warn_once.cache_clear()  # the same reason again
    compiled.digest_record(plant).unlink()  # a library without its record
    with pytest.warns(compiled.CoreFallbackWarning, match="not built from the C sources beside"):
        assert make_controller("smc").core == "python"


def test_build_core_builds_what_is_missing_or_stale(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, core_env
) -> None:
    from fmu.compiler import build_package_cores

    plant, fuzzy = _point_libraries_at(tmp_path, monkeypatch)
    law = native_law.CONTROLLER_LIBRARY
    assert build_package_cores() == [(plant, True), (fuzzy, True), (law, True)]
    assert build_package_cores() == [(plant, False), (fuzzy, False), (law, False)]
    compiled.digest_record(fuzzy).write_text("0" * 64 + "\n")  # built from other sources
    assert build_package_cores() == [(plant, False), (fuzzy, True), (law, False)]
    for source in sorted(native.SOURCE_DIR.glob("*.[ch]")):
        os.utime(source)  # rewritten unchanged (a checkout): no rebuild
    assert build_package_cores() == [(plant, False), (fuzzy, False), (law, False)]
    assert build_package_cores(force=True) == [(plant, True), (fuzzy, True), (law, True)]
    assert not isinstance(native_law.controller_library(), str)  # the fresh build loads
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "c"
    assert make_controller("fsmc-eso").core == "c"  # the fresh build loads


def test_hha_simulate_prints_the_controller_core(
    native_fmu_path: Path, capsys: pytest.CaptureFixture, core_env
) -> None:
    from hha_cli import main

    os.environ.pop(native.CORE_ENVIRONMENT_VARIABLE, None)
    assert main(["simulate", "--controller", "fsmc-eso", "--t-end", "0.05",
                 "--fmu", str(native_fmu_path)]) == 0  # fmt: skip
    assert "controller core: c (nominal c, fuzzy c)\n" in capsys.readouterr().out
    os.environ[native.CORE_ENVIRONMENT_VARIABLE] = "python"
    assert main(["simulate", "--controller", "smc", "--t-end", "0.05",
                 "--fmu", str(native_fmu_path)]) == 0  # fmt: skip
    assert "controller core: python (nominal python; HHA_CTRL_CORE=python)\n" in (
        capsys.readouterr().out)  # fmt: skip


def test_the_loop_profile_counts_the_compiled_nominal_model(native_fmu_path: Path) -> None:
    from hha_experiments.profile import loop_profile

    assert make_controller("smc").cores == {"nominal": "c"}
    parts = dict(loop_profile(native_fmu_path, "smc", 0.2).parts)
    assert parts["controller: nominal model M0 a + C0 q' + G0"] > 0.0
