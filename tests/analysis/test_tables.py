"""Tables 2-3 and the rates against hand computations; determinism of the written bytes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from snap_behav import paper
from snap_behav.analysis.tables import AVERAGE, SYNTHETIC_CAPTION, rates, table2, table3, wide
from snap_behav.analysis.writers import to_latex, to_markdown, write_result_table


def tiny(synthetic: bool = False) -> pd.DataFrame:
    """Two sources x two tasks, three trials each, numbers chosen for hand computation."""
    rows = []
    vals = {("T1", "agent"): [10, 12, 14], ("T1", "human"): [20, 20, 26],
            ("T5", "agent"): [5, 6, 7], ("T5", "human"): [9, 12, 15]}
    over = {("T1", "agent"): [100, 90, 80], ("T1", "human"): [50, 60, 70],
            ("T5", "agent"): [100, 100, 100], ("T5", "human"): [0, 50, 100]}
    for (task, src), v in vals.items():
        for k, x in enumerate(v):
            kind = "shortcut" if task == "T5" else "shortest"
            rows.append({"study": "s", "layout": "deepmind", "task": task, "source": src,
                         "subject": f"{src}{k}", "trial": 0, "synthetic": synthetic,
                         "kind": kind, "path_length_m": float(x),
                         "overlap_pct": float(over[(task, src)][k]),
                         "reached_goal": k != 0 or src == "agent",
                         "detour_success": pd.NA,
                         "shortcut_taken": (k > 0) if kind == "shortcut" else pd.NA})
    df = pd.DataFrame(rows)
    for c in ("detour_success", "shortcut_taken"):
        df[c] = df[c].astype("boolean")
    return df


def test_table2_matches_hand_computation():
    t = table2(tiny()).data.set_index(["task", "source"])
    assert t.loc[("T1", "agent"), "mean"] == pytest.approx(12.0)
    assert t.loc[("T1", "agent"), "sd"] == pytest.approx(2.0)          # ddof = 1
    assert t.loc[("T1", "human"), "mean"] == pytest.approx(22.0)
    assert t.loc[("T1", "human"), "sd"] == pytest.approx(np.sqrt(12.0))
    # Average = mean of task means (12, 6) +- their SD with ddof = 0
    assert t.loc[(AVERAGE, "agent"), "mean"] == pytest.approx(9.0)
    assert t.loc[(AVERAGE, "agent"), "sd"] == pytest.approx(3.0)
    assert t.loc[(AVERAGE, "human"), "mean"] == pytest.approx(17.0)
    assert t.loc[(AVERAGE, "human"), "sd"] == pytest.approx(5.0)
    assert t.loc[("T1", "agent"), "paper_mean"] == 18.12
    assert t.loc[(AVERAGE, "human"), "paper_sd"] == 6.60
    assert t.loc[("T1", "agent"), "n"] == 3


def test_average_rule_reproduces_the_papers_table2_average_row():
    for key, tasks in paper.TABLE2.items():
        mean, sd = paper.average_row([m for m, _ in tasks])
        pm, psd = paper.TABLE2_AVERAGE[key]
        assert mean == pytest.approx(pm, abs=0.02), key   # printed to 2 decimals
        assert sd == pytest.approx(psd, abs=0.01), key
    for key, vals in paper.TABLE3.items():
        assert round(float(np.mean(vals))) == paper.TABLE3_AVERAGE[key]


def test_table3_and_rates_match_hand_computation():
    t3 = table3(tiny()).data.set_index(["task", "source"])
    assert t3.loc[("T1", "agent"), "mean"] == pytest.approx(90.0)
    assert t3.loc[("T5", "human"), "mean"] == pytest.approx(50.0)
    assert t3.loc[(AVERAGE, "human"), "mean"] == pytest.approx(55.0)
    assert t3.loc[("T5", "agent"), "paper_pct"] == 98
    r = rates(tiny()).data.set_index(["layout", "task", "source"])
    assert r.loc[("deepmind", "T5", "human"), "rate_pct"] == pytest.approx(200 / 3)
    assert r.loc[("deepmind", "T1", "human"), "reached_goal_pct"] == pytest.approx(200 / 3)
    assert np.isnan(r.loc[("deepmind", "T1", "agent"), "rate_pct"])
    # the paper's pooled rates sit beside the pooled rows only
    assert r.loc[("all", "all shortcut", "human"), "paper_pct"] == pytest.approx(64.28)
    assert r.loc[("all", "all shortcut", "agent"), "paper_pct"] == pytest.approx(99.5)
    assert np.isnan(r.loc[("deepmind", "T5", "human"), "paper_pct"])


def test_paper_rates_stand_beside_the_papers_layouts_only():
    """A user's own plan (or a pool that mixes one in) gets no paper value beside it."""
    own = tiny().assign(layout="my-office")
    r = rates(own).data.set_index(["layout", "task", "source"])
    assert r.loc[("all", "all shortcut", "agent"), "rate_pct"] == pytest.approx(
        rates(tiny()).data.set_index(["layout", "task", "source"]).loc[
            ("all", "all shortcut", "agent"), "rate_pct"])
    assert r["paper_pct"].isna().all()
    mixed = rates(pd.concat([tiny(), own], ignore_index=True)).data
    assert mixed.loc[mixed["layout"] == "all", "paper_pct"].isna().all()


def test_synthetic_tables_say_so():
    real, syn = table2(tiny(False)), table2(tiny(True))
    assert SYNTHETIC_CAPTION not in real.caption and not real.synthetic
    assert SYNTHETIC_CAPTION in syn.caption and syn.synthetic
    assert syn.data["synthetic"].all()
    w = wide(syn)
    assert (w["synthetic"] == "yes").all()
    assert "SYNTHETIC" in to_markdown(w, syn.caption)
    assert "SYNTHETIC" in to_latex(w, syn.caption)


def test_wide_table_puts_paper_beside_ours():
    w = wide(table2(tiny())).set_index("task")
    assert w.loc["T1", "deepmind agent"] == "12.00 ± 2.00"
    assert w.loc["T1", "deepmind agent (paper)"] == "18.12 ± 5.63"
    assert w.loc[AVERAGE, "deepmind human"] == "17.00 ± 5.00"
    assert list(w.index) == ["T1", "T5", AVERAGE]


def test_latex_escapes_specials():
    df = pd.DataFrame({"a_b": ["50%", "x & y"]})
    tex = to_latex(df, "cap_1")
    assert r"a\_b" in tex and r"50\%" in tex and r"x \& y" in tex and r"cap\_1" in tex


def test_same_input_gives_identical_bytes(tmp_path):
    t = table2(tiny(True))
    a = write_result_table(t, tmp_path / "a", display=wide(t))
    b = write_result_table(table2(tiny(True)), tmp_path / "b", display=wide(t))
    for fmt in ("csv", "md", "tex"):
        assert a[fmt].read_bytes() == b[fmt].read_bytes()
        assert a[fmt].stat().st_size > 100
