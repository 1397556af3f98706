"""The run figures (``orchestrator.plots``) and the report (``orchestrator.report``)."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from orchestrator.metrics import REASON_NO_ENTRY, MissingColumnsError, compute_metrics
from orchestrator.plots import (
    plot_all,
    plot_environment,
    plot_heading,
    plot_thrusts,
    plot_track,
)
from orchestrator.report import TableOneRow, format_table_one, write_report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
MIN_PNG_BYTES = 10_000  # a blank 120-dpi figure is ≈ 5 kB; these carry lines, text and legends


@pytest.fixture(scope="module")
def run() -> pd.DataFrame:
    """A synthetic 60 s run: the paper's start, an approach, jet B failing, a GNSS dropout."""
    t = np.arange(0.0, 60.0 + 1e-9, 0.1)
    rng = np.random.default_rng(1)
    s = np.clip(t / 40.0, 0.0, 1.0)
    x, y = -20.0 * (1.0 - s) ** 2, -20.0 * (1.0 - s) ** 2 + 0.5 * np.sin(t / 4.0)
    psi = math.radians(-20.0) * np.exp(-t / 15.0)
    d = np.hypot(x, y)
    limit = 20_000.0 * np.exp((np.clip(d, 5.0, d[0]) - d[0]) / 143.72)
    thrust = {j: np.minimum(limit, 20_000.0 * (1.0 - np.exp(-t))) for j in "ABC"}
    thrust["B"] = np.where(t < 45.0, thrust["B"], thrust["B"] * np.exp(-(t - 45.0)))
    cols: dict[str, np.ndarray] = {
        "time": t, "plant.pose.x": x, "plant.pose.y": y, "plant.pose.psi": psi,
        "plant.pose_meas.x": x + rng.uniform(-1, 1, t.size),
        "plant.pose_meas.y": y + rng.uniform(-1, 1, t.size),
        "plant.gnss_ok": ((t < 20.0) | (t > 25.0)).astype(float),
        "plant.jet_ok.B": (t < 45.0).astype(float),
        "allocator.tul.limit": limit,
        "plant.tau_env.Fx": 3e3 + 500 * np.sin(t / 7.0),
        "plant.tau_env.Fy": 5e3 + 800 * np.cos(t / 5.0),
        "plant.tau_env.Nz": 9e3 + 2e3 * np.sin(t / 3.0),
        "plant.energy.thrust_squared": np.cumsum(sum(v**2 for v in thrust.values())) * 0.1,
        "plant.energy.thrust_impulse": np.cumsum(sum(thrust.values())) * 0.1,
        "plant.energy.propulsion": np.cumsum(sum(v**1.5 for v in thrust.values())) * 0.1 / 28.0,
    }  # fmt: skip
    for j, v in thrust.items():
        cols[f"plant.jet_thrust.{j}"] = v
        cols[f"allocator.jet_thrust_cmd.{j}"] = np.minimum(limit, v + rng.normal(0, 200, t.size))
    return pd.DataFrame(cols)


def _assert_png(path: Path) -> None:
    data = path.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    assert len(data) > MIN_PNG_BYTES


@pytest.mark.parametrize("plot", [plot_track, plot_thrusts, plot_heading, plot_environment])
def test_each_plot_writes_a_png_and_leaks_no_figure(plot, run: pd.DataFrame, tmp_path: Path):
    before = plt.get_fignums()
    out = plot(run, tmp_path / "sub" / f"{plot.__name__}.png", run_label="synthetic")
    assert out == tmp_path / "sub" / f"{plot.__name__}.png"
    _assert_png(out)
    assert plt.get_fignums() == before == []


def test_plot_all_writes_the_four_figures(run: pd.DataFrame, tmp_path: Path) -> None:
    paths = plot_all(run, tmp_path, radius=5.0, run_label="synthetic")
    assert [p.name for p in paths] == ["track.png", "thrusts.png", "heading.png", "environment.png"]
    for p in paths:
        _assert_png(p)
    assert plt.get_fignums() == []


