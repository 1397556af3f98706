"""A generic fixed-step co-simulation master on fmpy's low-level FMI 2.0 and FMI 1.0 APIs.

In libcosim's vocabulary: a *slave* is one FMU instance (:class:`Slave`), the *algorithm* orders
steps and transfers (Gauss–Seidel in loop order, or Jacobi like libcosim's fixed-step
algorithm), the *execution* is the run (:class:`Execution`), *observers* see every macro step
(a recorder) and *manipulators* change variables at set times (scenario events).

Time is t0 + k·h for the integer macro-step counter k, never accumulated (or, with
``timing="libcosim"``, computed in whole nanoseconds as libcosim does). A slave whose step is
n·h (n an integer) steps every n-th macro step. Value references are resolved once; every
transfer is one grouped get/set call per FMU and type.

FMI 1.0 co-simulation FMUs run beside FMI 2.0 ones: FMI 1.0 has no initialization mode, so a
slave is instantiated, given its start values and the initial exchange, then
``fmiInitializeSlave``d, where an FMI 2.0 slave leaves initialization mode (the order libcosim
uses, measured with a tracing FMU). What differs per version is in :class:`_Fmi2` and
:class:`_Fmi1`.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import math
import os
import shutil
import signal
import tempfile
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from ctypes import c_char, c_double, c_int, c_uint
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from fmpy import calloc, extract, free
from fmpy.fmi1 import (
    FMICallException,
    FMU1Slave,
    fmi1CallbackAllocateMemoryTYPE,
    fmi1CallbackFreeMemoryTYPE,
    fmi1CallbackFunctions,
    fmi1CallbackLoggerTYPE,
)
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

from .system import System

__all__ = ["ALGORITHMS", "TIMINGS", "Event", "Execution", "Interrupted", "SimulationError", "Slave"]

ALGORITHMS = ("gauss-seidel", "jacobi")
TIMINGS = ("master", "libcosim")
_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_LEVEL = (
    logging.DEBUG,
    logging.WARNING,
    logging.WARNING,
    logging.ERROR,
    logging.CRITICAL,
    logging.INFO,
)
_TYPES = ("Real", "Integer", "Boolean")
_CTYPES: dict[str, Any] = {"Real": c_double, "Integer": c_int, "Boolean": c_int}  # fmi2Real, …


class SimulationError(RuntimeError):
    """An FMU failed: which instance, at what time, in which FMI call, with what status.

    The message leads with the FMU's own reason (its last ``[error]`` log line: for the suite's
    FMUs, the variable, its value and what is allowed), then the rest of its log, without the
    FMI wrapper's generic "Fatal py exception" lines (kept in :attr:`log`).
    """

    def __init__(
        self, instance: str, time: float, function: str, status: str, log: Sequence[str]
    ) -> None:
        self.instance, self.time, self.function, self.status = instance, time, function, status
        self.log = list(log)
        errors = [line.removeprefix("[error] ") for line in self.log if line.startswith("[error]")]
        self.reason = errors[-1].removeprefix(f"{instance}: ") if errors else None
        shown = [
            line
            for line in self.log[-10:]
            if not _is_wrapper_noise(line) and line != f"[error] {errors[-1] if errors else ''}"
        ]
        lines = "".join(f"\n    {line}" for line in shown)
        super().__init__(
            f"FMU instance '{instance}' failed at t = {time:g} s ({function} returned {status})"
            + (f": {self.reason}" if self.reason else "")
            + (f"\n  its log:{lines}" if lines else "")
        )


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal at a macro-step boundary."""

    def __init__(self, signum: int, time: float) -> None:
        self.signal, self.time = signal.Signals(signum).name, time
        super().__init__(f"{self.signal} at t = {time:g} s")


@contextlib.contextmanager
def _deferred_signals() -> Iterator[list[int]]:
    """Record SIGINT/SIGTERM in the yielded list instead of raising; restore on exit.

    Outside the main thread (where Python cannot install handlers) nothing is deferred.
    """
    received: list[int] = []
    if threading.current_thread() is not threading.main_thread():
        yield received
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def defer(signum: int, frame: Any) -> None:
        if received:  # the second one: stop now
            raise KeyboardInterrupt
        received.append(signum)

    for s in previous:
        signal.signal(s, defer)
    try:
        yield received
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _is_wrapper_noise(line: str) -> bool:
    """pythonfmu's own line for every Python exception: it says nothing the FMU did not."""
    return "Fatal py exception encountered" in line


