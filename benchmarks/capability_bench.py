#!/usr/bin/env python3
"""Wall time of the DP capability analysis, and its throughput against the ideal.

``python benchmarks/capability_bench.py [--full] [--workers N] [--out DIR]`` runs the quick
analysis (the command's defaults: 12 directions, intact and the worst single failure, seed 1;
the target is ≤ 10 min on 2 cores), or with ``--full`` the full one, into a fresh folder
(a temporary one unless ``--out``; ``--directions N`` analyses N directions only, a slice whose
wall time scales to the whole), and prints:

- the wall time of the whole analysis and of its static part;
- the trials run, and the sum of their wall times (each a fresh interpreter running one
  scenario: start-up, FMU loading, the run);
- the ideal wall time, that sum over the workers (every worker busy all the time), and the
  efficiency, ideal over measured;
- the per-trial overhead: a trial's wall time against the run's own wall time (``run.json``)
  for one trial rerun alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from orchestrator.study.capability import CapabilityOptions, run_capability


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the full analysis (hours)")
    parser.add_argument(
        "--directions", type=int, help="fewer directions: a slice of the analysis, to scale up"
    )
    parser.add_argument("--settle", type=float, help="[s] before the window (a shorter check)")
    parser.add_argument("--window", type=float, help="[s] the assessment window")
    parser.add_argument("--resolution", type=float, help="[m/s] of the bisection")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--out", type=Path, help="the analysis folder (default: temporary)")
    args = parser.parse_args(argv)
    options = CapabilityOptions.full() if args.full else CapabilityOptions()
    given = {
        k: getattr(args, k)
        for k in ("directions", "settle", "window", "resolution")
        if getattr(args, k) is not None
    }
    options = replace(options, **given)
    with tempfile.TemporaryDirectory(prefix="vereniki_capability_") as tmp:
        out = args.out or Path(tmp) / "capability"
        if (out / "capability.csv").exists():
            print(f"error: {out} holds an analysis already: give a fresh --out", file=sys.stderr)
            return 2
        start = time.perf_counter()
        result = run_capability(options, out, workers=args.workers)
        wall = time.perf_counter() - start
        trials = result.trials
        total = float(trials["wall_time_s"].sum())
        ideal = total / args.workers
        print(
            f"capability ({'full' if args.full else 'quick'}): {options.directions} directions, "
            f"{', '.join(result.failures)}, seeds {list(options.seeds)}, {options.duration:g} s "
            f"trials, {args.workers} workers"
        )
        static = result.static.wall_time_s
        print(f"wall time {wall:.0f} s ({wall / 60:.1f} min); static part {static:.2f} s")
        each = total / len(trials)
        print(f"trials {len(trials)}: {total:.0f} s of trial wall time, {each:.2f} s each")
        efficiency = ideal / wall
        print(f"ideal {ideal:.0f} s (the trials over {args.workers} workers): {efficiency:.0%}")
        row = trials.iloc[0]
        rerun = Path(tmp) / "rerun"
        started = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "orchestrator", "-q", "run", str(row["scenario_file"]),
             "--set", f"plant.seed={row['seed']}", "--no-plots", "--out", str(rerun)],
            check=True,
        )  # fmt: skip
        alone = time.perf_counter() - started
        run = json.loads((rerun / "run.json").read_text())
        print(
            f"one trial alone: {alone:.2f} s in its interpreter, of which the run "
            f"{run['wall_time']:.2f} s: {alone - run['wall_time']:.2f} s start-up and loading"
        )
        for line in (
            (result.limits.groupby("failure")["wind_speed"].describe()).to_string().splitlines()
        ):
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
