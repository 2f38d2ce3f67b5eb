"""Control law and metrics against references computed here by hand or from first principles.

* a full FSMC-ESO step: lambda from the rule table and sets typed below (Table 1 as decoded
  in the project's reading notes, output peaks as documented in ``hha_ctrl.fuzzy``), tau
  from eq. (8)-(10), (13)-(14) written out here;
* each joint's ESO: the discrete matrices computed here from (3 w0, 3 w0^2, w0^3) per
  joint, forward Euler or zero-order hold (``scipy.linalg.expm``), checked through the
  controller's own update;
* every metric on short series whose answers are worked out by hand in the comments.

The nominal model pieces M0, C0, G0 are the plant's ``mass_matrix``, ``coriolis_matrix``
and ``gravity_vector``; those are verified independently of the generated code in
``test_plant_laws.py`` (kinetic energy from the named points' velocities, Euler-Lagrange by
differences) and ``test_plant_references.py`` (gravity from a potential summed there).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from hha_ctrl.config import ControllerConfig, FixedGain
from hha_ctrl.controllers import make_controller
from hha_ctrl.eso import EsoConfig
from hha_ctrl.fuzzy import FuzzySchedulerConfig
from hha_experiments.metrics import joint_metrics
from hha_experiments.results import RESULT_DTYPE
from hha_plant import ArmParams, coriolis_matrix, gravity_vector, mass_matrix

H = 1e-3
P = ArmParams()
PI = math.pi

# --- the fuzzy scheduler's data, typed here ------------------------------------------

# Output sets (left foot, peak, right foot), m/s^2, of the tens/neighbour preset (the step
# below runs it explicitly; the default preset is another): peaks 2 8 14 20 30 40 50, each
# foot at the neighbouring peak, VVS's left at 0 and VVB's right at 60 (the universe's ends).
OUT = {
    "VVS": (0, 2, 8), "VS": (2, 8, 14), "S": (8, 14, 20), "M": (14, 20, 30),
    "B": (20, 30, 40), "VB": (30, 40, 50), "VVB": (40, 50, 60),
}  # fmt: skip
# Table 1 rows e' = NB..PB, columns e = NB..PB (only the cells used below are needed, but
# the rows are typed whole so that a reader can check them against the notes).
TABLE_1 = {
    "NM": ("B", "M", "S", "VS", "S", "M", "B"),
    "ZO": ("VVB", "VB", "B", "M", "B", "VB", "VVB"),
    "PM": ("B", "M", "S", "VS", "S", "M", "B"),
}
E_SETS = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")  # peaks -0.03 .. 0.03 step 0.01 m


def _triangle_centroid(label: str) -> float:
    a, b, c = OUT[label]
    return (a + b + c) / 3


# --- one FSMC-ESO step by hand ---------------------------------------------------------

# At t = 0 the paper's trajectory is qd = (0.25, 0.15, 0.12) m, qd' = (-0.05 pi, 0.05 pi, 0)
# m/s, qd'' = (0, 0, -0.03 pi^2) m/s^2. Chosen errors, one per joint:
#   joint 1: e = +0.015 m (PS and PM at 0.5 each), e' = 0 (ZO): rules (ZO, PS) -> B and
#            (ZO, PM) -> VB, both cut at 0.5. B's plateau ends at 35 where VB's begins, so
#            the aggregate rises 20..25, is flat at 0.5 on 25..45 and falls 45..50:
#            symmetric about 35, lambda = 35. S = 0 + 30 * 0.015 = 0.45 m/s > 0.
#   joint 2: e = -0.02 m (NM), e' = +1.2 m/s (PM): rule (PM, NM) -> M fully: lambda = the
#            centroid of (14, 20, 30) = 64/3. S = 1.2 - 30 * 0.02 = 0.6 m/s > 0.
#   joint 3: e = 0 (ZO), e' = -1.2 m/s (NM): rule (NM, ZO) -> VS fully: lambda = 8.
#            S = -1.2 m/s < 0.
# Fed S instead of e', joints 1 and 2 would give other sets (e' = 0.45: ZO 0.25, PS 0.75;
# e' = 0.6: PS): a different lambda.
E = (0.015, -0.02, 0.0)
DE = (0.0, 1.2, -1.2)
QD0 = (0.25, 0.15, 0.12)
VD0 = (-0.05 * PI, 0.05 * PI, 0.0)
AD0 = (0.0, 0.0, -0.03 * PI**2)
Z3 = (1.5, -2.0, 0.7)  # m/s^2, the observer's disturbance estimate going into the step


def test_hand_lambdas_follow_from_the_typed_table() -> None:
    """The hand values above, read off the typed table (guards the comments)."""
    assert TABLE_1["ZO"][E_SETS.index("PS")] == "B" and TABLE_1["ZO"][E_SETS.index("PM")] == "VB"
    assert OUT["B"][2] - 5 == OUT["VB"][0] + 5 == 35  # B's cut at 0.5 ends where VB's starts
    assert TABLE_1["PM"][E_SETS.index("NM")] == "M"
    assert TABLE_1["NM"][E_SETS.index("ZO")] == "VS"
    assert _triangle_centroid("M") == pytest.approx(64 / 3)


def test_fsmc_eso_step_by_hand() -> None:
    K, k = 30.0, 5.0
    lam = (35.0, _triangle_centroid("M"), _triangle_centroid("VS"))
    q = tuple(QD0[i] - E[i] for i in range(3))
    dq = tuple(VD0[i] - DE[i] for i in range(3))
    s = [DE[i] + K * E[i] for i in range(3)]
    assert [math.copysign(1, x) for x in s] == [1, 1, -1]

    tens = FuzzySchedulerConfig.from_reading("tens", "neighbour")
    c = make_controller("fsmc-eso", config=ControllerConfig(switching=tens, observer=EsoConfig()))
    c.reset(q, dq)
    c.observer.state = tuple((q[i], dq[i], Z3[i]) for i in range(3))
    sig = c.step(0.0, q, dq)
    tau = sig.thrust

    np.testing.assert_allclose(sig.switching_gain, lam, rtol=0, atol=1e-9)
    np.testing.assert_allclose(sig.error, E, atol=1e-15)
    np.testing.assert_allclose(sig.error_rate, DE, atol=1e-14)
    np.testing.assert_allclose(sig.surface, s, atol=1e-13)
    assert sig.disturbance_estimate == Z3
    # eq. (8)-(10) and (13)-(14): tau = M0 (qd'' + K e' + Lambda sgn(S) + k S - z3) + C0 q' + G0
    a = [AD0[i] + K * DE[i] + lam[i] * math.copysign(1, s[i]) + k * s[i] - Z3[i] for i in range(3)]
    m, cm, g = (np.array(f) for f in (mass_matrix(q, P), coriolis_matrix(q, dq, P),
                                      gravity_vector(q, P)))  # fmt: skip
    expected = m @ np.array(a) + cm @ np.array(dq) + g
    np.testing.assert_allclose(tau, expected, rtol=1e-11, atol=1e-9)


# --- each joint's ESO from its own bandwidth, with the configured discretization -------

BANDWIDTHS = (50.0, 70.0, 90.0)  # rad/s, all different so that a mix-up shows


def _continuous(w: float) -> tuple[np.ndarray, np.ndarray]:
    """eq. (12) with beta = (3 w, 3 w^2, w^3): z' = A z + B (y, v)."""
    b1, b2, b3 = 3 * w, 3 * w**2, w**3
    a = np.array([[-b1, 1, 0], [-b2, 0, 1], [-b3, 0, 0]], dtype=float)
    b = np.array([[b1, 0], [b2, 1], [b3, 0]], dtype=float)
    return a, b


