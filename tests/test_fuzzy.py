"""Fuzzy switching-gain scheduler: Table 1, readings of Fig. 5(c), exact and discretized
centroids against hand arithmetic and against scikit-fuzzy."""

from __future__ import annotations

import dataclasses
import itertools
import math
import random
import sys

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hha_ctrl.fuzzy import (
    DEFAULT_READING,
    DEFAULT_SHAPE,
    SHAPES,
    FuzzyScheduler,
    FuzzySchedulerConfig,
    InputVariable,
    OutputVariable,
    _layer_cake_moments,
    _PartitionCentroid,
    _TranslateCentroid,
    default_output,
    reading_names,
    reading_output,
)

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
    assert reading_output("tens").sets == (
        (0, 2, 8), (2, 8, 14), (8, 14, 20), (14, 20, 30), (20, 30, 40), (30, 40, 50), (40, 50, 60),
    )  # fmt: skip
    tens_peaks = (2, 8, 14, 20, 30, 40, 50)
    assert reading_output("tens", "equal").sets == tuple((p - 10, p, p + 10) for p in tens_peaks)
    assert reading_output("literal").universe == (0.0, 6.0, 601)
    assert reading_output("literal", "equal").sets[6] == (4.0, 5.0, 6.0)  # w = 1
    m2 = reading_output("split-m2")
    assert m2.sets[3] == (1.4, 2.0, 50.0) and m2.universe[:2] == (0.0, 80.0)
    assert reading_output("split-m2", "equal").sets[0] == pytest.approx((-47.8, 0.2, 48.2))
    m50 = reading_output("split-m50")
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
    assert sched._fast is not None, "no hot path for this preset"
    lo, hi, _ = cfg.output.universe
    moment, area = _layer_cake_moments(sched.activations(e, de), cfg.output.sets, lo, hi)
    lam = sched.evaluate((e,), (de,))[0]
    assert lam == pytest.approx(moment / area, rel=1e-12, abs=1e-13 * hi)


@pytest.mark.parametrize("reading", reading_names())
@settings(max_examples=300, deadline=None)
@given(st.lists(st.just(0.0) | st.floats(1e-12, 1.0), min_size=7, max_size=7))
def test_translate_moments_equal_the_layer_cake_for_any_cuts(reading, cuts):
    """Any activations (up to all seven sets, several above 1/2, so also the crossing of two
    edges below both cuts, which one 2 x 2 block of rules hardly ever gives): the upper
    envelope of the equal shapes equals the layer-cake formula."""
    output = reading_output(reading, "equal")
    lo, hi, _ = output.universe
    if max(cuts) == 0.0:
        cuts[3] = 0.5
    moment, area = _TranslateCentroid.build(output).moments(cuts)
    ref_moment, ref_area = _layer_cake_moments(cuts, output.sets, lo, hi)
    assert area == pytest.approx(ref_area, rel=1e-12)
    assert moment / area == pytest.approx(ref_moment / ref_area, rel=1e-12)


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
    ref_moment, ref_area = _layer_cake_moments(cuts, sets, lo, hi)
    moment, area = _TranslateCentroid(peaks, wl, wr, lo, hi).moments(cuts)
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
    output = reading_output(reading, "neighbour")
    lo, hi, _ = output.universe
    if max(cuts) == 0.0:
        cuts[3] = 0.5
    moment, area = _PartitionCentroid.build(output).moments(cuts)
    ref_moment, ref_area = _layer_cake_moments(cuts, output.sets, lo, hi)
    assert area == pytest.approx(ref_area, rel=1e-12, abs=1e-300)
    assert moment / area == pytest.approx(ref_moment / ref_area, rel=1e-12)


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
