"""``snap-behav compare`` end to end on a tiny fixture, with the package's real analysis.

The fixture layout is a 9 x 7 m two-room plan whose second task id is ``../../etc/x``; the human
ids include ``<script>alert(1)</script>`` and ``../../etc/x``. Human and agent trajectories are
SYNTHETIC stand-ins (noisy A* paths, tests/report/standins.py), passed with ``--agents`` so this
test does not depend on training; the simulated-agents path is tested where the agent exists.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from snap_behav.catalog import load_venue
from snap_behav.cli import main
from snap_behav.io.tables import read_trajectories, write_trajectories
from tests.report.browser import pdf_page_ink, pdf_pages, render
from tests.report.standins import noisy_astar_table

EVIL = "<script>alert(1)</script>"
ESCAPE = "../../etc/x"

LAYOUT = """\
---
name: tworoom
cell_size: 1.0
legend:
  D: {role: door, name: door, open: true}
  P: {role: start, name: S1}
  Q: {role: start, name: S2}
  G: {role: goal, name: goal}
metadata:
  title: two rooms (test fixture)
  approximation: false
---
#########
#P..#...#
#...D..G#
#Q..#...#
#...#...#
#.......#
#########
"""
TASKS = """\
defaults: {goal: goal, goal_radius: 1.0}
tasks:
  - {id: T1, kind: shortest, start: S1, time_limit: 40, description: "S1 to the goal"}
  - {id: "../../etc/x", kind: shortest, start: S2, time_limit: 40, description: "escape probe"}
