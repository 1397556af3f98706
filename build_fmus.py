#!/usr/bin/env python3
"""Build every FMU of the suite: ``python build_fmus.py [--dest DIR] [--only NAME ...]``.

Each run is a clean build into ``build/fmus/`` (or ``--dest``): the FMUs, and beside each its
``<modelName>_OspModelDescription.xml``. The build verifies what it wrote (zip layout,
``fmpy validate``, the interface contract, the OSP file) and exits non-zero listing every problem.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fmus.build import DEFAULT_DEST, BuildError, build_all

__all__ = ["build_all", "main"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--dest", type=Path, default=DEFAULT_DEST, help=f"output folder (default: {DEFAULT_DEST})"
    )
    parser.add_argument("--only", nargs="+", metavar="NAME", help="build only these FMUs")
    args = parser.parse_args(argv)
    try:
        built = build_all(args.dest, args.only)
    except (BuildError, ValueError) as err:
        print(f"build failed: {err}", file=sys.stderr)
        return 1
    for fmu in built:
        osp = fmu.with_name(f"{fmu.stem}_OspModelDescription.xml")
        print(f"built {fmu} ({fmu.stat().st_size // 1024} KiB) and {osp.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
