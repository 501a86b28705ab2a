"""The four shipped layouts: provenance, schemas, and the task facts frozen with them."""

from __future__ import annotations

import json
import math

import jsonschema
import pytest
import yaml

from snap_behav.catalog import load_venue, shipped_names
from snap_behav.layouts.ascii import split_front_matter
from snap_behav.resources import resource_dir
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import distance_field, shortest_path


def length(layout, start, goal):
    res = shortest_path(rasterize(layout), start, goal)
    return None if res is None else res[1]


def test_the_four_layouts_ship():
    assert set(shipped_names()) >= {"fourroom", "antmaze", "deepmind", "fep"}


@pytest.mark.parametrize("name", ["fourroom", "antmaze", "deepmind", "fep"])
def test_provenance_schema_and_time_limits(name):
    venue = load_venue(name)
    meta = venue.layout.metadata
    assert meta["provenance"] and meta["licence"]
    assert venue.layout.approximation is (name == "fep")
    folder = resource_dir("layouts") / name
    front, _, _ = split_front_matter((folder / "layout.txt").read_text())
    schemas = resource_dir("schemas")
    jsonschema.validate(front, json.loads((schemas / "ascii-layout.schema.json").read_text()))
    jsonschema.validate(yaml.safe_load((folder / "tasks.yaml").read_text()),
                        json.loads((schemas / "tasks.schema.json").read_text()))
    for task in venue.tasks:
        test = task.test_layout(venue.layout)
        a_star = length(test, task.start, task.goal)
        assert a_star is not None, task.id
        # ~3x the test-time A* length at 1 m/s, rounded up to 10 s
        assert task.time_limit == math.ceil(3 * a_star / 10) * 10, task.id
        assert task.goal_radius > 0


@pytest.mark.parametrize("name", ["deepmind", "fep"])
def test_paper_tasks(name):
    venue = load_venue(name)
    t = {task.id: task for task in venue.tasks}
    assert [t[i].kind for i in ("T1", "T2", "T3", "T4", "T5")] == [
        "shortest", "shortest", "detour", "detour", "shortcut"]
    assert t["T1"].start != t["T2"].start and t["T1"].goal == t["T2"].goal
    assert t["T3"].start == t["T1"].start and t["T4"].start == t["T2"].start
    assert len({t[i].goal for i in t}) == 1  # one fixed goal
    lay = venue.layout
    # the shortcut door is closed in every task but T5
    shortcut = t["T5"].doors_opened[0]
    assert not lay.door(shortcut).is_open
    for i in ("T1", "T2", "T3", "T4"):
        assert not t[i].test_layout(lay).door(shortcut).is_open


@pytest.mark.parametrize("name", ["deepmind", "fep"])
def test_detour_door_is_not_the_only_way_in_and_detour_is_longer(name):
    venue = load_venue(name)
    lay = venue.layout
    for short, detour in (("T1", "T3"), ("T2", "T4")):
        ts, td = venue.task(short), venue.task(detour)
        assert td.doors_closed, detour
        blocked = td.test_layout(lay)
        assert not blocked.door(td.doors_closed[0]).is_open
        base = length(lay, ts.start, ts.goal)
        around = length(blocked, td.start, td.goal)
        assert around is not None, f"{name} {detour}: the blocked door must not be the only way in"
        assert around > base * 1.1, (name, detour, base, around)


@pytest.mark.parametrize("name", ["deepmind", "fep"])
def test_shortcut_is_at_least_25_percent_shorter(name):
    venue = load_venue(name)
    t5 = venue.task("T5")
    opened = length(t5.test_layout(venue.layout), t5.start, t5.goal)
    closed = length(venue.layout, t5.start, t5.goal)
    assert closed is not None and opened <= 0.75 * closed, (opened, closed)


def test_antmaze_goal_distances():
    venue = load_venue("antmaze")
    grid = venue.grid()
    # the start is in the bottom-left free map cell (6 x 6 m cells, 1 m outer wall)
    field = distance_field(grid, [venue.task("D20").start])
    free = grid.free_cells
    assert field[grid.free].max() > 80.0
    bl = free[(free[:, 0] + free[:, 1]).argmin()]
    sx, sy = venue.task("D20").start
    assert abs(grid.cell_to_world(bl)[0] - sx) <= 3 and abs(grid.cell_to_world(bl)[1] - sy) <= 3
    for target in (20, 40, 60, 80):
        task = venue.task(f"D{target}")
        assert task.kind == "distance" and task.start == (sx, sy)
        assert length(venue.layout, task.start, task.goal) == pytest.approx(target, abs=1.0)


def test_venue_grids_are_cached_per_task():
    venue = load_venue("fep")
    t5 = venue.task("T5")
    assert venue.grid(t5) is venue.grid(t5)
    assert venue.grid() is not venue.grid(t5)
    assert venue.grid(t5).n_free == venue.grid().n_free + 2  # the opened 2-cell shortcut door
