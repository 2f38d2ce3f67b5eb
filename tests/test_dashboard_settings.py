"""Dashboard settings, run requests, pacing, rate meter and history ring (no FMU, no browser)."""

from __future__ import annotations

import dataclasses
import math
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dashboard.settings import (
    DashboardSettings,
    SettingsStore,
    controller_config,
    plant_settings,
)
from dashboard.sim_thread import History, Pacer, RateMeter, SimulationConfig
from hha_ctrl.config import CONTROLLER_NAMES, default_config
from hha_experiments.cosim import PlantSettings
from hha_experiments.results import COLUMNS
from hha_plant import ArmParams


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_default_settings_build_the_papers_controllers(name: str) -> None:
    s = DashboardSettings(controller=name)
    assert controller_config(s) == default_config(name)


def test_plant_settings_default_to_the_plants_defaults() -> None:
    p = ArmParams()
    assert plant_settings(DashboardSettings()) == PlantSettings(
        payload_mass=p.payload_mass, disturbance_gain=p.disturbance_gain
    )


def test_gains_reach_the_library_config_per_controller() -> None:
    s = DashboardSettings(
        controller="smc-eso", surface_gain=(40.0, 30.0, 30.0), eso_switching_gain=(9.0, 7.0, 4.0),
        reaching_gain=(5.0, 6.0, 5.0), eso_bandwidth=(100.0, 60.0, 50.0),
    )  # fmt: skip
    cfg = controller_config(s)
    assert cfg.surface_gain == (40.0, 30.0, 30.0)
    assert cfg.fixed_gain == (9.0, 7.0, 4.0)
    assert cfg.reaching_gain == (5.0, 6.0, 5.0)
    assert cfg.observer.eso_bandwidth == pytest.approx((100.0, 60.0, 50.0))
    assert controller_config(s, "smc").fixed_gain == s.smc_switching_gain
    assert controller_config(s, "fsmc-eso").observer == cfg.observer
    assert s.switching_gain == (9.0, 7.0, 4.0)
    assert dataclasses.replace(s, controller="fsmc-eso").switching_gain is None


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("controller", "pid"),
        ("surface_gain", (30.0, 0.0, 30.0)),
        ("smc_switching_gain", (1.0, 2.0)),
        ("eso_switching_gain", (1.0, math.nan, 2.0)),
        ("reaching_gain", (-1.0, 5.0, 5.0)),
        ("eso_bandwidth", (80.0, 60.0, math.inf)),
        ("disturbance_gain", -0.1),
        ("payload_mass", math.nan),
        ("speed", 0.0),
        ("speed", 1000.0),
    ],
)
def test_bad_settings_raise_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        DashboardSettings(**{field: value})


@given(st.floats(allow_nan=True, allow_infinity=True), st.integers(0, 2))
@settings(max_examples=60, deadline=None)
def test_store_accepts_exactly_the_positive_finite_gains(value: float, joint: int) -> None:
    store = SettingsStore()
    v0, before = store.snapshot()
    if math.isfinite(value) and value > 0:
        after = store.set_joint("surface_gain", joint, value)
        assert after.surface_gain[joint] == value
        assert store.version == v0 + (after != before)
    else:
        with pytest.raises(ValueError, match="surface_gain"):
            store.set_joint("surface_gain", joint, value)
        assert store.snapshot() == (v0, before)


def test_store_version_counts_only_real_changes() -> None:
    store = SettingsStore()
    store.update(payload_mass=0.0)
    assert store.version == 0
    store.update(payload_mass=1.5)
    store.update(payload_mass=1.5)
    assert store.version == 1
    assert store.snapshot()[1].payload_mass == 1.5


