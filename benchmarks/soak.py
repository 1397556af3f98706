#!/usr/bin/env python3
"""Soak: a long station-keeping run with full recording (python benchmarks/soak.py).

Runs the ``station-keeping`` scenario for ``--hours`` simulated hours (default 6) through the
command line, in a fresh process, recording every output of every FMU at every macro step
(20 Hz), with the report and plots. Prints

- the wall time and real-time factor;
- the resident memory of the run's process, sampled during the run, and its peak
  (``getrusage`` of the child: the target is ≤ 300 MB);
- the size of ``signals.csv``;
- per simulated hour: RMS and max distance to the target, max heading error, RMS error of the
  controller's position estimate, and the thrust-squared spent in that hour. No drift means
  the last hours look like the first ones after the approach.

Needs the FMUs built (``python build_fmus.py``).
"""

from __future__ import annotations

import argparse
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.engine.scenario import builtin_scenarios

COLUMNS = [
    "time",
    "plant.pose.x",
    "plant.pose.y",
    "plant.pose.psi",
    "controller.estimate.x",
    "controller.estimate.y",
    "plant.energy.thrust_squared",
]


def _rss_mib(pid: int) -> float | None:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    match = re.search(r"VmRSS:\s+(\d+) kB", status)
    return int(match.group(1)) / 1024 if match else None


def _hourly(signals_csv: Path) -> pd.DataFrame:
    """Per simulated hour, read in chunks (the file holds every output at 20 Hz)."""
    parts = []
    for chunk in pd.read_csv(signals_csv, usecols=COLUMNS, chunksize=200_000):
        # hour h holds (3600 h, 3600 (h + 1)]; t = 0 belongs to hour 0
        chunk["hour"] = np.maximum(np.ceil(chunk["time"] / 3600.0) - 1, 0).astype(int)
        chunk["d2"] = chunk["plant.pose.x"] ** 2 + chunk["plant.pose.y"] ** 2
        chunk["e2"] = (chunk["controller.estimate.x"] - chunk["plant.pose.x"]) ** 2 + (
            chunk["controller.estimate.y"] - chunk["plant.pose.y"]
        ) ** 2
        chunk["psi"] = np.degrees(np.abs(np.angle(np.exp(1j * chunk["plant.pose.psi"]))))
        parts.append(
            chunk.groupby("hour").agg(
                n=("d2", "size"),
                d2=("d2", "sum"),
                d_max=("d2", "max"),
                psi_max=("psi", "max"),
                e2=("e2", "sum"),
                energy_end=("plant.energy.thrust_squared", "max"),
            )
        )
    agg = (
        pd.concat(parts)
        .groupby(level=0)
        .agg(
            {
                "n": "sum",
                "d2": "sum",
                "d_max": "max",
                "psi_max": "max",
                "e2": "sum",
                "energy_end": "max",
            }
        )
    )
    energy = agg["energy_end"].diff().fillna(agg["energy_end"]) / 1e6
    return pd.DataFrame(
        {
            "RMS distance [m]": np.sqrt(agg["d2"] / agg["n"]),
            "max distance [m]": np.sqrt(agg["d_max"]),
            "max heading error [deg]": agg["psi_max"],
            "RMS estimate error [m]": np.sqrt(agg["e2"] / agg["n"]),
            "thrust² in the hour [kN²·s]": energy,
        }
    ).rename_axis("hour")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hours", type=float, default=6.0, help="simulated hours")
    parser.add_argument("--out", type=Path, help="keep the run folder here (default: temporary)")
    parser.add_argument("--no-plots", action="store_true", help="no plots (report only)")
    parser.add_argument("--sample", type=float, default=5.0, help="memory sampling period [s]")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(args.out or tmp)
        base.mkdir(parents=True, exist_ok=True)
        text = builtin_scenarios()["station-keeping"].read_text()
        full, count = re.subn(r"(?m)^interval = .*$", "interval = 0.05  # every step", text)
        if count != 1:
            sys.exit("station-keeping.toml: expected one [record] interval to replace")
        scenario = base / "soak.toml"
        scenario.write_text(full)
        run_dir = base / "run"
        command = [sys.executable, "-m", "orchestrator", "-q", "run", str(scenario)]
        command += ["--duration", str(args.hours * 3600), "--out", str(run_dir)]
        command += ["--no-plots"] if args.no_plots else []
        start = time.perf_counter()
        proc = subprocess.Popen(command)
        samples: list[tuple[float, float]] = []
        while proc.poll() is None:
            rss = _rss_mib(proc.pid)
            if rss is not None:
                samples.append((time.perf_counter() - start, rss))
            time.sleep(args.sample)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            sys.exit(f"the soak run failed (exit {proc.returncode})")
        peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # kB → MiB
        signals = run_dir / "signals.csv"
        print(f"soak: station-keeping, {args.hours:g} h simulated, every output at 20 Hz")
        print(f"wall time {wall:.0f} s, real-time factor {args.hours * 3600 / wall:.1f}")
        print(f"signals.csv {signals.stat().st_size / 2**20:.0f} MiB")
        print(f"peak resident memory {peak:.0f} MiB (target <= 300 MB = 286 MiB)")
        if samples:
            marks = sorted({0, len(samples) // 4, len(samples) // 2, 3 * len(samples) // 4})
            marks.append(len(samples) - 1)
            shown = ", ".join(f"{samples[i][1]:.0f} MiB at {samples[i][0]:.0f} s" for i in marks)
            print(f"resident memory during the run: {shown}")
        print()
        with pd.option_context("display.float_format", "{:.3f}".format, "display.width", 120):
            print(_hourly(signals).to_string())


if __name__ == "__main__":
    main()
