"""The files a sweep's cases read, shipped to the Dask workers that run them.

Why: a case is ``python -m orchestrator run SCENARIO`` started by a worker (see
:func:`~orchestrator.study.sweep.run_case`). That interpreter finds the FMUs in
``$VERENIKI_FMU_DIR`` (default: ``build/fmus`` beside the installed package) and a user's
scenario file at the path the client gave. A ``dask worker`` on another machine has neither
unless someone built the FMUs there at the same path and copied the scenario files: otherwise
every case fails with "FMU … not found". So the client packs what the cases read into one
:class:`Shipment` (:func:`shipment_for`), the sweep sends it to the cluster once
(:func:`to_cluster`), and each worker writes it, once per content, into
``<temp dir>/vereniki_shipped/<key>/`` (:func:`unpack`), the folder its cases get as
``$VERENIKI_FMU_DIR``. A worker then needs only the package installed.

What travels is what the system reader would look up, where it would look it up (beside the
system file first, then in the FMU folder):

- every FMU of a scenario's system that was found in the FMU folder (``DEFAULT_FMU_DIR``), at
  its path relative to that folder, with the ``<modelName>_OspModelDescription.xml`` beside it
  when there is one (group connections are expanded through it): the shipped folder serves as
  the worker's FMU folder;
- a user's scenario file (anything but a built-in name) with what it reaches outside the FMU
  folder: its system file (the loader resolves ``system`` relative to the scenario file) and
  the FMUs, with their OSP descriptions, found beside that system. They are laid out under
  ``scenarios/<hash of the file's path>/`` as they lie on the client relative to their common
  folder, so every relative path in them leads to the shipped copies, and ``run_case`` runs the
  copy (:meth:`Shipment.scenario_path`). An SSP archive (``.ssp``) travels as the one file: it
  holds its FMUs. A system given by an absolute path stays where it is (the worker needs it
  there, as before).

Built-in scenarios and systems need nothing but the FMUs: the package has them. The folder's
key is a hash over every file's name and content, so a rebuilt FMU or an edited scenario is a
new folder, never a stale copy; the folders stay in the temp dir for later sweeps.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import tempfile
import uuid
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any

from ..engine import scenario as scenario_module
from ..engine.scenario import BUILTIN_PREFIX, builtin_scenarios, load_scenario

__all__ = ["SHIPPED_DIR", "Shipment", "ShippedFile", "shipment_for", "to_cluster", "unpack"]

SHIPPED_DIR = "vereniki_shipped"
"""The folder under the temp dir that holds the unpacked shipments, one folder per key."""


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class ShippedFile:
    """One file of a shipment: its path in the shipped folder (relative, ``/``-separated),
    its bytes and their SHA-256."""

    name: str
    data: bytes = field(repr=False)
    sha256: str


@dataclass(frozen=True)
class Shipment:
    """The files the cases of a sweep read, sorted by name; ``scenarios`` maps each user's
    scenario (as the cases name it) to its copy among the files."""

    files: tuple[ShippedFile, ...]
    scenarios: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        names = [f.name for f in self.files]
        if len(set(names)) != len(names):
            raise ValueError("a shipment names each file once")
        for f in self.files:
            parts = PurePosixPath(f.name).parts
            if not parts or f.name.startswith("/") or ".." in parts or "\\" in f.name:
                raise ValueError(f"{f.name!r}: a shipped file's name is a path inside the folder")
            if _digest(f.data) != f.sha256:
                raise ValueError(f"{f.name}: the hash does not match the bytes")
        missing = [copy for _, copy in self.scenarios if copy not in names]
        if missing:
            raise ValueError(f"scenario copies not among the files: {', '.join(missing)}")

    @classmethod
    def of(cls, files: Mapping[str, bytes], scenarios: Mapping[str, str] | None = None) -> Shipment:
        """A shipment of ``files`` (name → bytes), each hashed here."""
        shipped = tuple(ShippedFile(n, files[n], _digest(files[n])) for n in sorted(files))
        return cls(shipped, tuple(sorted((scenarios or {}).items())))

    @property
    def key(self) -> str:
        """A hash over every file's name and content: the name of the worker's folder."""
        listing = "".join(f"{f.name}\0{f.sha256}\n" for f in self.files)
        return _digest(listing.encode())[:24]

    def scenario_path(self, folder: Path, scenario: str) -> str:
        """What a case runs in ``folder`` (where :func:`unpack` wrote this shipment): the copy of
        a user's scenario file, or ``scenario`` as it is (a built-in name)."""
        copy = dict(self.scenarios).get(scenario)
        return scenario if copy is None else str(folder / copy)


