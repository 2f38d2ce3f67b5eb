"""The compiled closed loop: a whole run of plant plus controller as one C call.

``hha_experiments/c/hha_loop.c`` sequences the plant step of ``hha_plant/c/hha_step.c``
(what ``HHA_native.fmu`` runs in ``fmi2DoStep``) and the control law of
``hha_ctrl/c/hha_controller.c`` (the C twin of
:class:`hha_ctrl.controllers.SlidingModeController`) in the order of the co-simulation
master (:class:`hha_experiments.cosim.CoSimulation`): the same substeps, sample-and-hold,
stroke and divergence rules, so that a run gives the FMU co-simulation's rows bit for bit
(``tests/test_engine.py`` holds them together). It is built from those same sources,
with no second copy of the law or the plant, into :data:`ENGINE_LIBRARY` by
``hha build-core``.

:func:`run_compiled` runs one :class:`~hha_experiments.cosim.CosimConfig` scenario with one
controller and returns a :class:`CompiledRun`: the rows (``RESULT_DTYPE``) and, if asked,
the case's :class:`~hha_experiments.metrics.JointMetrics` from accumulators filled in C
while the loop runs (``rows=False`` writes no rows at all: what a sweep wants).

The controller's parameters reach C as the controller FMU's parameter values
(:func:`law_values`); the observer's matrices are Python's own (``discretize``, scipy's
``expm`` for the zero-order hold), handed over as they are. The compiled engine runs the
paper trajectory with the arm as the nominal model (its payload and mass scale free) and
the fuzzy presets (reading/shape, ``fuzzy_scale``); anything else is refused with one line.
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hha_ctrl import native_law
from hha_ctrl.config import ControllerConfig, apply_overrides
from hha_ctrl.controllers import SlidingModeController
from hha_ctrl.eso import EsoConfig, UnstableObserverWarning, discretize
from hha_ctrl.fuzzy import SHAPES, FuzzySchedulerConfig, reading_names
from hha_ctrl.trajectory import paper_trajectory
from hha_experiments import metrics
from hha_experiments.cosim import CosimConfig, CosimResult
from hha_experiments.results import RESULT_DTYPE
from hha_plant import ArmParams
from hha_plant.compiled import BUILD_HINT, build_inputs, load_library
from hha_plant.native_core import FailureStruct, NativeCore, library_name
from hha_plant.validators import ParameterError, outside_stroke
from hha_vocabulary import CONTROLLER_NAMES

#: The engines a sweep or a single run can use.
ENGINES = ("compiled", "fmu")
#: The loop's own C sources and headers.
SOURCE_DIR = Path(__file__).resolve().parent / "c"
ENGINE_C_FILES = (SOURCE_DIR / "hha_loop.c", *native_law.LAW_C_FILES)
INCLUDE_DIRS = (SOURCE_DIR, *native_law.INCLUDE_DIRS)
#: Where ``hha build-core`` puts the compiled loop.
ENGINE_LIBRARY = (
    Path(__file__).resolve().parent / "_build" / library_name().replace("hha_step", "hha_loop")
)
#: hha_loop_result.status values (hha_loop.h: HHA_LOOP_COMPLETED, ...).
COMPLETED, NOT_FINITE, LEFT_STROKE, THRUST, HELD, REFUSED = range(6)
_D3, _D6, _L3 = ctypes.c_double * 3, ctypes.c_double * 6, ctypes.c_long * 3


class LoopConfig(ctypes.Structure):
    """``hha_loop_config`` of hha_loop.h."""

    _fields_ = [
        ("t0", ctypes.c_double), ("h", ctypes.c_double), ("n_steps", ctypes.c_long),
        ("substeps", ctypes.c_int), ("x0", _D6), ("lo", _D3), ("hi", _D3),
    ]  # fmt: skip


class LoopResult(ctypes.Structure):
    """``hha_loop_result``."""

    _fields_ = [
        ("status", ctypes.c_int), ("rows", ctypes.c_long), ("t", ctypes.c_double),
        ("joint", ctypes.c_int), ("step_code", ctypes.c_int), ("failure", FailureStruct),
        ("x", _D6), ("tau", _D3), ("why", ctypes.c_char * 256),
    ]  # fmt: skip


class Sum(ctypes.Structure):
    """``hha_sum``: a compensated sum (value ``s + c``)."""

    _fields_ = [("s", ctypes.c_double), ("c", ctypes.c_double)]


class LoopSums(ctypes.Structure):
    """``hha_loop_sums``: the metric accumulators."""

    _fields_ = [
        ("t0", ctypes.c_double), ("h", ctypes.c_double), ("t_end", ctypes.c_double),
        ("band", ctypes.c_double), ("after", ctypes.c_double), ("w_lo", ctypes.c_double),
        ("w_hi", ctypes.c_double), ("observed", ctypes.c_int), ("rows", ctypes.c_long),
        ("e0", _D3), ("peak", _D3), ("peak_rows", ctypes.c_long), ("far", _D3),
        ("last_out", _L3), ("peak_tau", _D3), ("e2", Sum * 3), ("est2", Sum * 3),
        ("window", ctypes.c_long), ("energy", Sum * 3), ("chat", Sum * 3),
        ("tau_prev", _D3), ("t_prev", ctypes.c_double), ("chat_prev", ctypes.c_int),
    ]  # fmt: skip


_LIBRARY: list[ctypes.CDLL] = []


def engine_library() -> ctypes.CDLL | str:
    """The compiled loop (:data:`ENGINE_LIBRARY`), or why it cannot be used (one line)."""
    if _LIBRARY:
        return _LIBRARY[0]
    library = load_library(ENGINE_LIBRARY, build_inputs(ENGINE_C_FILES, INCLUDE_DIRS))
    if isinstance(library, str):
        return f"the compiled engine is not available: {library}; {BUILD_HINT}"
    for name in ("config", "result", "sums"):
        getattr(library, f"hha_loop_{name}_size").restype = ctypes.c_size_t
    sizes = {"config": LoopConfig, "result": LoopResult, "sums": LoopSums}
    for name, struct in sizes.items():
        if getattr(library, f"hha_loop_{name}_size")() != ctypes.sizeof(struct):
            return f"{ENGINE_LIBRARY} does not match hha_experiments/engine.py's structs"
    library.hha_controller_size.restype = ctypes.c_size_t
    library.hha_plant_size.restype = ctypes.c_size_t
    library.hha_loop_run.restype = ctypes.c_int
    library.hha_loop_run.argtypes = [ctypes.c_void_p] * 7
    library.hha_controller_init.restype = ctypes.c_int
    _LIBRARY.append(library)
    return library


def engine_problem() -> str | None:
    """None when the compiled engine can run here, else why not (one line)."""
    library = engine_library()
    return library if isinstance(library, str) else None


def default_engine() -> str:
    """``compiled`` when it is built here, else ``fmu``."""
    return "compiled" if engine_problem() is None else "fmu"


def engine_sources() -> tuple[Path, tuple[Path, ...], tuple[Path, ...]]:
    """(library, C sources, include folders) of the compiled loop, for ``hha build-core``."""
    return ENGINE_LIBRARY, ENGINE_C_FILES, INCLUDE_DIRS


# --------------------------------------------------------------------------- the law


@functools.lru_cache(maxsize=256)
def _preset(reading: str, shape: str, scale: float) -> FuzzySchedulerConfig:
    """The scheduler of preset ``reading/shape`` with the ``fuzzy_scale`` override."""
    base = ControllerConfig(
        switching=FuzzySchedulerConfig.from_reading(reading, shape), observer=EsoConfig()
    )
    scaled = apply_overrides(base, {"fuzzy_scale": scale}) if scale != 1.0 else base
    return scaled.fuzzy  # type: ignore[return-value]


def _fuzzy_values(fuzzy: FuzzySchedulerConfig, scale: float) -> dict[str, object]:
    """The law's fuzzy parameters (reading, shape, fuzzy_scale) of the scheduler ``fuzzy``:
    the preset whose sets, scaled by ``scale`` (or by the ratio of the universes), are
    exactly ``fuzzy``'s; ParameterError when none is."""
    for r, reading in enumerate(reading_names(), start=1):
        for s, shape in enumerate(SHAPES, start=1):
            lo, hi, n = _preset(reading, shape, 1.0).output.universe
            for k in (scale, fuzzy.output.universe[1] / hi):
                if not (
                    math.isfinite(k) and k > 0 and fuzzy.output.universe == (lo * k, hi * k, n)
                ):
                    continue  # cheap test first: fuzzy_scale scales the universe this way
                if _preset(reading, shape, k) == fuzzy:
                    return {"fuzzy_reading": r, "fuzzy_shape": s, "fuzzy_scale": k}
    raise ParameterError(
        "controller", "the compiled engine runs the fuzzy presets (reading/shape and "
        "fuzzy_scale) with the exact centroid only; run this scheduler with --engine fmu",
    )  # fmt: skip


