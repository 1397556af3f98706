#!/usr/bin/env python3
"""Cases per second of a sweep, serially and on a LocalCluster (python benchmarks/sweep_bench.py).

Runs the same small sweep (paper-a, ``--cases`` seeds, ``--duration`` s each) twice — one case
after another, then on ``--workers`` Dask worker processes — and prints the throughput of each
and the speed-up (the target on 2 cores: ≥ 1.7×). Needs the FMUs built (``python build_fmus.py``).

The default, 32 cases, is a sweep long enough for the LocalCluster's start and shut-down
(≈ 0.75 s measured) to weigh on it as little as on a real sweep (Table II: 600 cases): a case of
107 s takes ≈ 1.1 s, and 16 cases on 2 workers take only ≈ 10 s.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from orchestrator.study.sweep import load_sweep, run_sweep


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=32, help="number of cases (seeds)")
    parser.add_argument("--duration", type=float, default=107.0, help="simulated seconds per case")
    parser.add_argument("--workers", type=int, default=2, help="Dask worker processes")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.toml"
        spec.write_text(
            f'title = "bench"\nseeds = {list(range(1, args.cases + 1))}\n'
            f'duration = {args.duration}\n[[variants]]\nname = "A"\n'
            'scenario = "paper-a"\n'
        )
        sweep = load_sweep(spec)
        results = {}
        for label, kwargs in (
            ("serial", {"serial": True}),
            (f"{args.workers} workers", {"workers": args.workers}),
        ):
            start = time.perf_counter()
            rows = run_sweep(sweep, Path(tmp) / label.replace(" ", "-"), **kwargs)
            wall = time.perf_counter() - start
            assert (rows["status"] == "ok").all(), rows["error"].tolist()
            results[label] = len(rows) / wall
            print(
                f"{label:>10}: {len(rows)} cases of {args.duration:g} s in {wall:6.1f} s = "
                f"{results[label]:.3f} cases/s"
            )
        values = list(results.values())
        print(f"speed-up: {values[1] / values[0]:.2f}x (target >= 1.7x on 2 cores)")


if __name__ == "__main__":
    main()
