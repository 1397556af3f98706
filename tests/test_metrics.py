"""The run metrics (``orchestrator.study.metrics``) on synthetic runs with known answers."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from orchestrator.cli import _print_metrics
from orchestrator.study.metrics import (
    REASON_LEFT,
    REASON_NO_ENTRY,
    REASON_OSCILLATION,
    Metrics,
    MissingColumnsError,
    compute_metrics,
    count_crossings,
    count_exits,
    entry_index,
    first_entry_index,
)
from orchestrator.study.report import write_report

DT = 0.05


def _run(
    t: np.ndarray, x: np.ndarray | float, y: np.ndarray | float = 0.0,
    psi: np.ndarray | float = 0.0,
    **extra: np.ndarray | float,
) -> pd.DataFrame:  # fmt: skip
    """A recorded run with the true pose (and any extra columns, by their dotted name)."""
    data = {
        "time": t,
        "plant.pose.x": np.broadcast_to(x, t.shape),
        "plant.pose.y": np.broadcast_to(y, t.shape),
        "plant.pose.psi": np.broadcast_to(psi, t.shape),
    }
    data.update({name: np.broadcast_to(v, t.shape) for name, v in extra.items()})
    return pd.DataFrame(data)


def _time(duration: float, dt: float = DT) -> np.ndarray:
    return np.arange(round(duration / dt) + 1) * dt


def test_straight_approach_entry_time_exact_to_one_sample() -> None:
    """From (−20, 0) along x at constant speed, crossing x = −5 at t = 50.22 s, stopping at 0."""
    t = _time(100.0)
    t_cross = 50.22  # between the samples 50.20 and 50.25
    x = np.minimum(-20.0 + 15.0 / t_cross * t, 0.0)
    m = compute_metrics(_run(t, x))
    assert m.entry_time is not None
    assert t_cross <= m.entry_time < t_cross + DT
    assert m.entry_time == pytest.approx(50.25)
    assert m.crossings == 1
    assert not m.weak_positioning
    assert m.weak_reasons == ()
    assert m.d_init_m == pytest.approx(20.0)
    assert m.final_distance_m == pytest.approx(0.0)
    assert m.max_distance_after_entry_m is not None
    assert m.max_distance_after_entry_m <= 5.0
    assert m.max_distance_after_entry_m == pytest.approx(5.0, abs=0.02)
    assert m.duration_s == pytest.approx(100.0)
    assert m.heading_ok is True
    assert m.max_heading_error_deg_after_entry == pytest.approx(0.0)
    assert m.success


def test_rms_distance_after_entry() -> None:
    """Inside from the start, at 3 m then 4 m (half the samples each): RMS √12.5, max 4."""
    t = _time(10.0, 1.0)[:10]
    m = compute_metrics(_run(t, np.where(t < 5, 3.0, 4.0)))
    assert m.entry_time == 0.0
    assert m.rms_distance_after_entry_m == pytest.approx(math.sqrt(12.5))
    assert m.max_distance_after_entry_m == pytest.approx(4.0)


def test_target_other_than_the_origin() -> None:
    t = _time(10.0, 1.0)
    m = compute_metrics(_run(t, 103.0, y=-46.0), target=(100.0, -50.0, 0.0), radius=5.0)
    assert m.d_init_m == pytest.approx(5.0)
    assert m.entry_time == 0.0  # the boundary counts as inside
    m = compute_metrics(_run(t, 103.0, y=-46.0), target=(100.0, -50.0, 0.0), radius=4.9)
    assert m.entry_time is None


def test_run_that_re_exits_has_no_entry() -> None:
    """In at ≈ 16 s, out again at ≈ 84 s, ends where it started: two crossings, no entry."""
    t = _time(100.0)
    x = -20.0 + 20.0 * np.sin(math.pi * t / 100.0)
    m = compute_metrics(_run(t, x))
    assert m.entry_time is None
    assert m.crossings == 2
    assert m.weak_positioning
    assert m.weak_reasons == (REASON_NO_ENTRY,)
    assert m.heading_ok is None
    assert m.max_heading_error_deg_after_entry is None
    assert m.max_distance_after_entry_m is None
    assert m.rms_distance_after_entry_m is None
    assert m.final_distance_m == pytest.approx(20.0)
    assert not m.success


def test_oscillation_with_four_crossings_ending_inside() -> None:
    """d = 3 + 2.5·sin(2πt/40) on [0, 80]: out twice (d peaks at 5.5 m), in at the end.

    Four crossings: weak by oscillation, but t_in is the last entry (d = 5 on the way down of
    the second peak, t = 60 − 40·asin(0.8)/(2π) ≈ 54.097 s), and d never exceeds
    max(2·d_init, r) = 6 m.
    """
    t = _time(80.0)
    x = 3.0 + 2.5 * np.sin(2.0 * math.pi * t / 40.0)
    m = compute_metrics(_run(t, x))
    assert m.crossings == 4
    assert m.weak_reasons == (REASON_OSCILLATION,)
    t_last_entry = 60.0 - 40.0 * math.asin(0.8) / (2.0 * math.pi)
    assert m.entry_time is not None
    assert t_last_entry <= m.entry_time < t_last_entry + DT


def test_three_crossings_from_outside_is_oscillation() -> None:
    """Enter, leave, enter and stay: > 2 crossings, weak, with t_in the second entry."""
    t = _time(120.0)
    x = np.interp(t, [0.0, 30.0, 50.0, 70.0, 120.0], [-20.0, -2.0, -8.0, 0.0, 0.0])
    m = compute_metrics(_run(t, x))
    assert m.crossings == 3
    assert m.weak_reasons == (REASON_OSCILLATION,)
    t_second_entry = 50.0 + 20.0 * 3.0 / 8.0  # x = −5 on the 50 → 70 s leg
    assert m.entry_time is not None
    assert t_second_entry <= m.entry_time < t_second_entry + DT


def test_leaving_two_d_init() -> None:
    """From 10 m out, drift to 25 m (> 2·d_init = 20 m), then in to stay: weak, with an entry."""
    t = _time(100.0)
    x = np.interp(t, [0.0, 20.0, 80.0, 100.0], [-10.0, -25.0, 0.0, 0.0])
    m = compute_metrics(_run(t, x))
    assert m.weak_reasons == (REASON_LEFT,)
    assert m.entry_time is not None
    assert m.crossings == 1
    # 19 m stays within 2·d_init: not weak
    x = np.interp(t, [0.0, 20.0, 80.0, 100.0], [-10.0, -19.0, 0.0, 0.0])
    assert not compute_metrics(_run(t, x)).weak_positioning


def test_all_three_reasons_at_once() -> None:
    t = _time(100.0)
    x = np.interp(t, [0.0, 10.0, 20.0, 30.0, 40.0, 100.0], [-10.0, 0.0, -10.0, 0.0, -10, -30.0])
    m = compute_metrics(_run(t, x))
    assert m.weak_reasons == (REASON_NO_ENTRY, REASON_OSCILLATION, REASON_LEFT)


def test_start_at_the_centre_is_not_left_two_d_init() -> None:
    """d_init = 0: small motion inside the circle is not "left 2·d_init" (floor r)."""
    t = _time(50.0)
    m = compute_metrics(_run(t, 2.0 * np.sin(t / 5.0)))
    assert m.d_init_m == 0.0
    assert not m.weak_positioning
    assert m.entry_time == 0.0


def test_heading_error_across_pi() -> None:
    """ψ = 179° against ψ_R = −179° is an error of 2°, not 358°."""
    t = _time(10.0)
    m = compute_metrics(_run(t, 0.0, psi=math.radians(179.0)), target=(0, 0, math.radians(-179)))
    assert m.max_heading_error_deg_after_entry == pytest.approx(2.0)
    assert m.heading_ok is True


def test_heading_wrapping_through_pi_and_only_after_entry() -> None:
    """ψ from 175° through ±180° to −175° (wrapped), ψ_R = 180°: max error 5° after entry.

    Before t_in the heading is 90° off: it does not count.
    """
    t = _time(60.0)
    x = np.interp(t, [0.0, 10.0, 60.0], [-20.0, 0.0, 0.0])
    psi = np.radians(np.interp(t, [0.0, 15.0, 60.0], [90.0, 175.0, 185.0]))
    psi = np.angle(np.exp(1j * psi))  # as the plant reports it, in (−π, π]
    m = compute_metrics(_run(t, x, psi=psi), target=(0.0, 0.0, math.pi))
    assert m.entry_time is not None
    assert m.entry_time < 10.0
    assert m.max_heading_error_deg_after_entry is not None
    assert m.max_heading_error_deg_after_entry > 5.0  # at t_in, ψ is still ≈ 150°
    m_after = compute_metrics(_run(t[300:], x[300:], psi=psi[300:]), target=(0.0, 0.0, math.pi))
    assert m_after.max_heading_error_deg_after_entry == pytest.approx(5.0)
    assert m_after.heading_ok is True


def test_heading_beyond_ten_degrees() -> None:
    t = _time(10.0)
    m = compute_metrics(_run(t, 0.0, psi=math.radians(-10.5)))
    assert m.max_heading_error_deg_after_entry == pytest.approx(10.5)
    assert m.heading_ok is False
    assert not m.success
    assert not m.weak_positioning


def test_energies_from_the_last_row_with_units() -> None:
    t = _time(107.0, 0.5)
    ramp = t / t[-1]
    m = compute_metrics(
        _run(t, 0.0, **{
            "plant.energy.thrust_squared": 1.28e11 * ramp,
            "plant.energy.thrust_impulse": 6.42e6 * ramp,
            "plant.energy.propulsion": 3.3e7 * ramp,
        })
    )  # fmt: skip
    assert m.energy_thrust_squared_kN2s == pytest.approx(1.28e5)
    assert m.energy_thrust_impulse_Ns == pytest.approx(6.42e6)
    assert m.energy_propulsion_J == pytest.approx(3.3e7)


def test_energies_absent_are_none(caplog: pytest.LogCaptureFixture) -> None:
    m = compute_metrics(_run(_time(1.0), 0.0, **{"plant.energy.thrust_squared": 4e6}))
    assert m.energy_thrust_squared_kN2s == pytest.approx(4.0)
    assert m.energy_thrust_impulse_Ns is None
    assert m.energy_propulsion_J is None
    assert "plant.energy.thrust_impulse" in caplog.text


def test_time_at_limit_without_tul_column() -> None:
    """No TUL column: the limit is J_max. 19.5 kN is within 5 % of 20 kN, 18 kN is not."""
    t = _time(10.0, 1.0)[:10]
    a = np.where(t < 5, 20_000.0, 0.0)  # half the samples at J_max
    b = np.full(t.shape, 19_500.0)  # within 5 %: at the limit (approaching it)
    c = np.where(t < 2, 20_000.0, 18_000.0)  # 10 % below for 8 samples
    df = _run(t, 0.0, **{"plant.jet_thrust.A": a, "plant.jet_thrust.B": b,
                          "plant.jet_thrust.C": c})  # fmt: skip
    m = compute_metrics(df)
    assert m.time_at_limit == pytest.approx({"A": 0.5, "B": 1.0, "C": 0.2})
    assert m.time_command_at_limit == {}
    tight = compute_metrics(df, at_limit_rtol=0.001)
    assert tight.time_at_limit == pytest.approx({"A": 0.5, "B": 0.0, "C": 0.2})
    # the plant's J_max is a parameter: with 25 kN nothing is at the limit
    assert compute_metrics(df, thrust_max=25_000.0).time_at_limit == pytest.approx(
        {"A": 0.0, "B": 0.0, "C": 0.0}
    )


def test_time_at_limit_with_tul_column() -> None:
    """TUL limit 10 kN: 10 kN and 12 kN (lagging above a falling limit) are at it, 9 kN not."""
    t = _time(10.0, 1.0)[:10]
    limit = np.full(t.shape, 10_000.0)
    a = np.full(t.shape, 10_000.0)
    b = np.where(t < 5, 12_000.0, 9_000.0)
    df = _run(t, 0.0, **{
        "allocator.tul.limit": limit,
        "plant.jet_thrust.A": a,
        "plant.jet_thrust.B": b,
        "allocator.jet_thrust_cmd.A": limit,  # clipped
        "allocator.jet_thrust_cmd.B": np.where(t < 3, 10_000.0, 9_990.0),  # clipped 3 of 10
    })  # fmt: skip
    m = compute_metrics(df)
    assert m.time_at_limit == pytest.approx({"A": 1.0, "B": 0.5})  # jet C not recorded
    assert m.time_command_at_limit == pytest.approx({"A": 1.0, "B": 0.3})
    # without the TUL column, 10 kN is half of J_max: never at the limit
    assert compute_metrics(df.drop(columns="allocator.tul.limit")).time_at_limit == (
        pytest.approx({"A": 0.0, "B": 0.0})
    )


def test_failed_jet_is_not_at_its_limit() -> None:
    t = _time(10.0, 1.0)[:10]
    df = _run(t, 0.0, **{"plant.jet_thrust.A": 0.0, "allocator.tul.limit": 8_000.0})
    assert compute_metrics(df).time_at_limit == {"A": 0.0}


def test_missing_required_columns_are_named() -> None:
    df = pd.DataFrame({"time": [0.0, 1.0], "plant.pose.x": [0.0, 0.0]})
    with pytest.raises(ValueError, match=r"plant\.pose\.y, plant\.pose\.psi") as info:
        compute_metrics(df)
    assert isinstance(info.value, MissingColumnsError)
    assert info.value.missing == ("plant.pose.y", "plant.pose.psi")
    with pytest.raises(ValueError, match="time"):
        compute_metrics(df.drop(columns="time").assign(**{"plant.pose.y": 0.0,
                                                          "plant.pose.psi": 0.0}))  # fmt: skip


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda df: df.iloc[:0], "at least one"),
        (lambda df: df.assign(time=df["time"][::-1].to_numpy()), "strictly increasing"),
        (lambda df: df.assign(**{"plant.pose.x": np.nan}), "non-finite"),
    ],
)
def test_bad_runs_are_refused(mutate, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        compute_metrics(mutate(_run(_time(1.0), 0.0)))


@pytest.mark.parametrize(
    "kwargs", [{"radius": 0.0}, {"thrust_max": -1.0}, {"radius": math.inf}, {"at_limit_rtol": 1}]
)
def test_bad_arguments_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        compute_metrics(_run(_time(1.0), 0.0), **kwargs)


def test_as_dict_is_json_serialisable() -> None:
    t = _time(100.0)
    m = compute_metrics(_run(t, -20.0 + 20.0 * np.sin(math.pi * t / 100.0),
                             **{"plant.jet_thrust.A": 20_000.0}))  # fmt: skip
    d = json.loads(json.dumps(m.as_dict()))
    assert d["entry_time"] is None
    assert d["energy_thrust_squared_kN2s"] is None
    assert d["weak_reasons"] == [REASON_NO_ENTRY]
    assert d["time_at_limit"] == {"A": 1.0}
    assert d["success"] is False
    assert set(Metrics.__dataclass_fields__) <= set(d)


@given(st.lists(st.booleans(), min_size=1, max_size=60))
def test_entry_index_is_the_start_of_the_final_inside_run(inside: list[bool]) -> None:
    flags = np.array(inside)
    k = entry_index(flags)
    if not flags[-1]:
        assert k is None
        return
    assert k is not None
    assert flags[k:].all()
    assert k == 0 or not flags[k - 1]
    changes = sum(a != b for a, b in itertools.pairwise(inside))
    assert count_crossings(flags) == changes


def test_window_sees_only_its_samples_and_wraps_the_heading() -> None:
    """Inside at 1 m until 200 s, a 6 m excursion at 300 s, the heading 179° against −179°."""
    t = _time(400.0)
    x = np.where(np.abs(t - 300.0) < 1.0, 6.0, 1.0)
    psi = np.where(t >= 100.0, math.radians(-179.0), 0.0)
    m = compute_metrics(
        _run(t, x, psi=psi),
        target=(0.0, 0.0, math.radians(179.0)),
        windows=[("before", 100.0, 200.0), ("excursion", 250.0, 400.0)],
    )
    before, excursion = m.windows
    assert before.samples == 2001
    assert before.max_distance_m == pytest.approx(1.0)
    assert before.rms_distance_m == pytest.approx(1.0)
    assert before.max_heading_error_deg == pytest.approx(2.0)
    assert before.held
    assert excursion.max_distance_m == pytest.approx(6.0)
    assert not excursion.inside
    assert excursion.heading_ok
    assert not excursion.held
    record = json.loads(json.dumps(m.as_dict()))
    assert [w["held"] for w in record["windows"]] == [True, False]


def test_a_window_without_samples_is_an_error() -> None:
    with pytest.raises(ValueError, match=r"window 'late' .* holds no recorded sample"):
        compute_metrics(_run(_time(10.0), 0.0), windows=[("late", 20.0, 30.0)])


def test_first_entry_overshoot_out_and_back() -> None:
    """In at 30 s, out to 8 m at 50 s, back in at ≈ 57.5 s to stay (case B's overshoot).

    Beside t_in (the second entry), the first entry, the one exit after it and the overshoot's
    peak.
    """
    t = _time(120.0)
    x = np.interp(t, [0.0, 30.0, 50.0, 70.0, 120.0], [-20.0, 0.0, 8.0, 0.0, 0.0])
    m = compute_metrics(_run(t, x))
    t_first = 30.0 - 30.0 * 5.0 / 20.0  # x = −5 on the 0 → 30 s leg: 22.5 s
    assert m.first_entry_time is not None
    assert t_first <= m.first_entry_time < t_first + DT
    assert m.exits_after_first_entry == 1
    assert m.peak_distance_after_first_entry_m == pytest.approx(8.0)
    assert m.crossings == 3
    assert m.entry_time is not None
    t_back = 50.0 + 20.0 * 3.0 / 8.0  # x = 5 on the 50 → 70 s leg
    assert t_back <= m.entry_time < t_back + DT
    assert m.first_entry_time < m.entry_time


def test_enter_once_and_stay() -> None:
    """No exit: the first entry is t_in, and the peak after it is within the radius."""
    t = _time(60.0)
    x = np.interp(t, [0.0, 30.0, 60.0], [-20.0, -1.0, 0.0])
    m = compute_metrics(_run(t, x))
    assert m.first_entry_time == m.entry_time
    assert m.exits_after_first_entry == 0
    assert m.peak_distance_after_first_entry_m is not None
    assert m.peak_distance_after_first_entry_m <= 5.0


def test_never_inside_has_no_first_entry() -> None:
    t = _time(50.0)
    m = compute_metrics(_run(t, np.interp(t, [0.0, 50.0], [-20.0, -6.0])))
    assert m.first_entry_time is None
    assert m.exits_after_first_entry == 0
    assert m.peak_distance_after_first_entry_m is None
    assert m.entry_time is None
    record = json.loads(json.dumps(m.as_dict()))
    assert record["first_entry_time"] is None
    assert record["exits_after_first_entry"] == 0
    assert record["peak_distance_after_first_entry_m"] is None


def test_start_inside_leave_and_come_back() -> None:
    """Inside at t0 (4 m), out to 7 m and back twice: first entry t0, two exits, peak 7 m."""
    t = _time(100.0)
    x = np.interp(t, [0.0, 20.0, 40.0, 60.0, 80.0, 100.0], [4.0, 7.0, 0.0, 7.0, 0.0, 0.0])
    m = compute_metrics(_run(t, x))
    assert m.first_entry_time == 0.0
    assert m.exits_after_first_entry == 2
    assert m.crossings == 4
    assert m.peak_distance_after_first_entry_m == pytest.approx(7.0)
    assert m.entry_time is not None
    assert m.entry_time > 60.0


def test_start_inside_and_stay() -> None:
    t = _time(10.0, 1.0)
    m = compute_metrics(_run(t, np.linspace(3.0, 1.0, t.size)))
    assert m.first_entry_time == 0.0
    assert m.exits_after_first_entry == 0
    assert m.peak_distance_after_first_entry_m == pytest.approx(3.0)


def test_a_run_that_ends_outside_after_an_entry() -> None:
    """In, then out for good: a first entry and one exit, but no t_in."""
    t = _time(100.0)
    x = -20.0 + 20.0 * np.sin(math.pi * t / 100.0)
    m = compute_metrics(_run(t, x))
    assert m.entry_time is None
    assert m.first_entry_time is not None
    assert m.exits_after_first_entry == 1
    assert m.peak_distance_after_first_entry_m == pytest.approx(20.0)


@given(st.lists(st.booleans(), min_size=1, max_size=60))
def test_exits_after_the_first_entry_match_the_crossings(inside: list[bool]) -> None:
    """From outside, every entry but the first follows an exit: exits = crossings // 2."""
    flags = np.array(inside)
    k = first_entry_index(flags)
    if not flags.any():
        assert k is None
        return
    assert k is not None
    assert flags[k]
    assert not flags[:k].any()
    exits = count_exits(flags[k:])
    assert exits == count_exits(flags)
    if not flags[0]:
        assert exits == count_crossings(flags) // 2


def test_first_entry_metrics_in_the_report_and_the_run_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """report.md's metric rows and `vereniki-cosim run`'s summary line carry the three."""
    t = _time(120.0)
    x = np.interp(t, [0.0, 30.0, 50.0, 70.0, 120.0], [-20.0, 0.0, 8.0, 0.0, 0.0])
    m = compute_metrics(_run(t, x))
    text = write_report(tmp_path, title="overshoot", summary={}, metrics=m, plots=[]).read_text()
    assert f"| first entry time (first sample inside) | {m.first_entry_time:.2f} | s |" in text
    assert "| exits of the circle after the first entry | 1 |  |" in text
    assert "| peak distance after the first entry | 8.000 | m |" in text
    _print_metrics(SimpleNamespace(metrics=m, run_dir=tmp_path, wall_time=1.0))
    line = capsys.readouterr().out
    assert f"first entry {m.first_entry_time:.1f} s, 1 exit after it, peak 8.0 m after it" in line
    never = compute_metrics(_run(t, -20.0))
    _print_metrics(SimpleNamespace(metrics=never, run_dir=tmp_path, wall_time=1.0))
    assert "| first entry never |" in capsys.readouterr().out
    text = write_report(tmp_path, title="never", summary={}, metrics=never, plots=[]).read_text()
    assert "| first entry time (first sample inside) | n/a | s |" in text
