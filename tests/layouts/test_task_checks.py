"""Task checks against the 1 m grid (stranger check s8, items 3 and 4).

Item 3: an unreachable goal names the open doors the grid closes, the cell size and the fix;
``layouts show`` still draws such a plan (warnings, exit 1); starts and goals get different
markers. Item 4: a detour / shortcut that changes no door is refused; a door change that does
nothing (a no-op door, a door off the shortest route) is a warning, printed by ``layouts show``
and listed in the report's caveats.
"""

from __future__ import annotations

import pytest
import shapely
import shapely.affinity as aff

from snap_behav.catalog import UnreachableTaskError, check_tasks_reachable, load_venue
from snap_behav.cli import main
from snap_behav.errors import LayoutError
from snap_behav.layouts.model import Door, Layout
from snap_behav.layouts.taskcheck import grid_closed_doors
from snap_behav.layouts.tasks import Task
from snap_behav.report.caveats import CaveatInputs, data_caveats
from snap_behav.spatial.grid import rasterize
from tests.conftest import ascii_plan

#: Two 4 x 3 m rooms drawn at 0.5 m per character; the door between them is one character,
#: 0.5 m wide: the 1 m grid closes it.
HALF = ascii_plan("half", cell_size=0.5, D="role: door, name: narrow", S="role: start, name: S1",
                  G="role: goal, name: G", rows="""
    ###################
    #........#........#
    #........#........#
    #...S....D....G...#
    #........#........#
    #........#........#
    ###################
    """)

#: Rooms S (west) and G (east) joined by door 'mid'; both open onto a corridor below through
#: 'west' and 'east'; 'spare' (closed in training) also joins the G room to the corridor.
THREE = ascii_plan("three", A="role: door, name: mid", B="role: door, name: west",
                   C="role: door, name: east", E="role: door, name: spare, open: false",
                   S="role: start, name: S1", G="role: goal, name: G", rows="""
    #############
    #.....#.....#
    #..S..A..G..#
    #.....#.....#
    ###B#####C#E#
    #...........#
    #############
    """)


def _folder(tmp_path, plan: str, tasks: str):
    (tmp_path / "plan.txt").write_text(plan)
    (tmp_path / "tasks.yaml").write_text("tasks:\n" + tasks)
    return tmp_path


# --- item 3: doors the grid closes ------------------------------------------------------------
def test_unreachable_goal_names_the_door_the_grid_closes(tmp_path):
    folder = _folder(tmp_path, HALF, "  - {id: T1, start: S1, goal: G}\n")
    with pytest.raises(UnreachableTaskError) as err:
        load_venue(folder)
    assert str(err.value) == (
        f"{folder / 'tasks.yaml'}: task T1: field 'goal': goal (7.25, 1.75) is unreachable from "
        "start (2.25, 1.75) on the test-time layout (doors closed: [], opened: []): the 1 m "
        "grid closes the open door(s) 'narrow' (0.50 m wide): no free-cell path crosses them; "
        "expected doors about 2 cells wide (2 m): widen their footprints (narrower doors close "
        "at some angles to the grid; the grid is 1 m for every layout format, the SNAP agent's "
        "states)")
    assert err.value.venue.layout.name == "half" and [t.id for t in err.value.venue.tasks] == [
        "T1"]


def _turned_rooms(width: float, deg: float = 37.0) -> Layout:
    """Two 10 x 5 m rooms, a 0.3 m wall between them with one door ``width`` m wide, turned by
    ``deg`` and moved far from the origin (as the stranger's office plan was)."""
    rooms = shapely.union_all([shapely.box(0, 0, 10, 5), shapely.box(0, 5.3, 10, 10.3)])
    door = shapely.box(5 - width / 2, 5, 5 + width / 2, 5.3)

    def move(g):
        return aff.translate(aff.rotate(g, deg, origin=(0, 0)), 2300.0, -4100.0)

    return Layout("turned", move(rooms.union(door)), (Door("r1_door", move(door)),),
                  {"S": move(shapely.Point(5, 2)).coords[0],
                   "G": move(shapely.Point(5, 8)).coords[0]})


