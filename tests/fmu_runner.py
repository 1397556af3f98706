"""Run one or more FMUs through fmpy's low-level API and print the results as JSON.

Used by the tests in a fresh subprocess (pythonfmu serves every FMU of a process from one
interpreter, so each load must be isolated from the test process). Usage::

    python tests/fmu_runner.py CONFIG.json RESULT.json

CONFIG: {"block_modules": [top-level packages no import may find], "runs": [{"fmu": path,
"parameters": {name: value}, "inputs": {name: value},
"steps": n, "step_size": h, "outputs": [names], "events": [[step, {name: value}]]}, ...]}.
All runs are instantiated first, then initialised, then stepped in lockstep. Writes one JSON
object to RESULT: {"runs": [{"trajectory": [[values at t0], [after step 1], ...],
"error": str | null, "failed_at": step | null}], "log": [[instance, status, message], ...]}.
"""

from __future__ import annotations

import json
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

LOG: list[list[object]] = []


def _logger(env: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    LOG.append([instance.decode(), int(status), message.decode(errors="replace")])


def _set(slave: FMU2Slave, md_vars: dict, values: dict) -> None:
    for name, value in values.items():
        var = md_vars[name]
        if var.type == "Real":
            slave.setReal([var.valueReference], [float(value)])
        elif var.type == "Integer":
            slave.setInteger([var.valueReference], [int(value)])
        elif var.type == "Boolean":
            slave.setBoolean([var.valueReference], [bool(value)])


def _get(slave: FMU2Slave, md_vars: dict, names: list[str]) -> list[float]:
    out = []
    for name in names:
        var = md_vars[name]
        if var.type == "Real":
            out.append(slave.getReal([var.valueReference])[0])
        elif var.type == "Integer":
            out.append(float(slave.getInteger([var.valueReference])[0]))
        else:
            out.append(float(slave.getBoolean([var.valueReference])[0]))
    return out


class _Blocker:
    """A meta-path finder refusing some top-level packages: proves an FMU does not need them."""

    def __init__(self, names: list[str]) -> None:
        self.names = set(names)

    def find_spec(self, name: str, path: object = None, target: object = None) -> None:
        if name.split(".", maxsplit=1)[0] in self.names:
            raise ModuleNotFoundError(f"{name} is blocked in this host", name=name)


def main(path: str, out: str) -> None:
    with open(path) as f:
        config = json.load(f)
    if config.get("block_modules"):
        sys.meta_path.insert(0, _Blocker(config["block_modules"]))
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(_logger)
    runs = []
    for i, run in enumerate(config["runs"]):
        md = read_model_description(run["fmu"])
        slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=extract(run["fmu"]),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=run.get("instance", f"fmu{i}"),
        )
        slave.instantiate(loggingOn=True, callbacks=callbacks)
        runs.append(
            {
                "run": run,
                "slave": slave,
                "vars": {v.name: v for v in md.modelVariables},
                "trajectory": [],
                "error": None,
                "failed_at": None,
            }
        )
    for r in runs:
        try:
            r["slave"].setupExperiment(startTime=0.0)
            r["slave"].enterInitializationMode()
            _set(r["slave"], r["vars"], r["run"].get("parameters", {}))
            _set(r["slave"], r["vars"], r["run"].get("inputs", {}))
            r["slave"].exitInitializationMode()
            r["trajectory"].append(_get(r["slave"], r["vars"], r["run"]["outputs"]))
        except Exception as err:  # report, do not crash: the test asserts on it
            r["error"], r["failed_at"] = f"{type(err).__name__}: {err}", 0
    steps = max(r["run"].get("steps", 0) for r in runs)
    for k in range(steps):
        for r in runs:
            run = r["run"]
            stopped = r["failed_at"] is not None and not run.get("continue_on_error", False)
            if stopped or k >= run.get("steps", 0):
                continue
            events = {int(s): v for s, v in run.get("events", [])}
            try:
                _set(r["slave"], r["vars"], events.get(k, {}))
                r["slave"].doStep(
                    currentCommunicationPoint=k * run["step_size"],
                    communicationStepSize=run["step_size"],
                )
            except Exception as err:  # report, do not crash: the test asserts on it
                if r["failed_at"] is None:
                    r["error"], r["failed_at"] = f"{type(err).__name__}: {err}", k + 1
                if not run.get("continue_on_error", False):
                    continue
            r["trajectory"].append(_get(r["slave"], r["vars"], run["outputs"]))
    for r in runs:
        for teardown in (r["slave"].terminate, r["slave"].freeInstance):
            try:
                teardown()
            except Exception as err:  # after a fatal status the FMU may refuse; keep going
                LOG.append([r["run"].get("instance", "?"), -1, f"teardown: {err}"])
    result = {
        "runs": [
            {"trajectory": r["trajectory"], "error": r["error"], "failed_at": r["failed_at"]}
            for r in runs
        ],
        "log": LOG,
    }
    with open(out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
