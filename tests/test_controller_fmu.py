"""The controller FMU (HHAController) and the demo plant FMU (MassDamper3) through fmpy."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from helpers import known_defect_or_fail

H = 1e-3
Q0 = (0.22, 0.17, 0.10)
OUTPUTS = [f"{p}{j}" for p in ("tau", "S", "z3", "lambda", "e", "qref") for j in (1, 2, 3)]


@pytest.fixture(scope="module")
def measured(hha_fmu_path: Path) -> np.ndarray:
    """Plant states of a closed-loop run (from the Python master), to feed the controller."""
    from hha_experiments.cosim import CosimConfig, simulate

    return simulate("fsmc-eso", hha_fmu_path, CosimConfig(t_end=0.3)).data


def _feed(ctrl, data: np.ndarray, start: int, stop: int) -> np.ndarray:
    """Step the controller FMU through rows ``start..stop-1``; its outputs per row."""
    out = []
    for n in range(start, stop):
        row = data[n]
        ctrl.set(**{f"q{j}": row[f"q{j}"] for j in (1, 2, 3)},
                 **{f"dq{j}": row[f"dq{j}"] for j in (1, 2, 3)})  # fmt: skip
        assert ctrl.step(n * H, H) == 0
        out.append(ctrl.get(*OUTPUTS))
    return np.array(out)


def test_fmus_validate(controller_fmu_path: Path, demo_plant_fmu_path: Path) -> None:
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(controller_fmu_path)) == []
    assert validate_fmu(str(demo_plant_fmu_path)) == []
    md = read_model_description(str(controller_fmu_path))
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["tau1"] == "N" and units["surface_gain1"] == "1/s" and units["q1"] == "m"
    assert all(v.unit for v in md.modelVariables if v.type == "Real")  # every Real has a unit
    kinds = {v.name: (v.causality, v.type) for v in md.modelVariables}
    assert kinds["kind"] == ("parameter", "Integer")
    assert kinds["use_trajectory_inputs"] == ("parameter", "Boolean")
    assert not md.coSimulation.canHandleVariableCommunicationStepSize  # fixed sample period


@pytest.mark.parametrize("kind", ["smc", "smc-eso", "fsmc-eso"])
def test_outputs_equal_the_in_process_controller(controller_instance, measured, kind) -> None:
    """Fed the same measurements, the FMU gives the Python controller's tau, S, z3, lambda."""
    from hha_ctrl.controllers import make_controller

    ctrl = controller_instance(f"same_{kind}")
    ctrl.initialize(kind=("smc", "smc-eso", "fsmc-eso").index(kind) + 1)
    fmu_out = _feed(ctrl, measured, 0, len(measured))
    law = make_controller(kind)
    for n, row in enumerate(measured):
        q = tuple(row[f"q{j}"] for j in (1, 2, 3))
        s = law.step(n * H, q, tuple(row[f"dq{j}"] for j in (1, 2, 3)))
        z3 = s.disturbance_estimate if kind != "smc" else (0.0, 0.0, 0.0)
        expected = [*s.thrust, *s.surface, *z3, *s.switching_gain, *s.error, *s.desired]
        assert list(fmu_out[n]) == expected, n


@pytest.mark.parametrize(("reading", "shape"), [("literal", "equal"), ("split-m50", "neighbour")])
def test_fuzzy_reading_parameters_select_the_named_readings(
    controller_instance, measured, reading, shape
) -> None:
    from hha_ctrl.config import ControllerConfig
    from hha_ctrl.controllers import SlidingModeController
    from hha_ctrl.eso import EsoConfig
    from hha_ctrl.fuzzy import FuzzySchedulerConfig, reading_names

    ctrl = controller_instance(f"reading_{reading}")
    ctrl.initialize(fuzzy_reading=reading_names().index(reading) + 1,
                    fuzzy_shape=("neighbour", "equal").index(shape) + 1)  # fmt: skip
    fmu_out = _feed(ctrl, measured, 0, 60)
    scheduler = FuzzySchedulerConfig.from_reading(reading, shape)
    law = SlidingModeController(ControllerConfig(switching=scheduler, observer=EsoConfig()), H)
    for n, row in enumerate(measured[:60]):
        s = law.step(n * H, tuple(row[f"q{j}"] for j in (1, 2, 3)),
                     tuple(row[f"dq{j}"] for j in (1, 2, 3)))  # fmt: skip
        assert list(fmu_out[n][9:12]) == list(s.switching_gain), n
    assert np.max(np.abs(fmu_out[:, 9:12] - _feed_default(controller_instance, measured))) > 0.1