def test_turned_door_of_real_width_closes_and_is_named():
    lay = _turned_rooms(1.2)
    task = Task("S1", lay.points["S"], lay.points["G"])
    assert [d.name for d in grid_closed_doors(lay, rasterize(lay))] == ["r1_door"]
    with pytest.raises(UnreachableTaskError, match=r"task S1: field 'goal': .* the 1 m grid "
                       r"closes the open door\(s\) 'r1_door' \(1.20 m wide\): no free-cell path "
                       r"crosses them; expected doors about 2 cells wide \(2 m\)"):
        check_tasks_reachable(lay, (task,), "turned")


def test_turned_door_two_cells_wide_stays_open():
    lay = _turned_rooms(2.0)
    assert grid_closed_doors(lay, rasterize(lay)) == []
    check_tasks_reachable(lay, (Task("S1", lay.points["S"], lay.points["G"]),), "turned")


@pytest.mark.parametrize("deg", [0.0, 9.0, 23.0, 37.0, 45.0, 61.0, 80.0])
@pytest.mark.parametrize("width", [0.8, 1.2, 1.5])
def test_a_closed_door_is_named_exactly_when_the_grid_splits(deg, width):
    from scipy import ndimage

    lay = _turned_rooms(width, deg)
    grid = rasterize(lay)
    pieces = ndimage.label(grid.free)[1]
    assert (grid_closed_doors(lay, grid) != []) == (pieces > 1)


#: Two rooms at 0.5 m per character joined by a 0.5 m door (closed by the grid) and, 3 m away,
#: a 2.5 m one.
TWO_DOORS = ascii_plan("twodoors", cell_size=0.5, D="role: door, name: narrow",
                       W="role: door, name: wide", S="role: start, name: S1",
                       G="role: goal, name: G", rows="""
    ###################
    #........#........#
    #...S....D....G...#
    #........#........#
    #........#........#
    #........#........#
    #........#........#
    #........#........#
    #........#........#
    #........W........#
    #........W........#
    #........W........#
    #........W........#
    #........W........#
    #........#........#
    ###################
    """)


def test_a_door_the_grid_closes_is_named_even_when_another_joins_the_rooms(tmp_path):
    folder = _folder(tmp_path, TWO_DOORS, "  - {id: T1, start: S1, goal: G}\n")
    lay = load_venue(folder).layout  # reachable through 'wide'
    assert [d.name for d in grid_closed_doors(lay, rasterize(lay))] == ["narrow"]


@pytest.mark.parametrize("spec", ["deepmind", "fep", "gen:maze:3004:random",
                                  "gen:office:1005:random", "gen:maze:1003:random"])
def test_shipped_and_turned_suite_plans_have_no_grid_closed_door(spec):
    # the three suite plans are turned; slivers at their door jambs were once taken for sides
    lay = load_venue(spec).layout
    assert grid_closed_doors(lay, rasterize(lay)) == []


def test_unreachable_because_the_closed_doors_leave_no_route(tmp_path):
    folder = _folder(tmp_path, THREE, "  - {id: X, kind: detour, start: S1, goal: G, "
                                      "doors_closed: [mid, west]}\n")
    with pytest.raises(UnreachableTaskError) as err:
        load_venue(folder)
    assert str(err.value).endswith(
        "(doors closed: ['mid', 'west'], opened: []): the test-time free area itself has no "
        "route between them; expected the doors closed at test time to leave one")


def test_layouts_show_draws_a_plan_whose_task_fails(tmp_path, capsys):
    plan = tmp_path / "plan"
    plan.mkdir()
    folder = _folder(plan, HALF, "  - {id: T1, start: S1, goal: G}\n"
                                 "  - {id: T2, start: G, goal: S1}\n")
    png = tmp_path / "half.png"
    assert main(["layouts", "show", str(folder), "--out", str(png)]) == 1
    assert png.stat().st_size > 1000
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3, err
    assert err[0].startswith(f"warning: {folder / 'tasks.yaml'}: task T1: field 'goal': goal ")
    assert err[1].startswith(f"warning: {folder / 'tasks.yaml'}: task T2: field 'goal': goal ")
    assert "the 1 m grid closes the open door(s) 'narrow'" in err[1]
    assert err[2] == (f"error: {folder / 'tasks.yaml'}: drew {png}, but 2 of 2 task(s) fail (the "
                      "warnings above); no other command accepts this plan until they are fixed")
    # with --task the failing task's doors are drawn, without an A* path
    assert main(["layouts", "show", str(folder), "--task", "T1", "--out", str(png)]) == 1


