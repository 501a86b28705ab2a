"""ASCII maps: parsing, the one frame flip, and every bad-input case of the format."""

from __future__ import annotations

import numpy as np
import pytest

from snap_behav.catalog import check_tasks_reachable, load_venue
from snap_behav.errors import LayoutError
from snap_behav.layouts.ascii import file_row_to_grid_row, layout_to_ascii, load_ascii, parse_ascii
from snap_behav.layouts.tasks import parse_tasks
from snap_behav.spatial.grid import rasterize
from tests.conftest import ascii_plan

MAP = ascii_plan("tiny", D="role: door, name: gate, open: false", S="role: start, name: S1",
                 G="role: goal, name: goal", rows="""
    #######
    #S..#.#
    #...D.#
    #...#G#
    #######
    """)


def test_plain_map_without_header_loads_both_alphabets():
    a = parse_ascii("#####\n#...#\n#####\n", source="a.txt")
    b = parse_ascii("11111\n10001\n11111\n", source="b.txt")
    assert a.walkable.equals(b.walkable)
    assert a.walkable.area == pytest.approx(3.0)
    assert a.name == "a"


def test_frame_flip_point_cell_and_back():
    lay = parse_ascii(MAP, source="tiny.txt")
    grid = rasterize(lay)
    # 'S' is on file line 1 (0 = top) column 1 of a 5-line map -> grid row 3, world y = 3.5
    assert file_row_to_grid_row(1, 5) == 3
    assert lay.point("S1") == (1.5, 3.5)
    rc = grid.world_to_cell(np.array(lay.point("S1")))
    assert tuple(rc) == (3, 1)
    assert tuple(grid.cell_to_world(rc)) == (1.5, 3.5)
    # 'G' on file line 3 -> grid row 1
    assert tuple(grid.world_to_cell(np.array(lay.point("goal")))) == (1, 5)
    # the flip round-trips through the writer
    assert layout_to_ascii(grid.free).splitlines()[1] == "#...#.#"


def test_doors_closed_are_walls_and_can_be_opened():
    lay = parse_ascii(MAP, source="tiny.txt")
    assert not lay.door("gate").is_open
    assert not rasterize(lay).is_free_xy([lay.door("gate").centre])[0]
    opened = lay.with_doors(gate=True)
    assert rasterize(opened).is_free_xy([opened.door("gate").centre])[0]
    assert not lay.door("gate").is_open  # the original is unchanged (immutable)


def test_ragged_rows_name_the_line(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("#####\n#...#\n####\n")
    with pytest.raises(LayoutError, match=r"bad.txt: line 3: ragged row: 4 characters, expected 5"):
        load_ascii(p)


def test_unknown_symbol_names_line_and_column(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("---\nname: x\n---\n#####\n#.X.#\n#####\n")
    with pytest.raises(LayoutError, match=r"line 5: unknown symbol 'X' at column 3"):
        load_ascii(p)


@pytest.mark.parametrize("legend, expect", [
    ("  '#': {role: start}", "legend keys must be single letters"),
    ("  S: {role: stairs}", "needs role one of"),
    ("  SS: {role: start}", "legend keys must be single letters"),
])
def test_bad_legend(legend, expect):
    with pytest.raises(LayoutError, match=expect):
        parse_ascii(f"---\nlegend:\n{legend}\n---\n###\n#.#\n###\n", source="m.txt")


def test_unclosed_front_matter_and_empty_map():
    with pytest.raises(LayoutError, match="never closed"):
        parse_ascii("---\nname: x\n###\n", source="m.txt")
    with pytest.raises(LayoutError, match="no free cell"):
        parse_ascii("###\n###\n", source="m.txt")


def test_start_inside_wall_names_task_and_field():
    lay = parse_ascii(MAP, source="tiny.txt")
    doc = {"tasks": [{"id": "T1", "start": [0.5, 0.5], "goal": "goal"}]}
    with pytest.raises(LayoutError,
                       match=r"t.yaml: task T1: field 'start': start .* inside a wall"):
        parse_tasks(doc, lay, source="t.yaml")


def test_unreachable_goal_names_task(tmp_path):
    lay = parse_ascii(MAP, source="tiny.txt")  # the gate is closed: goal room sealed
    tasks = parse_tasks({"tasks": [{"id": "T1", "start": "S1", "goal": "goal"}]}, lay, "t.yaml")
    with pytest.raises(LayoutError, match=r"task T1: field 'goal': goal .* unreachable"):
        check_tasks_reachable(lay, tasks, "t.yaml")
    # the same through a folder (layout + tasks)
    (tmp_path / "layout.txt").write_text(MAP)
    (tmp_path / "tasks.yaml").write_text("tasks:\n  - {id: T1, start: S1, goal: goal}\n")
    with pytest.raises(LayoutError, match="unreachable"):
        load_venue(tmp_path)
    (tmp_path / "tasks.yaml").write_text(
        "tasks:\n  - {id: T1, start: S1, goal: goal, doors_opened: [gate]}\n")
    assert load_venue(tmp_path).task("T1").doors_opened == ("gate",)


def test_unknown_door_and_kind_in_tasks():
    lay = parse_ascii(MAP, source="tiny.txt")
    with pytest.raises(LayoutError, match=r"field 'doors_closed': unknown door 'west'"):
        parse_tasks({"tasks": [{"id": "T1", "start": "S1", "goal": "goal",
                                "doors_closed": ["west"]}]}, lay, "t.yaml")
    with pytest.raises(LayoutError, match=r"field 'kind'"):
        parse_tasks({"tasks": [{"id": "T1", "start": "S1", "goal": "goal", "kind": "maze"}]},
                    lay, "t.yaml")


def test_unknown_door_error_lists_the_doors_in_number_order():
    # a plan with doors door1, door2 and door10: listed 1, 2, 10 (not 1, 10, 2)
    from dataclasses import replace

    lay = parse_ascii(MAP, source="tiny.txt")
    gate = lay.door("gate")
    lay = replace(lay, doors=tuple(replace(gate, name=n) for n in ("door10", "door2", "door1")))
    with pytest.raises(LayoutError, match=r"the layout's doors are \['door1', 'door2', 'door10'\]"):
        parse_tasks({"tasks": [{"id": "T1", "start": "S1", "goal": "goal",
                                "doors_closed": ["door99"]}]}, lay, "t.yaml")
