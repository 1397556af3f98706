#!/usr/bin/env python3
"""Wall time per simulated second of every engine on the same FMUs (python benchmarks/bench.py).

Also ``vereniki-cosim bench``. For each scenario (default ``paper-b``, 107 s, and
``station-keeping``, 600 s, both at 20 Hz) it exports the scenario once (the FMUs with an
``OspSystemStructure.xml`` and an ``.ssp``, as ``vereniki-cosim export`` does) and times, each
in a fresh interpreter (pythonfmu serves every FMU of a process from one interpreter, so
engines must not share one), ``--repeat`` runs of:

- ``fmpy GS`` / ``fmpy GS, all recorded`` / ``fmpy Jacobi``: the suite's master
  (``orchestrator.engine.master.Execution``) in Gauss–Seidel, the same recording every output of
  every FMU at every step to CSV, and in Jacobi;
- ``libcosim``: OSP's libcosim through libcosimpy, from the exported OspSystemStructure.xml;
- ``ecos``: ecos through ecospy, from the exported .ssp (its first ParameterSet applied);
- ``floor``: ``fmus.numerics.closed_loop.simulate``, the same models as a plain Python loop with
  no FMI at all.

Each run's time covers instantiation, initialisation and every macro step (not the
interpreter start, the imports, reading the scenario, nor the export). Printed per engine: the
median wall time, macro steps per second, the real-time factor, the throughput relative to the
fmpy master, the wall time relative to the floor, the peak resident memory of the engine's
process, and the final x, a check that every engine ran the same system (the Gauss–Seidel
engines agree with the floor, the Jacobi ones with each other). Then how the fmpy master's wall
time grows with the duration (``--growth``), and where a macro step of the floor goes: the
microseconds per step in the plant's step, its outputs, the controller, the allocator and the
loop itself, on paper-b (``--no-parts`` skips it). Last, the model-based MPC on ``paper-mpc``
(``--mpc SECONDS``, 0 skips it): the fmpy master's wall time and real-time factor, and the
wall time of each QP solve (the FMU's ``mpc.solve_time``: the whole solve call, vectors,
OSQP and fallback) and its iterations, median and 99th percentile over every solve.

``--cpus 0`` runs every engine on one CPU. It matters for libcosim and ecos: they step the FMUs
on worker threads, and with Python FMUs those threads pass the interpreter's lock to each other
every call; across two cores each pass is a cross-core wake-up, on one core it is not. The fmpy
master and the floor are single-threaded and do not care.

Needs the FMUs built (``python build_fmus.py``), and libcosimpy and ecospy (the test extras;
ecos needs Debian's libtbb12) for their rows — a missing engine is reported, not fatal.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ENGINES = ("fmpy GS", "fmpy GS, all recorded", "fmpy Jacobi", "libcosim", "ecos", "floor")
NS_PER_S = 1_000_000_000


# ------------------------------------------------------------------ one engine, in its process


def _fmpy(scenario_name: str, duration: float, algorithm: str, record: bool) -> tuple[float, float]:
    from orchestrator.engine.master import Execution  # noqa: PLC0415
    from orchestrator.engine.recording import Recorder  # noqa: PLC0415
    from orchestrator.engine.scenario import load_scenario  # noqa: PLC0415
    from orchestrator.study.run import start_values  # noqa: PLC0415

    scenario = load_scenario(scenario_name, overrides={"duration": duration})
    execution = Execution(
        scenario.system,
        scenario.step,
        algorithm,
        scenario.order,
        start_values(scenario),
        scenario.steps,
    )
    with tempfile.TemporaryDirectory() as tmp:
        if record:
            every = {
                s.name: [v.name for v in s.model.modelVariables if v.causality == "output"]
                for s in scenario.system.simulators
            }
            recorder = Recorder(Path(tmp) / "signals.csv", every)
            execution.add_observer(recorder)
        last = round(duration / scenario.step)
        read_x: list[float] = []

        def final_x(ex: Execution, k: int, t: float) -> None:
            if k == last:
                read_x.append(float(ex.reader("plant", ["pose.x"])()[0]))

        execution.add_observer(final_x)
        start = time.perf_counter()
        execution.run(duration)
        if record:
            recorder.flush()
        wall = time.perf_counter() - start
    return read_x[-1], wall


def _mpc_solves(duration: float) -> dict[str, Any]:
    """paper-mpc on the fmpy master (Gauss–Seidel): its wall time, and the solve time and
    iterations of every QP solve (read each step; a solve is a step whose values changed)."""
    from orchestrator.engine.master import Execution  # noqa: PLC0415
    from orchestrator.engine.scenario import load_scenario  # noqa: PLC0415
    from orchestrator.study.run import start_values  # noqa: PLC0415

    scenario = load_scenario("paper-mpc", overrides={"duration": duration})
    execution = Execution(
        scenario.system, scenario.step, "gauss-seidel", scenario.order, start_values(scenario),
        scenario.steps,
    )  # fmt: skip
    read = execution.watch("controller", ["mpc.solve_time", "mpc.iterations"])
    solves: list[tuple[float, int]] = []

    def record(ex: Execution, k: int, t: float) -> None:
        solve_time, iterations = read()
        if k > 0 and (not solves or solve_time != solves[-1][0]):
            solves.append((float(solve_time), int(iterations)))

    execution.add_observer(record)
    start = time.perf_counter()
    execution.run(duration)
    wall = time.perf_counter() - start
    return {
        "wall": wall,
        "solve_times": [s for s, _ in solves],
        "iterations": [i for _, i in solves],
    }


def _libcosim(export: Path, duration: float) -> tuple[float, float]:
    from libcosimpy.CosimExecution import CosimExecution  # noqa: PLC0415
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: PLC0415
    from libcosimpy.CosimObserver import CosimObserver  # noqa: PLC0415

    log_output_level(CosimLogLevel.ERROR)
    start = time.perf_counter()
    execution = CosimExecution.from_osp_config_file(str(export / "OspSystemStructure.xml"))
    last = CosimObserver.create_last_value()
    execution.add_observer(last)
    if not execution.simulate_until(round(duration * NS_PER_S)):
        raise RuntimeError("libcosim: simulate_until failed")
    wall = time.perf_counter() - start
    index = {i.name.decode(): i.index for i in execution.slave_infos()}["plant"]
    ref = {v.name.decode(): v.reference for v in execution.slave_variables(index)}["pose.x"]
    return float(last.last_real_values(index, [ref])[0]), wall


def _ecos(export: Path, duration: float, step: float) -> tuple[float, float]:
    import re  # noqa: PLC0415
    import zipfile  # noqa: PLC0415

    os.environ["TMPDIR"] = tempfile.mkdtemp(prefix="ecos_bench-")  # ecos leaves files there
    from ecospy import EcosLib, EcosSimulation  # noqa: PLC0415

    EcosLib.set_log_level("err")
    ssp = export / "vereniki.ssp"
    with zipfile.ZipFile(ssp) as archive:
        ssd = archive.read("SystemStructure.ssd").decode()
    found = re.search(r'<ssv:ParameterSet[^>]*\bname="([^"]+)"', ssd)
    start = time.perf_counter()
    sim = EcosSimulation(step, ssp_path=str(ssp.resolve()))
    try:
        if not sim.init(parameter_set=found.group(1) if found else None):
            raise RuntimeError(f"ecos: init failed: {EcosLib.get_last_error()}")
        sim.step(round(duration / step))
        wall = time.perf_counter() - start
        x = float(sim.get_real("plant::pose.x"))
        sim.terminate()
    finally:
        sim.free()
    return x, wall


def _floor(scenario_name: str, duration: float) -> tuple[float, float]:
    from fmus.numerics.closed_loop import simulate_values  # noqa: PLC0415
    from orchestrator.engine.scenario import load_scenario  # noqa: PLC0415
    from orchestrator.study.run import start_values  # noqa: PLC0415

    scenario = load_scenario(scenario_name, overrides={"duration": duration})
    values = start_values(scenario)
    start = time.perf_counter()
    result = simulate_values(values, duration, scenario.step, scenario.target)
    return float(result.pose[-1, 0]), time.perf_counter() - start


# The numerics a macro step of the floor calls, in order: (module, function, label).
PARTS = (
    ("plant", "step", "plant step (RK4, events)"),
    ("plant", "outputs", "plant outputs"),
    ("backstepping", "control_step", "controller"),
    ("allocation", "step", "allocator"),
)


def _parts(scenario_name: str, duration: float) -> dict[str, float]:
    """Total seconds in each of :data:`PARTS` over one floor run, and the whole run's."""
    import importlib  # noqa: PLC0415

    from fmus.numerics import closed_loop  # noqa: PLC0415
    from orchestrator.engine.scenario import load_scenario  # noqa: PLC0415
    from orchestrator.study.run import start_values  # noqa: PLC0415

    spent: dict[str, float] = {}

    def timed(label: str, function: Any) -> Any:
        def run(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                spent[label] = spent.get(label, 0.0) + time.perf_counter() - start

        return run

    for module, name, label in PARTS:  # the loop calls them through their modules
        owner = importlib.import_module(f"fmus.numerics.{module}")
        setattr(owner, name, timed(label, getattr(owner, name)))
    scenario = load_scenario(scenario_name, overrides={"duration": duration})
    values = start_values(scenario)
    start = time.perf_counter()
    closed_loop.simulate_values(values, duration, scenario.step, scenario.target)
    spent["whole loop"] = time.perf_counter() - start
    return spent


def _engine(args: argparse.Namespace) -> int:
    """Time one engine once, in this process, and print a JSON line (its error, if it failed)."""
    try:
        _run_engine(args)
    except Exception as err:  # the driver shows why this engine did not run
        print(json.dumps({"error": " ".join(f"{type(err).__name__}: {err}".split())}))
        return 1
    return 0


def _run_engine(args: argparse.Namespace) -> None:
    if args.engine == "parts":
        print(json.dumps(_parts(args.scenario, args.duration)))
        return
    if args.engine == "mpc":
        print(json.dumps(_mpc_solves(args.duration)))
        return
    if args.engine.startswith("fmpy"):
        algorithm = "jacobi" if "Jacobi" in args.engine else "gauss-seidel"
        x, wall = _fmpy(args.scenario, args.duration, algorithm, "recorded" in args.engine)
    elif args.engine == "libcosim":
        x, wall = _libcosim(args.export, args.duration)
    elif args.engine == "ecos":
        x, wall = _ecos(args.export, args.duration, args.step)
    else:
        x, wall = _floor(args.scenario, args.duration)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # kB → MiB
    print(json.dumps({"wall": wall, "x": x, "peak_mib": peak}))


# ------------------------------------------------------------------ the driver


def _time(engine: str, scenario: str, duration: float, export: Path, step: float) -> dict[str, Any]:
    command = [sys.executable, __file__, "--engine", engine, "--scenario", scenario]
    command += ["--duration", repr(duration), "--export", str(export), "--step", repr(step)]
    proc = subprocess.run(command, capture_output=True, text=True, check=False)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    reason = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1][:200]
    if not lines:
        return {"error": reason}
    result: dict[str, Any] = json.loads(lines[-1])
    if proc.returncode != 0 and "error" not in result:  # timed, then its process died
        result["exit_error"] = reason
    return result


