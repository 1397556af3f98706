"""The generic co-simulation engine: system files, the fmpy master, recording, scenarios, export.

Nothing here imports the study layer (:mod:`orchestrator.study`) or the ``fmus`` package.
"""
