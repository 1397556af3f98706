"""The master on toy FMUs with known answers, and on the suite's FMUs against the numerics."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fmus.numerics import allocation, backstepping, closed_loop, plant

from .conftest import ROOT

pytestmark = pytest.mark.fmu
TOYS = Path(__file__).resolve().parent / "toy_fmus"
RUNNER = Path(__file__).resolve().parent / "master_runner.py"
H = 0.1


@pytest.fixture(scope="session")
def toy_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    dest = tmp_path_factory.mktemp("toys")
    for script in sorted(TOYS.glob("toy_*.py")):
        subprocess.run(
            [sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(dest)],
            check=True,
            capture_output=True,
            timeout=120,
        )
    return dest


def _system(
    path: Path,
    simulators: list[tuple[str, str, float | None]],
    links: list[tuple[str, str, str, str]],
    initial: dict[str, dict[str, float]] | None = None,
) -> Path:
    sims = []
    for name, fmu, step in simulators:
        step_attr = f' stepSize="{step}"' if step else ""
        values = "".join(
            f'<InitialValue variable="{v}"><Real value="{x}"/></InitialValue>'
            for v, x in (initial or {}).get(name, {}).items()
        )
        body = f"<InitialValues>{values}</InitialValues>" if values else ""
        sims.append(f'<Simulator name="{name}" source="{fmu}"{step_attr}>{body}</Simulator>')
    conns = "".join(
        f'<VariableConnection><Variable simulator="{a}" name="{b}"/>'
        f'<Variable simulator="{c}" name="{d}"/></VariableConnection>'
        for a, b, c, d in links
    )
    path.write_text(
        '<OspSystemStructure xmlns="http://opensimulationplatform.com/MSMI/OSPSystemStructure" '
        f'version="0.1"><BaseStepSize>{H}</BaseStepSize><Algorithm>fixedStep</Algorithm>'
        f"<Simulators>{''.join(sims)}</Simulators><Connections>{conns}</Connections>"
        "</OspSystemStructure>"
    )
    return path


def _run(tmp_path: Path, **config: Any) -> dict[str, Any]:
    cfg, out = tmp_path / "master.json", tmp_path / "master.out.json"
    cfg.write_text(json.dumps(config))
    proc = subprocess.run(
        [sys.executable, str(RUNNER), str(cfg), str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    result: dict[str, Any] = json.loads(out.read_text())
    # what a recorder reads with the connected outputs (watch) is what a direct read gives
    assert result["watched"] == result["rows"]
    return result


def _copy_toys(toy_dir: Path, dest: Path) -> None:
    """The built toy FMUs beside a test's system file."""
    for fmu in sorted(toy_dir.glob("*.fmu")):
        (dest / fmu.name).write_bytes(fmu.read_bytes())


def _chain(tmp_path: Path, toy_dir: Path, source_step: float | None = None) -> Path:
    sims = [
        ("source", "ToySource.fmu", source_step),
        ("gain1", "ToyGain.fmu", None),
        ("gain2", "ToyGain.fmu", None),
        ("integrator", "ToyIntegrator.fmu", None),
    ]
    links = [
        ("source", "y", "gain1", "u"),
        ("gain1", "y", "gain2", "u"),
        ("gain2", "y", "integrator", "u"),
    ]
    initial = {"gain1": {"k": 2.0}, "gain2": {"k": 3.0}}
    _copy_toys(toy_dir, tmp_path)
    return _system(tmp_path / "chain.xml", sims, links, initial)


RECORD = {"source": ["y"], "gain1": ["y"], "gain2": ["y"], "integrator": ["x"]}


