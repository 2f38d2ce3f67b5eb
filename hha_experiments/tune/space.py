"""What ``hha tune`` searches: the tunable parameters with their search ranges, and the
objectives with their definitions.

The parameters are controller gains of the sweep registry
(:data:`hha_experiments.sweep.spec.PARAMETERS`, ``hha sweep params``): their names, units
and the controllers they apply to come from there. The registry bounds a gain only from
below (``> 0``), so a search needs a finite range of its own: :data:`SEARCH_RANGES` gives
one per group, the same for every controller, each inside the registry's range (checked at
import by :func:`_check_ranges`). A vector gain (``K``, ``Lambda``, ``k``,
``eso_bandwidth``) is searched per joint: the group name stands for its three joint values
(``K`` -> ``K1``, ``K2``, ``K3``), a joint name (``K2``) for that joint alone. Per joint,
because the joints differ by a factor of five in thrust and the paper's own gains differ
per joint (Lambda = 16/21/18 and 3/7/4 m/s^2, w0 = 80/60/60 rad/s).

The objectives are scalars made from the per-joint metrics of
:mod:`hha_experiments.metrics`: each joint's metric divided by the same joint's metric of
the same controller at the paper's gains on the same plant (the *reference* run), and the
worst joint taken (the largest ratio). 1.0 is the paper's gains, 0.5 halves the metric on
the worst joint. A reference metric below its floor (:attr:`Objective.floor`) is replaced
by the floor, so an objective stays finite when the paper's gains give (almost) none of it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from hha_experiments.sweep.spec import PARAMETERS, SweepParameter


@dataclass(frozen=True)
class SearchRange:
    """The search range of one parameter group."""

    low: float
    """Smallest value searched, in the parameter's unit."""
    high: float
    """Largest value searched, in the parameter's unit."""
    log: bool
    """True: searched uniformly in log(value) (a gain: equal steps are equal factors)."""


#: Search range per group (the per-joint names of a group share it), the same for every
#: controller. Around the paper's values (K = 30, k = 5 1/s, Lambda 3..21 m/s^2, w0 60..80
#: rad/s, fuzzy scale 1), a decade or more either way; the ESO bandwidth stays below
#: w0 h = 0.5 at h = 1 ms (the Euler observer is stable for w0 h < 2 and rings beyond 1).
SEARCH_RANGES: dict[str, SearchRange] = {
    "K": SearchRange(3.0, 300.0, log=True),
    "Lambda": SearchRange(0.3, 60.0, log=True),
    "k": SearchRange(0.5, 50.0, log=True),
    "eso_bandwidth": SearchRange(10.0, 500.0, log=True),
    "fuzzy_scale": SearchRange(0.02, 3.0, log=True),
    "boundary_layer": SearchRange(0.0, 0.1, log=False),
}
#: Vector groups: the group name stands for its three joint parameters.
VECTOR_GROUPS: tuple[str, ...] = ("K", "Lambda", "k", "eso_bandwidth")
#: What ``--params`` takes: the groups and the single joint names of the vector groups.
TUNABLE: tuple[str, ...] = (
    *SEARCH_RANGES, *(f"{g}{j}" for g in VECTOR_GROUPS for j in (1, 2, 3)),
)  # fmt: skip


def group_of(name: str) -> str:
    """The group of a tunable name (``K2`` -> ``K``, ``fuzzy_scale`` -> itself)."""
    if name in SEARCH_RANGES:
        return name
    return name[:-1]


def _check_ranges() -> None:
    for name in TUNABLE:
        r = SEARCH_RANGES[group_of(name)]
        p = PARAMETERS[name]
        p.check(r.high, "SEARCH_RANGES")
        if not r.log:
            p.check(r.low, "SEARCH_RANGES")
        elif not (r.low > 0 and r.low < r.high):
            raise ValueError(f"SEARCH_RANGES {name}: a log range needs 0 < low < high")
        else:
            p.check(r.low, "SEARCH_RANGES")


_check_ranges()


def default_parameters(controller: str) -> tuple[str, ...]:
    """The groups tuned when ``--params`` is not given: every gain of ``controller``
    (K, k, Lambda or the fuzzy scale, the ESO bandwidth), not the boundary layer (not in
    the paper's controllers: sgn)."""
    return tuple(
        g for g in SEARCH_RANGES
        if g != "boundary_layer" and controller in PARAMETERS[g].controllers
    )  # fmt: skip


