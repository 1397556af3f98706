"""The figures ``vereniki-cosim osp`` prints for a vessel and its reference, on signals whose
answers are known by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from orchestrator.study.track_metrics import track_metrics

TRACK, REFERENCE = ("ship.n", "ship.e"), ("ref.n", "ref.e")


def _signals(n: int = 101, duration: float = 10.0) -> pd.DataFrame:
    t = np.linspace(0.0, duration, n)
    return pd.DataFrame(
        {
            "time": t,
            "ship.n": 3.0 * (t >= 5.0),  # 0 m off, then 5 m (3 north, 4 east) from t = 5 s
            "ship.e": 4.0 * (t >= 5.0),
            "ref.n": np.zeros(n),
            "ref.e": np.zeros(n),
            "ship.psi": np.full(n, math.pi - 0.1),  # across the ±π seam from the reference
            "ref.psi": np.full(n, -math.pi + 0.1),
            "f1": np.full(n, 2000.0),
            "f2": np.full(n, -1000.0),
        }
    )


def test_distance_heading_and_energy_are_the_hand_worked_ones() -> None:
    s = _signals()
    m = track_metrics(s, TRACK, REFERENCE, ("ship.psi", "ref.psi"), ("f1", "f2"), settle=5.0)
    assert m.max_distance == pytest.approx(5.0)
    assert m.rms_distance == pytest.approx(5.0 * math.sqrt(51 / 101))  # 51 of 101 rows at 5 m
    assert m.max_distance_settled == pytest.approx(5.0)
    assert m.max_heading_error == pytest.approx(0.2, rel=1e-9)  # wrapped, not 2π − 0.2
    assert m.thrust_energy == pytest.approx((2000.0**2 + 1000.0**2) * 10.0, rel=1e-12)
    text = "\n".join(m.lines())
    assert "max 5.00 m" in text
    assert "heading error: max 11.5 deg" in text
    assert m.as_dict()["max_heading_error_deg"] == pytest.approx(math.degrees(0.2))


def test_without_heading_or_loads_those_figures_are_absent() -> None:
    m = track_metrics(_signals(), TRACK, REFERENCE)
    assert (m.max_heading_error, m.thrust_energy, m.max_distance_settled) == (None, None, None)
    assert len(m.lines()) == 1


def test_a_missing_column_is_named() -> None:
    with pytest.raises(KeyError, match=r"no recorded column ref\.psix, f3"):
        track_metrics(_signals(), TRACK, REFERENCE, ("ship.psi", "ref.psix"), ("f3",))
