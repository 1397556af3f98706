"""``vereniki-cosim compare``: its list of comparison controllers, and the whole command end to
end (six runs of 107 s take ≈ 15 s here: the paper's four, the PID, through the command line)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from orchestrator import cli

from .conftest import run_cli

FIGURES = (
    "fig4_disturbances.png",
    "fig5_thrusts_case_a.png",
    "fig6_thrusts_case_b.png",
    "fig7_track_case_a.png",
    "fig8_track_case_b.png",
)


def test_a_comparison_controller_without_its_scenario_is_noted_not_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(
        cli, "COMPARISON_CONTROLLERS", (("model-based linear MPC", "paper-mpc-not-built"),)
    )
    loaded, notes = cli._comparison_controllers()
    assert loaded == []
    assert notes == [
        "model-based linear MPC: not run, there is no built-in scenario 'paper-mpc-not-built'"
    ]


def test_every_comparison_controller_is_a_builtin_scenario() -> None:
    names = [name for _, name in cli.COMPARISON_CONTROLLERS]
    assert "paper-pid" in names
    assert set(names) <= set(cli.builtin_scenarios())


@pytest.mark.slow
@pytest.mark.fmu
def test_compare_writes_every_file(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "compare"
    proc = run_cli(fmu_dir, "-q", "compare", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-4000:]
    runs = [name for _, *names in cli.PAPER_CASES for name in names]
    runs += [name for _, name in cli.COMPARISON_CONTROLLERS]
    for name in runs:
        for file in ("signals.csv", "run.json", "report.md", "plots/track.png"):
            assert (out / name / file).is_file(), f"{name}/{file}"
    for name in FIGURES:
        data = (out / name).read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n"), name
        assert len(data) > 50_000, name  # full figures, not blank pages
    # what it printed: the extended Table I, then the files it wrote
    assert "| case | without TUL [kN²·s] | with TUL [kN²·s] | reduction |" in proc.stdout
    assert "| model-based PID |" in proc.stdout
    for name in (*FIGURES, "table1.md", "table1.csv"):
        assert str(out / name) in proc.stdout, name
    md = (out / "table1.md").read_text(encoding="utf-8")
    assert md.startswith("# Table I of the paper, reproduced")
    table = [line for line in proc.stdout.splitlines() if line.startswith("|")]
    assert "\n".join(table) in md
    # the CSV holds each run's own metrics (run.json), unrounded
    with (out / "table1.csv").open(newline="", encoding="utf-8") as f:
        rows = {row["case"]: row for row in csv.DictReader(f)}
    assert list(rows) == ["A", "B", *(label for label, _ in cli.COMPARISON_CONTROLLERS)]
    for case, plain, tul in cli.PAPER_CASES:
        for side, name in (("without_tul", plain), ("with_tul", tul)):
            metrics = json.loads((out / name / "run.json").read_text())["metrics"]
            energy = float(rows[case][f"energy_{side}_kN2s"])
            assert energy == pytest.approx(metrics["energy_thrust_squared_kN2s"], rel=1e-11)
            assert rows[case][f"weak_{side}"] == str(metrics["weak_positioning"]).lower()
    pid = rows["model-based PID"]
    assert pid["energy_with_tul_kN2s"] == ""
    assert pid["has_tul_variant"] == "false"
