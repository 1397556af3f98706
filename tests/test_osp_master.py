"""``vereniki-cosim osp --engine master``: an OSP case in the suite's own master, FMI 1.0 FMUs
included, against libcosim on the same case and scenario.

Measured here (``tests/test_osp_master.py``): on OSP's dp-ship demo (five FMI 1.0 FMUs) and on
our example that puts the FMI 2.0 BacksteppingController among them, every recorded variable
of the master is bit-identical to libcosim's (max |diff| = 0), given libcosim's timing: whole-
nanosecond times, steps passed as t_{k+1} − t_k, and a simulator stepping every n-th macro step
passing its outputs on when its step ends. The tests allow 1e-9 of each variable's scale.

A tracing FMI 1.0 FMU (``tests/fmi1_tracer``, compiled here with the system's C compiler) shows
what each engine gives an FMU before ``fmiInitializeSlave`` and at every step.

Every FMU-loading run is a ``vereniki-cosim`` subprocess. OSP's FMUs live outside the project
(``$OSP_DP_SHIP``, default ``../shared/thirdparty/osp-dp-ship``); without them those tests are
skipped, saying so. OSOM runs at a real-time factor of about 8–12 here: runs are 40 s.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from .conftest import ROOT, run_cli
from .test_osp_swap import _folder

CASE = Path(os.environ.get("OSP_DP_SHIP", ROOT.parent / "shared" / "thirdparty" / "osp-dp-ship"))
"""OSP's dp-ship demo (its FMUs and files): ``$OSP_DP_SHIP``, or beside the repository."""
SYSTEM = CASE / "OspSystemStructure.xml"
TRACER = Path(__file__).resolve().parent / "fmi1_tracer"
need_osp = pytest.mark.skipif(
    not (CASE / "OSOM.fmu").is_file(),
    reason=f"OSP's dp-ship demo is not at {CASE} (get OSP's demo-cases)",
)
pytestmark = [pytest.mark.fmu, pytest.mark.slow]

STEPS = {
    "description": "waypoints.json's first moves brought forward: north at 5 s, a turn at 20 s",
    "defaults": {"model": "Reference Generator", "action": "override"},
    "events": [
        {"time": 5, "variable": "x_wp", "value": 2.0},
        {"time": 5, "variable": "x_tp", "value": 20.0},
        {"time": 20, "variable": "psi_wp", "value": 0.5},
        {"time": 20, "variable": "psi_tp", "value": 40.0},
    ],
    "end": 40,
}