def test_plot_all_skips_figures_whose_columns_are_absent(
    run: pd.DataFrame, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    fewer = run.drop(
        columns=[c for c in run.columns if c.startswith(("plant.tau_env.", "plant.jet_thrust."))]
    )
    with caplog.at_level(logging.WARNING, logger="orchestrator.plots"):
        paths = plot_all(fewer, tmp_path)
    assert [p.name for p in paths] == ["track.png", "heading.png"]
    assert not (tmp_path / "environment.png").exists()
    assert "environment.png" in caplog.text
    assert "plant.tau_env.Fx" in caplog.text
    assert "thrusts.png" in caplog.text


def test_optional_columns_are_optional(run: pd.DataFrame, tmp_path: Path) -> None:
    """Only the true position / one jet / one load component: each figure still draws."""
    _assert_png(plot_track(run[["plant.pose.x", "plant.pose.y"]], tmp_path / "track.png"))
    _assert_png(plot_thrusts(run[["time", "plant.jet_thrust.A"]], tmp_path / "thrusts.png"))
    _assert_png(plot_environment(run[["time", "plant.tau_env.Nz"]], tmp_path / "env.png"))


@pytest.mark.parametrize(
    ("plot", "columns", "named"),
    [
        (plot_track, ["time", "plant.pose.x"], "plant.pose.y"),
        (plot_thrusts, ["time", "plant.pose.x"], "plant.jet_thrust.A, plant.jet_thrust.B"),
        (plot_heading, ["time", "plant.pose.x", "plant.pose.y"], "plant.pose.psi"),
        (plot_environment, ["plant.tau_env.Fx"], "time"),
    ],
)
def test_missing_columns_are_named(plot, columns, named, run, tmp_path):
    with pytest.raises(MissingColumnsError, match=named):
        plot(run[columns], tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_write_report(run: pd.DataFrame, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    metrics = compute_metrics(run)
    plots = plot_all(run, run_dir / "plots")
    summary = {"scenario": "synthetic", "seed": 7, "duration [s]": 60.0, "step [s]": 0.1,
               "algorithm": "gauss-seidel", "note": "a|b"}  # fmt: skip
    path = write_report(run_dir, title="A synthetic run", summary=summary, metrics=metrics,
                        plots=plots)  # fmt: skip
    assert path == run_dir / "report.md"
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# A synthetic run\n")
    for key in ("| scenario | synthetic |", "| seed | 7 |", "| step [s] | 0.1 |",
                "| algorithm | gauss-seidel |", "a\\|b"):  # fmt: skip
        assert key in text
    assert metrics.energy_thrust_squared_kN2s is not None
    assert f"| {metrics.energy_thrust_squared_kN2s:.4g} | kN²·s |" in text
    assert metrics.entry_time is not None
    assert f"| {metrics.entry_time:.2f} | s |" in text
    for unit in ("| N·s |", "| J |", "| deg |", "| m |", "| % |"):
        assert unit in text
    assert "time at the thrust limit (within 5 %), jet A" in text
    assert "**Weak positioning: no.**" in text
    for name in ("track", "thrusts", "heading", "environment"):
        assert f"![{name}](plots/{name}.png)" in text
    assert str(tmp_path) not in text  # links are relative


def test_write_report_weak_run_without_plots(tmp_path: Path) -> None:
    t = np.arange(0.0, 10.0, 0.5)
    df = pd.DataFrame({"time": t, "plant.pose.x": -20.0, "plant.pose.y": 0.0,
                       "plant.pose.psi": 0.0})  # fmt: skip
    path = write_report(tmp_path, title="Never arrives", summary={}, metrics=compute_metrics(df),
                        plots=[])  # fmt: skip
    text = path.read_text(encoding="utf-8")
    assert f"**Weak positioning: yes** — {REASON_NO_ENTRY}." in text
    assert "| entry time t_in (stays inside from then on) | n/a | s |" in text
    assert "| energy, thrust squared ∫ΣJ_i² dt (Table I's metric) | n/a | kN²·s |" in text
    assert "**not achieved**" in text
    assert "No plots were written." in text


def test_format_table_one_numbers_and_reductions() -> None:
    table = format_table_one([
        TableOneRow("A", 1.28e5, 1.04e5, False, False),
        TableOneRow("B", 1.2712e5, 4.5e4, False, True),
    ])  # fmt: skip
    lines = table.splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("| case | without TUL [kN²·s] | with TUL [kN²·s] | reduction |")
    row_a = [c.strip() for c in lines[2].strip("|").split("|")]
    assert row_a == ["A", "1.28e+05", "1.04e+05", "−18.75 %", "1.28e+05", "1.04e+05",
                     "−18.75 %", "no / no"]  # fmt: skip
    row_b = [c.strip() for c in lines[3].strip("|").split("|")]
    assert row_b == ["B", "1.27e+05", "4.50e+04", "−64.60 %", "1.28e+05", "5.18e+04",
                     "−59.53 %", "no / yes"]  # fmt: skip


def test_format_table_one_other_cases_and_missing_values() -> None:
    table = format_table_one([
        TableOneRow("paper-a", None, 1.0e5, None, False),
        TableOneRow("custom", 1.0e5, 1.1e5, True, True),
    ])  # fmt: skip
    row_a, row_c = (
        [c.strip() for c in line.strip("|").split("|")] for line in table.splitlines()[2:]
    )
    assert row_a == ["paper-a", "n/a", "1.00e+05", "n/a", "1.28e+05", "1.04e+05", "−18.75 %",
                     "n/a / no"]  # fmt: skip
    assert row_c == ["custom", "1.00e+05", "1.10e+05", "+10.00 %", "n/a", "n/a", "n/a",
                     "yes / yes"]  # fmt: skip