def test_goal_and_starts_get_different_markers(tmp_path):
    from snap_behav.plots.layout import point_kinds

    folder = _folder(tmp_path, THREE, "  - {id: T1, start: S1, goal: G}\n")
    # 'G' does not start with "goal": it is a goal because a task ends there
    assert point_kinds(load_venue(folder)) == {"S1": "start", "G": "goal"}
    import matplotlib.pyplot as plt

    from snap_behav.plots.layout import plot_task

    fig, ax = plt.subplots()
    plot_task(load_venue(folder), None, ax)
    markers = {c.get_label(): c.get_paths()[0].vertices.shape for c in ax.collections
               if c.get_label() in ("start", "goal")}
    plt.close(fig)
    assert set(markers) == {"start", "goal"} and markers["start"] != markers["goal"]


# --- item 4: door changes that change nothing ----------------------------------------------
@pytest.mark.parametrize(("task", "message"), [
    ("{id: X, kind: detour, start: S1, goal: G, doors_closed: [spare]}",
     "task X: field 'doors_closed': door 'spare' is already closed in the training layout, so "
     "task X (detour) changes no door at test time; expected a door that is open in training "
     "(the open doors: ['east', 'mid', 'west'])"),
    ("{id: X, kind: shortcut, start: S1, goal: G, doors_opened: [mid]}",
     "task X: field 'doors_opened': door 'mid' is already open in the training layout, so task "
     "X (shortcut) changes no door at test time; expected a door that is closed in training "
     "(the closed doors: ['spare'])"),
    ("{id: X, kind: detour, start: S1, goal: G}",
     "task X: field 'doors_closed': a detour task closes a door at test time, but task X lists "
     "none; expected doors_closed to name a door that is open in training (those doors: "
     "['east', 'mid', 'west'])"),
])
def test_task_that_changes_no_door_is_refused(tmp_path, task, message):
    folder = _folder(tmp_path, THREE, f"  - {task}\n")
    with pytest.raises(LayoutError) as err:
        load_venue(folder)
    assert str(err.value) == f"{folder / 'tasks.yaml'}: {message}"


TASKS_THREE = """  - {id: T1, start: S1, goal: G}
  - {id: D1, kind: detour, start: S1, goal: G, doors_closed: [mid]}
  - {id: D2, kind: detour, start: S1, goal: G, doors_closed: [east]}
  - {id: D3, kind: detour, start: S1, goal: G, doors_closed: [mid, spare]}
  - {id: C1, kind: shortcut, start: S1, goal: G, doors_opened: [spare]}
"""
WARNINGS_THREE = [
    "three task D2 (detour): closing 'east' leaves the A* length from start to goal at its "
    "training value (6.0 m): the door(s) lie off the shortest route, so the task measures no "
    "detour",
    "three task D3 (detour): doors_closed door 'spare' is already closed in the training layout; "
    "that change does nothing",
    "three task C1 (shortcut): opening 'spare' leaves the A* length from start to goal at its "
    "training value (6.0 m): the door(s) lie off the shortest route, so the task measures no "
    "shortcut",
]


def test_door_changes_that_do_nothing_are_warned(tmp_path, capsys):
    folder = _folder(tmp_path, THREE, TASKS_THREE)
    venue = load_venue(folder)
    assert [w for _, w in venue.warnings] == WARNINGS_THREE
    assert [t for t, _ in venue.warnings] == ["D2", "D3", "C1"]  # D1 lengthens the route
    assert venue.warning_lines(venue.select("T1,D1,C1")) == [f"warning: {WARNINGS_THREE[2]}"]
    assert main(["layouts", "show", str(folder), "--out", str(tmp_path / "t.png")]) == 0
    assert capsys.readouterr().err.splitlines() == [f"warning: {w}" for w in WARNINGS_THREE]


def test_report_caveats_list_the_door_changes_that_do_nothing():
    cav = data_caveats(CaveatInputs(trials=None, task_warnings=WARNINGS_THREE[:1]))
    assert cav == ["1 door change(s) of the compared tasks change nothing, so those tasks' "
                   "detour / shortcut rates measure no detour or shortcut: "
                   + WARNINGS_THREE[0] + "."]
    assert data_caveats(CaveatInputs(trials=None)) == []
