"""The readings of Fig. 5(c): named output peaks and universes (:data:`READINGS`), the
set shapes (:data:`SHAPES`), the presets ``READING/SHAPE`` and the default preset.

Fig. 5(c)'s numbers are scrambled in the paper's text ("3 | 0.2 0.8 1.4 2 | 4 | 50 | 5 |
60 70 80"): each :class:`Reading` says how its seven peaks follow from them. The default
(:data:`DEFAULT_READING`, :data:`DEFAULT_SHAPE`) is the preset that holds the most of the
paper's claims on the claims scorecard (``hha claims``): ``split-m2`` with ``equal`` sets,
VVS..VVB at 0.2, 0.8, 1.4, 2, 50, 60, 70 m/s^2 on [0, 80], each of half-width 48 m/s^2.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

from hha_ctrl.fuzzy.sets import OutputVariable, Triangle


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


def output_sets(peaks: Sequence[float], lo: float, hi: float, shape: str) -> tuple[Triangle, ...]:
    """The output triangles of ``peaks`` (m/s^2) in a set shape of :data:`SHAPES` on the
    universe [lo, hi]: :func:`neighbour_sets` or :func:`equal_sets`."""
    if shape not in SHAPES:
        raise ValueError(f"unknown fuzzy set shape {shape!r}; allowed: {', '.join(SHAPES)}")
    return neighbour_sets(peaks, lo, hi) if shape == "neighbour" else equal_sets(peaks)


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


def reading_output(reading: str = DEFAULT_READING, shape: str = DEFAULT_SHAPE) -> OutputVariable:
    """The output variable of a named reading (:data:`READINGS`) and shape (:data:`SHAPES`);
    by default the default preset's."""
    if reading not in READINGS:
        raise ValueError(f"unknown fuzzy reading {reading!r}; allowed: {', '.join(READINGS)}")
    r = READINGS[reading]
    lo, hi, _ = r.universe
    return OutputVariable(universe=r.universe, sets=output_sets(r.peaks, lo, hi, shape))


#: Output peaks VVS..VVB of the default reading, m/s^2.
DEFAULT_OUTPUT_PEAKS: tuple[float, ...] = READINGS[DEFAULT_READING].peaks


def default_output(
    peaks: Sequence[float] = DEFAULT_OUTPUT_PEAKS,
    universe: tuple[float, float, int] = READINGS[DEFAULT_READING].universe,
    shape: str = DEFAULT_SHAPE,
) -> OutputVariable:
    """Output sets of ``shape`` around ``peaks`` (m/s^2) on ``universe`` (min, max m/s^2,
    points); with no arguments the default preset's output, ``reading_output()``. With the
    ``neighbour`` shape VVS's left foot and VVB's right foot lie at the universe's ends
    (symmetric end sets when the ends are one step away)."""
    sets = output_sets(peaks, universe[0], universe[1], shape)
    return OutputVariable(universe=universe, sets=sets)
