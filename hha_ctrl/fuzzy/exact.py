"""The exact centroids: the centroid of the continuous aggregate of clipped triangles in
closed form, from the sets that fire, without a sampled universe.

* :class:`PartitionCentroid`, for output sets that partition the universe (every set's
  feet at its neighbours' peaks, the ``neighbour`` shapes): area and moment are sums of
  the clipped triangles' minus their pairwise overlaps;
* :class:`TranslateCentroid`, for translates of one triangle (the ``equal`` shapes): the
  upper envelope of the clipped sets, swept once and integrated piece by piece;
* :func:`layer_cake_moments`, for any other ordered triangles (left feet, peaks and right
  feet each non-decreasing).

Each returns (moment m^2/s^4, area m/s^2); lambda = moment / area, m/s^2. The two closed
forms are frozen tables (their coefficients are fields with units) that the compiled hot
path (``hha_ctrl/c/hha_fuzzy.c``) reads as they are.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from hha_ctrl.fuzzy.sets import OutputVariable, Triangle

# Notation: a set (a, b, c) cut at height h. On its rising side x = a + (b - a) t and the
# clipped membership is min(h, t); on its falling side x = b + (c - b) t, min(h, 1 - t).
#   F(h) = int_0^1 min(h, t) dt   = h - h^2/2
#   G(h) = int_0^1 t min(h, t) dt = h/2 - h^3/6
# so a clipped triangle has area (c - a) F and moment
#   F (a L1 + b L2 + L2^2) + G (L1^2 - L2^2),  L1 = b - a, L2 = c - b.
# In a partition, between neighbouring peaks p_k, p_k+1 (L = p_k+1 - p_k) the two sets are
# 1 - t and t, and max(f, g) = f + g - min(f, g) with min = min(m, t, 1 - t),
# m = min(h_k, h_k+1):  T(m) = int_0^1 min(m, t, 1 - t) dt = m - m^2 (m < 1/2), else 1/4,
# symmetric about t = 1/2, so the overlap has area L T and moment (p_k + L/2) L T.


@dataclass(frozen=True)
class PartitionCentroid:
    """Closed-form centroid for output sets that partition the universe (feet at the
    neighbouring peaks, outer feet inside the universe): the coefficient table of the
    notation above, per set (a, b, c) and per pair of neighbouring peaks p_k, p_k+1.
    ``hha_ctrl/c/hha_fuzzy.c`` reads the same five tables."""

    width: tuple[float, ...]
    """c - a per set, m/s^2: the clipped triangle's area is ``width F(h)``."""
    p_coef: tuple[float, ...]
    """a (b - a) + b (c - b) + (c - b)^2 per set, m^2/s^4: its moment's F coefficient."""
    q_coef: tuple[float, ...]
    """(b - a)^2 - (c - b)^2 per set, m^2/s^4: its moment's G coefficient."""
    gap: tuple[float, ...]
    """p_k+1 - p_k per pair of neighbours, m/s^2: the overlap's area is ``gap T(m)``."""
    gap_moment: tuple[float, ...]
    """(p_k + gap_k / 2) gap_k per pair of neighbours, m^2/s^4: the overlap's moment is
    ``gap_moment T(m)``."""
    _own: tuple[tuple[float, float, float], ...] = field(init=False, repr=False, compare=False)
    _pair: tuple[tuple[float, float], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "_own", tuple(zip(self.width, self.p_coef, self.q_coef, strict=True))
        )
        object.__setattr__(self, "_pair", tuple(zip(self.gap, self.gap_moment, strict=True)))

    @classmethod
    def of_sets(cls, sets: Sequence[Triangle]) -> PartitionCentroid:
        """The coefficient table of the triangles ``sets`` (m/s^2)."""
        width, p_coef, q_coef = [], [], []
        for a, b, c in sets:
            l1, l2 = b - a, c - b
            width.append(l1 + l2)
            p_coef.append(a * l1 + b * l2 + l2 * l2)
            q_coef.append(l1 * l1 - l2 * l2)
        peaks = [s[1] for s in sets]
        gap = [q - p for p, q in itertools.pairwise(peaks)]
        gap_moment = [(p + 0.5 * g) * g for p, g in zip(peaks[:-1], gap, strict=True)]
        return cls(tuple(width), tuple(p_coef), tuple(q_coef), tuple(gap), tuple(gap_moment))

    @classmethod
    def build(cls, output: OutputVariable) -> PartitionCentroid | None:
        """The partition centroid if ``output``'s sets are a partition, else None."""
        s = output.sets
        lo, hi, _ = output.universe
        inner = all(s[k][0] == s[k - 1][1] and s[k - 1][2] == s[k][1] for k in range(1, len(s)))
        return cls.of_sets(s) if inner and s[0][0] >= lo and s[-1][2] <= hi else None

    def moments(self, cuts: Sequence[float]) -> tuple[float, float]:
        """(moment m^2/s^4, area m/s^2) of the aggregate of sets cut at ``cuts``."""
        area = mom = 0.0
        for k, h in enumerate(cuts):
            if h > 0.0:
                f = h - 0.5 * h * h
                area += self.width[k] * f
                mom += self.p_coef[k] * f + self.q_coef[k] * h * (0.5 - h * h / 6.0)
        for k in range(len(cuts) - 1):
            m = min(cuts[k], cuts[k + 1])
            if m > 0.0:
                t = m - m * m if m < 0.5 else 0.25
                area -= self.gap[k] * t
                mom -= self.gap_moment[k] * t
        return mom, area

    def block_moments(self, h: Sequence[float], kmin: int, kmax: int) -> tuple[float, float]:
        """:meth:`moments` for cuts that one 2 x 2 block of rules gives (nonzero only for
        kmin <= k < kmax; at most one above 1/2), without the m >= 1/2 branch."""
        area = mom = 0.0
        own = self._own
        for k in range(kmin, kmax):
            c = h[k]
            if c > 0.0:
                f = c - 0.5 * c * c
                w, p, q = own[k]
                area += w * f
                mom += p * f + q * c * (0.5 - c * c / 6.0)
        pair = self._pair
        for k in range(kmin, kmax - 1):
            c, d = h[k], h[k + 1]
            m = c if c < d else d
            if m > 0.0:
                # m <= 1/2 here: only the rule (i or i+1, j or j+1) with both degrees >= 1/2
                # can fire above 1/2, so T(m) = m - m^2 (the m >= 1/2 branch is not needed)
                g = m - m * m
                gap, gm = pair[k]
                area -= gap * g
                mom -= gm * g
        return mom, area


