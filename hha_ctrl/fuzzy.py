"""Fuzzy switching-gain scheduler (Table 1, Fig. 5): lambda_i = f(e_i, e_i') per joint.

Mamdani inference as scikit-fuzzy's ``ControlSystemSimulation`` does it:

1. Fuzzification: triangular input sets ``(left, peak, right)``; an input outside its
   universe is taken at the universe's edge (scikit-fuzzy's ``clip_to_bounds``), so the
   outer sets NB/PB saturate. Membership is ``(x - left)/(peak - left)`` on the rising
   side, ``(right - x)/(right - peak)`` on the falling side, 1 at the peak.
2. Rules: AND = min of the two antecedent memberships; a consequent's activation is the
   max over the rules that name it (accumulation max).
3. Implication = clipping: each output set is cut at its activation ``c_k``;
   aggregation = max. The aggregate is piecewise linear.
4. Defuzzification = centroid of the aggregate over the output universe, in one of two
   ways (:attr:`FuzzySchedulerConfig.defuzzification`):

   * ``"exact"`` (default): the centroid of the continuous aggregate in closed form from the
     sets that fire; no sampled universe. With a partition (every set's feet at its
     neighbours' peaks) the aggregate between two neighbouring peaks is
     ``max(min(c_k, 1 - t), min(c_k+1, t))`` and area and moment are sums of the clipped
     triangles' minus their pairwise overlaps (:class:`_PartitionCentroid`); with translates
     of one triangle (the ``equal`` shapes) it is the upper envelope of the clipped sets,
     swept once and integrated piece by piece (:class:`_TranslateCentroid`); with any other
     ordered triangles the layer-cake formula is used (:func:`_layer_cake_moments`).
   * ``"discretized"``: scikit-fuzzy's arithmetic on the sampled universe
     ``linspace(min, max, n)``: the sampled sets are clipped and max-aggregated, the
     universe is refined with the points where each set's interpolated membership equals
     its activation, and the centroid of that polyline is summed segment by segment
     (:class:`_SampledCentroid`). Output sets with activation 0 would add their zero-level
     crossings, which lie on grid points (up to one ulp): they are skipped, a difference
     below 1e-15 relative.

Membership functions and the rule table are data (:class:`FuzzySchedulerConfig`).
Defaults: the input sets of Fig. 5(a), (b) and the FAM of Table 1 as decoded in the
project's reading notes. The output sets of Fig. 5(c) are a *reading* (its numbers are
scrambled in the paper's text, "3 | 0.2 0.8 1.4 2 | 4 | 50 | 5 | 60 70 80"): the named
readings and set shapes are in :data:`READINGS` and :data:`SHAPES`
(:meth:`FuzzySchedulerConfig.from_reading`); the default (:data:`DEFAULT_READING`,
:data:`DEFAULT_SHAPE`) is the preset that holds the most of the paper's claims on the
claims scorecard (``hha claims``): ``split-m2`` with ``equal`` sets, VVS..VVB at 0.2, 0.8,
1.4, 2, 50, 60, 70 m/s^2 on [0, 80], each of half-width 48 m/s^2. Every output set lies on
lambda > 0, so lambda > 0 always (the Lyapunov argument of Section 3.3 needs it).

The exact mode's hot path (uniform input partitions and a partitioned or translated
output, which every preset is) is pure Python on floats: at most 2 x 2 rules fire per
joint and the centroid needs only the sets they name.
"""

from __future__ import annotations

import bisect
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

Triangle = tuple[float, float, float]

INPUT_LABELS: tuple[str, ...] = ("NB", "NM", "NS", "ZO", "PS", "PM", "PB")
OUTPUT_LABELS: tuple[str, ...] = ("VVS", "VS", "S", "M", "B", "VB", "VVB")

#: Table 1 as decoded: rows are e_i' sets, columns are e_i sets (both NB..PB).
PAPER_RULE_TABLE: tuple[tuple[str, ...], ...] = (
    ("M", "S", "VS", "VVS", "VS", "S", "M"),
    ("B", "M", "S", "VS", "S", "M", "B"),
    ("VB", "B", "M", "S", "M", "B", "VB"),
    ("VVB", "VB", "B", "M", "B", "VB", "VVB"),
    ("VB", "B", "M", "S", "M", "B", "VB"),
    ("B", "M", "S", "VS", "S", "M", "B"),
    ("M", "S", "VS", "VVS", "VS", "S", "M"),
)

#: Ways to compute the centroid (see the module docstring).
DEFUZZIFICATIONS: tuple[str, ...] = ("exact", "discretized")


def partition_triangles(peaks: Sequence[float]) -> tuple[Triangle, ...]:
    """Triangles with feet at the neighbouring peaks; the outer two saturate (shoulders)."""
    p = [float(x) for x in peaks]
    return tuple((p[max(i - 1, 0)], p[i], p[min(i + 1, len(p) - 1)]) for i in range(len(p)))


