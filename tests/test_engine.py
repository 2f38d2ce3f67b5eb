"""The compiled closed loop (hha_experiments/engine.py, hha_experiments/c/hha_loop.c)
against the co-simulation through HHA_native.fmu, which stays the reference: every column
of every row bit for bit (max |dq| = 0 and the rest) on the paper scenario for each
controller and on 20 random sweep cases (payload, mass scale, disturbance gain, initial
state, gains); the metrics from C's accumulators within 1e-12 relative of
hha_experiments.metrics.joint_metrics on the co-simulation's rows; divergence at the same
step with the plant's own words.
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from hha_ctrl import native
from hha_ctrl.config import default_config
from hha_ctrl.controllers import SlidingModeController
from hha_experiments.cosim import CosimConfig, CosimResult, CoSimulation, PlantSettings
from hha_experiments.engine import engine_problem, run_compiled
from hha_experiments.metrics import JointMetrics, joint_metrics
from hha_experiments.results import COLUMNS
from hha_experiments.sweep import RandomAxis, SweepSpec, controller_config, cosim_config
from hha_experiments.sweep.spec import SweepCase, expand_cases
from hha_vocabulary import CONTROLLER_NAMES

pytestmark = pytest.mark.skipif(
    os.environ.get(native.CORE_ENVIRONMENT_VARIABLE, "").strip().lower() == "python",
    reason="HHA_CTRL_CORE=python: the compiled cores are not built in this run",
)

#: 20 random cases over the plant, the initial state and the gains (common random numbers
#: across the controllers), short enough for the suite and long enough to reach the
#: metrics windows; a disturbance gain up to 6 drives some of them out of a stroke.
RANDOM = SweepSpec(
    random=(
        RandomAxis("payload_mass", "uniform", (0.0, 1.5)),
        RandomAxis("mass_scale", "uniform", (0.7, 1.4)),
        RandomAxis("disturbance_gain", "uniform", (0.0, 6.0)),
        RandomAxis("q1_0", "uniform", (0.2, 0.3)),
        RandomAxis("q3_0", "uniform", (0.06, 0.12)),
        RandomAxis("dq2_0", "normal", (0.0, 0.05)),
        RandomAxis("K", "uniform", (20.0, 40.0)),
        RandomAxis("eso_bandwidth", "loguniform", (40.0, 120.0)),
        RandomAxis("fuzzy_scale", "uniform", (0.5, 1.5)),
    ),
    samples=7, seed=24, t_end=1.5,
)  # fmt: skip


@pytest.fixture(scope="module")
def fmu_path() -> Path:
    from fmu.native import ensure_native_fmu

    problem = engine_problem()
    assert problem is None, problem
    return ensure_native_fmu()


def _cosim(fmu: Path, controller: SlidingModeController, config: CosimConfig) -> CosimResult:
    with CoSimulation(fmu, controller, config) as sim:
        return sim.run()


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).view(np.uint64)


def _assert_same_rows(ref: np.ndarray, got: np.ndarray) -> None:
    """Every column bit for bit (NaN payloads and the sign of zero included)."""
    assert len(got) == len(ref)
    for name in COLUMNS:
        diff = np.flatnonzero(_bits(ref[name]) != _bits(got[name]))
        assert not len(diff), (name, diff[:5], ref[name][diff[:5]], got[name][diff[:5]])


def _assert_close_metrics(ref: tuple[JointMetrics, ...], got: tuple[JointMetrics, ...]) -> None:
    for a, b in zip(ref, got, strict=True):
        for name, x in a.as_dict().items():
            y = b.as_dict()[name]
            if isinstance(x, float) and math.isnan(x):
                assert math.isnan(y), (a.joint, name, x, y)
            elif isinstance(x, float):
                assert abs(x - y) <= 1e-12 * abs(x), (a.joint, name, x, y)
            else:
                assert x == y


def _compare(fmu: Path, case: SweepCase) -> str:
    """Run ``case`` through both engines, check rows, outcome and metrics; its status."""
    config = controller_config(case.controller, case.values, case.reading)
    scenario = cosim_config(case)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = _cosim(fmu, SlidingModeController(config, step=case.step), scenario)
        got = run_compiled(
            config, scenario, fuzzy_scale=case.values.get("fuzzy_scale", 1.0), with_metrics=True
        )
    _assert_same_rows(ref.data, got.result.data)
    assert got.result.completed == ref.completed
    if ref.completed:
        assert got.result.message == ref.message == "completed"
        assert got.metrics is not None
        _assert_close_metrics(joint_metrics(ref.data, case.controller), got.metrics)
        return "completed"
    # the co-simulation quotes the FMU's log; the compiled loop the plant's same words
    assert got.metrics is None
    assert got.result.message == ref.message.replace("the FMU refused", "the plant refused")
    return "diverged"


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_the_paper_scenario_is_bit_for_bit_the_fmu_cosimulation(fmu_path: Path, name: str) -> None:
    config = default_config(name)
    ref = _cosim(fmu_path, SlidingModeController(config), CosimConfig())
    got = run_compiled(config, CosimConfig(), with_metrics=True)
    _assert_same_rows(ref.data, got.result.data)
    assert float(np.max(np.abs(ref.column("q") - got.result.column("q")))) == 0.0
    assert got.result.completed and got.result.message == "completed"
    assert got.metrics is not None
    _assert_close_metrics(joint_metrics(ref.data, name), got.metrics)


def test_twenty_random_sweep_cases_are_bit_for_bit(fmu_path: Path) -> None:
    cases = expand_cases(RANDOM)[:20]
    assert len(cases) == 20 and {c.controller for c in cases} == set(CONTROLLER_NAMES)
    statuses = [_compare(fmu_path, case) for case in cases]
    # the draws reach both outcomes, so both paths are held to the reference
    assert "completed" in statuses and "diverged" in statuses, statuses


def test_hha_simulate_engine_compiled_writes_the_fmu_rows(
    fmu_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hha_cli import main
    from hha_experiments.results import read_csv

    out = tmp_path / "run.csv"
    argv = ["simulate", "--engine", "compiled", "--controller", "smc-eso", "--t-end", "1",
            "--set", "payload_mass=0.4", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    assert "engine: compiled" in capsys.readouterr().out
    scenario = CosimConfig(t_end=1.0, plant=PlantSettings(payload_mass=0.4))
    ref = _cosim(fmu_path, SlidingModeController(default_config("smc-eso")), scenario)
    _assert_same_rows(ref.data, read_csv(out))
    assert main([*argv[:-2], "--fmu", "native"]) == 2  # it runs no FMU: refused, one line
    assert "--fmu cannot be combined with --engine compiled" in capsys.readouterr().err


def test_the_options_a_run_can_take_stay_bit_for_bit(fmu_path: Path) -> None:
    """The zero-order-hold observer (scipy's matrices handed over), substeps, a start time,
    a boundary layer, another fuzzy preset scaled, a nominal model with a payload."""
    from hha_ctrl.config import apply_overrides
    from hha_plant import ArmParams

    config = apply_overrides(default_config("fsmc-eso"), {
        "eso_discretization": "zoh", "boundary_layer": 0.02, "reading": "literal/neighbour",
        "fuzzy_scale": 0.8})  # fmt: skip
    nominal = ArmParams().replace(payload_mass=0.3, mass_scale=1.1)
    scenario = CosimConfig(t_start=0.5, t_end=2.0, initial_velocity=(0.01, -0.02, 0.0),
                           plant=PlantSettings(substeps=3, payload_mass=0.2))  # fmt: skip
    ref = _cosim(fmu_path, SlidingModeController(config, nominal=nominal), scenario)
    got = run_compiled(config, scenario, nominal=nominal, fuzzy_scale=0.8)
    _assert_same_rows(ref.data, got.result.data)
    assert got.result.completed and len(got.result.data) == 1501


def test_a_controller_kept_from_its_init_starts_afresh_each_run(fmu_path: Path) -> None:
    """A controller's init is made once and copied per run: a second run (or one after
    another controller's) starts from the state init makes, not where the last run left
    its copy, and a refusal of init is raised again on every run."""
    from hha_ctrl.config import apply_overrides
    from hha_plant.validators import ParameterError

    scenario = CosimConfig(t_end=0.5)
    configs = (default_config("fsmc-eso"), apply_overrides(default_config("fsmc-eso"), {"K": 25.0}))
    refs = [_cosim(fmu_path, SlidingModeController(c), scenario).data for c in configs]
    for _ in range(2):
        for config, ref in zip(configs, refs, strict=True):
            _assert_same_rows(ref, run_compiled(config, scenario).result.data)
    fast = apply_overrides(default_config("smc-eso"), {"eso_bandwidth": 2500.0})
    for _ in range(2):
        with pytest.raises(ParameterError, match=r"observer unstable at step h = 0\.001 s"):
            run_compiled(fast, scenario)


def test_what_the_compiled_engine_cannot_run_is_refused_in_one_line() -> None:
    from hha_ctrl.config import ControllerConfig
    from hha_ctrl.controllers import make_controller
    from hha_ctrl.eso import EsoConfig
    from hha_ctrl.nominal import MassDamperLoad
    from hha_ctrl.trajectory import SinusoidalTrajectory
    from hha_experiments.engine import run_controller
    from hha_plant.validators import ParameterError

    odd = ControllerConfig(observer=EsoConfig(gains=((100.0, 2000.0, 9000.0),) * 3))
    with pytest.raises(ParameterError, match=r"observers in bandwidth form .* --engine fmu"):
        run_compiled(odd, CosimConfig(t_end=0.01))
    with pytest.raises(ParameterError, match=r"believes the arm .* not MassDamperLoad"):
        run_compiled(default_config("smc"), CosimConfig(t_end=0.01),
                     nominal=MassDamperLoad((1.0,) * 3, (0.0,) * 3, (0.0,) * 3))  # fmt: skip
    wave = SinusoidalTrajectory((0.25, 0.15, 0.09), (0.01,) * 3, 1.0, (0.0,) * 3)
    with pytest.raises(ParameterError, match="the paper trajectory only"):
        run_controller(make_controller("smc", trajectory=wave), CosimConfig(t_end=0.01))
    with pytest.raises(ParameterError, match="runs to a finite t_end"):
        run_compiled(default_config("smc"), CosimConfig(t_end=math.inf))
    with pytest.raises(ParameterError, match=r"controller step 0\.002 s differs"):
        run_compiled(default_config("smc"), CosimConfig(t_end=0.01), step=2e-3)
    with pytest.raises(ParameterError, match=r"q2_0 = 0\.3 m is outside the stroke range"):
        run_compiled(default_config("smc"), CosimConfig(initial_position=(0.22, 0.3, 0.1)))
