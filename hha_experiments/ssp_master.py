"""Running an SSP system (``hha build-ssp``) with this project's fixed-step master.

:func:`run_ssp` reads the SSD with fmpy's reader (``fmpy.ssp.ssd.read_ssd``, which also
validates it against the SSP 1.0 schema), opens every component FMU as an
:class:`~hha_experiments.fmu_session.FmuSession`, applies the SSD's parameter bindings
(inline parameter sets on the system, names ``component.variable``, and on components,
names ``variable``),
then steps the loop at ``t = t0 + n h`` (never accumulated) in **Gauss-Seidel order,
controller first, then the plant**, as ``hha simulate`` does:

1. set each input of the controller from the output it is connected to (the plant's
   ``q``, ``dq`` at t), ``doStep(t, h)`` the controller: its outputs are the thrust
   computed from the sample at t;
2. set the plant's inputs (``tau``) from the controller's outputs, ``doStep(t, h)``.

So the thrust over [t, t + h] depends on the state at t, with no delay; with the same
FMUs and parameters the rows equal :func:`hha_experiments.cosim.run_cosimulation`'s. The
controller component is the one whose FMU has the model identifier ``HHAController``
(or ``HHAController_native``); the others follow in SSD order. The step h is the
controller's ``sample_period``.

The result is a :class:`hha_experiments.cosim.CosimResult` with the columns of ``hha
simulate`` (``qd`` is the controller's ``qref``, ``D`` the plant's ``D`` outputs or NaN
if it has none). A refused step ends the run with ``completed=False`` and the FMU's
log message; the FMUs are terminated, freed and their files removed in ``finally``.
"""

from __future__ import annotations

import math
import shutil
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np

from hha_experiments.cosim import CosimConfig, CosimResult, StepObserver
from hha_experiments.fmu_session import FmuCallError, FmuSession
from hha_experiments.results import RESULT_DTYPE, pack_row
from hha_plant import Vector3
from hha_vocabulary import CONTROLLER_KINDS

CONTROLLER_IDENTIFIER = "HHAController"
#: The controller FMUs' model identifiers (pythonfmu, native C).
CONTROLLER_IDENTIFIERS = (CONTROLLER_IDENTIFIER, "HHAController_native")
_J = (1, 2, 3)
#: Controller kinds by name, as the controller FMU's ``kind`` parameter numbers them.
KIND_NUMBERS: dict[str, int] = CONTROLLER_KINDS


@dataclass
class _Component:
    """One component FMU of the system, opened as an :class:`FmuSession`."""

    name: str
    """Element name in the SSD."""
    session: FmuSession
    """The extracted, instantiated FMU."""
    inputs: list[tuple[str, str, str]] = field(default_factory=list)
    """(input name, source component, source output) per connected input."""
    reads: dict[str, int] = field(default_factory=dict)
    """Outputs read after each step (connected or recorded), by name -> position in
    ``buffer``."""
    read_vrs: Any = None
    """Their value references, a ctypes array."""
    buffer: Any = None
    """Their values after the last step (or initialization), a ctypes double array."""
    feeds: list[tuple[_Component, list[int], Any, Any]] = field(default_factory=list)
    """Per source: (source, positions in its buffer, this FMU's input references and a
    value array, both ctypes)."""

    @property
    def variables(self) -> dict[str, Any]:
        """Model variables by name (fmpy's ``ScalarVariable``)."""
        return self.session.variables


def ssd_parameters(ssd: Any) -> dict[str, Any]:
    """The SSD's parameter values as ``component.variable`` -> value text (system-level
    bindings with dotted names, then component-level bindings)."""
    out: dict[str, Any] = {}
    for binding in ssd.system.parameterBindings:
        prefix = binding.prefix or ""
        for pset in binding.parameterValues:
            for p in pset.parameters:
                out[prefix + p.name] = p.value
    for element in ssd.system.elements:
        for binding in getattr(element, "parameterBindings", []):  # none: a signal dictionary
            for pset in binding.parameterValues:
                for p in pset.parameters:
                    out[f"{element.name}.{(binding.prefix or '')}{p.name}"] = p.value
    return out


