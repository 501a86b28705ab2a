"""GeoJSON messages number features from 1, as the importer numbers log rows, and add the
feature's id and name (stranger check s8, item 6: "feature 11" was the 12th feature, G)."""

from __future__ import annotations

import pytest

from snap_behav.errors import LayoutError
from snap_behav.layouts.geojson import parse_geojson


def _room(*extra: dict) -> dict:
    box = [[0, 0], [6, 0], [6, 4], [0, 4], [0, 0]]
    return {"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"role": "walkable"},
         "geometry": {"type": "Polygon", "coordinates": [box]}},
        {"type": "Feature", "properties": {"role": "start", "name": "S1"},
         "geometry": {"type": "Point", "coordinates": [1.5, 1.5]}},
        *extra]}


def _message(doc: dict) -> str:
    with pytest.raises(LayoutError) as err:
        parse_geojson(doc, source="plan.geojson")
    return str(err.value)


def test_third_feature_is_feature_3_with_its_name():
    goal = {"type": "Feature", "properties": {"role": "goal", "name": "G"},
            "geometry": {"type": "Point", "coordinates": [50.0, 1.5]}}
    assert _message(_room(goal)) == (
        "plan.geojson: feature 3 (name 'G'): field 'geometry': goal 'G' at (50.00, 1.50) lies "
        "inside a wall or outside the walkable area; expected a point on free floor")


def test_feature_without_name_is_named_by_number_and_id():
    bad = {"type": "Feature", "id": "f-9", "properties": {"role": "stairs"},
           "geometry": {"type": "Point", "coordinates": [1.0, 1.0]}}
    assert _message(_room(bad)).startswith(
        "plan.geojson: feature 3 (id f-9): field 'properties.role': unknown role 'stairs'")


def test_first_feature_is_feature_1():
    doc = _room()
    doc["features"][0] = {"type": "Thing"}
    assert _message(doc) == ("plan.geojson: feature 1: field 'type': expected a GeoJSON Feature "
                             "object")
