"""The DP engineer's figures (``orchestrator/study/dp_plots.py``): drawn from a run's columns,
named when columns are missing, the estimate only with the observer on."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from orchestrator.study import dp_plots
from orchestrator.study.metrics import MissingColumnsError
from orchestrator.study.plots import plot_all


def _run(n: int = 400) -> pd.DataFrame:
    t = np.linspace(0.0, 100.0, n)
    rng = np.random.default_rng(1)
    data: dict[str, np.ndarray] = {"time": t}
    for i, jet in enumerate("ABC"):
        angle = np.pi * np.sin(0.05 * t + i)  # through ±180°: drawn unwrapped
        data[f"plant.jet_angle.{jet}"] = angle
        data[f"allocator.jet_angle_cmd.{jet}"] = angle + 0.05
        data[f"plant.jet_ok.{jet}"] = (t < 60.0) if jet == "B" else np.ones(n)
        data[f"plant.jet_thrust.{jet}"] = 1e4 * np.ones(n)
    data["plant.energy.thrust_squared"] = 3e8 * t
    for axis in ("Fx", "Fy", "Nz"):
        data[f"controller.tau_cmd.{axis}"] = 1e4 * np.cos(0.1 * t)
        data[f"plant.tau_c.{axis}"] = 1e4 * np.cos(0.1 * t - 0.1)
    for axis in ("x", "y", "psi"):
        data[f"plant.pose.{axis}"] = 0.1 * t
        data[f"plant.pose_meas.{axis}"] = 0.1 * t + rng.uniform(-1, 1, n)
        data[f"controller.estimate.{axis}"] = 0.1 * t + rng.normal(0, 0.05, n)
    return pd.DataFrame(data)


@pytest.mark.parametrize(
    "figure",
    [dp_plots.plot_jet_angles, dp_plots.plot_energy, dp_plots.plot_forces, dp_plots.plot_estimate],
)
def test_each_figure_is_drawn_and_names_what_it_misses(figure: object, tmp_path: Path) -> None:
    df = _run()
    out = figure(df, tmp_path / "f.png")  # type: ignore[operator]
    assert out.stat().st_size > 10_000
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(MissingColumnsError, match="time"):
        figure(df.drop(columns="time"), tmp_path / "g.png")  # type: ignore[operator]


def test_the_estimate_is_drawn_only_with_the_observer(tmp_path: Path) -> None:
    df = _run()
    without = {p.name for p in plot_all(df, tmp_path / "a")}
    with_observer = {p.name for p in plot_all(df, tmp_path / "b", observer=True)}
    assert {"jet_angles.png", "energy.png", "forces.png"} <= without
    assert "estimate.png" not in without
    assert with_observer - without == {"estimate.png"}


@pytest.mark.fmu
def test_animate_replays_a_run_as_a_gif(fmu_dir: Path, tmp_path: Path) -> None:
    from PIL import Image  # noqa: PLC0415 - matplotlib's own dependency

    from .conftest import run_cli  # noqa: PLC0415

    run = tmp_path / "run"
    args = ("-q", "run", "jet-failure", "--duration", "20", "--no-plots", "--out", str(run))
    assert run_cli(fmu_dir, *args).returncode == 0
    proc = run_cli(fmu_dir, "animate", str(run), "--frames", "12", "--out", str(tmp_path / "r.gif"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    with Image.open(tmp_path / "r.gif") as gif:
        assert gif.n_frames == 12
        first = gif.convert("RGB").tobytes()
        gif.seek(11)
        assert gif.convert("RGB").tobytes() != first  # it moves
    empty = run_cli(fmu_dir, "animate", str(tmp_path))
    assert empty.returncode == 2
    assert "not a run folder" in empty.stderr
    assert "Traceback" not in empty.stderr
