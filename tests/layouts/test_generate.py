"""Generated plans: determinism, kinds, sizes, origins, the task constraints over the dev suite,
GeoJSON round trip, suites file and ``gen:`` specs."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from shapely.geometry import Point

from snap_behav.catalog import load_venue
from snap_behav.errors import UsageError
from snap_behav.layouts import generate as gen
from snap_behav.layouts.generate import (
    DETOUR_MIN_ADDED,
    KINDS,
    MAX_FREE_AREA,
    SHORTCUT_MIN_GAIN,
    generate_venue,
    parse_spec,
    task_measures,
    write_venue,
)
from snap_behav.layouts.suites import SUITES_FILE, suite, suite_venues
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import shortest_path


@pytest.fixture(scope="module")
def dev():
    """The dev suite's venues with each task's measures (computed once): the generator's own
    (sampled line of sight, which defines the suites) and the exact ones."""
    venues = suite_venues("dev")
    rows = []
    for v in venues:
        grids: dict = {}
        for t in v.tasks:
            rows.append((v, t, task_measures(v.layout, t, grids, sampled=True),
                         task_measures(v.layout, t, grids)))
    return venues, rows


def test_same_kind_and_seed_give_identical_plans():
    for kind in ("office", "maze"):
        a = gen._generate.__wrapped__(kind, 11, None)
        b = gen._generate.__wrapped__(kind, 11, None)
        assert a[0].walkable.equals_exact(b[0].walkable, 0.0)
        assert [d.geometry.wkb for d in a[0].doors] == [d.geometry.wkb for d in b[0].doors]
        assert a[1] == b[1]
    c = gen._generate.__wrapped__("office", 12, None)
    assert not c[0].walkable.equals(a[0].walkable)


def test_rotation_turns_the_same_geometry():
    flat, _ = generate_venue("hall", 5)
    turned, _ = generate_venue("hall", 5, 90.0)
    assert math.isclose(flat.walkable.area, turned.walkable.area, rel_tol=1e-6)
    w, h = flat.size
    w2, h2 = turned.size
    assert math.isclose(w, h2, abs_tol=1e-3) and math.isclose(h, w2, abs_tol=1e-3)
    rnd, _ = generate_venue("hall", 5, "random")
    angle = rnd.metadata["generator"]["rotation_deg"]
    assert 0 < angle < 360 and rnd.name == f"gen-hall-5-r{angle:g}"
    assert generate_venue("hall", 5, "random")[0] is rnd  # cached, same draw


def test_bad_kind_and_seed_are_usage_errors():
    with pytest.raises(UsageError, match="expected one of office, hall"):
        generate_venue("castle", 1)
    with pytest.raises(UsageError, match="non-negative integer"):
        generate_venue("maze", -1)
    with pytest.raises(UsageError, match="gen:KIND:SEED"):
        parse_spec("gen:maze")
    assert parse_spec("gen:maze:4") == ("maze", 4, None)
    assert parse_spec("gen:maze:4:30") == ("maze", 4, 30.0)
    assert parse_spec("gen:maze:4:random") == ("maze", 4, "random")


def test_time_limit_rule():
    # 3 x length at 1 m/s rounded up to 10 s, at least 30 s
    assert gen._time_limit(4.0) == 30.0
    assert gen._time_limit(10.0) == 30.0
    assert gen._time_limit(10.1) == 40.0
    assert gen._time_limit(40.0) == 120.0


def test_segment_distance_by_hand():
    d = gen._seg_dist(np.array([1.0, 1.0]), np.array([[0.0, 0.0], [3.0, 0.0]]),
                      np.array([2.0, 0.0]))
    assert np.allclose(d, [1.0, math.sqrt(2.0)])


def test_suites_file_sizes_disjoint_seeds_and_safe_load():
    import inspect

    from snap_behav.layouts import suites as suites_mod

    src = inspect.getsource(suites_mod)
    assert "yaml.safe_load(" in src and "yaml.load(" not in src
    doc = yaml.safe_load(SUITES_FILE.read_text())
    assert set(doc["suites"]) == {"train", "dev", "dev2", "dev3", "test"}
    names = ("train", "dev", "dev2", "dev3", "test")
    sizes = {n: len(suite(n)) for n in names}
    assert sizes == {"train": 60, "dev": 15, "dev2": 30, "dev3": 30, "test": 35}
    for n, per in (("train", 12), ("dev", 3), ("dev2", 6), ("dev3", 6), ("test", 7)):
        kinds = [e.kind for e in suite(n)]
        assert all(kinds.count(k) == per for k in KINDS)
    train = suite("train")
    assert sum(e.rotation is not None for e in train) == 30
    assert sum(e.rotation is not None for e in suite("dev2")) == 15
    assert sum(e.rotation is not None for e in suite("dev3")) == 15
    assert any(e.rotation is not None for e in suite("test"))
    seeds = {n: {(e.kind, e.seed) for e in suite(n)} for n in names}
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not seeds[a] & seeds[b], (a, b)
    with pytest.raises(UsageError, match="unknown suite"):
        suite("holdout")


def test_dev_suite_plans_every_kind_size_area_origin(dev):
    venues, _ = dev
    assert {v.layout.metadata["generator"]["kind"] for v in venues} == set(KINDS)
    origins = []
    for v in venues:
        lay = v.layout
        assert 20.0 <= max(lay.size) <= 150.0, (lay.name, lay.size)
        assert lay.walkable.area <= MAX_FREE_AREA
        assert lay.metadata["synthetic_plan"] is True and lay.metadata["title"]
        assert {"kind", "seed", "version"} <= set(lay.metadata["generator"])
        assert all(d.geometry.within(lay.walkable.buffer(1e-6)) for d in lay.doors)
        xmin, ymin = lay.bounds[:2]
        assert max(abs(xmin), abs(ymin)) <= 5000.0 + 150.0
        origins.append((xmin, ymin))
    o = np.asarray(origins)
    assert len({tuple(np.round(p)) for p in o}) == len(o)  # no two plans at one place
    assert np.ptp(o[:, 0]) > 2000 and np.ptp(o[:, 1]) > 2000  # spread over the +-5 km square


def test_dev_suite_task_counts(dev):
    venues, _ = dev
    for v in venues:
        kinds = [t.kind for t in v.tasks]
        assert 2 <= kinds.count("shortest") <= 3 and 1 <= kinds.count("detour") <= 2
        assert 1 <= kinds.count("shortcut") <= 2
        ids = [t.id for t in v.tasks]
        assert ids[0] == "S1" and "D1" in ids and "C1" in ids


def test_dev_suite_task_constraints(dev):
    _, rows = dev
    hidden = [m["out_of_sight"] for _, _, m, _ in rows]
    assert np.mean(hidden) >= 0.70
    for v, t, m, exact in rows:
        where = f"{v.name} {t.id}"
        assert m["test_length"] is not None and m["train_length"] is not None, where
        assert t.goal_radius == 1.0
        # 3 x the real test-time route (exact line of sight; the sampled length cut corners)
        assert t.time_limit == max(30.0, math.ceil(3 * exact["test_length"] / 10 - 1e-9) * 10), \
            where
        if t.kind == "shortest":
            assert m["out_of_sight"], where
        if m["out_of_sight"]:  # hidden from the sampled rule: hidden from the exact one too
            assert exact["out_of_sight"], where
        if t.kind == "detour":
            assert m["test_length"] >= (1 + DETOUR_MIN_ADDED) * m["train_length"], where
            assert all(v.layout.door(n).is_open for n in t.doors_closed), where
        if t.kind == "shortcut":
            assert m["test_length"] <= (1 - SHORTCUT_MIN_GAIN) * m["train_length"], where
            assert min(m["door_line_dist"], m.get("door_route_dist", 9e9)) <= 2.0, where
            assert all(not v.layout.door(n).is_open for n in t.doors_opened), where


def test_dev_suite_doors_pass_open_and_block_closed_on_the_grid(dev):
    venues, _ = dev
    for v in venues[::3]:  # one plan of each kind
        lay = v.layout
        every_open = rasterize(lay.with_doors(**{d.name: True for d in lay.doors}))
        for d in lay.doors[:4]:
            shut = rasterize(lay.with_doors(**{d.name: False}))
            # the door's own cells: free with it open, a wall with it closed
            c = np.asarray([d.centre])
            assert every_open.is_free_xy(c)[0], (v.name, d.name)
            assert not shut.is_free_xy(c)[0], (v.name, d.name)
            assert not shut.free[every_open.free & ~shut.free].any()
            assert (every_open.free & ~shut.free).any()


def test_round_trip_through_geojson(tmp_path):
    lay, tasks = generate_venue("office", 4, "random")
    path, tpath = write_venue(lay, tasks, tmp_path / "plan.geojson")
    assert tpath.name == "plan.tasks.yaml"
    back = load_venue(path)
    assert back.layout.name == lay.name
    assert back.layout.walkable.symmetric_difference(lay.walkable).area < 1e-4  # round-off
    assert [(d.name, d.is_open) for d in back.layout.doors] == \
        [(d.name, d.is_open) for d in lay.doors]
    for d, d2 in zip(lay.doors, back.layout.doors, strict=True):
        assert d.geometry.symmetric_difference(d2.geometry).area < 1e-9
    assert back.tasks == tasks
    assert back.layout.metadata["generator"]["seed"] == 4
    assert back.layout.points == lay.points
    g0, g1 = rasterize(lay), rasterize(back.layout)
    assert g0.origin == g1.origin and (g0.free == g1.free).all()
    with pytest.raises(UsageError, match=".geojson"):
        write_venue(lay, tasks, tmp_path / "plan.json")


def test_gen_spec_loads_with_task_checks():
    v = load_venue("gen:streets:2")
    lay, tasks = generate_venue("streets", 2)
    assert v.layout is lay and v.tasks == tasks
    for t in v.tasks:
        assert v.layout.free_area.covers(Point(t.start))
        assert shortest_path(v.grid(t), t.start, t.goal) is not None
    with pytest.raises(UsageError, match="no loader options"):
        load_venue("gen:streets:2", door_depth=1.0)
    with pytest.raises(UsageError, match="expected one of"):
        load_venue("gen:tower:2")
