"""What the suite builds: each FMU's wrapper, interface contract and OSP variable groups.

Each entry derives from the FMU's declared interface (:mod:`fmus.interfaces`) and parameter
set: the names, causalities, types and units a third-party tool wires the suite by. The build
checks every FMU it writes against its entry, and the interface tables of the docs
(``python -m fmus.docs``, held by the tests) show what was built. One module per FMU;
build-time only, never carried inside the FMUs.
"""

from __future__ import annotations

from .allocator import allocator
from .common import Contract, FmuSpec
from .controller import controller
from .mpc import mpc
from .pid import pid
from .plant import plant

__all__ = ["CATALOGUE", "Contract", "FmuSpec"]

CATALOGUE: tuple[FmuSpec, ...] = (plant(), controller(), allocator(), pid(), mpc())
"""Every FMU ``build_fmus.py`` builds, in build order."""
