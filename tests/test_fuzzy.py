"""Fuzzy switching-gain scheduler: Table 1, readings of Fig. 5(c), exact and discretized
centroids against hand arithmetic and against scikit-fuzzy; the paths the presets do not
take (layer cake, closed form without the hot path, the sampled centroid's refinement on
coarse universes), the validation rules at their boundaries and the exact text of every
refusal. References are computed here from the definitions (hand arithmetic, or
scikit-fuzzy's documented steps written out in plain Python), never by the code under
test."""

from __future__ import annotations

import dataclasses
import itertools
import math
import random
import re
import sys

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hha_ctrl.fuzzy import (
    DEFAULT_READING,
    DEFAULT_SHAPE,
    PAPER_RULE_TABLE,
    SHAPES,
    FuzzyScheduler,
    FuzzySchedulerConfig,
    InputGrid,
    InputVariable,
    OutputVariable,
    PartitionCentroid,
    TranslateCentroid,
    default_output,
    layer_cake_moments,
    parse_preset,
    partition_triangles,
    reading_names,
    reading_output,
    trimf,
)
from hha_ctrl.fuzzy import scheduler as scheduler_module
from hha_ctrl.fuzzy_reference import ERROR_SETS, RATE_SETS, table_1

PRESETS = [(r, s) for r in reading_names() for s in SHAPES]
MODES = ("exact", "discretized")


def _sim(reading: str, shape: str, points: str, _cache: dict = {}):  # noqa: B006
    """scikit-fuzzy reference of a preset on its own universe or on the fine one (cached)."""
    key = (reading, shape, points)
    if key not in _cache:
        from hha_ctrl.fuzzy_reference import fine_points, skfuzzy_simulation

        cfg = FuzzySchedulerConfig.from_reading(reading, shape)
        _cache[key] = skfuzzy_simulation(cfg, fine_points(cfg) if points == "fine" else None)
    return _cache[key]


def _skfuzzy(reading: str, shape: str, points: str, e: float, de: float) -> float:
    from hha_ctrl.fuzzy_reference import skfuzzy_evaluate

    return skfuzzy_evaluate(_sim(reading, shape, points), e, de)


# --- Table 1 and the input sets, against the independently typed reference ---------------


def test_all_49_cells_match_the_typed_table_1():
    from hha_ctrl.fuzzy_reference import table_1

    cfg = FuzzySchedulerConfig()
    typed = table_1()
    assert len(typed) == 49
    for i, rate_label in enumerate(cfg.rate.labels):
        for j, error_label in enumerate(cfg.error.labels):
            assert cfg.rules[i][j] == typed[(rate_label, error_label)], (rate_label, error_label)


def test_input_sets_match_the_typed_fig_5ab():
    from hha_ctrl.fuzzy_reference import ERROR_SETS, ERROR_UNIVERSE, RATE_SETS, RATE_UNIVERSE

    cfg = FuzzySchedulerConfig()
    for variable, typed, universe in ((cfg.error, ERROR_SETS, ERROR_UNIVERSE),
                                      (cfg.rate, RATE_SETS, RATE_UNIVERSE)):  # fmt: skip
        assert variable.universe == pytest.approx(universe)
        assert variable.labels == tuple(typed)
        for got, want in zip(variable.sets, typed.values(), strict=True):
            assert got == pytest.approx(want, abs=1e-15)


# --- hand-computed point ------------------------------------------------------------------


@pytest.mark.parametrize("mode", MODES)
def test_hand_computed_point_tens_reading(mode):
    # e = 0.004 m: ZO (peak 0) and PS (peak 0.01): mu_ZO = (0.01 - 0.004)/0.01 = 0.6,
    #   mu_PS = 0.4.  e' = -0.78 m/s: NM (-1.2) and NS (-0.6): mu_NS = (-0.78 + 1.2)/0.6 = 0.7,
    #   mu_NM = 0.3.  Table 1 (row e', column e): (NM, ZO) -> VS, (NM, PS) -> S,
    #   (NS, ZO) -> S, (NS, PS) -> M. Firing (min): VS 0.3; S max(0.3, 0.6) = 0.6; M 0.4.
    sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading("tens", "neighbour", mode))
    cuts = sched.activations(0.004, -0.78)
    assert cuts == pytest.approx([0.0, 0.3, 0.6, 0.4, 0.0, 0.0, 0.0], abs=1e-12)
    # tens/neighbour: VS (2, 8, 14), S (8, 14, 20), M (14, 20, 30). The aggregate:
    #   VS rises (x-2)/6 to its cut 0.3 at x = 3.8, plateau 0.3 until S rising (x-8)/6
    #   passes 0.3 at x = 9.8, S reaches its cut 0.6 at x = 11.6, plateau until S falling
    #   (20-x)/6 leaves 0.6 at x = 16.4, falls to M's cut 0.4 at x = 17.6, M's plateau 0.4
    #   until M falling (30-x)/10 leaves it at x = 26, zero at x = 30.
    vertices = [(2, 0), (3.8, 0.3), (9.8, 0.3), (11.6, 0.6), (16.4, 0.6), (17.6, 0.4),
                (26, 0.4), (30, 0)]  # fmt: skip
    area = moment = 0.0
    for (x1, y1), (x2, y2) in itertools.pairwise(vertices):
        area += (x2 - x1) * (y1 + y2) / 2  # trapezoid
        moment += (x2 - x1) / 6 * (x1 * (2 * y1 + y2) + x2 * (y1 + 2 * y2))
    # area = 0.27 + 1.8 + 0.81 + 2.88 + 0.6 + 3.36 + 0.8 = 10.52
    # moment = 0.864 + 12.24 + 8.748 + 40.32 + 10.176 + 73.248 + 65.6/3 = 167.4626667
    assert area == pytest.approx(10.52, abs=1e-12)
    assert moment == pytest.approx(167.462666666667, abs=1e-9)
    lam = moment / area  # 15.918504...
    # every vertex is a sample of the 601-point universe: the discretized mode is exact here
    assert sched.evaluate((0.004,), (-0.78,))[0] == pytest.approx(lam, rel=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_known_points(mode):
    sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading("tens", "neighbour", mode))
    # e = 0, e' = 0: only rule (ZO, ZO) -> M fires fully: centroid of M (14, 20, 30)
    assert sched.evaluate((0.0,) * 3, (0.0,) * 3)[0] == pytest.approx((14 + 20 + 30) / 3)
    # far and slow: (PB, ZO) -> VVB (40, 50, 60); near and fast: (ZO, PB) -> VVS (0, 2, 8)
    assert sched.evaluate((0.03,) * 3, (0.0,) * 3)[0] == pytest.approx(50.0)
    assert sched.evaluate((0.0,) * 3, (1.8,) * 3)[0] == pytest.approx((0 + 2 + 8) / 3)


@pytest.mark.parametrize("mode", MODES)
@settings(max_examples=100, deadline=None)
@given(st.floats(-0.05, 0.05), st.floats(-3, 3))
def test_symmetric_positive_and_saturates(mode, e, de):
    sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading("tens", "neighbour", mode))
    lam = sched.evaluate((e, -e, e), (de, de, -de))
    assert lam[0] == pytest.approx(lam[1], abs=1e-9)
    assert lam[0] == pytest.approx(lam[2], abs=1e-9)
    assert 0 < lam[0] < 60
    clipped = sched.evaluate((max(-0.03, min(0.03, e)),), (max(-1.8, min(1.8, de)),))[0]
    assert lam[0] == pytest.approx(clipped, abs=1e-12)


