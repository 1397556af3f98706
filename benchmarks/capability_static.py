#!/usr/bin/env python3
"""The static DP capability of Vereniki, and its wall time (python benchmarks/capability_static.py).

For every direction the sea can come from (``--directions N``, 0° = on the bow; default 36) and
every failure case (intact and each jet lost), the largest mean wind speed whose sea the
available jets can balance: ``python -m fmus.capability`` (:mod:`fmus.capability`), which prints
the wall time of the whole analysis (the target: ≤ 5 s for 36 directions × 4 cases) and the
table of limits [m/s], with the worst single failure and its direction.
"""

from __future__ import annotations

import sys

from fmus.capability import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
