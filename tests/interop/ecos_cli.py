"""The ``ecos`` command-line engine shipped in the ecospy wheel, run on an exported SSP.

A third-party user's path: this module imports only the standard library (it finds ecospy's
package folder without importing it), never the project's own packages.

- :func:`ecos_cli_path` gives an executable copy of the ``ecos`` binary: the wheel ships it
  without the execute bit, so it is copied (once per content) to a temp folder with ``+x``;
  site-packages is left untouched.
- :func:`host_env` gives what a non-Python host needs to load pythonfmu FMUs:
  ``LD_PRELOAD`` (this interpreter's ``libpython3.X.so``) and ``PYTHONPATH`` (this
  environment's site-packages, so the embedded interpreter finds numpy). Without them ecos
  fails to load the FMU (``undefined symbol: _Py_NoneStruct``) and then segfaults.
- :func:`run_ecos_cli` runs ``ecos simulate`` and returns a CSV in the layout of
  ``libcosim_run.py``/``ecos_run.py``.

As a script::

    python ecos_cli.py env                       # print the host environment as export lines
    python ecos_cli.py run vereniki.ssp OUT_DIR --duration 107 --step 0.05 \
        --record plant.pose.x plant.pose.y [--parameter-set NAME] [--no-host-env]

Facts measured with ecos 0.7.2: the CLI applies an SSP ParameterSet only when given
``--parameterSet`` (this module passes the SSD's first unless told otherwise); it writes
``<cwd>/<ssp stem>.csv`` with ``std::to_string`` (6 decimals, so about 1e-6 absolute) and a
``time`` column with 6 significant digits (this module uses ``iteration * step`` instead); it
runs ``int(stopTime / stepSize)`` steps, one short whenever that quotient rounds below the
integer (10.7 s at 0.05 s: 213 steps), so this module passes half a step more; it dies of SIGFPE
on runs of fewer than 10 steps (its progress report divides by ``numSteps // 10``); after a
failed FMU load it segfaults, and its last message survives only with unbuffered output (this
module runs it under ``stdbuf -o0``); it leaves its unpacked SSP (``ecos_ssp_*``) in the temp
folder even on success, so this module points ``TMPDIR`` at a private folder under OUT_DIR and
removes it afterwards.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib.util
import os
import shutil
import signal
import stat
import subprocess
import sys
import sysconfig
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from xml.sax.saxutils import quoteattr

NS_PER_S = 1_000_000_000
MIN_STEPS = 10  # the CLI's progress report divides by numSteps // 10
SSD_NAME = "SystemStructure.ssd"
SSD_NS = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSV_NS = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
NORMALISED_NAME = "ecos_cli.csv"


class EcosCliError(RuntimeError):
    """The ecos command line failed or its output is not what was asked for."""


def _ecospy_dir() -> Path:
    spec = importlib.util.find_spec("ecospy")
    if spec is None or not spec.submodule_search_locations:
        raise EcosCliError("ecospy is not installed in this environment")
    return Path(next(iter(spec.submodule_search_locations)))


def ecos_cli_path() -> Path:
    """An executable copy of the ``ecos`` binary from ecospy's ``binaries/`` folder.

    The copy lives in ``<tempdir>/ecospy-cli-<sha256 prefix>/ecos`` and is reused while the
    wheel's binary is unchanged. The wheel's own file is never modified.
    """
    source = _ecospy_dir() / "binaries" / "ecos"
    if not source.is_file():
        raise EcosCliError(f"no ecos binary in the ecospy wheel (looked for {source})")
    if os.access(source, os.X_OK):
        return source
    digest = hashlib.sha256(source.read_bytes()).hexdigest()[:16]
    folder = Path(tempfile.gettempdir()) / f"ecospy-cli-{digest}"
    target = folder / "ecos"
    same_size = target.is_file() and target.stat().st_size == source.stat().st_size
    if same_size and os.access(target, os.X_OK):
        return target
    folder.mkdir(parents=True, exist_ok=True)
    with tempfile.NamedTemporaryFile(dir=folder, delete=False) as handle:
        partial = Path(handle.name)
    shutil.copyfile(source, partial)
    partial.chmod(partial.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    partial.replace(target)  # atomic: concurrent callers all end with a whole file
    return target


def libpython_path() -> Path:
    """This interpreter's shared libpython (the one a non-Python host must preload)."""
    libdir = sysconfig.get_config_var("LIBDIR")
    candidates = [sysconfig.get_config_var(name) for name in ("INSTSONAME", "LDLIBRARY")]
    multiarch = sysconfig.get_config_var("MULTIARCH")
    for name in filter(None, candidates):
        for folder in filter(None, [libdir, libdir and multiarch and f"{libdir}/{multiarch}"]):
            path = Path(folder) / name
            if path.suffix != ".a" and path.is_file():
                return path.resolve()
    raise EcosCliError(
        f"no shared libpython found (LIBDIR={libdir!r}, INSTSONAME/LDLIBRARY={candidates}, "
        f"Py_ENABLE_SHARED={sysconfig.get_config_var('Py_ENABLE_SHARED')}): pythonfmu FMUs "
        "cannot run in a non-Python host with a statically linked Python"
    )


