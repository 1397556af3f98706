"""The FMUs and a user's scenario files travel with a sweep's cases (``study/shipping.py``).

Unit tests of the shipment (content-keyed, idempotent, safe under concurrent unpacks), the
layout of a user's scenario with its own system and FMUs run from the shipped copy alone, and a
real ``dask scheduler`` + ``dask worker`` pair on loopback whose worker has no FMUs on disk: a
case fails there without the shipment ("not found") and a sweep through ``run_sweep`` with it
gives every row ``ok``.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import pickle
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from orchestrator.engine.scenario import BUILTIN_DIR, DEFAULT_SYSTEM, ScenarioError
from orchestrator.study.shipping import (
    SHIPPED_DIR,
    Shipment,
    shipment_for,
    to_cluster,
    unpack,
)
from orchestrator.study.sweep import load_sweep, run_case, run_sweep

FILES = {"A.fmu": b"a" * 1000, "A_OspModelDescription.xml": b"<x/>", "sub/B.fmu": b"b" * 5000}


# --- the shipment and its unpacking (no FMU, no cluster) ---


def test_the_key_is_the_content() -> None:
    one = Shipment.of(FILES)
    assert one.key == Shipment.of(dict(reversed(FILES.items()))).key  # order does not matter
    assert one.key == Shipment.of(FILES, {"mine.toml": "A.fmu"}).key  # nor the scenario map
    changed = Shipment.of({**FILES, "A.fmu": b"a" * 999 + b"z"})
    renamed = Shipment.of({"C.fmu" if k == "A.fmu" else k: v for k, v in FILES.items()})
    assert len({one.key, changed.key, renamed.key}) == 3
    assert [f.name for f in one.files] == sorted(FILES)


@pytest.mark.parametrize("name", ["../evil.fmu", "/abs.fmu", "a/../../b", ""])
def test_a_shipment_stays_inside_its_folder(name: str) -> None:
    with pytest.raises(ValueError, match="inside the folder"):
        Shipment.of({name: b"x"})


def test_a_shipment_checks_its_hashes() -> None:
    good = Shipment.of(FILES)
    forged = (replace(good.files[0], data=b"other"), *good.files[1:])
    with pytest.raises(ValueError, match="does not match"):
        Shipment(forged)
    with pytest.raises(ValueError, match="once"):
        Shipment((good.files[0], good.files[0]))
    with pytest.raises(ValueError, match="not among the files"):
        Shipment(good.files, (("mine.toml", "scenarios/mine.toml"),))


def test_unpack_is_idempotent_and_repairs_a_damaged_folder(tmp_path: Path) -> None:
    shipment = Shipment.of(FILES)
    folder = unpack(shipment, tmp_path)
    assert folder == tmp_path / shipment.key
    assert {p.relative_to(folder).as_posix(): p.read_bytes() for p in _files(folder)} == FILES
    marker = folder / "A.fmu"
    before = marker.stat().st_mtime_ns
    assert unpack(shipment, tmp_path) == folder  # done: nothing written again
    assert marker.stat().st_mtime_ns == before
    (folder / "sub" / "B.fmu").unlink()  # a cleaner of the temp dir took a file
    assert unpack(shipment, tmp_path) == folder
    assert (folder / "sub" / "B.fmu").read_bytes() == FILES["sub/B.fmu"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [shipment.key]  # no part, no stale
    other = Shipment.of({**FILES, "A.fmu": b"new"})
    assert unpack(other, tmp_path) != folder
    assert (tmp_path / other.key / "A.fmu").read_bytes() == b"new"


def test_the_default_folder_is_under_the_temp_dir(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    shipment = Shipment.of(FILES)
    assert unpack(shipment) == tmp_path / SHIPPED_DIR / shipment.key


def test_concurrent_unpacks_give_one_whole_folder(tmp_path: Path) -> None:
    big = {f"F{i}.fmu": bytes([i]) * 400_000 for i in range(8)}
    shipment = Shipment.of(big)
    start = threading.Barrier(8)
    found: list[Path] = []
    errors: list[BaseException] = []

    def worker() -> None:
        start.wait()
        try:
            found.append(unpack(shipment, tmp_path))
        except BaseException as err:  # pragma: no cover - the failure this test looks for
            errors.append(err)

    threads = [threading.Thread(target=worker) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors
    assert found == [tmp_path / shipment.key] * 8
    assert {p.name: p.read_bytes() for p in _files(tmp_path / shipment.key)} == big
    assert sorted(p.name for p in tmp_path.iterdir()) == [shipment.key]

    # and processes (two worker processes of one machine): each checks the folder it got
    script = (
        "import pickle, sys; from pathlib import Path\n"
        "from orchestrator.study.shipping import unpack\n"
        "s = pickle.loads(Path(sys.argv[1]).read_bytes())\n"
        "f = unpack(s, Path(sys.argv[2]))\n"
        "assert all((f / x.name).read_bytes() == x.data for x in s.files)\n"
    )
    pickled = tmp_path / "shipment.pickle"
    pickled.write_bytes(pickle.dumps(Shipment.of({**big, "G.fmu": b"g"})))
    root = tmp_path / "procs"
    procs = [
        subprocess.Popen([sys.executable, "-c", script, str(pickled), str(root)]) for _ in range(4)
    ]
    assert [p.wait(timeout=60) for p in procs] == [0] * 4
    assert len(list(root.iterdir())) == 1


@pytest.mark.slow
def test_the_shipment_outlives_the_only_worker_holding_it(tmp_path: Path) -> None:
    """A worker that dies (and is restarted) takes the shipment with it: the case waiting on it
    still runs, on a copy made again (data scattered with ``client.scatter`` would be lost, and
    the case cancelled)."""
    import logging  # noqa: PLC0415

    from dask.distributed import Client, LocalCluster  # noqa: PLC0415

    marker = tmp_path / "died"

    def case(shipment: Shipment, marker: str) -> int:
        if not os.path.exists(marker):
            Path(marker).touch()
            os._exit(1)  # the worker's process dies with the case
        return len(shipment.files)

    with (
        LocalCluster(
            n_workers=1,
            threads_per_worker=1,
            dashboard_address=":0",
            silence_logs=logging.CRITICAL,
        ) as cluster,
        Client(cluster) as client,
    ):
        shipped = to_cluster(client, Shipment.of(FILES))
        result = client.submit(case, shipped, str(marker), pure=False).result(timeout=60)
    assert marker.is_file()
    assert result == len(FILES)


def _files(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.is_file()]


# --- shipment_for: what travels, and a case run from the shipped copy alone ---


def _user_scenario(root: Path, fmu_dir: Path, fmus_beside: bool) -> Path:
    """``root/scenarios/mine.toml``: paper-a on ``root/systems/Mine.xml`` (the default system),
    with the FMUs copied beside that system or left in the FMU folder."""
    (root / "scenarios").mkdir(parents=True)
    (root / "systems").mkdir()
    text = (BUILTIN_DIR / "paper-a.toml").read_text()
    text = text.replace('system = "default"', 'system = "../systems/Mine.xml"', 1)
    assert "Mine.xml" in text
    (root / "scenarios" / "mine.toml").write_text(text)
    shutil.copy(DEFAULT_SYSTEM, root / "systems" / "Mine.xml")
    if fmus_beside:
        for name in ("VerenikiPlant", "BacksteppingController", "ThrustAllocator"):
            for suffix in (".fmu", "_OspModelDescription.xml"):
                shutil.copy(fmu_dir / f"{name}{suffix}", root / "systems" / f"{name}{suffix}")
    return root / "scenarios" / "mine.toml"


@pytest.mark.fmu
def test_the_shipment_of_built_in_scenarios_is_their_fmus(
    fmu_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    shipment = shipment_for(["paper-a", "paper-mpc", "paper-a"])
    models = ["BacksteppingController", "ModelBasedMpcController", "ThrustAllocator"]
    expected = sorted(
        f"{m}{s}" for m in [*models, "VerenikiPlant"] for s in (".fmu", "_OspModelDescription.xml")
    )
    assert [f.name for f in shipment.files] == expected
    assert shipment.scenarios == ()
    assert shipment.files[0].data == (fmu_dir / expected[0]).read_bytes()
    assert shipment_for(["paper-mpc", "paper-a"]).key == shipment.key
    assert shipment_for(["paper-a"]).key != shipment.key
    with pytest.raises(ScenarioError):
        shipment_for(["paper-zz"])


@pytest.mark.fmu
@pytest.mark.slow
@pytest.mark.parametrize("fmus_beside", [False, True])
def test_a_user_scenario_runs_from_its_shipped_copy_alone(
    fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmus_beside: bool
) -> None:
    """A user's scenario on its own system file, the FMUs in the FMU folder or beside that
    system: the shipped copy runs with the originals gone and no FMU folder."""
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    scenario = _user_scenario(tmp_path / "user", fmu_dir, fmus_beside)
    monkeypatch.chdir(tmp_path / "user")
    shipment = shipment_for(["scenarios/mine.toml", "paper-a"])
    [(given, copy)] = shipment.scenarios
    assert given == "scenarios/mine.toml"
    assert copy.startswith("scenarios/")
    assert copy.endswith("/scenarios/mine.toml")
    folder = copy.removesuffix("scenarios/mine.toml")
    names = {f.name for f in shipment.files}
    assert f"{folder}systems/Mine.xml" in names
    assert "VerenikiPlant.fmu" in names  # paper-a's FMU, from the FMU folder
    assert (f"{folder}systems/VerenikiPlant.fmu" in names) is fmus_beside
    assert (f"{folder}systems/VerenikiPlant_OspModelDescription.xml" in names) is fmus_beside

    shutil.rmtree(tmp_path / "user")  # the worker has none of the user's files...
    empty = tmp_path / "no-fmus"
    empty.mkdir()
    monkeypatch.setenv("VERENIKI_FMU_DIR", str(empty))  # ...nor the FMU folder
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "worker-tmp"))
    (tmp_path / "worker-tmp").mkdir()
    monkeypatch.chdir(empty)
    case = replace(load_sweep("table2-smoke").cases[0], scenario=given, overrides={"duration": 2.0})
    assert not scenario.exists()
    row = run_case(case, timeout=120, shipment=shipment)
    assert row["status"] == "ok", row["error"]
    assert row["duration_s"] == 2.0
    assert (tmp_path / "worker-tmp" / SHIPPED_DIR / shipment.key / copy).is_file()
    missing = run_case(case, timeout=120)  # the control: without the shipment it cannot run
    assert missing["status"] == "failed"
    assert "no such file or built-in scenario" in missing["error"]


# --- a real scheduler and worker on loopback; the worker has no FMUs ---


def _dask(what: str, *args: str) -> list[str]:
    """``dask scheduler|worker ARGS`` of this interpreter, on loopback, without a dashboard."""
    cmd = [sys.executable, "-m", f"distributed.cli.dask_{what}", *args]
    return [*cmd, "--host", "127.0.0.1", "--no-dashboard"]


def _start(cmd: list[str], cwd: Path, env: dict[str, str], log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as out:
        return subprocess.Popen(
            cmd, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """End the process and its group (a worker's nanny and its worker process)."""
    for sig, wait in ((signal.SIGTERM, 10), (signal.SIGKILL, 10)):
        if proc.poll() is not None:
            break
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    with contextlib.suppress(ProcessLookupError, PermissionError):  # the group's others
        os.killpg(proc.pid, signal.SIGKILL)


class Remote:
    """A scheduler and a worker pair: the address, and the worker's temp dir."""

    def __init__(self, address: str, worker_tmp: Path) -> None:
        self.address = address
        self.worker_tmp = worker_tmp

    def shipped(self) -> list[str]:
        base = self.worker_tmp / SHIPPED_DIR
        return sorted(p.name for p in base.iterdir()) if base.is_dir() else []


@pytest.fixture(scope="module")
def remote(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Remote]:
    """``dask scheduler`` and ``dask worker`` subprocesses on 127.0.0.1; the worker runs
    elsewhere (its own cwd and temp dir) with ``VERENIKI_FMU_DIR`` an empty folder, which the
    cases it starts inherit: it finds no FMU unless the sweep ships them."""
    root = tmp_path_factory.mktemp("remote")
    for sub in ("empty-fmus", "worker-cwd", "worker-tmp", "scheduler-cwd"):
        (root / sub).mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VERENIKI_", "DASK_"))}
    file = root / "scheduler.json"
    procs = []
    logs = [root / "scheduler.log", root / "worker.log"]
    try:
        procs.append(
            _start(
                _dask("scheduler", "--port", "0", "--scheduler-file", str(file)),
                root / "scheduler-cwd",
                env,
                logs[0],
            )
        )
        deadline = time.monotonic() + 60
        address = None
        while address is None:  # the scheduler writes its file once it listens
            assert time.monotonic() < deadline, logs[0].read_text()[-3000:]
            assert procs[0].poll() is None, logs[0].read_text()[-3000:]
            with contextlib.suppress(OSError, ValueError, KeyError):
                address = json.loads(file.read_text())["address"]
            time.sleep(0.1)
        worker_env = {
            **env,
            "VERENIKI_FMU_DIR": str(root / "empty-fmus"),
            "TMPDIR": str(root / "worker-tmp"),
        }
        procs.append(
            _start(
                _dask(
                    "worker",
                    address,
                    *("--nworkers", "1", "--nthreads", "1", "--death-timeout", "60"),
                    *("--local-directory", str(root / "worker-tmp")),
                ),
                root / "worker-cwd",
                worker_env,
                logs[1],
            )
        )
        from dask.distributed import Client  # noqa: PLC0415

        with Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
            info = client.run(lambda: (os.getcwd(), os.environ["VERENIKI_FMU_DIR"]))
        assert list(info.values()) == [(str(root / "worker-cwd"), str(root / "empty-fmus"))]
        yield Remote(address, root / "worker-tmp")
    finally:
        for proc in reversed(procs):
            _stop(proc)


SMALL = """
title = "two short cases"
seeds = [1]
duration = 20.0
[[variants]]
name = "A"
scenario = "{scenario}"
[grid]
"controller.mass_error" = [-0.5, 0.0]
"""


@pytest.fixture
def small(fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A sweep file of two short paper-a cases, loaded on the FMUs of ``fmu_dir``."""
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    path = tmp_path / "small.toml"
    path.write_text(SMALL.format(scenario="paper-a"))
    return path


def _within(seconds: float, run: Callable[[], Any]) -> Any:
    """``run()`` in a daemon thread: its result, or a failure after ``seconds`` (a dead worker
    would leave a sweep waiting for ever)."""
    done: list[Any] = []
    failed: list[BaseException] = []

    def target() -> None:
        try:
            done.append(run())
        except BaseException as err:
            failed.append(err)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"not done after {seconds} s"
    if failed:
        raise failed[0]
    return done[0]


def _plausible(rows: pd.DataFrame) -> None:
    assert len(rows) == 2
    assert (rows["status"] == "ok").all(), rows["error"].tolist()
    assert (rows["duration_s"] == 20.0).all()
    assert rows["final_distance_m"].between(0.0, 40.0).all()  # it starts 28 m away
    assert (rows["energy_thrust_squared_kN2s"] > 0).all()
    assert all(math.isfinite(v) for v in rows["energy_propulsion_J"])


@pytest.mark.fmu
@pytest.mark.slow
def test_without_the_shipment_a_remote_case_finds_no_fmu(remote: Remote, small: Path) -> None:
    """The negative control: the test's worker really has no FMUs."""
    from dask.distributed import Client  # noqa: PLC0415

    case = load_sweep(small).cases[0]
    with Client(remote.address, timeout=30) as client:
        row = client.submit(run_case, case, timeout=120, pure=False).result(timeout=150)
    assert row["status"] == "failed"
    assert "FMU VerenikiPlant.fmu not found" in row["error"]
    assert str(remote.worker_tmp.parent / "empty-fmus") in row["error"]


@pytest.mark.fmu
@pytest.mark.slow
def test_a_sweep_on_a_remote_worker_without_fmus_runs_on_the_shipped_ones(
    remote: Remote, small: Path, fmu_dir: Path, tmp_path: Path
) -> None:
    sweep = load_sweep(small)
    rows = _within(120, lambda: run_sweep(sweep, tmp_path / "out", scheduler=remote.address))
    _plausible(rows)
    key = shipment_for(["paper-a"]).key
    assert key in remote.shipped()
    shipped = remote.worker_tmp / SHIPPED_DIR / key
    fmu = "VerenikiPlant.fmu"
    assert (shipped / fmu).read_bytes() == (fmu_dir / fmu).read_bytes()


@pytest.mark.fmu
@pytest.mark.slow
def test_a_users_scenario_file_runs_on_a_remote_worker(
    remote: Remote, fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A sweep of the user's own scenario (on the user's own system file), named by a path
    relative to the client's folder: the worker, elsewhere, runs the shipped copy."""
    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    user = tmp_path / "user"
    _user_scenario(user, fmu_dir, fmus_beside=False)
    (user / "mine.toml").write_text(SMALL.format(scenario="scenarios/mine.toml"))
    monkeypatch.chdir(user)
    sweep = load_sweep("mine.toml")
    rows = _within(120, lambda: run_sweep(sweep, user / "out", scheduler=remote.address))
    _plausible(rows)
    assert (rows["scenario"] == "scenarios/mine.toml").all()  # as the sweep names it
    shipment = shipment_for(["scenarios/mine.toml"])
    [(_, copy)] = shipment.scenarios
    assert (remote.worker_tmp / SHIPPED_DIR / shipment.key / copy).is_file()


@pytest.mark.fmu
@pytest.mark.slow
def test_a_capability_analysis_runs_on_a_remote_worker_without_fmus(
    remote: Remote, fmu_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The trials are written on the fly: each carries its scenario, the FMUs travel once."""
    from orchestrator.study.capability import CapabilityOptions, run_capability  # noqa: PLC0415

    monkeypatch.setattr("orchestrator.engine.scenario.DEFAULT_FMU_DIR", fmu_dir)
    options = CapabilityOptions(
        directions=1, failures=("intact",), settle=20.0, window=20.0, resolution=8.0
    )
    result = _within(
        180, lambda: run_capability(options, tmp_path / "cap", scheduler=remote.address)
    )
    assert len(result.trials) >= 1
    assert (result.trials["status"] == "ok").all(), result.trials["error"].tolist()
    assert result.limits["wind_speed"].iloc[0] <= result.limits["static_wind_speed"].iloc[0]
    assert shipment_for(["station-keeping"]).key in remote.shipped()