@functools.cache
def default_arm() -> ArmParams:
    """``ArmParams()``, made once (its construction checks the whole stroke box: about a
    millisecond, which a sweep case would otherwise pay several times)."""
    return ArmParams()


def _nominal_values(nominal: object) -> dict[str, object]:
    """The law's nominal-model parameters: the arm of default geometry, payload and mass
    scale free (ParameterError for another model)."""
    if nominal is default_arm():
        return {"nominal_model": 1, "nominal_payload_mass": 0.0, "nominal_mass_scale": 1.0}
    if isinstance(nominal, ArmParams):
        same = default_arm().replace(
            payload_mass=nominal.payload_mass, mass_scale=nominal.mass_scale,
            disturbance_gain=nominal.disturbance_gain,
        )  # fmt: skip
        if same == nominal:
            return {"nominal_model": 1, "nominal_payload_mass": nominal.payload_mass,
                    "nominal_mass_scale": nominal.mass_scale}  # fmt: skip
    raise ParameterError(
        "nominal", "the compiled engine's controller believes the arm (its payload and mass "
        f"scale free), not {type(nominal).__name__}; run this one with --engine fmu",
    )  # fmt: skip


def law_values(
    config: ControllerConfig, step: float, nominal: object = None, fuzzy_scale: float = 1.0
) -> dict[str, object]:
    """The controller FMU's parameter values (``hha_ctrl.native_law``) of ``config`` at the
    step h (s) believing ``nominal`` (default ``ArmParams()``); ``fuzzy_scale``: the
    ``fuzzy_scale`` override the scheduler was made with (a hint; 1 = none)."""
    values: dict[str, object] = {
        "kind": CONTROLLER_NAMES.index(config.name) + 1, "sample_period": float(step),
        "boundary_layer": float(config.boundary_layer),
        **_nominal_values(default_arm() if nominal is None else nominal),
    }  # fmt: skip
    for j in range(3):
        values[f"surface_gain{j + 1}"] = config.surface_gain[j]
        values[f"reaching_gain{j + 1}"] = config.reaching_gain[j]
        if config.fixed_gain is not None:
            name = "switching_gain_smc" if config.observer is None else "switching_gain_smc_eso"
            values[f"{name}{j + 1}"] = config.fixed_gain[j]
    if config.observer is not None:
        eso_bandwidth = config.observer.eso_bandwidth
        if any(w is None for w in eso_bandwidth):
            raise ParameterError(
                "observer", "the compiled engine runs observers in bandwidth form "
                "(3 w0, 3 w0^2, w0^3) only; run these gains with --engine fmu",
            )  # fmt: skip
        values.update({f"eso_bandwidth{j + 1}": w for j, w in enumerate(eso_bandwidth)})
        values["eso_discretization"] = ("euler", "zoh").index(config.observer.discretization) + 1
    if config.fuzzy is not None:
        values.update(_fuzzy_values(config.fuzzy, fuzzy_scale))
    return values