def trimf(x: np.ndarray, abc: Triangle) -> np.ndarray:
    """Sampled triangular membership on ``x`` (the same arithmetic as ``skfuzzy.trimf``)."""
    a, b, c = abc
    y = np.zeros(len(x))
    if a != b:
        idx = np.nonzero(np.logical_and(a < x, x < b))[0]
        y[idx] = (x[idx] - a) / float(b - a)
    if b != c:
        idx = np.nonzero(np.logical_and(b < x, x < c))[0]
        y[idx] = (c - x[idx]) / float(c - b)
    y[np.nonzero(x == b)] = 1.0
    return y


def uncovered_point(
    sets: Sequence[Triangle], lo: float, hi: float, ends: bool = True
) -> float | None:
    """A point of [lo, hi] where every set's membership is 0, or None.

    Exact: between consecutive vertices every membership is linear, so the maximum is 0 on
    such an interval if and only if it is 0 at its midpoint; vertices are tested directly.
    ``ends=False`` allows 0 at ``lo`` and ``hi`` themselves (an output set's outer foot)."""
    vertices = sorted({v for s in sets for v in s if lo < v < hi} | {lo, hi})
    points = [*vertices, *((x + y) / 2 for x, y in itertools.pairwise(vertices))]
    if not ends:
        points = [x for x in points if lo < x < hi]
    for x in sorted(points):
        if max(_tri(x, s) for s in sets) <= 0.0:
            return x
    return None


@dataclass(frozen=True)
class InputVariable:
    """One antecedent: a universe and triangular sets on it."""

    universe: tuple[float, float]
    """(min, max) of the input; values beyond are taken at the edge. Unit of the input."""
    sets: tuple[Triangle, ...]
    """(left, peak, right) per set, in the order of the labels; unit of the input."""
    labels: tuple[str, ...] = INPUT_LABELS
    """Set names, one per triangle."""

    def __post_init__(self) -> None:
        lo, hi = self.universe
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(
                f"InputVariable.universe must be (min, max), min < max, got {self.universe!r}"
            )
        if len(self.sets) != len(self.labels) or not self.sets:
            raise ValueError(
                f"InputVariable: {len(self.sets)} sets for {len(self.labels)} labels {self.labels}"
            )
        for label, (a, b, c) in zip(self.labels, self.sets, strict=True):
            if not (a <= b <= c and all(math.isfinite(v) for v in (a, b, c))):
                raise ValueError(
                    f"InputVariable set {label}: need left <= peak <= right, got {(a, b, c)}"
                )
            if a == b == c:
                raise ValueError(
                    f"InputVariable set {label}: a triangle needs a width, got {(a, b, c)}"
                )
        # Every point of the universe must belong to some set, or no rule may fire.
        gap = uncovered_point(self.sets, lo, hi)
        if gap is not None:
            raise ValueError(
                f"InputVariable: no set covers x = {gap:.6g} of the universe {self.universe}; "
                f"allowed: sets whose (left, right) spans together reach over all of "
                f"[{lo:g}, {hi:g}]"
            )

    def memberships(self, x: float) -> list[tuple[int, float]]:
        """Nonzero memberships ``[(set index, degree), ...]`` of ``x`` (clipped to the universe)."""
        lo, hi = self.universe
        x = lo if x < lo else (hi if x > hi else x)
        out = []
        for k, s in enumerate(self.sets):
            mu = _tri(x, s)
            if mu > 0.0:
                out.append((k, mu))
        return out


def _tri(x: float, abc: Triangle) -> float:
    a, b, c = abc
    if x == b:
        return 1.0
    if a < x < b:
        return (x - a) / (b - a)
    if b < x < c:
        return (c - x) / (c - b)
    return 0.0