"""


@pytest.fixture(scope="module")
def fixture(tmp_path_factory):
    root = tmp_path_factory.mktemp("cmp")
    plan = root / "plans" / "tworoom"
    plan.mkdir(parents=True)
    (plan / "layout.txt").write_text(LAYOUT)
    (plan / "tasks.yaml").write_text(TASKS)
    venue = load_venue(plan)
    humans = write_trajectories(
        noisy_astar_table(venue, ["P01", EVIL, ESCAPE], source="human", seed=1),
        root / "humans.parquet")
    agents = write_trajectories(
        noisy_astar_table(venue, ["agent-000", "agent-001", "agent-002"], source="agent",
                          seed=2, noise=0.05), root / "agents.parquet")
    return root, plan, humans, agents


def _run(fixture, out: Path, *extra: str) -> int:
    root, plan, humans, agents = fixture
    return main(["compare", "--layout", str(plan), "--humans", str(humans), "--agents",
                 str(agents), "--seed", "3", "--quiet", "--out", str(out), *extra])


def _tree(root: Path) -> set[str]:
    return {p.relative_to(root).as_posix() for p in root.rglob("*")}


@pytest.fixture(scope="module")
def run_once(fixture):
    root = fixture[0]
    before = _tree(root)
    out = root / "deep" / "er" / "out"
    assert _run(fixture, out) == 0
    return out, before


def test_writes_every_promised_file(run_once):
    out, _ = run_once
    for name in ("report.html", "report.pdf", "manifest.json", "trials.parquet"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    tables = {p.name for p in (out / "tables").iterdir()}
    for stem in ("table2_path_length", "table3_astar_overlap", "rates", "stats_path_length"):
        assert {f"{stem}.csv", f"{stem}.md", f"{stem}.tex"} <= tables, stem
    assert list((out / "figures").glob("*.png"))
    man = json.loads((out / "manifest.json").read_text())
    assert man["flags"]["human_synthetic"] is True
    assert man["seeds"]["seed"] == 3
    assert all(len(i["sha256"]) == 64 for i in man["inputs"])


def test_data_built_names_stay_inside_out(run_once, fixture):
    out, before = run_once
    root = fixture[0]
    new = _tree(root) - before
    assert all(p.startswith("deep/er/out") or p in ("deep", "deep/er") for p in new), new
    assert not (root / "deep" / "etc").exists() and not (root / "etc").exists()
    for p in out.rglob("*"):
        assert out.resolve() in p.resolve().parents


def test_html_escapes_ids_and_renders_cleanly(run_once):
    out, _ = run_once
    html = (out / "report.html").read_text()
    assert "<script" not in html.lower()
    dom, console = render(out / "report.html")
    assert console == [], console
    assert "The human side is SYNTHETIC" in dom


def test_pdf_pages_non_blank(run_once, tmp_path):
    out, _ = run_once
    n = pdf_pages(out / "report.pdf")
    n_figures = len(list((out / "figures").glob("*.png")))
    assert n >= 3 + n_figures           # title, results, figures, caveats
    ink = pdf_page_ink(out / "report.pdf", tmp_path)
    assert len(ink) == n and min(ink) > 0.002, ink


def test_same_seed_same_bytes(run_once, fixture):
    out, _ = run_once
    again = fixture[0] / "again"
    assert _run(fixture, again) == 0
    for p in sorted(out.rglob("*")):
        if p.is_file():
            q = again / p.relative_to(out)
            assert q.read_bytes() == p.read_bytes(), p.relative_to(out)


def test_tasks_subset_and_errors_exit_1(fixture, capsys):
    root = fixture[0]
    assert _run(fixture, root / "sub", "--tasks", "T1") == 0
    s, _, _ = read_trajectories(fixture[2])
    trials = __import__("pandas").read_parquet(root / "sub" / "trials.parquet")
    assert set(trials["task"]) == {"T1"}
    assert len(s)  # inputs untouched
    capsys.readouterr()
    assert _run(fixture, root / "bad", "--tasks", "T9") == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "T9" in err[0] and "Traceback" not in err[0]
    assert not (root / "bad").exists()
    assert main(["compare", "--layout", "nowhere", "--humans", "x.parquet", "--out",
                 str(root / "bad2")]) == 1
    assert not (root / "bad2").exists()


def _commands() -> list[list[str]]:
    from snap_behav.cli import _register
    from snap_behav.cli.app import app

    _register()
    import typer.main

    group = typer.main.get_command(app)
    out = []
    for name, cmd in sorted(group.commands.items()):
        subs = getattr(cmd, "commands", None)
        if subs:
            out.extend([name, sub] for sub in sorted(subs))
        else:
            out.append([name])
    return out


@pytest.mark.parametrize("cmd", _commands(), ids=lambda c: " ".join(c))
def test_every_command_has_help_with_an_example(cmd, capsys):
    assert main([*cmd, "--help"]) == 0
    text = capsys.readouterr().out
    assert "Example" in text and f"snap-behav {' '.join(cmd)}" in text, text[-600:]


@pytest.mark.parametrize("args", [
    ["compare", "--layout", "deepmind", "--humans", "/nonexistent.parquet", "--out", "OUTDIR"],
    ["reproduce", "--study", "nope", "--out", "OUTDIR"],
    ["compare", "--layout", "deepmind", "--out", "OUTDIR"],
    ["reproduce", "--n-agents", "0", "--out", "OUTDIR"],
])
def test_usage_errors_exit_1_with_one_line(args, tmp_path, capsys):
    args = [str(tmp_path / "o") if a == "OUTDIR" else a for a in args]
    assert main(args) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "Traceback" not in err[0]
    assert not (tmp_path / "o").exists()


def test_raw_logs_imported_through_a_mapping(fixture, tmp_path):
    import pandas as pd

    root, plan, humans, agents = fixture
    s, _, _ = read_trajectories(humans)
    s = s[s["subject"] == "P01"]
    log = pd.DataFrame({"participant": s.subject, "task": s.task, "trial": s.trial,
                        "time_ms": s.t * 1000, "pos_x": s.x * 100, "pos_y": 170.0,
                        "pos_z": s.y * 100})
    csv = tmp_path / "P01.csv"
    log.to_csv(csv, index=False)
    out = tmp_path / "out"
    assert main(["compare", "--layout", str(plan), "--humans", str(csv), "--mapping", "unity",
                 "--agents", str(agents), "--quiet", "--out", str(out)]) == 0
    imported, _, _ = read_trajectories(out / "trajectories" / "humans.parquet")
    assert len(imported) == len(s)
    assert abs(imported["x"].to_numpy() - s["x"].to_numpy()).max() < 1e-6
    man = json.loads((out / "manifest.json").read_text())
    assert any(i["role"] == "humans (raw log)" for i in man["inputs"])
    assert man["flags"]["human_synthetic"] is False      # real logs are never synthetic
    assert "SYNTHETIC" not in (out / "report.html").read_text().split("<h2>1.")[0]


def test_simulated_agents_same_seed_same_bytes(fixture, tmp_path):
    root, plan, humans, _ = fixture
    outs = []
    for name in ("a", "b"):
        out = tmp_path / name
        assert main(["compare", "--layout", str(plan), "--humans", str(humans), "--n-agents",
                     "2", "--tasks", "T1", "--seed", "5", "--quiet", "--out", str(out)]) == 0
        outs.append(out)
    table = "trajectories/agents-tworoom.parquet"
    a, trials, _ = read_trajectories(outs[0] / table)
    assert set(a["source"]) == {"agent"} and a["subject"].nunique() == 2
    assert trials is not None and len(trials) == 2
    for rel in (table, "trajectories/agents-tworoom.trials.parquet", "trials.parquet",
                "tables/table2_path_length.csv", "manifest.json"):
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes(), rel
    man = json.loads((outs[0] / "manifest.json").read_text())
    assert man["seeds"]["agents:tworoom"] == 5
    # the agent's SimConfig, its map's k / tau / gamma recorded flat as before issue 17
    agent = man["parameters"]["agent"]
    assert (agent["k"], agent["tau"], agent["gamma"]) == (None, 16.0, 0.95)
    assert "cogmap" not in agent  # the default map: nothing beyond k / tau / gamma


@pytest.mark.parametrize("cmd", _commands(), ids=lambda c: " ".join(c))
def test_long_running_commands_take_quiet(cmd, capsys):
    """Every command that writes files takes --quiet (listing/drawing commands need not)."""
    if cmd[0] == "layouts":
        pytest.skip("layouts list/show only print or draw")
    assert main([*cmd, "--help"]) == 0
    assert "--quiet" in capsys.readouterr().out