# --- readings of Fig. 5(c) ----------------------------------------------------------------


def test_reading_sets_as_derived():
    assert reading_output("tens", "neighbour").sets == (
        (0, 2, 8), (2, 8, 14), (8, 14, 20), (14, 20, 30), (20, 30, 40), (30, 40, 50), (40, 50, 60),
    )  # fmt: skip
    tens_peaks = (2, 8, 14, 20, 30, 40, 50)
    assert reading_output("tens", "equal").sets == tuple((p - 10, p, p + 10) for p in tens_peaks)
    assert reading_output("literal", "neighbour").universe == (0.0, 6.0, 601)
    assert reading_output("literal", "equal").sets[6] == (4.0, 5.0, 6.0)  # w = 1
    m2 = reading_output("split-m2", "neighbour")
    assert m2.sets[3] == (1.4, 2.0, 50.0) and m2.universe[:2] == (0.0, 80.0)
    assert reading_output("split-m2", "equal").sets[0] == pytest.approx((-47.8, 0.2, 48.2))
    m50 = reading_output("split-m50", "neighbour")
    assert m50.sets[2] == (0.8, 1.4, 50.0) and m50.sets[6] == (70.0, 80.0, 80.0)
    assert reading_output("split-m50", "equal").sets[3] == pytest.approx((1.4, 50.0, 98.6))


@pytest.mark.parametrize("mode", MODES)
def test_split_m2_medium_set_centroid_is_about_18(mode):
    # e = e' = 0 fires only M = (1.4, 2, 50): its centroid (1.4 + 2 + 50)/3 = 17.8
    sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading("split-m2", "neighbour", mode))
    assert sched.evaluate((0.0,), (0.0,))[0] == pytest.approx(17.8, rel=1e-9)


@pytest.mark.parametrize("mode", MODES)
def test_default_preset_is_split_m2_equal_and_its_centroid_at_the_surface(mode):
    """The default preset (chosen by the claims scorecard) is split-m2 with equal sets.
    At e = e' = 0 only (ZO, ZO) -> M fires: M = (2 - 48, 2, 2 + 48) cut at lambda = 0, so
    48 area = int_0^2 (x + 46) dx + int_2^50 (50 - x) dx = 94 + 1152 and
    48 moment = int_0^2 x (x + 46) dx + int_2^50 x (50 - x) dx = 8/3 + 92 + 20736."""
    assert (DEFAULT_READING, DEFAULT_SHAPE) == ("split-m2", "equal")
    cfg = FuzzySchedulerConfig(defuzzification=mode)
    assert cfg.output == reading_output("split-m2", "equal")
    assert cfg.output.sets[3] == pytest.approx((-46.0, 2.0, 50.0))
    lam = FuzzyScheduler(cfg).evaluate((0.0,), (0.0,))[0]
    assert lam == pytest.approx((8 / 3 + 92 + 20736) / (94 + 1152), rel=1e-9)  # 16.718


def test_bad_readings_and_sets_give_one_line_errors():
    cases = [
        (lambda: FuzzySchedulerConfig.from_reading("tenths"),
         "unknown fuzzy reading 'tenths'; allowed: tens, literal, split-m2, split-m50"),
        (lambda: FuzzySchedulerConfig.from_reading("tens", "round"),
         "unknown fuzzy set shape 'round'; allowed: neighbour, equal"),
        (lambda: FuzzySchedulerConfig(defuzzification="mom"),
         "must be one of exact, discretized, got 'mom'"),
        (lambda: OutputVariable((0.0, 60.0, 601), ((0, 2, 8), (2, 8, 14), (8, 14, 20),
                                                   (14, 20, 25), (30, 35, 40), (35, 40, 50),
                                                   (40, 50, 60))),
         "no set covers lambda = 25"),
        (lambda: InputVariable((-1.0, 1.0), ((-1, -1, -0.5), (-0.5, 0, 0.5), (0.6, 1, 1),
                                             (0.6, 1, 1), (0.6, 1, 1), (0.6, 1, 1), (0.6, 1, 1))),
         "no set covers x = -0.5"),
        (lambda: FuzzySchedulerConfig(rules=(("XL",) * 7,) * 7), "unknown output set 'XL'"),
        (lambda: default_output(peaks=(0.0, 8, 14, 20, 30, 40, 50)), "peak must be > 0"),
    ]  # fmt: skip
    for make, message in cases:
        with pytest.raises(ValueError) as info:
            make()
        assert message in str(info.value)
        assert "\n" not in str(info.value)


def test_exact_mode_needs_ordered_sets():
    sets = ((0, 2, 8), (2, 8, 14), (8, 14, 20), (14, 20, 30), (20, 30, 40), (40, 50, 60),
            (30, 40, 50))  # fmt: skip
    unordered = OutputVariable((0.0, 60.0, 601), sets)
    with pytest.raises(ValueError, match="use 'discretized'"):
        FuzzySchedulerConfig(output=unordered)
    FuzzySchedulerConfig(output=unordered, defuzzification="discretized")


# --- against scikit-fuzzy -----------------------------------------------------------------

# Every preset is a parameter (not a drawn value), so each one is checked on every run.
_inputs = (st.floats(-0.04, 0.04), st.floats(-2.2, 2.2))


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # scikit-fuzzy's own np.maximum call
@pytest.mark.parametrize("preset", PRESETS, ids="/".join)
@settings(max_examples=15, deadline=None)
@given(*_inputs)
@example(e=0.0, de=1.2)  # split-m50/neighbour: a small centroid on a wide universe
def test_discretized_mode_matches_scikit_fuzzy_on_its_universe(preset, e, de):
    """Same samples (601 or 801 points), same arithmetic up to the order of the sums:
    scikit-fuzzy sums the polyline in another order, so the two differ by the round-off of
    a sum of n terms of size up to the universe's end, n eps hi (1.1e-11 m/s^2 for 601
    points on [0, 80]), on top of 1e-12 relative. Measured: <= 2e-13 relative, and 1.5e-12
    m/s^2 absolute at the example (lambda = 0.8 on split-m50)."""
    cfg = FuzzySchedulerConfig.from_reading(*preset, defuzzification="discretized")
    ours = FuzzyScheduler(cfg).evaluate((e,), (de,))[0]
    _, hi, n = cfg.output.universe
    round_off = n * sys.float_info.epsilon * hi
    assert ours == pytest.approx(_skfuzzy(*preset, "own", e, de), rel=1e-12, abs=round_off)


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
@pytest.mark.parametrize("preset", PRESETS, ids="/".join)
@settings(max_examples=8, deadline=None)
@given(*_inputs)
def test_exact_mode_matches_scikit_fuzzy_on_the_fine_universe(preset, e, de):
    """Fine universe (:func:`fine_points`): the sampled centroid's error is below 1e-6
    relative there (README, "Exact centroid")."""
    ours = FuzzyScheduler(FuzzySchedulerConfig.from_reading(*preset)).evaluate((e,), (de,))[0]
    assert ours == pytest.approx(_skfuzzy(*preset, "fine", e, de), rel=1e-6)


