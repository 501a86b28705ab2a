"""Every public function, method and class of ``snap_behav`` has a docstring (issue 17, Build
item 4).

Public: a name that does not start with ``_``, defined at module level or as a method (property,
classmethod, ...) of a module-level class, private classes included (their public methods are what
the rest of the package calls). Nested functions and classes are not counted. The source is read
with :mod:`ast`; nothing is imported.

``ALLOWED`` lists the gaps left in files other sessions were editing when this test was written;
an entry that gets a docstring must be removed from it (the second test says which).
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "snap_behav"

#: ``"path/under/snap_behav.py:Qualified.name"`` of the undocumented names allowed for now. Only
#: the files that were being edited elsewhere when the rest was documented (issue 17) may appear.
ALLOWED: frozenset[str] = frozenset()
ALLOWED_FILES = frozenset({
    "agent/planner.py", "agent/batch.py", "agent/world.py",
    "cognition/arr.py", "cognition/bvc.py", "cognition/topograph.py",
})

_DEFS = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)


def undocumented(source: str, path: str = "<string>") -> list[tuple[str, int]]:
    """``(path:name, line)`` of each public definition in ``source`` without a docstring."""
    found = []
    for node in ast.parse(source, filename=path).body:
        if not isinstance(node, _DEFS):
            continue
        members = [(node, node.name)]
        if isinstance(node, ast.ClassDef):
            members += [(m, f"{node.name}.{m.name}") for m in node.body
                        if isinstance(m, _DEFS[:2])]
        for member, name in members:
            if not member.name.startswith("_") and ast.get_docstring(member) is None:
                found.append((f"{path}:{name}", member.lineno))
    return found


def _package_gaps() -> dict[str, int]:
    gaps = {}
    for file in sorted(PACKAGE.rglob("*.py")):
        rel = file.relative_to(PACKAGE).as_posix()
        gaps.update(undocumented(file.read_text(encoding="utf-8"), rel))
    return gaps


def test_the_scan_finds_what_it_should() -> None:
    src = '''
def public(): pass
def _private(): pass
def documented():
    """Yes."""
class Open:
    """Documented class."""
    @property
    def size(self): return 1
    def _hidden(self): pass
    def __len__(self): return 0
class _Closed:
    def read(self): pass
    class Inner:
        def deep(self): pass
def outer():
    """Documented."""
    def inner(): pass
'''
    names = [name for name, _ in undocumented(src, "m.py")]
    assert names == ["m.py:public", "m.py:Open.size", "m.py:_Closed.read"]


def test_every_public_definition_has_a_docstring() -> None:
    gaps = _package_gaps()
    missing = sorted(f"snap_behav/{name} (line {line})" for name, line in gaps.items()
                     if name not in ALLOWED)
    assert not missing, (f"{len(missing)} public functions/methods/classes have no docstring "
                         "(give each a numpydoc docstring):\n  " + "\n  ".join(missing))


def test_the_allow_list_is_current() -> None:
    gaps = _package_gaps()
    outside = sorted(a for a in ALLOWED if a.split(":")[0] not in ALLOWED_FILES)
    assert not outside, f"ALLOWED may only name {sorted(ALLOWED_FILES)}; it names {outside}"
    stale = sorted(ALLOWED - set(gaps))
    assert not stale, ("these now have a docstring (or are gone); remove them from ALLOWED in "
                       f"tests/test_docstrings.py: {stale}")