def site_packages() -> list[Path]:
    """This environment's site-packages folders (purelib, then platlib if different)."""
    paths = sysconfig.get_paths()
    folders = []
    for key in ("purelib", "platlib"):
        folder = Path(paths[key])
        if folder.is_dir() and folder not in folders:
            folders.append(folder)
    return folders


def host_env() -> dict[str, str]:
    """LD_PRELOAD and PYTHONPATH for a non-Python host (C/C++/Java) running pythonfmu FMUs."""
    return {
        "LD_PRELOAD": str(libpython_path()),
        "PYTHONPATH": os.pathsep.join(str(p) for p in site_packages()),
    }


def ssp_parameter_sets(ssp: Path) -> list[str]:
    """The names of an SSP's ParameterSets, in document order (inline or ``.ssv`` sources)."""
    files: dict[str, bytes] = {}
    if ssp.is_dir():
        files = {str(f.relative_to(ssp)): f.read_bytes() for f in ssp.rglob("*.ss[dv]")}
    else:
        with zipfile.ZipFile(ssp) as archive:
            files = {n: archive.read(n) for n in archive.namelist() if n.endswith((".ssd", ".ssv"))}
    if SSD_NAME not in files:
        raise EcosCliError(f"no {SSD_NAME} at the root of {ssp}")
    names: list[str] = []
    for binding in ET.fromstring(files[SSD_NAME]).iter(f"{{{SSD_NS}}}ParameterBinding"):
        found = binding.find(f".//{{{SSV_NS}}}ParameterSet")
        source = binding.get("source", "")
        if found is None and source:
            if source not in files:
                raise EcosCliError(f"ParameterBinding source {source!r} not in {ssp}")
            found = ET.fromstring(files[source])
        name = None if found is None else found.get("name")
        if name and name not in names:
            names.append(name)
    return names


def _csv_config(path: Path, record: Sequence[str]) -> None:
    by_instance: dict[str, list[str]] = {}
    for name in record:
        instance, _, variable = name.partition(".")
        if not variable:
            raise EcosCliError(f"record {name!r}: expected INSTANCE.VARIABLE")
        by_instance.setdefault(instance, []).append(variable)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<ecos:CsvConfig xmlns:ecos="https://github.com/Ecos-platform/ecos" decimationFactor="1">',
        "  <ecos:components>",
    ]
    for instance, variables in by_instance.items():
        lines.append(f"    <ecos:component name={quoteattr(instance)}>")
        lines += [f"      <ecos:variable name={quoteattr(v)}/>" for v in variables]
        lines.append("    </ecos:component>")
    lines += ["  </ecos:components>", "</ecos:CsvConfig>", ""]
    path.write_text("\n".join(lines))


