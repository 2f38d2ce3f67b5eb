"""The controllers (SMC, SMC-ESO, FSMC-ESO) as an FMI 2.0 co-simulation slave.

This file is the pythonfmu script of ``HHAController.fmu`` (``resources/controller_slave.py``
inside it). The control law is :class:`hha_ctrl.controllers.SlidingModeController`; this
module maps FMI variables onto it (one table, :data:`VARIABLES`), builds the controller
from the parameters at ``fmi2ExitInitializationMode`` and, in ``fmi2DoStep(t, h)``,
samples the inputs q, dq (and qd, dqd, ddqd if ``use_trajectory_inputs``) set for the
communication point t, computes one controller step at t and writes the thrust tau
(held by the plant over [t, t + h]) and the signals S, z3, lambda, e, qref. So the
outputs after ``fmi2DoStep(t, h)`` are those of the sample at t (a sampled controller
without computation delay; a master that sets the controller's inputs, steps it, then
passes tau to the plant reproduces ``hha simulate``). See ``fmu/README.md``.

At run time the FMU imports the standard library, pythonfmu, ``hha_ctrl``'s control-law
modules and ``hha_plant`` (bundled in the FMU) and numpy (the fuzzy scheduler's
centroid and the step's stability check); scipy only with ``eso_discretization = 2``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

from pythonfmu.enums import Fmi2Status

try:  # the one host dependency the FMU does not carry: one line saying so, not a traceback
    import numpy  # noqa: F401
except ImportError as exc:
    raise ImportError(f"HHAController.fmu needs numpy in the host's Python ({exc}): install "
                      "it there, or use a native controller FMU") from None

from fmu.table_slave import TableSlave, Variable
from hha_ctrl.config import ControllerConfig, FixedGain, default_config
from hha_ctrl.controllers import SlidingModeController
from hha_ctrl.eso import EsoConfig
from hha_ctrl.fuzzy import (
    DEFAULT_READING,
    DEFAULT_SHAPE,
    DEFUZZIFICATIONS,
    SHAPES,
    FuzzySchedulerConfig,
    reading_names,
)
from hha_ctrl.nominal import MassDamperLoad, NominalModel, measurement_problem
from hha_ctrl.trajectory import TrajectoryPoint, paper_trajectory
from hha_plant import PAPER_INITIAL_POSITION, ArmParams
from hha_vocabulary import CONTROLLER_NAMES

#: ``kind`` values: 1 = SMC, 2 = SMC-ESO, 3 = FSMC-ESO.
KINDS: tuple[str, ...] = CONTROLLER_NAMES
#: ``eso_discretization`` values: 1 = forward Euler, 2 = zero-order hold.
DISCRETIZATIONS: tuple[str, ...] = ("euler", "zoh")
#: ``fuzzy_reading`` values: the named readings of Fig. 5(c) in ``hha_ctrl.fuzzy.READINGS``
#: order (1 = tens, 2 = literal, 3 = split-m2, 4 = split-m50); the start value is
#: ``hha_ctrl.fuzzy.DEFAULT_READING``'s (3).
FUZZY_READINGS: tuple[str, ...] = reading_names()
#: ``fuzzy_shape`` values: 1 = neighbour, 2 = equal (``hha_ctrl.fuzzy.SHAPES``); the start
#: value is ``hha_ctrl.fuzzy.DEFAULT_SHAPE``'s (2).
FUZZY_SHAPES: tuple[str, ...] = SHAPES
#: ``fuzzy_defuzzification`` values: 1 = exact, 2 = discretized.
FUZZY_DEFUZZIFICATIONS: tuple[str, ...] = DEFUZZIFICATIONS
#: ``nominal_model`` values: 1 = the HHA arm, 2 = decoupled mass-damper-load joints.
NOMINAL_MODELS: tuple[str, ...] = ("hha-arm", "mass-damper-load")

_J = (1, 2, 3)
_PAPER = default_config("smc")
_PAPER_ESO = default_config("smc-eso")


def _vector(prefix: str, kind: str, unit: str, text: str, starts: Any = (None,) * 3,
            minimum: float | None = None, discrete: bool = False) -> list[Variable]:  # fmt: skip
    return [
        Variable(
            f"{prefix}{j}",
            kind,
            "Real",
            unit,
            text.format(j=j),
            start=s,
            min=minimum,
            discrete=discrete,
        )
        for j, s in enumerate(starts, start=1)
    ]


def _integer(name: str, text: str, start: int, choices: tuple[str, ...]) -> Variable:
    mapping = ", ".join(f"{i} = {c}" for i, c in enumerate(choices, start=1))
    return Variable(name, "fixed", "Integer", None, f"{text} ({mapping})", start=start, min=1,
                    max=len(choices))  # fmt: skip


def _variables() -> tuple[Variable, ...]:
    ins = [
        *_vector("q", "input", "m", "Measured position of joint {j} (slip tube S{j}), m",
                 PAPER_INITIAL_POSITION),
        *_vector("dq", "input", "m/s", "Measured velocity of joint {j}, m/s", (0.0,) * 3),
        *_vector("qd", "input", "m", "Desired position of joint {j}, m (used if "
                 "use_trajectory_inputs)", (0.0,) * 3),
        *_vector("dqd", "input", "m/s", "Desired velocity of joint {j}, m/s (used if "
                 "use_trajectory_inputs)", (0.0,) * 3),
        *_vector("ddqd", "input", "m/s2", "Desired acceleration of joint {j}, m/s2 (used "
                 "if use_trajectory_inputs)", (0.0,) * 3),
    ]  # fmt: skip
    outs = [
        *_vector("tau", "output", "N", "Thrust command of joint {j}, N, computed from the "
                 "inputs at the step's start and to be held over the step", discrete=True),
        *_vector("S", "output", "m/s", "Sliding variable S{j} = de{j} + K{j} e{j}, m/s",
                 discrete=True),
        *_vector("z3", "output", "m/s2", "ESO disturbance estimate z3 of joint {j}, m/s2 "
                 "(0 for SMC, which has no observer)", discrete=True),
        *_vector("lambda", "output", "m/s2", "Switching gain lambda{j} in use, m/s2 (fixed "
                 "or from the fuzzy scheduler)", discrete=True),
        *_vector("e", "output", "m", "Tracking error e{j} = qref{j} - q{j}, m", discrete=True),
        *_vector("qref", "output", "m", "Desired position of joint {j} in use (built-in "
                 "trajectory or qd{j} input), m", discrete=True),
        Variable("held_steps", "output", "Integer", None, "Number of steps whose measured "
                 "q was outside the nominal model's domain: tau was held (1)", discrete=True),
    ]  # fmt: skip
    return (*ins, *outs, *_parameters())


def _parameters() -> list[Variable]:
    bw = EsoConfig().eso_bandwidth
    return [
        _integer("kind", "Controller", 3, KINDS),
        Variable("use_trajectory_inputs", "fixed", "Boolean", None, "true: track the qd, "
                 "dqd, ddqd inputs; false: the paper's built-in trajectory qd1 = 0.25 - "
                 "0.05 sin(pi t), qd2 = 0.15 + 0.05 sin(pi t), qd3 = 0.09 + 0.03 cos(pi t) m",
                 start=False),
        Variable("sample_period", "fixed", "Real", "s", "Controller sample period h, s; "
                 "every communication step must be a whole multiple of it (the law runs at "
                 "each sample inside the step, the inputs held)", start=1e-3),
        *_vector("surface_gain", "fixed", "1/s", "Sliding-surface slope K{j}, 1/s (> 0)",
                 _PAPER.surface_gain),
        *_vector("reaching_gain", "fixed", "1/s", "Exponential reaching gain k{j}, 1/s (> 0)",
                 _PAPER.reaching_gain),
        *_vector("switching_gain_smc", "fixed", "m/s2", "Switching gain Lambda{j} of SMC "
                 "(kind 1), m/s2 (> 0)", _PAPER.fixed_gain),
        *_vector("switching_gain_smc_eso", "fixed", "m/s2", "Switching gain Lambda{j} of "
                 "SMC-ESO (kind 2), m/s2 (> 0)", _PAPER_ESO.fixed_gain),
        *_vector("eso_bandwidth", "fixed", "rad/s", "ESO bandwidth w0 of joint {j}, rad/s "
                 "(> 0): gains (3 w0, 3 w0^2, w0^3) (kinds 2, 3)", bw),
        _integer("eso_discretization", "ESO discretization at sample_period", 1, DISCRETIZATIONS),
        Variable("boundary_layer", "fixed", "Real", "m/s", "Boundary layer phi, m/s: 0 = "
                 "sgn(S) (paper), > 0 = sat(S/phi)", start=0.0, min=0.0),
        _integer("fuzzy_reading", "Reading of the fuzzy output sets of Fig. 5(c) (kind 3)",
                 FUZZY_READINGS.index(DEFAULT_READING) + 1, FUZZY_READINGS),
        _integer("fuzzy_shape", "Shape of the fuzzy output sets (kind 3)",
                 FUZZY_SHAPES.index(DEFAULT_SHAPE) + 1, FUZZY_SHAPES),
        _integer("fuzzy_defuzzification", "Centroid of the fuzzy scheduler (kind 3)", 1,
                 FUZZY_DEFUZZIFICATIONS),
        _integer("nominal_model", "Nominal model M0, C0, G0 the controller believes", 1,
                 NOMINAL_MODELS),
        Variable("nominal_payload_mass", "fixed", "Real", "kg", "HHA arm model "
                 "(nominal_model 1): payload at the hand, kg (>= 0)", start=0.0, min=0.0),
        Variable("nominal_mass_scale", "fixed", "Real", "1", "HHA arm model (nominal_model "
                 "1): scale on every structural mass and inertia, 1 (> 0)", start=1.0),
        *_vector("nominal_mass", "fixed", "kg", "Mass-damper-load model (nominal_model 2): "
                 "mass of joint {j}, kg (> 0)", (1.0,) * 3),
        *_vector("nominal_damping", "fixed", "N.s/m", "Mass-damper-load model (nominal_model "
                 "2): damping of joint {j}, N.s/m (>= 0)", (0.0,) * 3, minimum=0.0),
        *_vector("nominal_load", "fixed", "N", "Mass-damper-load model (nominal_model 2): "
                 "constant load on joint {j}, N", (0.0,) * 3),
    ]  # fmt: skip


#: Every FMI variable, in value-reference order (valueReference = position, from 0).
VARIABLES: tuple[Variable, ...] = _variables()

_Q = ("q1", "q2", "q3")
_DQ = ("dq1", "dq2", "dq3")
_REF = tuple(f"{p}{j}" for p in ("qd", "dqd", "ddqd") for j in _J)
CONTROLLER_OUTPUTS = tuple(f"{p}{j}" for p in ("tau", "S", "z3", "lambda", "e", "qref") for j in _J)
_HELD = (*CONTROLLER_OUTPUTS, "held_steps")


def samples_in_step(h: float, period: float) -> int | None:
    """How many samples of ``period`` (s) the communication step ``h`` (s) holds, or None
    when it is not a whole multiple of it (to 1e-9 relative)."""
    r = h / period
    if not (math.isfinite(r) and r < 2**31):
        return None
    n = round(r)
    return n if n >= 1 and abs(h - n * period) <= 1e-9 * n * period else None


@dataclass
class InputTrajectory:
    """The desired motion sampled from the qd, dqd, ddqd inputs at the current step."""

    point: TrajectoryPoint = ((0.0,) * 3, (0.0,) * 3, (0.0,) * 3)  # type: ignore[assignment]
    """(qd m, dqd m/s, ddqd m/s^2) set by the slave before each controller step."""

    def evaluate(self, t: float) -> TrajectoryPoint:
        """The sampled point, whatever ``t`` (s)."""
        return self.point


def parameter_problem(values: dict[str, Any]) -> str | None:
    """The first invalid controller parameter as a message naming it, or None."""
    for var in VARIABLES:
        if var.kind != "fixed":
            continue
        v = values[var.name]
        if var.type_name == "Integer" and not (var.min <= v <= var.max):
            return f"{var.name} = {v!r} is not allowed: it must be an integer in " \
                   f"{var.min}..{var.max} ({var.description})"  # fmt: skip
        if var.type_name != "Real":
            continue
        low = 0.0 if var.min is not None else None
        positive = var.name.startswith(POSITIVE_PARAMETERS)
        finite = math.isfinite(v)
        if not finite or (positive and v <= 0) or (low is not None and v < low):
            bound = " > 0" if positive else (" >= 0" if low is not None else "")
            return f"{var.name} = {v!r} {var.unit} is not allowed: it must be a finite " \
                   f"number{bound}"  # fmt: skip
    return None


POSITIVE_PARAMETERS = ("sample_period", "surface_gain", "reaching_gain", "switching_gain",
                       "eso_bandwidth", "nominal_mass_scale", "nominal_mass")  # fmt: skip


def _triple(values: dict[str, Any], prefix: str) -> tuple[float, float, float]:
    return (float(values[f"{prefix}1"]), float(values[f"{prefix}2"]), float(values[f"{prefix}3"]))


def build_controller(values: dict[str, Any]) -> tuple[SlidingModeController, NominalModel]:
    """The controller described by the FMU's parameter ``values`` (name -> value).

    Raises ValueError (with a message naming the parameter where it can) if they are
    invalid or the controller cannot run at ``sample_period``.
    """
    problem = parameter_problem(values)
    if problem is not None:
        raise ValueError(problem)
    kind = KINDS[values["kind"] - 1]
    common = {
        "surface_gain": _triple(values, "surface_gain"),
        "reaching_gain": _triple(values, "reaching_gain"),
        "boundary_layer": float(values["boundary_layer"]),
    }
    observer = EsoConfig.from_eso_bandwidth(
        _triple(values, "eso_bandwidth"), DISCRETIZATIONS[values["eso_discretization"] - 1]
    )
    if kind == "smc":
        config = ControllerConfig(
            switching=FixedGain(_triple(values, "switching_gain_smc")), **common
        )
    elif kind == "smc-eso":
        config = ControllerConfig(
            switching=FixedGain(_triple(values, "switching_gain_smc_eso")), observer=observer,
            **common,
        )  # fmt: skip
    else:
        scheduler = FuzzySchedulerConfig.from_reading(
            FUZZY_READINGS[values["fuzzy_reading"] - 1], FUZZY_SHAPES[values["fuzzy_shape"] - 1],
            FUZZY_DEFUZZIFICATIONS[values["fuzzy_defuzzification"] - 1],
        )  # fmt: skip
        config = ControllerConfig(switching=scheduler, observer=observer, **common)
    nominal: NominalModel
    if values["nominal_model"] == 1:
        nominal = ArmParams().replace(
            payload_mass=float(values["nominal_payload_mass"]),
            mass_scale=float(values["nominal_mass_scale"]),
        )
    else:
        nominal = MassDamperLoad(
            _triple(values, "nominal_mass"), _triple(values, "nominal_damping"),
            _triple(values, "nominal_load"),
        )  # fmt: skip
    trajectory = InputTrajectory() if values["use_trajectory_inputs"] else paper_trajectory()
    step = float(values["sample_period"])
    return SlidingModeController(config, step, trajectory, nominal), nominal


class HHAController(TableSlave):
    """FMI 2.0 co-simulation slave of the SMC / SMC-ESO / FSMC-ESO controllers.

    State: time (s), step count, every variable value and the ESO state (per joint
    z1 m, z2 m/s, z3 m/s^2) or None before the first valid sample.
    """

    VARIABLES = VARIABLES
    STATE_FORMAT = "hha-controller-fmu-state/1"

    description = (
        "Sliding-mode controllers of the 3-DOF hybrid humanoid arm (Wang, Shi, Wang 2014): "
        "SMC, SMC-ESO, FSMC-ESO; samples q, dq at each communication point and outputs "
        "the thrust tau to hold over the step"
    )

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._controller: SlidingModeController | None = None
        self._nominal: NominalModel | None = None
        self._observer_state: Any = None  # restored by set-state, applied on rebuild

    def _parameter_changed(self, var: Variable) -> None:
        self._controller = None

    def _parameter_values(self) -> dict[str, Any]:
        return {v.name: self.value(v.name) for v in VARIABLES if v.kind == "fixed"}

    def _initialize(self) -> str | None:
        self._controller = None
        self._observer_state = None
        return self._build()

    def _build(self) -> str | None:
        """Make the controller from the parameters; a warning (e.g. an unstable
        continuous observer) is logged, an error returned."""
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                self._controller, self._nominal = build_controller(self._parameter_values())
            except ValueError as exc:
                return str(exc)
        for w in caught:
            self.log(f"controller parameters: {w.message}", Fmi2Status.warning)
        if self._controller.observer is not None:
            self._controller.observer.state = self._observer_state
        return None

    def _compute(self, t: float, h: float) -> str | None:
        if self._controller is None:
            problem = self._build()
            if problem is not None:
                return problem
        period = float(self.value("sample_period"))
        samples = samples_in_step(h, period)
        if samples is None:
            return f"communicationStepSize = {h!r} s is not a whole multiple of " \
                   f"sample_period = {period!r} s"  # fmt: skip
        names = _Q + _DQ + (_REF if self.value("use_trajectory_inputs") else ())
        for name in names:
            x = self.value(name)
            if not math.isfinite(x):
                return f"input {name} = {x!r} is not a finite number"
        observer = self._controller.observer
        before = (observer.state if observer is not None else None, self.values(_HELD))
        for k in range(samples):  # the inputs held over the step, one law step per sample
            problem = self._sample(t + k * period)
            if problem is not None:
                if observer is not None:
                    observer.state = before[0]
                self.write(_HELD, before[1])
                self._observer_state = before[0]
                return problem
        return None

    def _sample(self, t: float) -> str | None:
        """One controller step at the sample time ``t`` (s) from the inputs."""
        controller = self._controller
        q, dq = self.values(_Q), self.values(_DQ)
        if isinstance(controller.trajectory, InputTrajectory):
            r = self.values(_REF)
            controller.trajectory.point = (r[:3], r[3:6], r[6:])  # type: ignore[assignment]
        problem = measurement_problem(self._nominal, q)  # type: ignore[arg-type]
        if problem is not None:
            self.write(("held_steps",), (int(self.value("held_steps")) + 1,))
            self.log(f"fmi2DoStep at t = {t!r} s: {problem}; thrust held at "
                     f"{self.values(('tau1', 'tau2', 'tau3'))} N", Fmi2Status.warning)  # fmt: skip
            return None
        observer = controller.observer
        s = controller.step(t, q, dq)  # type: ignore[arg-type]
        tau = s.thrust
        if not all(math.isfinite(x) for x in tau):
            return f"the thrust is not finite: tau = {tau} N"
        z3 = s.disturbance_estimate if observer is not None else (0.0, 0.0, 0.0)
        self.write(
            CONTROLLER_OUTPUTS, (*tau, *s.surface, *z3, *s.switching_gain, *s.error, *s.desired)
        )
        self._observer_state = observer.state if observer is not None else None
        return None

    def _extra_state(self) -> dict[str, Any]:
        state = self._observer_state
        return {"observer": None if state is None else [list(z) for z in state]}

    def _restore_extra(self, extra: dict[str, Any]) -> str | None:
        observer = extra.get("observer")
        if observer is not None and not (len(observer) == 3 and all(len(z) == 3 for z in observer)):
            return "the observer state must be 3 joints x (z1, z2, z3)"
        self._observer_state = None if observer is None else tuple(
            tuple(float(x) for x in z) for z in observer
        )  # fmt: skip
        self._controller = None  # rebuilt from the restored parameters at the next step
        return None
