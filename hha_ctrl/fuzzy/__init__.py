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
   ways (:attr:`FuzzySchedulerConfig.defuzzification`): ``"exact"`` (default), the
   centroid of the continuous aggregate in closed form (:mod:`.exact`), or
   ``"discretized"``, scikit-fuzzy's arithmetic on the sampled universe (:mod:`.sampled`).

Membership functions and the rule table are data (:class:`FuzzySchedulerConfig`).
Defaults: the input sets of Fig. 5(a), (b) and the FAM of Table 1 as decoded in the
project's reading notes. The output sets of Fig. 5(c) are a *reading* of its scrambled
numbers (:mod:`.readings`); the default preset is the one that holds the most of the
paper's claims on the claims scorecard (``hha claims``). Every output set lies on
lambda > 0, so lambda > 0 always (the Lyapunov argument of Section 3.3 needs it).

The modules, lowest first (each imports only those before it):

* :mod:`.sets`: triangles, :class:`InputVariable`, :class:`OutputVariable`, the paper's
  input sets and rule table;
* :mod:`.readings`: the readings of Fig. 5(c), the set shapes, presets and defaults;
* :mod:`.exact`: the exact centroids (partition and translate closed forms, layer cake);
* :mod:`.sampled`: the discretized centroid (scikit-fuzzy's arithmetic);
* :mod:`.hot_path`: the exact mode's hot path as a frozen table (:class:`HotPathTable`);
* :mod:`.compiled`: its C binding, which core computes it (Python or ``hha_ctrl/c``);
* :mod:`.scheduler`: :class:`FuzzySchedulerConfig` and :class:`FuzzyScheduler`.

Every name below is importable from ``hha_ctrl.fuzzy``.
"""

from hha_ctrl.fuzzy.compiled import compiled_lambdas, fuzzy_spec
from hha_ctrl.fuzzy.exact import (
    ClosedForm,
    PartitionCentroid,
    TranslateCentroid,
    closed_form,
    layer_cake_moments,
)
from hha_ctrl.fuzzy.hot_path import HotPathTable, InputGrid
from hha_ctrl.fuzzy.readings import (
    DEFAULT_OUTPUT_PEAKS,
    DEFAULT_READING,
    DEFAULT_SHAPE,
    READINGS,
    SHAPES,
    Reading,
    default_output,
    equal_sets,
    neighbour_sets,
    output_sets,
    parse_preset,
    reading_names,
    reading_output,
)
from hha_ctrl.fuzzy.sampled import SampledCentroid
from hha_ctrl.fuzzy.scheduler import DEFUZZIFICATIONS, FuzzyScheduler, FuzzySchedulerConfig
from hha_ctrl.fuzzy.sets import (
    INPUT_LABELS,
    OUTPUT_LABELS,
    PAPER_RULE_TABLE,
    InputVariable,
    OutputVariable,
    Triangle,
    membership,
    paper_error_input,
    paper_rate_input,
    partition_triangles,
    trimf,
    uncovered_point,
)

__all__ = [
    "DEFAULT_OUTPUT_PEAKS",
    "DEFAULT_READING",
    "DEFAULT_SHAPE",
    "DEFUZZIFICATIONS",
    "INPUT_LABELS",
    "OUTPUT_LABELS",
    "PAPER_RULE_TABLE",
    "READINGS",
    "SHAPES",
    "ClosedForm",
    "FuzzyScheduler",
    "FuzzySchedulerConfig",
    "HotPathTable",
    "InputGrid",
    "InputVariable",
    "OutputVariable",
    "PartitionCentroid",
    "Reading",
    "SampledCentroid",
    "TranslateCentroid",
    "Triangle",
    "closed_form",
    "compiled_lambdas",
    "default_output",
    "equal_sets",
    "fuzzy_spec",
    "layer_cake_moments",
    "membership",
    "neighbour_sets",
    "output_sets",
    "paper_error_input",
    "paper_rate_input",
    "parse_preset",
    "partition_triangles",
    "reading_names",
    "reading_output",
    "trimf",
    "uncovered_point",
]
