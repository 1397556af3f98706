"""The controller FMU, ``BacksteppingController``: a wrapper over the backstepping numerics."""