def shipment_for(
    scenarios: Iterable[str | Path],
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
) -> Shipment:
    """The shipment that lets a worker run ``scenarios`` (built-in names or files) with only the
    package installed: each goes through :func:`load_scenario`, and what its system resolved
    travels (see the module's docstring for the layout).

    ``overrides`` (scenario as given → overrides) load a scenario file that is complete only
    with a case's overrides (a duration the sweep gives). Raises :class:`ScenarioError` for a
    scenario that does not load, ``ValueError`` if two different files would take one name.
    """
    fmu_dir = Path(scenario_module.DEFAULT_FMU_DIR).resolve()
    files: dict[str, Path] = {}
    copies: dict[str, str] = {}

    def add(name: str, path: Path) -> None:
        if name in files and files[name] != path and files[name].read_bytes() != path.read_bytes():
            raise ValueError(f"{files[name]} and {path} would both be shipped as {name}")
        files[name] = path

    for given in dict.fromkeys(str(s) for s in scenarios):
        scenario = load_scenario(given, overrides=dict((overrides or {}).get(given, {})))
        system = scenario.system.path
        user = given not in builtin_scenarios()
        key = scenario.raw.get("system", "default")
        builtin_system = key == "default" or key.startswith(BUILTIN_PREFIX)
        own = user and not builtin_system and not Path(key).is_absolute()
        tree = [Path(given).parent.resolve() / Path(given).name] if user else []
        if own:
            tree.append(system / "SystemStructure.ssd" if system.is_dir() else system)
        for sim in () if system.suffix == ".ssp" else scenario.system.simulators:
            fmu = Path(sim.source)
            osp = fmu.with_name(f"{sim.model.modelName}_OspModelDescription.xml")
            for path in (fmu, osp) if osp.is_file() else (fmu,):
                if path.is_relative_to(fmu_dir):
                    add(path.relative_to(fmu_dir).as_posix(), path)
                elif own:
                    tree.append(path)  # found beside the user's system: it travels with it
                else:
                    add(path.name, path)  # beside a built-in system, which names it so
        if user:
            common = Path(os.path.commonpath([p.parent for p in tree]))
            folder = f"scenarios/{_digest(str(tree[0]).encode())[:12]}"
            for path in tree:
                add(f"{folder}/{path.relative_to(common).as_posix()}", path)
            copies[given] = f"{folder}/{tree[0].relative_to(common).as_posix()}"
    return Shipment.of({name: path.read_bytes() for name, path in files.items()}, copies)


def _itself(shipment: Shipment) -> Shipment:
    return shipment


def to_cluster(client: Any, shipment: Shipment) -> Any:
    """The shipment on the cluster of a ``dask.distributed.Client``: a future to give every case
    (``client.submit(run_case, case, shipment=future)``).

    It is sent once, as a task that returns it, under a key of its content; each worker that
    runs a case fetches it from the scheduler or a peer. Not ``client.scatter``: scattered data
    that every worker holding it loses (a cluster of one worker, restarted) cannot be
    recomputed, and every case waiting on it is cancelled; a task is run again. (Scatter also
    gives up with "No valid workers found" when no worker has joined yet.)
    """
    return client.submit(_itself, shipment, key=f"shipment-{shipment.key}", pure=False)


def _complete(folder: Path, shipment: Shipment) -> bool:
    return folder.is_dir() and all(
        (folder / f.name).is_file() and (folder / f.name).stat().st_size == len(f.data)
        for f in shipment.files
    )


def unpack(shipment: Shipment, root: Path | None = None) -> Path:
    """Write ``shipment`` into ``<root>/<key>/`` (default root: ``<temp dir>/vereniki_shipped``)
    once, and return that folder: a case's ``$VERENIKI_FMU_DIR``.

    The files are written into a temporary folder beside it that is then renamed to the key:
    the folder appears whole or not at all, so several worker processes of one machine may
    unpack the same shipment at once (the first rename wins; the others drop their copy) and a
    later case finds it done. A folder that lost files (a cleaner of the temp dir) is replaced.
    """
    base = Path(root) if root is not None else Path(tempfile.gettempdir()) / SHIPPED_DIR
    target = base / shipment.key
    if _complete(target, shipment):
        return target
    base.mkdir(parents=True, exist_ok=True)
    if target.exists():  # incomplete: set it aside (another process may be doing so too)
        stale = base / f".stale-{uuid.uuid4().hex}"
        with contextlib.suppress(OSError):
            target.rename(stale)
        shutil.rmtree(stale, ignore_errors=True)
    partial = Path(tempfile.mkdtemp(dir=base, prefix=f".part-{shipment.key}-"))
    try:
        for f in shipment.files:
            path = partial / f.name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(f.data)
        try:
            partial.rename(target)
        except OSError:  # another process was first: use its copy
            if not _complete(target, shipment):
                raise
    finally:
        shutil.rmtree(partial, ignore_errors=True)
    return target
