"""The SSP master (``hha_experiments.ssp_master``) on the native controller and plant FMUs
(C: the same FMUs under every mutant of the master): the loop against the co-simulation
master, the SSD's values and the run's overrides, the hook, and every refusal's words."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hha_ctrl.controllers import make_controller
from hha_experiments.cosim import CosimConfig, run_cosimulation
from hha_experiments.results import COLUMNS
from hha_experiments.ssp_master import KIND_NUMBERS, SspRun, run_ssp


@pytest.fixture(scope="module")
def native_ssp(tmp_path_factory, native_controller_fmu_path: Path,
               native_fmu_path: Path) -> Path:  # fmt: skip
    from fmu.ssp import build_ssp

    return build_ssp(tmp_path_factory.mktemp("ssp") / "native.ssp", "hha",
                     fmus=(native_controller_fmu_path, native_fmu_path))  # fmt: skip


@pytest.mark.parametrize("name", ["smc-eso", "fsmc-eso"])
def test_the_loop_is_the_co_simulation_masters(native_ssp: Path, native_fmu_path: Path,
                                               name: str) -> None:  # fmt: skip
    seen: list[tuple[int, float]] = []
    result = run_ssp(native_ssp, SspRun(controller=name, t_end=0.05),
                     lambda n, t: seen.append((n, t)))  # fmt: skip
    assert result.completed and result.message == "completed" and result.controller == name
    assert seen == [(n, n * 1e-3) for n in range(51)]
    ref = run_cosimulation(native_fmu_path, make_controller(name), CosimConfig(t_end=0.05))
    assert len(result.data) == len(ref.data) == 51 and result.data.dtype.names == COLUMNS
    assert np.array_equal(result.data["time"], ref.data["time"])
    for column in COLUMNS:
        assert np.max(np.abs(result.data[column] - ref.data[column])) <= 1e-12, column
    assert result.config.t_end == 0.05 and result.config.step == 1e-3


def test_the_ssds_values_and_the_runs_overrides(native_ssp: Path, native_fmu_path: Path) -> None:
    from fmpy.ssp.ssd import read_ssd

    from hha_experiments.ssp_master import ssd_parameters

    values = ssd_parameters(read_ssd(str(native_ssp)))
    assert values["controller.kind"] == str(KIND_NUMBERS["fsmc-eso"])
    assert values["plant.q1_0"] == "0.22"
    result = run_ssp(native_ssp, SspRun(t_end=0.02, step=2e-3,
                                         parameters={"plant.q2_0": 0.18}))  # fmt: skip
    assert result.controller == "fsmc-eso" and result.config.step == 2e-3
    assert len(result.data) == 11 and result.data["q2"][0] == 0.18
    assert result.data["time"][-1] == 0.02
    smc = run_ssp(native_ssp, SspRun(controller="smc", t_end=0.01))
    ref = run_cosimulation(native_fmu_path, make_controller("smc"), CosimConfig(t_end=0.01))
    assert smc.controller == "smc" and np.max(np.abs(smc.data["tau1"] - ref.data["tau1"])) < 1e-12
    assert KIND_NUMBERS == {"smc": 1, "smc-eso": 2, "fsmc-eso": 3}


def test_the_default_span_is_the_ssds_stop_time(native_ssp: Path) -> None:
    result = run_ssp(native_ssp, SspRun(controller="smc"))
    assert result.completed and result.config.t_end == 4.0 and len(result.data) == 4001


def test_a_refused_step_ends_the_run_with_the_fmus_message(native_ssp: Path) -> None:
    result = run_ssp(native_ssp, SspRun(t_end=0.01,
                                        parameters={"controller.surface_gain1": -1.0}))  # fmt: skip
    assert not result.completed and len(result.data) == 0
    assert result.message.startswith("stopped: controller refused the step at t = 0.000000 s (")
    assert "surface_gain1 = -1.0" in result.message and result.message.endswith(")")
    late = run_ssp(native_ssp, SspRun(t_end=0.01, parameters={"plant.mass_scale": -1.0}))
    assert late.message.startswith("stopped: plant refused the step at t = 0.000000 s (")
    assert len(late.data) == 1  # the controller's row at t = 0 was written


@pytest.mark.parametrize(
    ("run", "message"),
    [(SspRun(parameters={"controller.gain": 1.0}), "^component 'controller' has no variable "
      "'gain'$"),
     (SspRun(parameters={"arm.q1_0": 1.0}), r"^parameter 'arm\.q1_0': no component 'arm' in "
      "the SSP$"),
     (SspRun(t_end=0.0105), "positive multiple")],
)  # fmt: skip
def test_bad_overrides_are_refused_by_name(native_ssp: Path, run: SspRun, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        run_ssp(native_ssp, run)


def test_bad_runs_and_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^unknown controller 'pid'; choose one of \('smc', "
                       r"'smc-eso', 'fsmc-eso'\)$"):  # fmt: skip
        SspRun(controller="pid")
    for name in ("t_end", "step"):
        for bad in (0.0, -1.0, math.inf, math.nan, "1"):
            with pytest.raises(ValueError, match=rf"^SspRun\.{name} must be a finite number > 0 "
                               rf"s, got {bad!r}$".replace("(", r"\(")):  # fmt: skip
                SspRun(**{name: bad})
    SspRun(t_end=1, step=1e-3)
    missing = tmp_path / "missing.ssp"
    with pytest.raises(ValueError, match=f"^no SSP file at {missing}$"):
        run_ssp(missing)
    junk = tmp_path / "junk.ssp"
    junk.write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=f"^{junk} is not a valid SSP: "):
        run_ssp(junk)


def test_the_extracted_files_are_removed_after_the_run(native_ssp: Path, monkeypatch) -> None:
    import fmpy

    made: list[Path] = []
    extract = fmpy.extract

    def recording(*args, **kwargs):
        made.append(Path(extract(*args, **kwargs)))
        return str(made[-1])

    monkeypatch.setattr(fmpy, "extract", recording)
    run_ssp(native_ssp, SspRun(t_end=0.002))
    with pytest.raises(ValueError):
        run_ssp(native_ssp, SspRun(parameters={"controller.gain": 1.0}))
    assert len(made) >= 2 and not any(p.exists() for p in made)