def _export(scenario: str, duration: float, dest: Path) -> float:
    from orchestrator.engine.export import export_scenario  # noqa: PLC0415
    from orchestrator.engine.scenario import load_scenario  # noqa: PLC0415

    loaded = load_scenario(scenario, overrides={"duration": duration})
    export_scenario(loaded, dest)
    return loaded.step


def _machine() -> str:
    import platform  # noqa: PLC0415

    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, {platform.system()}"


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    line = "| " + " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + " |"
    rule = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    body = [
        "| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |" for r in rows
    ]
    return "\n".join([line, rule, *body])


def _scenario_rows(scenario: str, duration: float, repeat: int, tmp: Path) -> str:
    export = tmp / scenario
    step = _export(scenario, duration, export)
    steps = round(duration / step)
    runs: dict[str, list[dict[str, Any]]] = {}
    for _ in range(repeat):  # interleaved: a slow spell of the machine hits every engine
        for engine in ENGINES:
            runs.setdefault(engine, []).append(_time(engine, scenario, duration, export, step))
    median = {
        e: statistics.median(r["wall"] for r in rs)
        for e, rs in runs.items()
        if all("wall" in r for r in rs)
    }
    rows = []
    for engine, results in runs.items():
        if engine not in median:
            rows.append([engine, "not run: " + next(r["error"] for r in results if "error" in r)])
            continue
        wall = median[engine]
        rows.append(
            [
                engine,
                f"{wall:.3f}",
                f"{steps / wall:,.0f}",
                f"{duration / wall:,.1f}",
                f"{median['fmpy GS'] / wall:.2f}" if "fmpy GS" in median else "-",
                f"{wall / median['floor']:.2f}" if "floor" in median else "-",
                f"{max(r['peak_mib'] for r in results):.0f}",
                f"{results[0]['x']:.9f}",
            ]
        )
    notes = [
        f"- {engine}: {sum('exit_error' in r for r in results)} of {len(results)} processes"
        f" ended abnormally after their timed run had completed ({_first_exit_error(results)})"
        for engine, results in runs.items()
        if engine in median and any("exit_error" in r for r in results)
    ]
    header = [
        "engine",
        "wall [s]",
        "steps/s",
        "real-time factor",
        "throughput / fmpy GS",
        "wall / floor",
        "peak RSS [MiB]",
        "final x [m]",
    ]
    width = max(len(r) for r in rows)
    rows = [r + [""] * (width - len(r)) for r in rows]
    title = f"{scenario}, {duration:g} s, {steps} macro steps of {step:g} s, median of {repeat}"
    footer = "".join(f"\n{note}" for note in notes)
    return f"{title}\n\n{_table(rows, header)}\n{footer}"


