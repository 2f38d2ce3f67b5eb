"""Integration tests: the controllers co-simulated with the HHA FMU through fmpy.

The paper's claims are asserted as measured properties of the paper's 4 s scenario
(default gains and scenario, eq. (20) disturbance, nominal model = plant). Where our
measurement contradicts a claim the test is an xfail(strict=True) naming the numbers, and a
plain test asserts those numbers, so that a change either way is noticed.

Tolerances: a run is deterministic (its run-to-run spread is zero), so the measured values
are asserted within bands that a real change of the plant, the controllers or the metrics
breaks: 3 % relative on magnitudes (peak and RMS errors, thrusts, energies, chattering,
estimate errors), 5 % on the overshoots (small differences of two close numbers) and 5 ms on
settling times (5 steps; measured 0.10..0.21 s). The bands leave room for changes of the
numerics that do not change the model (event location in the integrator, the
defuzzification's quadrature), which move these numbers by well under 1 %.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hha_ctrl.controllers import make_controller
from hha_ctrl.trajectory import CallableTrajectory
from hha_experiments.cosim import CosimConfig, CoSimulation, PlantSettings, run_cosimulation
from hha_experiments.metrics import estimated_disturbance, joint_metrics
from hha_experiments.results import COLUMNS, read_csv


@pytest.fixture(scope="module")
def fmu_path(tmp_path_factory):
    from fmu.build import ensure_fmu

    return ensure_fmu(tmp_path_factory.mktemp("fmu") / "HHA.fmu")


@pytest.fixture(scope="module")
def paper_runs(fmu_path):
    cfg = CosimConfig()
    return {
        name: run_cosimulation(fmu_path, make_controller(name), cfg)
        for name in ("smc", "smc-eso", "fsmc-eso")
    }


@pytest.fixture(scope="module")
def metrics(paper_runs):
    return {name: joint_metrics(r.data, name) for name, r in paper_runs.items()}


# Measured on the paper's scenario (4 s, h = 1 ms), printed by ``hha simulate --controller
# NAME``; per joint: (peak |e| for t >= 0.2 s m, RMS e over 1..4 s m, overshoot m, settling
# to 1 mm s, peak |tau| N, int tau^2 dt N^2 s, TV(tau)/s over 1..4 s N/s, RMS(-M0 z3 - D) N).
MEASURED = {
    "smc": (
        (3.634e-4, 1.893e-4, 1.684e-4, 0.143, 682.6, 5.169e5, 5.343e5, math.nan),
        (3.680e-4, 1.890e-4, 1.623e-4, 0.112, 741.1, 6.625e5, 6.327e5, math.nan),
        (3.728e-4, 2.136e-4, 2.419e-5, 0.136, 215.4, 3.795e4, 1.468e5, math.nan),
    ),
    "smc-eso": (
        (1.321e-3, 1.750e-4, 8.180e-4, 0.208, 224.6, 4.625e4, 1.855e5, 2.500),
        (1.395e-4, 3.942e-5, 1.290e-4, 0.134, 238.7, 6.227e4, 2.241e5, 5.398),
        (1.260e-3, 2.640e-5, 6.492e-5, 0.206, 68.23, 4.055e3, 4.991e4, 1.370),
    ),
    "fsmc-eso": (  # the default fuzzy preset split-m2/equal (hha claims' choice)
        (2.379e-4, 9.361e-5, 2.151e-4, 0.115, 1318.0, 3.794e5, 3.958e5, 2.949),
        (2.337e-4, 8.180e-5, 2.072e-4, 0.099, 1437.0, 4.553e5, 4.341e5, 5.562),
        (2.239e-4, 9.279e-5, 2.239e-4, 0.105, 407.6, 2.755e4, 1.226e5, 1.493),
    ),
}
REL = 0.03  # magnitudes
REL_OVERSHOOT = 0.05
SETTLING_ABS = 5e-3  # s


@pytest.mark.parametrize("name", ["smc", "smc-eso", "fsmc-eso"])
def test_measured_metrics_of_the_paper_scenario(metrics, name):
    for m, expected in zip(metrics[name], MEASURED[name], strict=True):
        peak, rms, overshoot, settling, thrust, energy, chattering, estimate = expected
        where = (name, m.joint)
        assert m.peak_error == pytest.approx(peak, rel=REL), where
        assert m.rms_error == pytest.approx(rms, rel=REL), where
        assert m.overshoot == pytest.approx(overshoot, rel=REL_OVERSHOOT), where
        assert m.settling_time == pytest.approx(settling, abs=SETTLING_ABS), where
        assert m.peak_thrust == pytest.approx(thrust, rel=REL), where
        assert m.control_energy == pytest.approx(energy, rel=REL), where
        assert m.chattering == pytest.approx(chattering, rel=REL), where
        if math.isnan(estimate):
            assert math.isnan(m.estimate_rms_error), where
        else:
            assert m.estimate_rms_error == pytest.approx(estimate, rel=REL), where


def test_measured_fuzzy_gains(paper_runs):
    """Fig. 8 with the default preset split-m2/equal: lambda(0) = 55.7, 50.8, 54.0 m/s^2
    (e(0) = +30, -20, +20 mm: far from the surface; the maximum of the first 0.2 s) and a
    mean over 1..4 s of 17.1 m/s^2 on every joint (near the centroid of the M set, 16.7),
    within 16.7..18.1."""
    data = paper_runs["fsmc-eso"].data
    t = data["time"]
    late = (t >= 1.0) & (t <= 4.0)
    for i, start in zip((1, 2, 3), (55.71, 50.76, 53.99), strict=True):
        lam = data[f"lambda{i}"]
        assert lam[0] == pytest.approx(start, rel=REL)
        assert float(lam[t <= 0.2].max()) == pytest.approx(start, rel=REL)
        assert float(np.mean(lam[late])) == pytest.approx(17.12, rel=REL)
        assert float(lam[late].min()) > 16.5 and float(lam[late].max()) < 18.5


def test_result_array_and_csv(paper_runs, tmp_path):
    r = paper_runs["fsmc-eso"]
    assert r.completed and r.message == "completed"
    assert r.data.dtype.names == COLUMNS and COLUMNS[0] == "time"
    assert len(r.data) == 4001
    np.testing.assert_array_equal(r.data["time"], np.arange(4001) * 1e-3)
    np.testing.assert_allclose(r.data["e1"], r.data["qd1"] - r.data["q1"], atol=1e-15)
    np.testing.assert_allclose(r.data[["q1", "q2", "q3"]][0].tolist(), (0.22, 0.17, 0.10))
    path = r.to_csv(tmp_path / "run.csv")
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    back = read_csv(path)
    np.testing.assert_allclose(back["tau2"], r.data["tau2"], rtol=1e-11)


def test_fmu_loop_equals_in_process_plant(paper_runs):
    """Cross-check of the FMU plumbing: the same controller on hha_plant.rk4_step."""
    from hha_plant import ArmParams, rk4_step

    c = make_controller("smc-eso")
    q, dq = (0.22, 0.17, 0.10), (0.0, 0.0, 0.0)
    c.reset(q, dq)
    data = paper_runs["smc-eso"].data
    for n in range(300):
        tau = c.step(n * 1e-3, q, dq).thrust
        np.testing.assert_allclose(tau, [data[f"tau{i}"][n] for i in (1, 2, 3)], rtol=1e-9)
        res = rk4_step(n * 1e-3, q, dq, tau, 1e-3, ArmParams())
        q, dq = res.q, res.dq


def test_claim_all_three_converge(metrics):
    # measured: settling to 1 mm within 0.10..0.21 s, RMS error over 1..4 s <= 0.23 mm
    for rows in metrics.values():
        for m in rows:
            assert m.settling_time < 0.5, m
            assert m.rms_error < 0.5e-3, m
            assert 0.09 < m.settling_time < 0.22, m
            assert m.rms_error < 0.25e-3, m


def test_claim_eso_estimate_tracks_true_disturbance(paper_runs):
    """Bound: over 1..4 s the force-equivalent estimate -M0 z3 has an RMS error below 6 N
    and a median absolute error below 1.5 N against the FMU's D (5..25 N); measured RMS
    1.3..5.4 N, median 0.33..1.09 N. The RMS is dominated by the transients after the
    Coulomb jumps 5 sgn(q') at velocity reversals (Fig. 7)."""
    for name in ("smc-eso", "fsmc-eso"):
        data = paper_runs[name].data
        t = data["time"]
        window = (t >= 1.0) & (t <= 4.0)
        dhat = estimated_disturbance(data)
        for i in (1, 2, 3):
            err = dhat[window, i - 1] - data[f"D{i}"][window]
            assert math.sqrt(np.mean(err**2)) < 6.0, (name, i)
            assert np.median(np.abs(err)) < 1.5, (name, i)
            rms, median = ESO_ESTIMATE_ERRORS[name][i - 1]
            assert math.sqrt(np.mean(err**2)) == pytest.approx(rms, rel=REL), (name, i)
            assert np.median(np.abs(err)) == pytest.approx(median, rel=REL_OVERSHOOT), (name, i)


#: Measured (RMS, median) of |-M0 z3 - D| over 1..4 s per joint, N.
ESO_ESTIMATE_ERRORS = {
    "smc-eso": ((2.500, 0.3749), (5.398, 1.092), (1.370, 0.3298)),
    "fsmc-eso": ((2.949, 0.4414), (5.562, 1.124), (1.493, 0.3818)),
}


def test_claim_smc_eso_chatters_less_than_smc(metrics):
    # measured TV(tau)/s over 1..4 s: smc 5.34e5 6.33e5 1.47e5, smc-eso 1.85e5 2.24e5 4.99e4 N/s
    for smc, eso, ratio in zip(metrics["smc"], metrics["smc-eso"], (0.347, 0.354, 0.340),
                               strict=True):  # fmt: skip
        assert eso.chattering < 0.5 * smc.chattering
        assert eso.chattering / smc.chattering == pytest.approx(ratio, rel=REL)


def test_claim_fsmc_eso_chatters_less_than_smc(metrics):
    """Holds under the default preset split-m2/equal (it did not under tens/neighbour, the
    default before the claims scorecard: ratios 0.988, 0.948, 1.207). Measured FSMC-ESO's
    TV(tau)/s over SMC's: 0.741, 0.686, 0.835."""
    for smc, fsmc, ratio in zip(metrics["smc"], metrics["fsmc-eso"], (0.7408, 0.6861, 0.8351),
                                strict=True):  # fmt: skip
        assert fsmc.chattering < smc.chattering
        assert fsmc.chattering / smc.chattering == pytest.approx(ratio, rel=REL)


#: The paper's claims that FSMC-ESO has the least of a metric, refuted under the default
#: preset (each test below is a strict xfail: it fails loudly the day the claim holds).
REFUTED_LEAST: dict[str, str] = {
    "chattering": "claim 'FSMC-ESO chatters least' (Fig. 9) fails under the default preset "
    "split-m2/equal: TV(tau)/s over 1-4 s fsmc-eso 3.96e5, 4.34e5, 1.23e5 N/s vs smc-eso "
    "1.85e5, 2.24e5, 4.99e4 (its gain settles at about 17 m/s^2, above SMC-ESO's 3/7/4)",
    "overshoot": "claim 'FSMC-ESO has the smallest overshoot' (Fig. 6) fails under the "
    "default preset split-m2/equal: overshoot (mm) smc 0.168/0.162/0.024, smc-eso "
    "0.818/0.129/0.065, fsmc-eso 0.215/0.207/0.224: not the smallest on any joint",
}


@pytest.mark.parametrize(
    "metric",
    [pytest.param(m, marks=pytest.mark.xfail(strict=True, reason=why))
     for m, why in REFUTED_LEAST.items()],
)
def test_claim_fsmc_eso_has_the_least(metrics, metric: str):
    for smc, eso, fsmc in zip(metrics["smc"], metrics["smc-eso"], metrics["fsmc-eso"], strict=True):
        assert getattr(fsmc, metric) < min(getattr(smc, metric), getattr(eso, metric))


def test_measured_fsmc_eso_chattering_against_smc_eso(metrics):
    """The numbers behind the xfail above: FSMC-ESO's TV(tau)/s over SMC-ESO's is 2.14, 1.94
    and 2.46."""
    for eso, fsmc, ratio in zip(metrics["smc-eso"], metrics["fsmc-eso"], (2.135, 1.938, 2.458),
                                strict=True):  # fmt: skip
        assert fsmc.chattering / eso.chattering == pytest.approx(ratio, rel=REL)


def test_measured_overshoots_behind_the_xfail(metrics):
    """The numbers behind the overshoot xfail (mm): smc 0.168/0.162/0.024, smc-eso
    0.818/0.129/0.065, fsmc-eso 0.215/0.207/0.224; FSMC-ESO's is the largest on joints 2 and
    3 and in the middle on joint 1."""
    smc, eso, fsmc = (tuple(m.overshoot for m in metrics[n]) for n in
                      ("smc", "smc-eso", "fsmc-eso"))  # fmt: skip
    for got, expected in ((smc, (0.1684, 0.1623, 0.02419)), (eso, (0.8176, 0.1290, 0.06498)),
                          (fsmc, (0.2151, 0.2072, 0.2239))):  # fmt: skip
        np.testing.assert_allclose(np.array(got) * 1e3, expected, rtol=REL_OVERSHOOT)
    assert smc[0] < fsmc[0] < eso[0]
    assert fsmc[1] > max(smc[1], eso[1]) and fsmc[2] > max(smc[2], eso[2])


def test_claim_fuzzy_gain_starts_near_the_top_of_fig_8_and_settles_lower(paper_runs):
    """Holds under the default preset split-m2/equal (not under tens/neighbour: its start
    47.0/37.0/40.0 m/s^2). Fig. 8's axis is 0..60 m/s^2 with ticks every 20: the start (max
    over the first 0.2 s) must lie in the top tick interval (40, 60], the mean over 1..4 s
    below it (the scorecard's rule, ``hha_experiments.claims``). Measured: start
    55.7/50.8/54.0, settles at 17.1/17.1/17.1 m/s^2 (test_measured_fuzzy_gains)."""
    from hha_experiments.claims import FIG8_AXIS, START_WINDOW

    _, top, tick = FIG8_AXIS
    data = paper_runs["fsmc-eso"].data
    t = data["time"]
    for i in (1, 2, 3):
        lam = data[f"lambda{i}"]
        assert top - tick < lam[t <= START_WINDOW].max() <= top, i
        assert lam[(t >= 1.0) & (t <= 4.0)].mean() <= top - tick, i


@pytest.mark.xfail(
    strict=True,
    reason="claim 'peak thrusts about 1000 / 800 / 200 N' (Fig. 9) fails under the default "
    "preset split-m2/equal: the largest thrust of the three controllers is 1216 / 1354 / 407 N "
    "(FSMC-ESO's on every joint), above Fig. 9's axis tops 1000 / 800 / 200 N",
)
def test_claim_peak_thrusts_fit_fig_9s_axes(paper_runs):
    from hha_experiments.claims import FIG9_AXES

    for i, (top, tick) in enumerate(FIG9_AXES, start=1):
        peak = max(float(r.data[f"tau{i}"].max()) for r in paper_runs.values())
        assert top - tick < peak <= top, (i, peak)


def test_measured_largest_thrusts_behind_the_xfail(paper_runs):
    """The numbers behind the thrust xfail: the largest thrust per joint, N: smc
    600.9/682.4/212.4, smc-eso 151.1/194.9/68.2, fsmc-eso 1216.1/1354.4/407.4."""
    expected = {"smc": (600.9, 682.4, 212.4), "smc-eso": (151.1, 194.9, 68.2),
                "fsmc-eso": (1216.1, 1354.4, 407.4)}  # fmt: skip
    for name, peaks in expected.items():
        got = [float(paper_runs[name].data[f"tau{i}"].max()) for i in (1, 2, 3)]
        np.testing.assert_allclose(got, peaks, rtol=REL)


def test_divergence_stops_with_message_and_data(fmu_path):
    """A trajectory beyond S1's stroke (max 0.315 m) drives q1 out: the run stops cleanly."""
    traj = CallableTrajectory(
        position=lambda t: (0.22 + 0.5 * t, 0.17, 0.10),
        velocity=lambda t: (0.5, 0.0, 0.0),
        acceleration=lambda t: (0.0, 0.0, 0.0),
    )
    c = make_controller("smc", trajectory=traj)
    r = run_cosimulation(fmu_path, c, CosimConfig(t_end=1.0))
    assert not r.completed
    assert "diverged" in r.message and "t = 0.19" in r.message  # q1 reaches 0.315 m there
    assert 10 < len(r.data) < 1000
    for name in COLUMNS:  # z3 is nan by design for the SMC (no observer)
        assert np.isfinite(r.data[name]).all() != name.startswith("z3"), name


def test_driven_stop_reset_and_swap(fmu_path):
    cfg = CosimConfig(t_end=0.05)
    seen: list[int] = []
    with CoSimulation(
        fmu_path, make_controller("smc"), cfg, observer=lambda n, t: seen.append(n)
    ) as sim:
        r = sim.run(until=0.01)
        assert sim.n == 10 and not sim.finished
    assert not r.completed and len(r.data) == 10 and seen == list(range(10))

    with CoSimulation(fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.021)
        assert len(sim.data) == 21
        sim.reset()
        assert sim.n == 0 and len(sim.data) == 0
        r = sim.run()
    assert r.completed and len(r.data) == 51 and r.data["time"][0] == 0.0
    full = run_cosimulation(fmu_path, make_controller("smc"), cfg)
    np.testing.assert_allclose(r.data["q1"], full.data["q1"], rtol=0, atol=1e-15)

    with CoSimulation(fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.005)
        sim.set_controller(make_controller("smc-eso"))
        r = sim.run()
    assert r.controller == "smc-eso"
    np.testing.assert_array_equal(r.data["lambda1"][:5], 16.0)
    np.testing.assert_array_equal(r.data["lambda1"][5:], 3.0)


def test_endless_driven_run_keeps_the_latest_row(fmu_path):
    cfg = CosimConfig(t_end=math.inf, record=False)
    with CoSimulation(fmu_path, make_controller("smc"), cfg) as sim:
        for _ in range(7):
            assert sim.step()
        assert sim.last_row["time"] == pytest.approx(0.006) and len(sim.data) == 1
        with pytest.raises(ValueError, match="endless"):
            sim.run()


def test_reuse_an_extracted_fmu_and_an_instance(fmu_path, tmp_path):
    """FMPy style: the caller's unzipped directory and instance are used and kept."""
    from fmpy import extract

    from hha_experiments.fmu_session import INSTANTIATED, FmuSession

    cfg = CosimConfig(t_end=0.02)
    full = run_cosimulation(fmu_path, make_controller("smc"), cfg)
    unzipped = extract(str(fmu_path), unzipdir=str(tmp_path / "x"))
    with FmuSession(unzipped, instance_name="mine") as session:
        for run in (1, 2):  # the instance is reset on close, so it can run again
            with CoSimulation(fmu_path, make_controller("smc"), cfg, session=session) as sim:
                r = sim.run()
            np.testing.assert_array_equal(r.data["q1"], full.data["q1"])
            assert session.state == INSTANTIATED and session.runs == run
    assert (tmp_path / "x" / "modelDescription.xml").is_file()


def test_reset_keeps_the_plant_settings_last_set(fmu_path):
    """reset() restarts from the initial state with the plant as last set."""
    cfg = CosimConfig(t_end=0.05)
    changed = PlantSettings(disturbance_gain=0.0, payload_mass=0.2)
    with CoSimulation(fmu_path, make_controller("smc"), cfg) as sim:
        sim.run(until=0.004)
        sim.set_plant(changed)
        sim.run(until=0.011)
        sim.reset()
        r = sim.run()
    assert r.completed and sim.plant == changed
    expected = run_cosimulation(
        fmu_path, make_controller("smc"), CosimConfig(t_end=0.05, plant=changed)
    )
    np.testing.assert_array_equal(r.data["q1"], expected.data["q1"])
    np.testing.assert_array_equal(r.data["D1"], 0.0)


def test_bad_cosim_input(fmu_path):
    with pytest.raises(ValueError, match="differs from the communication step"):
        run_cosimulation(fmu_path, make_controller("smc", step=5e-4), CosimConfig())
    with pytest.raises(ValueError, match="no FMU file"):
        run_cosimulation(fmu_path.parent / "missing.fmu", make_controller("smc"))
    with pytest.raises(ValueError, match="positive multiple"):
        CosimConfig(t_end=4.0, step=0.0015)
    with pytest.raises(ValueError, match=r"CosimConfig\.step"):
        CosimConfig(step=-1e-3)
