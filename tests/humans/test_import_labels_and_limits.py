"""The import mapping's ``synthetic`` key and ``study``, and the quarantine limit (stranger check
s8, item 6): logs that are synthetic but written out as raw logs can be labelled so; an import
that sets most rows aside is refused and writes nothing."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.cli import main
from snap_behav.errors import InputError
from snap_behav.humans.importer import import_logs, require_quarantine_share
from snap_behav.study.compare import _summary
from tests.conftest import ascii_plan

PLAN = ascii_plan("two", A="role: door, name: mid", S="role: start, name: S1",
                  G="role: goal, name: G", rows="""
    #############
    #.....#.....#
    #..S..A..G..#
    #.....#.....#
    #############
    """)


@pytest.fixture
def venue_dir(tmp_path):
    plan = tmp_path / "plan"
    plan.mkdir()
    (plan / "plan.txt").write_text(PLAN)
    (plan / "tasks.yaml").write_text("tasks:\n  - {id: T1, start: S1, goal: G}\n")
    return plan


def _log(path, n_bad: int, n: int = 10):
    """One trial walking east from S1; its last ``n_bad`` rows lie 100 m east, off the plan."""
    rows = [{"t": 0.5 * i, "x": 100.0 if i >= n - n_bad else 3.5 + 0.5 * i, "y": 2.5,
             "subject": "P01", "task": "T1", "trial": 1} for i in range(n)]
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_mapping_synthetic_key_flags_every_sample_and_trial(venue_dir, tmp_path):
    log = _log(tmp_path / "P01.csv", 0)
    venue = load_venue(venue_dir)
    real = import_logs([log], venue, {"study": "lab-2026"})
    assert not real.samples["synthetic"].any() and not real.trials["synthetic"].any()
    assert real.report["synthetic"] is False
    syn = import_logs([log], venue, {"study": "s9-SYNTHETIC-relogged", "synthetic": True})
    assert syn.samples["synthetic"].all() and syn.trials["synthetic"].all()
    assert syn.report["synthetic"] is True
    assert set(syn.samples["study"]) == {"s9-SYNTHETIC-relogged"}
    with pytest.raises(InputError, match=r"field 'synthetic': does not match the mapping "
                                         r"schema: 'yes' is not of type 'boolean'"):
        import_logs([log], venue, {"synthetic": "yes"})


def test_report_summary_names_the_study_and_synthetic_humans(venue_dir, tmp_path):
    venue = load_venue(venue_dir)
    syn = import_logs([_log(tmp_path / "P01.csv", 0)], venue,
                      {"study": "s9-SYNTHETIC-relogged", "synthetic": True})
    agents = syn.samples.assign(source="agent", subject="agent-000", synthetic=False)
    assert _summary(syn.samples, [agents], [venue]) == [
        "two: 1 synthetic humans (study 's9-SYNTHETIC-relogged'; 1 trials) and 1 SNAP agents "
        "(1 trials) on tasks T1"]


def test_import_refused_above_the_quarantine_share_writes_nothing(venue_dir, tmp_path, capsys):
    log = _log(tmp_path / "P01.csv", 6)
    out = tmp_path / "out.parquet"
    assert main(["import", str(log), "--layout", str(venue_dir), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0] == (
        f"error: <default mapping>: 6 of 10 rows (60.0%) were quarantined, mostly "
        f"outside_layout (6); expected at most 50% of the rows read, so nothing was written; "
        f"first: {log}: row 5: field 'x,y': position (100.000, 2.500) m lies outside layout "
        f"'two' (x -0.30..13.30, y -0.30..5.30 m with the 0.3 m tolerance); expected a point "
        f"on the plan; hint: check position.unit, position.ground and the transform (rotation, "
        f"mirror, offset); to import the 4 rows kept anyway, pass --max-quarantined-share 0.6")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["P01.csv", "plan"]
    # the suggested share imports the kept rows
    assert main(["import", str(log), "--layout", str(venue_dir), "--out", str(out), "-q",
                 "--max-quarantined-share", "0.6"]) == 0
    assert json.loads(out.with_name("out.report.json").read_text())["totals"] == {
        "rows_read": 10, "rows_kept": 4, "rows_quarantined": 6, "rows_written": 4}


def test_half_quarantined_is_still_imported(venue_dir, tmp_path):
    result = import_logs([_log(tmp_path / "P01.csv", 5)], load_venue(venue_dir))
    require_quarantine_share(result)  # 5 of 10: at the limit, not above it
    with pytest.raises(InputError, match=r"5 of 10 rows \(50.0%\) were quarantined"):
        require_quarantine_share(result, 0.4)


def test_max_quarantined_share_out_of_range_is_a_usage_error(venue_dir, tmp_path, capsys):
    log = _log(tmp_path / "P01.csv", 0)
    assert main(["import", str(log), "--layout", str(venue_dir), "--out",
                 str(tmp_path / "o.parquet"), "--max-quarantined-share", "1.5"]) == 1
    assert "--max-quarantined-share" in capsys.readouterr().err


def test_compare_on_raw_logs_marked_synthetic_labels_the_report(tmp_path):
    """The mapping's ``synthetic: true`` reaches the report's banner, the manifest's flag and
    the inputs table; its ``study`` is named in the summary."""
    from snap_behav.io.tables import write_trajectories
    from tests.report.standins import noisy_astar_table

    plan = tmp_path / "plan"
    plan.mkdir()
    (plan / "plan.txt").write_text(PLAN)
    (plan / "tasks.yaml").write_text("tasks:\n  - {id: T1, start: S1, goal: G}\n")
    venue = load_venue(plan)
    people = noisy_astar_table(venue, ["P01", "P02"], source="human", seed=1)
    csv = tmp_path / "relogged.csv"
    people[["t", "x", "y", "subject", "task", "trial"]].to_csv(csv, index=False)
    agents = write_trajectories(noisy_astar_table(venue, ["agent-000", "agent-001"],
                                                  source="agent", seed=2, noise=0.05),
                                tmp_path / "agents.parquet")
    mapping = tmp_path / "m.yaml"
    mapping.write_text("study: s9-SYNTHETIC-relogged\nsynthetic: true\n")
    out = tmp_path / "out"
    assert main(["compare", "--layout", str(plan), "--humans", str(csv), "--mapping",
                 str(mapping), "--agents", str(agents), "--quiet", "--out", str(out)]) == 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["flags"]["human_synthetic"] is True
    assert all(i["synthetic"] for i in man["inputs"] if i["role"] == "humans (raw log)")
    html = (out / "report.html").read_text()
    assert ('<p class="warning">The human side is SYNTHETIC: generated (by snap-behav&#39;s '
            "human-like wayfinding model, synth-humans, or logs whose import mapping says "
            "synthetic: true)") in html
    assert ("<li>two: 2 synthetic humans (study &#39;s9-SYNTHETIC-relogged&#39;; 2 trials) and "
            "2 SNAP agents (2 trials) on tasks T1</li>") in html