@dataclass(frozen=True)
class OutputVariable:
    """The consequent lambda: a universe (sampled in the discretized mode) and triangles."""

    universe: tuple[float, float, int]
    """(min, max, number of points): the output universe, m/s^2 (min >= 0); the number of
    points is used by the ``discretized`` defuzzification only."""
    sets: tuple[Triangle, ...]
    """(left, peak, right) per set, m/s^2, in the order of the labels; parts beyond the
    universe are cut off."""
    labels: tuple[str, ...] = OUTPUT_LABELS
    """Set names, one per triangle."""

    def __post_init__(self) -> None:
        lo, hi, n = self.universe
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi):
            raise ValueError(
                "OutputVariable.universe must have 0 <= min < max (lambda > 0), "
                f"got {self.universe!r}"
            )
        if not (isinstance(n, int) and n >= 3):
            raise ValueError(
                f"OutputVariable.universe: number of points must be an int >= 3, got {n!r}"
            )
        if len(self.sets) != len(self.labels) or not self.sets:
            raise ValueError(
                f"OutputVariable: {len(self.sets)} sets for {len(self.labels)} labels {self.labels}"
            )
        x = self.grid
        for label, (a, b, c) in zip(self.labels, self.sets, strict=True):
            if not (a <= b <= c) or a == c:
                raise ValueError(
                    f"OutputVariable set {label}: need left <= peak <= right, got {(a, b, c)}"
                )
            if b <= 0:
                raise ValueError(
                    f"OutputVariable set {label}: peak must be > 0 (lambda > 0), got {b}"
                )
            if not trimf(x, (a, b, c)).any():
                raise ValueError(
                    f"OutputVariable set {label} {(a, b, c)} has no sample on the universe "
                    f"{self.universe}"
                )
        gap = uncovered_point(self.sets, lo, hi, ends=False)
        if gap is not None:
            raise ValueError(
                f"OutputVariable: no set covers lambda = {gap:.6g} of the universe [{lo}, {hi}]; "
                f"allowed: sets whose (left, right) spans together reach over all of "
                f"({lo:g}, {hi:g})"
            )

    @property
    def grid(self) -> np.ndarray:
        """The sampled universe, m/s^2 (``numpy.linspace(min, max, n)``)."""
        lo, hi, n = self.universe
        return np.linspace(lo, hi, n)

    def is_ordered(self) -> bool:
        """Left feet, peaks and right feet each non-decreasing in label order (the exact
        defuzzification needs it)."""
        return all(
            p[0] <= q[0] and p[1] <= q[1] and p[2] <= q[2] for p, q in itertools.pairwise(self.sets)
        )


def paper_error_input() -> InputVariable:
    """e_i on [-0.03, 0.03] m, NB..PB peaking at -0.03 .. 0.03 step 0.01 (Fig. 5a)."""
    peaks = (-0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03)
    return InputVariable(universe=(-0.03, 0.03), sets=partition_triangles(peaks))


def paper_rate_input() -> InputVariable:
    """e_i' on [-1.8, 1.8] m/s, NB..PB peaking at -1.8 .. 1.8 step 0.6 (Fig. 5b)."""
    peaks = (-1.8, -1.2, -0.6, 0.0, 0.6, 1.2, 1.8)
    return InputVariable(universe=(-1.8, 1.8), sets=partition_triangles(peaks))


# --- readings of Fig. 5(c) ---------------------------------------------------------------


@dataclass(frozen=True)
class Reading:
    """One reading of Fig. 5(c)'s scrambled numbers: the seven output peaks and the universe."""

    name: str
    """Name used by :meth:`FuzzySchedulerConfig.from_reading`."""
    peaks: tuple[float, ...]
    """Peaks of VVS, VS, S, M, B, VB, VVB, m/s^2."""
    universe: tuple[float, float, int]
    """(min, max, points) of the output universe, m/s^2; the points (every 0.1 or 0.01,
    so that every printed number is a sample) serve the discretized mode only."""
    derivation: str
    """How the numbers follow from the printed "3 | 0.2 0.8 1.4 2 | 4 | 50 | 5 | 60 70 80"."""


#: The readings of Fig. 5(c); each is crossed with the two :data:`SHAPES`.
READINGS: dict[str, Reading] = {
    r.name: r
    for r in (
        Reading(
            name="tens",
            peaks=(2.0, 8.0, 14.0, 20.0, 30.0, 40.0, 50.0),
            universe=(0.0, 60.0, 601),
            derivation=(
                "the seven small numbers 0.2 0.8 1.4 2 3 4 5 read in units of 10; universe to "
                "the printed 60 (Fig. 8's lambda range 0..60)"
            ),
        ),
        Reading(
            name="literal",
            peaks=(0.2, 0.8, 1.4, 2.0, 3.0, 4.0, 5.0),
            universe=(0.0, 6.0, 601),
            derivation=(
                "the seven small numbers 0.2 0.8 1.4 2 3 4 5 as printed; universe to 6, the "
                "printed 60 at the same scale (tens divided by 10)"
            ),
        ),
        Reading(
            name="split-m2",
            peaks=(0.2, 0.8, 1.4, 2.0, 50.0, 60.0, 70.0),
            universe=(0.0, 80.0, 801),
            derivation=(
                "VVS VS S M from 0.2 0.8 1.4 2, B VB VVB from 50 60 70; the last printed "
                "number, 80, ends the universe"
            ),
        ),
        Reading(
            name="split-m50",
            peaks=(0.2, 0.8, 1.4, 50.0, 60.0, 70.0, 80.0),
            universe=(0.0, 80.0, 801),
            derivation=(
                "VVS VS S from 0.2 0.8 1.4, M B VB VVB from 50 60 70 80; the universe ends at "
                "VVB's peak 80 (VVB saturates there, as NB/PB do in Fig. 5a, b); the printed 2 "
                "names no set"
            ),
        ),
    )
}

