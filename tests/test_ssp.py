"""The closed loop as an SSP: schema, and the three masters that run it.

(a) fmpy's ``fmpy.ssp.simulate_ssp`` (Jacobi: every component steps, then the
connections are applied, so the plant gets the thrust one step late); (b) our SSP
master ``hha_experiments.ssp_master.run_ssp`` (Gauss-Seidel, controller first); (c) the Python
master ``hha_experiments.cosim.run_cosimulation`` with the in-process controller.
"""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from hha_cli import main

H = 1e-3


@pytest.fixture(scope="module")
def ssp_path(tmp_path_factory, controller_fmu_path: Path, hha_fmu_path: Path) -> Path:
    from fmu.ssp import build_ssp

    return build_ssp(tmp_path_factory.mktemp("ssp") / "loop.ssp", "hha",
                     fmus=(controller_fmu_path, hha_fmu_path))  # fmt: skip


@pytest.fixture(scope="module")
def python_master(hha_fmu_path: Path) -> np.ndarray:
    """(c): the paper scenario, FSMC-ESO, with today's Python master."""
    from hha_ctrl.controllers import make_controller
    from hha_experiments.cosim import CosimConfig, run_cosimulation

    result = run_cosimulation(hha_fmu_path, make_controller("fsmc-eso"), CosimConfig())
    assert result.completed
    return result.data


def test_ssd_validates_against_the_ssp_schema(ssp_path: Path) -> None:
    from fmpy.ssp.ssd import read_ssd

    from fmu.ssp import SSD_NAME, ssd_xml, validate_ssd

    with zipfile.ZipFile(ssp_path) as zf:
        xml = zf.read(SSD_NAME)
        assert set(zf.namelist()) == {SSD_NAME, "resources/HHAController.fmu",
                                      "resources/HHA.fmu"}  # fmt: skip
    assert validate_ssd(xml) == []
    assert validate_ssd(ssd_xml("demo")) == []
    broken = xml.replace(b'kind="input"', b'kind="sideways"', 1)
    assert validate_ssd(broken) and "sideways" in " ".join(validate_ssd(broken))
    ssd = read_ssd(str(ssp_path))  # fmpy's reader validates too
    wires = {(c.startElement, c.startConnector, c.endElement, c.endConnector)
             for c in ssd.system.connections}  # fmt: skip
    expected = {
        ("plant", f"{p}{j}", "controller", f"{p}{j}") for p in ("q", "dq") for j in (1, 2, 3)
    }
    expected |= {("controller", f"tau{j}", "plant", f"tau{j}") for j in (1, 2, 3)}
    assert wires == expected
    values = {
        p.name: p.value for p in ssd.system.parameterBindings[0].parameterValues[0].parameters
    }
    assert values["controller.kind"] == "3" and values["controller.eso_bandwidth1"] == "80.0"
    assert values["controller.switching_gain_smc2"] == "21.0" and values["plant.q1_0"] == "0.22"


def test_our_ssp_master_equals_the_python_master(ssp_path: Path, python_master) -> None:
    """(b) == (c) at every communication point (same arithmetic: bit for bit)."""
    from hha_experiments.ssp_master import run_ssp

    result = run_ssp(ssp_path)
    assert result.completed, result.message
    assert len(result.data) == len(python_master) == 4001
    for name in ("time", "q1", "q2", "q3", "dq1", "tau1", "tau2", "tau3", "lambda1", "lambda2",
                 "lambda3", "S1", "z31", "D1", "e2", "qd3"):  # fmt: skip
        assert np.max(np.abs(result.data[name] - python_master[name])) <= 1e-12, name


class OneStepLate:
    """The in-process controller behind fmpy's Jacobi coupling: at step n it sees the
    plant's state at t_n (at n = 0 the connectors' initial 0, which the arm model
    cannot evaluate: the thrust stays 0), and the plant gets the thrust it computed at
    step n - 1 (0 at n = 0)."""

    def __init__(self, name: str) -> None:
        from hha_ctrl.controllers import make_controller

        self.inner = make_controller(name)
        self.step_size, self.nominal, self.name = H, self.inner.nominal, name
        self.computed: list[tuple[float, ...]] = []

    def reset(self, q, dq) -> None:
        self.inner.observer.state, self.n, self.pending = None, 0, (0.0, 0.0, 0.0)

    def step(self, t, q, dq):
        from hha_ctrl.controllers import ControlSignals
        from hha_ctrl.nominal import measurement_problem

        if self.n == 0:
            assert measurement_problem(self.nominal, (0.0, 0.0, 0.0)) is not None
            new, lam = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        else:
            signals = self.inner.step(t, q, dq)
            new, lam = signals.thrust, signals.switching_gain
        self.computed.append((*new, *lam))
        out, self.pending, self.n = self.pending, new, self.n + 1
        nan3 = (np.nan,) * 3
        return ControlSignals(nan3, nan3, nan3, nan3, nan3, nan3, nan3, lam, out)