def _first_exit_error(results: list[dict[str, Any]]) -> str:
    """The first abnormal end among ``results``."""
    return next(str(r["exit_error"]) for r in results if "exit_error" in r)


def _growth(scenario: str, durations: list[float], repeat: int, tmp: Path) -> str:
    """Wall time (median of ``repeat``) against duration: constant marginal cost
    (Δwall/Δduration) = linear growth; the intercept is instantiation and initialisation."""
    rows, previous = [], None
    for duration in sorted(durations):
        results = [_time("fmpy GS", scenario, duration, tmp, 0.05) for _ in range(repeat)]
        failed = [r for r in results if "wall" not in r]
        if failed:
            rows.append([f"{duration:g}", "failed: " + failed[0]["error"], "", ""])
            continue
        wall = statistics.median(r["wall"] for r in results)
        marginal = "-"
        if previous is not None:
            marginal = f"{1e3 * (wall - previous[1]) / (duration - previous[0]):.2f}"
        rows.append([f"{duration:g}", f"{wall:.2f}", f"{1e3 * wall / duration:.2f}", marginal])
        previous = (duration, wall)
    header = ["duration [s]", "wall [s]", "wall per simulated s [ms]", "marginal [ms per s]"]
    title = f"fmpy GS, {scenario}: wall time against duration, median of {repeat}"
    return f"{title}\n\n{_table(rows, header)}\n"