#: Set shapes a figure like Fig. 5(c) can show: ``neighbour`` = feet at the neighbouring
#: peaks (VVS's left foot at the universe's min, VVB's right foot at its max);
#: ``equal`` = triangles of one half-width ``w`` around every peak, cut at the universe's
#: ends, ``w`` = the largest gap between neighbouring peaks (the smallest half-width at
#: which every set's feet reach its neighbours' peaks, as they do in Fig. 5a, b).
SHAPES: tuple[str, ...] = ("neighbour", "equal")


def reading_names() -> tuple[str, ...]:
    """Names of the readings of Fig. 5(c) (see :data:`READINGS`)."""
    return tuple(READINGS)


def neighbour_sets(peaks: Sequence[float], lo: float, hi: float) -> tuple[Triangle, ...]:
    """Feet at the neighbouring peaks; the first left foot at ``lo``, the last right at ``hi``."""
    p = [float(x) for x in peaks]
    return tuple(
        (p[i - 1] if i > 0 else lo, p[i], p[i + 1] if i + 1 < len(p) else hi) for i in range(len(p))
    )


def equal_sets(peaks: Sequence[float]) -> tuple[Triangle, ...]:
    """Triangles of one half-width around every peak: the largest neighbouring gap."""
    p = [float(x) for x in peaks]
    w = max(b - a for a, b in itertools.pairwise(p))
    return tuple((x - w, x, x + w) for x in p)


def reading_output(reading: str = "tens", shape: str = "neighbour") -> OutputVariable:
    """The output variable of a named reading (:data:`READINGS`) and shape (:data:`SHAPES`)."""
    if reading not in READINGS:
        raise ValueError(f"unknown fuzzy reading {reading!r}; allowed: {', '.join(READINGS)}")
    if shape not in SHAPES:
        raise ValueError(f"unknown fuzzy set shape {shape!r}; allowed: {', '.join(SHAPES)}")
    r = READINGS[reading]
    lo, hi, _ = r.universe
    sets = neighbour_sets(r.peaks, lo, hi) if shape == "neighbour" else equal_sets(r.peaks)
    return OutputVariable(universe=r.universe, sets=sets)


#: The default preset (reading and shape) of Fig. 5(c): the one that holds the most of the
#: paper's claims on the committed claims scorecard (``hha claims``; the rule, with its
#: tie-break, is :data:`hha_experiments.claims.DEFAULT_RULE`; a test checks that these
#: two names are the scorecard's choice). Until that scorecard it was ``tens``/``neighbour``.
DEFAULT_READING = "split-m2"
DEFAULT_SHAPE = "equal"

def parse_preset(name: str) -> tuple[str, str]:
    """``READING`` or ``READING/SHAPE`` -> (reading, shape); a bare reading takes
    :data:`DEFAULT_SHAPE`. Anything else is a one-line :class:`ValueError` naming the
    allowed values."""
    reading, _, shape = name.partition("/")
    shape = shape or DEFAULT_SHAPE
    if reading not in READINGS or shape not in SHAPES:
        raise ValueError(
            f"unknown fuzzy preset {name!r}; allowed: READING or READING/SHAPE with READING one "
            f"of {', '.join(READINGS)} and SHAPE one of {', '.join(SHAPES)}"
        )
    return reading, shape


#: Output peaks VVS..VVB of the default reading, m/s^2.
DEFAULT_OUTPUT_PEAKS: tuple[float, ...] = READINGS[DEFAULT_READING].peaks


def default_output(
    peaks: Sequence[float] = DEFAULT_OUTPUT_PEAKS,
    universe: tuple[float, float, int] = READINGS[DEFAULT_READING].universe,
) -> OutputVariable:
    """Output sets with feet at the neighbouring peaks; VVS's left foot and VVB's right foot
    at the universe's ends (symmetric end sets when the ends are one step away)."""
    return OutputVariable(universe=universe, sets=neighbour_sets(peaks, universe[0], universe[1]))


