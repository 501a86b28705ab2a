"""``starts_like(snap_m=, skip_off_grid=)`` (issue 15 item 2): a human start off the free grid
is moved to the nearest free cell within ``snap_m`` or skipped beyond it, and every one is
counted; nothing is dropped silently."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from snap_behav.agent.simulate import LikeStarts, starts_like
from snap_behav.catalog import load_venue
from snap_behav.errors import InputError


@pytest.fixture(scope="module")
def fourroom():
    return load_venue("fourroom")


def _free_cell_with_wall_on_left(grid):
    """(row, col) of a free cell whose left neighbour is a wall cell inside the grid."""
    f = grid.free
    rows, cols = np.nonzero(f[:, 1:] & ~f[:, :-1])
    return int(rows[0]), int(cols[0]) + 1


def _table(venue, starts):
    """Two samples per trial (the first one is the start); SYNTHETIC hand-built trials."""
    task = venue.tasks[0]
    rows = []
    for i, (x, y) in enumerate(starts):
        for k, (px, py) in enumerate(((x, y), task.goal)):
            rows.append({"study": "hand", "layout": venue.name, "task": task.id,
                         "source": "human", "subject": f"p{i}", "trial": 0, "t": float(k),
                         "x": float(px), "y": float(py), "synthetic": True})
    return pd.DataFrame(rows)


def test_off_grid_starts_are_snapped_within_snap_m_and_skipped_beyond(fourroom, caplog):
    grid = fourroom.grid()
    r, c = _free_cell_with_wall_on_left(grid)
    cx, cy = grid.cell_to_world(np.array([r, c]))
    on = (cx, cy)
    near = (cx - 0.9, cy)                        # in the wall cell, 0.9 m from (cx, cy)
    far = (grid.origin[0] - 50.0, cy)            # 50 m outside the grid
    assert grid.state_of_xy(np.array([on, near, far])).tolist()[1:] == [-1, -1]
    table = _table(fourroom, [on, near, far])
    tid = fourroom.tasks[0].id
    with caplog.at_level("WARNING", logger="snap_behav"):
        got = starts_like(table, fourroom, snap_m=1.0, skip_off_grid=True)
    assert isinstance(got, LikeStarts)
    assert got[tid] == [(cx, cy, "p0", 0), (cx, cy, "p1", 0)]
    assert got.snapped == ((tid, "p1", 0, cx - 0.9, cy, cx, cy, pytest.approx(0.9)),)
    assert len(got.skipped) == 1 and got.skipped[0][:3] == (tid, "p2", 0)
    assert got.skipped[0][-1] > 49.0
    assert got.per_task() == {tid: (1, 1, pytest.approx(0.9))}
    assert "1 moved to the nearest free cell (up to 0.90 m, within 1 m); 1 skipped" in caplog.text
    # reads like the plain dict simulate_agents takes
    assert dict(got) == {tid: got[tid]} and got.get("nope") is None


def test_off_grid_starts_are_refused_unless_skipped(fourroom):
    grid = fourroom.grid()
    r, c = _free_cell_with_wall_on_left(grid)
    cx, cy = grid.cell_to_world(np.array([r, c]))
    table = _table(fourroom, [(cx, cy), (cx - 0.9, cy)])
    with pytest.raises(InputError, match=r"subject p1 trial 0.*0\.90 m away \(snap_m = 0 m\)"):
        starts_like(table, fourroom)                       # today's default: no snapping
    got = starts_like(table, fourroom, snap_m=0.5, skip_off_grid=True)
    assert [s[2] for s in got[fourroom.tasks[0].id]] == ["p0"] and len(got.skipped) == 1
    with pytest.raises(InputError, match="snap_m"):
        starts_like(table, fourroom, snap_m=float("nan"))


def test_on_grid_starts_are_unchanged_and_nothing_is_logged(fourroom, caplog):
    task = fourroom.tasks[0]
    table = _table(fourroom, [task.start, task.start])
    with caplog.at_level("WARNING", logger="snap_behav"):
        got = starts_like(table, fourroom, snap_m=1.0, skip_off_grid=True)
    assert got[task.id] == [(*map(float, task.start), "p0", 0), (*map(float, task.start), "p1", 0)]
    assert got.snapped == () and got.skipped == () and got.summary() == ""
    assert "off the free" not in caplog.text


def test_compare_snaps_off_grid_human_starts_and_reports_the_counts(fourroom, tmp_path):
    from snap_behav.report.caveats import CaveatInputs, data_caveats
    from snap_behav.study.compare import agent_starts, simulate_side

    grid = fourroom.grid()
    task = fourroom.tasks[0]
    f = grid.free
    rows, cols = np.nonzero(f[:, 1:] & ~f[:, :-1])
    centres = grid.cell_to_world(np.column_stack([rows, cols + 1]))
    cx, cy = centres[np.argmax(np.hypot(*(centres - task.start).T))]  # far from the task start
    assert np.hypot(cx - task.start[0], cy - task.start[1]) > task.goal_radius
    humans = _table(fourroom, [(cx, cy), (cx - 0.9, cy), (grid.origin[0] - 50.0, cy)])
    starts, how = agent_starts(fourroom, [task], humans)
    assert how == {("fourroom", task.id): "human"}
    assert [s[:3] for s in starts[task.id]] == [(cx, cy, "p0"), (cx, cy, "p1")]
    assert len(starts.snapped) == 1 and len(starts.skipped) == 1

    def fake_simulate(venue, tasks, n, seed, *, config=None, starts=None):
        return humans.assign(source="agent"), None

    side = simulate_side(fourroom, [task], 2, 0, tmp_path, fake_simulate, humans=humans)
    assert side.start_adjustments == {("fourroom", task.id): (1, 1, pytest.approx(0.9))}
    text = "\n".join(data_caveats(CaveatInputs(trials=None, agent_starts=side.starts,
                                               start_adjustments=side.start_adjustments)))
    assert ("2 human trial start(s) lie off the free grid of the training layout: 1 moved to "
            "the nearest free cell centre (up to 0.90 m), 1 skipped") in text
    assert f"fourroom {task.id} 1 moved / 1 skipped" in text
