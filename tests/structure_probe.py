"""Measure which knowns feed an FMU's outputs, through FMI calls alone, and print it as JSON.

Run by ``tests/test_model_structure.py`` in a fresh interpreter (pythonfmu serves every FMU of a
process from one interpreter). Usage::

    python tests/structure_probe.py FMU CONFIG.json RESULT.json

CONFIG: {"parameters": {name: value}, "inputs": {name: value}}: the operating point, set before
the measurement (the rest keep their start values), chosen away from zeros and thresholds so
that a dependency shows.

In initialization mode, each input and each parameter is perturbed in turn (a Real by a few per
cent, or by a small step from zero; an Integer by one; a Boolean flipped; the first candidate the
FMU accepts), every output is read, and the known is restored. An output that moved depends on
that known during initialization. After ``exitInitializationMode`` (and again after one step),
each input is perturbed and every output read before any ``doStep``: an output that moved has a
direct feedthrough at a communication point.

RESULT: {"initial": {output: [knowns]}, "step": {output: [inputs]}, "refused": [knowns no
candidate could perturb], "noisy": [outputs that move with nothing changed, left out: a wall
time], "log": [[status, message], ...]}.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

LOG: list[list[Any]] = []


def _logger(env: object, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    LOG.append([int(status), message.decode(errors="replace")])


def _candidates(var: Any, value: Any) -> list[Any]:
    if var.type == "Boolean":
        return [not value]
    if var.type == "Integer":
        return [value + 1, value - 1]
    if value == 0.0:
        return [0.05, -0.05, 1.0]
    return [value * 1.03, value * 0.97, value + 0.05]


class Probe:
    def __init__(self, slave: FMU2Slave, variables: list[Any]) -> None:
        self.slave = slave
        self.outputs = [v for v in variables if v.causality == "output"]

    def get(self, var: Any) -> Any:
        get = {"Real": self.slave.getReal, "Integer": self.slave.getInteger}.get(
            var.type, self.slave.getBoolean
        )
        return get([var.valueReference])[0]

    def set(self, var: Any, value: Any) -> None:
        put = {"Real": self.slave.setReal, "Integer": self.slave.setInteger}.get(
            var.type, self.slave.setBoolean
        )
        put([var.valueReference], [value])

    def snapshot(self) -> dict[str, Any]:
        return {o.name: self.get(o) for o in self.outputs}

    def moved(self, var: Any, base: dict[str, Any]) -> list[str] | None:
        """Outputs that move when ``var`` is perturbed (``None``: no candidate was accepted)."""
        value = self.get(var)
        try:
            for candidate in _candidates(var, value):
                before = len(LOG)
                self.set(var, candidate)
                now = self.snapshot()
                if any(status > 0 for status, _ in LOG[before:]):
                    continue  # the FMU refused this value (logged): try the next
                return [n for n, v in now.items() if v != base[n]]
            return None
        finally:
            self.set(var, value)


def main(fmu: str, config_path: str, result_path: str) -> None:
    with open(config_path) as f:
        config = json.load(f)
    md = read_model_description(fmu)
    variables = {v.name: v for v in md.modelVariables}
    slave = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(fmu),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="probe",
    )
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(_logger)
    slave.instantiate(callbacks=callbacks, loggingOn=True)
    probe = Probe(slave, md.modelVariables)
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    for name, value in {**config.get("parameters", {}), **config["inputs"]}.items():
        probe.set(variables[name], value)
    knowns = [v for v in md.modelVariables if v.causality in ("input", "parameter")]
    initial: dict[str, list[str]] = {o.name: [] for o in probe.outputs}
    refused: list[str] = []
    base = probe.snapshot()
    # An output that moves with nothing changed (a wall time) is noise, not a dependency.
    probe.set(knowns[0], probe.get(knowns[0]))
    noisy = [n for n, v in probe.snapshot().items() if v != base[n]]
    probe.outputs = [o for o in probe.outputs if o.name not in noisy]
    base = {n: v for n, v in base.items() if n not in noisy}
    for known in knowns:
        moved = probe.moved(known, base)
        if moved is None:
            refused.append(known.name)
            continue
        for name in moved:
            initial[name].append(known.name)
    assert probe.snapshot() == base, "restoring every known did not restore the outputs"
    slave.exitInitializationMode()
    step: dict[str, list[str]] = {o.name: [] for o in probe.outputs}
    inputs = [v for v in md.modelVariables if v.causality == "input"]
    h = float(md.defaultExperiment.stepSize)
    for k in range(2):  # at the first communication point, and after one step
        base = probe.snapshot()
        for var in inputs:
            for name in probe.moved(var, base) or ():
                if var.name not in step[name]:
                    step[name].append(var.name)
        slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
    slave.terminate()
    slave.freeInstance()
    with open(result_path, "w") as out:
        json.dump(
            {"initial": initial, "step": step, "refused": refused, "noisy": noisy, "log": LOG}, out
        )


if __name__ == "__main__":
    try:
        main(*sys.argv[1:4])
    except Exception:
        print("FMU log:", *LOG, sep="\n  ", file=sys.stderr)
        raise