def _parts_table(scenario: str, duration: float, step: float) -> str:
    """Where a macro step of the floor goes: microseconds per step in each part."""
    result = _time("parts", scenario, duration, Path(), step)
    if "error" in result:
        return f"parts: not run: {result['error']}\n"
    steps = round(duration / step)
    whole = result["whole loop"]
    rows = [
        [label, f"{1e6 * result[label] / steps:.0f}", f"{100 * result[label] / whole:.0f} %"]
        for _, _, label in PARTS
    ]
    rest = whole - sum(result[label] for _, _, label in PARTS)
    rows.append(
        [
            "the loop itself (inputs, recording)",
            f"{1e6 * rest / steps:.0f}",
            f"{100 * rest / whole:.0f} %",
        ]
    )
    rows.append(["whole macro step", f"{1e6 * whole / steps:.0f}", "100 %"])
    header = ["part of the floor's macro step", "µs per step", "share"]
    title = (
        f"floor, {scenario}, {duration:g} s: the numerics per macro step (timers add ≈ 1 µs each)"
    )
    return f"{title}\n\n{_table(rows, header)}\n"


def _percentile(values: list[float], q: float) -> float:
    """The ``q`` quantile of ``values`` (linear interpolation, as numpy's default)."""
    ordered = sorted(values)
    position = q * (len(ordered) - 1)
    low = int(position)
    high = min(low + 1, len(ordered) - 1)
    return ordered[low] + (ordered[high] - ordered[low]) * (position - low)