def _feed_default(controller_instance, measured: np.ndarray) -> np.ndarray:
    ctrl = controller_instance("reading_default")
    ctrl.initialize()
    return _feed(ctrl, measured, 0, 60)[:, 9:12]


def test_trajectory_inputs_replace_the_built_in_trajectory(controller_instance, measured) -> None:
    from hha_ctrl.trajectory import paper_trajectory

    built_in = controller_instance("built_in")
    built_in.initialize()
    external = controller_instance("external")
    external.initialize(use_trajectory_inputs=True)
    shifted = controller_instance("shifted")
    shifted.initialize(use_trajectory_inputs=True)
    for n in range(50):
        row, t = measured[n], n * H
        qd, dqd, ddqd = paper_trajectory().evaluate(t)
        meas = {f"{p}{j}": row[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)}
        ref = {f"{p}{j}": v[j - 1] for p, v in (("qd", qd), ("dqd", dqd), ("ddqd", ddqd))
               for j in (1, 2, 3)}  # fmt: skip
        for inst, extra in (
            (built_in, {}),
            (external, ref),
            (shifted, {**ref, "qd1": qd[0] + 0.01}),
        ):
            inst.set(**meas, **extra)
            assert inst.step(t, H) == 0
        assert external.get(*OUTPUTS) == built_in.get(*OUTPUTS)
        assert shifted.get("qref1", "e1") == pytest.approx([qd[0] + 0.01, qd[0] + 0.01 - row["q1"]])


def test_get_set_state_rolls_back_exactly(controller_instance, measured) -> None:
    ctrl = controller_instance("rollback")
    ctrl.initialize()
    _feed(ctrl, measured, 0, 100)
    state = ctrl.slave.getFMUstate()
    first = _feed(ctrl, measured, 100, 150)
    ctrl.slave.setFMUstate(state)
    again = _feed(ctrl, measured, 100, 150)
    assert np.array_equal(first, again)
    serialized = ctrl.slave.serializeFMUstate(state)
    other = controller_instance("other")
    other.initialize(kind=1)  # different parameters: the state carries them
    other.slave.setFMUstate(other.slave.deSerializeFMUstate(serialized))
    assert np.array_equal(_feed(other, measured, 100, 150), first)
    ctrl.slave.freeFMUstate(state)


def test_bad_parameters_are_refused_with_a_message(controller_instance) -> None:
    ctrl = controller_instance("bad_params")
    ctrl.initialize(surface_gain2=-1.0)
    assert any("surface_gain2 = -1.0 1/s is not allowed" in m for _, m in ctrl.log)
    assert ctrl.step(0.0, H) == 2  # fmi2Discard, not fmi2Fatal
    assert any("initialization failed" in m for s, m in ctrl.log if s == 2)
    ctrl.slave.reset()  # usable again after fmi2Reset
    ctrl.initialize()
    assert ctrl.step(0.0, H) == 0
    for name, value, text in (("kind", 4, "kind = 4 is not allowed"),
                              ("fuzzy_reading", 5, "fuzzy_reading = 5 is not allowed"),
                              ("eso_bandwidth1", 2500.0, "ESO joint 1"),
                              ("sample_period", 0.0, "sample_period = 0.0 s")):  # fmt: skip
        ctrl.slave.reset()
        ctrl.log.clear()
        ctrl.initialize(**{name: value})
        assert ctrl.step(0.0, H) == 2, name
        assert any(text in m for _, m in ctrl.log), (name, ctrl.log)


def test_bad_inputs_and_steps_are_discarded_state_unchanged(controller_instance, measured) -> None:
    ctrl = controller_instance("bad_inputs")
    ctrl.initialize()
    reference = controller_instance("reference")
    reference.initialize()
    _feed(ctrl, measured, 0, 10)
    _feed(reference, measured, 0, 10)
    before = ctrl.get(*OUTPUTS)
    ctrl.set(dq2=math.nan)
    assert ctrl.step(10 * H, H) == 2
    assert any("input dq2 = nan is not a finite number" in m for _, m in ctrl.log)
    assert ctrl.step(10 * H, 1.5 * H) == 2  # not a whole multiple of the sample period
    assert any("is not a whole multiple of sample_period" in m for s, m in ctrl.log if s == 2)
    assert ctrl.get(*OUTPUTS) == before
    assert np.array_equal(_feed(ctrl, measured, 10, 30), _feed(reference, measured, 10, 30))
    ctrl.set(surface_gain1=1.0)  # fixed parameter after initialization: ignored
    assert any("fixed parameter" in m for _, m in ctrl.log)
    assert np.array_equal(_feed(ctrl, measured, 30, 35), _feed(reference, measured, 30, 35))


