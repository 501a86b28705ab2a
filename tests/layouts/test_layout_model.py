"""The Layout model: immutability, doors as walls, metadata."""

from __future__ import annotations

import dataclasses

import pytest
from shapely.geometry import box

from snap_behav.errors import LayoutError
from snap_behav.layouts.model import Door, Layout


def make() -> Layout:
    walk = box(0, 0, 10, 2)
    return Layout("corridor", walk, (Door("d", box(4, 0, 5, 2), is_open=True),),
                  {"a": (1, 1), "goal": (9, 1)}, {}, {"provenance": "test"})


def test_immutable():
    lay = make()
    with pytest.raises(dataclasses.FrozenInstanceError):
        lay.name = "x"
    with pytest.raises(TypeError):
        lay.metadata["provenance"] = "changed"
    with pytest.raises(TypeError):
        lay.points["b"] = (0, 0)


def test_closing_a_door_returns_a_new_layout_where_it_is_a_wall():
    lay = make()
    shut = lay.with_doors(d=False)
    assert lay.door("d").is_open and not shut.door("d").is_open
    assert lay.is_free(4.5, 1.0) and not shut.is_free(4.5, 1.0)
    assert shut.free_area.area == pytest.approx(18.0)
    assert lay.free_area.area == pytest.approx(20.0)


def test_unknown_names_raise_our_error():
    lay = make()
    with pytest.raises(LayoutError, match="unknown door 'x'"):
        lay.with_doors(x=True)
    with pytest.raises(LayoutError, match="unknown point 'S9'"):
        lay.point("S9")
    with pytest.raises(LayoutError, match="door names must be unique"):
        Layout("l", box(0, 0, 1, 1), (Door("d", box(0, 0, 1, 1)), Door("d", box(0, 0, 1, 1))))


def test_size_and_flags():
    lay = make().with_metadata(approximation=True)
    assert lay.size == (10.0, 2.0)
    assert lay.approximation and not make().approximation
