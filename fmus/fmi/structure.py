"""The model structure an FMU declares: which knowns feed each output, and when.

Every FMU of the suite computes its outputs in ``doStep`` from the inputs of that step, and once
at initialization from its parameters and the inputs set so far (:mod:`fmus.fmi.slave`). So:

- at a communication point no output depends on an input (no direct feedthrough): each
  ``Outputs/Unknown`` carries ``dependencies=""``. A master may set the inputs and read the
  outputs in any order, and a loop of FMUs is no algebraic loop;
- during initialization an output depends on the parameters and inputs its numerics read: each
  ``InitialUnknowns/Unknown`` lists them, with ``dependenciesKind="dependent"`` (no particular
  structure claimed).

The numerics state the second in a table (:data:`fmus.interfaces.Dependencies`) next to the
code that makes it true; ``tests/test_model_structure.py`` measures both through FMI calls and
compares.
"""

from __future__ import annotations

from collections.abc import Iterable
from fnmatch import fnmatchcase

from ..interfaces import Dependencies

__all__ = ["resolve"]


def resolve(
    table: Dependencies, outputs: Iterable[str], knowns: Iterable[str]
) -> dict[str, list[str]]:
    """Each output's knowns (in ``knowns`` order) from ``table``; a gap or a typo raises.

    Raises ``KeyError`` for an output without an entry, ``ValueError`` for a pattern that
    matches no known (a renamed parameter must not silently drop a dependency).
    """
    known_list = list(knowns)
    resolved: dict[str, list[str]] = {}
    used: set[str] = set()
    for name in outputs:
        prefix, _, axis = name.partition(".")
        key = name if name in table else prefix
        if key not in table:
            raise KeyError(f"no initial dependencies declared for output {name}")
        used.add(key)
        chosen: set[str] = set()
        for pattern in table[key]:
            concrete = pattern.replace("{axis}", axis)
            matched = {k for k in known_list if fnmatchcase(k, concrete)}
            if not matched:
                raise ValueError(f"{name}: dependency {concrete!r} matches no parameter or input")
            chosen |= matched
        resolved[name] = [k for k in known_list if k in chosen]
    unused = sorted(set(table) - used)
    if unused:
        raise KeyError(f"initial dependencies declared for no output: {', '.join(unused)}")
    return resolved