def _discrete(w: float, method: str) -> tuple[np.ndarray, np.ndarray]:
    a, b = _continuous(w)
    if method == "euler":
        return np.eye(3) + H * a, H * b
    aug = np.zeros((5, 5))
    aug[:3, :3], aug[:3, 3:] = a, b
    phi = expm(aug * H)  # zero-order hold of y and v over the step
    return phi[:3, :3], phi[:3, 3:]


def test_bandwidth_form_gains_per_joint() -> None:
    cfg = EsoConfig.from_eso_bandwidth(BANDWIDTHS)
    for gains, w in zip(cfg.gains, BANDWIDTHS, strict=True):
        assert gains == (3 * w, 3 * w**2, w**3)
    # the paper's printed gains (Section 4) are this form with 80, 60, 60 rad/s
    assert EsoConfig().gains == (
        (240.0, 19200.0, 512000.0), (180.0, 10800.0, 216000.0), (180.0, 10800.0, 216000.0),
    )  # fmt: skip


@pytest.mark.parametrize("method", ["euler", "zoh"])
@pytest.mark.parametrize("name", ["smc-eso", "fsmc-eso"])
def test_each_joint_observer_uses_its_own_gains_and_the_configured_discretization(
    name: str, method: str
) -> None:
    """One controller step moves the observer state by z+ = Ad z + Bd (q, v) with Ad, Bd
    computed here per joint; v = M0^-1 (tau - C0 q' - G0) is the nominal acceleration of
    the thrust the step sent (eq. 12)."""
    observer = EsoConfig.from_eso_bandwidth(BANDWIDTHS, method)
    switching = FixedGain((3.0, 7.0, 4.0)) if name == "smc-eso" else FuzzySchedulerConfig()
    c = make_controller(name, config=ControllerConfig(switching=switching, observer=observer))
    q, dq = (0.23, 0.16, 0.11), (0.02, -0.03, 0.01)
    z0 = ((0.2305, 0.018, 0.9), (0.1597, -0.031, -1.3), (0.1102, 0.012, 0.4))
    c.reset(q, dq)
    c.observer.state = z0
    tau = np.array(c.step(0.25, q, dq).thrust)
    m, cm, g = (np.array(f) for f in (mass_matrix(q, P), coriolis_matrix(q, dq, P),
                                      gravity_vector(q, P)))  # fmt: skip
    v = np.linalg.solve(m, tau - cm @ np.array(dq) - g)
    for j, w in enumerate(BANDWIDTHS):
        ad, bd = _discrete(w, method)
        expected = ad @ np.array(z0[j]) + bd @ np.array([q[j], v[j]])
        np.testing.assert_allclose(c.observer.state[j], expected, rtol=1e-9, atol=1e-12)


