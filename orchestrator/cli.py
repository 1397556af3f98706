"""``vereniki-cosim`` (also ``python -m orchestrator``): build, list, run, compare, export,
host-env, sweep, capability, animate, bench — the suite's commands.

Exit status: 0 on success, 1 when a run fails, 2 for a user mistake (bad scenario or options).
A user mistake prints one message listing every problem, never a traceback.
"""

from __future__ import annotations

import argparse
import atexit
import datetime
import json
import logging
import os
import shutil
import subprocess
import sys
import sysconfig
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .engine.container import ContainerError
from .engine.export import HOSTS, export_scenario
from .engine.scenario import (
    Scenario,
    ScenarioError,
    UsageError,
    builtin_scenarios,
    load_scenario,
)
from .study.report import TableOneRow, format_table_one_extended, write_table_one
from .study.run import RunError, run_scenario
from .study.studies import STUDIES
from .study.sweep import builtin_sweeps, check_cases, load_sweep, run_sweep

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["main"]

PAPER_CASES = (("A", "paper-a", "paper-a-tul"), ("B", "paper-b", "paper-b-tul"))
"""Table I's cases, in the paper's order: (case, scenario without TUL, scenario with TUL)."""

COMPARISON_CONTROLLERS: tuple[tuple[str, str], ...] = (
    ("model-based PID", "paper-pid"),
    ("model-based linear MPC", "paper-mpc"),
)
"""The controllers ``compare`` runs beside the paper's cases: (Table I row label, scenario).

Each is one run of the paper's task and one row of Table I, without a TUL variant. An entry whose
scenario is not a built-in, or does not load (its FMU not built, say), is not run: ``compare``
warns, notes it under the table and runs the rest; the paper's four cases must load.
"""


