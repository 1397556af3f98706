"""Run an exported system with OSP's libcosim (through libcosimpy) and write a CSV.

A third-party user's path: this script imports only libcosimpy and the standard library, never
the project's own packages.

    python libcosim_run.py CONFIG OUT.csv --step 0.05 --duration 107 \
        --record plant.pose.x plant.pose.y plant.pose.psi plant.energy.thrust_squared

CONFIG is an ``OspSystemStructure.xml`` (or a folder holding one), or an SSP: a ``.ssp`` zip, a
``.ssd`` file, or a folder holding ``SystemStructure.ssd``. The CSV has a ``time`` column (s)
then one column per recorded ``instance.variable``; one row at the start time and one after
every macro step. Floats are written with ``repr`` (round-trip exact).

Exit status: 0 on success, 1 on any failure (message on stderr), 2 on bad usage, 124 on timeout.
"""

from __future__ import annotations

import argparse
import csv
import difflib
import faulthandler
import os
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path

PROG = "libcosim_run"
NS_PER_S = 1_000_000_000
TIMEOUT_EXIT = 124


class RunError(Exception):
    """A failure to report on stderr before exiting with status 1."""


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("config", type=Path, help="OspSystemStructure.xml, .ssp, .ssd or folder")
    parser.add_argument("out", type=Path, help="CSV file to write")
    parser.add_argument("--step", type=float, default=0.05, help="macro step, s (default 0.05)")
    parser.add_argument("--duration", type=float, required=True, help="simulated time, s")
    parser.add_argument(
        "--record",
        nargs="+",
        required=True,
        metavar="INSTANCE.VARIABLE",
        help="variables to record, e.g. plant.pose.x",
    )
    parser.add_argument(
        "--format",
        choices=("auto", "osp", "ssp"),
        default="auto",
        help="configuration format (default: from the file name)",
    )
    parser.add_argument(
        "--timeout", type=float, default=900.0, help="wall-clock limit, s (default 900)"
    )
    parser.add_argument(
        "--log-level",
        default="warning",
        choices=("trace", "debug", "info", "warning", "error", "fatal"),
        help="libcosim's console log level (default warning)",
    )
    args = parser.parse_args(argv)
    if not args.step > 0:
        parser.error("--step must be positive")
    if not args.duration > 0:
        parser.error("--duration must be positive")
    n_steps = round(args.duration / args.step)
    if n_steps < 1 or abs(n_steps * args.step - args.duration) > 1e-9 * max(1.0, args.duration):
        parser.error(f"--duration {args.duration} is not a whole number of --step {args.step}")
    args.n_steps = n_steps
    args.step_ns = round(args.step * NS_PER_S)
    if abs(args.step_ns - args.step * NS_PER_S) > 1e-3:
        parser.error(f"--step {args.step} is not a whole number of nanoseconds")
    if not args.timeout > 0:
        parser.error("--timeout must be positive")
    return args


def _detect_format(config: Path, requested: str) -> str:
    if not config.exists():
        raise RunError(f"configuration not found: {config}")
    if requested != "auto":
        return requested
    if config.is_dir():
        if (config / "OspSystemStructure.xml").is_file():
            return "osp"
        if (config / "SystemStructure.ssd").is_file():
            return "ssp"
        raise RunError(f"{config} holds neither OspSystemStructure.xml nor SystemStructure.ssd")
    suffix = config.suffix.lower()
    if suffix in (".ssp", ".ssd"):
        return "ssp"
    if suffix == ".xml":
        return "osp"
    raise RunError(f"cannot tell the format of {config}: use --format osp|ssp")


def _start_watchdog(timeout: float) -> None:
    """Exit with status 124 after `timeout` s of wall time, even inside native code."""

    def expire() -> None:
        sys.stderr.write(f"{PROG}: error: timed out after {timeout:g} s of wall time\n")
        sys.stderr.flush()
        os._exit(TIMEOUT_EXIT)

    timer = threading.Timer(timeout, expire)
    timer.daemon = True
    timer.start()
    # Backstop for a hang that holds the GIL: dump the stacks and exit (status 1).
    faulthandler.dump_traceback_later(timeout + 30.0, exit=True)