@dataclass(frozen=True)
class TranslateCentroid:
    """Closed-form centroid for output sets that are translates of one triangle (the
    ``equal`` shapes): set k is ``(p_k - wl, p_k, p_k + wr)`` with peaks p_k strictly
    increasing and the same widths wl, wr > 0 for every set; the universe [lo, hi] cuts
    the aggregate (only the integration range changes).

    Set k cut at h_k is the trapezoid f_k(x) = min(h_k, T(x - p_k)), T the tent that rises
    with slope 1/wl from -wl to 0 and falls with slope -1/wr to wr. All rising edges are
    parallel, and so are all falling edges; this makes the upper envelope E = max_k f_k a
    sequence of pieces of single trapezoids:

    * Single crossing. For fired sets i < j, d = p_j - p_i > 0, there is a point c_ij with
      f_i >= f_j on x <= c_ij and f_j >= f_i on x >= c_ij. The tents cross where i's
      falling edge meets j's rising edge, at x_ij = p_i + wr d / (wl + wr), height
      y_ij = 1 - d / (wl + wr) (left of x_ij i's tent is the higher, right of it j's; for
      y_ij <= 0 the tents do not overlap and x_ij lies where both are 0). The cuts move the
      change to where one edge reaches the other set's cut:

        c_ij = x_ij                  if y_ij <= min(h_i, h_j),
        c_ij = p_j - wl (1 - h_i)    else if h_i <= h_j  (j's rising edge meets i's top),
        c_ij = p_i + wr (1 - h_j)    else                (i's falling edge meets j's top).

    * Upper envelope. Pairwise single crossing in index order means the set that attains E
      has a non-decreasing index along x (as for the upper envelope of lines): sweep the
      fired sets in order with a stack of winners; a new set j removes the top winner b
      (with predecessor a) while c_bj <= c_ab (then f_b <= max(f_a, f_j) everywhere), and
      is pushed with its crossing c_bj (the newest set always wins just left of its right
      foot, where the others are 0). Winner t is E on [c_t, c_t+1] (c_0 = -inf,
      c_m = +inf), cut to [lo, hi].
    * Integration. There E is winner t's trapezoid: a rising edge, the top and a falling
      edge, each cut to the piece; a line segment from (x0, y0) to (x1, y1) has area
      (x1 - x0)(y0 + y1)/2 and first moment (x1 - x0)(x0 (2 y0 + y1) + x1 (y0 + 2 y1))/6,
      exactly.

    Pure Python on floats: at most 4 sets fire (one 2 x 2 block of rules), so the stack
    has at most 4 entries.
    """

    peaks: tuple[float, ...]
    """p_k, m/s^2."""
    wl: float
    """Rising width (peak - left foot), m/s^2, > 0."""
    wr: float
    """Falling width (right foot - peak), m/s^2, > 0."""
    lo: float
    """The universe's min, m/s^2."""
    hi: float
    """The universe's max, m/s^2."""
    inv_sum: float = field(init=False)
    """1 / (wl + wr), s^2/m."""
    x_share: float = field(init=False)
    """wr / (wl + wr), 1: x_ij = p_i + x_share d."""
    inv_wl: float = field(init=False)
    """1 / wl, s^2/m."""
    inv_wr: float = field(init=False)
    """1 / wr, s^2/m."""
    _crossing: tuple[float, float, float, float] = field(init=False, repr=False, compare=False)
    _geometry: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        wl, wr, lo, hi = self.wl, self.wr, self.lo, self.hi
        derived = {"peaks": tuple(float(p) for p in self.peaks), "inv_sum": 1.0 / (wl + wr),
                   "x_share": wr / (wl + wr), "inv_wl": 1.0 / wl, "inv_wr": 1.0 / wr}  # fmt: skip
        for name, value in derived.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "_crossing", (wl, wr, self.inv_sum, self.x_share))
        object.__setattr__(self, "_geometry", (lo, hi, wl, wr, self.inv_wl, self.inv_wr))

    @classmethod
    def build(cls, output: OutputVariable) -> TranslateCentroid | None:
        """The translate centroid if ``output``'s sets are translates of one triangle (widths
        equal to round-off, 1e-14 of the largest coordinate), else None."""
        s = output.sets
        lo, hi, _ = output.universe
        wl, wr = s[0][1] - s[0][0], s[0][2] - s[0][1]
        tol = 1e-14 * max(hi - lo, *(abs(v) for t in s for v in t))
        same = all(abs(b - a - wl) <= tol and abs(c - b - wr) <= tol for a, b, c in s)
        rising = all(p[1] < q[1] for p, q in itertools.pairwise(s))
        if not (same and rising and wl > 0.0 and wr > 0.0):
            return None
        return cls([t[1] for t in s], wl, wr, lo, hi)

    def moments(self, cuts: Sequence[float]) -> tuple[float, float]:
        """(moment m^2/s^4, area m/s^2) of the aggregate of sets cut at ``cuts``."""
        return self.block_moments(cuts, 0, len(cuts))

    def block_moments(self, h: Sequence[float], kmin: int, kmax: int) -> tuple[float, float]:
        """(moment, area) of the aggregate of the sets kmin <= k < kmax cut at ``h[k]``."""
        peaks = self.peaks
        wl, wr, inv_sum, x_share = self._crossing
        winners: list[tuple[float, float, float]] = []  # (peak, cut, where it takes over)
        for k in range(kmin, kmax):
            hj = h[k]
            if hj > 0.0:
                pj = peaks[k]
                x = -math.inf
                while winners:  # the bottom one takes over at -inf: the stack never empties
                    pi, hi_, xi = winners[-1]
                    d = pj - pi
                    y = 1.0 - d * inv_sum  # the tents' crossing height y_ij
                    if y <= hi_ and y <= hj:
                        x = pi + x_share * d  # x_ij
                    elif hi_ <= hj:
                        x = pj - wl * (1.0 - hi_)  # j's rising edge at i's cut
                    else:
                        x = pi + wr * (1.0 - hj)  # i's falling edge at j's cut
                    if x > xi:
                        break
                    winners.pop()  # c_bj <= c_ab: b is never above both neighbours
                winners.append((pj, hj, x))
        return self._integrate(winners)

    def _integrate(self, winners: list[tuple[float, float, float]]) -> tuple[float, float]:
        """(moment, area) of E: winner t's trapezoid from its takeover point to the next
        winner's, cut to [lo, hi], one linear piece after the other."""
        lo, hi, wl, wr, inv_wl, inv_wr = self._geometry
        area2 = mom6 = 0.0  # twice the area, six times the moment
        n = len(winners)
        for t in range(n):
            p, h, u = winners[t]
            v = winners[t + 1][2] if t + 1 < n else hi
            u = lo if u < lo else u
            v = hi if v > hi else v
            a = p - wl  # left foot; the top is [b1, b2]
            b1 = a + wl * h
            if u < a:
                u = a
            if u < b1 and u < v:  # rising edge y = s / wl, s = x - a
                x1 = v if v < b1 else b1
                s0, s1 = u - a, x1 - a
                q = s1 * s1 - s0 * s0
                area2 += q * inv_wl
                mom6 += (3.0 * a * q + 2.0 * (s1 * s1 * s1 - s0 * s0 * s0)) * inv_wl
                u = x1
            c = p + wr  # right foot
            b2 = c - wr * h
            if u < b2 and u < v:  # top y = h
                x1 = v if v < b2 else b2
                area2 += 2.0 * h * (x1 - u)
                mom6 += 3.0 * h * (x1 * x1 - u * u)
                u = x1
            if v > c:
                v = c
            if u < v:  # falling edge y = s / wr, s = c - x (here u >= b2)
                s0, s1 = c - u, c - v
                q = s0 * s0 - s1 * s1
                area2 += q * inv_wr
                mom6 += (3.0 * c * q - 2.0 * (s0 * s0 * s0 - s1 * s1 * s1)) * inv_wr
        return mom6 / 6.0, 0.5 * area2