def test_euler_and_zoh_observers_differ_measurably() -> None:
    """The check above can tell the two discretizations apart at these states."""
    ad_e, _ = _discrete(90.0, "euler")
    ad_z, _ = _discrete(90.0, "zoh")
    assert np.abs(ad_e - ad_z).max() > 1e-3


# --- metrics on series known by hand ---------------------------------------------------

T = np.arange(41) * 0.1  # 0 .. 4 s
Q_POSE = (0.25, 0.15, 0.09)
Z3_CONST = (0.5, -1.5, 2.0)  # none of magnitude 1: a product cannot pass for a quotient
EST_ERR = (1.0, 2.0, 0.25)  # N: |(-M0 z3) - D| on 1..4 s, alternating in sign
RMS1 = math.sqrt((30 * 0.6e-3**2 + 0.9e-3**2) / 31)  # joint 1's RMS error over 1..4 s, m


def _series() -> np.ndarray:
    data = np.zeros(len(T), dtype=RESULT_DTYPE)
    data["time"] = T
    alt = np.array([(-1.0) ** (n - 10) for n in range(len(T))])  # +1 at t = 1.0 s
    late = T >= 1.0 - 1e-12
    # joint 1: e(0) = +10 mm, crosses zero, -2 mm at 0.3 s, 1.5 mm at 0.4 s, inside 1 mm
    # from 0.5 s on, +-0.6 mm from 1 s
    e1 = np.array([0.010, 0.005, 0.0025, -0.002, 0.0015, 0.0008, 4e-4, 4e-4, 4e-4, 4e-4]
                  + [0.0] * 31)  # fmt: skip
    e1[late] = 6e-4 * alt[late]
    e1[-1] = 9e-4  # the window's last sample (t = 4 s) differs from the others
    data["e1"], data["e2"] = e1, -2 * e1
    data["e3"][1] = 5e-4  # joint 3: starts at zero, one sample at 0.5 mm
    tau1 = np.full(len(T), 3.0)
    tau1[1] = -50.0
    tau1[late] = 3.0 * alt[late]
    data["tau1"], data["tau2"], data["tau3"] = tau1, 2 * tau1, -7.0
    m = np.array(mass_matrix(Q_POSE, P))
    dhat = -m @ np.array(Z3_CONST)
    for i in range(3):
        data[f"q{i + 1}"] = Q_POSE[i]
        data[f"z3{i + 1}"] = Z3_CONST[i]
        data[f"D{i + 1}"] = np.where(late, dhat[i] - EST_ERR[i] * alt, dhat[i] + 100.0)
    return data