def run(args: argparse.Namespace) -> int:
    """Run the execution and write the CSV; return the number of data rows."""
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise RunError(f"libcosimpy is not importable: {exc}") from exc

    def last_error() -> str:
        try:
            from libcosimpy._internal import get_last_error_message

            return get_last_error_message() or "(no message)"
        except Exception as exc:
            return f"(no libcosim error message: {exc})"

    log_output_level(getattr(CosimLogLevel, args.log_level.upper()))
    fmt = _detect_format(args.config, args.format)
    config = str(args.config.resolve())
    try:
        if fmt == "osp":
            execution = CosimExecution.from_osp_config_file(config)
        else:
            execution = CosimExecution.from_ssp_file(config, args.step_ns)
    except AssertionError as exc:
        raise RunError(f"libcosim could not load {args.config} ({fmt}): {last_error()}") from exc

    # Resolve every recorded name to (slave index, value reference, type).
    instances = {info.name.decode(): info.index for info in execution.slave_infos()}
    columns: list[tuple[str, int, int, CosimVariableType]] = []
    variables_by_slave: dict[int, dict[str, tuple[int, int]]] = {}
    for name in args.record:
        instance, _, variable = name.partition(".")
        if instance not in instances or not variable:
            raise RunError(
                f"--record {name!r}: expected INSTANCE.VARIABLE with INSTANCE one of "
                f"{sorted(instances)}"
            )
        index = instances[instance]
        if index not in variables_by_slave:
            variables_by_slave[index] = {
                v.name.decode(): (v.reference, v.type) for v in execution.slave_variables(index)
            }
        known = variables_by_slave[index]
        if variable not in known:
            close = difflib.get_close_matches(variable, list(known), n=5)
            raise RunError(f"{instance} has no variable {variable!r} (close: {close})")
        reference, type_code = known[variable]
        var_type = CosimVariableType(type_code)
        if var_type not in (CosimVariableType.REAL, CosimVariableType.INTEGER):
            raise RunError(
                f"--record {name!r} is {var_type.name}: only REAL and INTEGER variables can be "
                "recorded (the time-series observer that gives the t0 row covers only those)"
            )
        columns.append((name, index, reference, var_type))

    last_values = CosimObserver.create_last_value()
    series = CosimObserver.create_time_series()
    if not (execution.add_observer(last_values) and execution.add_observer(series)):
        raise RunError(f"could not add observers: {last_error()}")
    for name, index, reference, var_type in columns:
        if not series.start_time_series(index, reference, var_type):
            raise RunError(f"could not observe {name}: {last_error()}")

    # One grouped read per slave and type after every step.
    groups: dict[tuple[int, CosimVariableType], list[tuple[int, int]]] = {}
    for col, (_, index, reference, var_type) in enumerate(columns):
        groups.setdefault((index, var_type), []).append((col, reference))

    def read_last() -> list[float | int]:
        row: list[float | int] = [0.0] * len(columns)
        for (index, var_type), members in groups.items():
            refs = [reference for _, reference in members]
            if var_type is CosimVariableType.REAL:
                values = last_values.last_real_values(index, refs)
            else:
                values = last_values.last_integer_values(index, refs)
            for (col, _), value in zip(members, values, strict=True):
                row[col] = value
        return row

    def step_failed(k: int) -> RunError:
        status = execution.status()
        return RunError(
            f"step {k + 1}/{args.n_steps} failed at t = {status.current_time / NS_PER_S:g} s "
            f"(state {status.state}, error code {status.error_code}): {last_error()}"
        )

    t0_ns = execution.status().current_time
    rows: list[list[float | int]] = []
    if not execution.step(1):
        raise step_failed(0)
    t1_ns = execution.status().current_time
    if t1_ns - t0_ns != args.step_ns:
        raise RunError(
            f"the execution stepped {(t1_ns - t0_ns) / NS_PER_S:g} s, not --step {args.step:g} s "
            "(an OspSystemStructure.xml sets its own BaseStepSize)"
        )
    # The t0 row: libcosim initialises inside the first step(), so the last-value observer never
    # holds the initial values; the time-series observer does (step number 0). Ask for 2 samples:
    # libcosimpy trims one sample per zero step number (its "drops the last sample").
    initial: list[float | int] = []
    for name, index, reference, var_type in columns:
        if var_type is CosimVariableType.REAL:
            times, steps, values = series.time_series_real_samples(index, reference, 0, 2)
        else:
            times, steps, values = series.time_series_integer_samples(index, reference, 0, 2)
        if not values or steps[0] != 0 or times[0] != t0_ns:
            raise RunError(f"no initial sample of {name} (got times {times}, steps {steps})")
        initial.append(values[0])
        if not series.stop_time_series(index, reference, var_type):
            raise RunError(f"could not stop observing {name}: {last_error()}")
    rows.append([t0_ns / NS_PER_S, *initial])
    rows.append([t1_ns / NS_PER_S, *read_last()])

    for k in range(1, args.n_steps):
        if not execution.step(1):
            raise step_failed(k)
        now_ns = execution.status().current_time
        expected = t0_ns + (k + 1) * args.step_ns
        if now_ns != expected:
            raise RunError(f"after step {k + 1} the time is {now_ns} ns, expected {expected} ns")
        rows.append([now_ns / NS_PER_S, *read_last()])

    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".part")
    with tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *args.record])
        for row in rows:
            writer.writerow([repr(value) for value in row])
    tmp.replace(args.out)
    return len(rows)


def main(argv: Sequence[str] | None = None) -> int:
    args = _parse_args(argv)
    faulthandler.enable()
    _start_watchdog(args.timeout)
    started = time.perf_counter()
    try:
        n_rows = run(args)
    except RunError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:
        print(f"{PROG}: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    print(
        f"{PROG}: wrote {n_rows} rows x {len(args.record)} variables to {args.out} "
        f"in {time.perf_counter() - started:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
