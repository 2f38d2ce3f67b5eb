"""The switching-gain scheduler: its configuration (:class:`FuzzySchedulerConfig`) and the
inference (:class:`FuzzyScheduler`), lambda_i = f(e_i, e_i') per joint.

Mamdani inference as scikit-fuzzy's ``ControlSystemSimulation`` does it: fuzzification of
e and e' (an input outside its universe is taken at the edge, so NB/PB saturate), AND =
min, a consequent's activation = the max over the rules that name it, implication =
clipping, aggregation = max, and the centroid of the aggregate, exact
(:mod:`hha_ctrl.fuzzy.exact`, through the hot path :mod:`hha_ctrl.fuzzy.hot_path` where
the sets allow it) or discretized (:mod:`hha_ctrl.fuzzy.sampled`).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from hha_ctrl.fuzzy.compiled import compiled_lambdas
from hha_ctrl.fuzzy.exact import ClosedForm, closed_form, layer_cake_moments
from hha_ctrl.fuzzy.hot_path import HotPathTable
from hha_ctrl.fuzzy.readings import DEFAULT_READING, DEFAULT_SHAPE, reading_output
from hha_ctrl.fuzzy.sampled import SampledCentroid
from hha_ctrl.fuzzy.sets import (
    PAPER_RULE_TABLE,
    InputVariable,
    OutputVariable,
    membership,
    paper_error_input,
    paper_rate_input,
)

#: Ways to compute the centroid (see the module docstring).
DEFUZZIFICATIONS: tuple[str, ...] = ("exact", "discretized")


@dataclass(frozen=True)
class FuzzySchedulerConfig:
    """Membership functions, rules and defuzzification of the switching-gain scheduler."""

    error: InputVariable = field(default_factory=paper_error_input)
    """Antecedent e_i = qd_i - q_i, m."""
    rate: InputVariable = field(default_factory=paper_rate_input)
    """Antecedent e_i' = qd_i' - q_i', m/s."""
    output: OutputVariable = field(default_factory=reading_output)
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
        cls,
        reading: str = DEFAULT_READING,
        shape: str = DEFAULT_SHAPE,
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
        self._sampled: SampledCentroid | None = None
        self.closed_form: ClosedForm | None = None
        """The exact mode's closed-form centroid (None: discretized, or the layer cake)."""
        self.hot_path: HotPathTable | None = None
        """The exact mode's hot path (None: the general path runs), :mod:`.hot_path`."""
        if cfg.defuzzification == "discretized":
            self._sampled = SampledCentroid(cfg.output)
        else:
            self.closed_form = closed_form(cfg.output)
            self.hot_path = HotPathTable.build(
                cfg.error, cfg.rate, self._rule_index, self.closed_form, len(cfg.output.sets)
            )
        self._compiled = compiled_lambdas(self.hot_path)
        self.core = "python" if self._compiled is None else "c"
        """``"c"`` (the C twin, :func:`.compiled.compiled_lambdas`) or ``"python"``: what
        computes lambda for three joints."""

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
        if self.hot_path is not None:
            return tuple(map(self.hot_path.joint, e, de))
        cuts = [self.activations(a, b) for a, b in zip(e, de, strict=True)]
        if self._sampled is not None:
            moments = self._sampled.moments(cuts)
        elif self.closed_form is not None:
            moments = [self.closed_form.moments(c) for c in cuts]
        else:
            sets, (lo, hi, _) = self.config.output.sets, self.config.output.universe
            moments = [layer_cake_moments(c, sets, lo, hi) for c in cuts]
        out = []
        for j, (num, den) in enumerate(moments):
            if den <= 0.0:
                raise ValueError(
                    f"fuzzy scheduler: no rule fired for e = {e[j]!r} m, e' = {de[j]!r} m/s"
                )
            out.append(num / den)
        return tuple(out)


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
            mu = membership(x, sets[k])
            if mu > 0.0:
                out.append((k, mu))
        return out
