#!/usr/bin/env python3
"""Build every FMU of the suite: ``python build_fmus.py [--dest DIR] [--only NAME ...]``.

Each run is a clean build into ``build/fmus/`` (or ``--dest``): the FMUs, and beside each its
``<modelName>_OspModelDescription.xml``. The build verifies what it wrote (zip layout,
``fmpy validate``, the interface contract, the OSP file) and exits non-zero listing every problem.
"""

from __future__ import annotations

import sys

from fmus.build import build_all, main

__all__ = ["build_all", "main"]

if __name__ == "__main__":
    sys.exit(main())