def _mpc_table(duration: float, repeat: int) -> str:
    """The MPC's wall time per solve and the real-time factor of paper-mpc."""
    runs = [_time("mpc", "paper-mpc", duration, Path(), 0.05) for _ in range(repeat)]
    if any("error" in r for r in runs):
        return "paper-mpc: not run: " + next(r["error"] for r in runs if "error" in r) + "\n"
    wall = statistics.median(r["wall"] for r in runs)
    times = [1e3 * t for r in runs for t in r["solve_times"]]
    iterations = [float(i) for r in runs for i in r["iterations"]]
    return (
        f"the model-based MPC: paper-mpc, {duration:g} s on the fmpy master, median of {repeat}:"
        f" wall {wall:.3f} s, real-time factor {duration / wall:,.1f}\n"
        f"  {len(times) // repeat} QP solves a run (every 0.25 s): solve time median"
        f" {statistics.median(times):.2f} ms, 99th percentile {_percentile(times, 0.99):.2f} ms,"
        f" max {max(times):.2f} ms; iterations median {statistics.median(iterations):.0f},"
        f" 99th percentile {_percentile(iterations, 0.99):.0f}\n"
    )


def _cpu_set(text: str) -> set[int]:
    """``--cpus 0,1`` → {0, 1}, each CPU one this process may run on."""
    try:
        cpus = {int(c) for c in text.split(",")}
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of CPU numbers: {text!r}") from None
    allowed = os.sched_getaffinity(0)
    if not cpus <= allowed:
        raise argparse.ArgumentTypeError(
            f"CPU {sorted(cpus - allowed)} not available (this process may use {sorted(allowed)})"
        )
    return cpus


def _unloadable(scenarios: list[str]) -> str | None:
    """The first scenario that cannot run (unknown, FMUs not built, ...): its whole error."""
    from orchestrator.engine.scenario import ScenarioError, load_scenario  # noqa: PLC0415

    for name in dict.fromkeys(scenarios):
        try:
            load_scenario(name)
        except ScenarioError as err:
            return str(err)
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenarios",
        nargs="*",
        default=["paper-b=107", "station-keeping=600"],
        metavar="NAME=SECONDS",
        help="scenarios and durations (default paper-b=107 station-keeping=600; none: skip)",
    )
    parser.add_argument("--repeat", type=int, default=3, help="runs per engine (median)")
    parser.add_argument(
        "--growth",
        nargs="*",
        type=float,
        default=[107.0, 600.0, 3600.0],
        help="durations for the growth table, on paper-b (none: skip it)",
    )
    parser.add_argument(
        "--no-parts",
        dest="parts",
        action="store_false",
        help="skip the table of where the floor's macro step goes (paper-b)",
    )
    parser.add_argument(
        "--cpus",
        type=_cpu_set,
        metavar="LIST",
        help="run every engine on these CPUs only, e.g. 0 or 0,1 (Linux; children inherit it)",
    )
    parser.add_argument(
        "--mpc",
        type=float,
        default=107.0,
        metavar="SECONDS",
        help="duration of the MPC's run (paper-mpc; default 107, 0: skip it)",
    )
    parser.add_argument("--engine", help=argparse.SUPPRESS)
    parser.add_argument("--scenario", help=argparse.SUPPRESS)
    parser.add_argument("--duration", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--export", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--step", type=float, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.engine:
        return _engine(args)
    needed = [spec.partition("=")[0] for spec in args.scenarios]
    needed += ["paper-b"] if args.growth or args.parts else []
    problem = _unloadable(needed + (["paper-mpc"] if args.mpc > 0 else []))
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    pinned = ""
    if args.cpus:
        os.sched_setaffinity(0, args.cpus)
        pinned = f", every engine pinned to CPU {','.join(map(str, sorted(args.cpus)))}"
    print(f"machine: {_machine()}{pinned}\n")
    with tempfile.TemporaryDirectory(prefix="vereniki_bench_") as tmp:
        for spec in args.scenarios:
            name, _, seconds = spec.partition("=")
            print(_scenario_rows(name, float(seconds or 107), args.repeat, Path(tmp)))
            sys.stdout.flush()
        if args.growth:
            print(_growth("paper-b", args.growth, args.repeat, Path(tmp)))
        if args.parts:
            print(_parts_table("paper-b", 107.0, 0.05))
        if args.mpc > 0:
            print(_mpc_table(args.mpc, args.repeat))
    return 0


if __name__ == "__main__":
    sys.exit(main())