def test_gauss_seidel_passes_values_within_the_macro_step(toy_dir: Path, tmp_path: Path) -> None:
    result = _run(
        tmp_path,
        system=str(_chain(tmp_path, toy_dir)),
        step=H,
        duration=2.0,
        algorithm="gauss-seidel",
        record=RECORD,
    )
    rows = np.array(result["rows"])
    k = np.arange(len(rows))
    np.testing.assert_allclose(rows[:, 0], k * H, rtol=0, atol=1e-12)  # t = t0 + k h
    np.testing.assert_allclose(rows[:, 1], k * H, atol=1e-12)  # source: the time
    np.testing.assert_allclose(rows[:, 2], 2 * k * H, atol=1e-12)  # same step
    np.testing.assert_allclose(rows[:, 3], 6 * k * H, atol=1e-12)
    np.testing.assert_allclose(rows[:, 4], 3 * H**2 * k * (k + 1), atol=1e-12)  # Σ h·6(j+1)h


def test_jacobi_delays_every_connection_by_one_step(toy_dir: Path, tmp_path: Path) -> None:
    result = _run(
        tmp_path,
        system=str(_chain(tmp_path, toy_dir)),
        step=H,
        duration=2.0,
        algorithm="jacobi",
        record=RECORD,
    )
    rows = np.array(result["rows"])
    k = np.arange(len(rows))
    np.testing.assert_allclose(rows[:, 1], k * H, atol=1e-12)
    np.testing.assert_allclose(rows[:, 2], 2 * np.maximum(k - 1, 0) * H, atol=1e-12)
    np.testing.assert_allclose(rows[:, 3], 6 * np.maximum(k - 2, 0) * H, atol=1e-12)
    m = np.maximum(k - 3, 0)
    np.testing.assert_allclose(rows[:, 4], 3 * H**2 * m * (m + 1), atol=1e-12)


def test_initial_values_are_passed_around_before_the_first_step(
    toy_dir: Path, tmp_path: Path
) -> None:
    """In initialization mode the master passes the initial outputs along the connections
    until they settle: the gain leaves initialization with u = 1 from the constant source, so
    its initial output is already 2 (it would be 0 with u at its start value)."""
    _copy_toys(toy_dir, tmp_path)
    sims = [("one", "ToyAffine.fmu", None), ("gain", "ToyGain.fmu", None)]
    initial = {"one": {"k": 0.0, "b": 1.0}, "gain": {"k": 2.0}}
    system = _system(tmp_path / "init.xml", sims, [("one", "y", "gain", "u")], initial)
    for algorithm in ("gauss-seidel", "jacobi"):
        result = _run(
            tmp_path, system=str(system), step=H, duration=0.3, algorithm=algorithm,
            record={"gain": ["u", "y"]},
        )  # fmt: skip
        assert np.array(result["rows"])[0].tolist() == [0.0, 1.0, 2.0], algorithm


def test_a_loop_that_does_not_settle_at_initialization_is_reported(
    toy_dir: Path, tmp_path: Path
) -> None:
    _copy_toys(toy_dir, tmp_path)
    sims = [("a", "ToyAffine.fmu", None), ("b", "ToyAffine.fmu", None)]
    initial = {"a": {"k": 2.0, "b": 1.0}, "b": {"k": 2.0}}
    links = [("a", "y", "b", "u"), ("b", "y", "a", "u")]  # y_a = 2 y_b + 1, y_b = 2 y_a
    system = _system(tmp_path / "loop.xml", sims, links, initial)
    result = _run(tmp_path, system=str(system), step=H, duration=0.3, record={"a": ["y"]})
    error = result["error"]
    assert error is not None
    assert error["function"] == "the initial exchange"
    assert error["instance"] == "a, b"
    assert "still changed after 3 passes around the connections" in error["message"]
    assert "a loop among the FMUs' initial dependencies" in error["message"]


