"""The run figures (``orchestrator.study.plots``) and the report (``orchestrator.study.report``)."""

from __future__ import annotations

import csv
import dataclasses
import logging
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from orchestrator.study.figures import (
    SEA_COLUMNS,
    plot_disturbances,
    plot_thrusts_side_by_side,
    plot_tracks_side_by_side,
    same_sea,
    write_paper_figures,
)
from orchestrator.study.metrics import (
    REASON_NO_ENTRY,
    REASON_OSCILLATION,
    Metrics,
    MissingColumnsError,
    compute_metrics,
)
from orchestrator.study.plots import (
    plot_all,
    plot_environment,
    plot_heading,
    plot_thrusts,
    plot_track,
)
from orchestrator.study.report import (
    TableOneRow,
    format_table_one,
    format_table_one_extended,
    write_report,
    write_table_one,
)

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
        "plant.sea.wind_speed": 7.0 + 0.9 * np.sin(t / 6.0),
        "plant.sea.wind_direction": np.full(t.size, math.radians(30.0)),
        "plant.sea.current_speed": 0.3 + 0.01 * np.cos(t / 9.0),
        "plant.sea.current_direction": np.full(t.size, math.radians(120.0)),
        "plant.sea.drift_force": 2e3 + 500.0 * np.sin(t / 11.0),
        "plant.sea.wave_direction": math.radians(60.0) + 0.05 * np.sin(t / 13.0),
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
    four = ["track.png", "thrusts.png", "heading.png", "environment.png"]
    assert [p.name for p in paths if p.name in four] == four  # the DP figures: test_dp_plots
    for p in paths:
        _assert_png(p)
    assert plt.get_fignums() == []


def test_plot_all_skips_figures_whose_columns_are_absent(
    run: pd.DataFrame, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    fewer = run.drop(
        columns=[c for c in run.columns if c.startswith(("plant.tau_env.", "plant.jet_thrust."))]
    )
    with caplog.at_level(logging.WARNING, logger="orchestrator.study.plots"):
        paths = plot_all(fewer, tmp_path)
    assert [p.name for p in paths if not p.name.startswith(("jet_", "energy", "forces"))] == [
        "track.png",
        "heading.png",
    ]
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


# ------------------------------------------------------------------ the paper's Fig. 4–8


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) in pixels, from the PNG's IHDR chunk."""
    data = path.read_bytes()
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.fixture(scope="module")
def without_tul(run: pd.DataFrame) -> pd.DataFrame:
    """The synthetic run as if without TUL: every jet at J_max, the limit J_max throughout."""
    df = run.copy()
    df["allocator.tul.limit"] = 20_000.0
    for j in "ABC":
        df[f"plant.jet_thrust.{j}"] = 20_000.0 * (1.0 - np.exp(-df["time"]))
    df["plant.energy.thrust_squared"] = np.cumsum(3 * df["plant.jet_thrust.A"] ** 2) * 0.1
    return df


@pytest.mark.parametrize(
    ("name", "draw", "size"),
    [
        ("fig4", lambda a, b, path: plot_disturbances(a, path, note="seed 1"), (1200, 800)),
        ("fig5", plot_thrusts_side_by_side, (1400, 900)),
        ("fig7", plot_tracks_side_by_side, (1400, 800)),
    ],
)
def test_paper_figures_write_pngs(name, draw, size, without_tul, run, tmp_path):
    out = draw(without_tul, run, tmp_path / "sub" / f"{name}.png")
    assert out == tmp_path / "sub" / f"{name}.png"
    _assert_png(out)
    width, height = _png_size(out)
    assert width >= size[0]
    assert height >= size[1]
    assert width <= 2400  # plausible: a page-wide figure at 120 dpi, not a poster
    assert height <= 1600
    assert plt.get_fignums() == []


@pytest.mark.parametrize(
    ("draw", "drop", "named"),
    [
        (lambda a, b, p: plot_disturbances(a, p), "plant.sea.wind_direction",
         "plot_disturbances needs the column.s. plant.sea.wind_direction"),
        (lambda a, b, p: plot_disturbances(a, p), "plant.sea.drift_force",
         "plant.sea.drift_force"),
        (lambda a, b, p: plot_thrusts_side_by_side(b, a, p), "plant.jet_thrust.C",
         r"plot_thrusts_side_by_side \(with TUL run\) needs the column.s. plant.jet_thrust.C"),
        (plot_tracks_side_by_side, "plant.pose.y",
         r"\(without TUL run\) needs the column.s. plant.pose.y"),
    ],
)  # fmt: skip
def test_paper_figures_name_missing_columns(draw, drop, named, run, tmp_path):
    with pytest.raises(MissingColumnsError, match=named):
        draw(run.drop(columns=[drop]), run, tmp_path / "x.png")
    assert not (tmp_path / "x.png").exists()


def test_write_paper_figures_writes_fig4_to_fig8(without_tul, run, tmp_path):
    runs = {"a": without_tul, "a-tul": run, "b": without_tul, "b-tul": run, "pid": run}
    cases = (("A", "a", "a-tul"), ("B", "b", "b-tul"))
    paths = write_paper_figures(runs, tmp_path, cases, seed=1)
    assert [p.name for p in paths] == [
        "fig4_disturbances.png",
        "fig5_thrusts_case_a.png",
        "fig6_thrusts_case_b.png",
        "fig7_track_case_a.png",
        "fig8_track_case_b.png",
    ]
    for p in paths:
        _assert_png(p)
    assert plt.get_fignums() == []