#: Initialized controllers kept by :func:`_law` (oldest dropped first).
MAX_LAW_IMAGES = 256
_LAW_IMAGES: dict[tuple[str, str, str, str], tuple[bytes, int, str]] = {}


def _law(library: ctypes.CDLL, config: ControllerConfig, step: float, nominal: object,
         fuzzy_scale: float) -> ctypes.Array:  # fmt: skip
    """A fresh ``hha_controller`` of ``config`` (init's refusal raises ParameterError, its
    warning is warned as the Python warns it), with Python's own observer matrices."""
    key = (repr(config), repr(step), repr(nominal), repr(fuzzy_scale))  # exact: -0.0, 0.0
    found = _LAW_IMAGES.get(key)
    if found is None:
        if len(_LAW_IMAGES) >= MAX_LAW_IMAGES:
            _LAW_IMAGES.pop(next(iter(_LAW_IMAGES)))
        found = _LAW_IMAGES[key] = _law_image(library, config, step, nominal, fuzzy_scale)
    image, code, why = found
    if code == native_law.ERROR:
        raise ParameterError("controller", why)
    if code == native_law.WARNING:
        warnings.warn(why, UnstableObserverWarning, stacklevel=3)
    return ctypes.create_string_buffer(image, len(image))


def _law_image(library: ctypes.CDLL, config: ControllerConfig, step: float, nominal: object,
               fuzzy_scale: float) -> tuple[bytes, int, str]:  # fmt: skip
    """(the bytes of the ``hha_controller`` that init made, before its first step, init's
    code, its message). :func:`_law` keeps them per controller (by the exact repr of its
    arguments), so that a sweep's cases of one controller share one init: a copy of the
    bytes is the controller init would make again (deterministic C, no pointers in it)."""
    params = native_law.params_from_values(library, law_values(config, step, nominal, fuzzy_scale))
    memory = ctypes.create_string_buffer(library.hha_controller_size())
    why = ctypes.create_string_buffer(1024)
    code = library.hha_controller_init(memory, ctypes.byref(params), why, 1024)
    if code != native_law.ERROR and config.observer is not None:
        kind = config.observer.discretization
        flat = [
            x
            for o in (discretize(g, step, kind) for g in config.observer.gains)
            for x in (*o.ad[0], *o.ad[1], *o.ad[2], *o.bd[0], *o.bd[1], *o.bd[2])
        ]
        library.hha_controller_set_observer_matrices(memory, (ctypes.c_double * 45)(*flat))
    return memory.raw, code, why.value.decode()


