"""Running an SSP system (``hha build-ssp``) with this project's fixed-step master.

:func:`run_ssp` reads the SSD with fmpy's reader (``fmpy.ssp.ssd.read_ssd``, which also
validates it against the SSP 1.0 schema), instantiates every component FMU with
fmpy's ``FMU2Slave``, applies the SSD's parameter bindings (inline parameter sets on
the system, names ``component.variable``, and on components, names ``variable``),
then steps the loop at ``t = t0 + n h`` (never accumulated) in **Gauss-Seidel order,
controller first, then the plant**, as ``hha simulate`` does:

1. set each input of the controller from the output it is connected to (the plant's
   ``q``, ``dq`` at t), ``doStep(t, h)`` the controller: its outputs are the thrust
   computed from the sample at t;
2. set the plant's inputs (``tau``) from the controller's outputs, ``doStep(t, h)``.

So the thrust over [t, t + h] depends on the state at t, with no delay; with the same
FMUs and parameters the rows equal :func:`hha_experiments.cosim.run_cosimulation`'s. The
controller component is the one whose FMU has the model identifier ``HHAController``;
the others follow in SSD order. The step h is the controller's ``sample_period``.

The result is a :class:`hha_experiments.cosim.CosimResult` with the columns of ``hha
simulate`` (``qd`` is the controller's ``qref``, ``D`` the plant's ``D`` outputs or NaN
if it has none). A refused step ends the run with ``completed=False`` and the FMU's
log message; the FMUs are terminated, freed and their files removed in ``finally``.
"""

from __future__ import annotations

import contextlib
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hha_experiments.cosim import CosimConfig, CosimResult, StepObserver
from hha_experiments.results import RESULT_DTYPE
from hha_plant import Vector3

CONTROLLER_IDENTIFIER = "HHAController"
_J = (1, 2, 3)
#: Controller kinds by name, as the controller FMU's ``kind`` parameter numbers them.
KIND_NUMBERS: dict[str, int] = {"smc": 1, "smc-eso": 2, "fsmc-eso": 3}


@dataclass
class _Component:
    """One instantiated component FMU of the system."""

    name: str
    """Element name in the SSD."""
    fmu: Any
    """The ``fmpy.fmi2.FMU2Slave``."""
    variables: dict[str, Any]
    """Model variables by name (fmpy's ``ScalarVariable``)."""
    unzipdir: str
    """Where the FMU was extracted (removed at the end)."""
    model_identifier: str
    """The FMU's co-simulation model identifier."""
    inputs: list[tuple[str, str, str]] = field(default_factory=list)
    """(input name, source component, source output) per connected input."""
    batches: list[tuple[str, list[int], list[int]]] = field(default_factory=list)
    """(source component, its output references, this FMU's input references)."""
    log: list[str] = field(default_factory=list)
    """The FMU's log messages."""
    callbacks: Any = None
    """The FMI callbacks (kept alive as long as the instance)."""
    initialized: bool = False
    """True between initialization and terminate."""


def _typed(variable: Any, value: Any) -> Any:
    """``value`` (SSV text or a number) as the Python value of ``variable``'s FMI type."""
    if variable.type == "Real":
        return float(value)
    if variable.type in ("Integer", "Enumeration"):
        return int(value)
    if variable.type != "Boolean":
        raise ValueError(f"{variable.name}: unsupported variable type {variable.type}")
    if not isinstance(value, str):
        return bool(value)
    if value not in ("true", "false", "1", "0"):
        raise ValueError(f"{variable.name}: not a Boolean value: {value!r}")
    return value in ("true", "1")


def _set(component: _Component, name: str, value: Any) -> None:
    variable = component.variables.get(name)
    if variable is None:
        raise ValueError(f"component {component.name!r} has no variable {name!r}")
    vr, v = [variable.valueReference], _typed(variable, value)
    if variable.type == "Real":
        component.fmu.setReal(vr, [v])
    elif variable.type == "Boolean":
        component.fmu.setBoolean(vr, [v])
    else:
        component.fmu.setInteger(vr, [v])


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
        for binding in getattr(element, "parameterBindings", []):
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
        t_end = run.t_end if run.t_end is not None else _stop_time(ssd)
        config = CosimConfig(t_end=t_end, step=step, record=True)
        _initialize(components, values, config.t_start)
        order = [controller, *(c for c in components if c is not controller)]
        rows, completed, message = _loop(order, config, hook)
    finally:
        _free(components)
        shutil.rmtree(ssp_dir, ignore_errors=True)
    data = np.array(rows, dtype=RESULT_DTYPE) if rows else np.zeros(0, dtype=RESULT_DTYPE)
    name = {v: k for k, v in KIND_NUMBERS.items()}.get(int(values.get(
        f"{controller.name}.kind", 3)), "controller")  # fmt: skip
    return CosimResult(data, completed, message, name, config)


def _stop_time(ssd: Any) -> float:
    experiment = getattr(ssd, "defaultExperiment", None)
    stop = getattr(experiment, "stopTime", None) if experiment is not None else None
    return float(stop) if stop is not None else 4.0


