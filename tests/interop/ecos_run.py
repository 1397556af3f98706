"""Run an exported SSP with ecos (through ecospy) and write a CSV.

A third-party user's path: this script imports only ecospy and the standard library, never the
project's own packages.

    python ecos_run.py vereniki.ssp OUT.csv --step 0.05 --duration 107 \
        --record plant.pose.x plant.pose.y plant.pose.psi plant.energy.thrust_squared

The system is a ``.ssp`` zip, a folder holding ``SystemStructure.ssd``, or that ``.ssd`` file
(ecos itself loads only a zip or a folder; for a ``.ssd`` the folder is passed). ecos never reads
an OspSystemStructure.xml. The CSV has the layout of libcosim_run.py: ``time`` (s, the nominal
``k * step``; ecos accumulates its own time in floating point and this script checks it stays
within 1 µs) then one column per recorded ``instance.variable`` (Real, Integer, or Boolean
written as 0/1); one row at the start time and one after every macro step.

Unlike libcosim, ecos applies an SSP ParameterSet only when it is named at initialisation, and
silently applies nothing for an unknown name. This script names the SSD's first ParameterSet
(document order) unless ``--parameter-set NAME`` or ``--no-parameter-set`` is given.

ecos ignores FMU step statuses (time keeps advancing after a Discard) and may crash after a
Fatal: a clean exit here does not prove every step succeeded. (The ``ecos`` command line dies
of SIGFPE on runs of fewer than 10 steps; the library behind ecospy does not.)

Exit status: 0 on success, 1 on any failure (message on stderr), 2 on bad usage, 124 on timeout;
a crash of the engine kills the process (negative status from a parent's point of view).
"""

from __future__ import annotations

import argparse
import csv
import faulthandler
import math
import os
import shutil
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Sequence
from pathlib import Path

PROG = "ecos_run"
NS_PER_S = 1_000_000_000
TIMEOUT_EXIT = 124
SSD_NAME = "SystemStructure.ssd"
NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}


class RunError(Exception):
    """A failure to report on stderr before exiting with status 1."""


def _parse_args(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("ssp", type=Path, help=".ssp zip, folder, or its SystemStructure.ssd")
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
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--parameter-set",
        metavar="NAME",
        help="SSP ParameterSet to apply (default: the SSD's first)",
    )
    group.add_argument(
        "--no-parameter-set", action="store_true", help="apply no ParameterSet (FMU starts)"
    )
    parser.add_argument(
        "--timeout", type=float, default=900.0, help="wall-clock limit, s (default 900)"
    )
    parser.add_argument(
        "--log-level",
        default="warn",
        choices=("trace", "debug", "info", "warn", "err", "off"),
        help="ecos's log level (default warn)",
    )
    args = parser.parse_args(argv)
    if not args.step > 0:
        parser.error("--step must be positive")
    if not args.duration > 0:
        parser.error("--duration must be positive")
    n_steps = round(args.duration / args.step)
    if abs(n_steps * args.step - args.duration) > 1e-9 * max(1.0, args.duration):
        parser.error(f"--duration {args.duration} is not a whole number of --step {args.step}")
    if n_steps < 1:
        parser.error("--duration must be at least one --step")
    args.n_steps = n_steps
    args.step_ns = round(args.step * NS_PER_S)
    if not args.timeout > 0:
        parser.error("--timeout must be positive")
    return args


_CLEANUP: list[str] = []  # folders the watchdog removes before its hard exit


def _start_watchdog(timeout: float) -> None:
    """Exit with status 124 after `timeout` s of wall time, even inside native code."""

    def expire() -> None:
        sys.stderr.write(f"{PROG}: error: timed out after {timeout:g} s of wall time\n")
        sys.stderr.flush()
        for folder in _CLEANUP:
            shutil.rmtree(folder, ignore_errors=True)
        os._exit(TIMEOUT_EXIT)

    timer = threading.Timer(timeout, expire)
    timer.daemon = True
    timer.start()
    faulthandler.dump_traceback_later(timeout + 30.0, exit=True)