@pytest.mark.parametrize("preset", PRESETS, ids="/".join)
@settings(max_examples=150, deadline=None)
@given(*_inputs)
@example(e=0.004, de=-0.78)  # three sets fire; the crossings of both "edge meets top" kinds
@example(e=0.03, de=0.0)  # one set, the last one, cut by the universe's end
@example(e=1e-14, de=1.78125)  # split-m50/neighbour: lambda = 0.37, round-off 1e-12 m/s^2
def test_closed_form_centroid_equals_the_layer_cake(preset, e, de):
    """Every preset takes a closed-form hot path (the neighbour shapes the partition's, the
    equal shapes the translates' upper envelope); both agree with the general layer-cake
    formula, which integrates over the levels instead of along lambda. Tolerance 1e-12
    relative plus 1e-13 of the universe's end: the partition's sums subtract overlaps of
    size up to the universe's end, so a small lambda on a wide universe (lambda = 0.37 on
    split-m50/neighbour's [0, 80]) keeps about 1e-12 m/s^2 of round-off."""
    cfg = FuzzySchedulerConfig.from_reading(*preset)
    sched = FuzzyScheduler(cfg)
    assert sched.hot_path is not None, "no hot path for this preset"
    lo, hi, _ = cfg.output.universe
    moment, area = layer_cake_moments(sched.activations(e, de), cfg.output.sets, lo, hi)
    lam = sched.evaluate((e,), (de,))[0]
    assert lam == pytest.approx(moment / area, rel=1e-12, abs=1e-13 * hi)


def _assert_moments_are_the_layer_cake(centroid, output, cuts: list[float]) -> None:
    """``centroid.build(output).moments(cuts)`` (any cuts; all zero become one 1/2) equal
    the layer-cake formula's: the area and the centroid within 1e-12 relative."""
    lo, hi, _ = output.universe
    if max(cuts) == 0.0:
        cuts[3] = 0.5
    moment, area = centroid.build(output).moments(cuts)
    ref_moment, ref_area = layer_cake_moments(cuts, output.sets, lo, hi)
    assert area == pytest.approx(ref_area, rel=1e-12, abs=1e-300)
    assert moment / area == pytest.approx(ref_moment / ref_area, rel=1e-12)


@pytest.mark.parametrize("reading", reading_names())
@settings(max_examples=300, deadline=None)
@given(st.lists(st.just(0.0) | st.floats(1e-12, 1.0), min_size=7, max_size=7))
def test_translate_moments_equal_the_layer_cake_for_any_cuts(reading, cuts):
    """Any activations (up to all seven sets, several above 1/2, so also the crossing of two
    edges below both cuts, which one 2 x 2 block of rules hardly ever gives): the upper
    envelope of the equal shapes equals the layer-cake formula."""
    _assert_moments_are_the_layer_cake(TranslateCentroid, reading_output(reading, "equal"), cuts)


_widths = st.floats(0.05, 20.0)


@settings(max_examples=400, deadline=None)
@given(
    st.lists(st.floats(0.0, 100.0), min_size=1, max_size=7, unique=True),
    _widths,
    _widths,
    st.floats(-30.0, 60.0),
    st.floats(10.0, 60.0),
    st.randoms(),
)
def test_translate_moments_for_any_geometry(peaks, wl, wr, lo, span, rng):
    """Translates of any triangle (asymmetric, gaps between the tents, tops beyond the
    universe's ends) and any cuts: the same as the layer cake whenever the aggregate has an
    area on the universe."""
    peaks = sorted(peaks)
    hi = lo + span
    sets = [(p - wl, p, p + wr) for p in peaks]
    cuts = [rng.choice((0.0, rng.uniform(1e-9, 1.0), 1.0)) for _ in peaks]
    ref_moment, ref_area = layer_cake_moments(cuts, sets, lo, hi)
    moment, area = TranslateCentroid(peaks, wl, wr, lo, hi).moments(cuts)
    scale = (wl + wr) * span  # the largest area possible
    assert area == pytest.approx(ref_area, rel=1e-12, abs=1e-13 * scale)
    if ref_area > 1e-9 * scale:
        assert moment / area == pytest.approx(ref_moment / ref_area, rel=1e-12)


@pytest.mark.parametrize("mode", MODES)
def test_hand_computed_point_tens_equal(mode):
    """tens/equal (half-width 10) at the hand-computed point's activations VS 0.3, S 0.6,
    M 0.4: VS (-2, 8, 18) is 0.2 at the universe's start 0 and reaches its cut at 1;
    S (4, 14, 24) rises through 0.3 at 14 - 10 (1 - 0.3) = 7 (VS is still at its cut),
    reaches 0.6 at 10, leaves it at 18 and falls to M's cut 0.4 at 14 + 10 * 0.6 = 20;
    M (10, 20, 30) stays at 0.4 until 26 and is 0 at 30."""
    sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading("tens", "equal", mode))
    assert sched.activations(0.004, -0.78) == pytest.approx([0, 0.3, 0.6, 0.4, 0, 0, 0])
    vertices = [(0, 0.2), (1, 0.3), (7, 0.3), (10, 0.6), (18, 0.6), (20, 0.4), (26, 0.4),
                (30, 0)]  # fmt: skip
    area = moment = 0.0
    for (x1, y1), (x2, y2) in itertools.pairwise(vertices):
        area += (x2 - x1) * (y1 + y2) / 2
        moment += (x2 - x1) / 6 * (x1 * (2 * y1 + y2) + x2 * (y1 + 2 * y2))
    # area = 0.25 + 1.8 + 1.35 + 4.8 + 1.0 + 2.4 + 0.8
    assert area == pytest.approx(12.4, abs=1e-12)
    # every vertex is a sample of the 601-point universe: the discretized mode is exact here
    assert sched.evaluate((0.004,), (-0.78,))[0] == pytest.approx(moment / area, rel=1e-12)


@settings(max_examples=300, deadline=None)
@given(
    st.sampled_from(reading_names()),
    st.lists(st.just(0.0) | st.floats(1e-12, 1.0), min_size=7, max_size=7),
)
def test_partition_moments_equal_the_layer_cake_for_any_cuts(reading, cuts):
    """Any activations (also two neighbours above 1/2, which the paper's inputs never give):
    the partition's closed form equals the layer-cake formula. (Activations are 0 or at
    least about 1e-16, the membership one ulp from a foot; subnormal ones would cost the
    layer cake its relative precision.)"""
    _assert_moments_are_the_layer_cake(
        PartitionCentroid, reading_output(reading, "neighbour"), cuts
    )


def test_discretization_error_is_second_order():
    """Why the fine universe is fine: halving the sample spacing divides the sampled
    centroid's worst error (split-m2, narrow sets) by about 4."""
    cfg = FuzzySchedulerConfig.from_reading("split-m2", "neighbour")
    exact = FuzzyScheduler(cfg)
    rng = random.Random(7)
    points = [(rng.uniform(-0.03, 0.03), rng.uniform(-1.8, 1.8)) for _ in range(40)]
    worst = []
    for n in (20001, 40001):
        out = dataclasses.replace(cfg.output, universe=(0.0, 80.0, n))
        sampled_cfg = dataclasses.replace(cfg, output=out, defuzzification="discretized")
        sampled = FuzzyScheduler(sampled_cfg)
        worst.append(max(abs(sampled.evaluate((e,), (d,))[0] / exact.evaluate((e,), (d,))[0] - 1)
                         for e, d in points))  # fmt: skip
    assert 2.5 < worst[0] / worst[1] < 6.0, worst
    assert math.isfinite(worst[1]) and worst[1] > 0


# --- paths the presets do not take, validation, refusals ---------------------------------