@dataclass(frozen=True)
class Event:
    """A manipulator: at ``time``, set ``instance.variable`` to ``value``."""

    time: float
    instance: str
    variable: str
    value: Any


UNPACK_DIR_ENV = "VERENIKI_UNPACK_DIR"
_UNZIPPED: dict[tuple[str, int], str] = {}


def _unzipped(fmu: Path) -> str:
    """The FMU unpacked once per process and file version, or once per folder.

    With ``$VERENIKI_UNPACK_DIR`` set (a sweep worker sets it for the cases it starts), the FMU
    is unpacked into ``<dir>/<sha256 of the file>`` once and reused by every later process: a
    changed FMU has another hash, so a stale copy is never used, and the copy appears by an
    atomic rename, so concurrent processes never see half of one.
    """
    key = (str(fmu.resolve()), fmu.stat().st_mtime_ns)
    if key in _UNZIPPED and Path(_UNZIPPED[key]).is_dir():
        return _UNZIPPED[key]
    shared = os.environ.get(UNPACK_DIR_ENV)
    if shared:
        digest = hashlib.sha256(fmu.read_bytes()).hexdigest()[:24]
        target = Path(shared) / f"{fmu.stem}-{digest}"
        if not target.is_dir():
            Path(shared).mkdir(parents=True, exist_ok=True)
            partial = extract(str(fmu), unzipdir=tempfile.mkdtemp(dir=shared, prefix=".part-"))
            try:
                Path(partial).rename(target)
            except OSError:  # another process was first: use its copy
                shutil.rmtree(partial, ignore_errors=True)
        _UNZIPPED[key] = str(target)
    else:
        _UNZIPPED[key] = extract(str(fmu))
    return _UNZIPPED[key]