def test_write_paper_figures_skips_a_figure_without_its_columns(without_tul, run, tmp_path, caplog):
    no_sea = without_tul.drop(columns=list(SEA_COLUMNS))
    runs = {"a": no_sea, "a-tul": run}
    with caplog.at_level(logging.WARNING, logger="orchestrator.study.figures"):
        paths = write_paper_figures(runs, tmp_path, (("A", "a", "a-tul"),))
    assert [p.name for p in paths] == ["fig5_thrusts_case_a.png", "fig6_track_case_a.png"]
    assert "fig4_disturbances.png" in caplog.text
    assert "plant.sea.wind_speed" in caplog.text


def test_same_sea(run: pd.DataFrame) -> None:
    other = run.copy()
    assert same_sea([run, other])
    other["plant.sea.drift_force"] += 1e-9
    assert not same_sea([run, other])
    assert not same_sea([run, run.iloc[:-1]])


# ------------------------------------------------------------------ Table I, extended


def _metrics(base: Metrics, energy: float, entry: float | None, *reasons: str) -> Metrics:
    return dataclasses.replace(
        base,
        energy_thrust_squared_kN2s=energy,
        entry_time=entry,
        weak_positioning=bool(reasons),
        weak_reasons=reasons,
    )


@pytest.fixture
def table_rows(run: pd.DataFrame) -> list[TableOneRow]:
    base = compute_metrics(run)
    return [
        TableOneRow.from_metrics("A", _metrics(base, 1.28e5, 52.2), _metrics(base, 1.04e5, 52.5),
                                 ("paper-a", "paper-a-tul")),
        TableOneRow.from_metrics("B", _metrics(base, 1.2712e5, 64.75, REASON_OSCILLATION),
                                 _metrics(base, 4.5e4, None, REASON_NO_ENTRY, REASON_OSCILLATION),
                                 ("paper-b", "paper-b-tul")),
        TableOneRow.from_metrics("model-based PID", _metrics(base, 2.8e4, 39.9), None,
                                 ("paper-pid",)),
    ]  # fmt: skip


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def test_table_one_extended_rows(table_rows: list[TableOneRow]) -> None:
    lines = format_table_one_extended(table_rows).splitlines()
    assert len(lines) == 5
    assert _cells(lines[0])[-3:] == ["runs", "t_in [s] (without / with TUL)",
                                     "weak positioning (without / with TUL)"]  # fmt: skip
    assert _cells(lines[2]) == ["A", "1.28e+05", "1.04e+05", "−18.75 %", "1.28e+05", "1.04e+05",
                                "−18.75 %", "paper-a / paper-a-tul", "52.20 / 52.50",
                                "no / no"]  # fmt: skip
    assert _cells(lines[3]) == ["B", "1.27e+05", "4.50e+04", "−64.60 %", "1.28e+05", "5.18e+04",
                                "−59.53 %", "paper-b / paper-b-tul", "64.75 / never",
                                "yes (oscillation about the boundary) / yes (no permanent entry; "
                                "oscillation about the boundary)"]  # fmt: skip
    assert _cells(lines[4]) == ["model-based PID", "2.80e+04", "—", "—", "—", "—", "—",
                                "paper-pid", "39.90 / —", "no / —"]  # fmt: skip
    # the paper's layout keeps its eight columns; the PID has no TUL variant there either
    assert _cells(format_table_one(table_rows).splitlines()[4]) == [
        "model-based PID", "2.80e+04", "—", "—", "—", "—", "—", "no / —"]  # fmt: skip


def test_write_table_one_markdown_and_csv(table_rows: list[TableOneRow], tmp_path: Path) -> None:
    paths = write_table_one(tmp_path, table_rows, conditions={"seed": 1, "duration [s]": 107.0},
                            notes=["model-based linear MPC: not run"])  # fmt: skip
    assert [p.name for p in paths] == ["table1.md", "table1.csv"]
    md = paths[0].read_text(encoding="utf-8")
    assert md.startswith("# Table I of the paper, reproduced")
    assert "- seed: 1\n- duration [s]: 107\n" in md
    assert format_table_one_extended(table_rows) in md
    assert "- model-based linear MPC: not run" in md
    with paths[1].open(newline="", encoding="utf-8") as f:
        rows = {row["case"]: row for row in csv.DictReader(f)}
    assert list(rows) == ["A", "B", "model-based PID"]
    a, b, pid = rows["A"], rows["B"], rows["model-based PID"]
    assert float(a["reduction_percent"]) == pytest.approx(-18.75)
    assert float(b["reduction_percent"]) == pytest.approx(100.0 * (4.5e4 - 1.2712e5) / 1.2712e5)
    assert float(b["paper_reduction_percent"]) == pytest.approx(-59.53125)
    assert (a["paper_energy_without_tul_kN2s"], a["paper_energy_with_tul_kN2s"]) == (
        "128000", "104000")  # fmt: skip
    assert (b["entry_time_without_tul_s"], b["entry_time_with_tul_s"]) == ("64.75", "")
    assert (b["weak_without_tul"], b["weak_with_tul"]) == ("true", "true")
    assert b["weak_reasons_with_tul"] == f"{REASON_NO_ENTRY}; {REASON_OSCILLATION}"
    assert (a["scenario_without_tul"], a["scenario_with_tul"]) == ("paper-a", "paper-a-tul")
    assert pid["scenario_without_tul"] == "paper-pid"
    assert float(pid["energy_without_tul_kN2s"]) == 2.8e4
    assert float(pid["entry_time_without_tul_s"]) == 39.9
    for key in (
        "scenario_with_tul",
        "energy_with_tul_kN2s",
        "reduction_percent",
        "paper_energy_without_tul_kN2s",
        "paper_reduction_percent",
        "weak_with_tul",
    ):
        assert pid[key] == "", key  # fmt: skip
    assert (pid["has_tul_variant"], a["has_tul_variant"]) == ("false", "true")