def _raises(message: str):
    """pytest.raises(ValueError) for exactly this message (the whole text)."""
    return pytest.raises(ValueError, match="^" + re.escape(message) + "$")


def _mu(x: float, abc: tuple[float, float, float]) -> float:
    """Triangular membership written another way than the library's case split: the
    smaller of the rising and the falling ramp (a vertical side counts as 1), 0 off the
    feet."""
    a, b, c = abc
    if not a <= x <= c:
        return 0.0
    rise = (x - a) / (b - a) if b > a else 1.0
    fall = (c - x) / (c - b) if c > b else 1.0
    return min(rise, fall)


def _polyline_centroid(vertices: list[tuple[float, float]]) -> tuple[float, float]:
    """(moment, area) of the piecewise-linear function through ``vertices``."""
    area = moment = 0.0
    for (x1, y1), (x2, y2) in itertools.pairwise(vertices):
        area += (x2 - x1) * (y1 + y2) / 2
        moment += (x2 - x1) / 6 * (x1 * (2 * y1 + y2) + x2 * (y1 + 2 * y2))
    return moment, area


TENS = ((0, 2, 8), (2, 8, 14), (8, 14, 20), (14, 20, 30), (20, 30, 40), (30, 40, 50),
        (40, 50, 60))  # fmt: skip


# --- paths the presets do not take --------------------------------------------------------


@pytest.mark.parametrize("mode", ("exact", "discretized"))
def test_ordered_sets_that_are_neither_partition_nor_translates(mode):
    """tens/neighbour with M narrowed to (14, 20, 26): ordered, but not a partition (M's right
    foot is not B's peak 30) nor translates, so the exact mode takes the layer cake. At the
    hand point the aggregate is VS's rise (x - 2)/6 to 0.3 at 3.8, 0.3 until S's rise
    (x - 8)/6 passes it at 9.8, S's cut 0.6 from 11.6 until S's fall (20 - x)/6 leaves it
    at 16.4, down to M's cut 0.4 at 17.6, M's top until M's fall (26 - x)/6 leaves it at
    23.6, and 0 at 26 (every vertex a sample: the discretized mode is exact too)."""
    sets = (*TENS[:3], (14, 20, 26), *TENS[4:])
    cfg = FuzzySchedulerConfig(output=OutputVariable((0.0, 60.0, 601), sets),
                               defuzzification=mode)  # fmt: skip
    sched = FuzzyScheduler(cfg)
    assert sched.hot_path is None and sched.closed_form is None
    moment, area = _polyline_centroid([(2, 0), (3.8, 0.3), (9.8, 0.3), (11.6, 0.6), (16.4, 0.6),
                                       (17.6, 0.4), (23.6, 0.4), (26, 0)])  # fmt: skip
    # area = 0.27 + 1.8 + 0.81 + 2.88 + 0.6 + 2.4 + 0.48 = 9.24
    assert area == pytest.approx(9.24, abs=1e-12)
    lam = sched.evaluate((0.004, 0.0, 0.03), (-0.78, 0.0, 0.0))
    # (ZO, ZO) -> M alone: centroid of (14, 20, 26) = 20; (PB, ZO) -> VVB (40, 50, 60): 50
    assert lam == pytest.approx((moment / area, 20.0, 50.0), rel=1e-12)


@pytest.mark.parametrize(
    ("changed", "e", "de", "vertices"),
    [  # VVS's right foot 9, not VS's peak 8: VVS 0.6 and VS 0.4 at e = 0.004, e' = 1.8
     ({0: (0, 2, 9)}, 0.004, 1.8, [(0, 0), (1.2, 0.6), (4.8, 0.6), (6.2, 0.4), (11.6, 0.4),
                                   (14, 0)]),
     # VVS's left foot -1 below the universe: at e = 0, e' = 1.8 only VVS, cut at 0
     ({0: (-1, 2, 8)}, 0.0, 1.8, [(0, 1 / 3), (2, 1), (8, 0)]),
     # VVB's right foot 65 beyond the universe's 60: at e = 0.03, e' = 0 only VVB
     ({6: (40, 50, 65)}, 0.03, 0.0, [(40, 0), (50, 1), (60, 1 / 3)])],
)  # fmt: skip
def test_partition_needs_every_neighbour_and_the_outer_feet_inside(changed, e, de, vertices):
    """tens/neighbour with one foot moved is no partition: the layer cake (exact, cut to the
    universe) gives the polyline's centroid."""
    sets = tuple(changed.get(k, s) for k, s in enumerate(TENS))
    sched = FuzzyScheduler(FuzzySchedulerConfig(output=OutputVariable((0.0, 60.0, 601), sets)))
    assert sched.closed_form is None
    moment, area = _polyline_centroid(vertices)
    assert sched.evaluate((e,), (de,))[0] == pytest.approx(moment / area, rel=1e-12)


def _two_or_three(*sets, universe=None):
    lo = min(min(s) for s in sets) if universe is None else universe[0]
    hi = max(max(s) for s in sets) if universe is None else universe[1]
    return OutputVariable((max(lo, 0.0), hi, 101), tuple(sets), tuple("ABC")[: len(sets)])


def test_translates_are_recognised_within_their_tolerance():
    """Translates of one triangle: the same (rising, falling) widths up to 1e-14 of the
    largest coordinate or universe span, peaks strictly rising, both widths > 0."""
    build = TranslateCentroid.build
    assert build(_two_or_three((0, 1, 2), (1, 2, 3), (2, 3, 4))) is not None
    assert build(_two_or_three((0, 1, 2), (0, 1, 2), (1, 2, 3))) is None  # equal peaks
    assert build(_two_or_three((0.5, 1.5, 2.5), (0, 1, 2))) is None  # peaks fall
    assert build(_two_or_three((1, 1, 2), (2, 2, 3), (3, 3, 4))) is None  # no rising side
    assert build(_two_or_three((0, 1, 1), (1, 2, 2), (2, 3, 3))) is None  # no falling side
    assert build(_two_or_three((0, 1, 2), (1, 2, 3.5), (2, 3, 4))) is None  # one width off
    # tolerance 1e-14 x 65 (the largest coordinate) = 6.5e-13 on [40, 60]
    assert build(_two_or_three((35, 45, 55), (45, 55, 65 + 8e-13), universe=(40, 60))) is None
    assert build(_two_or_three((35, 45, 55), (45, 55, 65 + 4e-13), universe=(40, 60))) is not None
    # exactly at the tolerance: the universe [0, m] makes 1e-14 m = t = 91 x 2^-51 exactly,
    # and a width 1 + t (left, then right) is also exact
    m, t = 4.04121180963557, 91 * 2.0**-51
    assert 1e-14 * m == t and (2 + t) - 1 - 1 == t and (3 + t) - 2 - 1 == t
    last = (m - 2, m - 1, m)
    assert build(_two_or_three((0, 1, 2), (1, 2 + t, 3 + t), last)) is not None
    assert build(_two_or_three((0, 1, 2), (1, 2, 3 + t), last)) is not None
    assert build(_two_or_three((0, 1, 2), (1, 2 + 2 * t, 3 + 2 * t), last)) is None
    assert build(_two_or_three((0, 1, 2), (1, 2, 3 + 2 * t), last)) is None


def test_schedulers_off_the_hot_path_run_in_python():
    """Only the exact hot path has a compiled twin: the other paths name the Python core."""
    for cfg in (FuzzySchedulerConfig(defuzzification="discretized"),
                dataclasses.replace(FuzzySchedulerConfig(), error=NON_UNIFORM_ERROR)):  # fmt: skip
        sched = FuzzyScheduler(cfg)
        assert sched.core == "python" and sched.hot_path is None


