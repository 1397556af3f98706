"""Run the orchestrator's master on a system file in a fresh interpreter; write JSON results.

Usage: ``python tests/master_runner.py CONFIG.json RESULT.json`` with CONFIG
{"system": path, "fmu_dirs": [..], "step": h, "duration": T, "algorithm": "...",
"order": [...] | null, "steps": {instance: h} | null, "start_values": {...},
"events": [[t, instance, variable, value]], "record": {instance: [names]}}.
RESULT: {"rows": [[t, values...], ...], "watched": the same rows read through
``Execution.watch`` (with the connected outputs), "error": str | null}.
"""

from __future__ import annotations

import atexit
import json
import os
import sys
from pathlib import Path

from orchestrator.engine.master import Event, Execution, SimulationError
from orchestrator.engine.system import read_osp_system


def main(config_path: str, out_path: str) -> None:
    config = json.loads(Path(config_path).read_text())
    system = read_osp_system(config["system"], tuple(Path(d) for d in config.get("fmu_dirs", [])))
    execution = Execution(
        system,
        config["step"],
        config.get("algorithm", "gauss-seidel"),
        config.get("order"),
        config.get("start_values"),
        config.get("steps"),
    )
    for t, inst, var, value in config.get("events", []):
        execution.add_event(Event(t, inst, var, value))
    rows: list[list[float]] = []
    record = config["record"]

    def observe(ex: Execution, k: int, t: float) -> None:
        row = [t]
        for inst, names in record.items():
            row += [float(v) for v in ex.read(inst, names)]
        rows.append(row)  # ex.read resolves references per call: fine for a test

    execution.add_observer(observe)
    watched_rows: list[list[float]] = []
    readers = [execution.watch(inst, names) for inst, names in record.items()]

    def observe_watched(ex: Execution, k: int, t: float) -> None:
        watched_rows.append([t, *(float(v) for read in readers for v in read())])

    execution.add_observer(observe_watched)
    error = None
    try:
        execution.run(config["duration"])
    except SimulationError as err:
        error = {
            "message": str(err),
            "instance": err.instance,
            "time": err.time,
            "function": err.function,
            "status": err.status,
            "log": err.log,
        }
    Path(out_path).write_text(json.dumps({"rows": rows, "watched": watched_rows, "error": error}))


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
    # The toy FMUs are bare pythonfmu FMUs, without the suite's exit guard (fmus/fmi/teardown):
    # pythonfmu 0.7's use-after-free at exit aborted this process, rarely, with "corrupted
    # double-linked list" after its results were written. End as the command line does.
    sys.stdout.flush()
    sys.stderr.flush()
    atexit._run_exitfuncs()
    os._exit(0)
