"""Walls are never crossed: property test over seeds, layouts and headings."""

import numpy as np
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString

from snap_behav.agent.world import NavWorld
from snap_behav.catalog import load_venue

_WORLDS = {}


def _world(name, task_id):
    key = (name, task_id)
    if key not in _WORLDS:
        v = load_venue(name)
        lay = v.task(task_id).test_layout(v.layout) if task_id else v.layout
        _WORLDS[key] = NavWorld(lay)
    return _WORLDS[key]


def _segments_inside(area, xy):
    segs = [LineString([a, b]) for a, b in zip(xy[:-1], xy[1:], strict=True)
            if np.any(a != b)]
    return all(area.covers(s) for s in segs)


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31 - 1),
       layout=st.sampled_from([("deepmind", None), ("deepmind", "T3"), ("deepmind", "T5"),
                               ("fourroom", None), ("fep", "T3")]))
def test_random_walks_never_cross_a_wall(seed, layout):
    world = _world(*layout)
    rng = np.random.default_rng(seed)
    states = rng.integers(0, world.grid.n_free, 20)
    xy = world.random_free_points(rng, states)
    ok = world.inside(xy)
    xy = xy[ok]
    path = [xy.copy()]
    for _ in range(40):
        heading = rng.uniform(-np.pi, np.pi, len(xy))
        xy, _ = world.move(xy, heading)
        path.append(xy.copy())
    path = np.stack(path)  # (steps, n, 2)
    area = world.layout.free_area
    shapely.prepare(area)
    assert shapely.contains_xy(area, path[..., 0], path[..., 1]).all()
    for i in range(path.shape[1]):
        assert _segments_inside(area, path[:, i])


def test_moving_into_a_wall_slides_or_stays():
    world = _world("fourroom", None)
    xy = np.array([[1.3, 3.5]])  # next to the west outer wall, open to the north
    new, blocked = world.move(xy, np.array([np.pi]))
    assert blocked[0] and new[0, 0] >= 1.0 + world.config.agent_radius - 1e-9
    # diagonal into the wall slides along it (north component kept)
    new, blocked = world.move(xy, np.array([np.pi - np.pi / 4]))
    assert blocked[0] and new[0, 1] > xy[0, 1] + 0.3
