"""One FMU on the host side: extract, instantiate with a logger, initialize, step, reset, free.

:class:`FmuSession` is the one way this project opens an FMU through fmpy: the
co-simulation master (:mod:`hha_experiments.cosim`), the SSP master
(:mod:`hha_experiments.ssp_master`), the benchmark and the tests use it. It owns

* the model description (read once) and the variables by name;
* the extracted directory (a temporary one, removed on :meth:`~FmuSession.close`, or one
  the caller gives, kept);
* the instance (fmpy's ``FMU2Slave``) with FMI callbacks whose logger appends every
  message with its status to :attr:`~FmuSession.records` (instantiated with logging on by
  default: pythonfmu forwards an FMU's messages only then);
* the life cycle: :meth:`~FmuSession.initialize` (setup, start values, initialization
  mode and out of it), :meth:`~FmuSession.reset` (``fmi2Reset``, back to instantiated),
  :meth:`~FmuSession.close` (terminate, free, remove the files; idempotent).

Freeing goes through the terminated state: a pythonfmu 0.7 FMU instantiated with logging
on crashes the process in ``fmi2FreeInstance`` right after instantiation or ``fmi2Reset``
(fmu/README.md), so :meth:`~FmuSession.close` initializes such an instance with its defaults
and terminates it first. Which state the instance is in is :attr:`~FmuSession.state`.

A refused call raises :class:`FmuCallError` (a ``ValueError``) whose text carries the
FMU's last warning or error messages.
"""

from __future__ import annotations

import contextlib
import shutil
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, NamedTuple

#: Life-cycle states of :attr:`FmuSession.state`.
INSTANTIATED, INITIALIZED, TERMINATED, FREED = "instantiated", "initialized", "terminated", "freed"
#: FMI status of a warning; messages at this status and above explain a refusal.
WARNING = 1
#: The messages a session keeps (an FMU that logs every step must not fill the memory).
MAX_RECORDS = 10_000


class LogRecord(NamedTuple):
    """One message the FMU logged (a pair: ``status, message = record``)."""

    status: int
    """FMI status of the message (0 OK, 1 warning, 2 discard, 3 error, 4 fatal)."""
    message: str
    """The message text."""


class FmuCallError(ValueError):
    """An FMI call that the FMU refused; ``status`` is its FMI status."""

    def __init__(self, message: str, status: int) -> None:
        super().__init__(message)
        self.status = status