#: The closed-form centroids the exact mode has besides the layer cake.
ClosedForm = PartitionCentroid | TranslateCentroid


def closed_form(output: OutputVariable) -> ClosedForm | None:
    """The closed-form centroid for ``output``'s sets, or None (then: the layer cake)."""
    return PartitionCentroid.build(output) or TranslateCentroid.build(output)


def layer_cake_moments(
    cuts: Sequence[float], sets: Sequence[Triangle], lo: float, hi: float
) -> tuple[float, float]:
    """(moment, area) of max_k min(cut_k, mu_k) on [lo, hi] for ordered triangles.

    Layer cake: area = int_0^1 |U(s)| ds, moment = int_0^1 int_U(s) x dx ds, U(s) the union
    of the level intervals I_k(s) = [a + s (b - a), c - s (c - b)] of the sets with cut > s,
    cut to [lo, hi]. Ordered sets have ordered level intervals (both ends non-decreasing in
    k), so |U| = sum |I_k| - sum |I_i n I_j| over the pairs consecutive among the sets
    present at level s: i < j are consecutive for s from the largest cut between them up
    to min(cut_i, cut_j). Each term is an integral of a linear (area) or quadratic
    (moment) integrand, done exactly by :func:`band`."""
    active = [(k, h) for k, h in enumerate(cuts) if h > 0.0]
    area = mom = 0.0
    for k, h in active:
        a, b, c = sets[k]
        da, dm = band(a, b - a, c, c - b, 0.0, h, lo, hi)
        area += da
        mom += dm
    for x, (i, hi_cut) in enumerate(active):
        floor = 0.0
        for j, hj in active[x + 1 :]:
            top = min(hi_cut, hj)
            _, bi, ci = sets[i]
            aj, bj, _ = sets[j]
            if top > floor and ci > aj:
                da, dm = band(aj, bj - aj, ci, ci - bi, floor, top, lo, hi)
                area -= da
                mom -= dm
            floor = max(floor, hj)
            if floor >= hi_cut:
                break
    return mom, area


