"""The suite's co-simulation orchestrator, in two layers.

It knows the FMUs only through their model descriptions and the system file
(``OspSystemStructure.xml``, an SSP); it never imports the numerics the FMUs carry.

- :mod:`.engine`, generic FMI co-simulation: :mod:`~.engine.system` reads system files,
  :mod:`~.engine.master` steps the FMUs (Gauss–Seidel or Jacobi), :mod:`~.engine.recording`
  streams the signals, :mod:`~.engine.scenario` loads and checks scenarios,
  :mod:`~.engine.export` writes a scenario for libcosim, ecos and FMPy. It knows nothing of
  dynamic positioning beyond the scenario file's target and seed.
- :mod:`.study`, the DP studies on top of it: :mod:`~.study.run` (one run into a run folder),
  :mod:`~.study.metrics`, :mod:`~.study.plots`, :mod:`~.study.report`, :mod:`~.study.figures`
  (the paper's figures), :mod:`~.study.sweep` (many runs on Dask), :mod:`~.study.studies` (the
  registered analyses of the sweeps: the paper's Table II, the sea's direction) and
  :mod:`~.study.capability` (the DP capability analysis).
- :mod:`.cli`: the commands, over both.
"""

from .engine.scenario import Scenario, ScenarioError, load_scenario
from .study.run import RunResult, run_scenario

__all__ = ["RunResult", "Scenario", "ScenarioError", "load_scenario", "run_scenario"]
