"""The suite's base pythonfmu slave: units, parameter sets, clean model descriptions.

pythonfmu 0.7 writes a model description that ``fmpy validate`` rejects (outputs missing from
``InitialUnknowns``) and cannot declare units. :class:`SuiteSlave` fixes both at the source: its
``to_xml`` adds ``UnitDefinitions``, the ``unit``/``displayUnit`` attributes and
``InitialUnknowns``, in the element order of the FMI 2.0 schema.

A wrapper subclass names its ``parameter_set`` (one FMI parameter per leaf of a
:class:`~fmus.numerics.parameters.ParamSet`, start values from its defaults) and its
``interface`` (an :class:`~fmus.interfaces.Interface`: one FMI variable per name of each signal
group), keeps every value in plain dictionaries, reads and publishes whole groups, and
implements :meth:`SuiteSlave.setup` and :meth:`SuiteSlave.advance` over the numerics. The base
turns the numerics' errors into FMI statuses with a logged message; no equation lives here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any, ClassVar
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from ..interfaces import Dependencies, Interface, Signals
from ..numerics.errors import InputError, ParameterError
from ..numerics.parameters import ParamSet, from_flat, specs
from .structure import resolve
from .teardown import guard_exit
from .units import UNITS, unit_definitions

__all__ = ["SuiteSlave", "UnitReal"]

_PINNED: list[object] = []  # see SuiteSlave._fatal

_CAUSALITY = {c.name: c for c in Fmi2Causality}
_FMI_TYPE = {float: "Real", int: "Integer", bool: "Boolean"}

# FMI 2.0 modelDescription child order (fmi2ModelDescription.xsd).
_ORDER = (
    "ModelExchange",
    "CoSimulation",
    "UnitDefinitions",
    "TypeDefinitions",
    "LogCategories",
    "DefaultExperiment",
    "VendorAnnotations",
    "ModelVariables",
    "ModelStructure",
)


class UnitReal(Real):
    """pythonfmu's ``Real`` with ``unit`` and ``displayUnit`` attributes."""

    def __init__(
        self, name: str, unit: str | None = None, display_unit: str | None = None, **kwargs: Any
    ) -> None:
        super().__init__(name, **kwargs)
        if unit is not None and unit not in UNITS:
            raise KeyError(f"{name}: unit {unit!r} is not in fmus.fmi.units.UNITS")
        self.unit = unit
        self.display_unit = display_unit

    def to_xml(self) -> Element:
        node = super().to_xml()
        real = node.find("Real")
        assert real is not None
        if self.unit is not None:
            real.set("unit", self.unit)
            if self.display_unit is not None:
                real.set("displayUnit", self.display_unit)
        return node


