"""The exact mode's hot path and its table: uniform input partitions, a closed-form output
centroid, fuzzification by index arithmetic (the Python reference :meth:`HotPathTable.joint`;
its C twin ``hha_ctrl/c/hha_fuzzy.c`` is bound by :mod:`hha_ctrl.fuzzy.compiled`).

Every preset has a hot path: the paper's inputs are uniform partitions (Fig. 5a, b) and
the output sets of every reading are a partition (``neighbour``) or translates of one
triangle (``equal``). x at u = (x - min) / step lies between the sets i = floor(u) and
i + 1 with degrees 1 - t and t, t = u - i, so exactly the 2 x 2 rules of one FAM block
fire, and the centroid needs only the sets that block names.

:class:`HotPathTable` is the whole hot path of one configuration as data, the same for
every joint: the two input grids (:class:`InputGrid`), the rule indices and the
closed-form centroid's table. The C binding (:func:`hha_ctrl.fuzzy.compiled.fuzzy_spec`)
copies it field by field into ``hha_fuzzy`` of ``hha_ctrl/c/hha_fuzzy.h``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from hha_ctrl.fuzzy.exact import ClosedForm
from hha_ctrl.fuzzy.sets import InputVariable


@dataclass(frozen=True)
class InputGrid:
    """A uniform partition of one input: evenly spaced peaks from :attr:`lo` to :attr:`hi`,
    feet at the neighbouring peaks, the outer two sets saturating (``hha_fuzzy_grid``).
    Unit u: m for e, m/s for e'."""

    lo: float
    """The universe's min and the first peak, u."""
    hi: float
    """The universe's max and the last peak, u."""
    inv_step: float
    """1 / the spacing of the peaks, 1/u."""
    last: int
    """The number of sets - 2: the last cell lies between the sets ``last`` and ``last + 1``."""

    @classmethod
    def of(cls, variable: InputVariable) -> InputGrid | None:
        """The grid of ``variable`` if its sets are evenly spaced peaks from min to max with
        feet at the neighbouring peaks (outer sets saturating, to 1e-12 of the universe),
        else None."""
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
        return cls(lo, hi, 1.0 / step, n - 2)

    def cell(self, x: float) -> tuple[int, float]:
        """(i, t): x (u, clipped to the universe) lies between the sets i and i + 1, at t
        (0..1; degrees 1 - t and t)."""
        lo, hi = self.lo, self.hi
        if x <= lo:
            return 0, 0.0
        if x >= hi:
            return self.last, 1.0
        u = (x - lo) * self.inv_step
        i = int(u)
        if i > self.last:
            return self.last, 1.0
        return i, u - i


@dataclass(frozen=True)
class HotPathTable:
    """The exact mode's hot path of one scheduler configuration (the same for the three
    joints): what ``hha_fuzzy`` of ``hha_ctrl/c/hha_fuzzy.h`` holds. Built by
    :meth:`build`; :meth:`joint` is the Python reference of one joint."""

    error: InputGrid
    """The grid of e, m."""
    rate: InputGrid
    """The grid of e', m/s."""
    rules: tuple[tuple[int, ...], ...]
    """``rules[rate set][error set]`` = index of the output set (the FAM, Table 1)."""
    centroid: ClosedForm
    """The closed-form centroid's table (m/s^2 and m^2/s^4, see its fields)."""
    n_terms: int
    """The number of output sets."""
    _blocks: tuple[tuple[tuple[int, int, int, int], ...], ...] = field(
        init=False, repr=False, compare=False
    )
    _ranges: tuple[tuple[tuple[int, int], ...], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        rules = self.rules
        blocks = tuple(
            tuple(
                (rules[j][i], rules[j][i + 1], rules[j + 1][i], rules[j + 1][i + 1])
                for i in range(self.error.last + 1)
            )
            for j in range(self.rate.last + 1)
        )
        object.__setattr__(self, "_blocks", blocks)
        ranges = tuple(tuple((min(b), max(b) + 1) for b in row) for row in blocks)
        object.__setattr__(self, "_ranges", ranges)

    @classmethod
    def build(
        cls, error: InputVariable, rate: InputVariable, rules: tuple[tuple[int, ...], ...],
        centroid: ClosedForm | None, n_terms: int,
    ) -> HotPathTable | None:  # fmt: skip
        """The hot path if both inputs are uniform partitions and the output has a closed
        form, else None."""
        error_grid, rate_grid = InputGrid.of(error), InputGrid.of(rate)
        if centroid is None or error_grid is None or rate_grid is None:
            return None
        return cls(error_grid, rate_grid, rules, centroid, n_terms)

    def joint(self, e: float, de: float) -> float:
        """lambda (m/s^2) of one joint from e (m) and e' (m/s)."""
        i, t = self.error.cell(e)
        j, v = self.rate.cell(de)
        k00, k01, k10, k11 = self._blocks[j][i]
        kmin, kmax = self._ranges[j][i]
        te, tr = 1.0 - t, 1.0 - v
        h = [0.0] * self.n_terms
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
        mom, area = self.centroid.block_moments(h, kmin, kmax)
        return mom / area