@dataclass(frozen=True)
class FuzzySchedulerConfig:
    """Membership functions, rules and defuzzification of the switching-gain scheduler."""

    error: InputVariable = field(default_factory=paper_error_input)
    """Antecedent e_i = qd_i - q_i, m."""
    rate: InputVariable = field(default_factory=paper_rate_input)
    """Antecedent e_i' = qd_i' - q_i', m/s."""
    output: OutputVariable = field(
        default_factory=lambda: reading_output(DEFAULT_READING, DEFAULT_SHAPE)
    )
    """Consequent lambda_i, m/s^2; default: the :data:`DEFAULT_READING` and
    :data:`DEFAULT_SHAPE` preset."""
    rules: tuple[tuple[str, ...], ...] = PAPER_RULE_TABLE
    """FAM: ``rules[rate set][error set]`` = output label (rows e_i', columns e_i)."""
    defuzzification: str = "exact"
    """``"exact"``: closed-form centroid of the continuous aggregate; ``"discretized"``:
    scikit-fuzzy's centroid on the sampled universe (``output.universe`` points)."""

    def __post_init__(self) -> None:
        if len(self.rules) != len(self.rate.labels) or any(
            len(row) != len(self.error.labels) for row in self.rules
        ):
            raise ValueError(
                f"FuzzySchedulerConfig.rules must be {len(self.rate.labels)} rows (e' sets) x "
                f"{len(self.error.labels)} columns (e sets)"
            )
        for row in self.rules:
            for label in row:
                if label not in self.output.labels:
                    raise ValueError(
                        f"FuzzySchedulerConfig.rules: unknown output set {label!r}; "
                        f"allowed {self.output.labels}"
                    )
        if self.defuzzification not in DEFUZZIFICATIONS:
            raise ValueError(
                f"FuzzySchedulerConfig.defuzzification must be one of "
                f"{', '.join(DEFUZZIFICATIONS)}, got {self.defuzzification!r}"
            )
        if self.defuzzification == "exact" and not self.output.is_ordered():
            raise ValueError(
                "FuzzySchedulerConfig: the exact defuzzification needs output sets whose left "
                "feet, peaks and right feet each grow in label order; use 'discretized'"
            )

    @classmethod
    def from_reading(
        cls, reading: str = DEFAULT_READING, shape: str = DEFAULT_SHAPE,
        defuzzification: str = "exact",
    ) -> FuzzySchedulerConfig:
        """The paper's inputs and rules with a named reading of Fig. 5(c)
        (:func:`reading_names`) and set shape (:data:`SHAPES`)."""
        return cls(output=reading_output(reading, shape), defuzzification=defuzzification)


class FuzzyScheduler:
    """Evaluates lambda (m/s^2) for the three joints from e (m) and e' (m/s)."""

    def __init__(self, config: FuzzySchedulerConfig | None = None) -> None:
        self.config = config or FuzzySchedulerConfig()
        cfg = self.config
        idx = {label: k for k, label in enumerate(cfg.output.labels)}
        self._rule_index = tuple(tuple(idx[label] for label in row) for row in cfg.rules)
        self._error_lookup = _InputLookup(cfg.error)
        self._rate_lookup = _InputLookup(cfg.rate)
        self._sampled: _SampledCentroid | None = None
        self._closed_form: _ClosedForm | None = None
        self._fast: _FastExact | None = None
        if cfg.defuzzification == "discretized":
            self._sampled = _SampledCentroid(cfg.output)
        else:
            self._closed_form = _closed_form(cfg.output)
            self._fast = _FastExact.build(cfg, self._rule_index, self._closed_form)
        self._compiled = _compiled_hot_path(self)
        self.core = "python" if self._compiled is None else "c"
        """``"c"`` (the C twin, :mod:`hha_ctrl.native`) or ``"python"``: what computes lambda."""

    def activations(self, e: float, de: float) -> list[float]:
        """Activation (0..1) of each output set for one joint: e in m, de in m/s."""
        cuts = [0.0] * len(self.config.output.sets)
        rules = self._rule_index
        rate = self._rate_lookup.memberships(de)
        for ke, mue in self._error_lookup.memberships(e):
            for kr, mur in rate:
                s = mue if mue < mur else mur
                term = rules[kr][ke]
                if s > cuts[term]:
                    cuts[term] = s
        return cuts

    def evaluate(self, e: Sequence[float], de: Sequence[float]) -> tuple[float, ...]:
        """lambda per joint, m/s^2, for errors ``e`` (m) and error rates ``de`` (m/s)."""
        if len(e) != len(de):
            raise ValueError(f"fuzzy scheduler: {len(e)} errors for {len(de)} error rates")
        if self._compiled is not None and len(e) == 3:
            return self._compiled(e, de)
        if self._fast is not None:
            return tuple(map(self._fast.joint, e, de))
        cuts = [self.activations(a, b) for a, b in zip(e, de, strict=True)]
        if self._sampled is not None:
            moments = self._sampled.moments(cuts)
        elif self._closed_form is not None:
            moments = [self._closed_form.moments(c) for c in cuts]
        else:
            sets, (lo, hi, _) = self.config.output.sets, self.config.output.universe
            moments = [_layer_cake_moments(c, sets, lo, hi) for c in cuts]
        out = []
        for j, (num, den) in enumerate(moments):
            if den <= 0.0:
                raise ValueError(
                    f"fuzzy scheduler: no rule fired for e = {e[j]!r} m, e' = {de[j]!r} m/s"
                )
            out.append(num / den)
        return tuple(out)


def _compiled_hot_path(scheduler: FuzzyScheduler) -> Callable[..., tuple[float, ...]] | None:
    """The C twin of the exact hot path for three joints (:mod:`hha_ctrl.native`), or None."""
    from hha_ctrl import native  # here: native reads this module's centroid classes

    return native.fuzzy_hot_path(scheduler)


# --- exact centroid ----------------------------------------------------------------------
#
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


