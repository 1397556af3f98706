"""Pure numerics of the Vereniki suite: numpy only, carried inside every FMU.

Modules: :mod:`.parameters` (validated parameter sets), :mod:`.kinematics`, :mod:`.geometry`
(the control matrix B), :mod:`.hydrodynamics`, :mod:`.environment`, :mod:`.jets`,
:mod:`.sensors` and :mod:`.plant` (the platform model's state, step and outputs).
Nothing here imports pythonfmu, fmpy or the orchestrator.
"""
