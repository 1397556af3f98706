#!/usr/bin/env python3
"""The static DP capability of Vereniki, and its wall time (python benchmarks/capability_static.py).

For every direction the sea can come from (``--directions N``, 0° = on the bow) and every failure
case (intact and each jet lost), the largest mean wind speed whose sea (the plant's
``sea_state`` convention: wind, waves and current from one direction, the drift with the WMO
wave height squared, the current at its site value) the available jets can balance
(:func:`fmus.numerics.capability.static_limit`). Prints the wall time of the whole analysis and
the table of limits [m/s], with the worst single failure and its direction.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from fmus.numerics.capability import FAILURE_CASES, static_limit
from fmus.numerics.plant import PlantParams


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--directions", type=int, default=36, help="directions (default 36)")
    args = parser.parse_args(argv)
    if args.directions <= 0:
        print(f"error: --directions must be > 0, not {args.directions}", file=sys.stderr)
        return 2
    params = PlantParams()
    degrees = [360.0 * k / args.directions for k in range(args.directions)]
    start = time.perf_counter()
    limits = {
        case: [static_limit(params, math.radians(d), case).wind_speed for d in degrees]
        for case in FAILURE_CASES
    }
    wall = time.perf_counter() - start
    print(
        f"static capability, {args.directions} directions x {len(FAILURE_CASES)} cases "
        f"(current {params.current.speed:g} m/s): {wall:.2f} s\n"
    )
    print("| from [deg] | " + " | ".join(FAILURE_CASES) + " |")
    print("|---|" + "---|" * len(FAILURE_CASES))
    for k, d in enumerate(degrees):
        print(f"| {d:g} | " + " | ".join(f"{limits[c][k]:.2f}" for c in FAILURE_CASES) + " |")
    worst = min(
        ((limits[c][k], c, d) for c in FAILURE_CASES[1:] for k, d in enumerate(degrees)),
        key=lambda item: item[0],
    )
    print(
        f"\nworst single failure: jet {worst[1]} lost, sea from {worst[2]:g}°: {worst[0]:.2f} m/s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