# --------------------------------------------------------------------------- the run


@dataclass(frozen=True)
class CompiledRun:
    """What :func:`run_compiled` gives."""

    result: CosimResult
    """The run as the co-simulation reports it (``data`` empty when rows were not kept)."""
    t_reached: float
    """Time of the last step recorded, s (nan: none)."""
    metrics: tuple[metrics.JointMetrics, ...] | None
    """Joints 1..3 of a completed run when metrics were asked for (from C's accumulators),
    else None."""


def _library() -> ctypes.CDLL:
    library = engine_library()
    if isinstance(library, str):
        raise OSError(library)
    return library


@functools.cache
def _core(library: ctypes.CDLL) -> NativeCore:
    return NativeCore(library, ENGINE_LIBRARY)


def _plant(library: ctypes.CDLL, p: ArmParams) -> ctypes.Array:
    """The library's ``hha_plant`` of ``p`` (the default arm's made once)."""
    return _default_plant(library) if p is default_arm() else _core(library).plant(p)


@functools.cache
def _default_plant(library: ctypes.CDLL) -> ctypes.Array:
    return _core(library).plant(default_arm())


def _sums(cfg: CosimConfig, n_steps: int, observed: bool) -> LoopSums:
    """Accumulators with metrics.py's windows for the run ``cfg``."""
    sums = LoopSums(
        t0=cfg.t_start, h=cfg.step, t_end=cfg.t_start + n_steps * cfg.step,
        band=metrics.SETTLING_BAND, after=metrics.PEAK_AFTER, w_lo=metrics.WINDOW[0],
        w_hi=metrics.WINDOW[1], observed=int(observed),
    )  # fmt: skip
    sums.last_out[:] = [-1, -1, -1]
    return sums


