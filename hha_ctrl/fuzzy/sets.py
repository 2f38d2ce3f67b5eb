"""The fuzzy sets: triangles, the input and output variables, the paper's input sets
(Fig. 5a, b) and rule table (Table 1).

A triangle is ``(left, peak, right)``; its membership is ``(x - left)/(peak - left)`` on
the rising side, ``(right - x)/(right - peak)`` on the falling side, 1 at the peak and 0
elsewhere (:func:`membership`; :func:`trimf` is the same on a sampled universe, with
scikit-fuzzy's arithmetic). The variables validate their sets when built: every point of
a universe belongs to some set, so some rule always fires.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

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
        if max(membership(x, s) for s in sets) <= 0.0:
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
            mu = membership(x, s)
            if mu > 0.0:
                out.append((k, mu))
        return out


def membership(x: float, abc: Triangle) -> float:
    """Membership (0..1) of ``x`` in the triangle ``abc`` = (left, peak, right)."""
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