def _instantiate(ssd: Any, ssp_dir: str, components: list[_Component]) -> None:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    for element in ssd.system.elements:
        if not hasattr(element, "source"):
            raise ValueError(f"SSD element {element.name!r} is not a component (nested "
                             "systems are not supported)")  # fmt: skip
        fmu_file = str(Path(ssp_dir) / element.source)
        md = read_model_description(fmu_file)
        unzipdir = extract(fmu_file)
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, instanceName=element.name,
                        modelIdentifier=md.coSimulation.modelIdentifier)  # fmt: skip
        component = _Component(element.name, fmu, {v.name: v for v in md.modelVariables},
                               unzipdir, md.coSimulation.modelIdentifier)  # fmt: skip
        components.append(component)
        log = component.log
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda _env, _name, _status, _category, message, log=log: log.append(
                message.decode("utf-8", "replace") if message else "")
        )  # fmt: skip
        callbacks.allocateMemory, callbacks.freeMemory = (
            defaultCallbacks.allocateMemory,
            defaultCallbacks.freeMemory,
        )
        component.callbacks = callbacks  # keep alive
        fmu.instantiate(callbacks=callbacks, loggingOn=True)  # else the FMUs drop messages
    by_name = {c.name: c for c in components}
    for connection in ssd.system.connections:
        end = by_name.get(connection.endElement)
        if end is None or connection.startElement not in by_name:
            raise ValueError(f"connection {connection} leaves the system (not supported)")
        end.inputs.append((connection.endConnector, connection.startElement,
                           connection.startConnector))  # fmt: skip
    for c in components:
        batches: dict[str, tuple[list[int], list[int]]] = {}
        for name, source, output in c.inputs:
            src, dst = batches.setdefault(source, ([], []))
            src.append(by_name[source].variables[output].valueReference)
            dst.append(c.variables[name].valueReference)
        c.batches = [(s, a, b) for s, (a, b) in batches.items()]


def _controller_of(components: list[_Component]) -> _Component:
    for c in components:
        if c.model_identifier == CONTROLLER_IDENTIFIER:
            return c
    raise ValueError(f"the SSP has no component with the FMU {CONTROLLER_IDENTIFIER}")


def _initialize(components: list[_Component], values: dict[str, Any], t0: float) -> None:
    by_name = {c.name: c for c in components}
    for c in components:
        c.fmu.setupExperiment(startTime=t0)
    for full_name, value in values.items():
        comp, _, var = full_name.partition(".")
        if comp not in by_name:
            raise ValueError(f"parameter {full_name!r}: no component {comp!r} in the SSP")
        _set(by_name[comp], var, value)
    from fmpy.fmi1 import FMICallException

    for c in components:
        try:
            c.fmu.enterInitializationMode()
            c.fmu.exitInitializationMode()
        except FMICallException as exc:
            detail = " ".join(m for m in c.log[-3:] if m) or str(exc)
            raise ValueError(f"{c.name} failed to initialize: {detail}") from exc
        c.initialized = True


def _reals(component: _Component, names: list[str]) -> list[float]:
    vrs = [component.variables[n].valueReference for n in names]
    return component.fmu.getReal(vrs)


def _loop(order: list[_Component], cfg: CosimConfig, hook: Any) -> tuple[list, bool, str]:
    from fmpy.fmi1 import FMICallException

    controller, plant = order[0], order[-1]
    has_d = "D1" in plant.variables
    by_name = {c.name: c for c in order}
    rows: list[tuple[float, ...]] = []
    h, t0, n_steps = cfg.step, cfg.t_start, cfg.n_steps
    for n in range(n_steps + 1):  # type: ignore[operator]
        t = t0 + n * h
        for component in order:
            if component is plant and n == n_steps:
                break  # the last row needs the controller's output only
            _set_inputs(component, by_name)
            try:
                component.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            except FMICallException as exc:
                detail = " ".join(m for m in component.log[-3:] if m) or str(exc)
                return rows, False, f"stopped: {component.name} refused the step at " \
                                    f"t = {t:.6f} s ({detail})"  # fmt: skip
            if component is controller:
                rows.append(_row(t, controller, plant, has_d))
        if hook is not None:
            hook(n, t)
    return rows, True, "completed"


def _set_inputs(component: _Component, by_name: dict[str, _Component]) -> None:
    """Copy the connected outputs to ``component``'s inputs (one get/set per source)."""
    for source, src_vrs, dst_vrs in component.batches:
        component.fmu.setReal(dst_vrs, by_name[source].fmu.getReal(src_vrs))


def _row(t: float, controller: _Component, plant: _Component, has_d: bool) -> tuple[float, ...]:
    q_dq = _reals(plant, [f"{p}{j}" for p in ("q", "dq") for j in _J])
    d: list[float] | Vector3 = _reals(plant, [f"D{j}" for j in _J]) if has_d else (math.nan,) * 3
    c = _reals(controller, [f"{p}{j}" for p in ("qref", "e", "tau", "S", "z3", "lambda")
                            for j in _J])  # fmt: skip
    return (t, *q_dq, *c[0:3], *c[3:6], *c[6:9], *c[9:12], *c[12:15], *d, *c[15:18])


def _free(components: list[_Component]) -> None:
    for c in components:
        if c.initialized:
            with contextlib.suppress(Exception):
                c.fmu.terminate()
        with contextlib.suppress(Exception):
            c.fmu.freeInstance()
        shutil.rmtree(c.unzipdir, ignore_errors=True)
