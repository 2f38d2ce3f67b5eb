"""The discretized centroid: scikit-fuzzy's arithmetic on the sampled universe.

``FuzzySchedulerConfig.defuzzification == "discretized"`` emulates scikit-fuzzy's
``ControlSystemSimulation`` with centroid defuzzification on ``linspace(min, max, n)``:
the sampled sets (:func:`hha_ctrl.fuzzy.sets.trimf`) are clipped and max-aggregated, the
universe is refined with the points where each set's interpolated membership equals its
activation, and the centroid of that polyline is summed segment by segment
(:class:`SampledCentroid`). Output sets with activation 0 would add their zero-level
crossings, which lie on grid points (up to one ulp): they are skipped, a difference below
1e-15 relative. The independent reference, scikit-fuzzy itself, is
:mod:`hha_ctrl.fuzzy_reference`.
"""

from __future__ import annotations

import bisect

import numpy as np

from hha_ctrl.fuzzy.sets import OutputVariable, trimf


class SampledCentroid:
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
            num += segment_moment(a, b, ya, yb)
            den += 0.5 * (b - a) * (ya + yb)
        return (
            num - segment_moment(x1, x2, y1, y2),
            den - 0.5 * (x2 - x1) * (y1 + y2),
        )


def segment_moment(x1: float, x2: float, y1: float, y2: float) -> float:
    """First moment (m^2/s^4) of the segment from (x1, y1) to (x2, y2), x in m/s^2, y in 1,
    in scikit-fuzzy's association."""
    dx = x2 - x1
    return dx * dx / 3.0 * (y2 + 0.5 * y1) + x1 * dx * 0.5 * (y1 + y2)
