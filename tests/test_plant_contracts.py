"""The plant's contracts: exact refusals of bad parameters and poses, the limits of the
checks, and the small kinematic helpers. Written to kill the mutants the mutation run found
alive (``docs/mutation.md``); expected values are stated here, not computed by the code."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import hha_plant as hp

P = hp.ArmParams()


def _raises(message: str):
    return pytest.raises(ValueError, match="^" + re.escape(message) + "$")


def test_incline_limits() -> None:
    hp.ArmParams(incline=0.0)  # a horizontal upper arm is allowed
    hp.ArmParams(incline=math.radians(80.0))
    for bad in (-0.1, math.pi / 2, 2.0):
        with _raises(f"ArmParams.incline must be in [0, pi/2) rad, got {bad!r}"):
            hp.ArmParams(incline=bad)


def test_right_triangle_check_is_1_percent_of_l6_squared() -> None:
    # l3^2 + l4^2 - l6^2 against 0.01 l6^2 = 1.0609e-4 m^2 (l3 = 0.09, l6 = 0.103)
    inside = math.sqrt(0.103**2 - 0.09**2 + 1.0e-4)
    outside = math.sqrt(0.103**2 - 0.09**2 + 1.1e-4)
    hp.ArmParams(l4=inside)
    with _raises(f"ArmParams.l3, l4, l6 must form a right triangle at R (l3^2 + l4^2 = l6^2 "
                 f"within 1 %), got 0.09, {outside}, 0.103"):  # fmt: skip
        hp.ArmParams(l4=outside)
    low = math.sqrt(0.103**2 - 0.09**2 - 1.1e-4)
    with pytest.raises(ValueError, match="right triangle"):
        hp.ArmParams(l4=low)


def test_spacing_and_offset_must_be_shorter_than_their_links() -> None:
    with _raises("ArmParams.orbit_spacing must be < l0 = 0.5 m, got 0.5"):
        hp.ArmParams(orbit_spacing=0.5)
    with _raises("ArmParams.forearm_motor_offset must be < l5 = 0.3 m, got 0.3"):
        hp.ArmParams(forearm_motor_offset=0.3)


@pytest.mark.parametrize("joint", [1, 2, 3])
@pytest.mark.parametrize("bad", [(0.2, 0.2), (0.3, 0.2), (-0.01, 0.2), (math.nan, 0.2),
                                 (0.1, math.inf)])  # fmt: skip
def test_stroke_range_refusals_name_the_joint(joint: int, bad: tuple) -> None:
    with _raises(f"ArmParams.q{joint}_range must be (min, max) with 0 <= min < max, got {bad!r}"):
        P.replace(**{f"q{joint}_range": bad})


def test_a_stroke_from_zero_passes_the_range_check_and_fails_the_linkage() -> None:
    with pytest.raises(ValueError, match="upper linkage is singular or not assembled"):
        P.replace(q1_range=(0.0, 0.315))


def test_singular_stroke_messages() -> None:
    with pytest.raises(ValueError) as info:
        P.replace(q1_range=(0.10, 0.315), q2_range=(0.05, 0.215))
    assert re.fullmatch(
        r"ArmParams\.q1_range/q2_range: the upper linkage is singular or not assembled at "
        r"q1 \+ q2 = 0\.1500 m \(loop-closure argument -?\d\.\d{3}, allowed \|\.\| <= 0\.95\); "
        r"narrow the strokes",
        str(info.value),
    ), str(info.value)
    with pytest.raises(ValueError) as info:
        P.replace(q3_range=(0.01, 0.14))
    text = str(info.value)
    assert re.fullmatch(
        r"ArmParams\.q3_range: the wrist slider-crank is at or near a dead point at q3 = "
        r"(0\.\d{4}) m \(cos\(theta\) = (-?\d\.\d{3}), allowed \|\.\| <= 0\.95\)",
        text,
    ), text
    q3 = float(re.search(r"q3 = (0\.\d{4})", text).group(1))  # type: ignore[union-attr]
    # the first violation from the top of the stroke: |DF| = 0.28 - q3 near l11 + l10
    assert 0.01 <= q3 <= 0.14
    s = 0.3 - 0.02 - q3
    cos_theta = (s**2 + 0.065**2 - 0.19**2) / (2 * s * 0.065)
    assert abs(cos_theta) > 0.95 - 0.02


def test_coefficients_by_hand() -> None:
    """Every coefficient of the generated code from the fields, written out here."""
    # densities and masses away from 1 so that a product cannot pass for a quotient
    p = hp.ArmParams(mass_scale=1.5, payload_mass=0.2, rho2=1.7, rho3=2.2, rho4=1.2,
                     rho_wrist=1.3, m9=0.6, motor3_mass=1.1, motor3_inertia=0.003)  # fmt: skip
    from hha_plant import generated_dynamics as gen

    c = dict(zip(gen.COEFF_NAMES, p.coefficients, strict=True))
    i = math.radians(20.0)
    k = 1.5
    expected = {
        "g_sin": 9.8 * math.sin(i), "g_cos": 9.8 * math.cos(i),
        "xQ": math.sqrt(0.5**2 - 0.06**2), "h": 0.06, "l2": 0.15, "l3": 0.09, "l5": 0.30,
        "l6": 0.103, "lCG": 0.02, "l10": 0.065, "l11": 0.19, "l15": 0.28, "l30": 0.19,
        "beta": math.acos(0.09 / 0.103), "hand_offset": -math.pi / 2,
        "m_s1": k * 1.2 * 0.18, "m_s2": k * 1.2 * 0.18, "m_s3": k * 0.6,
        "m_ab": k * 1.7 * 0.15, "m_cb": k * 1.7 * 0.103,
        "m_rb": k * 1.7 * math.sqrt(0.103**2 - 0.09**2), "m_cd": k * 2.2 * 0.30,
        "m_g": k * 1.1, "i_g": k * 0.003, "m_de": k * 1.3 * 0.065, "m_ef": k * 1.3 * 0.19,
        "m_di": k * 1.3 * 0.28, "m_pay": 0.2,
    }  # fmt: skip
    assert set(c) == set(expected)
    for name, value in expected.items():
        assert c[name] == pytest.approx(value, rel=1e-14), name


def test_check_in_stroke_edges_and_messages() -> None:
    hp.check_in_stroke((0.185, 0.085, 0.04), P)  # the ends are inside
    hp.check_in_stroke((0.315, 0.215, 0.14), P)
    with _raises("q must have 3 entries (q1, q2, q3), got 2"):
        hp.check_in_stroke((0.25, 0.15), P)
    with _raises("q2 = 0.2151 m is outside the stroke range [0.085, 0.215] m of slip tube S2"):
        hp.check_in_stroke((0.25, 0.2151, 0.09), P)
    with _raises("q3 = nan m is outside the stroke range [0.04, 0.14] m of slip tube S3"):
        hp.check_in_stroke((0.25, 0.15, math.nan), P)
    with _raises("q1 = 0.1849 m is outside the stroke range [0.185, 0.315] m of slip tube S1"):
        hp.check_in_stroke((0.1849, 0.15, 0.09), P)


# --- kinematic helpers -----------------------------------------------------------------


def test_drawing_points_add_the_far_tube_ends() -> None:
    q = (0.24, 0.16, 0.1)
    pts = hp.drawing_points(q, P)
    fk = hp.forward_kinematics(q, P)
    assert {k: v for k, v in pts.items() if k not in ("A+", "C+")} == fk
    # far ends: the tubes are 2 l1 = 0.18 m long and centred on A, C; N, M are inner ends
    for centre, inner, far in (("A", "N", "A+"), ("C", "M", "C+")):
        a, n, f = (np.array(pts[k]) for k in (centre, inner, far))
        np.testing.assert_allclose(f - a, a - n, atol=1e-15)
        assert np.linalg.norm(f - n) == pytest.approx(0.18, abs=1e-12)


def test_linkage_angles_and_jacobian_by_differences() -> None:
    q, eps = (0.24, 0.16, 0.1), 1e-7
    a = hp.linkage_angles(q, P)
    pts = hp.points_upper_arm_frame(q, P)
    b, c = pts["B"], pts["C"]
    assert a.phi == pytest.approx(math.atan2(b[1] - c[1], b[0] - c[0]), abs=1e-12)
    # theta: angle at D between D->F and D->E
    d, e, f = (np.array(pts[k]) for k in ("D", "E", "F"))
    u, v = f - d, e - d
    assert a.theta == pytest.approx(
        math.acos(u @ v / np.linalg.norm(u) / np.linalg.norm(v)), abs=1e-9
    )
    plus1 = hp.linkage_angles((q[0] + eps, q[1], q[2]), P)
    plus2 = hp.linkage_angles((q[0], q[1] + eps, q[2]), P)
    plus3 = hp.linkage_angles((q[0], q[1], q[2] + eps), P)
    assert a.dphi_dsigma == pytest.approx((plus1.phi - a.phi) / eps, rel=1e-5)
    assert plus2.phi == pytest.approx(plus1.phi, abs=1e-12)  # phi depends on q1 + q2 only
    assert a.dtheta_dq3 == pytest.approx((plus3.theta - a.theta) / eps, rel=1e-5)
    assert plus3.phi == a.phi
    jac = hp.linkage_jacobian(q, P)
    assert jac == ((a.dphi_dsigma, a.dphi_dsigma, 0.0), (0.0, 0.0, a.dtheta_dq3))
    assert abs(a.upper_acos_arg) < 0.95 and abs(a.wrist_cos_theta) < 0.95
    assert a.wrist_cos_theta == pytest.approx(math.cos(a.theta), abs=1e-12)


def test_coriolis_matrix_entries_are_placed_row_major() -> None:
    """C q' from the public matrix equals the bias force of the generated terms, and the
    matrix is not its own transpose (so a transposed placement would show)."""
    from hha_plant import generated_dynamics as gen

    q, dq = (0.24, 0.16, 0.1), (0.3, -0.5, 0.7)
    c = np.array(hp.coriolis_matrix(q, dq, P))
    h = np.array(gen.dynamics_terms(*q, *dq, P.coefficients)[6:9])
    np.testing.assert_allclose(c @ np.array(dq), h, rtol=1e-9)
    assert np.abs(c - c.T).max() > 1e-3


def test_inverse_dynamics_terms_one_by_one() -> None:
    q, dq, ddq = (0.24, 0.16, 0.1), (0.3, -0.5, 0.7), (1.0, -2.0, 3.0)
    m = np.array(hp.mass_matrix(q, P))
    c = np.array(hp.coriolis_matrix(q, dq, P))
    g = np.array(hp.gravity_vector(q, P))
    d = np.array(hp.disturbance(q, dq, 0.5))
    p = P.replace(disturbance_gain=0.5)
    np.testing.assert_allclose(
        hp.inverse_dynamics(q, dq, ddq, p), m @ ddq + c @ np.array(dq) + g, rtol=1e-10
    )
    np.testing.assert_allclose(
        hp.inverse_dynamics(q, dq, ddq, p, include_disturbance=True),
        m @ ddq + c @ np.array(dq) + g + d,
        rtol=1e-10,
    )
    with pytest.raises(ValueError, match=r"q1 = 0\.4 m is outside"):
        hp.inverse_dynamics((0.4, 0.16, 0.1), dq, ddq, p)


def _wrist_margin_q3() -> float:
    """q3 (m) at which the slider-crank's cos(theta) reaches the 0.95 margin, by hand:
    s = |DF| = l5 - |CG| - q3 solves s^2 - 2 (0.95) l10 s + l10^2 - l11^2 = 0."""
    l10, l11, c = 0.065, 0.19, 0.95
    s = c * l10 + math.sqrt((c * l10) ** 2 - (l10**2 - l11**2))
    return 0.30 - 0.02 - s


def test_wrist_check_covers_the_whole_stroke_and_no_more() -> None:
    """The stroke is sampled on 201 points from one end to the other: a stroke ending just
    inside the margin is accepted, one ending just past it refused (the grid spacing is
    about 0.55 mm here; the ends are placed 0.14 mm from the margin)."""
    q3_star = _wrist_margin_q3()
    assert q3_star == pytest.approx(0.0293, abs=1e-4)
    hp.ArmParams(q3_range=(q3_star + 1.4e-4, 0.14))
    with pytest.raises(ValueError) as info:
        hp.ArmParams(q3_range=(q3_star - 1.4e-4, 0.14))
    text = str(info.value)
    assert f"at q3 = {q3_star - 1.4e-4:.4f} m" in text, text
    s = 0.28 - (q3_star - 1.4e-4)
    cos_theta = (s**2 + 0.065**2 - 0.19**2) / (2 * s * 0.065)
    assert f"(cos(theta) = {cos_theta:.3f}, allowed |.| <= 0.95)" in text, text


def test_upper_loop_message_gives_the_hand_computed_argument() -> None:
    with pytest.raises(ValueError) as info:
        P.replace(q1_range=(0.10, 0.315), q2_range=(0.05, 0.215))
    # first sample of the stroke, sigma = q1 + q2 = 0.15 m
    x_q, h = math.sqrt(0.5**2 - 0.06**2), 0.06
    r = math.hypot(x_q - 0.15, h)
    arg = (0.15**2 - r**2 - 0.103**2) / (2 * r * 0.103)
    assert f"(loop-closure argument {arg:.3f}, allowed" in str(info.value)


# --- the field each refusal names, the ends of the checked ranges ----------------------

UPPER = {"q1_range": (0.10, 0.315), "q2_range": (0.05, 0.215)}  # A-B-C cannot close


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"l0": 0.0}, "l0"), ({"mass_scale": -1.0}, "mass_scale"),
        ({"payload_mass": -0.1}, "payload_mass"), ({"g": math.nan}, "g"),
        ({"disturbance_gain": -1.0}, "disturbance_gain"), ({"incline": -0.1}, "incline"),
        ({"l4": 0.06}, "l6"), ({"orbit_spacing": 0.5}, "orbit_spacing"),
        ({"forearm_motor_offset": 0.3}, "forearm_motor_offset"),
        ({"q1_range": (0.2, 0.1)}, "q1_range"), ({"q2_range": (0.2, 0.1)}, "q2_range"),
        ({"q3_range": (0.2, 0.1)}, "q3_range"), (UPPER, "q1_range"),
        ({"q3_range": (0.01, 0.14)}, "q3_range"),
    ],
)  # fmt: skip
def test_each_refusal_names_its_field(changes: dict, field: str) -> None:
    """``ParameterError.field`` is what the FMU and the command line report as the refused
    variable: each check names the field it refuses (the upper loop's stroke is q1 + q2,
    reported on q1_range)."""
    with pytest.raises(hp.ParameterError) as info:
        P.replace(**changes)
    assert info.value.field == field


def test_a_pose_of_the_wrong_length_is_refused_on_q() -> None:
    with pytest.raises(hp.ParameterError) as info:
        hp.check_in_stroke((0.25, 0.15, 0.09, 0.0), P)
    assert info.value.field == "q"
    assert str(info.value) == "q must have 3 entries (q1, q2, q3), got 4"


def test_right_triangle_at_exactly_1_percent_is_accepted() -> None:
    """The check refuses l3^2 + l4^2 - l6^2 *beyond* 1 % of l6^2. Exactly 1 % in floating
    point needs an l6 a few ulps from 0.103 m and the l4 that closes it; both are found
    here by stepping through adjacent floats."""
    l3, l6 = 0.09, 0.103
    for _ in range(200):
        up = down = math.sqrt(l6**2 - l3**2 + 0.01 * l6**2)
        candidates = [up]
        for _ in range(20):
            up, down = math.nextafter(up, 1.0), math.nextafter(down, 0.0)
            candidates += [up, down]
        exact = [x for x in candidates if abs(l3**2 + x**2 - l6**2) == 0.01 * l6**2]
        if exact:
            break
        l6 = math.nextafter(l6, 1.0)
    assert exact, "no float l4 puts the triangle exactly on 1 %"
    assert abs(l6 - 0.103) < 1e-13
    hp.ArmParams(l3=l3, l4=exact[0], l6=l6)  # accepted
    beyond = max(exact)
    while abs(l3**2 + beyond**2 - l6**2) == 0.01 * l6**2:
        beyond = math.nextafter(beyond, 1.0)
    with pytest.raises(hp.ParameterError, match="right triangle"):  # the next float is not
        hp.ArmParams(l3=l3, l4=beyond, l6=l6)


def _upper_margin_sigma() -> float:
    """q1 + q2 (m) beyond the pose nearest the motor axis (sigma > xQ) at which the upper
    loop's acos argument reaches -0.95, by hand: with r = |B'C| (the distance from the
    loop's fixed end), (l2^2 - r^2 - l6^2) / (2 r l6) = -0.95 solved for r."""
    l0, h, l2, l6, c = 0.5, 0.06, 0.15, 0.103, 0.95
    r = c * l6 + math.sqrt((c * l6) ** 2 + l2**2 - l6**2)
    return math.sqrt(l0**2 - h**2) + math.sqrt(r**2 - h**2)


def test_upper_check_covers_the_whole_stroke_and_no_more() -> None:
    """Like the wrist check: q1 + q2 is sampled on 201 points from the lowest to the highest
    sum. A stroke whose highest sum ends 0.6 mm inside the margin is accepted, 0.6 mm past
    it refused at that end (the grid spacing is 2.3 mm here)."""
    sigma = _upper_margin_sigma()
    assert sigma == pytest.approx(0.7333, abs=1e-4)
    hp.ArmParams(q1_range=(0.185, sigma - 6e-4 - 0.215))
    with pytest.raises(hp.ParameterError) as info:
        hp.ArmParams(q1_range=(0.185, sigma + 6e-4 - 0.215))
    assert f"at q1 + q2 = {sigma + 6e-4:.4f} m" in str(info.value), str(info.value)
    assert info.value.field == "q1_range"


def test_wrist_stroke_past_the_forearm_is_refused_with_the_dead_point_value() -> None:
    """|DF| = l5 - |CG| - q3 <= 0 cannot be assembled at all: cos(theta) is reported as
    2.000 (outside any margin), both for |DF| exactly 0 and below it."""
    end = 0.30 - 0.02  # |DF| = 0 at q3 = l5 - |CG|, computed as the check does
    for q3_max in (end, 0.30):
        with pytest.raises(hp.ParameterError) as info:
            hp.ArmParams(q3_range=(0.04, q3_max))
        assert str(info.value) == (
            "ArmParams.q3_range: the wrist slider-crank is at or near a dead point at "
            f"q3 = {q3_max:.4f} m (cos(theta) = 2.000, allowed |.| <= 0.95)"
        )
        assert info.value.field == "q3_range"


def test_a_stroke_end_exactly_on_the_margin_is_allowed() -> None:
    """The messages say "allowed |.| <= 0.95": a stroke end where the loop-closure argument
    (upper linkage) or cos(theta) (wrist) is exactly 0.95 in floating point is accepted.
    Exact hits need a link a few ulps off the paper's length (l2 one ulp above 0.15 m,
    l10 a few ulps above 0.065 m); the stroke ends were found by stepping through adjacent
    floats, and the test recomputes the value at the end with the documented formulas."""
    l2, q1_lo, q2_lo = 0.15000000000000002, 0.1745060739540561, 0.085
    sigma = q1_lo + q2_lo  # the first sample of the upper stroke
    x_q, h = math.sqrt(0.5**2 - 0.06**2), 0.06
    r = math.hypot(x_q - sigma, h)
    assert (l2**2 - r**2 - 0.103**2) / (2 * r * 0.103) == -0.95
    hp.ArmParams(l2=l2, q1_range=(q1_lo, 0.315), q2_range=(q2_lo, 0.215))
    l10, q3_lo = 0.06500000000000007, 0.02933715633922601
    s = 0.30 - 0.02 - q3_lo  # |DF| at the last sample of the wrist stroke
    assert (s**2 + l10**2 - 0.19**2) / (2 * s * l10) == 0.95
    hp.ArmParams(l10=l10, q3_range=(q3_lo, 0.14))