class SuiteSlave(Fmi2Slave):
    """Base class of every FMU of the suite.

    Subclasses set ``modelName`` (via the class name), ``description``, ``parameter_set`` and
    ``interface``; ``__init__`` declares them. Values live in ``self.values`` (name → value);
    the numerics never see the FMI layer.
    """

    author = "Vereniki co-simulation suite"
    license = "MIT"
    version = "0.1.0"
    description: ClassVar[str] = ""
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=107.0, step_size=0.05)
    """The paper's task: 107 s at the communication step 0.05 s (``docs/scenarios.md``)."""
    parameter_set: ClassVar[type[ParamSet] | None] = None
    """The wrapper's parameters: one FMI parameter per leaf, declared by ``__init__``."""
    interface: ClassVar[Interface] = Interface(())
    """The wrapper's inputs and outputs, declared by ``__init__`` after the parameters."""
    initial_dependencies: ClassVar[Dependencies] = {}
    """What each output is calculated from at initialization (the numerics' table): the
    ``InitialUnknowns`` dependencies. No output has a direct feedthrough at a communication
    point (:mod:`fmus.fmi.structure`)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        guard_exit(self.resources, str(self.modelName))  # pythonfmu's exit fault: see teardown
        self.values: dict[str, Any] = {}
        self._names: dict[type, dict[int, str]] = {float: {}, int: {}, bool: {}}
        self._failed = False
        self._initializing = False  # between enter and exit of initialization mode
        self._stale = True  # a value was set since the initial outputs were calculated
        if self.parameter_set is not None:
            self.add_parameters(self.parameter_set)
        for signals in self.interface.groups:
            self.add_signals(signals)

    # ------------------------------------------------------------ declaration

    def add_parameters(self, cls: type[ParamSet], prefix: str = "") -> None:
        """Declare one FMI parameter per leaf of ``cls``, start value = its default."""
        for spec in specs(cls):
            name = prefix + spec.name
            variability = Fmi2Variability.tunable if spec.tunable else Fmi2Variability.fixed
            desc = spec.doc + (f" ({spec.allowed()})" if spec.kind is not bool else "")
            self._register(
                name,
                spec.kind,
                Fmi2Causality.parameter,
                desc,
                spec.default,
                spec.unit,
                spec.display_unit,
                variability,
            )

    def add_signals(self, signals: Signals) -> None:
        """Declare a group of inputs (with their start) or outputs (calculated at init)."""
        causality = _CAUSALITY[signals.causality]
        variability = None if signals.kind is float else Fmi2Variability.discrete
        for name, unit, description in zip(
            signals.names, signals.units, signals.describe(), strict=True
        ):
            self._register(
                name, signals.kind, causality, description, signals.initial, unit, None, variability
            )

    def _register(
        self,
        name: str,
        kind: type,
        causality: Fmi2Causality,
        description: str,
        start: Any,
        unit: str | None,
        display_unit: str | None,
        variability: Fmi2Variability | None,
    ) -> None:
        self.values[name] = kind(start)
        # Outputs are calculated at initialization (FMI default): no start, listed in
        # InitialUnknowns. Inputs and parameters carry their start value.
        initial = Fmi2Initial.calculated if causality == Fmi2Causality.output else None
        common: dict[str, Any] = {
            "causality": causality,
            "description": description,
            "variability": variability,
            "initial": initial,
            "getter": lambda n=name: self.values[n],
            "setter": lambda v, n=name: self.values.__setitem__(n, v),
        }
        if kind is float:
            var: Any = UnitReal(name, unit=unit, display_unit=display_unit, **common)
        elif kind is int:
            var = Integer(name, **common)
        elif kind is bool:
            var = Boolean(name, **common)
        else:
            raise TypeError(f"{name}: unsupported type {kind}")
        self.register_variable(var, nested=False)
        self._names[kind][var.value_reference] = name

    # ------------------------------------------------------------ FMI get/set, every step
    # pythonfmu's own go through a getter closure and an isinstance per variable; these read the
    # same dictionary by value reference (same values, same TypeError for a wrong type).

    def _get(self, kind: type, vrs: list[int]) -> list[Any]:
        if self._initializing and self._stale:
            self._initial_outputs()
        names, values = self._names[kind], self.values
        try:
            return [kind(values[names[vr]]) for vr in vrs]
        except KeyError as err:
            raise TypeError(f"Variable with valueReference={err.args[0]} is not of type "
                            f"{_FMI_TYPE[kind]}!") from None  # fmt: skip

    def _set(self, kind: type, vrs: list[int], new: list[Any]) -> None:
        names = self._names[kind]
        if any(vr not in names for vr in vrs):
            bad = next(vr for vr in vrs if vr not in names)
            raise TypeError(f"Variable with valueReference={bad} is not of type {_FMI_TYPE[kind]}!")
        for vr, value in zip(vrs, new, strict=False):
            self.values[names[vr]] = value
        self._stale = True

    def get_real(self, vrs: list[int]) -> list[float]:
        return self._get(float, vrs)

    def get_integer(self, vrs: list[int]) -> list[int]:
        return self._get(int, vrs)

    def get_boolean(self, vrs: list[int]) -> list[bool]:
        return self._get(bool, vrs)

    def set_real(self, vrs: list[int], values: list[float]) -> None:
        self._set(float, vrs, values)

    def set_integer(self, vrs: list[int], values: list[int]) -> None:
        self._set(int, vrs, values)

    def set_boolean(self, vrs: list[int], values: list[bool]) -> None:
        self._set(bool, vrs, values)

    # ------------------------------------------------------------ model description

    def to_xml(self, model_options: dict[str, str] | None = None) -> Element:
        """pythonfmu's model description, completed and schema-ordered: units, every
        variability written out (a strict reader does not apply the default), and the model
        structure with its dependencies (:mod:`fmus.fmi.structure`)."""
        root = super().to_xml(model_options or {})
        units = {v.unit for v in self.vars.values() if isinstance(v, UnitReal) and v.unit}
        if units:
            root.append(unit_definitions(units))
        variables = list(self.vars.values())
        for node, var in zip(root.iter("ScalarVariable"), variables, strict=True):
            node.set("variability", node.get("variability") or "continuous")
            if var.causality == Fmi2Causality.parameter:
                node.set("initial", "exact")
        index = {v.name: i + 1 for i, v in enumerate(variables)}
        outputs = [v.name for v in variables if v.causality == Fmi2Causality.output]
        knowns = [
            v.name
            for v in variables
            if v.causality in (Fmi2Causality.input, Fmi2Causality.parameter)
        ]
        initial = resolve(self.initial_dependencies, outputs, knowns)
        structure = root.find("ModelStructure")
        assert structure is not None
        for old in list(structure):
            structure.remove(old)
        if outputs:
            at_steps = SubElement(structure, "Outputs")
            at_init = SubElement(structure, "InitialUnknowns")
            for name in outputs:
                SubElement(
                    at_steps,
                    "Unknown",
                    {"index": str(index[name]), "dependencies": "", "dependenciesKind": ""},
                )
                feeds = sorted(index[k] for k in initial[name])
                SubElement(
                    at_init,
                    "Unknown",
                    {
                        "index": str(index[name]),
                        "dependencies": " ".join(map(str, feeds)),
                        "dependenciesKind": " ".join(["dependent"] * len(feeds)),
                    },
                )
        children = sorted(root, key=lambda e: _ORDER.index(e.tag))
        for child in list(root):
            root.remove(child)
        root.extend(children)
        return root

    # ------------------------------------------------------------ run time

    def parameters(self, cls: type[ParamSet], prefix: str = "") -> Any:
        """The validated parameter set of ``cls`` from the current parameter values."""
        names = [prefix + s.name for s in specs(cls)]
        return from_flat(cls, {n[len(prefix) :]: self.values[n] for n in names})

    def publish(self, values: Mapping[str, Any]) -> None:
        """Set output values by name."""
        self.values.update(values)

    def publisher(
        self, *items: str | Signals | tuple[str, tuple[str, ...]], kind: type = float
    ) -> Callable[..., None]:
        """A prepared setter of outputs, for every step: ``publish(*values)``.

        ``items`` name the outputs in the order ``publish`` takes their values: a name for one
        value, a :class:`~fmus.interfaces.Signals` group (a vector for a group with axes, one
        value for one without), or ``(prefix, axes)`` for a vector (an array or a sequence) that
        sets ``prefix.<axis>``; each value is converted by ``kind``. The names are resolved here,
        once (an unknown one is a ``KeyError`` now, not at the first step); a vector of the wrong
        length is a ``ValueError``, a wrong number of values a ``TypeError``.
        """
        names: list[str] = []
        sizes: list[int] = []  # 0 for a single value
        for item in items:
            if isinstance(item, Signals):
                names += item.names
                sizes.append(len(item.axes))
            elif isinstance(item, str):
                names.append(item)
                sizes.append(0)
            else:
                prefix, axes = item
                names += [f"{prefix}.{axis}" for axis in axes]
                sizes.append(len(axes))
        unknown = [n for n in names if n not in self.values]
        if unknown:
            raise KeyError(f"{type(self).__name__} has no variable(s) {', '.join(unknown)}")
        flat_names, update = tuple(names), self.values.update

        def publish(*values: Any) -> None:
            if len(values) != len(sizes):
                raise TypeError(f"publish takes {len(sizes)} values, {len(values)} given")
            flat: list[Any] = []
            for value, size in zip(values, sizes, strict=True):
                if not size:
                    flat.append(value)
                    continue
                # An array's tolist() makes its Python numbers in one C call.
                tolist = getattr(value, "tolist", None)
                seq = value if tolist is None else tolist()
                if len(seq) != size:
                    raise ValueError(f"{len(seq)} values for a vector of {size}")
                flat += seq
            update(zip(flat_names, map(kind, flat), strict=True))

        return publish

    def read(self, names: Signals | tuple[str, ...] | list[str]) -> list[Any]:
        """Current values of a group, or of ``names`` (inputs, typically)."""
        values = self.values
        return [values[n] for n in (names.names if isinstance(names, Signals) else names)]

    def setup(self, start_time: float) -> None:
        """Build the model from the parameters; called at exit of initialization mode."""
        raise NotImplementedError

    def advance(self, current_time: float, step_size: float) -> None:
        """One communication step; called by :meth:`do_step`."""
        raise NotImplementedError

    def setup_experiment(
        self, start_time: float, stop_time: float | None = None, tolerance: float | None = None
    ) -> None:
        self._start_time = float(start_time)
        self._stale = True

    def enter_initialization_mode(self) -> None:
        self._initializing = True

    def _initial_outputs(self) -> None:
        """Calculate the outputs in initialization mode from the values set so far.

        FMI 2.0 lets an importer read an output in initialization mode (an InitialUnknown) and
        expects it computed from the knowns its ``dependencies`` name: libcosim, ecos,
        OMSimulator, fmu-manipulation-toolbox's container and the suite's master pass values
        around a loop of FMUs that way. A value that cannot be computed yet (an invalid
        parameter) is logged once as a warning and the output keeps its previous value; exit of
        initialization mode reports the error.
        """
        self._stale = False
        try:
            self.setup(getattr(self, "_start_time", 0.0))
            return
        except ParameterError as err:
            why = f"invalid parameter {'; '.join(map(str, err.problems))}"
        except Exception as err:
            why = str(err)
        self._stale = True
        if why != getattr(self, "_init_warning", None):
            self._init_warning = why
            self.log(
                f"{self.instance_name}: initial outputs not calculated: {why}", Fmi2Status.warning
            )

    def _fatal(self, message: str) -> None:
        """Log ``message`` as an error and make the coming exception safe for the host.

        pythonfmu 0.7 turns a Python exception into fmi2Fatal and, on the way, drops its
        references to the slave class, the instance and the log queue; freeing the instance
        later drops them again. That double release corrupts the interpreter (a segfault at the
        next garbage collection). One extra reference to each, kept for the life of the
        process, pays back the double release.
        """
        self._failed = True
        self.log(message, Fmi2Status.error)
        _PINNED.extend((type(self), self, self.log_queue))

    def exit_initialization_mode(self) -> None:
        self._initializing = False
        if not self._stale:  # calculated in initialization mode from the same values
            return
        self._stale = False
        try:
            self.setup(getattr(self, "_start_time", 0.0))
        except ParameterError as err:
            for problem in err.problems[:-1]:
                self.log(f"{self.instance_name}: invalid parameter {problem}", Fmi2Status.error)
            self._fatal(f"{self.instance_name}: invalid parameter {err.problems[-1]}")
            raise
        except Exception as err:  # an input at its start value, or a bug: report it, then fail
            self._fatal(f"{self.instance_name}: initialization failed: {err}")
            raise

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._failed:
            self.log(
                f"{self.instance_name}: not initialised (invalid parameters)", Fmi2Status.error
            )
            return False
        if not (math.isfinite(current_time) and math.isfinite(step_size) and step_size >= 0.0):
            self.log(
                f"{self.instance_name}: bad step t = {current_time}, h = {step_size}",
                Fmi2Status.error,
            )
            return False
        try:
            self.advance(current_time, step_size)
        except InputError as err:
            # The state is left as it was; the step is refused (fmi2Discard).
            self.log(
                f"{self.instance_name}: step at t = {current_time:g} s refused: {err}",
                Fmi2Status.error,
            )
            return False
        except Exception as err:  # a bug, not a user mistake: fmi2Fatal, safely
            self._fatal(f"{self.instance_name}: step at t = {current_time:g} s failed: {err!r}")
            raise
        return True
