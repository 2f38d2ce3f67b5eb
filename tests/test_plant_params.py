"""Parameter validation, stroke range and the public API's bad-input behaviour."""

from __future__ import annotations

import math

import pytest

import hha_plant as hp

P = hp.ArmParams()
PAPER_QD_EXTREMES = ((0.20, 0.30), (0.10, 0.20), (0.06, 0.12))  # m, from NOTES.md


@pytest.mark.parametrize("name", ["l0", "l2", "l5", "rho2", "m9", "motor3_mass", "mass_scale"])
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf])
def test_non_positive_or_non_finite_field_is_rejected(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"ArmParams.{name} "):
        P.replace(**{name: value})


def test_negative_payload_or_disturbance_gain_is_rejected() -> None:
    with pytest.raises(ValueError, match="payload_mass"):
        P.replace(payload_mass=-0.1)
    with pytest.raises(ValueError, match="disturbance_gain"):
        P.replace(disturbance_gain=-1.0)
    with pytest.raises(ValueError, match=r"ArmParams\.g "):
        P.replace(g=-9.8)


def test_unknown_field_is_rejected() -> None:
    with pytest.raises(ValueError, match="no field"):
        P.replace(paylod_mass=1.0)


def test_stroke_contains_paper_trajectory_with_1cm_margin() -> None:
    for (lo, hi), (qmin, qmax) in zip(P.stroke_ranges, PAPER_QD_EXTREMES, strict=True):
        assert lo <= qmin - 0.01
        assert hi >= qmax + 0.01
    lo, hi = P.stroke_ranges[0]
    assert lo <= hp.PAPER_INITIAL_POSITION[0] <= hi


def test_singular_stroke_is_rejected() -> None:
    # q1 + q2 small enough that A-B-C cannot close
    with pytest.raises(ValueError, match="upper linkage"):
        P.replace(q1_range=(0.10, 0.315), q2_range=(0.05, 0.215))
    # q3 near the slider-crank dead point |DF| = l11 + l10
    with pytest.raises(ValueError, match="wrist slider-crank"):
        P.replace(q3_range=(0.01, 0.14))


def test_the_stroke_check_kept_for_a_geometry_is_that_geometry_s() -> None:
    """The check's verdict is kept per geometry (a sweep's arms differ in masses and gains):
    a refused geometry is refused again with the same words, masses or gains changed, and
    a geometry between two others is checked anew."""
    bad = {"q3_range": (0.01, 0.14)}
    with pytest.raises(ValueError, match="wrist slider-crank") as first:
        P.replace(**bad)
    for change in ({}, {"payload_mass": 0.5}, {"mass_scale": 1.3, "disturbance_gain": 0.2}):
        with pytest.raises(ValueError, match="wrist slider-crank") as again:
            P.replace(**bad, **change)
        assert str(again.value) == str(first.value)
    assert P.replace(q3_range=(0.03, 0.14)).q3_range == (0.03, 0.14)
    with pytest.raises(ValueError, match=r"dead point at q3 = 0\.02"):
        P.replace(q3_range=(0.02, 0.14))


def test_stroke_is_regular_everywhere_inside() -> None:
    for i in range(21):
        for j in range(21):
            q1 = min(P.q1_range[1], P.q1_range[0] + (P.q1_range[1] - P.q1_range[0]) * i / 20)
            q2 = min(P.q2_range[1], P.q2_range[0] + (P.q2_range[1] - P.q2_range[0]) * j / 20)
            a = hp.linkage_angles((q1, q2, 0.09), P)
            assert abs(a.upper_acos_arg) <= hp.SINGULARITY_MARGIN
    for k in range(21):
        q3 = min(P.q3_range[1], P.q3_range[0] + (P.q3_range[1] - P.q3_range[0]) * k / 20)
        assert abs(hp.linkage_angles((0.25, 0.15, q3), P).wrist_cos_theta) <= hp.SINGULARITY_MARGIN


@pytest.mark.parametrize(
    ("q", "joint"),
    [((0.1, 0.15, 0.09), "q1"), ((0.25, 0.3, 0.09), "q2"), ((0.25, 0.15, 0.2), "q3")],
)
def test_kinematics_outside_stroke_names_joint_and_range(q: tuple, joint: str) -> None:
    with pytest.raises(ValueError, match=rf"{joint} = .* outside the stroke range \["):
        hp.forward_kinematics(q, P)
    with pytest.raises(ValueError, match=rf"{joint} = "):
        hp.mass_matrix(q, P)


def test_forward_kinematics_names_all_points_in_world_frame() -> None:
    pts = hp.forward_kinematics((0.25, 0.15, 0.09), P)
    assert set(pts) == set("OQANCMBRDGFHEI")
    # x1 axis inclined 20 deg: A = (q2, 0) in {O1} is at angle 20 deg in {O0}
    ax, ay, az = pts["A"]
    assert ay == 0.0
    assert math.degrees(math.atan2(az, ax)) == pytest.approx(20.0)
    assert math.hypot(ax, az) == pytest.approx(0.15)


def test_disturbance_is_eq20() -> None:
    q, dq = (0.2, 0.1, 0.05), (0.3, -0.2, 0.0)
    d = hp.disturbance(q, dq)
    assert d[0] == pytest.approx(10 + 20 * 0.3 + 20 * math.sin(0.2) + 5)
    assert d[1] == pytest.approx(10 - 20 * 0.2 + 20 * math.sin(0.1) - 5)
    assert d[2] == pytest.approx(8 + 15 * math.sin(0.05))
    assert hp.disturbance(q, dq, gain=0.0) == (0.0, 0.0, 0.0)


def test_mass_scale_scales_structure_not_payload() -> None:
    q = (0.25, 0.15, 0.09)
    m1 = hp.mass_matrix(q, P)
    m2 = hp.mass_matrix(q, P.replace(mass_scale=2.0))
    for i in range(3):
        for j in range(3):
            assert m2[i][j] == pytest.approx(2 * m1[i][j])
    heavier = hp.mass_matrix(q, P.replace(payload_mass=0.5))
    assert heavier[2][2] > m1[2][2]