class _PartitionCentroid:
    """Closed-form centroid for output sets that partition the universe (feet at the
    neighbouring peaks, outer feet inside the universe)."""

    def __init__(self, sets: Sequence[Triangle]) -> None:
        self.width, self.p_coef, self.q_coef = [], [], []
        for a, b, c in sets:
            l1, l2 = b - a, c - b
            self.width.append(l1 + l2)
            self.p_coef.append(a * l1 + b * l2 + l2 * l2)
            self.q_coef.append(l1 * l1 - l2 * l2)
        peaks = [s[1] for s in sets]
        self.gap = [q - p for p, q in itertools.pairwise(peaks)]
        self.gap_moment = [(p + 0.5 * g) * g for p, g in zip(peaks[:-1], self.gap, strict=True)]
        self._own = list(zip(self.width, self.p_coef, self.q_coef, strict=True))
        self._pair = list(zip(self.gap, self.gap_moment, strict=True))

    @classmethod
    def build(cls, output: OutputVariable) -> _PartitionCentroid | None:
        """The partition centroid if ``output``'s sets are a partition, else None."""
        s = output.sets
        lo, hi, _ = output.universe
        inner = all(s[k][0] == s[k - 1][1] and s[k - 1][2] == s[k][1] for k in range(1, len(s)))
        return cls(s) if inner and s[0][0] >= lo and s[-1][2] <= hi else None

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


class _TranslateCentroid:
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

    def __init__(self, peaks: Sequence[float], wl: float, wr: float, lo: float, hi: float) -> None:
        self.peaks = tuple(float(p) for p in peaks)
        """p_k, m/s^2."""
        self.wl, self.wr, self.lo, self.hi = wl, wr, lo, hi
        """Rising and falling widths, universe ends, m/s^2."""
        self._crossing = (wl, wr, 1.0 / (wl + wr), wr / (wl + wr))
        self._geometry = (lo, hi, wl, wr, 1.0 / wl, 1.0 / wr)

    @classmethod
    def build(cls, output: OutputVariable) -> _TranslateCentroid | None:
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
_ClosedForm = _PartitionCentroid | _TranslateCentroid


def _closed_form(output: OutputVariable) -> _ClosedForm | None:
    """The closed-form centroid for ``output``'s sets, or None (then: the layer cake)."""
    return _PartitionCentroid.build(output) or _TranslateCentroid.build(output)


class _FastExact:
    """The exact mode's hot path: uniform input partitions, a closed-form output centroid.

    Fuzzification by index arithmetic (peak spacing ``step``): x at u = (x - min)/step
    lies between the sets i = floor(u) and i + 1 with degrees 1 - t and t, t = u - i, so
    exactly the 2 x 2 rules of one FAM block fire; the centroid's ``block_moments`` then
    looks only at the output sets that block names."""

    def __init__(
        self, error: tuple[float, float, float, int], rate: tuple[float, float, float, int],
        rules: tuple[tuple[int, ...], ...], centroid: _ClosedForm, n_terms: int,
    ) -> None:  # fmt: skip
        self._e = error
        self._r = rate
        self._n = n_terms
        self._blocks = [
            [
                (rules[j][i], rules[j][i + 1], rules[j + 1][i], rules[j + 1][i + 1])
                for i in range(error[3] + 1)
            ]
            for j in range(rate[3] + 1)
        ]
        self._ranges = [[(min(b), max(b) + 1) for b in row] for row in self._blocks]
        self._block_moments = centroid.block_moments

    @classmethod
    def build(
        cls, cfg: FuzzySchedulerConfig, rules: tuple[tuple[int, ...], ...],
        centroid: _ClosedForm | None,
    ) -> _FastExact | None:  # fmt: skip
        """The hot path if the configuration allows it, else None."""
        error, rate = _uniform_partition(cfg.error), _uniform_partition(cfg.rate)
        if centroid is None or error is None or rate is None:
            return None
        return cls(error, rate, rules, centroid, len(cfg.output.sets))

    def joint(self, e: float, de: float) -> float:
        """lambda (m/s^2) of one joint from e (m) and e' (m/s)."""
        i, t = _cell(e, self._e)
        j, v = _cell(de, self._r)
        k00, k01, k10, k11 = self._blocks[j][i]
        kmin, kmax = self._ranges[j][i]
        te, tr = 1.0 - t, 1.0 - v
        h = [0.0] * self._n
        h[k00] = tr if tr < te else te
        m = tr if tr < t else t
        if m > h[k01]:
            h[k01] = m
        m = v if v < te else te
        if m > h[k10]:
            h[k10] = m
        m = v if v < t else t
        if m > h[k11]:
            h[k11] = m
        mom, area = self._block_moments(h, kmin, kmax)
        return mom / area


def _cell(x: float, grid: tuple[float, float, float, int]) -> tuple[int, float]:
    """(i, t): x (clipped to the universe) lies between uniform sets i and i + 1, at t."""
    lo, hi, inv_step, last = grid
    if x <= lo:
        return 0, 0.0
    if x >= hi:
        return last, 1.0
    u = (x - lo) * inv_step
    i = int(u)
    if i > last:
        return last, 1.0
    return i, u - i


