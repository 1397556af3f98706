"""The static DP capability as a command-line tool: the model's own analysis, for any caller.

``python -m fmus.capability [--directions N] [--cases intact,A,B,C] [--set NAME=VALUE …] [--json]``
prints, for every direction the sea comes from (0° = on the bow, clockwise) and every failure
case, the largest mean wind speed whose mean load the available jets balance
(:func:`fmus.numerics.capability.static_limit`), for the plant with the given parameters (its
flat FMU parameter names, as a scenario's ``[parameters.plant]`` sets them). With ``--json`` it
prints one JSON document: the limits, the environment used (the current, the WMO table), the
jets' positions and the wall time.

The orchestrator's capability study runs this tool in a subprocess: it never imports ``fmus``
(the FMUs carry this package; the orchestrator knows them by their model descriptions only).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

from .numerics.capability import FAILURE_CASES, static_limit
from .numerics.environment import WMO_BEAUFORT
from .numerics.errors import ParameterError
from .numerics.geometry import column_positions
from .numerics.parameters import JETS, from_flat, specs
from .numerics.plant import REFERENCE_WAVE_HEIGHT, PlantParams

__all__ = ["main", "static_table"]


def static_table(
    directions_deg: Sequence[float],
    cases: Sequence[str] = FAILURE_CASES,
    plant: Mapping[str, Any] | None = None,
    tolerance: float = 0.01,
) -> dict[str, Any]:
    """The static limits (a JSON-ready dict, the tool's ``--json`` output) for the plant whose
    flat parameters ``plant`` gives (the rest at their defaults).

    Raises ``ValueError`` for an unknown case and :class:`~.numerics.errors.ParameterError` for
    a bad parameter.
    """
    unknown = [c for c in cases if c not in FAILURE_CASES]
    if unknown:
        raise ValueError(f"unknown failure case(s) {unknown}: one of {', '.join(FAILURE_CASES)}")
    params = from_flat(PlantParams, dict(plant or {}))
    start = time.perf_counter()
    rows = []
    for case in cases:
        near = None  # each direction's bisection bracketed by its neighbour's limit
        for degrees in directions_deg:
            limit = static_limit(params, math.radians(degrees), case, tolerance, near)
            near = limit.wind_speed
            forces = limit.forces.reshape(3, 2)
            rows.append(
                {
                    "from_deg": degrees,
                    "case": case,
                    "wind_speed": limit.wind_speed,
                    "utilisation": limit.utilisation,
                    "thrust": {j: float(math.hypot(*f)) for j, f in zip(JETS, forces, strict=True)},
                }
            )
    positions = column_positions(params.d_AG, params.d_DG, params.d_DC)
    return {
        "limits": rows,
        "tolerance": tolerance,
        "current_speed": params.current.speed,
        "thrust_max": params.thrust_max,
        "drift_mean": params.waves.drift_mean,
        "beaufort": [
            {
                "number": n,
                "wind_upper": u,
                "wave_height": h,
                "drift_mean": params.waves.drift_mean * (h / REFERENCE_WAVE_HEIGHT) ** 2,
            }
            for n, u, h in WMO_BEAUFORT
        ],
        "jets": {j: [float(x), float(y)] for j, (x, y) in zip(JETS, positions, strict=True)},
        "wall_time_s": time.perf_counter() - start,
    }


def _value(text: str) -> Any:
    """A ``--set`` value: JSON where it parses (numbers, true/false), the text otherwise."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m fmus.capability", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--directions", type=int, default=36, help="directions (default 36)")
    parser.add_argument(
        "--cases", default=",".join(FAILURE_CASES), help="failure cases (default all)"
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a plant parameter by its FMU name, e.g. current.speed=0.5 (repeatable)",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document")
    args = parser.parse_args(argv)
    if args.directions <= 0:
        parser.error(f"--directions must be > 0, not {args.directions}")
    plant: dict[str, Any] = {}
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep or not name:
            parser.error(f"--set takes NAME=VALUE, not {item!r}")
        plant[name.strip()] = _value(text.strip())
    known = {s.name for s in specs(PlantParams)}
    bad = [n for n in plant if n not in known]
    if bad:
        parser.error(f"unknown plant parameter(s): {', '.join(bad)}")
    degrees = [360.0 * k / args.directions for k in range(args.directions)]
    cases = [c.strip() for c in args.cases.split(",") if c.strip()]
    try:
        table = static_table(degrees, cases, plant)
    except (ValueError, ParameterError) as err:
        parser.error(str(err))
    try:
        _print(table, args.json, degrees, cases)
    except BrokenPipeError:  # `python -m fmus.capability | head`: the reader left
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0


def _print(table: dict[str, Any], as_json: bool, degrees: list[float], cases: list[str]) -> None:
    if as_json:
        print(json.dumps(table))
        return
    limits = {(r["case"], r["from_deg"]): r["wind_speed"] for r in table["limits"]}
    print(
        f"static capability, {len(degrees)} directions x {len(cases)} cases "
        f"(current {table['current_speed']:g} m/s): {table['wall_time_s']:.2f} s\n"
    )
    print("| from [deg] | " + " | ".join(cases) + " |")
    print("|---|" + "---|" * len(cases))
    for d in degrees:
        print(f"| {d:g} | " + " | ".join(f"{limits[(c, d)]:.2f}" for c in cases) + " |")
    failures = [c for c in cases if c != "intact"]
    if failures:
        speed, case, d = min((limits[(c, d)], c, d) for c in failures for d in degrees)
        print(f"\nworst single failure: jet {case} lost, sea from {d:g}°: {speed:.2f} m/s")


if __name__ == "__main__":
    sys.exit(main())