def test_measurement_outside_the_stroke_holds_the_thrust(controller_instance, measured) -> None:
    """A q the arm model cannot evaluate (e.g. a master's 0 before the first exchange):
    tau is held, the observer not updated, held_steps counts it, a warning is logged."""
    ctrl = controller_instance("held")
    ctrl.initialize()
    reference = controller_instance("held_reference")
    reference.initialize()
    ctrl.set(q1=0.0, q2=0.0, q3=0.0)
    assert ctrl.step(0.0, H) == 0
    assert ctrl.get("tau1", "tau2", "tau3") == [0.0, 0.0, 0.0]
    assert ctrl.slave.getInteger([ctrl.vr["held_steps"]]) == [1]
    assert any(s == 1 and "outside the stroke range" in m for s, m in ctrl.log)
    # then it starts as a fresh controller would at the first valid sample
    out = _feed(ctrl, measured, 1, 20)
    reference_out = []
    for n in range(1, 20):
        row = measured[n]
        reference.set(**{f"{p}{j}": row[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)})
        assert reference.step(n * H, H) == 0
        reference_out.append(reference.get(*OUTPUTS))
    assert np.array_equal(out, np.array(reference_out))


def test_demo_plant_step_is_the_exact_solution(demo_plant_instance) -> None:
    """Against the matrix exponential of the augmented linear system (scipy)."""
    from scipy.linalg import expm

    plant = demo_plant_instance("exact")
    params = {"mass1": 2.0, "damping1": 8.0, "load1": 20.0, "mass2": 1.5, "damping2": 0.0,
              "load2": -3.0, "q1_0": 0.1, "dq1_0": -0.2, "q2_0": 0.0, "dq2_0": 0.5}  # fmt: skip
    plant.initialize(**params)
    assert plant.get("D1", "D2", "q1", "dq2") == [20.0, -3.0, 0.1, 0.5]
    tau = (35.0, 4.0, 0.0)
    plant.set(tau1=tau[0], tau2=tau[1], tau3=tau[2])
    h = 0.05
    assert plant.step(0.0, h) == 0
    for j, m, c in ((1, 2.0, 8.0), (2, 1.5, 0.0)):
        u = tau[j - 1] - params[f"load{j}"]
        a = np.array([[0.0, 1.0, 0.0], [0.0, -c / m, u / m], [0.0, 0.0, 0.0]])
        x = expm(a * h) @ np.array([params[f"q{j}_0"], params[f"dq{j}_0"], 1.0])
        assert plant.get(f"q{j}", f"dq{j}") == pytest.approx(x[:2], rel=1e-13, abs=1e-15)
    plant.set(tau3=math.inf)
    assert plant.step(h, h) == 2
    assert any("tau3 = inf N is not a finite number" in m for _, m in plant.log)


def test_demo_plant_refuses_a_non_positive_mass(demo_plant_instance) -> None:
    plant = demo_plant_instance("bad_mass")
    plant.initialize(mass3=0.0)
    assert plant.step(0.0, H) == 2
    assert any("mass3 = 0.0 kg is not allowed" in m for _, m in plant.log)


def test_controller_fmu_bundles_the_control_law_only(controller_fmu_path: Path) -> None:
    """The FMU carries the slave, the table plumbing, the control-law modules its imports
    reach and the plant package; nothing of the experiments layer (fmpy, the master)."""
    import ast
    import sys
    import zipfile

    with zipfile.ZipFile(controller_fmu_path) as zf:
        names = set(zf.namelist())
        module = zf.read("resources/slavemodule.txt").decode()
        package = f"{module}_modules"
        allowed = set(sys.stdlib_module_names) | {"__future__", "numpy", "scipy", package}
        sources = [n for n in names if n.startswith("resources/") and n.endswith(".py")]
        prefix = f"resources/{package}/"
        bundled = {n[len(prefix):] for n in sources if n.startswith(prefix)}
        for name in sources:
            for node in ast.walk(ast.parse(zf.read(name))):
                if isinstance(node, ast.Import):
                    tops = {a.name.split(".")[0] for a in node.names}
                elif isinstance(node, ast.ImportFrom) and node.level == 0:
                    tops = {(node.module or "").split(".")[0]}
                else:
                    continue
                assert tops <= allowed, (name, tops)
    assert {"fmu/table_slave.py", "hha_ctrl/controllers.py", "hha_ctrl/nominal.py",
            "hha_plant/dynamics.py"} <= bundled  # fmt: skip
    fuzzy = Path(__file__).resolve().parents[1] / "hha_ctrl" / "fuzzy"
    subpackage = {f"hha_ctrl/fuzzy/{f.name}" for f in fuzzy.glob("*.py")}
    assert len(subpackage) > 1 and subpackage <= bundled  # a subpackage keeps its folder
    assert not {"hha_ctrl/cosim.py", "hha_ctrl/ssp_master.py", "fmu/hha_slave.py",
                "fmu/build.py", "hha_ctrl/commands.py"} & bundled  # fmt: skip
    assert module.startswith("controller_slave_") and f"resources/{module}.py" in names
    assert "binaries/linux64/HHAController.so" in names


