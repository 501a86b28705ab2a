"""The ``Examples`` sections of ``snap_behav`` run and print what they say (issue 17, Build item 4).

Every module of the package whose source holds an ``Examples`` section with a ``>>>`` line is
imported and its doctests are run with ``ELLIPSIS | NORMALIZE_WHITESPACE``; the test fails with
one ``module::name`` line per failing docstring. Examples that take long (a study run, a
simulation) carry ``# doctest: +SKIP`` where they are written, so the whole run stays under
:data:`CPU_BUDGET_S` seconds of CPU (``time.process_time``; the second test).
"""

from __future__ import annotations

import doctest
import importlib
import io
import re
import time
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "snap_behav"
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
#: CPU seconds allowed for every doctest of the package together.
CPU_BUDGET_S = 60.0

_EXAMPLES = re.compile(r"^\s*Examples\n\s*-{8}\n", re.MULTILINE)


def doctest_modules() -> list[str]:
    """Dotted names of the package's modules with an ``Examples`` section and a ``>>>`` line."""
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if ">>>" in text and _EXAMPLES.search(text):
            rel = path.relative_to(PACKAGE.parent).with_suffix("")
            parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
            names.append(".".join(parts))
    return names


def run_doctests(module_name: str) -> tuple[list[str], int]:
    """``(failing module::name lines with their report, examples attempted)`` of one module."""
    module = importlib.import_module(module_name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    failures, attempted = [], 0
    for test in finder.find(module, module_name):
        if test.filename and Path(test.filename).resolve() != Path(module.__file__).resolve():
            continue  # an object imported from another module is tested there
        out = io.StringIO()
        result = runner.run(test, out=out.write, clear_globs=True)
        attempted += result.attempted
        if result.failed:
            short = test.name[len(module_name) + 1:] or "<module>"
            failures.append(f"{module_name}::{short}\n{out.getvalue()}")
    return failures, attempted


_TIMES: dict[str, float] = {}


def test_examples_run():
    modules = doctest_modules()
    # the user-facing entry points documented for issue 17 are among them
    for name in ("snap_behav.catalog", "snap_behav.layouts.ascii", "snap_behav.spatial.paths",
                 "snap_behav.io.tables", "snap_behav.analysis.metrics",
                 "snap_behav.humans.importer", "snap_behav.study.compare"):
        assert name in modules, name
    failures, attempted = [], 0
    t0 = time.process_time()
    for name in modules:
        f, n = run_doctests(name)
        failures += f
        attempted += n
    _TIMES["cpu"] = time.process_time() - t0
    assert attempted > 100, attempted
    assert not failures, f"{len(failures)} failing docstring(s):\n" + "\n".join(failures)


def test_examples_fast():
    if "cpu" not in _TIMES:
        t0 = time.process_time()
        for name in doctest_modules():
            run_doctests(name)
        _TIMES["cpu"] = time.process_time() - t0
    assert _TIMES["cpu"] < CPU_BUDGET_S, f"doctests took {_TIMES['cpu']:.1f} s CPU"


def test_a_wrong_example_is_reported(tmp_path, monkeypatch):
    """The runner reports a docstring whose output differs, naming module::function."""
    pkg = tmp_path / "wrongdoc_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "mod.py").write_text(
        'def f():\n    """One.\n\n    Examples\n    --------\n    >>> 1 + 1\n    3\n    """\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    failures, attempted = run_doctests("wrongdoc_pkg.mod")
    assert attempted == 1
    assert len(failures) == 1 and failures[0].startswith("wrongdoc_pkg.mod::f\n")
