"""``vereniki-cosim osp``: another vendor's OSP case (OSP's dp-ship demo, five FMI 1.0 FMUs) run
unchanged in libcosim, its scenario applied, recorded and plotted.

The case lives outside the project (``../shared/thirdparty/osp-dp-ship``, MIT, never copied into
the repository); without it these tests are skipped, saying so.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from .conftest import ROOT, run_cli

CASE = Path(os.environ.get("OSP_DP_SHIP", ROOT.parent / "shared" / "thirdparty" / "osp-dp-ship"))
"""OSP's dp-ship demo (its FMUs and files): ``$OSP_DP_SHIP``, or beside the repository."""
SYSTEM = CASE / "OspSystemStructure.xml"
pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not SYSTEM.is_file(), reason=f"OSP's dp-ship demo is not at {CASE} (get OSP's demo-cases)"
    ),
]


def _osp(tmp_path: Path, *args: str) -> tuple[int, str, str]:
    proc = run_cli(tmp_path, "osp", *args, timeout=300)
    return proc.returncode, proc.stdout, proc.stderr


def test_a_case_runs_in_libcosim_with_its_scenario(tmp_path: Path) -> None:
    before = hashlib.sha256(SYSTEM.read_bytes()).hexdigest()
    scenario = tmp_path / "step.json"
    scenario.write_text(
        json.dumps(
            {
                "description": "a 2 m step north at 5 s",
                "defaults": {"model": "Reference Generator", "action": "override"},
                "events": [
                    {"time": 5, "variable": "x_wp", "value": 2.0},
                    {"time": 5, "variable": "x_tp", "value": 20.0},
                ],
                "end": 30,
            }
        )
    )
    code, out, err = _osp(tmp_path, str(SYSTEM), "--scenario", str(scenario), "--out",
                          str(tmp_path / "run"))  # fmt: skip
    assert code == 0, err
    assert "ran a copy with <Algorithm>fixedStep</Algorithm>" in out
    assert hashlib.sha256(SYSTEM.read_bytes()).hexdigest() == before  # the case is untouched
    signals = pd.read_csv(tmp_path / "run" / "signals.csv")
    assert len(signals) == round(30 / 0.04) + 1
    assert signals["time"].iloc[-1] == pytest.approx(30.0)
    x_ref = signals["Reference Generator.x_ref"]
    assert x_ref.iloc[0] == 0.0
    assert x_ref[signals["time"] < 5.0].abs().max() == 0.0  # the scenario acts at 5 s
    assert x_ref.iloc[-1] > 0.2  # the generator ramps toward 2 m (0.44 m at 30 s measured)
    assert {"Ship.q[1]", "Ship.q[2]", "Thrust Allocation.Fxg"} <= set(signals.columns)
    assert (tmp_path / "run" / "track.png").stat().st_size > 10_000
    # the figures, printed and in summary.json, are those of the recorded signals
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    gap = np.hypot(signals["Ship.q[1]"] - x_ref,
                   signals["Ship.q[2]"] - signals["Reference Generator.y_ref"])  # fmt: skip
    assert summary["max_distance"] == pytest.approx(gap.max(), rel=1e-12)
    assert summary["loads"] == [f"Thrust Allocation.F{i}c" for i in (1, 2, 3)]
    assert summary["thrust_energy"] > 0.0
    assert f"distance to the reference: max {gap.max():.2f} m" in out
    assert "heading error: max" in out


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (["--duration", "1", "--record", "Ship.q[9]"], 1, "cannot record Ship.q[9]: Ship has no "
         "variable q[9]"),
        (["--duration", "1", "--record", "Hull.x"], 1, "cannot record Hull.x: no simulator "
         "(simulators: "),
        ([], 1, 'give a duration > 0 (--duration), or a scenario with an "end"'),
        (["--duration", "1", "--engine", "ecos"], 2, "--engine"),
        (["--duration", "1", "--track", "Ship.q[1]"], 2, "--track"),
    ],
)  # fmt: skip
def test_mistakes_are_one_clear_message(
    args: list[str], code: int, message: str, tmp_path: Path
) -> None:
    got, _, err = _osp(tmp_path, str(SYSTEM), "--out", str(tmp_path / "run"), *args)
    assert got == code, err
    assert message in err
    assert "Traceback" not in err


def test_a_faulty_scenario_names_its_bad_events(tmp_path: Path) -> None:
    """OSP's own ``faulty.json`` ("contains a couple of errors"): libcosim only refuses it."""
    code, _, err = _osp(
        tmp_path, str(SYSTEM), "--scenario", str(CASE / "scenarios" / "faulty.json")
    )
    assert code == 1
    assert "faulty.json: event 8 (t = 210 s): Reference Generator has no variable 'hello'" in err
    assert "Traceback" not in err


def test_a_missing_fmu_is_named(tmp_path: Path) -> None:
    """The example's system file without the FMUs beside it (a user who skipped a step)."""
    system = tmp_path / "OspSystemStructure.xml"
    system.write_text((ROOT / "examples" / "osp-dp-ship" / "OspSystemStructure.xml").read_text())
    code, _, err = _osp(tmp_path, str(system), "--duration", "1")
    assert code == 1
    assert "simulator DP Controller: BacksteppingController.fmu not found beside" in err
    assert "simulator Ship: OSOM.fmu not found beside" in err
    assert "Traceback" not in err


def test_a_missing_system_file_is_named(tmp_path: Path) -> None:
    code, _, err = _osp(tmp_path, str(tmp_path / "nowhere.xml"), "--duration", "1")
    assert code == 1
    assert "nowhere.xml: no such system file" in err
