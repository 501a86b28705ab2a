"""``ids.task_by_goal`` (issue 15 item 4): logs without task ids get the task whose goal is
nearest to the trial's last sample, within R m; such trials are flagged and the caveats say
their reached-goal rate is high by construction. Hand-built SYNTHETIC logs on the four-room plan.
"""

from __future__ import annotations

import pandas as pd
import pytest

from snap_behav.catalog import Venue, load_venue
from snap_behav.errors import InputError, ValidationError
from snap_behav.humans.importer import import_logs, summary_text
from snap_behav.humans.mapping import load_mapping
from snap_behav.layouts.tasks import Task


@pytest.fixture(scope="module")
def venue():
    lay = load_venue("fourroom").layout
    return Venue(lay, (Task("A", (1.5, 11.5), (11.5, 1.5)), Task("B", (1.5, 11.5), (1.5, 1.5)),
                       Task("C", (3.5, 11.5), (11.5, 1.5))))  # C shares A's goal


def _log(tmp_path):
    rows = [  # subject, trial, t, x, y: p1/1 ends 0.51 m from A, p1/2 0.41 m from B,
        ("p1", 1, 0.0, 1.5, 11.5), ("p1", 1, 10.0, 4.5, 9.5), ("p1", 1, 20.0, 11.0, 1.6),
        ("p1", 2, 0.0, 1.5, 11.5), ("p1", 2, 10.0, 1.6, 1.9),
        # p2/1 ends at (3.5, 9.5): 8.25 m from B, 11.31 m from A
        ("p2", 1, 0.0, 1.5, 11.5), ("p2", 1, 5.0, 2.5, 10.5), ("p2", 1, 10.0, 3.5, 9.5)]
    path = tmp_path / "walk.csv"
    pd.DataFrame(rows, columns=["subject", "trial", "t", "x", "y"]).to_csv(path, index=False)
    return path


def _mapping(**rule):
    return load_mapping({"columns": {"t": "t", "subject": "subject", "trial": "trial"},
                         "ids": {"task_by_goal": rule}})


def test_tasks_from_the_nearest_goal_flagged_and_the_rest_set_aside(venue, tmp_path):
    res = import_logs([_log(tmp_path)], venue, _mapping(within_m=2.0, tasks=["A", "B"]))
    t = res.trials
    assert list(zip(t["subject"], t["task"], t["trial"], strict=True)) == [
        ("p1", "A", 1), ("p1", "B", 2)]
    assert t["task_by_rule"].tolist() == [True, True]
    assert t["reached_goal"].tolist() == [True, True]  # both ended within the 1 m radius
    assert sorted(set(res.samples["task"])) == ["A", "B"] and len(res.samples) == 5
    q = res.quarantine
    assert q["reason"].tolist() == ["no_task_goal"] * 3 and q["row"].tolist() == [6, 7, 8]
    assert "ends 8.25 m from the nearest task goal (task B); ids.task_by_goal assigns a task " \
        "only within 2 m" in q["detail"].iloc[0]
    rb = res.report["task_by_goal"]
    assert rb == {"within_m": 2.0, "tasks": ["A", "B"], "trials_assigned": 2,
                  "per_task": {"A": 1, "B": 1}, "rows_without_goal": 3}
    assert res.report["reasons"] == {"no_task_goal": 3}
    assert "Tasks assigned by rule" in summary_text(res.report)
    # the starts are the trials' own first samples
    first = res.samples.groupby(["task", "trial"]).head(1)
    assert first[["x", "y"]].values.tolist() == [[1.5, 11.5], [1.5, 11.5]]


def test_a_wider_rule_keeps_every_trial_and_raise_names_the_row(venue, tmp_path):
    res = import_logs([_log(tmp_path)], venue, _mapping(within_m=9.0, tasks=["A", "B"]))
    assert res.trials["task"].tolist() == ["A", "B", "B"]
    assert res.trials["reached_goal"].tolist() == [True, True, False]
    with pytest.raises(ValidationError, match=r"walk.csv: row 6: field 'x,y': trial \(subject "
                                              r"'p2', trial 1\) ends 8.25 m"):
        import_logs([_log(tmp_path)], venue, _mapping(within_m=2.0, tasks=["A", "B"]),
                    on_error="raise")


def test_one_task_per_destination_and_no_other_task_source(venue, tmp_path):
    with pytest.raises(InputError, match="tasks A and C share the goal"):
        import_logs([_log(tmp_path)], venue, _mapping(within_m=2.0))
    with pytest.raises(InputError, match="task 'Z' is not a task of layout"):
        import_logs([_log(tmp_path)], venue, _mapping(within_m=2.0, tasks=["A", "Z"]))
    with pytest.raises(InputError, match="remove the task column"):
        load_mapping({"columns": {"task": "route"}, "ids": {"task_by_goal": {"within_m": 1}}})
    with pytest.raises(InputError, match="cannot be combined with ids.defaults.task"):
        load_mapping({"ids": {"defaults": {"task": "A"}, "task_by_goal": {"within_m": 1}}})
    with pytest.raises(InputError, match="within_m"):
        load_mapping({"ids": {"task_by_goal": {"within_m": 0}}})


def test_the_caveat_says_the_reached_rate_is_high_by_construction(venue, tmp_path):
    from snap_behav.report.caveats import CaveatInputs, data_caveats

    res = import_logs([_log(tmp_path)], venue, _mapping(within_m=2.0, tasks=["A", "B"]))
    ht = res.trials.assign(layout="fourroom")
    text = "\n".join(data_caveats(CaveatInputs(trials=None, human_trials=ht,
                                               import_report=res.report)))
    assert ("2 of 2 human trials had no task id: their task was assigned by a rule (the task "
            "whose goal is nearest to the trial's last sample, within 2 m) on fourroom A 1; "
            "fourroom B 1") in text
    assert "high by construction" in text and "3 sample row(s)" in text
    assert data_caveats(CaveatInputs(trials=None, human_trials=ht.drop(
        columns="task_by_rule"))) == []
