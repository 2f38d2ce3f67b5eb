"""The dashboard's settings file, the min/max envelope of the traces, pause/resume and
the observer rebuild, against the real FMU (no browser)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from helpers import running_simulation, wait_until

from dashboard.app import run_csv
from dashboard.plots import TRACES, PlotConfig, envelope_data, sampled
from dashboard.settings import (
    DashboardSettings,
    RunState,
    SettingsStore,
    from_run_settings,
    run_settings,
    settings_file_text,
)
from dashboard.sim_thread import SimulationThread
from hha_cli import main
from hha_experiments.results import RESULT_DTYPE, read_csv
from hha_experiments.settings import parse_settings

H = 1e-3


@pytest.fixture
def store_and_sim(hha_fmu_path: Path) -> Iterator[tuple[SettingsStore, SimulationThread]]:
    with running_simulation(hha_fmu_path, 20) as running:
        yield running


def test_saved_settings_rerun_by_hha_simulate_give_the_same_q(
    store_and_sim: tuple[SettingsStore, SimulationThread], tmp_path: Path, capsys
) -> None:
    """Dashboard settings -> file -> ``hha simulate --settings``: the same q at every step
    as the dashboard's CSV export of that run (from reset), to 1e-12."""
    store, sim = store_and_sim
    store.update(
        controller="fsmc-eso", reading="literal", surface_gain=(25.0, 30.0, 35.0),
        reaching_gain=(5.0, 6.0, 5.0), eso_bandwidth=(80.0, 70.0, 60.0),
        boundary_layer=0.005, payload_mass=0.2, disturbance_gain=1.5,
        extra=(("mass_scale", 1.1), ("q2_0", 0.16)),
    )  # fmt: skip
    store.request_reset()
    wait_until(lambda: store.status().run_id == 2 and sim.history.count >= 1200)
    store.set_paused(True)
    wait_until(lambda: store.status().state is RunState.PAUSED)
    exported = tmp_path / "dashboard.csv"
    history = sim.history.last()
    exported.write_bytes(run_csv(history, "fsmc-eso", H))
    for name in history.dtype.names:  # the export carries every bit (%.17g)
        assert np.array_equal(read_csv(exported)[name], history[name], equal_nan=True), name
    _, settings = store.snapshot()
    path = tmp_path / "settings.toml"
    path.write_text(settings_file_text(settings, H), encoding="utf-8")
    rerun = tmp_path / "rerun.csv"
    code = main(["simulate", "--settings", str(path), "--fmu", str(sim.config.fmu_path),
                 "--set", "t_end=1.2", "--out", str(rerun)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    a, b = read_csv(exported), read_csv(rerun)
    assert a["time"][0] == 0.0 and b["time"][0] == 0.0  # the dashboard's run from reset
    n = min(len(a), len(b))
    assert n >= 1200
    assert np.array_equal(a["time"][:n], b["time"][:n])
    dq = max(float(np.max(np.abs(a[f"q{j}"][:n] - b[f"q{j}"][:n]))) for j in (1, 2, 3))
    print(f"max |dq| over {n} steps: {dq:.3g} m")
    assert dq <= 1e-12
    assert a["q2"][0] == 0.16 and np.any(a["lambda1"] != a["lambda1"][0])


def test_settings_file_round_trip_through_the_dashboard() -> None:
    settings = DashboardSettings(
        controller="smc", smc_switching_gain=(10.0, 11.0, 12.0), boundary_layer=0.02,
        extra=(("fuzzy_scale", 1.5), ("dq1_0", 0.01)), t_end=2.0,
    )  # fmt: skip
    text = settings_file_text(settings)
    assert "fuzzy_scale" not in text  # does not apply to the SMC
    loaded = DashboardSettings(**from_run_settings(parse_settings(text)))
    assert loaded.smc_switching_gain == (10.0, 11.0, 12.0)
    assert loaded.boundary_layer == 0.02 and loaded.t_end == 2.0
    assert dict(loaded.extra) == {"dq1_0": 0.01}
    command = run_settings(settings).command_line()
    assert command.startswith("hha simulate --set controller=smc")
    assert "--set Lambda2=11.0" in command and "--set boundary_layer=0.02" in command


def _square_wave(amplitude: float, seconds: float) -> np.ndarray:
    n = round(seconds / H)
    rows = np.zeros(n, dtype=RESULT_DTYPE)
    rows["time"] = np.arange(n) * H
    for j in (1, 2, 3):  # 1 kHz bang-bang: the sign flips every step, as sgn(S) does
        rows[f"tau{j}"] = amplitude * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    return rows


def test_the_envelope_keeps_a_1khz_square_wave_at_full_amplitude() -> None:
    amplitude = 1000.0
    config = PlotConfig()
    rows = _square_wave(amplitude, config.window)
    tau = next(spec for spec in TRACES if spec.key == "tau")
    data = envelope_data(rows, tau, config, H)
    assert len(data[0]) <= config.columns + 1  # bounded by the columns, not the rows
    assert len(data) == 1 + 2 * 3  # time, then a low and a high series per joint
    for lows, highs in zip(data[1::2], data[2::2], strict=True):
        assert np.all(lows == -amplitude) and np.all(highs == amplitude)  # in every column
    # what sampling every 10th step drew: only one side of the band (aliasing)
    aliased = sampled(rows, config.sample_every, H)["tau1"]
    assert np.all(aliased == amplitude)


def test_pause_resume_pause_lets_no_stale_step_through(
    store_and_sim: tuple[SettingsStore, SimulationThread],
) -> None:
    store, sim = store_and_sim
    store.set_paused(True)
    wait_until(lambda: store.status().state is RunState.PAUSED)
    store.request_steps(100_000)  # credit for single steps ...
    store.set_paused(False)  # ... then resume (the credit must go) ...
    store.set_paused(True)  # ... and pause again at once
    count = sim.history.count  # at most the step in flight may still end
    time.sleep(0.5)
    stale = sim.history.count - count
    assert stale <= 1, f"{stale} stale steps ran"
    count = sim.history.count
    store.request_steps(3)
    wait_until(lambda: sim.history.count == count + 3)
    time.sleep(0.2)
    assert sim.history.count == count + 3


@pytest.mark.parametrize("controller", ["smc-eso", "fsmc-eso"])
def test_a_bandwidth_change_rebuilds_the_controller(
    controller: str, store_and_sim: tuple[SettingsStore, SimulationThread]
) -> None:
    store, sim = store_and_sim
    store.update(controller=controller)
    wait_until(lambda: store.status().controller == controller)
    store.set_joint("eso_bandwidth", 1, 95.0)
    wait_until(lambda: store.status().controller_config.observer.eso_bandwidth[1] == 95.0)
    assert store.status().controller == controller
    t = store.status().applied_time
    wait_until(lambda: sim.history.latest()["time"] > t + 0.05)
    assert store.status().refused == ""
