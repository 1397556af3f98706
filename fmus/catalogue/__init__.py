"""What the suite builds: each FMU's wrapper, interface contract and OSP variable groups.

The contract is ``shared/spec/interfaces.md`` in code: the names, causalities, types and units a
third-party tool wires the suite by. The build checks every FMU it writes against it, so a
renamed variable fails the build instead of a user's system. One module per FMU; build-time
only, never carried inside the FMUs.
"""

from __future__ import annotations

from .allocator import allocator
from .common import Contract, FmuSpec
from .controller import controller
from .pid import pid
from .plant import plant

__all__ = ["CATALOGUE", "Contract", "FmuSpec"]

CATALOGUE: tuple[FmuSpec, ...] = (plant(), controller(), allocator(), pid())
"""Every FMU ``build_fmus.py`` builds, in build order."""
