"""Errors of the numerics: each subclasses a builtin, each carries every problem found."""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

__all__ = ["InputError", "ParameterError", "Problem", "all_finite"]


@dataclass(frozen=True)
class Problem:
    """One bad value: which name, what it was, what is allowed."""

    name: str
    value: object
    allowed: str

    def __str__(self) -> str:
        return f"{self.name} = {self.value!r}: {self.allowed}"


class ParameterError(ValueError):
    """Parameters out of their physical range; lists every problem at once."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = list(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{len(self.problems)} invalid parameter(s):\n{lines}")

    def __reduce__(self) -> tuple[type, tuple[list[Problem]]]:
        return type(self), (self.problems,)  # picklable: rebuilt from its problems


class InputError(ValueError):
    """A bad input at a step (non-finite, or so large that the numerics overflow); the state it
    was given is left as it was."""

    def __init__(self, problems: list[Problem], kind: str = "non-finite input") -> None:
        self.problems, self.kind = list(problems), kind
        super().__init__(f"{kind}: " + "; ".join(str(p) for p in self.problems))

    def __reduce__(self) -> tuple[type, tuple[list[Problem], str]]:
        return type(self), (self.problems, self.kind)


def all_finite(vectors: Iterable[Any]) -> bool:
    """Every element of every vector (an array or a sequence of floats) is finite.

    Per vector, one sum answers for the common case; only a sum that is not finite (a NaN, an
    inf, or finite values that overflow when added) looks at the elements.
    """
    for vector in vectors:
        values = vector.tolist() if hasattr(vector, "tolist") else list(vector)
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            return False
    return True