def test_metrics_of_hand_series() -> None:
    j1, j2, j3 = joint_metrics(_series(), "hand")
    # peak |e| for t >= 0.2 s: 2.5 mm at 0.2 s (joint 2: twice), 0 on joint 3
    assert (j1.peak_error, j2.peak_error, j3.peak_error) == pytest.approx((2.5e-3, 5e-3, 0.0))
    # RMS over 1..4 s (31 samples, both ends in): 30 of +-0.6 mm and 0.9 mm at 4 s (joint 2:
    # twice)
    rms1 = math.sqrt((30 * 0.6e-3**2 + 0.9e-3**2) / 31)
    assert (j1.rms_error, j2.rms_error, j3.rms_error) == pytest.approx((rms1, 2 * rms1, 0.0))
    # overshoot: the largest excursion past zero opposite e(0): 2 mm (joint 2 started
    # negative and went to +4 mm); e(0) = 0 on joint 3 has no side: nan
    assert (j1.overshoot, j2.overshoot) == pytest.approx((2e-3, 4e-3))
    assert math.isnan(j3.overshoot)
    # settling to 1 mm: last sample above is 1.5 mm at 0.4 s -> 0.5 s; joint 2 ends at
    # 1.2 mm: not settled (nan); joint 3 never leaves the band: 0 s
    assert j1.settling_time == pytest.approx(0.5)
    assert math.isnan(j2.settling_time)
    assert j3.settling_time == 0.0
    # peak |tau|: 50 N (spike at 0.1 s), 100 N, 7 N
    assert (j1.peak_thrust, j2.peak_thrust, j3.peak_thrust) == pytest.approx((50, 100, 7))
    # int tau^2 dt, trapezoid on 0.1 s: the two segments at the spike 2 * 0.1 * (9 + 2500)/2
    # = 250.9, the other 38 segments 0.1 * 9 each = 34.2: 285.1 N^2 s (joint 2: 4x);
    # joint 3: 49 * 4 s = 196
    assert (j1.control_energy, j2.control_energy, j3.control_energy) == pytest.approx(
        (285.1, 4 * 285.1, 196.0), rel=1e-12
    )
    # chattering: from 1 s, 30 reversals of 6 N over 3 s = 60 N/s (joint 2: 120), none on 3
    assert (j1.chattering, j2.chattering, j3.chattering) == pytest.approx((60, 120, 0))
    # ESO estimate RMS error: |(-M0 z3) - D| = 1, 2, 0.25 N over 1..4 s (100 N before 1 s
    # lies outside the window)
    assert (j1.estimate_rms_error, j2.estimate_rms_error, j3.estimate_rms_error) == (
        pytest.approx(EST_ERR, rel=1e-9)
    )
    assert j1.controller == "hand" and (j1.joint, j2.joint, j3.joint) == (1, 2, 3)


def test_metrics_without_observer_have_no_estimate_error() -> None:
    data = _series()
    for i in (1, 2, 3):
        data[f"z3{i}"] = np.nan
    rows = joint_metrics(data, "smc")
    assert all(math.isnan(r.estimate_rms_error) for r in rows)
    assert rows[0].settling_time == pytest.approx(0.5)  # the rest is unchanged


