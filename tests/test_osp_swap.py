"""The suite's BacksteppingController in place of OSP's DP controller in OSP's dp-ship demo
(``examples/osp-dp-ship/``), run by libcosim through ``vereniki-cosim osp``: the unchanged FMU
holds the 2 365 t vessel at its reference.

OSP's FMUs live outside the project (``../shared/thirdparty/osp-dp-ship``, never copied into
the repository); without them the test is skipped, saying so. OSOM runs at a real-time factor
of about 6–12 here: the run is kept to 300 s.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from .conftest import ROOT, run_cli

CASE = Path(os.environ.get("OSP_DP_SHIP", ROOT.parent / "shared" / "thirdparty" / "osp-dp-ship"))
"""OSP's dp-ship demo (its FMUs and files): ``$OSP_DP_SHIP``, or beside the repository."""
EXAMPLE = ROOT / "examples" / "osp-dp-ship"
pytestmark = [
    pytest.mark.fmu,
    pytest.mark.slow,
    pytest.mark.skipif(
        not (CASE / "OSOM.fmu").is_file(),
        reason=f"OSP's dp-ship demo is not at {CASE} (get OSP's demo-cases)",
    ),
]


def _folder(tmp_path: Path, fmu_dir: Path, system: str) -> Path:
    """The example's system file beside links to OSP's FMUs and a copy of ours."""
    work = tmp_path / "case"
    work.mkdir()
    for item in CASE.iterdir():
        if item.suffix == ".fmu" or item.name.endswith("_OspModelDescription.xml"):
            os.symlink(item, work / item.name)
    for name in ("BacksteppingController.fmu", "BacksteppingController_OspModelDescription.xml"):
        shutil.copy2(fmu_dir / name, work / name)
    shutil.copy2(EXAMPLE / system, work / system)
    return work / system


def test_our_controller_holds_osp_vessel_within_1_m(fmu_dir: Path, tmp_path: Path) -> None:
    """Measured (the example's vessel model and gains): 0.22 m at most from 200 s to 300 s, the
    heading within 0.01°; in the first 200 s the vessel drifts up to 1.8 m off while the EKF's
    bias estimate builds up."""
    system = _folder(tmp_path, fmu_dir, "OspSystemStructure.xml")
    proc = run_cli(fmu_dir, "osp", str(system), "--duration", "300", "--out",
                   str(tmp_path / "run"), timeout=900)  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    signals = pd.read_csv(tmp_path / "run" / "signals.csv")
    settled = signals[signals["time"] >= 200.0]
    gap = np.hypot(
        settled["Ship.q[1]"] - settled["Reference Generator.x_ref"],
        settled["Ship.q[2]"] - settled["Reference Generator.y_ref"],
    )
    assert len(settled) > 2000
    assert gap.max() < 1.0, gap.max()
    heading = np.abs(settled["Ship.q[3]"] - settled["Reference Generator.psi_ref"])
    assert heading.max() < np.radians(5.0)
