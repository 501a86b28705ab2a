"""A door must fill a gap in a wall (issue 20): a door standing in open floor, or leaning on one
wall only, is refused at load with one line naming the file, the feature and the field; every
shipped layout and generated plan keeps loading."""

from __future__ import annotations

import copy
import json

import pytest
from shapely.geometry import box

from snap_behav.catalog import load_venue, shipped_names
from snap_behav.layouts.ascii import parse_ascii
from snap_behav.layouts.generate import KINDS, spec_of
from snap_behav.layouts.geojson import load_geojson, parse_geojson
from snap_behav.layouts.model import check_doors_bridge_walls, door_wall_contacts
from tests.conftest import ascii_plan, refused
from tests.layouts.test_ascii_layout import MAP
from tests.layouts.test_geojson_layout import feat, imdf_sample, ll, poly, two_rooms


def test_contacts_count_the_separate_walls_a_footprint_touches():
    # a 10 x 4 m room with a 1 m wall at x in [5, 6] and a gap at y in [1, 2]
    walk = box(0, 0, 11, 4).difference(box(5, 0, 6, 1)).difference(box(5, 2, 6, 4))
    assert door_wall_contacts(walk, box(5, 1, 6, 2)) == 2          # in the gap
    assert door_wall_contacts(walk, box(2, 1.5, 3, 2.5)) == 0      # open floor
    assert door_wall_contacts(walk, box(0, 1.5, 1, 2.5)) == 1      # against the west wall
    assert door_wall_contacts(walk, box(5, 1.05, 6, 1.95)) == 2    # 5 cm short of each wall
    assert door_wall_contacts(walk, box(5, 1.3, 6, 1.7)) == 0      # 30 cm short: people pass


# --- ASCII -----------------------------------------------------------------------------------
OPEN_FLOOR = ascii_plan("hall", D="role: door, name: gate, open: false", S="role: start, name: S1",
                        G="role: goal, name: goal", rows="""
    #######
    #S....#
    #..D..#
    #....G#
    #######
    """)


def test_ascii_door_in_open_floor_is_refused_naming_line_column_and_letter():
    msg = refused(parse_ascii, OPEN_FLOOR, source="hall.txt")
    assert msg == ("hall.txt: line 10, column 4: field 'legend.D': door 'gate' stands in open "
                   "floor (touches no wall); expected a door to fill a gap in a wall, touching "
                   "walls on both sides"), msg


def test_ascii_door_leaning_on_one_wall_is_refused():
    text = OPEN_FLOOR.replace("#..D..#", "#....D#")
    msg = refused(parse_ascii, text, source="hall.txt")
    assert "door 'gate' touches a wall in one place only" in msg
    assert "field 'legend.D'" in msg


def test_ascii_door_in_its_gap_and_a_double_door_load():
    assert parse_ascii(MAP, source="tiny.txt").door("gate").geometry.area == 1.0
    double = MAP.replace("  D: {role: door, name: gate, open: false}",
                         "  D: {role: door, name: gate, open: false}\n"
                         "  E: {role: door, name: leaf, open: true}")
    double = double.replace("#S..#.#\n#...D.#\n#...#G#", "#S..#.#\n#...D.#\n#...E.#\n#...#G#")
    lay = parse_ascii(double, source="tiny.txt")
    assert {d.name for d in lay.doors} == {"gate", "leaf"}
    # one leaf of the double door alone would lean on one wall: checked as a pair, it passes
    walk = lay.walkable
    assert door_wall_contacts(walk, lay.door("gate").geometry) == 1
    assert door_wall_contacts(walk, lay.door("gate").geometry.union(
        lay.door("leaf").geometry)) == 2


# --- GeoJSON ---------------------------------------------------------------------------------
def test_geojson_door_in_open_floor_is_refused_naming_feature_and_id():
    doc = two_rooms()
    doc["features"][2] = feat("door", poly(1, 1, 2, 2), name="mid")
    doc["features"][2]["id"] = "d-7"
    msg = refused(parse_geojson, doc, source="two.geojson")
    assert msg.startswith("two.geojson: feature 3 (id d-7, name 'mid'): field 'geometry': "
                          "door 'mid' stands in open floor (touches no wall)"), msg


def test_geojson_door_drawn_as_a_line_in_open_floor_is_refused():
    doc = two_rooms()
    doc["features"][2] = feat("door", {"type": "LineString", "coordinates": [[2, 1], [2, 3]]},
                              name="mid")
    assert "door 'mid' stands in open floor" in refused(parse_geojson, doc, source="t.geojson")
    # the same line across the doorway loads (buffered to door_depth)
    doc["features"][2]["geometry"]["coordinates"] = [[5.5, 1], [5.5, 2]]
    lay = parse_geojson(doc, source="t.geojson", door_depth=1.0)
    assert lay.door("mid").geometry.area == pytest.approx(1.0)


def test_geojson_door_on_one_wall_only_is_refused():
    doc = two_rooms()
    doc["features"][2] = feat("door", poly(4, 2.5, 5, 3.5), name="mid")  # against the wall
    assert "door 'mid' touches a wall in one place only" in refused(
        parse_geojson, doc, source="t.geojson")


def test_geojson_door_overlapping_the_wall_edges_loads():
    doc = two_rooms()
    doc["features"][2] = feat("door", poly(4.8, 0.9, 6.2, 2.1), name="mid")  # drawn generously
    assert parse_geojson(doc, source="t.geojson").door("mid").is_open