def _uniform_partition(variable: InputVariable) -> tuple[float, float, float, int] | None:
    """(min, max, 1/step, n - 2) if the sets are evenly spaced peaks from min to max with
    feet at the neighbouring peaks (outer sets saturating), else None."""
    lo, hi = variable.universe
    n = len(variable.sets)
    if n < 2:
        return None
    step = (hi - lo) / (n - 1)
    peaks = [lo + k * step for k in range(n)]
    for k, (a, b, c) in enumerate(variable.sets):
        want = (peaks[max(k - 1, 0)], peaks[k], peaks[min(k + 1, n - 1)])
        if any(abs(x - y) > 1e-12 * (hi - lo) for x, y in zip((a, b, c), want, strict=True)):
            return None
    return lo, hi, 1.0 / step, n - 2


def _layer_cake_moments(
    cuts: Sequence[float], sets: Sequence[Triangle], lo: float, hi: float
) -> tuple[float, float]:
    """(moment, area) of max_k min(cut_k, mu_k) on [lo, hi] for ordered triangles.

    Layer cake: area = int_0^1 |U(s)| ds, moment = int_0^1 int_U(s) x dx ds, U(s) the union
    of the level intervals I_k(s) = [a + s (b - a), c - s (c - b)] of the sets with cut > s,
    cut to [lo, hi]. Ordered sets have ordered level intervals (both ends non-decreasing in
    k), so |U| = sum |I_k| - sum |I_i n I_j| over the pairs consecutive among the sets
    present at level s: i < j are consecutive for s from the largest cut between them up
    to min(cut_i, cut_j). Each term is an integral of a linear (area) or quadratic
    (moment) integrand, done exactly by :func:`_band`."""
    active = [(k, h) for k, h in enumerate(cuts) if h > 0.0]
    area = mom = 0.0
    for k, h in active:
        a, b, c = sets[k]
        da, dm = _band(a, b - a, c, c - b, 0.0, h, lo, hi)
        area += da
        mom += dm
    for x, (i, hi_cut) in enumerate(active):
        floor = 0.0
        for j, hj in active[x + 1 :]:
            top = min(hi_cut, hj)
            _, bi, ci = sets[i]
            aj, bj, _ = sets[j]
            if top > floor and ci > aj:
                da, dm = _band(aj, bj - aj, ci, ci - bi, floor, top, lo, hi)
                area -= da
                mom -= dm
            floor = max(floor, hj)
            if floor >= hi_cut:
                break
    return mom, area


