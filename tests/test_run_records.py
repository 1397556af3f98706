"""A run's record tells the truth: the seed it ran, what ran it, when (with its time zone)."""

from __future__ import annotations

import datetime
import json
from pathlib import Path

import pytest

from .conftest import ROOT, run_cli


@pytest.mark.fmu
@pytest.mark.parametrize("how", [["--seed", "2"], ["--set", "plant.seed=2"]])
def test_the_seed_recorded_is_the_seed_run(how: list[str], fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ("-q", "run", "paper-a", "--duration", "1", "--no-plots", "--out", str(out), *how)
    proc = run_cli(fmu_dir, *args)
    assert proc.returncode == 0, proc.stderr[-2000:]
    record = json.loads((out / "run.json").read_text())
    assert record["seed"] == 2
    assert record["start_values"]["plant"]["seed"] == 2
    assert "| seed | 2 |" in (out / "report.md").read_text()
    started = datetime.datetime.fromisoformat(record["started"])
    assert started.tzinfo is not None
    software = record["software"]
    assert software["package"] == "vereniki-cosim"
    assert software["version"]
    if (ROOT / ".git").exists():
        assert len(software["git_commit"].removesuffix("+dirty")) == 40


@pytest.mark.fmu
def test_another_seed_is_another_sea(fmu_dir: Path, tmp_path: Path) -> None:
    """The seed reaches the plant: seeds 1 and 2 give other signals."""
    signals = []
    for seed in ("1", "2"):
        out = tmp_path / seed
        args = ("-q", "run", "paper-a", "--duration", "2", "--no-plots", "--out", str(out))
        proc = run_cli(fmu_dir, *args, "--seed", seed)
        assert proc.returncode == 0, proc.stderr[-2000:]
        signals.append((out / "signals.csv").read_text())
    assert signals[0] != signals[1]


@pytest.mark.fmu
def test_a_run_folder_is_never_mixed_with_another_run(fmu_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ("-q", "run", "paper-a", "--duration", "1", "--no-plots", "--out", str(out))
    assert run_cli(fmu_dir, *args).returncode == 0
    (out / "notes.txt").write_text("from the first run")
    again = run_cli(fmu_dir, *args)
    assert again.returncode == 2
    assert "holds files already" in again.stderr
    assert "--force" in again.stderr
    assert "Traceback" not in again.stderr
    forced = run_cli(fmu_dir, *args, "--force")
    assert forced.returncode == 0, forced.stderr[-2000:]
    assert not (out / "notes.txt").exists()  # the old run's files are gone
    assert (out / "run.json").is_file()

    other = tmp_path / "mine"
    other.mkdir()
    (other / "thesis.tex").write_text("keep me")
    refused = run_cli(fmu_dir, *args[:-1], str(other), "--force")
    assert refused.returncode == 2
    assert "not a run folder" in refused.stderr
    assert (other / "thesis.tex").read_text() == "keep me"


@pytest.mark.fmu
def test_every_recorded_column_has_its_unit_beside_it(fmu_dir: Path, tmp_path: Path) -> None:
    import pandas as pd  # noqa: PLC0415

    out = tmp_path / "run"
    args = ("-q", "run", "paper-a", "--duration", "1", "--no-plots", "--out", str(out))
    assert run_cli(fmu_dir, *args).returncode == 0
    signals = pd.read_csv(out / "signals.csv")
    units = pd.read_csv(out / "signals.units.csv", index_col="column", keep_default_na=False)
    assert list(units.index) == list(signals.columns)
    assert units.loc["time", "unit"] == "s"
    assert units.loc["plant.pose.x", "unit"] == "m"
    assert units.loc["plant.pose.psi", "unit"] == "rad"
    assert units.loc["plant.pose.x", "description"]