def _turned_office(door: tuple, decimals: int, angle: float = 37.0) -> dict:
    """A 12 x 20 m floor split by a 0.3 m wall at y in [9.7, 10]; one door box; everything
    turned by ``angle`` deg about (0, 0), moved far from the origin and rounded to
    ``decimals`` decimals, as a CAD export writes it (the walkable and the door are turned
    separately)."""
    from shapely import affinity
    from shapely.geometry import mapping

    def place(g):
        return affinity.translate(affinity.rotate(g, angle, origin=(0, 0)), 2300.0, -4100.0)

    def rnd(o):
        if isinstance(o, float):
            return round(o, decimals)
        if isinstance(o, list | tuple):
            return [rnd(v) for v in o]
        if isinstance(o, dict):
            return {k: rnd(v) for k, v in o.items()}
        return o

    walk = box(0, 0, 12, 20).difference(box(0, 9.7, 12, 10.0))
    return {"type": "FeatureCollection", "properties": {"name": "turned"},
            "features": rnd(json.loads(json.dumps([
                feat("walkable", mapping(place(walk))),
                feat("door", mapping(place(box(*door))), name="r1_door")])))}


@pytest.mark.parametrize("decimals", [4, 9])
def test_turned_door_filling_its_gap_exactly_loads(decimals):
    # the door is exactly the 1.2 x 0.3 m gap; turned separately from the walkable, the two meet
    # along sub-micron cracks that used to count as wall and join both jambs into one contact
    doc = _turned_office((5.0, 9.7, 6.2, 10.0), decimals)
    lay = parse_geojson(doc, source="turned.geojson")
    assert door_wall_contacts(lay.walkable, lay.door("r1_door").geometry) == 2
    # the same door at 0 deg, for reference
    flat = parse_geojson(_turned_office((5.0, 9.7, 6.2, 10.0), decimals, 0.0), source="flat")
    assert door_wall_contacts(flat.walkable, flat.door("r1_door").geometry) == 2


@pytest.mark.parametrize("decimals", [4, 9])
def test_turned_door_touching_one_wall_only_is_still_refused(decimals):
    # a 1.2 x 1 m door standing on the wall's south face, out in room R1: one contact only
    doc = _turned_office((5.0, 8.7, 6.2, 9.7), decimals)
    msg = refused(parse_geojson, doc, source="turned.geojson")
    assert msg == ("turned.geojson: feature 2 (name 'r1_door'): field 'geometry': door "
                   "'r1_door' touches a wall in one place only; expected a door to fill a gap "
                   "in a wall, touching walls on both sides"), msg


# --- IMDF ------------------------------------------------------------------------------------
def test_imdf_opening_in_the_middle_of_a_unit_is_refused(tmp_path):
    doc = imdf_sample()
    op = doc["features"][5]
    assert op["feature_type"] == "opening"
    op["geometry"]["coordinates"] = [ll(-6, 2.5), ll(-4, 2.5)]  # inside shop_a
    p = tmp_path / "venue.geojson"
    p.write_text(json.dumps(doc))
    msg = refused(load_geojson, p)
    assert (f"{p}: feature 6 (id o1, name 'door_a'): field 'geometry': door 'door_a' stands "
            "in open floor") in msg


def test_imdf_entrance_on_the_outline_is_kept_without_the_wall_check():
    doc = copy.deepcopy(imdf_sample())
    ent = copy.deepcopy(doc["features"][5])
    ent.update(id="o9")
    ent["properties"] = dict(ent["properties"], name={"en": "entrance"})
    ent["geometry"]["coordinates"] = [ll(-9, -5), ll(-7, -5)]  # on the level's south edge
    doc["features"].insert(7, ent)
    lay = parse_geojson(doc, source="venue.geojson")
    assert "entrance" in {d.name for d in lay.doors}
    assert lay.metadata["imdf_entrances"] == ["entrance"]


# --- everything shipped or generated still loads --------------------------------------------
def _check(layout) -> None:
    check_doors_bridge_walls(layout.walkable, [(d.name, d.geometry, d.name, "geometry")
                                               for d in layout.doors], layout.name)


@pytest.mark.parametrize("name", shipped_names())
def test_every_shipped_layout_loads_and_its_doors_fill_gaps(name):
    lay = load_venue(name).layout
    _check(lay)
    for d in lay.doors:
        assert door_wall_contacts(lay.walkable, d.geometry) >= 2, d.name


@pytest.mark.parametrize("kind", KINDS)
def test_generated_plans_pass_the_door_rule(kind):
    # the generator's own grid check (check_doors) is stricter; the file rule agrees with it,
    # on a turned plan too (benchmarks/fuzz_inputs.py --doors covers every suite plan)
    for spec in (spec_of(kind, 3000), spec_of(kind, 3001, "random")):
        _check(load_venue(spec).layout)


def test_layout_written_by_the_generator_loads_back(tmp_path):
    from snap_behav.layouts.generate import write_venue

    venue = load_venue(spec_of(KINDS[0], 3002, "random"))
    path, _ = write_venue(venue.layout, venue.tasks, tmp_path / "plan.geojson")
    back = load_venue(path)
    assert [d.name for d in back.layout.doors] == [d.name for d in venue.layout.doors]