def _osp(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return run_cli(cwd, "osp", *args, timeout=600)


def _both(tmp_path: Path, system: Path, *args: str) -> tuple[pd.DataFrame, pd.DataFrame, str]:
    """The case in libcosim and in the master: (libcosim's signals, the master's, its stderr)."""
    runs = {}
    for engine in ("libcosim", "master"):
        out = tmp_path / engine
        proc = _osp(tmp_path, str(system), *args, "--engine", engine, "--out", str(out))
        assert proc.returncode == 0, proc.stderr[-3000:]
        name = "the suite's master" if engine == "master" else "libcosim"
        assert f" in {name} in " in proc.stdout
        assert (out / "track.png").stat().st_size > 10_000
        runs[engine] = (pd.read_csv(out / "signals.csv"), proc.stderr)
    return runs["libcosim"][0], runs["master"][0], runs["master"][1]


def _assert_same(libcosim: pd.DataFrame, master: pd.DataFrame) -> None:
    """The same columns and rows, every value within 1e-9 of its column's scale."""
    assert sorted(master.columns) == sorted(libcosim.columns)
    assert len(master) == len(libcosim)
    master = master[libcosim.columns]
    scale = np.maximum(libcosim.abs().max(), 1.0)
    worst = ((master - libcosim).abs() / scale).max()
    assert worst.max() <= 1e-9, worst.sort_values().tail(5)


@need_osp
def test_the_master_equals_libcosim_on_osp_dp_ship(tmp_path: Path) -> None:
    """Five FMI 1.0 FMUs, the scenario's overrides at 5 s and 20 s: measured bit-identical."""
    scenario = tmp_path / "steps.json"
    scenario.write_text(json.dumps(STEPS))
    libcosim, master, err = _both(tmp_path, SYSTEM, "--scenario", str(scenario))
    _assert_same(libcosim, master)
    assert len(master) == round(40 / 0.04) + 1
    assert {"Ship.q[1]", "Reference Generator.x_ref", "Thrust Allocation.Fxg"} <= set(master)
    moved = master[master["time"] >= 30.0]["Reference Generator.x_ref"]
    assert moved.min() > 0.1  # the events acted
    # DPController.fmu repeats variable names: read without fmpy's validation, and said so
    assert (
        "osp: warning: DPController.fmu: fmpy's validation of its modelDescription.xml failed"
        in (err)
    )
    assert 'The variable name "iex"' in err


@need_osp
def test_the_master_equals_libcosim_with_our_fmi2_controller(fmu_dir: Path, tmp_path: Path) -> None:
    """examples/osp-dp-ship: our FMI 2.0 BacksteppingController (stepping every 0.2 s) among
    OSP's FMI 1.0 FMUs: measured bit-identical."""
    system = _folder(tmp_path, fmu_dir, "OspSystemStructure.xml")
    scenario = tmp_path / "steps.json"
    scenario.write_text(json.dumps(STEPS))
    libcosim, master, _ = _both(tmp_path, system, "--scenario", str(scenario))
    _assert_same(libcosim, master)
    assert master["DP Controller.tau_cmd.Fx"].abs().max() > 0.0


@need_osp
def test_a_faulty_scenario_names_its_bad_events(tmp_path: Path) -> None:
    """OSP's own ``faulty.json``: refused before the run, each bad event named."""
    proc = _osp(tmp_path, str(SYSTEM), "--engine", "master", "--scenario",
                str(CASE / "scenarios" / "faulty.json"))  # fmt: skip
    assert proc.returncode == 1
    assert "faulty.json: event 8 (t = 210 s): Reference Generator has no variable 'hello'" in (
        proc.stderr
    )
    assert "event 11 (t = 330 s): no simulator 'Unknown'" in proc.stderr
    assert "Traceback" not in proc.stderr


@need_osp
@pytest.mark.parametrize(
    ("event", "message"),
    [
        ({"variable": "x_wp", "action": "bias", "value": 1.0},
         "Reference Generator.x_wp): the master applies only 'override', not 'bias'"),
        ({"variable": "x_ref", "value": 1.0},
         "Reference Generator.x_ref): the master cannot override an output"),
        ({"model": "DP Controller", "variable": "x", "value": 1.0},
         "DP Controller.x): a connected input (libcosim holds the override against the "
         "connection; the master would let the connection overwrite it)"),
        ({"variable": "x_wp", "value": "north"},
         "Reference Generator.x_wp): 'north' is not a Real value"),
    ],
)  # fmt: skip
def test_an_event_the_master_cannot_honour_is_refused(
    event: dict[str, object], message: str, tmp_path: Path
) -> None:
    scenario = tmp_path / "odd.json"
    scenario.write_text(json.dumps({**STEPS, "events": [{"time": 5, **event}]}))
    proc = _osp(tmp_path, str(SYSTEM), "--engine", "master", "--scenario", str(scenario))
    assert proc.returncode == 1
    assert f"osp: odd.json: event 1 (t = 5 s, {message}" in proc.stderr
    assert "Traceback" not in proc.stderr


def _tracer_fmu(folder: Path) -> Path:
    """tests/fmi1_tracer compiled into ``folder/Tracer.fmu``."""
    compiler = shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the tracing FMI 1.0 FMU")
    binary = folder / "Tracer.so"
    subprocess.run([compiler, "-shared", "-fPIC", "-O1", "-o", str(binary),
                    str(TRACER / "tracer.c")], check=True, timeout=120)  # fmt: skip
    fmu = folder / "Tracer.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.write(TRACER / "modelDescription.xml", "modelDescription.xml")
        z.write(binary, "binaries/linux64/Tracer.so")
    return fmu


def test_fmi1_initialization_and_steps_as_libcosim(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two tracers feeding each other (A with an initial value), a third stepping every 3rd
    macro step: each FMU is initialized from the same inputs and start values, and steps at the
    same times with the same steps and inputs, in both engines.

    What libcosim does (measured with this FMU): the initial values are set after
    instantiation; the outputs read before ``fmiInitializeSlave`` are passed along the
    connections; after it, the outputs are read and passed on before the first step.
    """
    _tracer_fmu(tmp_path)
    system = tmp_path / "OspSystemStructure.xml"
    system.write_text(
        '<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" '
        'version="0.1"><BaseStepSize>0.1</BaseStepSize><Simulators>'
        '<Simulator name="A" source="Tracer.fmu"><InitialValues><InitialValue variable="p">'
        '<Real value="4"/></InitialValue></InitialValues></Simulator>'
        '<Simulator name="B" source="Tracer.fmu"/>'
        '<Simulator name="C" source="Tracer.fmu" stepSize="0.3"/></Simulators><Connections>'
        + "".join(
            f'<VariableConnection><Variable simulator="{a}" name="y"/>'
            f'<Variable simulator="{b}" name="u"/></VariableConnection>'
            for a, b in (("A", "B"), ("B", "A"), ("A", "C"))
        )
        + "</Connections></OspSystemStructure>"
    )
    traces, signals = {}, {}
    for engine in ("libcosim", "master"):
        log = tmp_path / f"{engine}.log"
        monkeypatch.setenv("TRACER_LOG", str(log))
        out = tmp_path / engine
        proc = _osp(tmp_path, str(system), "--duration", "1.2", "--engine", engine,
                    "--out", str(out))  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-3000:]
        signals[engine] = pd.read_csv(out / "signals.csv")
        lines = log.read_text().splitlines()
        traces[engine] = {
            name: [line for line in lines if line.startswith(f"{name} ")
                   and line.split()[1] in ("initialize", "doStep")]
            for name in "ABC"
        }  # fmt: skip
    assert traces["master"] == traces["libcosim"]
    a = traces["master"]["A"]
    assert a[0] == "A initialize t=0 stopDefined=0 u=5 p=4"  # B's output before initialization
    assert a[1] == "A doStep t=0 h=0.10000000000000001 u=3105"  # B's after it: 100 + 5 + 3000
    assert len(traces["master"]["C"]) == 1 + 4  # initialize, then every 3rd of 12 steps
    _assert_same(signals["libcosim"], signals["master"])
