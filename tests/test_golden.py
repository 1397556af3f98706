"""Speed work must not move results (issue #9: no change beyond 1e-12): the closed loop over
the numerics, on two built-in scenarios, against values computed before the performance work
(``tests/data/closed_loop_golden.json``, its ``about`` says how)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fmus.numerics.closed_loop import simulate_values
from orchestrator.engine.scenario import load_scenario
from orchestrator.study.run import start_values

GOLDEN = json.loads((Path(__file__).parent / "data" / "closed_loop_golden.json").read_text())


@pytest.fixture(autouse=True)
def _built(fmu_dir: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)


@pytest.mark.fmu
@pytest.mark.parametrize("name", sorted(GOLDEN["scenarios"]))
def test_closed_loop_is_unchanged_within_1e_12(name: str) -> None:
    golden = GOLDEN["scenarios"][name]
    scenario = load_scenario(name, overrides={"duration": golden["duration"]})
    result = simulate_values(
        start_values(scenario), golden["duration"], scenario.step, scenario.target
    )
    rows = golden["rows"]
    for field in ("pose", "velocity", "thrust", "energy", "tau_cmd"):
        expected = np.array(golden[field])
        got = getattr(result, field)[rows]
        scale = np.maximum(np.abs(expected).max(axis=0), 1.0)  # per column
        assert np.max(np.abs(got - expected) / scale) <= 1e-12, field