def _joint_metrics(
    library: ctypes.CDLL, sums: LoopSums, name: str
) -> tuple[metrics.JointMetrics, ...]:
    out = (ctypes.c_double * 24)()
    library.hha_loop_metrics(ctypes.byref(sums), out)
    names = [f.name for f in dataclasses.fields(metrics.JointMetrics)][2:]
    return tuple(
        metrics.JointMetrics(name, j + 1, **{n: out[3 * k + j] for k, n in enumerate(names)})
        for j in range(3)
    )


def _scenario(cfg: CosimConfig, step: float) -> tuple[int, ArmParams]:
    """(steps, plant) of ``cfg``, checked as the co-simulation and the FMU check them."""
    n = cfg.n_steps
    if n is None:
        raise ParameterError("t_end", "the compiled engine runs to a finite t_end")
    if abs(step - cfg.step) > 1e-12 * cfg.step:
        raise ParameterError(
            "controller", f"controller step {step:g} s differs from the communication step "
            f"{cfg.step:g} s; build the controller with step={cfg.step:g}",
        )  # fmt: skip
    reals = cfg.plant.reals()
    plant = default_arm().replace(**reals) if reals else default_arm()
    joint = outside_stroke(cfg.initial_position, plant.stroke_ranges)
    if joint is not None:
        lo, hi = plant.stroke_ranges[joint]
        raise ParameterError(
            "plant", f"the start values are refused: q{joint + 1}_0 = "
            f"{cfg.initial_position[joint]!r} m is outside the stroke range [{lo!r}, {hi!r}] m",
        )  # fmt: skip
    return n, plant


def _stroke_text(j: int, q: float, p: ArmParams, t: float) -> str:
    lo, hi = p.stroke_ranges[j]
    return (f"q{j + 1} = {q:.6f} m left the stroke range [{lo}, {hi}] m of slip tube "
            f"S{j + 1} at t = {t:.6f} s")  # fmt: skip


def _refusal(r: LoopResult, p: ArmParams, h: float) -> str:
    """The plant's words for a refused step (hha_fmi2.c's step_failure, as the FMU logs
    them at ``fmi2DoStep``)."""
    f = r.failure
    q, dq = tuple(f.x[:3]), tuple(f.x[3:])
    if r.step_code == 3:  # HHA_STEP_LEFT_STROKE
        problem = _stroke_text(f.joint, f.x[f.joint], p, f.t)
    elif r.step_code == 2:  # HHA_STEP_NOT_FINITE
        problem = f"plant state is not finite at t = {f.t:.6f} s: q = {q}, dq = {dq}"
    else:
        problem = (f"the linkage cannot be assembled during the step at t = {f.t:.6f} s "
                   f"(q = {q}): math domain error")  # fmt: skip
    return (f"fmi2DoStep(currentCommunicationPoint = {r.t!r} s, communicationStepSize = "
            f"{h!r} s): {problem}; step discarded, state unchanged")  # fmt: skip


