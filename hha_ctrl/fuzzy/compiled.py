"""The C binding of the hot path: which core computes the scheduler's lambdas for three
joints, the Python :meth:`~hha_ctrl.fuzzy.hot_path.HotPathTable.joint` or its C twin
``hha_ctrl/c/hha_fuzzy.c`` (``HHA_CTRL_CORE``, :mod:`hha_ctrl.native`).

:func:`fuzzy_spec` copies the public frozen :class:`~hha_ctrl.fuzzy.hot_path.HotPathTable`
field by field into the C struct ``hha_fuzzy`` (:class:`hha_ctrl.native.FuzzySpec`);
:func:`compiled_lambdas` calls the library with it. Not mutation-tested (as ``native.py``):
the mutation runs hold the Python reference, with ``HHA_CTRL_CORE=python``; this binding is
held to it bit for bit by ``tests/test_ctrl_native.py``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence

from hha_ctrl import native
from hha_ctrl.fuzzy.exact import PartitionCentroid
from hha_ctrl.fuzzy.hot_path import HotPathTable
from hha_plant.compiled import compiled_library

#: lambda (m/s^2) per joint from errors e (m) and error rates e' (m/s).
Lambdas = Callable[[Sequence[float], Sequence[float]], tuple[float, ...]]


def fuzzy_spec(table: HotPathTable) -> native.FuzzySpec | None:
    """The C struct ``hha_fuzzy`` of ``table``, or None if it does not fit
    (:data:`hha_ctrl.native.MAX_SETS` sets per variable)."""
    rules = table.rules
    if max(table.n_terms, len(rules), len(rules[0])) > native.MAX_SETS:
        return None
    e, r = table.error, table.rate
    spec = native.FuzzySpec(
        native.FuzzyGrid(e.lo, e.hi, e.inv_step, e.last),
        native.FuzzyGrid(r.lo, r.hi, r.inv_step, r.last),
        table.n_terms,
    )
    for j, row in enumerate(rules):
        spec.rules[j][: len(row)] = row
    centroid = table.centroid
    if isinstance(centroid, PartitionCentroid):
        spec.kind = native.PARTITION
        for name in ("width", "p_coef", "q_coef", "gap", "gap_moment"):
            values = getattr(centroid, name)
            getattr(spec, name)[: len(values)] = values
    else:
        spec.kind = native.TRANSLATE
        spec.peaks[: len(centroid.peaks)] = centroid.peaks
        for name in ("wl", "wr", "inv_sum", "x_share", "lo", "hi", "inv_wl", "inv_wr"):
            setattr(spec, name, getattr(centroid, name))
    return spec


def compiled_lambdas(table: HotPathTable | None) -> Lambdas | None:
    """``table``'s lambdas for three joints in C, or None (then Python runs): no hot path,
    the core is ``python`` (``HHA_CTRL_CORE``), the table does not fit the C struct, or the
    library is unusable (``auto``: one warning; ``c``: ``CoreUnavailableError``)."""
    if table is None:
        return None
    library = compiled_library(
        native.requested_core(), native.fuzzy_library, "the fuzzy scheduler's exact hot path"
    )
    if library is None:
        return None
    spec = fuzzy_spec(table)
    if spec is None:
        return None
    inputs, out = (ctypes.c_double * 6)(), (ctypes.c_double * 3)()
    call = library.hha_fuzzy_lambda3
    args = (ctypes.byref(spec), ctypes.byref(inputs), ctypes.byref(out))
    python = table.joint

    def evaluate(e: Sequence[float], de: Sequence[float]) -> tuple[float, ...]:
        inputs[0:3] = e
        inputs[3:6] = de
        if call(*args):  # a NaN input or no area: Python raises its own error
            return tuple(map(python, e, de))
        return (out[0], out[1], out[2])

    return evaluate