def test_multi_rate_by_integer_step_ratio(toy_dir: Path, tmp_path: Path) -> None:
    result = _run(
        tmp_path,
        system=str(_chain(tmp_path, toy_dir, source_step=2 * H)),
        step=H,
        duration=2.0,
        algorithm="gauss-seidel",
        record={"source": ["y"], "gain1": ["u"]},  # an input of a slave fed every step
    )
    rows = np.array(result["rows"])
    k = np.arange(1, len(rows))
    # the source steps at even k over 2h: after macro step k-1 it shows 2h (⌊(k−1)/2⌋ + 1)
    np.testing.assert_allclose(rows[1:, 1], 2 * H * ((k - 1) // 2 + 1), atol=1e-12)


def test_events_set_inputs_at_their_time(toy_dir: Path, tmp_path: Path) -> None:
    _copy_toys(toy_dir, tmp_path)
    system = _system(tmp_path / "one.xml", [("g", "ToyGain.fmu", None)], [], {"g": {"k": 5.0}})
    result = _run(
        tmp_path,
        system=str(system),
        step=H,
        duration=1.0,
        events=[[0.5, "g", "u", 2.0]],
        record={"g": ["y", "u"]},  # u: an input set by the event
    )
    rows = np.array(result["rows"])
    changed = rows[rows[:, 1] == 10.0, 0]
    assert changed.min() == pytest.approx(0.6)  # set before the step from t = 0.5
    assert np.all(rows[rows[:, 0] < 0.55, 1] == 0.0)


def test_an_unchanged_input_is_not_set_again_but_an_event_rearms_it(
    toy_dir: Path, tmp_path: Path
) -> None:
    # g1.y is constant (its u is unconnected, 0), so the master sets g2.u once and then skips
    # it. An event writes 2 into g2.u at 0.5 s: the connection must win again at that step's
    # feed, exactly as when every input is set at every step (the skip is re-armed).
    _copy_toys(toy_dir, tmp_path)
    sims = [("g1", "ToyGain.fmu", None), ("g2", "ToyGain.fmu", None)]
    system = _system(tmp_path / "two.xml", sims, [("g1", "y", "g2", "u")], {"g2": {"k": 5.0}})
    result = _run(
        tmp_path,
        system=str(system),
        step=H,
        duration=1.0,
        events=[[0.5, "g2", "u", 2.0]],
        record={"g2": ["u", "y"]},
    )
    rows = np.array(result["rows"])
    assert len(rows) == round(1.0 / H) + 1
    assert np.all(rows[:, 1:] == 0.0), rows[rows[:, 2] != 0.0]


def test_a_failing_fmu_is_reported_with_instance_time_call_status_log(
    fmu_dir: Path, tmp_path: Path
) -> None:
    system = _system(tmp_path / "plant.xml", [("plant", "VerenikiPlant.fmu", None)], [])
    result = _run(
        tmp_path,
        system=str(system),
        fmu_dirs=[str(fmu_dir)],
        step=H,
        duration=2.0,
        events=[[0.5, "plant", "jet_thrust_cmd.A", float("nan")]],
        record={"plant": ["pose.x"]},
    )
    err = result["error"]
    assert err is not None
    assert (err["instance"], err["function"], err["status"]) == ("plant", "fmi2DoStep", "discard")
    assert err["time"] == pytest.approx(0.5)
    assert any("jet_thrust_cmd.A = nan" in line for line in err["log"])
    assert len(result["rows"]) == 6  # t0 and the five steps before the failure were observed


def test_suite_in_gauss_seidel_matches_the_numerics_loop(fmu_dir: Path, tmp_path: Path) -> None:
    names = [
        "pose.x",
        "pose.y",
        "pose.psi",
        "velocity.u",
        "velocity.v",
        "velocity.r",
        "jet_thrust.A",
        "jet_thrust.B",
        "jet_thrust.C",
        "energy.thrust_squared",
    ]
    result = _run(
        tmp_path,
        system=str(ROOT / "orchestrator" / "systems" / "OspSystemStructure.xml"),
        fmu_dirs=[str(fmu_dir)],
        step=0.05,
        duration=30.0,
        order=["plant", "controller", "allocator"],
        record={"plant": names},
    )
    assert result["error"] is None
    got = np.array(result["rows"])[:, 1:]
    ref = closed_loop.simulate(
        plant.PlantParams(), backstepping.ControllerParams(), allocation.AllocatorParams(), 30.0
    )
    want = np.column_stack([ref.pose, ref.velocity, ref.thrust, ref.energy[:, 0]])
    scale = np.maximum(1.0, np.abs(want).max(axis=0))
    np.testing.assert_allclose(got / scale, want / scale, rtol=0, atol=1e-9)