def _band(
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


# --- discretized centroid (scikit-fuzzy's arithmetic) ------------------------------------


class _SampledCentroid:
    """Centroid of the clipped, max-aggregated sets sampled on ``linspace(min, max, n)``,
    refined with each active set's cut points, as scikit-fuzzy computes it. The aggregate
    and its plain polyline sums are one numpy pass for all joints, plus a small correction
    per refined grid cell."""

    def __init__(self, out: OutputVariable) -> None:
        x = out.grid
        self._xl = x.tolist()
        mf = np.array([trimf(x, s) for s in out.sets])
        self._mfl = mf.tolist()
        n_points = mf.shape[1]
        # A sampled triangle is unimodal ((x - a)/(b - a) and (c - x)/(c - b) are monotone
        # under rounding too): the rising part ends at the first peak sample, the falling
        # part starts at the last one; level crossings are searched by bisection on each side.
        self._sides = []
        for row in mf:
            top = int(np.argmax(row))
            last_top = n_points - 1 - int(np.argmax(row[::-1]))
            rising, falling = row[: top + 1].tolist(), row[last_top:][::-1].tolist()
            self._sides.append((rising, top, falling, last_top))
        # Layers: at each grid point the sets with nonzero membership, padded with (set 0, 0).
        nonzero = mf > 0.0
        depth = max(1, int(nonzero.sum(axis=0).max()))
        term_layers = np.zeros((depth, n_points), dtype=np.intp)
        value_layers = np.zeros((depth, n_points))
        for j in range(n_points):
            for layer, k in enumerate(np.nonzero(nonzero[:, j])[0]):
                term_layers[layer, j] = k
                value_layers[layer, j] = mf[k, j]
        self._gather = [(term_layers[layer], value_layers[layer]) for layer in range(depth)]
        self._cell_terms = [
            tuple(sorted(set(np.nonzero(nonzero[:, j] | nonzero[:, j + 1])[0].tolist())))
            for j in range(n_points - 1)
        ]
        dx = np.diff(x)
        w_num = np.zeros(n_points)
        w_den = np.zeros(n_points)
        # segment (x1, x2, y1, y2): moment*area = dx^2/3 (y2 + y1/2) + x1 dx (y1 + y2)/2
        w_num[:-1] += dx * dx / 6.0 + x[:-1] * dx / 2.0
        w_num[1:] += dx * dx / 3.0 + x[:-1] * dx / 2.0
        w_den[:-1] += dx / 2.0
        w_den[1:] += dx / 2.0
        self._w = np.stack([w_num, w_den], axis=1)

    def moments(self, cuts: list[list[float]]) -> list[tuple[float, float]]:
        """(moment, area) per joint of the sampled aggregate for each joint's activations."""
        c = np.array(cuts)
        y = None
        for gather, values in self._gather:
            layer = np.minimum(c[:, gather], values)
            y = layer if y is None else np.maximum(y, layer, out=y)
        sums = (y @ self._w).tolist()
        out = []
        for j, joint_cuts in enumerate(cuts):
            num, den = sums[j]
            cells = self._refinement(joint_cuts)
            if cells:
                yj = y[j]
                for cell, points in cells.items():
                    dn, dd = self._cell_correction(cell, points, joint_cuts, yj)
                    num += dn
                    den += dd
            out.append((num, den))
        return out

    def _refinement(self, cuts: list[float]) -> dict[int, list[float]]:
        """Points strictly inside grid cells where an active set's membership equals its cut,
        grouped by cell index (points that fall on grid points change nothing)."""
        x = self._xl
        cells: dict[int, list[float]] = {}
        for k, c in enumerate(cuts):
            if c <= 0.0:
                continue
            rise, top, fall_rev, last_top = self._sides[k]
            mf = self._mfl[k]
            i = bisect.bisect_left(rise, c)  # first index with mf >= c: crossing in cell i - 1
            if 0 < i <= top:
                p = x[i - 1] + (c - mf[i - 1]) * (x[i] - x[i - 1]) / (mf[i] - mf[i - 1])
                if x[i - 1] < p < x[i]:
                    cells.setdefault(i - 1, []).append(p)
            r = bisect.bisect_left(fall_rev, c)
            j = len(mf) - 1 - r  # last index with mf >= c: crossing in cell j
            if r > 0 and j >= last_top:
                p = x[j] + (c - mf[j]) * (x[j + 1] - x[j]) / (mf[j + 1] - mf[j])
                if x[j] < p < x[j + 1]:
                    cells.setdefault(j, []).append(p)
        return cells

    def _cell_correction(
        self, cell: int, points: list[float], cuts: list[float], y: np.ndarray
    ) -> tuple[float, float]:
        """(numerator, denominator) change when cell [x_i, x_i+1] is split at ``points``."""
        x = self._xl
        x1, x2 = x[cell], x[cell + 1]
        y1, y2 = float(y[cell]), float(y[cell + 1])
        inner = sorted(set(points)) if len(points) > 1 else points
        terms = [k for k in self._cell_terms[cell] if cuts[k] > 0.0]
        xs = [x1, *inner, x2]
        ys = [y1]
        for p in inner:
            best = 0.0
            for k in terms:
                c = cuts[k]
                f1, f2 = self._mfl[k][cell], self._mfl[k][cell + 1]
                mu = (f2 - f1) / (x2 - x1) * (p - x1) + f1  # numpy.interp's arithmetic
                v = c if c < mu else mu
                if v > best:
                    best = v
            ys.append(best)
        ys.append(y2)
        num = den = 0.0
        for a, b, ya, yb in zip(xs[:-1], xs[1:], ys[:-1], ys[1:], strict=True):
            num += _segment_moment(a, b, ya, yb)
            den += 0.5 * (b - a) * (ya + yb)
        return (
            num - _segment_moment(x1, x2, y1, y2),
            den - 0.5 * (x2 - x1) * (y1 + y2),
        )


class _InputLookup:
    """Sparse fuzzification: the sets that can be nonzero between consecutive vertices."""

    def __init__(self, variable: InputVariable) -> None:
        self.lo, self.hi = variable.universe
        self.sets = variable.sets
        vertices = sorted({v for s in variable.sets for v in s} | {self.lo, self.hi})
        self.vertices = vertices
        self.candidates = []
        for i in range(len(vertices) + 1):
            left = vertices[i - 1] if i > 0 else -math.inf
            right = vertices[i] if i < len(vertices) else math.inf
            self.candidates.append(
                tuple(k for k, (a, b, c) in enumerate(variable.sets) if a <= right and c >= left)
            )

    def memberships(self, x: float) -> list[tuple[int, float]]:
        """Nonzero memberships ``[(set index, degree), ...]`` of ``x`` (clipped to the universe)."""
        x = self.lo if x < self.lo else (self.hi if x > self.hi else x)
        out = []
        sets = self.sets
        for k in self.candidates[bisect.bisect_right(self.vertices, x)]:
            mu = _tri(x, sets[k])
            if mu > 0.0:
                out.append((k, mu))
        return out


def _segment_moment(x1: float, x2: float, y1: float, y2: float) -> float:
    dx = x2 - x1
    return dx * dx / 3.0 * (y2 + 0.5 * y1) + x1 * dx * 0.5 * (y1 + y2)
