"""Interface tables of the FMUs, generated from their model descriptions.

``python -m fmus.docs [FMU_DIR]`` rewrites the table between the ``<!-- interface:begin -->`` and
``<!-- interface:end -->`` markers of each FMU's doc (``FmuSpec.doc`` in its wrapper folder,
README.md unless named) from the built FMU, so the documented interface is the built one (a test
fails when they differ).
"""

from __future__ import annotations

import sys
from pathlib import Path

from fmpy import read_model_description

from .build import DEFAULT_DEST, HERE
from .catalogue import CATALOGUE

__all__ = ["BEGIN", "END", "interface_table", "update_readme"]

BEGIN, END = "<!-- interface:begin -->", "<!-- interface:end -->"
_ORDER = {"input": 0, "output": 1, "parameter": 2, "calculatedParameter": 3, "local": 4}


def interface_table(fmu: Path) -> str:
    """A Markdown table: name | causality | variability | type | unit | start | description."""
    md = read_model_description(str(fmu))
    lines = [
        "| name | causality | variability | type | unit | start | description |",
        "|---|---|---|---|---|---|---|",
    ]
    variables = sorted(md.modelVariables, key=lambda v: _ORDER.get(v.causality, 9))
    for v in variables:
        start = "" if v.start is None else v.start
        desc = (v.description or "").replace("|", "\\|")
        lines.append(
            f"| `{v.name}` | {v.causality} | {v.variability} | {v.type} | "
            f"{v.unit or ''} | {start} | {desc} |"
        )
    return "\n".join(lines) + "\n"


def update_readme(readme: Path, fmu: Path) -> bool:
    """Replace the table between the markers; return whether the file changed."""
    text = readme.read_text()
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = f"{head}{BEGIN}\n{interface_table(fmu)}{END}{tail}"
    if new != text:
        readme.write_text(new)
    return new != text


def main(argv: list[str]) -> int:
    fmu_dir = Path(argv[0]) if argv else DEFAULT_DEST
    for spec in CATALOGUE:
        readme = HERE / spec.package / spec.doc
        changed = update_readme(readme, fmu_dir / f"{spec.model_name}.fmu")
        print(f"{readme}: {'updated' if changed else 'up to date'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