def expand_parameters(names: Sequence[str], controller: str) -> tuple[str, ...]:
    """The search dimensions of ``names`` (groups expanded to their joints), in registry
    order. ValueError (one line, naming ``--params``) for an unknown name, a repeat, a
    group given together with one of its joints, or a name that does not apply to
    ``controller``."""
    if not names:
        raise ValueError("--params: name at least one parameter")
    out: list[str] = []
    for name in names:
        if name not in TUNABLE:
            raise ValueError(
                f"--params: unknown parameter {name!r}; allowed: {', '.join(TUNABLE)}"
            )
        p = PARAMETERS[name]
        if controller not in p.controllers:
            raise ValueError(
                f"--params: {name} does not apply to the {controller} controller "
                f"(only to {', '.join(p.controllers)})"
            )
        joints = [f"{name}{j}" for j in (1, 2, 3)] if name in VECTOR_GROUPS else [name]
        clash = [j for j in joints if j in out]
        if clash:
            raise ValueError(f"--params: {name} given twice (or with {clash[0]})")
        out += joints
    return tuple(n for n in PARAMETERS if n in out)


def describe_parameter(name: str) -> str:
    """``K1 [3, 300] 1/s (log)``: a dimension with its range and unit."""
    p: SweepParameter = PARAMETERS[name]
    r = SEARCH_RANGES[group_of(name)]
    unit = "" if p.unit in ("", "1") else f" {p.unit}"
    return f"{name} [{r.low:g}, {r.high:g}]{unit}{' (log)' if r.log else ''}"


@dataclass(frozen=True)
class Objective:
    """One objective of the search (minimized)."""

    name: str
    """Name on the command line and in the tables."""
    metric: str
    """The per-joint field of :class:`hha_experiments.metrics.JointMetrics` it is made of."""
    unit: str
    """SI unit of the metric."""
    floor: float
    """Smallest reference value divided by, in ``unit`` (see the module docstring)."""
    description: str
    """What it measures."""


#: The objectives ``--objectives`` takes, in this order.
OBJECTIVES: dict[str, Objective] = {
    o.name: o
    for o in (
        Objective("rms", "rms_error", "m", 1e-6, "RMS tracking error over 1..4 s"),
        Objective("chattering", "chattering", "N/s", 1.0, "TV(tau)/s from 1 s on"),
        Objective("overshoot", "overshoot", "m", 1e-6, "overshoot past zero error"),
        Objective("peak_thrust", "peak_thrust", "N", 1.0, "largest |tau|"),
    )
}
DEFAULT_OBJECTIVES: tuple[str, ...] = ("rms", "chattering", "overshoot")


def parse_objectives(names: Sequence[str]) -> tuple[str, ...]:
    """The objectives named, checked: at least one, known, no repeat (ValueError naming
    ``--objectives`` otherwise)."""
    if not names:
        raise ValueError("--objectives: name at least one objective")
    for name in names:
        if name not in OBJECTIVES:
            raise ValueError(
                f"--objectives: unknown objective {name!r}; allowed: {', '.join(OBJECTIVES)}"
            )
    if len(set(names)) != len(names):
        raise ValueError(f"--objectives: repeated names in {','.join(names)}")
    return tuple(names)


def objective_values(
    objectives: Sequence[str],
    metrics: Mapping[str, Sequence[float]],
    reference: Mapping[str, Sequence[float]],
) -> tuple[float, ...]:
    """Each objective: the worst joint's ``metric / max(reference, floor)``.

    metrics, reference: metric field -> the three joints' values (SI). A non-finite
    metric gives ``inf`` (such a run is infeasible anyway, see
    :func:`hha_experiments.tune.study.constraint_values`)."""
    out = []
    for name in objectives:
        o = OBJECTIVES[name]
        ratios = []
        for m, r in zip(metrics[o.metric], reference[o.metric], strict=True):
            scale = r if math.isfinite(r) and r > o.floor else o.floor
            ratios.append(m / scale if math.isfinite(m) else math.inf)
        out.append(max(ratios))
    return tuple(out)
