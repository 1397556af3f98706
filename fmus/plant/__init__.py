"""The plant FMU, ``VerenikiPlant``: a thin wrapper over :mod:`fmus.numerics.plant`."""