def test_metrics_table_and_csv_of_hand_series() -> None:
    from hha_experiments.metrics import metrics_csv, metrics_markdown

    rows = list(joint_metrics(_series(), "hand"))
    assert metrics_markdown(rows).splitlines() == [
        "| controller | joint | peak abs(e), t >= 0.2 s (mm) | RMS e 1-4 s (mm) | overshoot (mm)"
        " | settling to 1 mm (s) | peak abs(tau) (N) | int tau^2 dt (N^2 s) | TV(tau)/s 1-4 s"
        " (N/s) | RMS(-M0 z3 - D) 1-4 s (N) |",
        "|---|---|---|---|---|---|---|---|---|---|",
        f"| hand | 1 | 2.500 | {RMS1 * 1e3:.4f} | 2.000 | 0.500 | 50.0 | 285.1 | 60 | 1.00 |",
        f"| hand | 2 | 5.000 | {2 * RMS1 * 1e3:.4f} | 4.000 | - | 100.0 | 1140 | 120 | 2.00 |",
        "| hand | 3 | 0.000 | 0.0000 | - | 0.000 | 7.0 | 196 | 0 | 0.25 |",
    ]
    lines = metrics_csv(rows).splitlines()
    assert lines[0] == (
        "controller,joint,peak_error,rms_error,overshoot,settling_time,peak_thrust,"
        "control_energy,chattering,estimate_rms_error"
    )
    expected = [
        (1, 2.5e-3, RMS1, 2e-3, 0.5, 50.0, 285.1, 60.0, 1.0),
        (2, 5e-3, 2 * RMS1, 4e-3, math.nan, 100.0, 1140.4, 120.0, 2.0),
        (3, 0.0, 0.0, math.nan, 0.0, 7.0, 196.0, 0.0, 0.25),
    ]
    assert len(lines) == 4 and metrics_csv(rows).endswith("\n")
    for line, values in zip(lines[1:], expected, strict=True):
        cells = line.split(",")
        assert cells[0] == "hand"
        np.testing.assert_allclose([float(c) for c in cells[1:]], values, rtol=1e-12)
    assert metrics_csv([]) == "\n"
    assert rows[0].as_dict()["settling_time"] == pytest.approx(0.5)


def test_estimated_disturbance_uses_the_given_nominal_model() -> None:
    from hha_experiments.metrics import estimated_disturbance

    data = _series()
    data["z31"][3] = np.nan  # a row without an estimate stays nan
    heavy = ArmParams(payload_mass=1.0)
    est = estimated_disturbance(data, heavy)
    expected = -np.array(mass_matrix(Q_POSE, heavy)) @ np.array(Z3_CONST)
    np.testing.assert_allclose(est[0], expected, rtol=1e-12)
    assert np.isnan(est[3]).all() and np.isfinite(est[4]).all()
    assert not np.allclose(expected, -np.array(mass_matrix(Q_POSE, P)) @ np.array(Z3_CONST))
    rows = joint_metrics(data, "hand", heavy)
    assert rows[0].estimate_rms_error != pytest.approx(EST_ERR[0], rel=1e-3)


def test_metric_windows_clip_to_short_runs() -> None:
    """A run shorter than 1 s has no RMS / chattering / estimate window (nan), and a run of
    one row is refused."""
    data = _series()[:8]  # 0 .. 0.7 s
    j1 = joint_metrics(data, "short")[0]
    assert math.isnan(j1.rms_error) and math.isnan(j1.chattering)
    assert math.isnan(j1.estimate_rms_error)
    assert j1.peak_error == pytest.approx(2.5e-3) and j1.peak_thrust == 50.0
    with pytest.raises(ValueError, match=r"^metrics need a run of at least two rows$"):
        joint_metrics(_series()[:1], "one")
    # the windows include their end points (t = 1 s and t = 4 s)
    data = _series()
    data["e1"][10] = 0.05  # at exactly 1.0 s: inside the RMS window
    assert joint_metrics(data, "x")[0].rms_error > 6e-3


def test_metric_edges() -> None:
    """Two rows are enough; a sample exactly at 1 mm is inside the settling band; a run that
    ends exactly at 1 s has no chattering window, one that ends at 1.5 s has one."""
    data = _series()
    two = joint_metrics(data[:2], "two")[0]  # 0 and 0.1 s: no peak window (t >= 0.2 s) yet
    assert math.isnan(two.peak_error) and two.peak_thrust == 50.0
    data["e1"][:6] = (0.002, 0.001, 0.0005, 0.0005, 0.001, 0.0005)
    assert joint_metrics(data, "band")[0].settling_time == pytest.approx(0.1)
    assert math.isnan(joint_metrics(_series()[:11], "1s")[0].chattering)
    # 1.0 .. 1.5 s: five reversals of 6 N in 0.5 s
    assert joint_metrics(_series()[:16], "1.5s")[0].chattering == pytest.approx(60.0)


def test_csv_of_one_row() -> None:
    from hha_experiments.metrics import metrics_csv

    rows = joint_metrics(_series(), "hand")[:1]
    assert metrics_csv(list(rows)).splitlines()[1].startswith("hand,1,0.0025,")
