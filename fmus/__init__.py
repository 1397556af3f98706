"""The suite's FMUs: the numpy-only numerics, the FMI layer and one thin wrapper per FMU.

``build_fmus.py`` (and :func:`fmus.build.build_all`) packs each wrapper with the numerics and
the FMI layer into a self-contained FMI 2.0 co-simulation FMU.
"""
