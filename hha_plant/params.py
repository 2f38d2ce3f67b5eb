"""Physical parameters of the HHA plant (SI units throughout).

Values marked *paper* are Section 4 of Wang, Shi, Wang (2014). Values marked
*chosen* are not given by the paper; each carries its reason here and in
``hha_plant/README.md``. The paper's "M = M0 + dM" uncertainty is expressed by
building the plant from a different ``ArmParams`` than the controller's nominal
model (``payload_mass``, ``mass_scale``, ``disturbance_gain``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, fields

from hha_plant import generated_dynamics as gen
from hha_plant.validators import ParameterError, finite_number, outside_stroke

#: Loop-closure ``acos`` argument magnitude (upper linkage) and ``|cos(theta)|`` (wrist
#: slider-crank) above which a pose counts as too close to a singularity.
#: 0.95 keeps the transmission angle at least 18 deg away from a dead point.
SINGULARITY_MARGIN = 0.95

_POSITIVE_FIELDS = (
    "l0", "l1", "l2", "l3", "l4", "l5", "l6", "l10", "l11", "l15", "l30",
    "rho2", "rho3", "rho4", "rho_wrist", "m9", "orbit_spacing", "forearm_motor_offset",
    "motor3_mass", "motor3_inertia", "mass_scale",
)  # fmt: skip


@dataclass(frozen=True)
class ArmParams:
    """Geometry, masses and uncertainty settings of the 3-DOF hybrid humanoid arm."""

    l0: float = 0.5
    """|OQ|, distance between the centres of motors M2 (O) and M1 (Q), m (paper)."""
    l1: float = 0.09
    """|AN| = |CM|, half length of slip tubes S1 and S2, m (paper)."""
    l2: float = 0.15
    """|AB|, leg from slip tube S2's centre A to the handspike pin B, m (paper)."""
    l3: float = 0.09
    """|RC|, handspike side from C to the right-angle vertex R, m (paper)."""
    l4: float = 0.05
    """|RB|, handspike side from R to B, m (paper). The model places R exactly at the right
    angle from l3 and l6, so |RB| = sqrt(l6^2 - l3^2) = 0.0497 m; l4 is only checked to agree
    with that within 1 %."""
    l5: float = 0.30
    """|CD|, elbow pin C to wrist pivot D along the forearm, m (chosen: not in the paper;
    0.30 m is a humanoid forearm and puts the wrist slider-crank mid-stroke on the
    paper's q3 trajectory)."""
    l6: float = 0.103
    """|BC|, handspike hypotenuse, m (paper; l3^2 + l4^2 = l6^2, a right angle at R)."""
    l10: float = 0.065
    """|DE|, wrist crank (wrist handspike), m (paper)."""
    l11: float = 0.19
    """|EF|, connecting rod from crank pin E to slip tube S3's centre F, m (paper)."""
    l15: float = 0.28
    """|ID|, hand from wrist pivot D to the payload point I, m (paper)."""
    l30: float = 0.19
    """|FH|, half length of slip tube S3, m (paper)."""
    rho2: float = 1.5
    """Linear density of the elbow handspike (Fig. 1 part 2): bars CB, RB and leg AB, kg/m
    (paper value; the subscripts of rho and m9 are read as Fig. 1's part numbers)."""
    rho3: float = 2.0
    """Linear density of the forearm beam/orbit C-D, kg/m (paper's rho3 belongs to the
    upper-arm orbit, part 3, which is fixed to the pedestal in this reconstruction; its
    value is used for the moving orbit of the forearm, part 10)."""
    rho4: float = 1.0
    """Linear density of the upper-arm slip tubes S1 and S2 (Fig. 1 parts 1 and 4), kg/m
    (paper)."""
    rho_wrist: float = 1.0
    """Linear density of the wrist links: crank DE, rod EF, hand DI, kg/m (chosen: not in
    the paper; the smallest density it gives)."""
    m9: float = 0.5
    """Mass of the forearm slip tube S3 (Fig. 1 part 9), kg (paper)."""
    payload_mass: float = 0.0
    """Extra payload at the hand point I, kg (not in the paper: 0 = the paper's arm; raise
    it in the plant only to model an unknown load)."""
    g: float = 9.8
    """Gravitational acceleration, m/s^2 (paper; 0 is allowed for a weightless test case)."""
    incline: float = math.radians(20.0)
    """Upper-arm inclination of the x1 axis above the horizontal, rad (paper: about 20 deg)."""
    orbit_spacing: float = 0.06
    """h, spacing of the two parallel upper-arm orbits (S1 runs on y1 = -h), m (chosen:
    wide enough for two tubes side by side, and it keeps the loop A-B-C away from
    its singular collinear poses over the whole stroke)."""
    forearm_motor_offset: float = 0.02
    """|CG|, elbow pin C to the centre G of motor M3 on the forearm, m (chosen: with l5 it
    sets |DF| = l5 - |CG| - q3 = 0.16..0.22 m on the paper's trajectory, the middle of
    the slider-crank's range l11 -+ l10 = 0.125..0.255 m)."""
    motor3_mass: float = 1.0
    """Mass of motor M3 with the forearm pedestal and orbit, lumped at G, kg (chosen: a
    small linear motor; calibrated against the paper's thrust peaks, see README)."""
    motor3_inertia: float = 0.002
    """Rotational inertia of motor M3 and pedestal about G, kg m^2 (chosen)."""
    hand_crank_angle: float = -math.pi / 2
    """Angle from the crank D->E to the hand D->I, rad (chosen: the hand continues the
    forearm when the crank is at right angles to it)."""
    mass_scale: float = 1.0
    """Scale on every structural mass and inertia (not the payload), 1 (1 = nominal;
    e.g. 1.2 = a plant 20 % heavier than the controller's model)."""
    disturbance_gain: float = 1.0
    """Gain on the lumped uncertainty/disturbance force of eq. (20), 1 (1 = paper, 0 = off)."""
    q1_range: tuple[float, float] = (0.185, 0.315)
    """Stroke of slip tube S1, q1 = |QC|, m: (min, max)."""
    q2_range: tuple[float, float] = (0.085, 0.215)
    """Stroke of slip tube S2, q2 = |OA|, m: (min, max)."""
    q3_range: tuple[float, float] = (0.04, 0.14)
    """Stroke of slip tube S3, q3 = |GF|, m: (min, max)."""

    coefficients: tuple[float, ...] = field(init=False, repr=False, compare=False)
    """Derived coefficient tuple for the generated dynamics, in ``COEFF_NAMES`` order."""

    def __post_init__(self) -> None:
        for name in _POSITIVE_FIELDS:
            finite_number("ArmParams", name, getattr(self, name), above=0.0)
        for name in ("payload_mass", "disturbance_gain", "g"):
            finite_number("ArmParams", name, getattr(self, name), at_least=0.0)
        if not (0 <= self.incline < math.pi / 2):
            raise ParameterError(
                "incline", f"ArmParams.incline must be in [0, pi/2) rad, got {self.incline!r}"
            )
        self._check_geometry()
        object.__setattr__(self, "coefficients", self._build_coefficients())
        self._check_stroke_is_regular()

    def _check_geometry(self) -> None:
        if abs(self.l3**2 + self.l4**2 - self.l6**2) > 0.01 * self.l6**2:
            raise ParameterError(
                "l6",
                "ArmParams.l3, l4, l6 must form a right triangle at R "
                f"(l3^2 + l4^2 = l6^2 within 1 %), got {self.l3}, {self.l4}, {self.l6}",
            )
        if self.orbit_spacing >= self.l0:
            raise ParameterError(
                "orbit_spacing",
                f"ArmParams.orbit_spacing must be < l0 = {self.l0} m, got {self.orbit_spacing}",
            )
        if self.forearm_motor_offset >= self.l5:
            raise ParameterError(
                "forearm_motor_offset",
                f"ArmParams.forearm_motor_offset must be < l5 = {self.l5} m, "
                f"got {self.forearm_motor_offset}",
            )
        for joint in (1, 2, 3):
            lo, hi = getattr(self, f"q{joint}_range")
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
                raise ParameterError(
                    f"q{joint}_range",
                    f"ArmParams.q{joint}_range must be (min, max) with 0 <= min < max, "
                    f"got {(lo, hi)!r}",
                )

    def _build_coefficients(self) -> tuple[float, ...]:
        k = self.mass_scale
        values = {
            "g_sin": self.g * math.sin(self.incline),
            "g_cos": self.g * math.cos(self.incline),
            "xQ": math.sqrt(self.l0**2 - self.orbit_spacing**2),
            "h": self.orbit_spacing,
            "l2": self.l2,
            "l3": self.l3,
            "l5": self.l5,
            "l6": self.l6,
            "lCG": self.forearm_motor_offset,
            "l10": self.l10,
            "l11": self.l11,
            "l15": self.l15,
            "l30": self.l30,
            "beta": math.acos(self.l3 / self.l6),
            "hand_offset": self.hand_crank_angle,
            "m_s1": k * self.rho4 * 2 * self.l1,
            "m_s2": k * self.rho4 * 2 * self.l1,
            "m_s3": k * self.m9,
            "m_ab": k * self.rho2 * self.l2,
            "m_cb": k * self.rho2 * self.l6,
            "m_rb": k * self.rho2 * math.sqrt(self.l6**2 - self.l3**2),
            "m_cd": k * self.rho3 * self.l5,
            "m_g": k * self.motor3_mass,
            "i_g": k * self.motor3_inertia,
            "m_de": k * self.rho_wrist * self.l10,
            "m_ef": k * self.rho_wrist * self.l11,
            "m_di": k * self.rho_wrist * self.l15,
            "m_pay": self.payload_mass,
        }
        return tuple(values[name] for name in gen.COEFF_NAMES)

    def _check_stroke_is_regular(self) -> None:
        """Raise if the linkage is not assembled, or too near a singularity, anywhere in the
        stroke box (the upper loop depends on q1 + q2 only, the wrist on q3 only)."""
        c = self.coefficients
        numbers = (
            *self.q1_range, *self.q2_range, *self.q3_range, c[2], c[3], c[4], c[7], self.l5,
            self.forearm_motor_offset, self.l10, self.l11,
        )  # fmt: skip
        problem = stroke_problem(numbers)
        if problem is not None:
            raise ParameterError(*problem)

    @property
    def stroke_ranges(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """Strokes (min, max) of q1, q2, q3, m."""
        return (self.q1_range, self.q2_range, self.q3_range)

    def replace(self, **changes: float | tuple[float, float]) -> ArmParams:
        """Return a copy with ``changes`` applied (validated like the constructor)."""
        known = {f.name for f in fields(self) if f.init}
        unknown = set(changes) - known
        if unknown:
            raise ValueError(f"ArmParams has no field(s) {sorted(unknown)}")
        current = {name: getattr(self, name) for name in known}
        current.update(changes)
        return ArmParams(**current)


@functools.lru_cache(maxsize=256)
def stroke_problem(numbers: tuple[float, ...]) -> tuple[str, str] | None:
    """(field, message) of the first point of the stroke box where the linkage is singular
    or not assembled, or None. ``numbers``: the three strokes' (min, max), the coefficients
    xQ, h, l2, l6, then l5, forearm_motor_offset, l10, l11, m; the result depends on them
    alone, so it is kept for the next arm of this geometry (a sweep's cases differ in masses
    and gains). An arm with a -0.0 where another has 0.0 shares its verdict: the two can
    differ only in the sign of a zero printed in the message."""
    q1_lo, q1_hi, q2_lo, q2_hi, q3_lo, q3_hi, xQ, h, l2, l6, l5, offset, l10, l11 = numbers
    lo, hi = q1_lo + q2_lo, q1_hi + q2_hi
    for i in range(201):
        sigma = lo + (hi - lo) * i / 200
        arg = _upper_acos_arg(sigma, (0.0, 0.0, xQ, h, l2, 0.0, 0.0, l6))
        if abs(arg) > SINGULARITY_MARGIN:
            return "q1_range", (
                f"ArmParams.q1_range/q2_range: the upper linkage is singular or not "
                f"assembled at q1 + q2 = {sigma:.4f} m (loop-closure argument {arg:.3f}, "
                f"allowed |.| <= {SINGULARITY_MARGIN}); narrow the strokes"
            )
    s_lo, s_hi = l5 - offset - q3_hi, l5 - offset - q3_lo
    for i in range(201):
        s = s_lo + (s_hi - s_lo) * i / 200
        cos_theta = (s**2 + l10**2 - l11**2) / (2 * s * l10) if s > 0 else 2.0
        if abs(cos_theta) > SINGULARITY_MARGIN:
            return "q3_range", (
                f"ArmParams.q3_range: the wrist slider-crank is at or near a dead point "
                f"at q3 = {l5 - offset - s:.4f} m "
                f"(cos(theta) = {cos_theta:.3f}, allowed |.| <= {SINGULARITY_MARGIN})"
            )
    return None


def _upper_acos_arg(sigma: float, c: tuple[float, ...]) -> float:
    xQ, h, l2, l6 = c[2], c[3], c[4], c[7]
    r = math.hypot(xQ - sigma, h)
    return (l2**2 - r**2 - l6**2) / (2 * r * l6)


def check_in_stroke(q: tuple[float, float, float] | list[float], p: ArmParams) -> None:
    """Raise ``ValueError`` naming the joint if ``q`` (m) is outside the stroke or not finite."""
    if len(q) != 3:
        raise ParameterError("q", f"q must have 3 entries (q1, q2, q3), got {len(q)}")
    joint = outside_stroke(q, p.stroke_ranges)
    if joint is not None:
        lo, hi = p.stroke_ranges[joint]
        raise ParameterError(
            f"q{joint + 1}",
            f"q{joint + 1} = {q[joint]!r} m is outside the stroke range [{lo}, {hi}] m of slip "
            f"tube S{joint + 1}",
        )