def test_pause_blocks_and_single_steps_pass_one_by_one() -> None:
    store = SettingsStore()
    assert store.wait_for_run(0.0)
    store.set_paused(True)
    t0 = time.monotonic()
    assert not store.wait_for_run(0.05)
    assert time.monotonic() - t0 >= 0.04
    store.request_steps(2)
    assert store.wait_for_run(0.0) and store.wait_for_run(0.0)
    assert not store.wait_for_run(0.0)
    with pytest.raises(ValueError, match="integer >= 1"):
        store.request_steps(0)
    store.set_paused(False)
    assert store.wait_for_run(0.0)


def test_reset_request_wakes_a_paused_waiter() -> None:
    store = SettingsStore()
    store.set_paused(True)
    woke: list[float] = []

    def waiter() -> None:
        t0 = time.monotonic()
        store.wait_for_run(5.0)
        woke.append(time.monotonic() - t0)

    thread = threading.Thread(target=waiter)
    thread.start()
    time.sleep(0.05)
    store.request_reset()
    thread.join(2.0)
    assert woke and woke[0] < 1.0
    assert store.reset_requested and store.take_reset() and not store.take_reset()


def test_pacer_schedules_simulated_time_at_the_speed() -> None:
    h = 1e-3
    for speed in (0.25, 1.0, 4.0):
        pacer = Pacer(max_lag=0.25)
        assert pacer.delay(0.0, speed, now=100.0) == 0.0  # anchors
        # no wall time has passed: step n is due n h / speed later
        for n in (1, 10, 100):
            assert pacer.delay(n * h, speed, now=100.0) == pytest.approx(n * h / speed)
        assert pacer.delay(0.1, speed, now=100.0 + 0.1 / speed) == pytest.approx(0.0)


def test_pacer_runs_free_at_infinite_speed_and_reanchors_when_late() -> None:
    pacer = Pacer(max_lag=0.25)
    assert pacer.delay(5.0, math.inf, now=0.0) == 0.0
    pacer.delay(0.0, 1.0, now=0.0)
    assert pacer.delay(1.0, 1.0, now=1.1) == 0.0  # 0.1 s late: no wait, keeps schedule
    assert pacer.delay(1.2, 1.0, now=1.1) == pytest.approx(0.1)
    assert pacer.delay(1.3, 1.0, now=2.0) == 0.0  # 0.7 s late: new anchor (1.3, 2.0)
    assert pacer.delay(1.4, 1.0, now=2.0) == pytest.approx(0.1)
    assert pacer.delay(1.4, 2.0, now=2.0) == 0.0  # speed change: new anchor
    assert pacer.delay(1.6, 2.0, now=2.0) == pytest.approx(0.1)


def test_rate_meter_measures_the_real_time_factor() -> None:
    meter = RateMeter(span=1.0)
    assert math.isnan(meter.rate())
    for k in range(300):
        meter.add(now=k * 0.01, t_sim=k * 0.005)
    assert meter.rate() == pytest.approx(0.5)
    meter.clear()
    assert math.isnan(meter.rate())


@given(st.integers(2, 40), st.integers(0, 120), st.integers(0, 50))
@settings(max_examples=80, deadline=None)
def test_history_keeps_the_latest_rows_in_order(capacity: int, appended: int, ask: int) -> None:
    history = History(capacity)
    for n in range(appended):
        history.append((n * 1e-3, *([float(n)] * (len(COLUMNS) - 1))))
    rows = history.last(ask)
    expected = list(range(max(0, appended - min(capacity, ask)), appended))
    assert rows["q1"].tolist() == [float(n) for n in expected]
    assert np.all(np.diff(rows["time"]) > 0)
    latest = history.latest()
    assert (latest is None) == (appended == 0)
    if latest is not None:
        assert latest["q1"] == appended - 1
    assert len(history.last()) == min(capacity, appended)


def test_simulation_config_rejects_bad_values() -> None:
    with pytest.raises(ValueError, match="step"):
        SimulationConfig(step=0.0)
    with pytest.raises(ValueError, match="history"):
        SimulationConfig(history=0.005)
    assert SimulationConfig(step=1e-3, history=2.0).capacity == 2000