def test_three_joints_go_to_the_compiled_twin_when_there_is_one(monkeypatch):
    """The dispatch alone, with a stand-in twin (so it runs with or without a C compiler):
    a scheduler that has a twin names the C core and sends three joints to it; any other
    number of joints takes the Python path."""
    one = FuzzyScheduler().evaluate((0.01,), (0.1,))
    calls = []

    def twin(e, de):
        calls.append((tuple(e), tuple(de)))
        return (1.0, 2.0, 3.0)

    monkeypatch.setattr(scheduler_module, "compiled_lambdas", lambda table: twin)
    sched = FuzzyScheduler()
    assert sched.core == "c"
    assert sched.evaluate((0.01, 0.0, 0.0), (0.1, 0.2, 0.3)) == (1.0, 2.0, 3.0)
    assert calls == [((0.01, 0.0, 0.0), (0.1, 0.2, 0.3))]
    assert sched.evaluate((0.01,), (0.1,)) == one and len(calls) == 1


def test_from_reading_passes_the_defuzzification_on():
    cfg = FuzzySchedulerConfig.from_reading("tens", "equal", "discretized")
    assert cfg.defuzzification == "discretized"
    assert cfg.output == reading_output("tens", "equal") and cfg.rules == PAPER_RULE_TABLE
    assert FuzzySchedulerConfig.from_reading().output == reading_output(DEFAULT_READING, "equal")


@pytest.mark.parametrize(
    ("sets", "cuts", "universe", "vertices"),
    [  # a falling side narrower than 1 cut by the universe's end
     ([(0, 1, 1.8)], [1.0], (0, 1.5), [(0, 0), (1, 1), (1.5, 0.375)]),
     # a rising side narrower than 1 cut by the universe's start
     ([(0.2, 1, 1.8)], [1.0], (0.5, 4), [(0.5, 0.375), (1, 1), (1.8, 0)]),
     # a left shoulder (no rising side), alone and overlapping a set cut higher
     ([(1, 1, 3)], [0.5], (0, 4), [(1, 0.5), (2, 0.5), (3, 0)]),
     ([(0, 1, 2), (1, 1, 3)], [0.6, 0.5], (0, 4),
      [(0, 0), (0.6, 0.6), (1.4, 0.6), (1.5, 0.5), (2, 0.5), (3, 0)])],
)  # fmt: skip
def test_layer_cake_by_hand(sets, cuts, universe, vertices):
    moment, area = _polyline_centroid(vertices)
    assert layer_cake_moments(cuts, sets, *universe) == pytest.approx((moment, area), rel=1e-12)


NON_UNIFORM_ERROR = InputVariable(
    universe=(-0.03, 0.03), sets=partition_triangles((-0.03, -0.02, -0.005, 0.0, 0.01, 0.02, 0.03))
)


@pytest.mark.parametrize(
    ("shape", "vertices"),
    [
        ("neighbour", [(2, 0), (3.8, 0.3), (9.8, 0.3), (11.6, 0.6), (16.4, 0.6), (17.6, 0.4),
                       (26, 0.4), (30, 0)]),
        ("equal", [(0, 0.2), (1, 0.3), (7, 0.3), (10, 0.6), (18, 0.6), (20, 0.4), (26, 0.4),
                   (30, 0)]),
    ],
)  # fmt: skip
def test_closed_form_without_the_hot_path(shape, vertices):
    """Error sets with unevenly spaced peaks (NS at -0.005) leave the index arithmetic of the
    hot path; ZO (-0.005, 0, 0.01) and PS (0, 0.01, 0.02) still give 0.6 and 0.4 at
    e = 0.004, so the aggregate of test_hand_computed_point_tens_reading is unchanged; the
    centroid comes from the partition's or the translates' closed form. e = -0.0025 lies
    between NS (-0.02, -0.005, 0) and ZO at 0.5 each (the uniform sets would give 0.25, 0.75)."""
    cfg = dataclasses.replace(FuzzySchedulerConfig.from_reading("tens", shape),
                              error=NON_UNIFORM_ERROR)  # fmt: skip
    sched = FuzzyScheduler(cfg)
    assert sched.hot_path is None and sched.closed_form is not None
    # (ZO, NS) -> B and (ZO, ZO) -> M at 0.5 each
    assert sched.activations(-0.0025, 0.0) == pytest.approx([0, 0, 0, 0.5, 0.5, 0, 0])
    moment, area = _polyline_centroid(vertices)
    lam = sched.evaluate((0.004, 0.0), (-0.78, 0.0))
    centroid_m = 64 / 3 if shape == "neighbour" else 20.0  # M = (14, 20, 30) or (10, 20, 30)
    assert lam == pytest.approx((moment / area, centroid_m), rel=1e-12)


def _grid(variable: InputVariable) -> tuple[float, float, float, int] | None:
    grid = InputGrid.of(variable)
    return None if grid is None else dataclasses.astuple(grid)


def test_uniform_partition_is_recognised_exactly():
    """InputGrid (min, max, 1/step, n - 2) for evenly spaced peaks; anything else None."""
    rate = InputVariable((-1.8, 1.8), partition_triangles((-1.8, -1.2, -0.6, 0, 0.6, 1.2, 1.8)))
    assert _grid(rate) == pytest.approx((-1.8, 1.8, 1 / 0.6, 5))
    two = InputVariable((0.0, 2.0), ((0, 0, 2), (0, 2, 2)), labels=("N", "P"))
    assert _grid(two) == (0.0, 2.0, 0.5, 0)
    assert _grid(InputVariable((0.0, 1.0), ((-1, 0.5, 2),), labels=("A",))) is None
    assert _grid(NON_UNIFORM_ERROR) is None
    # evenly spaced peaks, but feet beyond the neighbours' peaks: not a partition
    wide = InputVariable((0.0, 2.0), ((0, 0, 2), (0, 1, 2), (0, 2, 2)), labels=("N", "Z", "P"))
    assert _grid(wide) is None
    # corners within 1e-12 of the span of the even ones still count (1e-12 of 2 here)
    near = InputVariable((0.0, 2.0), ((0, 0, 1), (0, 1 + 1e-12, 2), (1, 2, 2)),
                         labels=("N", "Z", "P"))  # fmt: skip
    assert _grid(near) == (0.0, 2.0, 1.0, 1)
    edge = InputVariable((0.0, 1.0), ((-1e-12, 0, 0.5), (0, 0.5, 1), (0.5, 1, 1)),
                         labels=("N", "Z", "P"))  # fmt: skip
    assert _grid(edge) == (0.0, 1.0, 2.0, 1)  # exactly at the tolerance
    off = InputVariable((0.0, 2.0), ((0, 0, 1), (0, 1 + 1e-11, 2), (1, 2, 2)),
                        labels=("N", "Z", "P"))  # fmt: skip
    assert _grid(off) is None