def _read_ssd(ssp: Path) -> tuple[Path, bytes, dict[str, bytes]]:
    """Return (the path to give ecos, the SSD's bytes, a reader of other entries)."""
    if not ssp.exists():
        raise RunError(f"SSP not found: {ssp}")
    if ssp.is_dir():
        folder = ssp
    elif ssp.name == SSD_NAME:
        folder = ssp.parent
    elif zipfile.is_zipfile(ssp):
        with zipfile.ZipFile(ssp) as archive:
            names = set(archive.namelist())
            if SSD_NAME not in names:
                raise RunError(f"{ssp} has no {SSD_NAME} at its root (entries: {sorted(names)})")
            extra = {n: archive.read(n) for n in names if n.lower().endswith(".ssv")}
            return ssp, archive.read(SSD_NAME), extra
    else:
        raise RunError(f"{ssp} is neither a .ssp zip, a folder nor a {SSD_NAME}")
    ssd = folder / SSD_NAME
    if not ssd.is_file():
        raise RunError(f"{folder} holds no {SSD_NAME}")
    extra = {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*.ssv")}
    return folder, ssd.read_bytes(), extra


def _check_ssd(ssd: bytes, extra: dict[str, bytes]) -> list[str]:
    """Check what ecos needs of an SSD; return its ParameterSet names in document order."""
    if b"<ssd:SystemStructureDescription" not in ssd:
        raise RunError(
            "ecos matches the literal prefix 'ssd:' (root <ssd:SystemStructureDescription>); "
            "this SSD uses another prefix or a default namespace"
        )
    try:
        root = ET.fromstring(ssd)
    except ET.ParseError as exc:
        raise RunError(f"{SSD_NAME} is not well-formed XML: {exc}") from exc
    if root.get("version") != "1.0":
        raise RunError(
            f"ecos supports SSP version '1.0' only, the SSD says {root.get('version')!r}"
        )
    system = root.find("ssd:System", NS)
    if system is None:
        raise RunError(f"{SSD_NAME} has no <ssd:System>")
    connectors: dict[str, dict[str, str]] = {}
    for component in system.iterfind("ssd:Elements/ssd:Component", NS):
        declared: dict[str, str] = {}
        for connector in component.iterfind("ssd:Connectors/ssd:Connector", NS):
            kinds = [child.tag.rpartition("}")[2] for child in connector]
            declared[connector.get("name", "")] = kinds[0] if kinds else ""
        connectors[component.get("name", "")] = declared
    for connection in system.iterfind("ssd:Connections/ssd:Connection", NS):
        types = []
        for end in ("start", "end"):
            element = connection.get(f"{end}Element")
            connector = connection.get(f"{end}Connector")
            if element not in connectors:
                raise RunError(
                    f"connection {ET.tostring(connection).decode().strip()}: ecos needs "
                    f"{end}Element to name a component (system-level connectors are not supported)"
                )
            if connector not in connectors[element]:
                raise RunError(
                    f"ecos needs every connected variable declared as an <ssd:Connector>: "
                    f"{element}.{connector} is not"
                )
            types.append(connectors[element][connector])
        if not types[0] or types[0] != types[1]:
            raise RunError(f"connection {types}: ecos needs both connectors typed, the same type")

    names: list[str] = []
    for binding in system.iterfind("ssd:Elements/ssd:Component/ssd:ParameterBindings/*", NS):
        parameter_set = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
        if parameter_set is None and binding.get("source"):
            source = binding.get("source", "")
            if source not in extra:
                raise RunError(f"ParameterBinding source {source!r} not found in the SSP")
            parameter_set = ET.fromstring(extra[source])
        if parameter_set is not None and parameter_set.get("name") not in names:
            names.append(parameter_set.get("name", ""))
    return names


def run(args: argparse.Namespace) -> int:
    """Run the simulation and write the CSV; return the number of data rows."""
    ecos_path, ssd, extra = _read_ssd(args.ssp)
    parameter_sets = _check_ssd(ssd, extra)
    if args.no_parameter_set:
        parameter_set = None
    elif args.parameter_set is not None:
        if args.parameter_set not in parameter_sets:
            raise RunError(
                f"no ParameterSet {args.parameter_set!r} in the SSD (it has {parameter_sets}); "
                "ecos would silently apply nothing"
            )
        parameter_set = args.parameter_set
    else:
        parameter_set = parameter_sets[0] if parameter_sets else None

    try:
        from ecospy import EcosLib, EcosSimulation
    except (ImportError, OSError) as exc:  # pragma: no cover - depends on the environment
        raise RunError(f"ecospy is not importable (is libtbb12 installed?): {exc}") from exc

    EcosLib.set_log_level(args.log_level)
    # ecos unpacks the SSP and each FMU under TMPDIR and leaves the SSP's copy (ecos_ssp_*)
    # behind even on a clean exit, the FMUs' after a crash: give it a folder of our own.
    private_tmp = tempfile.mkdtemp(prefix="ecos_run-")
    _CLEANUP.append(private_tmp)
    os.environ["TMPDIR"] = private_tmp
    try:
        return _simulate(args, EcosLib, EcosSimulation, ecos_path, parameter_set)
    finally:
        shutil.rmtree(private_tmp, ignore_errors=True)


def _simulate(args, EcosLib, EcosSimulation, ecos_path: Path, parameter_set: str | None) -> int:
    try:
        sim = EcosSimulation(args.step, ssp_path=str(ecos_path.resolve()))
    except Exception as exc:
        raise RunError(f"ecos could not load {args.ssp}: {exc}") from exc
    try:
        if not sim.init(parameter_set=parameter_set):
            raise RunError(f"ecos could not initialise: {EcosLib.get_last_error()}")
        t0 = sim.get_time()

        # ecos has no variable list in its C API: find each type by trying the getters.
        getters = {"real": sim.get_real, "integer": sim.get_integer, "bool": sim.get_bool}
        readers = []
        for name in args.record:
            instance, _, variable = name.partition(".")
            if not variable:
                raise RunError(f"--record {name!r}: expected INSTANCE.VARIABLE")
            identifier = f"{instance}::{variable}"
            for getter in getters.values():
                try:
                    getter(identifier)
                except Exception:
                    continue
                readers.append((getter, identifier))
                break
            else:
                raise RunError(f"ecos has no Real, Integer or Boolean variable {identifier}")

        def read() -> list[float | int]:
            return [int(v) if isinstance(v, bool) else v for v in (g(i) for g, i in readers)]

        t0_ns = round(t0 * NS_PER_S)
        rows: list[list[float | int]] = [[t0_ns / NS_PER_S, *read()]]
        for k in range(1, args.n_steps + 1):
            now = sim.step(1)
            nominal_ns = t0_ns + k * args.step_ns
            if not math.isfinite(now) or abs(now * NS_PER_S - nominal_ns) > 1e3:
                raise RunError(
                    f"after step {k} ecos's time is {now!r} s, expected {nominal_ns / NS_PER_S} s"
                )
            rows.append([nominal_ns / NS_PER_S, *read()])
        args.final_engine_time = now
        sim.terminate()
    finally:
        sim.free()

    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".part")
    with tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *args.record])
        for row in rows:
            writer.writerow([repr(value) for value in row])
    tmp.replace(args.out)
    args.parameter_set_used = parameter_set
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
        f"{PROG}: wrote {n_rows} rows x {len(args.record)} variables to {args.out} in "
        f"{time.perf_counter() - started:.1f} s (ParameterSet {args.parameter_set_used!r}, "
        f"ecos's final time {args.final_engine_time!r} s)",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
