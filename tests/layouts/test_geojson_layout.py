"""GeoJSON (local metres) and IMDF (lon/lat) floorplans: known plans, round trips, bad input."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from shapely.geometry import box

from snap_behav.catalog import load_layout_file, load_venue
from snap_behav.errors import LayoutError
from snap_behav.layouts.geojson import (
    layout_to_geojson,
    load_geojson,
    local_to_lonlat,
    parse_geojson,
    write_geojson,
)
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import shortest_path


def feat(role, geom, **props):
    return {"type": "Feature", "properties": {"role": role, **props}, "geometry": geom}


def poly(x0, y0, x1, y1):
    return {"type": "Polygon",
            "coordinates": [[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]]}


def pt(x, y):
    return {"type": "Point", "coordinates": [x, y]}


def two_rooms():
    """Two 5 x 4 m rooms joined by a 1 m doorway in a 1 m wall at x in [5, 6]."""
    return {"type": "FeatureCollection",
            "properties": {"name": "two_rooms", "provenance": "test", "approximation": True},
            "features": [
                feat("walkable", poly(0, 0, 11, 4)),
                feat("obstacle", poly(5, 0, 6, 4)),
                feat("door", poly(5, 1, 6, 2), name="mid", open=True),
                feat("start", pt(1.5, 2.5), name="S1"),
                feat("goal", pt(9.5, 2.5), name="goal"),
                feat("region", poly(6, 0, 11, 4), name="east_room"),
            ]}


def test_known_plan():
    lay = parse_geojson(two_rooms(), source="two.geojson")
    assert lay.name == "two_rooms" and lay.approximation
    assert lay.walkable.area == pytest.approx(11 * 4 - 4 + 1)
    assert lay.point("S1") == (1.5, 2.5)
    assert "east_room" in lay.regions
    res = shortest_path(rasterize(lay), lay.point("S1"), lay.point("goal"))
    assert res is not None and res[1] >= 8.0
    closed = lay.with_doors(mid=False)
    assert shortest_path(rasterize(closed), lay.point("S1"), lay.point("goal")) is None


def test_round_trip_through_file(tmp_path):
    lay = parse_geojson(two_rooms(), source="two.geojson")
    p = write_geojson(lay, tmp_path / "two.geojson")
    back = load_layout_file(p)
    assert back.walkable.symmetric_difference(lay.walkable).area < 1e-9
    assert back.points == lay.points
    assert [(d.name, d.is_open) for d in back.doors] == [(d.name, d.is_open) for d in lay.doors]
    assert back.door("mid").geometry.equals(lay.door("mid").geometry)
    assert back.regions["east_room"].equals(lay.regions["east_room"])
    assert np.array_equal(rasterize(back).free, rasterize(lay).free)


def test_shipped_ascii_layout_round_trips_through_geojson(tmp_path):
    venue = load_venue("deepmind")
    p = write_geojson(venue.layout, tmp_path / "deepmind.geojson")
    back = load_geojson(p)
    assert np.array_equal(rasterize(back).free, venue.grid().free)
    assert back.points == venue.layout.points


def test_door_as_line_is_buffered():
    doc = two_rooms()
    doc["features"][2] = feat("door", {"type": "LineString", "coordinates": [[5.5, 1], [5.5, 2]]},
                              name="mid")
    lay = parse_geojson(doc, source="two.geojson", door_depth=1.0)
    assert lay.door("mid").geometry.area == pytest.approx(1.0)


def _bad(doc, match, **kw):
    with pytest.raises(LayoutError, match=match):
        parse_geojson(doc, source="plan.geojson", **kw)


def test_unclosed_ring():
    doc = two_rooms()
    doc["features"][0]["geometry"]["coordinates"][0].pop()
    _bad(doc, r"plan.geojson: feature 1: field 'geometry.coordinates': outer ring is not closed")


def test_self_intersecting_polygon():
    doc = two_rooms()
    doc["features"][1]["geometry"] = {
        "type": "Polygon", "coordinates": [[[5, 0], [6, 4], [6, 0], [5, 4], [5, 0]]]}
    _bad(doc, r"feature 2: field 'geometry': invalid polygon \(Self-intersection")


def test_unknown_and_missing_role():
    doc = two_rooms()
    doc["features"][5]["properties"]["role"] = "stairs"
    _bad(doc, r"feature 6 \(name 'east_room'\): field 'properties.role': unknown role "
              r"'stairs'; expected one of")
    doc["features"][5]["properties"].pop("role")
    _bad(doc, r"feature 6 \(name 'east_room'\): field 'properties.role': unknown role None")


def test_door_touching_no_walkable_area():
    doc = two_rooms()
    doc["features"][2]["geometry"] = poly(20, 20, 21, 21)
    _bad(doc, r"feature 3 \(name 'mid'\): field 'geometry': door 'mid' touches no walkable area")


def test_start_and_goal_inside_walls():
    doc = two_rooms()
    doc["features"][3]["geometry"] = pt(5.5, 3.5)  # inside the dividing wall
    _bad(doc, r"feature 4 \(name 'S1'\): field 'geometry': start 'S1' at \(5.50, 3.50\) "
              r"lies inside a wall")
    doc = two_rooms()
    doc["features"][4]["geometry"] = pt(30, 30)
    _bad(doc, r"feature 5 .*goal 'goal' .* outside the walkable area")


def test_wrong_geometry_type_and_no_walkable():
    doc = two_rooms()
    doc["features"][3]["geometry"] = poly(1, 1, 2, 2)
    _bad(doc, r"feature 4 \(name 'S1'\): field 'geometry.type': expected geometry type Point")
    doc = two_rooms()
    doc["features"] = doc["features"][1:]
    _bad(doc, "no feature with role 'walkable'")
    _bad({"type": "Feature"}, "expected a GeoJSON FeatureCollection")


def test_not_json(tmp_path):
    p = tmp_path / "x.geojson"
    p.write_text("{not json")
    with pytest.raises(LayoutError, match="x.geojson: not valid JSON"):
        load_geojson(p)


# ---- IMDF --------------------------------------------------------------------------------
LON0, LAT0 = 103.8336, 1.3071  # Scotts Road, Singapore
M_PER_DEG = math.radians(1.0) * 6_371_008.8


def ll(x, y):
    """Local metres about (LON0, LAT0) -> lon/lat (the inverse of the loader's projection)."""
    return [LON0 + x / (M_PER_DEG * math.cos(math.radians(LAT0))), LAT0 + y / M_PER_DEG]


def llpoly(x0, y0, x1, y1):
    return {"type": "Polygon", "coordinates": [[ll(x0, y0), ll(x1, y0), ll(x1, y1), ll(x0, y1),
                                                ll(x0, y0)]]}


def imdf_sample():
    """A hand-written IMDF level: a 20 x 10 m floor, a corridor unit and two shop units."""
    lvl = "11111111-1111-1111-1111-111111111111"

    def unit(i, cat, rect, name):
        return {"id": f"u{i}", "type": "Feature", "feature_type": "unit",
                "geometry": llpoly(*rect),
                "properties": {"category": cat, "level_id": lvl, "name": {"en": name}}}

    def opening(i, a, b, name):
        return {"id": f"o{i}", "type": "Feature", "feature_type": "opening",
                "geometry": {"type": "LineString", "coordinates": [ll(*a), ll(*b)]},
                "properties": {"category": "pedestrian", "level_id": lvl, "name": {"en": name}}}

    return {"type": "FeatureCollection", "features": [
        {"id": lvl, "type": "Feature", "feature_type": "level", "geometry": llpoly(-10, -5, 10, 5),
         "properties": {"ordinal": 0, "category": "unspecified", "outdoor": False,
                        "name": {"en": "Level 1"}}},
        unit(1, "walkway", (-10, -5, 10, 0), "corridor"),
        unit(2, "room", (-10, 0, 0, 5), "shop_a"),
        unit(3, "room", (0, 0, 10, 5), "shop_b"),
        unit(4, "structure", (8, -5, 10, 0), "core"),
        opening(1, (-6, 0), (-4, 0), "door_a"),
        opening(2, (4, 0), (6, 0), "door_b"),
        {"type": "Feature", "properties": {"role": "start", "name": "S1"}, "geometry":
         {"type": "Point", "coordinates": ll(-5, 2.5)}},
        {"type": "Feature", "properties": {"role": "goal", "name": "goal"}, "geometry":
         {"type": "Point", "coordinates": ll(5, 2.5)}},
    ]}


def test_imdf_projected_shifted_and_georeferenced(tmp_path):
    p = tmp_path / "venue.geojson"
    p.write_text(json.dumps(imdf_sample()))
    lay = load_geojson(p)
    assert lay.metadata["format"] == "imdf"
    # the level outline's lower-left is shifted to (0, 0); walls (0.3 m) line its inside
    assert lay.metadata["extent"] == pytest.approx([0.0, 0.0, 20.0, 10.0], abs=0.01)
    assert lay.bounds == pytest.approx((0.15, 0.15, 19.85, 9.85), abs=0.01)
    # S1 was at local (-5, 2.5) about the plan centre (0, 0) -> (5, 7.5) after the shift
    assert lay.point("S1") == pytest.approx((5.0, 7.5), abs=0.01)
    assert {d.name for d in lay.doors} == {"door_a", "door_b"}
    assert {"shop_a", "shop_b", "corridor"} <= set(lay.regions)
    back = local_to_lonlat(lay, np.array(lay.point("goal")))
    assert back == pytest.approx(ll(5, 2.5), abs=1e-9)
    grid = rasterize(lay)
    assert not grid.is_free_xy([(19.0, 2.5)])[0]  # the 'structure' unit is not walkable
    # shop_a -> corridor -> shop_b through the two openings; walls between units hold
    res = shortest_path(grid, lay.point("S1"), lay.point("goal"))
    assert res is not None and res[1] > 10.0 + 2 * 2.0
    shut = lay.with_doors(door_b=False)
    assert shortest_path(rasterize(shut), lay.point("S1"), lay.point("goal")) is None


def test_imdf_bad_feature_type_and_level():
    doc = imdf_sample()
    doc["features"][1]["feature_type"] = "corridor"
    _bad(doc, r"feature 2 \(id u1, name 'corridor'\): field 'feature_type': unknown IMDF "
              r"feature_type 'corridor'")
    _bad(imdf_sample(), r"field 'level': no IMDF level with ordinal or id 3", level=3)
    doc = copy.deepcopy(imdf_sample())
    doc["features"][2]["geometry"]["coordinates"][0].pop()
    _bad(doc, r"feature 3 \(id u2\b.*\): .*outer ring is not closed")


def test_layout_to_geojson_is_plain_json():
    doc = layout_to_geojson(load_venue("fep").layout)
    assert json.loads(json.dumps(doc)) == json.loads(json.dumps(doc))
    assert doc["properties"]["approximation"] is True
    assert {f["properties"]["role"] for f in doc["features"]} == {
        "walkable", "door", "start", "goal", "region"}
    assert box(*load_venue("fep").layout.bounds).area > 0


def split_archive(folder):
    """Write imdf_sample() as an IMDF archive: one file per feature type, starts in snap.geojson."""
    folder.mkdir()
    by_type: dict[str, list] = {}
    for f in imdf_sample()["features"]:
        ft = f.get("feature_type", "snap")
        g = {k: v for k, v in f.items() if k != "feature_type"}
        by_type.setdefault(ft, []).append(g)
    for ft, feats in by_type.items():
        (folder / f"{ft}.geojson").write_text(
            json.dumps({"type": "FeatureCollection", "features": feats}))
    return folder


def test_imdf_archive_folder_and_zip(tmp_path):
    import zipfile

    single = parse_geojson(imdf_sample(), source="venue.geojson")
    folder = split_archive(tmp_path / "venue")
    (folder / "tasks.yaml").write_text("tasks:\n  - {id: T1, start: S1, goal: goal}\n")
    venue = load_venue(folder)
    assert venue.layout.walkable.symmetric_difference(single.walkable).area < 1e-9
    assert venue.task("T1").start == pytest.approx(single.point("S1"))
    zpath = tmp_path / "venue.zip"
    with zipfile.ZipFile(zpath, "w") as z:
        for p in folder.glob("*.geojson"):
            z.write(p, f"venue/{p.name}")
    zipped = load_layout_file(zpath, wall_thickness=0.3)
    assert zipped.walkable.symmetric_difference(single.walkable).area < 1e-9
    bad = tmp_path / "other.zip"
    with zipfile.ZipFile(bad, "w") as z:
        z.writestr("readme.txt", "no plan here")
    with pytest.raises(LayoutError, match="other.zip: expected an IMDF archive"):
        load_layout_file(bad)
