"""The recorder: an observer that streams chosen variables to CSV in chunks.

Columns are ``time`` and ``<instance>.<variable>``; Booleans are written as 0/1. Rows are
buffered and appended every ``chunk`` rows, so memory stays bounded on long runs and a crash
keeps what was recorded up to the last flush (the run's ``finally`` flushes the rest).

Beside ``signals.csv`` the recorder writes ``signals.units.csv``: one row per column (``column``,
``unit``, ``description``, from the FMUs' model descriptions), so the signals file stays a plain
table for pandas and FMPy (``pd.read_csv("signals.units.csv", index_col="column")``).
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .master import Execution
from .system import System

__all__ = ["Recorder", "units_of"]


def units_of(system: System, variables: Mapping[str, Sequence[str]]) -> dict[str, tuple[str, str]]:
    """{``instance.variable``: (unit, description)} of ``variables`` from the model descriptions
    (the variable's unit, else its declared type's; "" when it has none)."""
    out: dict[str, tuple[str, str]] = {}
    for inst, names in variables.items():
        model = {v.name: v for v in system.simulator(inst).model.modelVariables}
        for name in names:
            v = model.get(name)
            declared = getattr(v, "declaredType", None)
            unit = (v.unit if v is not None else None) or getattr(declared, "unit", None) or ""
            out[f"{inst}.{name}"] = (unit, (v.description or "") if v is not None else "")
    return out


class Recorder:
    """Record ``variables`` ({instance: [names]}) every ``every`` macro steps into ``path``."""

    def __init__(
        self,
        path: Path,
        variables: Mapping[str, Sequence[str]],
        every: int = 1,
        chunk: int = 2000,
        units: Mapping[str, tuple[str, str]] | None = None,
    ) -> None:
        if every < 1:
            raise ValueError(f"every must be >= 1, not {every}")
        self.path, self.every, self.chunk = Path(path), every, chunk
        self.variables = {inst: list(names) for inst, names in variables.items() if names}
        self.columns = ["time"] + [f"{i}.{n}" for i, names in self.variables.items() for n in names]
        self._rows: list[str] = []
        self._readers: list[Callable[[], list[Any]]] | None = None
        self.rows_written = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("w", newline="") as f:
            csv.writer(f).writerow(self.columns)
        if units is not None:
            sidecar = self.path.with_name(f"{self.path.stem}.units.csv")
            with sidecar.open("w", newline="") as f:
                writer = csv.writer(f)
                writer.writerow(["column", "unit", "description"])
                writer.writerow(["time", "s", "simulation time"])
                for column in self.columns[1:]:
                    writer.writerow([column, *units.get(column, ("", ""))])

    def prepare(self, execution: Execution) -> None:
        """Register the recorded variables: read with the connected outputs, no extra calls."""
        if not execution.slaves:
            self._readers = [execution.watch(i, names) for i, names in self.variables.items()]

    def __call__(self, execution: Execution, k: int, t: float) -> None:
        if k % self.every:
            return
        if self._readers is None:  # not prepared (added after initialization): direct reads
            self._readers = [execution.reader(i, names) for i, names in self.variables.items()]
        parts = [repr(t)]
        for read in self._readers:
            parts += map(repr, map(float, read()))
        self._rows.append(",".join(parts))  # numbers only: no quoting needed
        if len(self._rows) >= self.chunk:
            self.flush()

    def flush(self) -> None:
        """Append the buffered rows to the file."""
        if not self._rows:
            return
        with self.path.open("a", newline="") as f:
            f.write("".join(row + "\r\n" for row in self._rows))  # as csv.writer: CRLF
        self.rows_written += len(self._rows)
        self._rows.clear()
