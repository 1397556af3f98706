"""The DP studies on the engine: runs and their metrics, plots and reports, the paper's tables
and figures, sweeps on Dask and the capability analysis.

It imports the engine (:mod:`orchestrator.engine`), never the ``fmus`` package: the FMUs are
known through their model descriptions, and the model's own analyses (the static capability)
are run as the ``fmus`` package's command-line tools.
"""