def stop_message(r: LoopResult, name: str, p: ArmParams, h: float) -> str:
    """Why the loop stopped, in the co-simulation's words (``completed``, ``diverged: ...``);
    a refused step is the plant's (the co-simulation says the FMU's)."""
    q, dq, tau, t = tuple(r.x[:3]), tuple(r.x[3:]), tuple(r.tau), r.t
    if r.status == COMPLETED:
        return "completed"
    if r.status == NOT_FINITE:
        return f"diverged: plant state is not finite at t = {t:.6f} s: q = {q} m, dq = {dq} m/s"
    if r.status == LEFT_STROKE:
        return f"diverged: {_stroke_text(r.joint, q[r.joint], p, t)}"
    if r.status == THRUST:
        return f"diverged: the {name} controller: {r.why.decode()} at t = {t:.6f} s"
    return (
        f"diverged: the plant refused the step at t = {t:.6f} s ({_refusal(r, p, h)}); last "
        f"state q = {tuple(round(x, 6) for x in q)} m, dq = {tuple(round(x, 6) for x in dq)} "
        f"m/s, thrust {tuple(round(x, 3) for x in tau)} N"
    )


def run_compiled(
    config: ControllerConfig,
    scenario: CosimConfig | None = None,
    *,
    step: float | None = None,
    nominal: object = None,
    fuzzy_scale: float = 1.0,
    rows: bool = True,
    with_metrics: bool = False,
) -> CompiledRun:
    """Run the controller ``config`` (at ``step``, default the scenario's; believing
    ``nominal``, default ``ArmParams()``; ``fuzzy_scale``: see :func:`law_values`) on
    ``scenario`` (the paper's by default) in one C call. ``rows``: keep every step's row;
    ``with_metrics``: the case's metrics from C's accumulators (metrics.joint_metrics with
    the default arm for the ESO estimate). Raises ParameterError for what the
    co-simulation or the FMU would refuse, or the engine cannot run."""
    cfg = scenario or CosimConfig()
    h = cfg.step if step is None else step
    n, plant = _scenario(cfg, h)
    library = _library()
    law = _law(library, config, h, nominal, fuzzy_scale)
    loop = LoopConfig(t0=cfg.t_start, h=cfg.step, n_steps=n, substeps=cfg.plant.substeps or 1)
    loop.x0[:] = [*cfg.initial_position, *cfg.initial_velocity]
    strokes = default_arm().stroke_ranges  # cosim.stroke_model: the arm's
    loop.lo[:], loop.hi[:] = [r[0] for r in strokes], [r[1] for r in strokes]
    data = np.zeros(n + 1 if rows else 0, dtype=RESULT_DTYPE)
    sums = _sums(cfg, n, config.observer is not None) if with_metrics else None
    model = _plant(library, default_arm())
    r = LoopResult()
    library.hha_loop_run(
        _plant(library, plant), law, ctypes.byref(loop), data.ctypes.data if rows else None,
        ctypes.byref(sums) if sums is not None else None, model, ctypes.byref(r),
    )  # fmt: skip
    if r.status == HELD:
        raise ParameterError("q", r.why.decode())
    message = stop_message(r, config.name, plant, cfg.step)
    done = r.status == COMPLETED
    result = CosimResult(data[: r.rows] if rows else data, done, message, config.name, cfg)
    t_reached = cfg.t_start + (r.rows - 1) * cfg.step if r.rows else math.nan
    found = _joint_metrics(library, sums, config.name) if sums is not None and done else None
    return CompiledRun(result, t_reached, found)


def run_controller(
    controller: SlidingModeController, scenario: CosimConfig | None = None, **options: float
) -> CompiledRun:
    """:func:`run_compiled` of a built controller (its config, step and nominal model; the
    paper trajectory only): ``hha simulate --engine compiled``."""
    if controller.trajectory != paper_trajectory():
        raise ParameterError(
            "trajectory", "the compiled engine runs the paper trajectory only; run this "
            "controller with --engine fmu",
        )  # fmt: skip
    return run_compiled(
        controller.config, scenario, step=controller.step_size, nominal=controller.nominal,
        **options,
    )  # fmt: skip