def _value(text: str) -> Any:
    """A ``--set`` value as TOML would read it (1, 0.5, true, "text"); bare words are strings."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _overrides(
    pairs: Sequence[str], algorithm: str | None, duration: float | None = None
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or "." not in key:
            raise UsageError("--set", [(pair, "expected instance.variable=value")])
        out[key.strip()] = _value(value.strip())
    if algorithm:
        out["algorithm"] = algorithm
    if duration is not None:
        out["duration"] = duration
    return out


def _cmd_build(args: argparse.Namespace) -> int:
    cmd = [sys.executable, "-m", "fmus.build"] + (["--dest", str(args.dest)] if args.dest else [])
    cmd += ["--only", *args.only] if args.only else []
    return subprocess.run(cmd, check=False).returncode


def _cmd_list(args: argparse.Namespace) -> int:
    """The built-in scenarios (for ``run``, ``export``) and sweeps (for ``sweep``)."""
    for heading, files in (("scenarios", builtin_scenarios()), ("sweeps", builtin_sweeps())):
        print(f"{heading} (built-in):")
        for name, path in files.items():
            title = tomllib.loads(path.read_text()).get("title", "")
            print(f"  {name:22s} {title}")
    return 0


def _print_metrics(result: Any) -> None:
    m = result.metrics
    entry = "never" if m.entry_time is None else f"{m.entry_time:.1f} s"
    energy = (
        "not recorded"
        if m.energy_thrust_squared_kN2s is None
        else (f"{m.energy_thrust_squared_kN2s:.4g} kN²·s")
    )
    weak = ", ".join(m.weak_reasons) if m.weak_positioning else "no"
    first = "first entry never"
    if m.first_entry_time is not None:
        exits = m.exits_after_first_entry
        first = (
            f"first entry {m.first_entry_time:.1f} s, {exits} exit{'' if exits == 1 else 's'} "
            f"after it, peak {m.peak_distance_after_first_entry_m:.1f} m after it"
        )
    print(f"run folder: {result.run_dir}")
    print(
        f"energy {energy} | entry {entry} | {first} | weak positioning: "
        f"{weak} | wall {result.wall_time:.1f} s"
    )
    for w in m.windows:
        print(
            f"window {w.name!r} [{w.start_s:g}, {w.end_s:g}] s: max distance "
            f"{w.max_distance_m:.2f} m, max heading error {w.max_heading_error_deg:.2f}° | "
            f"held: {'yes' if w.held else 'no'}"
        )


def _fresh_run_folder(out: Path | None, force: bool) -> None:
    """Refuse a ``--out`` that holds files (two runs' files would mix), unless ``force`` and it
    is a run folder (it has a ``run.json``): then it is emptied. Nothing else is ever removed."""
    if out is None or not out.is_dir() or not any(out.iterdir()):
        return
    if not force:
        raise UsageError(
            "--out",
            [(str(out), "holds files already: give another folder, or --force to replace a run")],
        )
    if not (out / "run.json").is_file():
        raise UsageError(
            "--out",
            [(str(out), "is not a run folder (no run.json): not cleared, even with --force")],
        )
    for child in out.iterdir():
        if child.is_dir() and not child.is_symlink():
            shutil.rmtree(child)
        else:
            child.unlink()


_OPTIONS = {"duration": "--duration", "seed": "--seed", "algorithm": "--algorithm"}


def _load(source: str | Path, overrides: dict[str, Any]) -> Scenario:
    """:func:`load_scenario`, its problems that come from the command line (``overrides``)
    named by their option (``--set plant.mass``, ``--duration``), not as the file's."""
    try:
        return load_scenario(source, overrides=overrides)
    except ScenarioError as err:
        labels = {
            k if k in _OPTIONS else f"parameters.{k}": _OPTIONS.get(k, f"--set {k}")
            for k in overrides
        }
        if "plant.seed" in overrides:  # the plant's seed is the scenario's: checked as "seed"
            labels["seed"] = "--set plant.seed"
        problems = [(labels.get(key, key), message) for key, message in err.problems]
        if all(key in labels for key, _ in err.problems):
            raise UsageError("the command line", problems) from None
        raise ScenarioError(err.source, problems) from None


def _cmd_run(args: argparse.Namespace) -> int:
    overrides = _overrides(args.set or [], args.algorithm, args.duration)
    if args.seed is not None:
        overrides["seed"] = args.seed
    scenario = _load(args.scenario, overrides)
    _fresh_run_folder(args.out, args.force)
    result = run_scenario(scenario, out=args.out, progress=not args.quiet, plots=not args.no_plots)
    if not args.quiet:
        _print_metrics(result)
    return 0


CONTAINER_OUTPUTS = (
    *(f"plant.pose.{axis}" for axis in ("x", "y", "psi")),
    *(f"plant.jet_thrust.{jet}" for jet in ("A", "B", "C")),
    *(f"plant.energy.{kind}" for kind in ("thrust_squared", "thrust_impulse", "propulsion")),
    "allocator.tul.distance",
)
"""What ``export --container`` exposes unless ``--expose`` says otherwise: the true pose, the
actual thrusts, the energy integrals and the distance to the target."""


def _exposed(names: list[str]) -> list[tuple[str, str]]:
    bad = [n for n in names if "." not in n]
    if bad:
        raise UsageError(
            "--expose", [("", f"{', '.join(bad)}: expected INSTANCE.VARIABLE (plant.pose.x)")]
        )
    return [(n.split(".", 1)[0], n.split(".", 1)[1]) for n in names]


def _cmd_export(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario, _overrides(args.set or [], None))
    container = None
    if args.container or args.expose:
        container = _exposed(args.expose or list(CONTAINER_OUTPUTS))
    try:
        written = export_scenario(
            scenario,
            args.dir,
            hosts=tuple(args.hosts or ()),
            container=container,
            container_fmi=args.container_fmi,
        )
    except ContainerError as err:
        print(f"export: {err}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(f"exported {scenario.name} to {args.dir}: " + ", ".join(p.name for p in written))
    return 0


def host_env() -> dict[str, str]:
    """What a non-Python host needs to load this suite's pythonfmu FMUs, on this machine."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    names = [sysconfig.get_config_var(k) for k in ("INSTSONAME", "LDLIBRARY")]
    libpython = next((libdir / n for n in names if n and (libdir / n).is_file()), None)
    if libpython is None:
        raise UsageError(
            "host-env",
            [
                (
                    "",
                    f"no shared libpython in {libdir}: this Python "
                    "was built without --enable-shared",
                )
            ],
        )
    site = sysconfig.get_paths()["purelib"]
    return {"LD_PRELOAD": str(libpython), "PYTHONPATH": site}


def _cmd_host_env(args: argparse.Namespace) -> int:
    for key, value in host_env().items():
        print(f"export {key}={value}")
    return 0


def _check_workers(args: argparse.Namespace) -> None:
    """``--workers`` is a count of processes: at least 1 (omitted: one per core); with a
    ``--scheduler``, say that the command connects (it may wait for it)."""
    if args.scheduler and not args.quiet:
        print(f"connecting to the Dask scheduler at {args.scheduler} …", file=sys.stderr)
    if args.workers is not None and args.workers < 1:
        raise UsageError(
            "--workers", [(str(args.workers), "must be at least 1 (omit it: one per core)")]
        )
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers", [("", "sizes a LocalCluster: not with --scheduler")])


def _cmd_sweep(args: argparse.Namespace) -> int:
    _check_workers(args)
    sweep = load_sweep(args.sweep, overrides=_overrides(args.set or [], None))
    out = args.out or Path("runs") / f"sweep-{sweep.name}"
    if args.dry_run:
        check_cases(sweep)  # every case through the scenario loader: the mistakes, all at once
        variants = len({c.variant for c in sweep.cases})
        print(
            f"{sweep.name}: {len(sweep.cases)} cases ({variants} variants × "
            f"{len(sweep.cases) // max(variants, 1)} grid points and seeds), every one loads; "
            f"nothing run (it would write {out / 'cases.csv'})"
        )
        return 0
    rows = run_sweep(
        sweep,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.quiet,
        serial=args.serial,
        retry_failed=args.retry_failed,
    )
    failed = int((rows["status"] != "ok").sum()) if len(rows) else 0
    if not args.quiet:
        print(f"{len(rows)} cases in {out / 'cases.csv'} ({failed} failed)")
        if sweep.overrides:
            fixed = ", ".join(f"{key} = {value!r}" for key, value in sweep.overrides.items())
            print(f"every case with {fixed}")
    completed = int((rows["status"] == "ok").sum()) if len(rows) else 0
    if len(rows) and not completed:
        first = str(rows["error"].iloc[0]).strip().splitlines()
        print(
            f"sweep failed: every one of its {len(rows)} cases failed; the first: "
            f"{first[-1] if first else 'no error recorded'} (all in {out / 'cases.csv'})",
            file=sys.stderr,
        )
        return 1
    study = STUDIES.get(sweep.study or "")
    if study is not None and study.report is not None and not args.quiet and len(rows):
        print(study.report(rows))
    if study is not None and study.figure is not None and len(rows):
        figure = study.figure(rows, out)
        if not args.quiet:
            print(f"plot: {figure}")
    return 0


BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "bench.py"


def _bench(argv: Sequence[str]) -> int:
    """``vereniki-cosim bench ARGS`` is ``python benchmarks/bench.py ARGS`` (its own --help)."""
    if not BENCH.is_file():
        print(f"error: {BENCH} is missing: the bench runs from a clone", file=sys.stderr)
        return 2
    return subprocess.run([sys.executable, str(BENCH), *argv], check=False).returncode


def _thrust_max(scenario: Scenario, default: float = 20_000.0) -> float:
    """J_max [N] of the scenario's plant: the scenario's value, else the model's start."""
    given = scenario.parameters.get("plant", {}).get("thrust_max")
    if given is None:
        try:
            model = scenario.system.simulator("plant").model
        except KeyError:
            return default
        given = next((v.start for v in model.modelVariables if v.name == "thrust_max"), None)
    return default if given is None else float(given)


def _comparison_controllers() -> tuple[list[tuple[str, Scenario]], list[str]]:
    """The :data:`COMPARISON_CONTROLLERS` that load, and a note for each one that does not."""
    loaded, notes = [], []
    builtins = builtin_scenarios()
    for label, name in COMPARISON_CONTROLLERS:
        if name not in builtins:
            notes.append(f"{label}: not run, there is no built-in scenario {name!r}")
            continue
        try:
            loaded.append((label, load_scenario(name)))
        except ScenarioError as err:
            notes.append(f"{label}: not run, its scenario does not load: {err}")
    return loaded, notes


def _cmd_compare(args: argparse.Namespace) -> int:
    from .study.figures import write_paper_figures  # noqa: PLC0415 - matplotlib only when plotting

    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    out = Path(args.out) if args.out else Path("runs") / f"compare-{stamp}"
    # every scenario is loaded (checked) before the first run: a mistake costs no run time
    paper = {name: load_scenario(name) for _, *names in PAPER_CASES for name in names}
    controllers, notes = _comparison_controllers()
    for note in notes:
        print(f"warning: compare: {note}", file=sys.stderr)
    results = {}
    for scenario in [*paper.values(), *(s for _, s in controllers)]:
        result = run_scenario(scenario, out=out / scenario.name, progress=not args.quiet)
        if not args.quiet:
            _print_metrics(result)
        results[scenario.name] = result
    rows = [
        TableOneRow.from_metrics(case, results[a].metrics, results[b].metrics, (a, b))
        for case, a, b in PAPER_CASES
    ]
    rows += [
        TableOneRow.from_metrics(label, results[s.name].metrics, None, (s.name,))
        for label, s in controllers
    ]
    first = paper[PAPER_CASES[0][1]]
    written = write_paper_figures(
        {name: result.signals for name, result in results.items()},
        out,
        PAPER_CASES,
        target=first.target,
        radius=first.radius,
        thrust_max=_thrust_max(first),
        seed=first.seed,
    )
    conditions = {
        "runs": ", ".join(results) + " (their folders beside this file)",
        "seed": first.seed,
        "duration [s]": first.duration,
        "communication step [s]": first.step,
        "target": f"centre ({first.target[0]:g}, {first.target[1]:g}) m, r = {first.radius:g} m",
        "written": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
    }
    written += write_table_one(out, rows, conditions=conditions, notes=notes)
    print(format_table_one_extended(rows))
    for note in notes:
        print(f"note: {note}")
    print(f"run folders: {', '.join(str(r.run_dir) for r in results.values())}")
    print("files written:")
    for path in written:
        print(f"  {path}")
    return 0


def _seeds(text: str) -> tuple[int, ...]:
    """``--seeds``: "1,2,3", "1-3" or a mix ("1-3,7")."""
    seeds: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        first, dash, last = part.partition("-")
        try:
            seeds += list(range(int(first), int(last) + 1)) if dash else [int(part)]
        except ValueError:
            raise UsageError("--seeds", [(text, "expected whole numbers: 1,2,3 or 1-3")]) from None
    return tuple(dict.fromkeys(seeds))


def _cmd_capability(args: argparse.Namespace) -> int:
    _check_workers(args)
    from .study.capability import CapabilityOptions, run_capability  # noqa: PLC0415
    from .study.capability_report import format_limits, summary_lines  # noqa: PLC0415

    given = {
        "controller": args.controller,
        "directions": args.directions,
        "failures": None if args.failures is None else tuple(
            c.strip() for c in args.failures.split(",") if c.strip()
        ),
        "seeds": None if args.seeds is None else _seeds(args.seeds),
        "settle": args.settle,
        "window": args.window,
        "resolution": args.resolution,
        "radius": args.radius,
        "static_only": args.static_only or None,
        "overrides": _overrides(args.set or [], None) or None,
    }  # fmt: skip
    changes = {k: v for k, v in given.items() if v is not None}
    if args.duration is not None:
        problems = []
        window = changes.get("window", 600.0 if args.full else CapabilityOptions.window)
        if window > args.duration:
            problems.append(
                (
                    "--window",
                    f"{window:g} s is longer than the run (--duration {args.duration:g} s)",
                )
            )
        if "settle" in changes and changes["settle"] + window != args.duration:
            problems.append(("--duration", "give two of --settle, --window and --duration"))
        if problems:
            raise UsageError("capability options", problems)
        changes["settle"] = args.duration - window
    options = CapabilityOptions.full(**changes) if args.full else CapabilityOptions(**changes)
    out = args.out or Path("runs") / f"capability-{options.controller}"
    result = run_capability(
        options,
        out,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=not args.quiet,
        serial=args.serial,
    )
    if not args.quiet:
        print(format_limits(result))
        print("\n".join(summary_lines(result)))
        print(f"wall time {result.wall_time_s:.0f} s; files written:")
        for path in result.files:
            print(f"  {path}")
    return 0


OSP_DP_SHIP_TRACK = (
    ("Ship.q[1]", "Ship.q[2]"),
    ("Reference Generator.x_ref", "Reference Generator.y_ref"),
)
"""The track ``osp`` plots when the case has these variables (OSP's dp-ship demo: NED north,
east) and neither ``--track`` nor ``--reference`` is given."""
OSP_DP_SHIP_HEADING = ("Ship.q[3]", "Reference Generator.psi_ref")
"""The headings (vessel, reference) of the figures when the case has them and ``--heading`` is
not given."""
OSP_DP_SHIP_LOADS = ("Thrust Allocation.F1c", "Thrust Allocation.F2c", "Thrust Allocation.F3c")
"""The thruster commands of the energy when the case has them and ``--energy`` is not given
(ThMPC's two stern azimuths and the bow tunnel thruster)."""


def _pair(values: list[str] | None, option: str) -> tuple[str, str] | None:
    if values is None:
        return None
    if len(values) != 2:
        raise UsageError(option, [("", "give two variables: NORTH EAST (Ship.q[1] Ship.q[2])")])
    return values[0], values[1]


def _osp_warning(message: Warning | str, *args: Any, **kwargs: Any) -> None:
    print(f"osp: warning: {message}", file=sys.stderr)


def _cmd_osp(args: argparse.Namespace) -> int:
    from .engine.libcosim import run_libcosim  # noqa: PLC0415 - libcosim only here
    from .engine.osp_case import OspCaseError  # noqa: PLC0415
    from .engine.osp_master import run_master  # noqa: PLC0415
    from .study.osp_plots import plot_osp_track  # noqa: PLC0415 - matplotlib only when drawing
    from .study.track_metrics import track_metrics  # noqa: PLC0415

    track, reference = _pair(args.track, "--track"), _pair(args.reference, "--reference")
    heading = _pair(args.heading, "--heading")
    record = list(args.record or [])
    for names in (track, reference, heading, args.energy):  # what is plotted is recorded
        record += [v for v in (names or ()) if v not in record]
    if track is None and reference is None:  # plotted if the case has them (every output
        track, reference = OSP_DP_SHIP_TRACK  # is recorded when nothing is named)
    heading = heading or OSP_DP_SHIP_HEADING
    loads = tuple(args.energy or OSP_DP_SHIP_LOADS)
    try:
        engine = run_master if args.engine == "master" else run_libcosim
        with warnings.catch_warnings():  # one line each, as they come (a model description
            warnings.showwarning = _osp_warning  # read without fmpy's validation)
            run = engine(args.system, args.duration, args.scenario, record or None)
    except OspCaseError as err:
        print(f"osp: {err}", file=sys.stderr)
        return 1
    out = args.out or Path("runs") / f"osp-{Path(args.system).parent.name or 'case'}"
    out.mkdir(parents=True, exist_ok=True)
    signals = out / "signals.csv"
    run.signals.to_csv(signals, index=False, float_format="%.17g")
    written = [signals]
    have = set(run.signals.columns)
    if track is not None and set(track) <= have and (reference is None or set(reference) <= have):
        title = f"{Path(args.system).name}" + (
            f", {Path(args.scenario).name}" if args.scenario else ""
        )
        written.append(plot_osp_track(run.signals, track, out / "track.png", reference, title))
    figures = None
    if track is not None and reference is not None and set(track + reference) <= have:
        figures = track_metrics(
            run.signals,
            track,
            reference,
            heading if set(heading) <= have else None,
            loads if set(loads) <= have else (),
            args.settle,
        )
        summary = out / "summary.json"
        summary.write_text(json.dumps(figures.as_dict(), indent=2) + "\n")
        written.append(summary)
    if not args.quiet:
        for line in figures.lines() if figures is not None else ():
            print(line)
        for note in run.notes:
            print(f"note: {note}")
        print(
            f"ran {run.duration:g} s at {run.step:g} s in {run.engine} in {run.wall_time:.1f} s "
            f"(real-time factor {run.duration / max(run.wall_time, 1e-9):.1f}); files written:"
        )
        for path in written:
            print(f"  {path}")
    return 0


def _cmd_animate(args: argparse.Namespace) -> int:
    from .study.animation import animate_run  # noqa: PLC0415 - matplotlib only when drawing

    path = animate_run(args.run_dir, args.out, frames=args.frames, fps=args.fps)
    if not args.quiet:
        print(f"replay: {path}")
    return 0


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--set",
        action="append",
        metavar="INSTANCE.VARIABLE=VALUE",
        help="override a parameter or start value (repeatable)",
    )


def _parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    # SUPPRESS: an option given before or after the command is kept either way
    common.add_argument(
        "-q", "--quiet", action="store_true", default=argparse.SUPPRESS, help="print only errors"
    )
    common.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        default=argparse.SUPPRESS,
        help="log the FMUs' messages",
    )
    parser = argparse.ArgumentParser(
        prog="vereniki-cosim", description=__doc__.splitlines()[0], parents=[common]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser(
        "build", parents=[common], help="build the FMUs (same as python build_fmus.py)"
    )
    p.add_argument("--dest", type=Path, help="output folder (default build/fmus)")
    p.add_argument("--only", nargs="+", metavar="NAME", help="build only these FMUs")
    p.set_defaults(func=_cmd_build)
    p = sub.add_parser("list", parents=[common], help="list the built-in scenarios and sweeps")
    p.set_defaults(func=_cmd_list)
    p = sub.add_parser(
        "run",
        parents=[common],
        help="run a scenario (a built-in name, a TOML file or a system file)",
    )
    p.add_argument("scenario", help="built-in name (see `list`) or path to a .toml file")
    p.add_argument("--out", type=Path, help="run folder (default runs/<scenario>-<time>)")
    _add_set(p)
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), help="master algorithm")
    p.add_argument("--duration", type=float, help="override the scenario's duration [s]")
    p.add_argument("--seed", type=int, help="the plant's seed: sea and sensor noise (default 1)")
    p.add_argument("--no-plots", action="store_true", help="skip the plots (faster)")
    p.add_argument(
        "--force", action="store_true", help="replace the run already in --out (a run folder)"
    )
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser(
        "export",
        parents=[common],
        help="write a folder that libcosim, ecos, OMSimulator and FMPy run (or one FMU)",
    )
    p.add_argument("scenario", help="built-in name or path to a .toml file")
    p.add_argument("dir", type=Path, help="the folder to write")
    p.add_argument(
        "--for",
        dest="hosts",
        action="append",
        choices=HOSTS,
        help="also write the SSP variant this engine needs (omsimulator: vereniki-omsimulator.ssp)",
    )
    p.add_argument(
        "--container",
        action="store_true",
        help="also build the whole system as one FMU, vereniki.fmu (fmu-manipulation-toolbox)",
    )
    p.add_argument(
        "--expose",
        nargs="+",
        metavar="INSTANCE.OUTPUT",
        help="the container's outputs (implies --container; default: "
        + " ".join(CONTAINER_OUTPUTS)
        + ")",
    )
    p.add_argument(
        "--container-fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI version of the container's interface (default 2)",
    )
    _add_set(p)
    p.set_defaults(func=_cmd_export)
    p = sub.add_parser(
        "host-env", parents=[common], help="print LD_PRELOAD/PYTHONPATH for non-Python hosts"
    )
    p.set_defaults(func=_cmd_host_env)
    p = sub.add_parser("sweep", parents=[common], help="run a sweep of cases on Dask")
    p.add_argument(
        "sweep",
        help=f"a built-in sweep ({', '.join(builtin_sweeps())}) or the path to a sweep .toml",
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    p.add_argument("--out", type=Path, help="folder of cases.csv (default runs/sweep-<name>)")
    p.add_argument("--serial", action="store_true", help="no Dask: one case after another")
    p.add_argument(
        "--dry-run", action="store_true", help="check every case and print the count; run nothing"
    )
    p.add_argument(
        "--retry-failed", action="store_true", help="run the cases recorded as failed again"
    )
    p.add_argument(
        "--set",
        action="append",
        metavar="INSTANCE.VARIABLE=VALUE",
        help="override a parameter in every case (repeatable; changes the case ids)",
    )
    p.set_defaults(func=_cmd_sweep)
    p = sub.add_parser(
        "capability",
        parents=[common],
        help="DP capability: the strongest sea held per direction, intact and after failures",
        description="The DP capability analysis: per direction and failure case, the static "
        "limit and the time-domain limit (bisection on the mean wind speed, each trial a run). "
        "Default: the quick analysis (12 directions, intact and the worst single failure, "
        "seed 1, 200 s to settle and a 300 s window); --full: 36 directions, every case, seeds "
        "1-3, a 600 s window.",
    )
    p.add_argument(
        "--controller",
        help="backstepping (default: the tuned one of station-keeping), case-a, case-b, pid, mpc",
    )
    p.add_argument("--directions", type=int, help="directions around the compass (default 12)")
    p.add_argument(
        "--failures",
        metavar="CASES",
        help="comma-separated: intact, A, B, C (a jet lost), worst (default intact,worst)",
    )
    p.add_argument("--seeds", help="seeds of every trial: 1,2,3 or 1-3 (default 1)")
    p.add_argument("--settle", type=float, help="[s] before the window (default 200)")
    p.add_argument("--window", type=float, help="[s] the assessment window (default 300)")
    p.add_argument(
        "--duration", type=float, help="[s] of a trial: the settling is what the window leaves"
    )
    p.add_argument("--resolution", type=float, help="[m/s] of the bisection (default 0.25)")
    p.add_argument("--radius", type=float, help="[m] the circle to stay in (default 5)")
    p.add_argument("--static-only", action="store_true", help="the static analysis alone (seconds)")
    p.add_argument("--full", action="store_true", help="the full analysis (its defaults above)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: cores)")
    p.add_argument("--serial", action="store_true", help="no Dask: one trial after another")
    p.add_argument("--out", type=Path, help="folder (default runs/capability-<controller>)")
    _add_set(p)
    p.set_defaults(func=_cmd_capability)
    p = sub.add_parser(
        "animate", parents=[common], help="a top-view replay of a run folder as an animated GIF"
    )
    p.add_argument("run_dir", type=Path, help="a run folder (vereniki-cosim run … --out DIR)")
    p.add_argument("--out", type=Path, help="the GIF (default RUN_DIR/replay.gif)")
    p.add_argument("--frames", type=int, default=150, help="frames, evenly in time (default 150)")
    p.add_argument("--fps", type=int, default=15, help="frames a second (default 15)")
    p.set_defaults(func=_cmd_animate)
    p = sub.add_parser(
        "osp",
        parents=[common],
        help="run an OSP case (OspSystemStructure.xml, OSP scenario JSON) in libcosim or the "
        "suite's master: record, plot the track",
    )
    p.add_argument("system", type=Path, help="the case's OspSystemStructure.xml")
    p.add_argument("--scenario", type=Path, help="an OSP scenario JSON (libcosim's format)")
    p.add_argument("--duration", type=float, help="[s] (default: the scenario's end)")
    p.add_argument("--out", type=Path, help="folder of signals.csv, track.png and summary.json")
    p.add_argument(
        "--record", nargs="+", metavar="SIMULATOR.VARIABLE",
        help="Reals to record besides the track's (default: every Real output)",
    )  # fmt: skip
    p.add_argument("--track", nargs=2, metavar=("NORTH", "EAST"), help="position variables")
    p.add_argument(
        "--reference", nargs=2, metavar=("NORTH", "EAST"), help="reference position variables"
    )
    p.add_argument(
        "--heading", nargs=2, metavar=("VESSEL", "REFERENCE"),
        help="heading variables [rad] of the figures (default: dp-ship's, when present)",
    )  # fmt: skip
    p.add_argument(
        "--energy", nargs="+", metavar="SIMULATOR.VARIABLE",
        help="thrust variables [N] of the energy, the integral of their sum of squares "
        "(default: dp-ship's ThMPC commands F1c, F2c, F3c, when present)",
    )  # fmt: skip
    p.add_argument(
        "--settle", type=float, metavar="S", help="also the largest distance after S seconds"
    )
    p.add_argument(
        "--engine",
        choices=("libcosim", "master"),
        default="libcosim",
        help="libcosim (default), or the suite's master (Jacobi on libcosim's clock)",
    )
    p.set_defaults(func=_cmd_osp)
    sub.add_parser(
        "bench", help="time every engine on the same FMUs (benchmarks/bench.py; see its --help)"
    )
    p = sub.add_parser(
        "compare",
        parents=[common],
        help="run the paper's four cases and the comparison controllers; write Fig. 4-8 and "
        "Table I, print Table I",
    )
    p.add_argument(
        "--out",
        type=Path,
        help="folder of the run folders, the figures and table1.md/.csv "
        "(default runs/compare-<time>)",
    )
    p.set_defaults(func=_cmd_compare)
    for action in sub._choices_actions:  # each command's --help opens with its one line
        command = sub.choices[action.dest]
        if command.description is None and action.help:
            command.description = action.help[0].upper() + action.help[1:] + "."
    parser.description = "The Vereniki co-simulation suite. Commands: " + ", ".join(sub.choices)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["bench"]:
        return _bench(argv[1:])
    args = _parser().parse_args(argv)
    args.quiet, args.verbose = getattr(args, "quiet", False), getattr(args, "verbose", False)
    level = logging.INFO if args.verbose else logging.ERROR if args.quiet else logging.WARNING
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    if not args.verbose:
        logging.getLogger("orchestrator.fmu").setLevel(logging.CRITICAL + 1)  # in the error
        # Dask configures its loggers on import, in this process and in its workers: from here.
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    try:
        return int(args.func(args))
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except RunError as err:
        print(f"run failed: {err}", file=sys.stderr)
        return 1
    except OSError as err:  # a path given (--out, a folder variable) that cannot be used
        where = " -> ".join(str(f) for f in (err.filename, err.filename2) if f is not None)
        print(f"error: {err.strerror or err}{f': {where}' if where else ''}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as err:
        print(str(err) or "interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The console script (and ``python -m orchestrator``): :func:`main`, then exit.

    When pythonfmu FMUs ran in this process, the exit skips the interpreter's finalization
    (after flushing the standard streams and running the atexit handlers): on this machine such
    processes aborted there, rarely (twice in one run of the test suite's hundreds, once before),
    with glibc's "corrupted double-linked list" *after* the run had completed and written
    everything (run.json "completed", every step recorded): pythonfmu's teardown, like the two
    pythonfmu bugs the FMUs work around.
    """
    try:
        code = main()
    except BrokenPipeError:  # `vereniki-cosim list | head`: the reader left, not an error of ours
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 0
    if "pythonfmu" in sys.modules:
        sys.stdout.flush()
        sys.stderr.flush()
        atexit._run_exitfuncs()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