def logging_callbacks(records: list[LogRecord]) -> Any:
    """FMI callbacks whose logger appends each message to ``records`` (keep the returned
    object alive as long as the instance: the FMU holds pointers into it).

    The message is taken as the FMU passes it: printf arguments after it are not expanded.
    (fmpy's ``addLoggerProxy``, which expands them, keeps one logger for the whole process,
    so with two instances alive one would receive the other's messages.)"""
    from fmpy.fmi2 import defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    def logger(_env, _name, status, _category, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        records.append(LogRecord(int(status), text))
        if len(records) > MAX_RECORDS:
            del records[: len(records) - MAX_RECORDS]

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = defaultCallbacks.allocateMemory
    callbacks.freeMemory = defaultCallbacks.freeMemory
    return callbacks


class FmuSession:
    """One extracted and instantiated FMU (module docstring); a context manager."""

    def __init__(
        self,
        fmu_path: Path | str,
        unzip_dir: Path | str | None = None,
        *,
        instance_name: str = "hha",
        logging_on: bool = True,
    ) -> None:
        """fmu_path: the FMU file, or a directory it was extracted into (used as it is and
        kept); unzip_dir: a directory to extract the file into (kept on close), or None for
        a temporary one (removed); instance_name: the FMI instance name; logging_on:
        instantiate with logging on (default: the FMU's messages explain its refusals)."""
        from fmpy import extract, read_model_description
        from fmpy.fmi1 import FMICallException
        from fmpy.fmi2 import FMU2Slave

        self.path = Path(fmu_path)
        self.md = md = read_model_description(str(self.path))
        """The model description (fmpy's), read once."""
        self.variables: dict[str, Any] = {v.name: v for v in md.modelVariables}
        """Model variables by name (fmpy's ``ScalarVariable``)."""
        self.vr: dict[str, int] = {n: v.valueReference for n, v in self.variables.items()}
        """Value references by variable name."""
        self.records: list[LogRecord] = []
        """The messages the FMU logged, in order (the latest :data:`MAX_RECORDS`; callers
        may clear it)."""
        self.runs = 0
        """Co-simulations that used this session (counted by the masters)."""
        self._call_error = FMICallException
        self._own_dir = unzip_dir is None and not self.path.is_dir()
        if self.path.is_dir():
            self.unzip_dir = self.path
        else:
            target = None if unzip_dir is None else str(unzip_dir)
            self.unzip_dir = Path(extract(str(self.path), target))
        self.state = FREED
        try:
            self.slave = FMU2Slave(
                guid=md.guid, unzipDirectory=str(self.unzip_dir),
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName=instance_name,
            )  # fmt: skip
            self._callbacks = logging_callbacks(self.records)
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except BaseException:
            self._remove_files()
            raise
        self.state = INSTANTIATED

    # -- context manager ---------------------------------------------------------------
    def __enter__(self) -> FmuSession:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    @property
    def usable(self) -> bool:
        """True while the instance can start another run (not freed, not failed)."""
        return self.state != FREED

    @property
    def model_identifier(self) -> str:
        """The co-simulation model identifier."""
        return str(self.md.coSimulation.modelIdentifier)

    def problems(self, last: int = 3, at_least: int = WARNING) -> str:
        """The FMU's last ``last`` messages of status ``at_least`` or worse (default:
        warnings and worse), joined (or "")."""
        found = [r.message for r in self.records if r.status >= at_least and r.message]
        return " ".join(found[-last:])

    def missing(self, names: Iterable[str]) -> list[str]:
        """Which of ``names`` the FMU has no variable of."""
        return [n for n in names if n not in self.vr]

    # -- values ------------------------------------------------------------------------
    def set(self, values: Mapping[str, Any]) -> None:
        """Set variables by name, each by its FMI type (Real, Integer/Enumeration, Boolean);
        ``ValueError`` for an unknown name or a value of the wrong kind."""
        for name, value in values.items():
            variable = self.variables.get(name)
            if variable is None:
                raise ValueError(f"{self.path.name} has no variable {name!r}")
            vr = [variable.valueReference]
            typed = typed_values(variable, value)
            with self._refusal(f"set {name}"):
                if variable.type == "Real":
                    self.slave.setReal(vr, [typed])
                elif variable.type == "Boolean":
                    self.slave.setBoolean(vr, [typed])
                else:
                    self.slave.setInteger(vr, [typed])

    def get_real(self, names: Iterable[str]) -> list[float]:
        """Real values by name."""
        return list(self.slave.getReal([self.vr[n] for n in names]))

    # -- life cycle --------------------------------------------------------------------
    def initialize(self, start_time: float = 0.0, values: Mapping[str, Any] | None = None,
                   stop_time: float | None = None) -> None:  # fmt: skip
        """``fmi2SetupExperiment``, the start ``values``, enter and exit initialization
        mode; :class:`FmuCallError` (with the FMU's messages) if refused."""
        with self._refusal("initialize"):
            if stop_time is None:
                self.slave.setupExperiment(startTime=start_time)
            else:
                self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)
        self.set(values or {})
        with self._refusal("initialize"):
            self.slave.enterInitializationMode()
            self.slave.exitInitializationMode()
        self.state = INITIALIZED

    def do_step(self, t: float, h: float) -> None:
        """``fmi2DoStep(t, h)``; :class:`FmuCallError` if refused."""
        with self._refusal(f"step at t = {t:.6f} s"):
            self.slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def terminate(self) -> None:
        """``fmi2Terminate`` of an initialized instance (nothing otherwise)."""
        if self.state == INITIALIZED:
            self.state = TERMINATED
            self.slave.terminate()

    def reset(self) -> None:
        """``fmi2Reset``: back to instantiated, every start value the FMU's default; a
        reset that fails leaves the session unusable (free it with :meth:`close`)."""
        try:
            self.slave.reset()
        except Exception:
            self.close()
            return
        self.state = INSTANTIATED

    def close(self) -> None:
        """Terminate, free the instance (from the terminated state: module docstring) and
        remove the files it extracted; idempotent."""
        try:
            if self.state == INSTANTIATED:
                with contextlib.suppress(Exception):
                    self.initialize()
            if self.state == INITIALIZED:
                with contextlib.suppress(Exception):
                    self.terminate()
            if self.state != FREED:
                self.state = FREED
                with contextlib.suppress(Exception):
                    self.slave.freeInstance()
        finally:
            self.state = FREED
            self._remove_files()

    def _remove_files(self) -> None:
        if self._own_dir:
            shutil.rmtree(self.unzip_dir, ignore_errors=True)

    @contextlib.contextmanager
    def _refusal(self, what: str):
        try:
            yield
        except self._call_error as exc:
            detail = self.problems() or str(exc)
            raise FmuCallError(f"{self.path.name} refused to {what}: {detail}",
                               int(getattr(exc, "status", 3))) from exc  # fmt: skip


def typed_values(variable: Any, value: Any) -> Any:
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
