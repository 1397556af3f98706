"""The ModelStructure each FMU declares is what its FMI calls show (``tests/structure_probe.py``).

For every FMU, at a few operating points chosen so that thresholds and switches are crossed:

- between steps, setting an input changes no output before ``doStep``: every ``Outputs``
  Unknown declares ``dependencies=""`` and no output moved;
- in initialization mode, every known (input or parameter) whose perturbation moves an initial
  output is among that output's declared ``InitialUnknowns`` dependencies (a missing one would
  hide a loop from OMSimulator or a container);
- and the declaration claims no more than is shown: each group's declared knowns were seen to
  move one of its outputs at some operating point, but for the few listed in :data:`UNSHOWN`,
  with the reason the probe cannot show them.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import pytest
from fmpy import read_model_description

pytestmark = pytest.mark.fmu

PROBE = Path(__file__).resolve().parent / "structure_probe.py"

_CONTROLLER_INPUTS = {
    "pose_meas.x": 5.0, "pose_meas.y": -3.0, "pose_meas.psi": 0.2,
    "velocity_meas.u": 0.1, "velocity_meas.v": -0.05, "velocity_meas.r": 0.01,
    "tau_c.Fx": 100.0, "tau_c.Fy": -200.0, "tau_c.Nz": 50.0,
    "reference.x": 1.0, "reference.y": 2.0, "reference.psi": -0.1,
    "reference.u": 0.02, "reference.v": 0.03, "reference.r": 0.004,
}  # fmt: skip
_ALLOCATOR_INPUTS = {
    "tau_cmd.Fx": 3000.0, "tau_cmd.Fy": -2000.0, "tau_cmd.Nz": 1500.0,
    "pose_meas.x": 5.0, "pose_meas.y": -3.0, "reference.x": 1.0, "reference.y": 2.0,
    "jet_angle.A": 0.3, "jet_angle.B": 1.2, "jet_angle.C": -2.0,
}  # fmt: skip
_OBSERVED = {"observer": 1, "mass_error": 0.1}
_EARTH = {"force_frame": 1, "velocity_frame": 1}  # loads and rates in {I}

POINTS: dict[str, list[tuple[dict[str, Any], dict[str, Any]]]] = {
    "VerenikiPlant": [
        ({}, {}),
        (
            {
                "jet_thrust0.A": 3000.0,
                "jet_thrust0.B": 2000.0,
                "jet_thrust0.C": 1000.0,
                "jet_angle0.A": 0.3,
                "jet_angle0.B": 1.2,
                "jet_angle0.C": -2.0,
                "jet_fail_time.A": 0.0,
                "jet_fail_time.B": 0.0,
                "jet_fail_time.C": 0.0,
                "sea_state.enabled": True,
                "gnss_dropout.start": 0.0,
                "gnss_dropout.duration": 10.0,
                "waves.first_order": True,
            },
            {},
        ),
        ({"gnss_dropout.start": -1.0, "gnss_dropout.duration": 1.0}, {}),
    ],
    "BacksteppingController": [
        ({}, _CONTROLLER_INPUTS),
        ({"variant": 2, **_OBSERVED}, _CONTROLLER_INPUTS),
        (_EARTH, _CONTROLLER_INPUTS),
    ],
    "ModelBasedPidController": [
        ({}, _CONTROLLER_INPUTS),
        (_OBSERVED, _CONTROLLER_INPUTS),
        (_EARTH, _CONTROLLER_INPUTS),
    ],
    "ModelBasedMpcController": [
        ({}, _CONTROLLER_INPUTS),
        (_OBSERVED, _CONTROLLER_INPUTS),
        (_EARTH, _CONTROLLER_INPUTS),
    ],
    "ThrustAllocator": [
        ({}, _ALLOCATOR_INPUTS),
        ({"tul.enabled": True, "tul.d_init": 20.0, "tul.a": 2.0}, _ALLOCATOR_INPUTS),
        (  # inside the target circle: p is set by its radius
            {"tul.enabled": True, "tul.d_init": 20.0, "tul.a": 2.0},
            {**_ALLOCATOR_INPUTS, "reference.x": 4.0, "reference.y": -2.0},
        ),
        (  # every jet below min_thrust_for_angle: each keeps its actual angle
            {"parasitic_reduction": True},
            {**_ALLOCATOR_INPUTS, "tau_cmd.Fx": 30.0, "tau_cmd.Fy": 0.0, "tau_cmd.Nz": 0.0},
        ),
        (  # every jet within 0.3 rad of its command: parasitic_reduction scales each thrust
            {"parasitic_reduction": True},
            {**_ALLOCATOR_INPUTS, "jet_angle.A": 0.8, "jet_angle.B": 1.2, "jet_angle.C": 0.7},
        ),
        ({"saturation": 1}, {**_ALLOCATOR_INPUTS, "tau_cmd.Fx": 9e4, "tau_cmd.Nz": 1e5}),
    ],
}

UNSHOWN: dict[str, dict[str, str]] = {
    "ThrustAllocator": {
        "min_thrust_for_angle": "a threshold: a few per cent move no jet across it",
    },
    "ModelBasedMpcController": {
        "mpc.eps_abs": "the QP's tolerances: the solver converges well inside them at t0",
        "mpc.eps_rel": "the QP's tolerances: the solver converges well inside them at t0",
        "mpc.max_iter": "the first QP converges in fewer iterations than the limit",
        "mpc/*": "the solver's record (a status, a count, a wall time) is an outcome of the "
        "first solve: a small perturbation seldom changes a count by one",
    },
}
"""Declared knowns the probe cannot show (they feed the output, but not at these points);
``group/*`` stands for every declared known of a group."""


@pytest.fixture(scope="module")
def probed(fmu_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    work = tmp_path_factory.mktemp("probe")
    for name, points in POINTS.items():
        out[name] = []
        for k, (parameters, inputs) in enumerate(points):
            config, result = work / f"{name}_{k}.json", work / f"{name}_{k}.out.json"
            config.write_text(json.dumps({"parameters": parameters, "inputs": inputs}))
            proc = subprocess.run(
                [
                    sys.executable,
                    str(PROBE),
                    str(fmu_dir / f"{name}.fmu"),
                    str(config),
                    str(result),
                ],
                capture_output=True,
                text=True,
                timeout=300,
                check=False,
            )
            assert proc.returncode == 0, f"{name} point {k}: probe failed\n{proc.stderr[-3000:]}"
            out[name].append(json.loads(result.read_text()))
    return out


def _declared(fmu: Path) -> tuple[dict[str, set[str]], dict[str, list[str] | None]]:
    md = read_model_description(str(fmu))
    initial = {u.variable.name: {d.name for d in u.dependencies} for u in md.initialUnknowns}
    at_steps = {u.variable.name: [d.name for d in u.dependencies] for u in md.outputs}
    return initial, at_steps


@pytest.mark.parametrize("name", list(POINTS))
def test_no_output_moves_with_an_input_before_do_step(
    name: str, fmu_dir: Path, probed: dict[str, list[dict]]
) -> None:
    _, at_steps = _declared(fmu_dir / f"{name}.fmu")
    assert at_steps, "no Outputs declared"
    assert all(deps == [] for deps in at_steps.values()), "an output declares a feedthrough"
    for k, result in enumerate(probed[name]):
        moved = {out: ins for out, ins in result["step"].items() if ins}
        assert moved == {}, f"point {k}: outputs moved before doStep: {moved}"


@pytest.mark.parametrize("name", list(POINTS))
def test_every_initial_dependency_shown_is_declared(
    name: str, fmu_dir: Path, probed: dict[str, list[dict]]
) -> None:
    initial, _ = _declared(fmu_dir / f"{name}.fmu")
    for k, result in enumerate(probed[name]):
        assert result["refused"] == [], f"point {k}: knowns the probe could not perturb"
        missing = {
            out: sorted(set(knowns) - initial[out])
            for out, knowns in result["initial"].items()
            if set(knowns) - initial[out]
        }
        assert missing == {}, f"point {k}: undeclared initial dependencies {missing}"
    noisy = {n for result in probed[name] for n in result["noisy"]}
    assert noisy == ({"mpc.solve_time"} if name == "ModelBasedMpcController" else set())


@pytest.mark.parametrize("name", list(POINTS))
def test_no_initial_dependency_is_declared_without_being_shown(
    name: str, fmu_dir: Path, probed: dict[str, list[dict]]
) -> None:
    initial, _ = _declared(fmu_dir / f"{name}.fmu")
    declared: dict[str, set[str]] = defaultdict(set)  # by group (prefix)
    shown: dict[str, set[str]] = defaultdict(set)
    for out, knowns in initial.items():
        declared[out.partition(".")[0]] |= knowns
    for result in probed[name]:
        for out, knowns in result["initial"].items():
            shown[out.partition(".")[0]] |= set(knowns)
    allowed = set(UNSHOWN.get(name, {}))
    unshown = {
        group: sorted(knowns - shown[group] - allowed)
        for group, knowns in declared.items()
        if knowns - shown[group] - allowed and f"{group}/*" not in allowed
    }
    assert unshown == {}, f"declared but never shown to move the group: {unshown}"
