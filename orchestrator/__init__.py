"""The suite's co-simulation orchestrator: a generic fmpy master, scenarios, runs, reports.

It knows the FMUs only through their model descriptions and the system file
(``OspSystemStructure.xml``); it never imports the numerics the FMUs carry.

- :mod:`.system` reads the system file; :mod:`.master` steps the FMUs (Gauss–Seidel or Jacobi);
- :mod:`.scenario` loads and validates scenarios; :mod:`.run` runs one into a run folder;
- :mod:`.metrics`, :mod:`.plots`, :mod:`.report`: what a run reports; :mod:`.cli`: the commands.
"""

from .run import RunResult, run_scenario
from .scenario import Scenario, ScenarioError, load_scenario

__all__ = ["RunResult", "Scenario", "ScenarioError", "load_scenario", "run_scenario"]
