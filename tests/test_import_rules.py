"""The imports that must never exist between snap_behav's packages (docs/architecture.md).

Every ``import`` / ``from ... import`` of every module is read with :mod:`ast`, the ones inside
functions included (the package imports heavy modules lazily), relative imports resolved. A
rule names a package and the packages it must never import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "snap_behav"

#: package -> the packages it must never import (docs/architecture.md, the picture at the top).
NEVER: dict[str, frozenset[str]] = {
    **{low: frozenset({"agent", "humans", "analysis", "plots", "report", "study", "cli"})
       for low in ("layouts", "spatial", "cognition")},
    "agent": frozenset({"humans", "analysis"}),
    "analysis": frozenset({"agent", "humans"}),
    "plots": frozenset({"analysis"}),
}
#: Nothing outside the CLI imports it.
CLI = "cli"


def _module_name(path: Path, root: Path) -> list[str]:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def imported_modules(path: Path, root: Path = PACKAGE) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in ``path``, relative imports made absolute."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    here = _module_name(path, root)
    package = here if path.name == "__init__.py" else here[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # ``from snap_behav import paper``: the names may be modules of the package
            names = [f"{mod}.{a.name}" for a in node.names] if mod == root.name else [mod]
            out += [(node.lineno, m) for m in names]
    return out


def violations(root: Path = PACKAGE) -> list[str]:
    """One line per forbidden import under ``root``: ``file:line: a imports b (module)``."""
    found = []
    for path in sorted(root.rglob("*.py")):
        mine = _module_name(path, root)
        pkg = mine[1] if len(mine) > 1 else ""
        if len(mine) == 2 and not (root / pkg).is_dir():
            pkg = ""  # a top-level module (catalog.py, paper.py, ...)
        for line, mod in imported_modules(path, root):
            parts = mod.split(".")
            if parts[0] != root.name or len(parts) < 2:
                continue
            target = parts[1]
            if target == pkg:
                continue
            if target in NEVER.get(pkg, ()) or (target == CLI and pkg != CLI):
                found.append(f"{path.relative_to(root.parent)}:{line}: {pkg or mine[-1]} "
                             f"imports {target} ({mod})")
    return found


def test_no_forbidden_import_in_the_package():
    found = violations()
    assert not found, "forbidden imports (docs/architecture.md):\n" + "\n".join(found)


@pytest.mark.parametrize(("package", "module", "source", "expect"), [
    ("spatial", "grid.py", "from snap_behav.agent.planner import plan\n", "spatial imports agent"),
    ("cognition", "sr.py", "def f():\n    import snap_behav.study.compare\n",
     "cognition imports study"),
    ("layouts", "model.py", "from ..report import html\n", "layouts imports report"),
    ("agent", "env.py", "from snap_behav import humans\n", "agent imports humans"),
    ("analysis", "metrics.py", "from snap_behav.agent import simulate\n",
     "analysis imports agent"),
    ("plots", "base.py", "from snap_behav.analysis.paper import TASKS\n",
     "plots imports analysis"),
    ("study", "compare.py", "from snap_behav.cli.app import app\n", "study imports cli"),
])
def test_a_forbidden_import_is_reported(tmp_path, package, module, source, expect):
    root = tmp_path / "snap_behav"
    (root / package).mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (root / package / "__init__.py").write_text("")
    (root / package / module).write_text('"""A module."""\nimport numpy\n' + source)
    found = violations(root)
    assert len(found) == 1 and expect in found[0], found
    assert found[0].startswith(f"snap_behav/{package}/{module}:")


def test_allowed_imports_are_not_reported(tmp_path):
    root = tmp_path / "snap_behav"
    for pkg, src in (("spatial", "from snap_behav.layouts.model import Layout\n"),
                     ("plots", "from snap_behav import paper\nfrom snap_behav.io import trials\n"),
                     ("study", "from snap_behav.agent import simulate\nimport snap_behav.plots\n"),
                     ("cli", "from snap_behav.cli.app import app\nfrom . import options\n")):
        (root / pkg).mkdir(parents=True)
        (root / pkg / "__init__.py").write_text("")
        (root / pkg / "m.py").write_text(src)
    (root / "paper.py").write_text("TASKS = ()\n")
    assert violations(root) == []