class _Version:
    """One FMI version's co-simulation API as the master calls it: the fmpy class, the callback
    struct, the C functions and their names, and how a slave enters and leaves initialization.
    """

    ctypes: ClassVar[dict[str, Any]]
    fmpy_class: ClassVar[Any]

    def __init__(self, model: Any, unzip: str, name: str, on_log: Callable[..., None]) -> None:
        self.fmu = self.fmpy_class(
            guid=model.guid,
            unzipDirectory=unzip,
            modelIdentifier=model.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self._callbacks = self.callbacks(on_log)

    @staticmethod
    def callbacks(on_log: Callable[..., None]) -> Any:
        raise NotImplementedError

    def label(self, method: str) -> str:
        """The FMI function behind an fmpy method (``setReal`` → ``fmi2SetReal``)."""
        raise NotImplementedError

    def c_function(self, function: str) -> tuple[str, Any]:
        """(its name, the ctypes function) of ``GetReal``, ``DoStep``…"""
        raise NotImplementedError

    def instantiate(self, slave: Slave) -> None:
        raise NotImplementedError

    def setup(self, slave: Slave, t0: float) -> None:
        """Ready for start values and the initial exchange."""
        raise NotImplementedError

    def start(self, slave: Slave, t0: float) -> None:
        """Out of initialization, ready to step."""
        raise NotImplementedError


class _Fmi2(_Version):
    """FMI 2.0 co-simulation: fmpy's FMU2Slave, C names ``fmi2…``."""

    ctypes: ClassVar[dict[str, Any]] = _CTYPES
    fmpy_class: ClassVar[Any] = FMU2Slave

    @staticmethod
    def callbacks(on_log: Callable[..., None]) -> Any:
        """The callback struct the FMU is instantiated with: the log only."""
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(on_log)
        return callbacks

    def label(self, method: str) -> str:
        return f"fmi2{method[0].upper()}{method[1:]}"

    def c_function(self, function: str) -> tuple[str, Any]:
        """The ctypes function fmpy typed at load."""
        return f"fmi2{function}", getattr(self.fmu.dll, f"fmi2{function}")

    def instantiate(self, slave: Slave) -> None:
        slave.call("instantiate", 0.0, loggingOn=True, callbacks=self._callbacks)

    def setup(self, slave: Slave, t0: float) -> None:
        slave.call("setupExperiment", t0, startTime=t0)
        slave.call("enterInitializationMode", t0)

    def start(self, slave: Slave, t0: float) -> None:
        slave.call("exitInitializationMode", t0)


class _Fmi1(_Version):
    """FMI 1.0 co-simulation: fmpy's FMU1Slave, C names ``<modelIdentifier>_fmi…``, Booleans
    one byte, and no initialization mode (:meth:`start` is ``fmiInitializeSlave``)."""

    ctypes: ClassVar[dict[str, Any]] = {**_CTYPES, "Boolean": c_char}  # fmiBoolean is a char
    fmpy_class: ClassVar[Any] = FMU1Slave
    _NAMES: ClassVar[dict[str, str]] = {
        "instantiate": "fmiInstantiateSlave",
        "initialize": "fmiInitializeSlave",
        "terminate": "fmiTerminateSlave",
        "freeInstance": "fmiFreeSlaveInstance",
    }

    def __init__(self, model: Any, unzip: str, name: str, on_log: Callable[..., None]) -> None:
        super().__init__(model, unzip, name, on_log)
        self._prefix = f"{model.coSimulation.modelIdentifier}_fmi"

    @staticmethod
    def callbacks(on_log: Callable[..., None]) -> Any:
        """The log, and the memory functions an FMI 1.0 FMU allocates with."""
        callbacks = fmi1CallbackFunctions()
        callbacks.logger = fmi1CallbackLoggerTYPE(on_log)
        callbacks.allocateMemory = fmi1CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi1CallbackFreeMemoryTYPE(free)
        callbacks.stepFinished = None
        return callbacks

    def label(self, method: str) -> str:
        return self._NAMES.get(method, f"fmi{method[0].upper()}{method[1:]}")

    def c_function(self, function: str) -> tuple[str, Any]:
        """A copy of the ctypes function fmpy loaded, returning the status as an int: fmpy
        declares ``fmiDoStep`` and ``fmiInitializeSlave`` to return a string (a status above
        0 would be read as an address)."""
        typed = getattr(self.fmu.dll, f"{self._prefix}{function}")
        c_function = self.fmu.dll[f"{self._prefix}{function}"]  # a new object: fmpy's untouched
        c_function.argtypes, c_function.restype = typed.argtypes, c_int
        return f"fmi{function}", c_function

    def instantiate(self, slave: Slave) -> None:
        slave.call("instantiate", 0.0, functions=self._callbacks, loggingOn=True)

    def setup(self, slave: Slave, t0: float) -> None:
        """Nothing: start values are set right after instantiation."""

    def start(self, slave: Slave, t0: float) -> None:
        """``fmiInitializeSlave(t0, stopTimeDefined = false)``, as libcosim calls it."""
        function, initialize = self.c_function("InitializeSlave")
        slave.check(initialize(self.fmu.component, t0, 0, 0.0), function, t0)


class Slave:
    """One FMU instance: value references by name, typed grouped access, FMU log capture.

    FMI 2.0 or 1.0 co-simulation, by the model description's ``fmiVersion``.
    """

    def __init__(self, name: str, simulator: Any, unzip_dir: str | None = None) -> None:
        self.name = name
        self.model = simulator.model
        self.variables = {v.name: v for v in self.model.modelVariables}
        self.log_lines: deque[str] = deque(maxlen=200)
        self._logger = logging.getLogger(f"orchestrator.fmu.{name}")
        self._unzip = unzip_dir or _unzipped(Path(simulator.source))
        version: type[_Version] = _Fmi1 if self.model.fmiVersion == "1.0" else _Fmi2
        self._api = version(self.model, self._unzip, name, self._on_log)
        self._fmu = self._api.fmu
        self.instantiated = False

    def _on_log(
        self, env: Any, instance: bytes, status: int, category: bytes, message: bytes
    ) -> None:
        text = message.decode(errors="replace")
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        self.log_lines.append(f"[{label}] {text}")
        self._logger.log(_LEVEL[status] if 0 <= status < len(_LEVEL) else logging.INFO, text)

    def refs(self, names: Iterable[str]) -> dict[str, list[int]]:
        """Value references of ``names`` grouped by FMI type, in the given order per type."""
        out: dict[str, list[int]] = {t: [] for t in _TYPES}
        for n in names:
            v = self.variables[n]
            out[v.type].append(v.valueReference)
        return out

    def call(self, function: str, time: float, *args: Any, **kwargs: Any) -> Any:
        """Call an fmpy FMU method; an FMI failure becomes a :class:`SimulationError`."""
        try:
            return getattr(self._fmu, function)(*args, **kwargs)
        except FMICallException as err:
            status = _STATUS[err.status] if 0 <= err.status < len(_STATUS) else str(err.status)
            raise SimulationError(
                self.name, time, self._api.label(function), status, self.log_lines
            ) from None
        except Exception as err:  # fmpy raises a bare Exception for a failed instantiation
            raise SimulationError(
                self.name, time, function, f"error ({err})", self.log_lines
            ) from None

    def instantiate(self) -> None:
        self._api.instantiate(self)
        self.instantiated = True

    def setup(self, t0: float) -> None:
        """Ready for start values and the initial exchange (FMI 2.0: initialization mode)."""
        self._api.setup(self, t0)

    def start(self, t0: float) -> None:
        """Leave initialization (FMI 2.0) or initialize (FMI 1.0)."""
        self._api.start(self, t0)

    def set(self, values: dict[str, Any], time: float) -> None:
        """Set variables by name (grouped per type)."""
        for t in _TYPES:
            items = [
                (self.variables[n].valueReference, v)
                for n, v in values.items()
                if self.variables[n].type == t
            ]
            if items:
                vrs, vals = zip(*items, strict=True)
                convert = {"Real": float, "Integer": int, "Boolean": bool}[t]
                self.call(f"set{t}", time, list(vrs), [convert(x) for x in vals])

    # Prepared calls for the run's every step: the value-reference and value buffers are made
    # once and the FMU's C functions called directly (fmpy's per-call wrapper, its argument
    # logging hook and its array allocations skipped); statuses are checked as in call().

    def check(self, status: int, function: str, time: float) -> None:
        """A :class:`SimulationError` for a status worse than Warning (as fmpy)."""
        if status > 1:
            label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
            raise SimulationError(self.name, time, function, label, self.log_lines)

    def getter(self, refs: dict[str, list[int]]) -> Callable[[float], list[Any]]:
        """A prepared :meth:`get` of ``refs`` (valid after :meth:`instantiate`)."""
        ctypes = self._api.ctypes
        parts = [
            (*self._api.c_function(f"Get{t}"), (c_uint * len(vrs))(*vrs), len(vrs),
             (ctypes[t] * len(vrs))())
            for t, vrs in refs.items()
            if vrs
        ]  # fmt: skip
        component, check = self._fmu.component, self.check
        if ctypes["Boolean"] is c_char and refs.get("Boolean"):
            return self._byte_boolean_getter(parts)

        def get(time: float) -> list[Any]:
            values: list[Any] = []
            for function, c_function, vr, n, buffer in parts:
                check(c_function(component, vr, n, buffer), function, time)
                values += buffer
            return values

        return get

    def _byte_boolean_getter(self, parts: list[Any]) -> Callable[[float], list[Any]]:
        """:meth:`getter` with FMI 1.0 Booleans (chars) read as 0/1, as FMI 2.0's are."""
        component, check = self._fmu.component, self.check

        def get(time: float) -> list[Any]:
            values: list[Any] = []
            for function, c_function, vr, n, buffer in parts:
                check(c_function(component, vr, n, buffer), function, time)
                values += [int(b != 0) for b in buffer.raw] if buffer._type_ is c_char else buffer
            return values

        return get

    def setter(self, fmi_type: str, vrs: list[int]) -> Callable[[float, list[Any]], None]:
        """A prepared ``set<fmi_type>`` of ``vrs`` (valid after :meth:`instantiate`)."""
        function, c_function = self._api.c_function(f"Set{fmi_type}")
        vr, n, kind = (c_uint * len(vrs))(*vrs), len(vrs), self._api.ctypes[fmi_type] * len(vrs)
        component, check = self._fmu.component, self.check

        def set_(time: float, values: list[Any]) -> None:
            check(c_function(component, vr, n, kind(*values)), function, time)

        return set_

    def stepper(self) -> Callable[[float, float], None]:
        """A prepared ``doStep`` (valid after :meth:`instantiate`)."""
        function, c_function = self._api.c_function("DoStep")
        component, check = self._fmu.component, self.check

        def step(time: float, size: float) -> None:
            check(c_function(component, time, size, 1), function, time)  # 1: newStep = true

        return step

    def free(self) -> None:
        """Terminate and free, never raising (used in ``finally``)."""
        if not self.instantiated:
            return
        for function in ("terminate", "freeInstance"):
            try:
                getattr(self._fmu, function)()
            except Exception as err:  # after a failure an FMU may refuse; free it anyway
                self._logger.debug("%s.%s: %s", self.name, function, err)
        self.instantiated = False


class Execution:
    """A fixed-step run of a :class:`~orchestrator.engine.system.System`.

    Parameters
    ----------
    system : the FMUs and their connections
    step : the base macro step [s]; every simulator's step must be an integer multiple of it
    algorithm : ``"gauss-seidel"`` (slaves step in ``order``, each seeing the outputs of those
        before it in the same macro step) or ``"jacobi"`` (all step on the previous values)
    order : instance names, default the system file's order
    start_values : {instance: {variable: value}} set in initialization mode (after the system
        file's initial values)
    timing : ``"master"`` (t_k = t0 + k·h; a slave stepping every n-th macro step takes steps
        of n·h and passes its outputs on at once) or ``"libcosim"``, the timing of libcosim's
        fixedStep (Jacobi only), measured to the bit on OSP's dp-ship:

        - times are whole nanoseconds: t_k is computed in them and divided by 1e9, and a step
          from t_k to t_{k+n} is passed as t_{k+n} − t_k (libcosim's ``to_double_duration``),
          so every FMU gets the same doubles from both engines (an FMU integrating over the step
          sees a different step in its last bits, which a closed loop then grows);
        - a slave stepping every n-th macro step passes its outputs on when its step ends, n
          macro steps later, not at the next one.
    """

    def __init__(
        self,
        system: System,
        step: float,
        algorithm: str = "gauss-seidel",
        order: Sequence[str] | None = None,
        start_values: dict[str, dict[str, Any]] | None = None,
        steps: dict[str, float] | None = None,
        timing: str = "master",
    ) -> None:
        if algorithm not in ALGORITHMS:
            raise ValueError(f"algorithm must be one of {ALGORITHMS}, not {algorithm!r}")
        if timing not in TIMINGS:
            raise ValueError(f"timing must be one of {TIMINGS}, not {timing!r}")
        if timing == "libcosim" and algorithm != "jacobi":
            raise ValueError("libcosim's timing is that of its fixedStep algorithm: Jacobi")
        if not (math.isfinite(step) and step > 0.0):
            raise ValueError(f"step must be a finite number > 0, not {step!r}")
        self.system, self.step, self.algorithm = system, step, algorithm
        self.order = list(order) if order is not None else [s.name for s in system.simulators]
        self.start_values = start_values or {}
        self.ratio: dict[str, int] = {}
        for sim in system.simulators:
            h = (steps or {}).get(sim.name, sim.step_size or step)
            n = round(h / step)
            if n < 1 or abs(n * step - h) > 1e-9 * max(1.0, h):
                raise ValueError(f"{sim.name}: step {h} is not an integer multiple of {step}")
            self.ratio[sim.name] = n
        self.observers: list[Callable[[Execution, int, float], None]] = []
        self.events: list[Event] = []
        self.slaves: dict[str, Slave] = {}
        self.values: dict[str, list[Any]] = {}  # latest connected (and watched) values per slave
        self._watched: dict[str, list[str]] = {}
        self._index: dict[tuple[str, str], int] = {}  # (slave, variable) → place in values
        self.t0 = system.start_time
        self.k = 0
        self.timing = timing
        self._ns = (round(self.t0 * 1e9), round(step * 1e9)) if timing == "libcosim" else None
        self._sizes = {name: n * step for name, n in self.ratio.items()}  # n·h, made once

    def time(self, k: int) -> float:
        """t0 + k·h (with libcosim's timing, computed in whole nanoseconds)."""
        if self._ns is not None:
            return (self._ns[0] + k * self._ns[1]) / 1e9
        return self.t0 + k * self.step

    def step_size(self, k: int, name: str) -> float:
        """The step ``name`` takes from t_k: n·h, or t_{k+n} − t_k with libcosim's timing."""
        if self._ns is not None:
            return self.time(k + self.ratio[name]) - self.time(k)
        return self._sizes[name]

    def add_observer(self, observer: Callable[[Execution, int, float], None]) -> None:
        """``observer(execution, k, t)`` is called after initialization and every macro step.

        An observer with a ``prepare(execution)`` method gets it called here (a recorder
        registers what it reads with :meth:`watch`).
        """
        prepare = getattr(observer, "prepare", None)
        if prepare is not None:
            prepare(self)
        self.observers.append(observer)

    def add_event(self, event: Event) -> None:
        """A manipulator: applied at the first macro step starting at or after its time."""
        self.events.append(event)
        self.events.sort(key=lambda e: e.time)

    def reader(self, instance: str, names: Sequence[str]) -> Callable[[], list[Any]]:
        """A function returning the current values of ``names``, in that order.

        References and the reordering are resolved once, here; each call is one grouped get per
        FMI type. Valid after :meth:`initialize`.
        """
        slave = self.slaves[instance]
        refs = slave.refs(names)
        ordered = [n for t in _TYPES for n in names if slave.variables[n].type == t]
        where = [ordered.index(n) for n in names]

        get = slave.getter(refs)

        def read() -> list[Any]:
            values = get(self.time(self.k))
            return [values[i] for i in where]

        return read

    def watch(self, instance: str, names: Sequence[str]) -> Callable[[], list[Any]]:
        """Like :meth:`reader`, but read with the connected outputs: call before
        :meth:`initialize`. After each step of ``instance`` (and at initialization) the master
        gets its connected outputs and every watched variable in one grouped call per FMI type;
        the function returns the watched values from that, with no FMI call of its own.
        """
        if self.slaves:
            raise RuntimeError("watch() must be called before initialize()")
        self._watched.setdefault(instance, [])
        self._watched[instance] += [n for n in names if n not in self._watched[instance]]
        where: list[int] = []

        def read() -> list[Any]:
            if not where:  # resolved once, at the first call
                where.extend(self._index[instance, n] for n in names)
            values = self.values[instance]
            return [values[i] for i in where]

        return read

    def read(self, instance: str, names: Sequence[str]) -> list[Any]:
        """Current values of variables of one instance (resolves references on every call)."""
        return self.reader(instance, names)()

    # ------------------------------------------------------------------ the run

    def _outputs(self, name: str) -> None:
        """Refresh the cached connected outputs of ``name``: one grouped get per FMI type."""
        get = self._getters.get(name)
        if get is not None:
            self.values[name] = get(self.time(self.k))

    def _feed(self, name: str) -> None:
        """Set the connected inputs of ``name`` from the cached outputs: one set per FMI type.

        A group whose values are those it was last set to is not set again: an FMI 2.0 slave
        holds its inputs until they are set (the jets' and the GNSS's Booleans change seldom).
        """
        values, t = self.values, self.time(self.k)
        for feed in self._setters.get(name, ()):
            set_, sources, last = feed
            new = [values[src][i] for src, i in sources]
            if new != last:
                set_(t, new)
                feed[2] = new

    def initialize(self) -> None:
        """Instantiate, set start values, exchange the initial values, initialize, and make the
        first transfer."""
        for sim in self.system.simulators:
            self.slaves[sim.name] = Slave(sim.name, sim)
        # Resolved once: per source, its connected outputs in one grouped order; per target,
        # per FMI type, the input references and where each value sits in a source's list.
        outputs: dict[str, set[str]] = {}
        for c in self.system.connections:
            outputs.setdefault(c.source[0], set()).add(c.source[1])
        for name, watched in self._watched.items():
            outputs.setdefault(name, set()).update(watched)
        index = self._index
        self._out_refs: dict[str, dict[str, list[int]]] = {}
        for name, outs in outputs.items():
            slave = self.slaves[name]
            ordered = sorted(outs, key=lambda n: (_TYPES.index(slave.variables[n].type), n))
            index.update({(name, n): i for i, n in enumerate(ordered)})
            self._out_refs[name] = slave.refs(ordered)
        self._feeds: dict[str, list[tuple[str, list[int], list[tuple[str, int]]]]] = {}
        for target in {c.target[0] for c in self.system.connections}:
            slave = self.slaves[target]
            for fmi_type in _TYPES:
                links = [
                    c
                    for c in self.system.connections
                    if c.target[0] == target and slave.variables[c.target[1]].type == fmi_type
                ]
                if links:
                    vrs = [slave.variables[c.target[1]].valueReference for c in links]
                    sources = [(c.source[0], index[c.source]) for c in links]
                    self._feeds.setdefault(target, []).append((fmi_type, vrs, sources))
        t0 = self.t0
        for sim in self.system.simulators:
            slave = self.slaves[sim.name]
            slave.instantiate()
            slave.setup(t0)
            slave.set({**sim.initial_values, **self.start_values.get(sim.name, {})}, t0)
        self._getters = {n: self.slaves[n].getter(refs) for n, refs in self._out_refs.items()}
        self._setters: dict[str, list[list[Any]]] = {  # [set, sources, values last set]
            target: [
                [self.slaves[target].setter(t, vrs), sources, None] for t, vrs, sources in feeds
            ]
            for target, feeds in self._feeds.items()
        }
        self._steppers = {n: slave.stepper() for n, slave in self.slaves.items()}
        self._exchange_initial_values()
        for name in self.order:
            self.slaves[name].start(t0)
        for name in self.order:
            self._outputs(name)
        for name in self.order:
            self._feed(name)
        for name in self._watched:  # watched inputs: as fed
            self._outputs(name)
        self._notify()

    def _exchange_initial_values(self) -> None:
        """Pass the initial outputs along the connections, in initialization mode, until they
        settle: each FMU leaves initialization from inputs consistent with what feeds them, not
        from their start values (libcosim, ecos and fmu-manipulation-toolbox's container do the
        same). The FMUs calculate an output read in initialization mode from what was set so
        far; without a loop among the initial dependencies the values settle in at most one
        pass per FMU, plus one to see it. A loop that does not settle is a
        :class:`SimulationError`."""
        passes = len(self.order) + 1
        moving: set[str] = set()  # whose outputs still changed after the first pass
        for k in range(passes):
            before = {n: list(v) for n, v in self.values.items()}
            for name in self.order:
                self._outputs(name)
            if self.values == before:
                return
            if k:
                moving.update(n for n, v in self.values.items() if v != before.get(n))
            for name in self.order:
                self._feed(name)
        changed = sorted(moving)
        raise SimulationError(
            ", ".join(changed),
            self.t0,
            "the initial exchange",
            "no settled values",
            [
                f"[error] its initial outputs still changed after {passes} passes around the "
                "connections: a loop among the FMUs' initial dependencies"
            ],
        )

    def _notify(self) -> None:
        for observer in self.observers:
            observer(self, self.k, self.time(self.k))

    def _apply_events(self) -> None:
        t = self.time(self.k)
        while self.events and self.events[0].time <= t + 1e-9 * max(1.0, abs(t)):
            event = self.events.pop(0)
            self.slaves[event.instance].set({event.variable: event.value}, t)
            for feed in self._setters.get(event.instance, ()):
                feed[2] = None  # set by hand: the connected inputs are set again at the next feed
            if event.instance in self._watched:  # a watched input: seen before its next step
                self._outputs(event.instance)

    def _ending(self, k: int) -> list[str]:
        """The slaves whose step ends with macro step k (libcosim's timing)."""
        return [n for n in self.order if (k + 1) % self.ratio[n] == 0]

    def step_once(self) -> None:
        """One macro step from t_k to t_{k+1}."""
        self._apply_events()
        k = self.k
        t = self.time(k)
        due = [n for n in self.order if k % self.ratio[n] == 0]
        size = self._sizes if self._ns is None else {n: self.step_size(k, n) for n in due}
        if self.algorithm == "gauss-seidel":
            for name in due:
                self._feed(name)
                self._steppers[name](t, size[name])
                self._outputs(name)
        else:
            for name in due:
                self._feed(name)
            for name in due:
                self._steppers[name](t, size[name])
            for name in due if self._ns is None else self._ending(k):
                self._outputs(name)
        self.k += 1
        self._notify()

    def run(self, duration: float, progress: Callable[[int, int], None] | None = None) -> None:
        """Initialize, step ``duration`` seconds, and always terminate and free the FMUs.

        SIGINT (Ctrl-C) and SIGTERM stop the run at the next macro-step boundary, never inside
        an FMU's step (pythonfmu runs the FMUs' Python in this interpreter: an exception raised
        there would make the FMU fatal): the observers have seen every step done, the FMUs are
        terminated and freed, and :class:`Interrupted` is raised. A second signal before that
        boundary interrupts at once.

        Raises
        ------
        SimulationError
            If an FMU call fails (its instance, time, function, status and log); the observers
            have seen every step up to the failure.
        Interrupted
            (a KeyboardInterrupt) on SIGINT or SIGTERM.
        """
        n = round(duration / self.step)
        try:
            with _deferred_signals() as received:
                self.initialize()
                for _ in range(n):
                    if received:
                        raise Interrupted(received[0], self.time(self.k))
                    self.step_once()
                    if progress is not None:
                        progress(self.k, n)
        finally:
            for slave in self.slaves.values():
                slave.free()
