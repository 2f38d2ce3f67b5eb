"""Fuzzy switching-gain scheduler (Table 1, Fig. 5): lambda_i = f(e_i, e_i') per joint.

Mamdani inference, exactly as scikit-fuzzy's ``ControlSystemSimulation`` computes it
(so a benchmark can compare the two to 1e-9 on the same discretized output universe):

1. Fuzzification: triangular input sets ``(left, peak, right)``; an input outside its
   universe is taken at the universe's edge (scikit-fuzzy's ``clip_to_bounds``), so the
   outer sets NB/PB saturate. Membership is ``(x - left)/(peak - left)`` on the rising
   side, ``(right - x)/(right - peak)`` on the falling side, 1 at the peak.
2. Rules: AND = min of the two antecedent memberships; a consequent's activation is the
   max over the rules that name it (accumulation max).
3. Implication = clipping: each output set's sampled membership ``mu_k(x_j)`` on the
   discretized output universe is cut at its activation ``c_k``; aggregation = max.
4. Defuzzification = centroid of the piecewise-linear aggregate. As scikit-fuzzy does,
   the universe is first refined with the points where each output set's (linearly
   interpolated) membership equals its activation, so the clipped plateaus are exact;
   the centroid of the resulting polyline is summed segment by segment.

Output sets with activation 0 would add their zero-level crossings, which lie on grid
points (up to one ulp): they are skipped, a difference below 1e-15 relative.

Membership functions and the rule table are data (:class:`FuzzySchedulerConfig`).
Defaults: the input sets of Fig. 5(a), (b) and the FAM of Table 1 as decoded in the
project's reading notes; the output peaks of Fig. 5(c) are a *reading* (its numbers are
scrambled in the paper's text): VVS..VVB at 2, 8, 14, 20, 30, 40, 50 (m/s^2), read from
the tick labels "0.2 0.8 1.4 2 3 4 5" in units of 10 -- M = 20 is about the conventional
SMC's gains (16..21), which Section 3.3 says the fuzzy gain moves "smaller or bigger"
than; Fig. 8 shows lambda_i within 0..60. The output universe is [0, 60] m/s^2 sampled
every 0.1. Every output set lies on lambda > 0, so lambda > 0 always (the Lyapunov
argument of Section 3.3 needs it).

Evaluation for three joints is one call of :meth:`FuzzyScheduler.evaluate`: the
fuzzification and rule firing are sparse pure Python (at most 2 x 2 rules fire per joint
with the default partitions); the aggregate and its centroid are one numpy pass for all
three joints plus a small correction per refined grid cell.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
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


def partition_triangles(peaks: Sequence[float]) -> tuple[Triangle, ...]:
    """Triangles with feet at the neighbouring peaks; the outer two saturate (shoulders)."""
    p = [float(x) for x in peaks]
    return tuple(
        (p[max(i - 1, 0)], p[i], p[min(i + 1, len(p) - 1)]) for i in range(len(p))
    )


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
        # Every point of the universe must belong to some set, or a rule may never fire.
        for x in np.linspace(lo, hi, 1001):
            if max(_tri(float(x), s) for s in self.sets) <= 0.0:
                raise ValueError(
                    f"InputVariable: no set covers x = {x:.6g} of the universe {self.universe}"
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
    """The consequent lambda: a discretized universe and triangular sets on it."""

    universe: tuple[float, float, int]
    """(min, max, number of points) of the sampled output universe, m/s^2 (min >= 0)."""
    sets: tuple[Triangle, ...]
    """(left, peak, right) per set, m/s^2, in the order of the labels."""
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

    @property
    def grid(self) -> np.ndarray:
        """The sampled universe, m/s^2 (``numpy.linspace(min, max, n)``)."""
        lo, hi, n = self.universe
        return np.linspace(lo, hi, n)


def paper_error_input() -> InputVariable:
    """e_i on [-0.03, 0.03] m, NB..PB peaking at -0.03 .. 0.03 step 0.01 (Fig. 5a)."""
    peaks = (-0.03, -0.02, -0.01, 0.0, 0.01, 0.02, 0.03)
    return InputVariable(universe=(-0.03, 0.03), sets=partition_triangles(peaks))


def paper_rate_input() -> InputVariable:
    """e_i' on [-1.8, 1.8] m/s, NB..PB peaking at -1.8 .. 1.8 step 0.6 (Fig. 5b)."""
    peaks = (-1.8, -1.2, -0.6, 0.0, 0.6, 1.2, 1.8)
    return InputVariable(universe=(-1.8, 1.8), sets=partition_triangles(peaks))


