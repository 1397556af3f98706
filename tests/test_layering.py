"""The layering rules, read from the code's imports (an ``ast`` walk, no import executed):

- ``fmus/interfaces.py`` is plain data: it imports nothing of the project;
- ``fmus/numerics`` is the pure numerics: numpy and the standard library, the interfaces for
  names, and nothing of pythonfmu, fmpy, lxml, matplotlib, the FMI layer, the wrappers, the
  catalogue or the orchestrator; its one exception, the MPC's QP solver (osqp and scipy), is
  imported only inside a function of ``mpc.py``;
- the wrappers (``fmus/plant``, ``fmus/controller``, ``fmus/allocator``) and ``fmus/fmi`` never
  reach the orchestrator, the catalogue or the build;
- the orchestrator never imports ``fmus``: it knows the FMUs through their model descriptions
  and the system file only;
- within the orchestrator, the engine (``orchestrator/engine``) never imports the study layer
  (``orchestrator/study``) or the CLI; the study layer never imports the CLI.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from .conftest import ROOT


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """(absolute module, line, at module level) of every import in ``path``."""
    tree = ast.parse(path.read_text(), str(path))
    package = ".".join(path.relative_to(ROOT).with_suffix("").parts[:-1])
    top_level = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, node.lineno, id(node) in top_level) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parent = ".".join(parts[: len(parts) - node.level + 1])
                base = f"{parent}.{base}" if base else parent
            found.append((base, node.lineno, id(node) in top_level))
    return found


def _files(folder: str) -> list[Path]:
    return sorted((ROOT / folder).rglob("*.py"))


def _violations(files: list[Path], allowed: object) -> list[str]:
    bad = []
    for path in files:
        for module, line, top in _imports(path):
            if not allowed(path, module, top):  # type: ignore[operator]
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {module}")
    return bad


def test_the_interfaces_are_plain_data() -> None:
    def allowed(path: Path, module: str, top: bool) -> bool:
        return not module.startswith(("fmus", "numpy", "pythonfmu", "fmpy", "orchestrator"))

    assert _violations([ROOT / "fmus" / "interfaces.py"], allowed) == []


def test_the_numerics_are_pure() -> None:
    forbidden = ("pythonfmu", "fmpy", "lxml", "matplotlib", "pandas", "orchestrator")
    project = ("fmus.fmi", "fmus.plant", "fmus.controller", "fmus.allocator", "fmus.catalogue")

    def allowed(path: Path, module: str, top: bool) -> bool:
        if module.split(".", maxsplit=1)[0] in ("osqp", "scipy"):  # the MPC's solver, lazily
            return path.name == "mpc.py" and not top
        return not (module in ("fmus.build", "fmus.docs") or module.startswith(forbidden + project))

    assert _violations(_files("fmus/numerics"), allowed) == []


@pytest.mark.parametrize("folder", ["fmus/plant", "fmus/controller", "fmus/allocator", "fmus/fmi"])
def test_the_fmu_layers_never_reach_the_build_or_the_orchestrator(folder: str) -> None:
    def allowed(path: Path, module: str, top: bool) -> bool:
        return not module.startswith(("orchestrator", "fmus.catalogue", "fmus.build", "fmus.docs"))

    assert _violations(_files(folder), allowed) == []


def test_the_orchestrator_never_imports_the_fmus_package() -> None:
    def allowed(path: Path, module: str, top: bool) -> bool:
        return module.split(".", maxsplit=1)[0] != "fmus"

    assert _violations(_files("orchestrator"), allowed) == []


def test_the_engine_never_reaches_the_study_layer() -> None:
    def allowed(path: Path, module: str, top: bool) -> bool:
        return not module.startswith(("orchestrator.study", "orchestrator.cli"))

    assert _violations(_files("orchestrator/engine"), allowed) == []


def test_the_study_layer_never_reaches_the_cli() -> None:
    def allowed(path: Path, module: str, top: bool) -> bool:
        return not module.startswith("orchestrator.cli")

    assert _violations(_files("orchestrator/study"), allowed) == []


def test_the_walk_sees_relative_imports() -> None:
    """The rules can fail: the walk resolves ``from ..interfaces import X`` in a numerics module."""
    modules = {m for m, _, _ in _imports(ROOT / "fmus" / "numerics" / "dp_control.py")}
    assert "fmus.interfaces" in modules
    assert "fmus.numerics.observer" in modules
    modules = {m for m, _, _ in _imports(ROOT / "orchestrator" / "study" / "run.py")}
    assert "orchestrator.engine.master" in modules