@dataclass(frozen=True)
class SspRun:
    """What to run: overrides of the SSD's parameters and the time span."""

    controller: str | None = None
    """Controller kind name (smc, smc-eso, fsmc-eso) for the controller's ``kind``; None =
    the SSD's value."""
    t_end: float | None = None
    """End time, s; None = the SSD's DefaultExperiment stopTime (4 s if absent)."""
    step: float | None = None
    """Communication step = the controller's sample_period, s; None = the SSD's value."""
    parameters: dict[str, Any] = field(default_factory=dict)
    """Further ``component.variable`` -> value overrides."""

    def __post_init__(self) -> None:
        if self.controller is not None and self.controller not in KIND_NUMBERS:
            raise ValueError(f"unknown controller {self.controller!r}; choose one of "
                             f"{tuple(KIND_NUMBERS)}")  # fmt: skip
        for name in ("t_end", "step"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SspRun.{name} must be a finite number > 0 s, got {v!r}")


def run_ssp(
    ssp_path: Path | str, run: SspRun | None = None, hook: StepObserver | None = None
) -> CosimResult:
    """Run the SSP at ``ssp_path`` (see the module docstring); ``hook(n, t)`` is called
    after every step (the co-simulation master's observer, e.g. a progress bar)."""
    from fmpy import extract
    from fmpy.ssp.ssd import read_ssd

    run = run or SspRun()
    path = Path(ssp_path)
    if not path.is_file():
        raise ValueError(f"no SSP file at {path}")
    try:
        ssd = read_ssd(str(path))
    except Exception as exc:  # lxml / schema / zip errors: one line for the user
        raise ValueError(f"{path} is not a valid SSP: {exc}") from exc
    values = ssd_parameters(ssd)
    ssp_dir = extract(str(path))
    components: list[_Component] = []
    try:
        _instantiate(ssd, ssp_dir, components)
        controller = _controller_of(components)
        if run.controller is not None:
            values[f"{controller.name}.kind"] = KIND_NUMBERS[run.controller]
        if run.step is not None:
            values[f"{controller.name}.sample_period"] = run.step
        values.update(run.parameters)
        step = float(values.get(f"{controller.name}.sample_period",
                                controller.variables["sample_period"].start))  # fmt: skip
        t_end = run.t_end if run.t_end is not None else _stop_time(Path(ssp_dir))
        config = CosimConfig(t_end=t_end, step=step)
        _initialize(components, values, config.t_start)
        order = [controller, *(c for c in components if c is not controller)]
        data, completed, message = _loop(order, config, hook)
    finally:
        _free(components)
        shutil.rmtree(ssp_dir, ignore_errors=True)
    kind = values.get(f"{controller.name}.kind", controller.variables["kind"].start)
    name = {v: k for k, v in KIND_NUMBERS.items()}.get(int(kind), "controller")
    return CosimResult(data, completed, message, name, config)


def _stop_time(ssp_dir: Path) -> float:
    """The SSD's ``DefaultExperiment`` stopTime, s (4 s without one), from the SSP's
    extracted folder ``ssp_dir``. Read here: fmpy 0.3.32's ``read_ssd`` leaves the element
    out (its ``defaultExperiment`` is always None); the schema has checked the SSD, so
    stopTime is a number if present."""
    from fmu.ssp import SSD_NAME, SSD_NAMESPACE

    root = ET.parse(ssp_dir / SSD_NAME).getroot()
    experiment = root.find(f"{{{SSD_NAMESPACE}}}DefaultExperiment")
    stop = experiment.get("stopTime") if experiment is not None else None
    return float(stop) if stop is not None else 4.0


def _instantiate(ssd: Any, ssp_dir: str, components: list[_Component]) -> None:
    for element in ssd.system.elements:
        if not hasattr(element, "source"):
            raise ValueError(f"SSD element {element.name!r} is not a component (nested "
                             "systems and signal dictionaries are not supported)")  # fmt: skip
        session = FmuSession(Path(ssp_dir) / element.source, instance_name=element.name)
        components.append(_Component(element.name, session))
    by_name = {c.name: c for c in components}
    for connection in ssd.system.connections:
        end = by_name.get(connection.endElement)
        if end is None or connection.startElement not in by_name:
            raise ValueError(f"connection {connection} leaves the system (not supported)")
        end.inputs.append((connection.endConnector, connection.startElement,
                           connection.startConnector))  # fmt: skip


def _controller_of(components: list[_Component]) -> _Component:
    for c in components:
        if c.session.model_identifier in CONTROLLER_IDENTIFIERS:
            return c
    raise ValueError(f"the SSP has no component with the FMU {' or '.join(CONTROLLER_IDENTIFIERS)}")


def _initialize(components: list[_Component], values: dict[str, Any], t0: float) -> None:
    by_name = {c.name: c for c in components}
    start: dict[str, dict[str, Any]] = {c.name: {} for c in components}
    for full_name, value in values.items():
        comp, _, var = full_name.partition(".")
        if comp not in by_name:
            raise ValueError(f"parameter {full_name!r}: no component {comp!r} in the SSP")
        if var not in by_name[comp].variables:
            raise ValueError(f"component {comp!r} has no variable {var!r}")
        start[comp][var] = value
    for c in components:
        try:
            c.session.initialize(t0, start[c.name])
        except FmuCallError as exc:
            raise ValueError(f"{c.name} failed to initialize: {exc}") from exc


_PLANT_ROW = tuple(f"{p}{j}" for p in ("q", "dq") for j in _J)
#: The controller's recorded outputs (``<name>1..3``), in the order of the row's columns.
_CONTROLLER_OUTPUTS = ("qref", "e", "tau", "S", "z3", "lambda")
_CONTROLLER_ROW = tuple(f"{p}{j}" for p in _CONTROLLER_OUTPUTS for j in _J)


def _prepare(order: list[_Component]) -> None:
    """Each component's reads (its connected outputs, and the recorded ones of the plant
    and the controller) and feeds, as ctypes arrays made once: a step then costs one
    fmi2GetReal and one fmi2SetReal per component and source."""
    import ctypes

    controller, plant = order[0], order[-1]
    by_name = {c.name: c for c in order}
    recorded = {controller.name: _CONTROLLER_ROW,
                plant.name: _PLANT_ROW + tuple(n for n in ("D1", "D2", "D3")
                                               if n in plant.variables)}  # fmt: skip
    for c in order:
        names = [o for d in order for _, s, o in d.inputs if s == c.name]
        for name in (*names, *recorded.get(c.name, ())):
            c.reads.setdefault(name, len(c.reads))
        vrs = [c.variables[n].valueReference for n in c.reads]
        c.read_vrs, c.buffer = (ctypes.c_uint * len(vrs))(*vrs), (ctypes.c_double * len(vrs))()
    for c in order:
        feeds: dict[str, tuple[list[int], list[int]]] = {}
        for name, source, output in c.inputs:
            positions, inputs = feeds.setdefault(source, ([], []))
            positions.append(by_name[source].reads[output])
            inputs.append(c.variables[name].valueReference)
        c.feeds = [(by_name[s], pos, (ctypes.c_uint * len(vr))(*vr), (ctypes.c_double * len(vr))())
                   for s, (pos, vr) in feeds.items()]  # fmt: skip


def _read(c: _Component) -> None:
    slave = c.session.slave
    slave.fmi2GetReal(slave.component, c.read_vrs, len(c.reads), c.buffer)


def _feed(c: _Component) -> None:
    """Copy the connected outputs (read after the source's last step) to ``c``'s inputs."""
    slave = c.session.slave
    for source, positions, vrs, values in c.feeds:
        buffer = source.buffer
        for i, p in enumerate(positions):
            values[i] = buffer[p]
        slave.fmi2SetReal(slave.component, vrs, len(positions), values)


def _loop(order: list[_Component], cfg: CosimConfig, hook: Any) -> tuple[np.ndarray, bool, str]:
    controller, plant = order[0], order[-1]
    _prepare(order)
    for c in order:
        _read(c)
    row = _row_writer(controller, plant)
    rows = np.zeros(cfg.n_steps + 1, dtype=RESULT_DTYPE)  # type: ignore[operator]
    buffer = memoryview(rows).cast("B")
    k = 0
    h, t0, n_steps = cfg.step, cfg.t_start, cfg.n_steps
    for n in range(n_steps + 1):  # type: ignore[operator]
        t = t0 + n * h
        for component in order:
            if component is plant and n == n_steps:
                break  # the last row needs the controller's output only
            _feed(component)
            try:
                component.session.do_step(t, h)
            except FmuCallError:
                detail = component.session.problems(at_least=0) or "no message"
                return rows[:k], False, f"stopped: {component.name} refused the step at " \
                                    f"t = {t:.6f} s ({detail})"  # fmt: skip
            _read(component)
            if component is controller:
                row(buffer, k, t)
                k += 1
        if hook is not None:
            hook(n, t)
    return rows[:k], True, "completed"


def _row_writer(controller: _Component, plant: _Component) -> Any:
    """``row(buffer, k, t)``: row ``k`` from the buffers (the plant's q, dq (and D) at t,
    the controller's outputs of the sample at t), each triple by one ``itemgetter``."""

    def triple(c: _Component, name: str) -> itemgetter[Any]:
        return itemgetter(*(c.reads[f"{name}{j}"] for j in _J))

    q, dq = triple(plant, "q"), triple(plant, "dq")
    qd, e, tau, s, z3, lam = (triple(controller, n) for n in _CONTROLLER_OUTPUTS)
    d = triple(plant, "D") if "D1" in plant.reads else None
    nan: Vector3 = (math.nan, math.nan, math.nan)

    def row(buffer: memoryview, k: int, t: float) -> None:
        pb, cb = plant.buffer, controller.buffer
        pack_row(buffer, k, t, q(pb), dq(pb), qd(cb), e(cb), tau(cb), s(cb), z3(cb),
                 nan if d is None else d(pb), lam(cb))  # fmt: skip

    return row


def _free(components: list[_Component]) -> None:
    for c in components:
        c.session.close()
