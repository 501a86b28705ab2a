"""MAGELLAN towns wherever a layout is accepted (issue 15 item 5): ``magellan:A[:BLOCK_M]`` in
``analyze`` and ``compare``; ``analyze`` of an imported MAGELLAN table finds its towns (at the
scale recorded by the import) and prints the path / shortest ratios."""

from __future__ import annotations

import pandas as pd
import pytest

from snap_behav.cli import main
from snap_behav.errors import UsageError
from snap_behav.humans.magellan import (
    import_magellan,
    load_any_venue,
    parse_town_spec,
    shipped_participants,
    town_venue,
)
from snap_behav.io.tables import read_table, write_trajectories


def test_town_specs():
    assert parse_town_spec("magellan:A") == ("A", None)
    assert parse_town_spec("magellan:c:10") == ("C", 10.0)
    assert parse_town_spec("magellan-H") == ("H", None)
    assert parse_town_spec("magellan:I") is None and parse_town_spec("deepmind") is None
    a100, a10 = town_venue("magellan:A"), load_any_venue("magellan:A:10")
    assert a100.name == a10.name == "magellan-A" and len(a100.tasks) == 15
    assert a100.tasks[0].goal_radius == pytest.approx(55.0)   # 0.55 block at 100 m
    assert a10.tasks[0].goal_radius == pytest.approx(5.5)
    assert town_venue("magellan:A", block_m=10).tasks[0].goal_radius == pytest.approx(5.5)
    with pytest.raises(UsageError, match="magellan block size must be a finite number > 0"):
        town_venue("magellan:A:0")


@pytest.fixture(scope="module")
def town_a(tmp_path_factory):
    """Two real MAG099 seek trials in town A, imported at 10 m per block (the agent comparison's
    scale; at 100 m the town's 1 m analysis grid is 100 times larger)."""
    src = [p for p in shipped_participants() if p.stem == "MAG099"]
    res = import_magellan(src, shortest=False, block_m=10.0)
    s = res.samples[res.samples["layout"] == "magellan-A"]
    keep = sorted(s["task"].unique())[:2]
    s = s[s["task"].isin(keep)].reset_index(drop=True)
    root = tmp_path_factory.mktemp("mag")
    return root, write_trajectories(s, root / "a.parquet",
                                    metadata={"magellan_block_m": 10.0}), keep


def test_analyze_finds_the_towns_of_a_magellan_table_and_prints_ratios(town_a, capsys):
    root, table, tasks = town_a
    out = root / "an"
    assert main(["analyze", str(table), "--no-figures", "--no-similarity", "--n-boot", "20",
                 "--out", str(out)]) == 0
    text = capsys.readouterr().out
    trials, _ = read_table(out / "trials.parquet")
    assert len(trials) == 2 and (trials["excess_ratio"] >= 1 - 1e-6).all()
    med = trials["excess_ratio"].median()
    assert f"median path / shortest (excess ratio): magellan-A human {med:.3f} (n 2)" in text
    # the same with --layout magellan:A (scale from the table) and magellan:A:10
    for spec in ("magellan:A", "magellan:A:10"):
        o = root / f"an-{spec.replace(':', '_')}"
        assert main(["analyze", str(table), "--layout", spec, "--no-figures", "--no-similarity",
                     "--n-boot", "20", "--quiet", "--out", str(o)]) == 0
        again, _ = read_table(o / "trials.parquet")
        pd.testing.assert_series_equal(again["excess_ratio"], trials["excess_ratio"])


def test_compare_accepts_a_magellan_town(town_a, tmp_path, capsys):
    from snap_behav.study.compare import layout_inputs

    root, table, tasks = town_a
    venue = load_any_venue("magellan:A:10")
    recs = layout_inputs("magellan:A:10", venue)
    assert [r.role for r in recs] == ["layout magellan-A"] and recs[0].path.endswith("A.json")
    s, _, _ = __import__("snap_behav.io.tables", fromlist=["x"]).read_trajectories(table)
    agents = s.assign(source="agent", subject="agent-000")
    a = write_trajectories(agents, tmp_path / "agents.parquet")
    rc = main(["compare", "--layout", "magellan:A:10", "--humans", str(table), "--agents", str(a),
               "--tasks", ",".join(tasks), "--quiet", "--out", str(tmp_path / "cmp")])
    assert rc == 0, capsys.readouterr().err
    assert (tmp_path / "cmp" / "report.html").is_file()