def test_cell_at_and_near_the_universe_ends():
    """x <= min: first cell at t = 0; x >= max: last cell at t = 1; one ulp below max,
    where (x - min)/step rounds to n - 1, still the last cell at t = 1."""
    grid = InputGrid(-0.03, 0.03, 100.0, 5)
    assert grid.cell(-0.03) == (0, 0.0) and grid.cell(-1.0) == (0, 0.0)
    assert grid.cell(0.03) == (5, 1.0) and grid.cell(1.0) == (5, 1.0)
    assert grid.cell(math.nextafter(0.03, 0.0)) == (5, 1.0)
    # [0, 0.9] with 8 sets: (0.9 - 0) / step rounds to 6.999999999999999, yet x = max is t = 1
    eight = InputGrid.of(InputVariable((0.0, 0.9), partition_triangles(
        [0.9 * k / 7 for k in range(8)]), labels=tuple("ABCDEFGH")))  # fmt: skip
    assert eight is not None and eight.cell(0.9) == (6, 1.0)
    i, t = grid.cell(0.004)
    assert i == 3 and t == pytest.approx(0.4, abs=1e-12)
    i, t = grid.cell(-0.025)
    assert i == 0 and t == pytest.approx(0.5, abs=1e-12)
    sched = FuzzyScheduler(FuzzySchedulerConfig.from_reading("tens", "neighbour"))
    top = math.nextafter(1.8, 0.0)
    assert sched.evaluate((math.nextafter(0.03, 0.0),), (top,)) == sched.evaluate((0.03,), (1.8,))


# --- the sampled centroid on coarse universes, against scikit-fuzzy's steps -------------


def _typed_activations(e: float, de: float) -> list[float]:
    """Activations from the typed Fig. 5(a), (b) and Table 1: min for AND, max per set."""
    e = min(max(e, -0.03), 0.03)
    de = min(max(de, -1.8), 1.8)
    labels = ("VVS", "VS", "S", "M", "B", "VB", "VVB")
    cuts = [0.0] * 7
    for (rate_label, error_label), out in table_1().items():
        s = min(_mu(e, ERROR_SETS[error_label]), _mu(de, RATE_SETS[rate_label]))
        k = labels.index(out)
        cuts[k] = max(cuts[k], s)
    return cuts


def _skfuzzy_steps(output: OutputVariable, cuts: list[float]) -> float:
    """scikit-fuzzy's centroid as its documentation describes it: sample every set on
    linspace(min, max, n), add to the universe the points where a set's sampled (linearly
    interpolated) membership crosses its activation, clip and max-aggregate on the refined
    universe, and take the centroid of that polyline."""
    lo, hi, n = output.universe
    grid = np.linspace(lo, hi, n)
    sampled = [[_mu(float(x), s) for x in grid] for s in output.sets]
    points = set(grid.tolist())
    for mf, c in zip(sampled, cuts, strict=True):
        for j in range(n - 1):
            y1, y2 = mf[j], mf[j + 1]
            if c > 0 and min(y1, y2) < c < max(y1, y2):
                points.add(float(grid[j] + (c - y1) * (grid[j + 1] - grid[j]) / (y2 - y1)))
    xs = sorted(points)
    ys = [max(min(c, float(np.interp(x, grid, mf))) for mf, c in zip(sampled, cuts, strict=True))
          for x in xs]  # fmt: skip
    moment, area = _polyline_centroid(list(zip(xs, ys, strict=True)))
    return moment / area


POINTS = [(0.004, -0.78), (0.0, 0.0), (0.03, 0.0), (0.0, 1.8), (-0.013, 0.41), (0.021, -1.37),
          (0.0075, 0.95), (-0.0299, -0.05), (0.017, 1.69), (-0.006, -0.33), (0.05, 2.5),
          (0.0123, -0.0), (-0.0181, 1.02), (0.0264, 0.77), (0.008, 1.7), (-0.009, -1.75),
          (0.025, 0.3), (-0.028, -0.2)]  # fmt: skip


@pytest.mark.parametrize(
    ("reading", "shape", "n"),
    [("tens", "neighbour", 13), ("tens", "equal", 17), ("split-m2", "equal", 9),
     ("split-m2", "neighbour", 161), ("literal", "neighbour", 11)],
)  # fmt: skip
def test_discretized_centroid_on_coarse_universes(reading, shape, n):
    """Few samples, so the sets' feet, peaks and cut points fall inside grid cells (several
    in one cell): the refined polyline matters. All points go through one call (the joints
    are evaluated together)."""
    out = reading_output(reading, shape)
    coarse = OutputVariable((out.universe[0], out.universe[1], n), out.sets)
    sched = FuzzyScheduler(FuzzySchedulerConfig(output=coarse, defuzzification="discretized"))
    es, des = zip(*POINTS, strict=True)
    got = sched.evaluate(es, des)
    want = [_skfuzzy_steps(coarse, _typed_activations(e, de)) for e, de in POINTS]
    assert got == pytest.approx(want, rel=1e-12)


def test_discretized_centroid_by_hand_on_five_samples():
    """Output universe [0, 8] with 5 samples (0, 2, 4, 6, 8) and sets A (0, 1, 4) and
    B (3, 6, 8) only; rule table: A everywhere except (ZO, ZO) -> B. At e = 0.002 m,
    e' = 0: ZO 0.8, PS 0.2 and e' ZO 1: A 0.2 (from (ZO, PS)), B 0.8.
    Sampled A: 0, 2/3, 0, 0, 0; B: 0, 0, 1/3, 1, 0. Cut points inside cells: A's rise
    0 -> 2/3 on [0, 2] reaches 0.2 at 0.6, A's fall 2/3 -> 0 on [2, 4] at 2 + 2 (2/3 - 0.2)
    / (2/3) = 3.4; B's rise 1/3 -> 1 on [4, 6] reaches 0.8 at 4 + 2 (0.8 - 1/3)/(2/3) = 5.4,
    B's fall 1 -> 0 on [6, 8] at 6.4. On the refined universe the aggregate is the max of
    the clipped interpolated samples: at 3.4 A is at its cut 0.2 but B's interpolation
    0 -> 1/3 on [2, 4] is already 0.7/3. Refined polyline: (0, 0), (0.6, 0.2), (2, 0.2),
    (3.4, 0.7/3), (4, 1/3), (5.4, 0.8), (6, 0.8), (6.4, 0.8), (8, 0)."""
    out = OutputVariable((0.0, 8.0, 5), ((0, 1, 4), (3, 6, 8)), labels=("A", "B"))
    rules = tuple(tuple("B" if (i, j) == (3, 3) else "A" for j in range(7)) for i in range(7))
    sched = FuzzyScheduler(FuzzySchedulerConfig(output=out, rules=rules,
                                                defuzzification="discretized"))  # fmt: skip
    assert sched.activations(0.002, 0.0) == pytest.approx([0.2, 0.8], abs=1e-12)
    moment, area = _polyline_centroid([(0, 0), (0.6, 0.2), (2, 0.2), (3.4, 0.7 / 3), (4, 1 / 3),
                                       (5.4, 0.8), (6, 0.8), (6.4, 0.8), (8, 0)])  # fmt: skip
    # area = 0.06 + 0.28 + 0.303333 + 0.17 + 0.793333 + 0.48 + 0.32 + 0.64 = 3.046667
    assert area == pytest.approx(3.0466666666667, abs=1e-12)
    assert sched.evaluate((0.002,), (0.0,))[0] == pytest.approx(moment / area, rel=1e-12)
    # the exact centroid of the same activations differs (the samples miss A's peak):
    exact = FuzzyScheduler(dataclasses.replace(sched.config, defuzzification="exact"))
    assert abs(exact.evaluate((0.002,), (0.0,))[0] - moment / area) > 1e-3


