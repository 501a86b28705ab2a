"""The documentation's command blocks run as written (issue 15 item 5), in a temporary folder,
with tiny sizes: every ``snap-behav`` line of README's quick tour that is not marked slow, and the
MAGELLAN import of docs/humans.md; and every ``snap-behav`` line of every fenced block of README.md
and docs/*.md is parsed by the CLI (command, options, required arguments; nothing is run). A line
that is wrong in the docs fails here."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from snap_behav.cli import main

ROOT = Path(__file__).resolve().parents[1]

#: Sizes shrunk so the tour runs in about a minute (the commands are otherwise as written).
TINY = [(r"--n 27\b", "--n 2"), (r"--n 100\b", "--n 1"), (r"--k 10\b", "--k 4")]
#: Extra options for a quick run, per command (added, never replacing what the docs say).
QUICK = {"analyze": ["--no-similarity", "--n-boot", "50", "--formats", "png"],
         "compare": ["--n-agents", "1", "--tasks", "T1", "--quiet"],
         "simulate": ["--tasks", "T1", "--quiet"],
         "likeness": ["--tasks", "T1", "--n-per-trial", "2", "--n-boot", "100", "--quiet"]}
#: Quick-tour lines not run here: the paper's study, MAGELLAN and the suite evaluation (minutes;
#: tests/test_cli_compare.py, tests/humans and tests/agent run their small versions).
SLOW = ("snap-behav reproduce", "snap-behav evaluate")
#: Lines on the reader's own files (their logs and plan), shown as a pattern to follow.
USER_DATA = ("logs/", "plans/mall")


def command_blocks(text: str, section: str | None = None) -> list[list[str]]:
    """The ``snap-behav`` lines of the fenced code blocks of ``text`` (of one ``##`` section),
    comments removed, as argument lists."""
    if section is not None:
        m = re.search(rf"^## {re.escape(section)}\n(.*?)(?=^## |\Z)", text, re.M | re.S)
        assert m, f"no section {section!r}"
        text = m.group(1)
    out = []
    for block in re.findall(r"```(?:bash|sh)?\n(.*?)```", text, re.S):
        for line in block.splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith("snap-behav "):
                out.append(line)
    return out


def _tiny(line: str) -> list[str]:
    for pat, rep in TINY:
        line = re.sub(pat, rep, line)
    argv = shlex.split(line)[1:]
    return argv + QUICK.get(argv[0], [])


QUICK_TOUR = command_blocks((ROOT / "README.md").read_text(encoding="utf-8"), "Quick tour")


def test_the_quick_tour_is_found():
    assert len(QUICK_TOUR) >= 8 and any(c.startswith("snap-behav compare") for c in QUICK_TOUR)


@pytest.mark.slow
def test_readme_quick_tour_runs_as_written(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ran = []
    for line in QUICK_TOUR:
        if line.startswith(SLOW) or any(u in line for u in USER_DATA):
            continue
        argv = _tiny(line)
        rc = main(argv)
        err = capsys.readouterr().err
        assert rc in (0, None), f"{line!r} -> exit {rc}: {err}"
        ran.append(argv[0])
    assert ran[:2] == ["layouts", "layouts"] and "compare" in ran and "analyze" in ran
    assert "likeness" in ran
    for name in ("t5.png", "sg.csv", "sg.png", "humans.parquet", "agents.parquet",
                 "analyzed/trials.parquet", "cmp/report.html", "office.geojson"):
        assert (tmp_path / name).is_file(), name


def test_docs_humans_magellan_import_runs_as_written(tmp_path, monkeypatch, capsys):
    from snap_behav.humans.magellan import shipped_participants

    lines = [c for c in command_blocks((ROOT / "docs" / "humans.md").read_text("utf-8"))
             if "magellan" in c]
    assert lines == ["snap-behav import --source magellan --out magellan.parquet"]
    one = [p for p in shipped_participants() if p.stem == "MAG099"]  # one of the four: quick
    monkeypatch.setattr("snap_behav.humans.magellan.shipped_participants", lambda: one)
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(lines[0])[1:]) == 0, capsys.readouterr().err
    assert (tmp_path / "magellan.parquet").is_file()


def _doc_lines() -> list[tuple[str, str]]:
    files = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return [(f.name, line) for f in files
            for line in command_blocks(f.read_text(encoding="utf-8"))]


DOC_LINES = _doc_lines()


def test_every_docs_command_block_is_found():
    names = {name for name, _ in DOC_LINES}
    assert {"README.md", "humans.md", "scaling.md"} <= names and len(DOC_LINES) >= 20


@pytest.mark.parametrize(("doc", "line"), DOC_LINES, ids=[f"{d}:{i}" for i, (d, _) in
                                                          enumerate(DOC_LINES)])
def test_every_docs_command_line_parses(doc, line):
    """Every ``snap-behav`` line of every fenced block of README.md and docs/*.md names a real
    command with options it has and every required argument (parsed by the CLI itself, nothing
    run): a renamed option or a missing argument in the docs fails here."""
    import typer.main
    from typer._click import exceptions as click

    from snap_behav.cli import _register
    from snap_behav.cli.app import app

    _register()
    group = typer.main.get_command(app)
    argv = shlex.split(line)[1:]
    ctx = group.make_context("snap-behav", list(argv), resilient_parsing=False)
    sub = argv[0]
    cmd = group.get_command(ctx, sub)
    assert cmd is not None, f"{doc}: {line!r}: no command {sub!r}"
    rest = argv[1:]
    if hasattr(cmd, "get_command"):             # a group, e.g. `layouts generate`
        sub2, rest = rest[0], rest[1:]
        cmd = cmd.get_command(ctx, sub2)
        assert cmd is not None, f"{doc}: {line!r}: no command {sub2!r}"
    try:
        cmd.make_context(sub, list(rest), parent=ctx)
    except click.BadParameter as exc:
        if "does not exist" not in exc.format_message():   # the reader's own files: not here
            pytest.fail(f"{doc}: {line!r}: {exc.format_message()}")
    except click.UsageError as exc:
        pytest.fail(f"{doc}: {line!r}: {exc.format_message()}")