def band(
    l0: float, l1: float, r0: float, r1: float, s0: float, s1: float, lo: float, hi: float
) -> tuple[float, float]:
    """(int |[L, R]| ds, int int_L^R x dx ds) over s in [s0, s1], with
    L(s) = max(lo, l0 + l1 s), R(s) = min(hi, r0 - r1 s), l1, r1 >= 0, where R > L.

    The s-range is split where L or R meets the universe's ends; on each piece L and R are
    linear, R - L decreases, and the piece is cut where it reaches 0. Area: trapezoid rule,
    moment (R^2 - L^2)/2: Simpson's rule, both exact on the pieces."""
    knots = [s0, s1]
    if l1 > 0.0 and s0 < (lo - l0) / l1 < s1:
        knots.append((lo - l0) / l1)
    if r1 > 0.0 and s0 < (r0 - hi) / r1 < s1:
        knots.append((r0 - hi) / r1)
    knots.sort()
    area = mom = 0.0
    for u, w in itertools.pairwise(knots):
        lu, ru = max(lo, l0 + l1 * u), min(hi, r0 - r1 * u)
        lw, rw = max(lo, l0 + l1 * w), min(hi, r0 - r1 * w)
        du, dw = ru - lu, rw - lw
        if du <= 0.0:
            break
        if dw < 0.0:
            w = u + (w - u) * du / (du - dw)
            lw, rw = max(lo, l0 + l1 * w), min(hi, r0 - r1 * w)
            dw = 0.0
        lm, rm = 0.5 * (lu + lw), 0.5 * (ru + rw)
        area += 0.5 * (w - u) * (du + dw)
        mom += (w - u) / 12.0 * (ru * ru - lu * lu + 4.0 * (rm * rm - lm * lm) + rw * rw - lw * lw)
    return area, mom