def _describe_exit(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


def run_ecos_cli(
    ssp: Path | str,
    out_dir: Path | str,
    duration: float,
    step: float,
    env: Mapping[str, str] | None = None,
    *,
    record: Sequence[str] | None = None,
    parameter_set: str | None = "",
    timeout: float = 900.0,
) -> Path:
    """Run ``ecos simulate`` on `ssp` for `duration` s at `step` s; return the CSV's path.

    `env` is the child's complete environment; ``None`` means ``os.environ`` plus
    :func:`host_env`. (``TMPDIR`` is always replaced by a private folder under `out_dir`.)
    `record` lists ``instance.variable`` names (default: every variable ecos logs).
    `parameter_set`: ``""`` applies the SSD's first ParameterSet, ``None`` applies none.

    The returned CSV, ``out_dir/ecos_cli.csv``, has ``time`` (``iteration * step``) then one
    column per variable, one row at t0 and one per step; ecos's own CSV stays beside it as
    ``<ssp stem>.csv`` and its console output as ``ecos_cli.log``. Raises EcosCliError with
    the engine's output on any failure, or on a timeout.
    """
    ssp = Path(ssp).resolve()
    out = Path(out_dir).resolve()
    if not ssp.exists():
        raise EcosCliError(f"SSP not found: {ssp}")
    if not (ssp.is_dir() or ssp.suffix == ".ssp"):
        raise EcosCliError(f"ecos simulate takes a .ssp or a folder with {SSD_NAME}: {ssp}")
    n_steps = round(duration / step)
    if abs(n_steps * step - duration) > 1e-9 * max(1.0, duration):
        raise EcosCliError(f"duration {duration} is not a whole number of steps {step}")
    if n_steps < MIN_STEPS:
        raise EcosCliError(f"the ecos CLI dies (SIGFPE) on runs of < {MIN_STEPS} steps ({n_steps})")
    step_ns = round(step * NS_PER_S)

    if parameter_set == "":
        sets = ssp_parameter_sets(ssp)
        parameter_set = sets[0] if sets else None
    elif parameter_set is not None and parameter_set not in ssp_parameter_sets(ssp):
        raise EcosCliError(f"no ParameterSet {parameter_set!r} in {ssp}: ecos would ignore it")

    out.mkdir(parents=True, exist_ok=True)
    raw = out / f"{ssp.stem}.csv"
    raw.unlink(missing_ok=True)
    command = [
        str(ecos_cli_path()),
        "simulate",
        "--path",
        str(ssp),
        # ecos runs int((stop - start) / step) steps: 10.7 / 0.05 = 213.99999999999997 gives
        # 213. Half a step of margin makes it run exactly n_steps.
        "--startTime",
        "0",
        "--stopTime",
        repr(duration + 0.5 * step),
        "--stepSize",
        repr(float(step)),
        "--logLevel",
        "info",
    ]
    if parameter_set is not None:
        command += ["--parameterSet", parameter_set]
    if record:
        config = out / "ecos_csv_config.xml"
        _csv_config(config, record)
        command += ["--csvConfig", str(config)]
    # ecos segfaults right after a failed FMU load: unbuffered output keeps its last message.
    stdbuf = shutil.which("stdbuf")
    if stdbuf:
        command = [stdbuf, "-o0", "-e0", *command]

    child_env = dict(os.environ if env is None else env)
    if env is None:
        child_env.update(host_env())
    private_tmp = Path(tempfile.mkdtemp(prefix="ecos-tmp-", dir=out))
    child_env["TMPDIR"] = str(private_tmp)
    log = out / "ecos_cli.log"
    try:
        try:
            done = subprocess.run(
                command,
                cwd=out,
                env=child_env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                timeout=timeout,
                check=False,
            )
        except subprocess.TimeoutExpired as exc:
            output = (exc.stdout or b"").decode(errors="replace")
            log.write_text(output)
            raise EcosCliError(
                f"ecos timed out after {timeout:g} s; output:\n{output[-2000:]}"
            ) from exc
    finally:
        shutil.rmtree(private_tmp, ignore_errors=True)
    output = done.stdout.decode(errors="replace")
    log.write_text(output)
    if done.returncode != 0:
        hint = ""
        if "undefined symbol: _Py" in output or "undefined symbol: Py" in output:
            hint = (
                "\nhint: pythonfmu FMUs need this interpreter's libpython preloaded in a "
                "non-Python host: pass env=None (os.environ + host_env())"
            )
        raise EcosCliError(
            f"ecos failed ({_describe_exit(done.returncode)}): {' '.join(command)}\n"
            f"{output[-2000:]}{hint}"
        )
    if not raw.is_file():
        raise EcosCliError(f"ecos exited 0 but wrote no {raw}; output:\n{output[-2000:]}")
    if "Missing" in output and "declared for logging" in output:
        raise EcosCliError(f"ecos does not know some recorded variables:\n{output[-2000:]}")
    return _normalise(raw, out / NORMALISED_NAME, n_steps, step_ns, record)


def _normalise(
    raw: Path, target: Path, n_steps: int, step_ns: int, record: Sequence[str] | None
) -> Path:
    with raw.open(newline="") as handle:
        reader = csv.reader(handle, skipinitialspace=True)
        header = next(reader)
        rows = [row for row in reader if row]
    if header[:2] != ["iterations", "time"]:
        raise EcosCliError(f"unexpected ecos CSV header {header[:4]} in {raw}")
    # "plant::pose.x[REAL]" -> "plant.pose.x"
    names = [h.rpartition("[")[0].replace("::", ".", 1) for h in header[2:]]
    wanted = list(record) if record else names
    missing = [w for w in wanted if w not in names]
    if missing:
        raise EcosCliError(f"ecos's CSV lacks {missing} (it has {names[:10]}...)")
    columns = [names.index(w) + 2 for w in wanted]
    by_iteration = {int(row[0]): row for row in rows}
    absent = [k for k in range(n_steps + 1) if k not in by_iteration]
    if absent:
        raise EcosCliError(
            f"ecos's CSV lacks iterations {absent[:5]}{'...' if len(absent) > 5 else ''} "
            f"(it has {len(rows)} rows, last iteration {rows[-1][0] if rows else None})"
        )
    with target.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["time", *wanted])
        for k in range(n_steps + 1):
            row = by_iteration[k]
            t = k * step_ns / NS_PER_S
            if abs(float(row[1]) - t) > 1e-5 * max(1.0, t):
                raise EcosCliError(f"iteration {k} is at t = {row[1]} in ecos's CSV, not {t}")
            writer.writerow([repr(t), *(row[c] for c in columns)])
    return target


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="ecos_cli", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("env", help="print the host environment as shell export lines")
    run = sub.add_parser("run", help="run ecos simulate and write OUT_DIR/ecos_cli.csv")
    run.add_argument("ssp", type=Path)
    run.add_argument("out_dir", type=Path)
    run.add_argument("--duration", type=float, required=True)
    run.add_argument("--step", type=float, default=0.05)
    run.add_argument("--record", nargs="+", metavar="INSTANCE.VARIABLE")
    group = run.add_mutually_exclusive_group()
    group.add_argument("--parameter-set", default="", metavar="NAME")
    group.add_argument("--no-parameter-set", action="store_true")
    run.add_argument(
        "--no-host-env",
        action="store_true",
        help="run without LD_PRELOAD/PYTHONPATH (to see the failure)",
    )
    run.add_argument("--timeout", type=float, default=900.0)
    args = parser.parse_args(argv)
    try:
        if args.command == "env":
            for key, value in host_env().items():
                print(f"export {key}={value}")
            return 0
        env = None
        if args.no_host_env:
            env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "PYTHONPATH")}
        path = run_ecos_cli(
            args.ssp,
            args.out_dir,
            args.duration,
            args.step,
            env,
            record=args.record,
            parameter_set=None if args.no_parameter_set else args.parameter_set,
            timeout=args.timeout,
        )
    except (EcosCliError, OSError, zipfile.BadZipFile, ET.ParseError) as exc:
        print(f"ecos_cli: error: {exc}", file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