def test_discretized_centroid_where_more_sets_meet_than_any_one_has_samples():
    """Universe [1, 5], 5 samples. L (1, 1, 3.5) and R (2.5, 5, 5) have 3 samples each, the
    narrow B, C, D, E around 3 one each, so 6 sets are nonzero at x = 3. Only (ZO, ZO) -> E:
    at e = e' = 0 only E fires, and its one sample makes the triangle (2, 0), (3, 1), (4, 0)."""
    out = OutputVariable((1.0, 5.0, 5), ((1, 1, 3.5), (2.5, 5, 5), (2.5, 3, 3.5), (2.6, 3, 3.4),
                                        (2.7, 3, 3.3), (2.8, 3, 3.2)),
                         labels=("L", "R", "B", "C", "D", "E"))  # fmt: skip
    rules = tuple(tuple("E" if (i, j) == (3, 3) else "L" for j in range(7)) for i in range(7))
    sched = FuzzyScheduler(FuzzySchedulerConfig(output=out, rules=rules,
                                                defuzzification="discretized"))  # fmt: skip
    assert sched.evaluate((0.0,), (0.0,)) == (3.0,)
    # e = 0.004: ZO 0.6, PS 0.4: E 0.6, L 0.4 (from (ZO, PS)); the reference's steps
    lam = sched.evaluate((0.004,), (0.0,))[0]
    assert lam == pytest.approx(_skfuzzy_steps(out, [0.4, 0, 0, 0, 0, 0.6]), rel=1e-12)


def test_discretized_centroid_of_a_set_nonzero_at_both_ends():
    """W (-2, 2, 6) on [0, 4] (5 samples) is 0.5 at both ends, so its cut 0.4 lies below its
    first sample (no crossing on the rising side) and below its last one; N (1.9, 2, 2.1)
    has its one sample at 2. Rules: W only at (ZO, PS), so e = 0.004, e' = 0 gives W 0.4 and
    N 0.6; the clipped polyline is 0.4 everywhere except 0.6 at x = 2: centroid 2."""
    out = OutputVariable((0.0, 4.0, 5), ((-2, 2, 6), (1.9, 2, 2.1)), labels=("W", "N"))
    rules = tuple(tuple("W" if (i, j) == (3, 4) else "N" for j in range(7)) for i in range(7))
    sched = FuzzyScheduler(FuzzySchedulerConfig(output=out, rules=rules,
                                                defuzzification="discretized"))  # fmt: skip
    assert sched.activations(0.004, 0.0) == pytest.approx([0.4, 0.6])
    assert sched.evaluate((0.004,), (0.0,))[0] == pytest.approx(2.0, rel=1e-12)
    # e = 0.006: ZO 0.4, PS 0.6: W 0.6 crosses its samples (0.5 -> 0.75 on [0, 1] at 0.4,
    # 0.75 -> 0.5 on [3, 4] at 3.6), N 0.4
    assert sched.evaluate((0.006,), (0.0,))[0] == pytest.approx(
        _skfuzzy_steps(out, [0.6, 0.4]), rel=1e-12)  # fmt: skip
    assert _skfuzzy_steps(out, [0.6, 0.4]) == pytest.approx(2.0, rel=1e-12)  # symmetric


def test_trimf_samples_by_the_definition():
    x = np.array([0.0, 1.0, 2.0, 2.5, 3.0, 4.0, 5.0])
    assert trimf(x, (1.0, 3.0, 4.0)).tolist() == [0, 0, 0.5, 0.75, 1, 0, 0]
    assert trimf(x, (0.0, 0.0, 2.0)).tolist() == [1, 0.5, 0, 0, 0, 0, 0]  # left shoulder
    assert trimf(x, (3.0, 5.0, 5.0)).tolist() == [0, 0, 0, 0, 0, 0.5, 1]  # right shoulder
    assert trimf(x, (2.2, 2.6, 2.8)).tolist() == [0, 0, 0, pytest.approx(0.75), 0, 0, 0]


# --- fuzzification, presets, input validation ---------------------------------------------


def test_input_memberships_by_hand():
    error = FuzzySchedulerConfig().error
    (k1, mu1), (k2, mu2) = error.memberships(0.004)
    assert (k1, k2) == (3, 4) and (mu1, mu2) == pytest.approx((0.6, 0.4), abs=1e-12)
    (k1, mu1), (k2, mu2) = error.memberships(-0.025)
    assert (k1, k2) == (0, 1) and (mu1, mu2) == pytest.approx((0.5, 0.5), abs=1e-12)
    assert error.memberships(0.0) == [(3, 1.0)]  # neighbours at 0 are left out
    assert error.memberships(-1.0) == [(0, 1.0)] and error.memberships(1.0) == [(6, 1.0)]
    assert error.memberships(-0.03) == [(0, 1.0)] and error.memberships(0.03) == [(6, 1.0)]


def test_reading_names_and_the_default_output():
    assert reading_names() == ("tens", "literal", "split-m2", "split-m50")
    tens = reading_output("tens", "neighbour")
    assert tens.sets == TENS and tens.universe == (0.0, 60.0, 601)
    # with no arguments both are the default preset, split-m2/equal: half-width 48
    assert reading_output() == default_output() == reading_output(DEFAULT_READING, DEFAULT_SHAPE)
    assert default_output() == FuzzySchedulerConfig().output
    assert default_output().sets[:2] == ((0.2 - 48, 0.2, 0.2 + 48), (0.8 - 48, 0.8, 0.8 + 48))
    out = default_output(shape="neighbour")  # split-m2's peaks, feet at the neighbours
    assert out.universe == (0.0, 80.0, 801)
    assert out.sets == ((0, 0.2, 0.8), (0.2, 0.8, 1.4), (0.8, 1.4, 2), (1.4, 2, 50), (2, 50, 60),
                        (50, 60, 70), (60, 70, 80))  # fmt: skip
    seven = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0)
    assert default_output(seven, (0.0, 9.0, 91), "neighbour").sets[::6] == (
        (0.0, 1.0, 2.0), (6.0, 7.0, 9.0))  # fmt: skip
    assert default_output(seven, (0.0, 8.0, 81)).sets[::6] == ((0.0, 1.0, 2.0), (6.0, 7.0, 8.0))
    with pytest.raises(ValueError, match="unknown fuzzy set shape 'round'; allowed: neighbour"):
        default_output(shape="round")


def test_parse_preset():
    assert parse_preset("tens") == ("tens", DEFAULT_SHAPE)
    assert parse_preset("split-m50/neighbour") == ("split-m50", "neighbour")
    assert parse_preset("literal/equal") == ("literal", "equal")
    allowed = ("allowed: READING or READING/SHAPE with READING one of tens, literal, split-m2, "
               "split-m50 and SHAPE one of neighbour, equal")  # fmt: skip
    for bad in ("tens/round", "tenths", "", "/equal", "tens/equal/x"):
        with _raises(f"unknown fuzzy preset {bad!r}; {allowed}"):
            parse_preset(bad)


