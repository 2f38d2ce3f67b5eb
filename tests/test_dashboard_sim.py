"""The dashboard's simulation thread against the real FMU (through fmpy), no browser.

Runs at "as fast as it goes" so the checks take little wall time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from helpers import running_simulation, wait_until
from hypothesis import given, settings
from hypothesis import strategies as st

from dashboard.app import run_csv
from dashboard.observer_report import analysis_markdown
from dashboard.plots import TRACES, sampled, trace_arrays, window_metrics
from dashboard.settings import DashboardSettings, RunState
from dashboard.sim_thread import SimulationThread
from hha_experiments.metrics import estimated_disturbance
from hha_experiments.results import COLUMNS, read_csv

H = 1e-3


@pytest.fixture
def sim(hha_fmu_path: Path) -> Iterator[SimulationThread]:
    with running_simulation(hha_fmu_path, 50) as running:
        yield running[1]


def test_rows_follow_the_step_grid_and_match_the_controller(sim: SimulationThread) -> None:
    wait_until(lambda: sim.history.count > 600)
    rows = sim.history.last()
    n = np.rint(rows["time"] / H)
    assert np.all(np.diff(n) == 1)
    assert rows["time"] == pytest.approx(n * H, abs=1e-12)  # t0 + n h, not accumulated
    assert np.allclose(rows["e1"], rows["qd1"] - rows["q1"])
    assert np.all(rows["lambda1"] == 3.0) and np.all(rows["lambda2"] == 7.0)  # SMC-ESO Lambda
    wait_until(lambda: sim.store.status().time > 0.5)  # the status is published less often
    assert sim.store.status().controller == "smc-eso"


def test_the_status_time_never_lags_the_history(sim: SimulationThread) -> None:
    # the status is read after the history: it must be at least as far (the time of the
    # step after the latest row, or that row's while the thread is between the two)
    wait_until(lambda: sim.history.count > 10)
    for _ in range(200):
        latest = float(sim.history.latest()["time"])
        assert sim.store.status().time >= latest - 1e-12
        time.sleep(0.001)


def test_a_gain_change_reaches_the_running_controller(sim: SimulationThread) -> None:
    store = sim.store
    store.set_joint("eso_switching_gain", 0, 12.5)
    wait_until(lambda: store.status().controller_config.fixed_gain[0] == 12.5)
    t_applied = store.status().applied_time
    wait_until(lambda: sim.history.latest()["time"] > t_applied + 0.2)
    rows = sim.history.last()
    after = rows["time"] >= t_applied - 1e-9
    assert np.all(rows["lambda1"][after] == 12.5)
    assert np.all(rows["lambda1"][~after] == 3.0) and (~after).any()
    assert store.status().run_id == 1  # same run, no restart


def test_controller_switch_and_plant_change_apply_while_running(sim: SimulationThread) -> None:
    store = sim.store
    store.update(controller="fsmc-eso", disturbance_gain=2.0)
    wait_until(lambda: store.status().controller == "fsmc-eso")
    assert store.status().plant.disturbance_gain == 2.0
    t = store.status().time
    wait_until(lambda: sim.history.latest()["time"] > t + 0.3)
    rows = sim.history.last(200)
    assert len(set(rows["lambda1"].tolist())) > 1  # the fuzzy scheduler moves lambda


def test_a_refused_setting_is_reported_and_the_run_goes_on(sim: SimulationThread) -> None:
    store = sim.store
    before = store.status().controller_config
    store.set_joint("eso_bandwidth", 0, 2100.0)  # euler observer unstable: w0 h > 2
    wait_until(lambda: store.status().refused != "")
    status = store.status()
    assert "unstable" in status.refused and status.controller_config == before
    t = status.time
    wait_until(lambda: store.status().time > t + 0.2)
    assert store.status().state is RunState.RUNNING
    store.set_joint("eso_bandwidth", 0, 90.0)
    wait_until(lambda: store.status().refused == "")
    assert store.status().controller_config.observer.eso_bandwidth[0] == pytest.approx(90.0)


def test_divergence_stops_the_run_and_reset_recovers(sim: SimulationThread) -> None:
    store = sim.store
    store.update(controller="smc", payload_mass=5.0)  # the SMC cannot hold 5 kg
    wait_until(lambda: store.status().state is RunState.STOPPED, timeout=40.0)
    status = store.status()
    assert status.message.startswith("diverged") and sim.is_alive()
    time.sleep(0.2)
    assert store.status().state is RunState.STOPPED  # waits for the user
    store.update(payload_mass=0.0)
    store.request_reset()
    wait_until(lambda: store.status().run_id == 2 and store.status().state is RunState.RUNNING)
    wait_until(lambda: sim.history.count > 100)
    assert sim.history.last()["time"][0] == 0.0  # a fresh run from the initial state
    assert store.status().plant.payload_mass == 0.0


def test_pause_holds_time_and_single_steps_advance_exactly(sim: SimulationThread) -> None:
    store = sim.store
    store.set_paused(True)
    wait_until(lambda: store.status().state is RunState.PAUSED)
    count = sim.history.count
    time.sleep(0.3)
    assert sim.history.count == count
    store.request_steps(7)
    wait_until(lambda: sim.history.count == count + 7)
    time.sleep(0.2)
    assert sim.history.count == count + 7
    store.set_paused(False)
    wait_until(lambda: sim.history.count > count + 200)


def test_traces_metrics_and_csv_from_the_history(sim: SimulationThread, tmp_path: Path) -> None:
    wait_until(lambda: sim.history.count > 3500)
    rows = sim.history.last()
    # every 10th step, on the absolute step grid
    plot_rows = sampled(rows, 10, H)
    assert np.all(np.rint(plot_rows["time"] / H) % 10 == 0)
    data, finite = trace_arrays(plot_rows, TRACES[0])
    assert finite and np.allclose(data[1], plot_rows["e1"] * 1e3)
    d_spec = next(spec for spec in TRACES if spec.key == "D")
    d_data, d_finite = trace_arrays(plot_rows, d_spec)
    assert d_finite
    assert np.allclose(d_data[4], estimated_disturbance(plot_rows)[:, 0])
    # RMS and chattering of the last 3 s, against their definitions
    metrics = window_metrics(rows, "smc-eso")
    recent = rows[rows["time"] >= rows["time"][-1] - 3.0 - 1e-12]
    assert metrics[0].rms_error == pytest.approx(math.sqrt(np.mean(recent["e1"] ** 2)))
    span = recent["time"][-1] - recent["time"][0]
    tv = np.sum(np.abs(np.diff(recent["tau2"]))) / span
    assert metrics[1].chattering == pytest.approx(tv, rel=1e-9)
    # export: the library's CSV format, read back by its reader
    path = tmp_path / "run.csv"
    path.write_bytes(run_csv(rows, "smc-eso", H))
    back = read_csv(path)
    assert back.dtype.names == COLUMNS
    assert np.allclose(back["tau1"], rows["tau1"], rtol=1e-10)


def test_observer_report_warns_when_the_discrete_observer_is_unstable() -> None:
    ok = analysis_markdown(DashboardSettings(), H)
    assert "stable at this step" in ok and "UNSTABLE" not in ok
    assert "| 1 | -80 (x3) | 0.92 (x3) | 0.9200 |" in ok  # euler: z = 1 - w0 h
    bad = analysis_markdown(DashboardSettings(eso_bandwidth=(2100.0, 60.0, 60.0)), H)
    assert "joint 1's discrete observer is UNSTABLE" in bad
    assert "1.1000" in bad  # |1 - 2100 * 0.001|


def test_a_slider_drag_does_not_rebuild_the_controller_per_update(
    sim: SimulationThread, monkeypatch: pytest.MonkeyPatch
) -> None:
    import dashboard.settings as settings_module  # the thread builds through build_controller

    builds: list[float] = []
    real = settings_module.make_controller

    def counting(*args: object, **kwargs: object) -> object:
        builds.append(time.monotonic())
        return real(*args, **kwargs)

    monkeypatch.setattr(settings_module, "make_controller", counting)
    store = sim.store
    t0 = time.monotonic()
    for k in range(200):  # a drag: 200 values in about 0.6 s
        store.set_joint("surface_gain", 0, 30.0 + 0.1 * (k + 1))
        time.sleep(0.003)
    wall = time.monotonic() - t0
    wait_until(lambda: store.status().controller_config.surface_gain[0] == pytest.approx(50.0))
    interval = sim.config.apply_interval
    assert 1 <= len(builds) <= wall / interval + 2
    assert np.all(np.diff(builds) >= interval * 0.9)


def _rotate(quat: tuple[float, float, float, float], v: np.ndarray) -> np.ndarray:
    """v rotated by the unit quaternion (w, x, y, z), via its rotation matrix."""
    w, x, y, z = quat
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip
    return r @ v


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(*[st.floats(-1.0, 1.0)] * 3),
    st.tuples(*[st.floats(-1.0, 1.0)] * 3),
)
def test_a_segment_pose_turns_the_cylinder_axis_onto_the_segment(a, b) -> None:
    from dashboard.scene import segment_pose

    mid, quat, length = segment_pose(a, b)
    d = np.subtract(b, a)
    assert length == pytest.approx(np.linalg.norm(d), abs=1e-12)
    np.testing.assert_allclose(mid, np.add(a, b) / 2, atol=1e-15)
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-12)
    if length > 1e-6:
        # within 1e-12 of straight down the half turn about x is used: off by <= 1.5e-6 rad
        np.testing.assert_allclose(_rotate(quat, np.array([0.0, 0.0, 1.0])), d / length,
                                   atol=2e-6)  # fmt: skip