#: Chosen output peaks VVS..VVB, m/s^2 (a reading of Fig. 5c, see the module docstring).
DEFAULT_OUTPUT_PEAKS: tuple[float, ...] = (2.0, 8.0, 14.0, 20.0, 30.0, 40.0, 50.0)


def default_output(
    peaks: Sequence[float] = DEFAULT_OUTPUT_PEAKS,
    universe: tuple[float, float, int] = (0.0, 60.0, 601),
) -> OutputVariable:
    """Output sets with feet at the neighbouring peaks; VVS's left foot and VVB's right foot
    at the universe's ends (symmetric end sets when the ends are one step away)."""
    p = [float(x) for x in peaks]
    lo, hi, _ = universe
    sets = tuple(
        (p[i - 1] if i > 0 else lo, p[i], p[i + 1] if i + 1 < len(p) else hi)
        for i in range(len(p))
    )
    return OutputVariable(universe=universe, sets=sets)


@dataclass(frozen=True)
class FuzzySchedulerConfig:
    """Membership functions and rules of the switching-gain scheduler."""

    error: InputVariable = field(default_factory=paper_error_input)
    """Antecedent e_i = qd_i - q_i, m."""
    rate: InputVariable = field(default_factory=paper_rate_input)
    """Antecedent e_i' = qd_i' - q_i', m/s."""
    output: OutputVariable = field(default_factory=default_output)
    """Consequent lambda_i, m/s^2."""
    rules: tuple[tuple[str, ...], ...] = PAPER_RULE_TABLE
    """FAM: ``rules[rate set][error set]`` = output label (rows e_i', columns e_i)."""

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


class FuzzyScheduler:
    """Evaluates lambda (m/s^2) for the three joints from e (m) and e' (m/s)."""

    def __init__(self, config: FuzzySchedulerConfig | None = None) -> None:
        self.config = config or FuzzySchedulerConfig()
        out = self.config.output
        x = out.grid
        self._xl = x.tolist()
        mf = np.array([trimf(x, s) for s in out.sets])
        self._mfl = mf.tolist()
        n_terms, n_points = mf.shape
        self._n_terms = n_terms
        idx = {label: k for k, label in enumerate(out.labels)}
        self._rule_index = tuple(tuple(idx[label] for label in row) for row in self.config.rules)
        self._error_lookup = _InputLookup(self.config.error)
        self._rate_lookup = _InputLookup(self.config.rate)
        # Unimodal sampled sets: the rising part ends at the first peak sample, the falling
        # part starts at the last one; level crossings are searched by bisection on each side.
        self._sides = []
        for k in range(n_terms):
            row = mf[k]
            top = int(np.argmax(row))
            last_top = n_points - 1 - int(np.argmax(row[::-1]))
            if np.any(np.diff(row[: top + 1]) < 0) or np.any(np.diff(row[last_top:]) > 0):
                raise ValueError(f"output set {out.labels[k]} is not unimodal on the universe")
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

    def activations(self, e: float, de: float) -> list[float]:
        """Activation (0..1) of each output set for one joint: e in m, de in m/s."""
        cuts = [0.0] * self._n_terms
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
        cuts = [self.activations(a, b) for a, b in zip(e, de, strict=True)]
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
            if den <= 0.0:
                raise ValueError(
                    f"fuzzy scheduler: no rule fired for e = {e[j]!r} m, e' = {de[j]!r} m/s"
                )
            out.append(num / den)
        return tuple(out)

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