def test_fmpy_simulate_ssp_is_the_python_master_one_step_late(
    ssp_path: Path, python_master, hha_fmu_path: Path
) -> None:
    """(a) equals (c) with the thrust delayed by one step (to 1e-9), and the delay is a
    real difference from (c) (measured here, reported in fmu/README.md)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import read_ssd

    from hha_experiments.cosim import CosimConfig, run_cosimulation

    parameters = read_ssd(str(ssp_path)).system.parameterBindings[0].parameterValues[0]
    # 2 s of the paper scenario (the delay's largest effect is in the first 0.3 s)
    a = simulate_ssp(str(ssp_path), stop_time=2.0, step_size=H, parameter_set=parameters)
    late = OneStepLate("fsmc-eso")
    ref = run_cosimulation(hha_fmu_path, late, CosimConfig(t_end=2.0)).data  # type: ignore[arg-type]
    computed = np.array(late.computed)
    # fmpy's row k (time t_k) holds the connector values after step k: q(t_{k+1}) and the
    # thrust computed at t_k. Its time is accumulated (t += h): it may run one step more.
    n = 2000
    assert len(a) >= n and np.max(np.abs(a["time"][:n] - ref["time"][:n])) < 1e-12
    for j in (1, 2, 3):
        assert np.max(np.abs(a[f"plant.q{j}"][:n] - ref[f"q{j}"][1 : n + 1])) <= 1e-9
        assert np.max(np.abs(a[f"plant.dq{j}"][:n] - ref[f"dq{j}"][1 : n + 1])) <= 1e-9
        assert np.max(np.abs(a[f"controller.tau{j}"][:n] - computed[:n, j - 1])) <= 1e-9
        assert np.max(np.abs(a[f"controller.lambda{j}"][:n] - computed[:n, 2 + j])) <= 1e-9
        delay_effect = np.max(np.abs(a[f"plant.q{j}"][:n] - python_master[f"q{j}"][1 : n + 1]))
        assert 1e-4 < delay_effect < 2e-3  # 0.46 .. 0.75 mm: the one-step delay, not noise
    assert a["controller.held_steps"][0] == 1 and a["controller.held_steps"][-1] == 1


def test_demo_plant_converges_under_the_controller_fmu(
    tmp_path: Path, controller_fmu_path: Path, demo_plant_fmu_path: Path
) -> None:
    from fmu.ssp import build_ssp
    from hha_experiments.ssp_master import SspRun, run_ssp

    path = build_ssp(tmp_path / "demo.ssp", "demo", fmus=(controller_fmu_path, demo_plant_fmu_path))
    result = run_ssp(path, SspRun(t_end=3.0))
    assert result.completed and result.controller == "fsmc-eso"
    late = result.data["time"] >= 2.0
    for j in (1, 2, 3):
        e = result.data[f"e{j}"]
        assert np.max(np.abs(e[late])) <= 1e-3, j
        assert abs(e[0]) > 0.01  # it did have something to converge from
        assert result.data[f"D{j}"][0] > 0  # the load the nominal model compensates


def test_hha_simulate_ssp_writes_the_csv_of_hha_simulate(
    ssp_path: Path, tmp_path: Path, hha_fmu_path: Path, capsys
) -> None:
    from hha_experiments.results import read_csv

    out_ssp, out_py = tmp_path / "ssp.csv", tmp_path / "py.csv"
    args = ["--controller", "smc", "--t-end", "0.3"]
    assert main(["simulate", "--ssp", str(ssp_path), *args, "--out", str(out_ssp)]) == 0
    assert "smc" in capsys.readouterr().out
    assert main(["simulate", "--fmu", str(hha_fmu_path), *args, "--out", str(out_py)]) == 0
    assert out_ssp.read_text().splitlines()[0] == out_py.read_text().splitlines()[0]
    a, b = read_csv(out_ssp), read_csv(out_py)
    assert len(a) == len(b) == 301
    for name in a.dtype.names:
        if name.startswith("z3"):  # SMC has no observer: the FMU outputs 0, hha simulate nan
            assert np.all(a[name] == 0) and np.all(np.isnan(b[name]))
        else:
            assert np.array_equal(a[name], b[name]), name


def test_cli_errors_are_one_line(tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as refused:  # refused while parsing (hha_cli.args)
        main(["simulate", "--ssp", str(tmp_path / "missing.ssp")])
    assert refused.value.code == 2
    err = capsys.readouterr().err
    assert "argument --ssp:" in err and "missing.ssp' does not exist" in err
    assert err.strip().count("\n") == 0
    not_ssp = tmp_path / "x.ssp"
    not_ssp.write_bytes(b"not a zip")
    assert main(["simulate", "--ssp", str(not_ssp)]) == 2
    assert "is not a valid SSP" in capsys.readouterr().err
    assert main(["build-ssp", "-o", str(tmp_path / "loop.zip")]) == 2
    assert "must end in .ssp" in capsys.readouterr().out


def test_build_ssp_takes_the_plant_fmu_from_the_resolver(
    tmp_path: Path, hha_fmu_path: Path, demo_plant_fmu_path: Path, capsys
) -> None:
    """``--fmu`` picks the HHA loop's plant like every other command (fmu.select); an FMU
    without the HHA plant's variables is refused with a one-line message."""
    out = tmp_path / "loop.ssp"
    assert main(["build-ssp", "--python", "--fmu", str(hha_fmu_path), "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as zf:
        assert zf.read("resources/HHA.fmu") == hha_fmu_path.read_bytes()
    capsys.readouterr()
    assert main(["build-ssp", "--python", "--fmu", str(demo_plant_fmu_path), "-o", str(out)]) == 2
    assert "cannot be the plant of this SSP: it has no variable(s) disturbance_gain" in (
        capsys.readouterr().out
    )
    assert main(["build-ssp", "--demo-plant", "--fmu", "python", "-o", str(out)]) == 2


def test_build_ssp_is_reproducible_and_the_cli_writes_it(
    ssp_path: Path, tmp_path: Path, controller_fmu_path: Path, hha_fmu_path: Path, capsys
) -> None:
    from fmu.ssp import build_ssp

    again = build_ssp(tmp_path / "again.ssp", "hha", fmus=(controller_fmu_path, hha_fmu_path))
    assert again.read_bytes() == ssp_path.read_bytes()
    out = tmp_path / "cli" / "demo.ssp"
    assert main(["build-ssp", "--demo-plant", "--python", "-o", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert set(zf.namelist()) >= {"resources/MassDamper3.fmu", "resources/HHAController.fmu"}


def test_a_refused_parameter_ends_the_ssp_run_with_the_fmu_message(ssp_path: Path) -> None:
    from hha_experiments.ssp_master import SspRun, run_ssp

    result = run_ssp(ssp_path, SspRun(parameters={"controller.surface_gain1": -1.0}))
    assert not result.completed and len(result.data) == 0
    assert "controller refused the step at t = 0.000000 s" in result.message
    assert "surface_gain1 = -1.0 1/s is not allowed" in result.message
    with pytest.raises(ValueError, match="no variable 'gain'"):
        run_ssp(ssp_path, SspRun(parameters={"controller.gain": 1.0}))


def test_the_native_plant_fmu_drops_into_the_ssp(
    tmp_path: Path, controller_fmu_path: Path, native_fmu_path: Path
) -> None:
    """The loop with the C plant FMU (hha build-fmu --native; no Python in it): bundled
    under its own model identifier, run by our SSP master like the Python master runs it."""
    from fmpy import read_model_description

    from fmu.ssp import SSD_NAME, build_ssp
    from hha_ctrl.controllers import make_controller
    from hha_experiments.cosim import CosimConfig, run_cosimulation
    from hha_experiments.ssp_master import SspRun, run_ssp

    identifier = read_model_description(str(native_fmu_path)).coSimulation.modelIdentifier
    path = build_ssp(tmp_path / "native.ssp", "hha", fmus=(controller_fmu_path, native_fmu_path))
    with zipfile.ZipFile(path) as zf:
        assert f'source="resources/{identifier}.fmu"'.encode() in zf.read(SSD_NAME)
        assert zf.read(f"resources/{identifier}.fmu") == native_fmu_path.read_bytes()
    ours = run_ssp(path, SspRun(t_end=0.5)).data
    ref = run_cosimulation(native_fmu_path, make_controller("fsmc-eso"), CosimConfig(t_end=0.5))
    for name in ("q1", "q2", "q3", "tau1", "tau2", "tau3", "lambda1", "lambda2", "lambda3"):
        assert np.max(np.abs(ours[name] - ref.data[name])) <= 1e-12, name


def test_the_demo_plant_run_prints_no_estimate_of_the_arm_disturbance(
    tmp_path: Path, controller_fmu_path: Path, demo_plant_fmu_path: Path, capsys
) -> None:
    """The ESO estimate is compared as ``-M0(q) z3`` with the HHA arm's M0: meaningless for
    the demo plant's mass-damper nominal model (issue #22), so it is not printed."""
    from fmu.ssp import build_ssp

    path = build_ssp(tmp_path / "demo.ssp", "demo", fmus=(controller_fmu_path, demo_plant_fmu_path))
    assert main(["simulate", "--ssp", str(path), "--t-end", "1.5"]) == 0
    printed = capsys.readouterr().out
    assert "joint 3:" in printed and "ESO est." not in printed, printed