def test_input_variable_rules_at_their_boundaries():
    labels2 = ("N", "P")
    InputVariable((0.0, 1.0), ((0, 0, 1), (0, 1, 1)), labels2)  # shoulders: a == b, b == c
    for universe in ((1.0, 1.0), (1.0, 0.0), (0.0, math.inf), (math.nan, 1.0)):
        with _raises(f"InputVariable.universe must be (min, max), min < max, got {universe!r}"):
            InputVariable(universe, ((0, 0, 1), (0, 1, 1)), labels2)
    with _raises("InputVariable: 1 sets for 2 labels ('N', 'P')"):
        InputVariable((0.0, 1.0), ((0, 0.5, 1),), labels2)
    with _raises("InputVariable: 0 sets for 0 labels ()"):
        InputVariable((0.0, 1.0), (), ())
    for bad in ((0.6, 0.5, 1.0), (0.0, 1.0, 0.9), (0.0, 0.5, math.inf), (-math.inf, 0.0, 0.5)):
        with _raises(f"InputVariable set P: need left <= peak <= right, got {bad}"):
            InputVariable((0.0, 1.0), ((0, 0, 1), bad), labels2)
    with _raises("InputVariable set P: a triangle needs a width, got (0.5, 0.5, 0.5)"):
        InputVariable((0.0, 1.0), ((0, 0, 1), (0.5, 0.5, 0.5)), labels2)
    # an input set may not be 0 at the universe's ends (the output's outer feet may)
    with _raises("InputVariable: no set covers x = 0 of the universe (0.0, 1.0); allowed: sets "
                 "whose (left, right) spans together reach over all of [0, 1]"):  # fmt: skip
        InputVariable((0.0, 1.0), ((0, 0.5, 1),), ("A",))
    with _raises("InputVariable: no set covers x = 0.5 of the universe (0.0, 1.0); allowed: "
                 "sets whose (left, right) spans together reach over all of [0, 1]"):  # fmt: skip
        InputVariable((0.0, 1.0), ((0, 0, 0.5), (0.5, 1, 1)), labels2)
    OutputVariable((0.0, 1.0, 3), ((0, 0.5, 1),), ("A",))
    # shoulders end at 0.3 and start at 0.7: the gap is the open interval, named by its middle
    with _raises("InputVariable: no set covers x = 0.5 of the universe (0.0, 1.0); allowed: "
                 "sets whose (left, right) spans together reach over all of [0, 1]"):  # fmt: skip
        InputVariable((0.0, 1.0), ((-1, 0.3, 0.3), (0.7, 0.7, 2)), labels2)


def test_output_variable_rules_at_their_boundaries():
    one = ("A",)
    OutputVariable((0.0, 1.0, 3), ((0, 0.5, 1),), one)  # min = 0 and 3 points are allowed
    for universe in ((-0.5, 1.0, 3), (1.0, 1.0, 3), (0.0, math.inf, 3), (math.nan, 1.0, 3)):
        with _raises(f"OutputVariable.universe must have 0 <= min < max (lambda > 0), "
                     f"got {universe!r}"):  # fmt: skip
            OutputVariable(universe, ((0, 0.5, 1),), one)
    for n in (2, 3.0, "3"):
        with _raises(f"OutputVariable.universe: number of points must be an int >= 3, got {n!r}"):
            OutputVariable((0.0, 1.0, n), ((0, 0.5, 1),), one)
    with _raises("OutputVariable: 2 sets for 1 labels ('A',)"):
        OutputVariable((0.0, 1.0, 3), ((0, 0.5, 1), (0, 0.5, 1)), one)
    with _raises("OutputVariable: 0 sets for 0 labels ()"):
        OutputVariable((0.0, 1.0, 3), (), ())
    for bad in ((0.6, 0.5, 1.0), (0.0, 0.6, 0.5), (0.5, 0.5, 0.5)):
        with _raises(f"OutputVariable set A: need left <= peak <= right, got {bad}"):
            OutputVariable((0.0, 1.0, 3), (bad,), one)
    OutputVariable((0.0, 1.0, 3), ((0.0, 1e-9, 1.0),), one)
    with _raises("OutputVariable set A: peak must be > 0 (lambda > 0), got 0.0"):
        OutputVariable((0.0, 1.0, 3), ((0.0, 0.0, 1.0),), one)
    with _raises("OutputVariable set A (1.0, 2.0, 3.0) has no sample on the universe "
                 "(0.0, 1.0, 3)"):  # fmt: skip
        OutputVariable((0.0, 1.0, 3), ((1.0, 2.0, 3.0),), one)
    with _raises("OutputVariable set A (0.1, 0.2, 0.4) has no sample on the universe "
                 "(0.0, 1.0, 3)"):  # fmt: skip
        OutputVariable((0.0, 1.0, 3), ((0.1, 0.2, 0.4),), one)
    with _raises(
        "OutputVariable: no set covers lambda = 0.5 of the universe [0.0, 1.0]; "
        "allowed: sets whose (left, right) spans together reach over all of (0, 1)"
    ):
        OutputVariable((0.0, 1.0, 5), ((0, 0.25, 0.5), (0.5, 1, 1)), ("A", "B"))


def test_scheduler_config_refusals():
    with _raises("FuzzySchedulerConfig.rules must be 7 rows (e' sets) x 7 columns (e sets)"):
        FuzzySchedulerConfig(rules=(("M",) * 7,) * 6)
    with _raises("FuzzySchedulerConfig.rules must be 7 rows (e' sets) x 7 columns (e sets)"):
        FuzzySchedulerConfig(rules=(("M",) * 7,) * 6 + (("M",) * 6,))
    with _raises("FuzzySchedulerConfig.rules: unknown output set 'XL'; allowed ('VVS', 'VS', "
                 "'S', 'M', 'B', 'VB', 'VVB')"):  # fmt: skip
        FuzzySchedulerConfig(rules=(("M",) * 7,) * 6 + (("M",) * 6 + ("XL",),))
    with _raises("FuzzySchedulerConfig.defuzzification must be one of exact, discretized, "
                 "got 'mom'"):  # fmt: skip
        FuzzySchedulerConfig(defuzzification="mom")
    sets = (*TENS[:5], TENS[6], TENS[5])
    with _raises(
        "FuzzySchedulerConfig: the exact defuzzification needs output sets whose left "
        "feet, peaks and right feet each grow in label order; use 'discretized'"
    ):
        FuzzySchedulerConfig(output=OutputVariable((0.0, 60.0, 601), sets))
    with _raises("unknown fuzzy reading 'tenths'; allowed: tens, literal, split-m2, split-m50"):
        reading_output("tenths")
    with _raises("unknown fuzzy set shape 'round'; allowed: neighbour, equal"):
        reading_output("tens", "round")
    with _raises("fuzzy scheduler: 2 errors for 3 error rates"):
        FuzzyScheduler().evaluate((0.0, 0.0), (0.0, 0.0, 0.0))
    # off the hot path a nan belongs to no set, so no rule fires
    discretized = FuzzyScheduler(FuzzySchedulerConfig(defuzzification="discretized"))
    with _raises("fuzzy scheduler: no rule fired for e = 0.0 m, e' = nan m/s"):
        discretized.evaluate((0.01, 0.0), (0.0, math.nan))


@pytest.mark.parametrize(
    ("a", "b", "ordered"),
    [((0, 4, 8), (0, 6, 10), True), ((0, 4, 10), (0, 4, 10), True),  # equal is in order
     ((1, 4, 8), (0, 6, 10), False),  # left feet decrease
     ((0, 5, 8), (0, 4, 10), False),  # peaks decrease
     ((0, 4, 10), (0, 6, 9), False)],  # right feet decrease
)  # fmt: skip
def test_is_ordered_needs_each_of_feet_and_peaks_in_order(a, b, ordered):
    assert OutputVariable((0.0, 10.0, 11), (a, b), ("A", "B")).is_ordered() is ordered
