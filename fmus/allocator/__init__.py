"""The allocator FMU, ``ThrustAllocator``: a thin wrapper over :mod:`fmus.numerics.allocation`."""
