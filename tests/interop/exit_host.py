"""A plain fmpy host that ends normally: load one FMU, step it, free it, exit with status 0.

    python exit_host.py FMU

Prints one JSON line: whether the FMU's binary was guarded against pythonfmu's fault at exit
(``fmus.fmi.teardown``), read from the FMU's own copy of that module in this interpreter.
Imports fmpy and the standard library only, never the project's packages.
"""

from __future__ import annotations

import argparse
import json
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("fmu")
    args = parser.parse_args()
    model = read_model_description(args.fmu)
    slave = FMU2Slave(
        guid=model.guid,
        unzipDirectory=extract(args.fmu),
        modelIdentifier=model.coSimulation.modelIdentifier,
        instanceName="exit_host",
    )
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    for k in range(3):
        slave.doStep(k * 0.05, 0.05)
    guarded = sorted(
        path
        for name, module in sys.modules.items()
        if name.endswith(".fmi.teardown")
        for path in getattr(module, "_GUARDED", {})
    )
    slave.terminate()
    slave.freeInstance()
    print(json.dumps({"guarded": guarded}))
    return 0  # a normal exit: atexit, static destructors, then each library's destructors


if __name__ == "__main__":
    sys.exit(main())