def test_controller_and_demo_builds_are_reproducible(
    tmp_path: Path, controller_fmu_path: Path, demo_plant_fmu_path: Path
) -> None:
    from fmu.build import build_controller_fmu, build_demo_plant_fmu

    assert build_controller_fmu(tmp_path / "c.fmu").read_bytes() == controller_fmu_path.read_bytes()
    assert build_demo_plant_fmu(tmp_path / "d.fmu").read_bytes() == demo_plant_fmu_path.read_bytes()
    with pytest.raises(ValueError, match=r"\.fmu"):
        build_controller_fmu(tmp_path / "c.zip")


def test_c_master_runs_the_closed_loop_of_both_fmus(
    tmp_path: Path, controller_fmu_path: Path, hha_fmu_path: Path
) -> None:
    """A C FMI master that knows nothing of Python (tests/fmu_hosts/fmi2_loop.c), coupling
    the controller FMU and the plant FMU controller first, gives the Python master's q,
    tau and lambda bit for bit (the host's Python gets numpy from PYTHONPATH)."""
    import shutil
    import subprocess
    import sys
    import sysconfig
    import zipfile

    from hha_experiments.cosim import CosimConfig, simulate

    gcc = shutil.which("gcc")
    assert gcc is not None, "the C-host test needs gcc on PATH"
    exe = tmp_path / "fmi2_loop"
    source = Path(__file__).resolve().parent / "fmu_hosts" / "fmi2_loop.c"
    flags = ["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror"]
    subprocess.run([gcc, *flags, "-o", str(exe), str(source), "-ldl", "-lm"], check=True,
                   capture_output=True, text=True)  # fmt: skip
    dirs = []
    for fmu in (controller_fmu_path, hha_fmu_path):
        dirs.append(tmp_path / fmu.stem)
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(dirs[-1])
    libpython = Path(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME"))
    env = {"PATH": "/usr/bin:/bin", "LD_PRELOAD": str(libpython), "PYTHONHOME": sys.base_prefix,
           "PYTHONPATH": sysconfig.get_paths()["purelib"], "PYTHONNOUSERSITE": "1"}  # fmt: skip
    run = subprocess.run([str(exe), str(dirs[0]), str(dirs[1]), "0.5", "0.001"], env=env,
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    rows = np.array([[float(x) for x in line.split()[1:]] for line in run.stdout.splitlines()
                     if line.startswith("ROW ")])  # fmt: skip
    ref = simulate("fsmc-eso", hha_fmu_path, CosimConfig(t_end=0.5)).data
    names = ["time", "q1", "q2", "q3", "tau1", "tau2", "tau3", "lambda1", "lambda2", "lambda3"]
    assert rows.shape == (501, 10), run.stdout[-2000:] + run.stderr
    assert np.array_equal(rows, np.column_stack([ref[n] for n in names]))
    assert "TERMINATED" in run.stdout.splitlines(), run.stderr
    if run.returncode != 0:
        known_defect_or_fail(run, "two pythonfmu FMUs in one C host")


#: What glibc prints when pythonfmu 0.7's teardown corrupts the heap (fmu/README.md: its
#: instance frees the logger before the slave; PythonFMU issues #228 and #213).
def test_a_step_of_whole_sample_periods_runs_the_law_at_each_sample(controller_instance,
                                                                     measured) -> None:  # fmt: skip
    """A communication step of 3 sample periods equals 3 steps of one period with the
    inputs held; a step of 1.5 periods is discarded with a message, state unchanged."""
    long, short = controller_instance("three"), controller_instance("one")
    long.initialize()
    short.initialize()
    for n in range(0, 30, 3):
        row = measured[n]
        inputs = {f"{p}{j}": row[f"{p}{j}"] for p in ("q", "dq") for j in (1, 2, 3)}
        long.set(**inputs)
        assert long.step(n * H, 3 * H) == 0
        for k in range(3):
            short.set(**inputs)
            assert short.step((n + k) * H, H) == 0
        assert long.get(*OUTPUTS) == short.get(*OUTPUTS)
    before = long.get(*OUTPUTS)
    assert long.step(30 * H, 1.5 * H) == 2
    assert long.get(*OUTPUTS) == before
