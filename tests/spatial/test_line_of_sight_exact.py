"""Exact line of sight (stranger check s8, item 1): a segment sees iff every cell it passes
through is free; through a cell corner it needs the two diagonal cells and at least one of the
other two (no slipping between two wall cells that touch at a corner; a single wall corner may be
grazed); no seeing through a 0.3 m wall of a plan turned 37 deg; the old sampled rule agrees
wherever it was right; the generator's suite-stable sampled rule is kept apart."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from shapely import affinity
from shapely.geometry import box
from shapely.ops import unary_union

from snap_behav.catalog import load_venue
from snap_behav.layouts.model import Layout
from snap_behav.spatial import paths
from snap_behav.spatial.grid import GridMap, rasterize
from snap_behav.spatial.paths import (
    line_of_sight,
    lines_of_sight,
    sampled_line_of_sight,
    sampled_lines_of_sight,
    segments_line_of_sight,
    shortest_path,
)


def _corner_grid() -> GridMap:
    # 3 x 3 cells, row 0 at the bottom; walls at (row 0, col 1) and (row 1, col 0): two wall
    # cells touching at the corner (1, 1) between the free cells (0, 0) and (1, 1)
    free = np.ones((3, 3), bool)
    free[0, 1] = free[1, 0] = False
    return GridMap(free)


def test_two_walls_touching_at_a_corner_block_the_diagonal_the_sampled_rule_let_through():
    g = _corner_grid()
    through_corner = ((0.2, 0.5), (1.8, 1.5))  # crosses x = 1 at y = 1 exactly
    clip = ((0.5, 0.5), (1.5, 1.48))  # enters wall cell (0, 1) for 1 cm: x in [1, 1.0102]
    along = ((0.5, 2.5), (2.5, 2.5))  # the top row, all free
    round_ = ((0.5, 0.5), (0.5, 2.5))  # up the west column: through wall cell (1, 0)
    segs = [through_corner, clip, along, round_]
    assert [sampled_line_of_sight(g, a, b) for a, b in segs] == [True, True, True, False]
    assert [line_of_sight(g, a, b) for a, b in segs] == [False, False, True, False]
    a = np.array([s[0] for s in segs])
    b = np.array([s[1] for s in segs])
    assert segments_line_of_sight(g, a, b).tolist() == [False, False, True, False]
    # a single wall corner may be grazed (the segment touches its corner point only, as a taut
    # path around a corner does); A*'s own diagonal steps still go round it
    one = np.ones((3, 3), bool)
    one[0, 1] = False
    g1 = GridMap(one)
    assert sampled_line_of_sight(g1, (0.5, 0.5), (2.5, 2.5))
    assert line_of_sight(g1, (0.5, 0.5), (2.5, 2.5))
    assert not line_of_sight(g1, (0.5, 0.5), (2.5, 2.4))  # enters the wall cell's corner
    assert paths.astar(g1, (0, 0), (1, 1)).tolist() == [[0, 0], [1, 0], [1, 1]]
    assert line_of_sight(g1, (0.5, 0.5), (0.5, 2.5))  # the free west column
    # along a grid line (x = 1): beside one wall cell is fine, between two diagonal ones not
    left = np.ones((3, 3), bool)
    left[0, 0] = False
    assert line_of_sight(GridMap(left), (1.0, 2.5), (1.0, 0.5))
    pinch = np.ones((3, 3), bool)
    pinch[0, 0] = pinch[1, 1] = False
    assert not line_of_sight(GridMap(pinch), (1.0, 0.5), (1.0, 2.5))
    # end points: the cell GridMap.is_free_xy reads; off the grid is a wall
    assert not line_of_sight(g1, (1.5, 0.5), (2.5, 2.5))
    assert not line_of_sight(g1, (-0.5, 0.5), (0.5, 0.5))
    assert line_of_sight(g1, (0.5, 0.5), (0.5, 0.5))


def test_clearance_keeps_its_meaning_two_offset_segments_must_see_too():
    free = np.ones((5, 9), bool)
    free[3, 4] = False  # one wall cell just above the row-2 centre line
    g = GridMap(free)
    a, b = (0.5, 2.5), (8.5, 2.5)
    assert line_of_sight(g, a, b)
    assert line_of_sight(g, a, b, clearance=0.45)  # y = 2.95 stays in row 2
    assert not line_of_sight(g, a, b, clearance=0.55)  # y = 3.05 enters the wall cell
    assert sampled_line_of_sight(g, a, b, clearance=0.55) is False
    got = lines_of_sight(g, a, np.array([b, (8.5, 1.5)]), clearance=0.55)
    assert got.tolist() == [False, True]


def _wall_oracle(free: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Independent check with shapely, for end points strictly inside cells: the segment meets
    no wall square's interior (cells off the grid are walls) and passes through no corner where
    two wall cells touch diagonally."""
    rows, cols = free.shape
    walls = [box(c, r, c + 1, r + 1) for r, c in np.argwhere(~free)]
    walls.append(box(-1, -1, cols + 1, rows + 1).difference(box(0, 0, cols, rows)))
    wall = unary_union(walls)
    pad = np.zeros((rows + 2, cols + 2), bool)
    pad[1:-1, 1:-1] = free
    wl = ~pad  # corner (x = c, y = r) has cells pad[r..r+1, c..c+1] around it
    pinch = (wl[:-1, :-1] & wl[1:, 1:]) | (wl[:-1, 1:] & wl[1:, :-1])
    pts = shapely.points(np.argwhere(pinch)[:, ::-1].astype(float))
    segs = shapely.linestrings(np.stack([a, b], axis=1))
    inside = shapely.relate_pattern(segs, wall, "T********")
    pinched = shapely.intersects(segs, shapely.multipoints(pts)) if len(pts) else False
    return ~(inside | pinched)


@settings(max_examples=60, deadline=None)
@given(arrays(bool, st.tuples(st.integers(2, 12), st.integers(2, 12)),
              elements=st.sampled_from([True, True, True, False])),
       st.integers(0, 2**31 - 1))
def test_exact_rule_equals_the_closed_squares_oracle_on_random_grids(free, seed):
    g = GridMap(free)
    rng = np.random.default_rng(seed)
    rows, cols = free.shape
    n = 40
    # random points strictly inside cells, and cell centres (exact corners on 45 deg lines)
    pa = rng.uniform(0.01, 0.99, (n, 2)) + rng.integers(0, (cols, rows), (n, 2))
    pb = rng.uniform(0.01, 0.99, (n, 2)) + rng.integers(0, (cols, rows), (n, 2))
    ca = rng.integers(0, (cols, rows), (n, 2)) + 0.5
    cb = rng.integers(0, (cols, rows), (n, 2)) + 0.5
    a, b = np.vstack([pa, ca]), np.vstack([pb, cb])
    want = _wall_oracle(free, a, b)
    assert segments_line_of_sight(g, a, b).tolist() == want.tolist()
    # where the segment meets no wall cell at all, the sampled rule sees too
    old = np.array([sampled_line_of_sight(g, p, q) for p, q in zip(a, b, strict=True)])
    segs = shapely.linestrings(np.stack([a, b], axis=1))
    walls = [box(c, r, c + 1, r + 1) for r, c in np.argwhere(~free)]
    untouched = ~shapely.intersects(segs, unary_union(walls)) if walls else np.ones(len(a), bool)
    assert old[untouched & want].all()


@pytest.mark.parametrize("name", ["deepmind", "fourroom"])
def test_old_and_new_agree_on_axis_aligned_plans_wherever_the_old_was_right(name):
    g = load_venue(name).grid()
    rng = np.random.default_rng(3)
    xy = g.cell_to_world(g.free_cells)
    i, j = rng.integers(len(xy), size=(2, 1500))
    jitter = rng.uniform(-0.49, 0.49, (2, 1500, 2)) * g.cell_size
    for a, b in ((xy[i], xy[j]), (xy[i] + jitter[0], xy[j] + jitter[1])):
        old = np.array([sampled_line_of_sight(g, p, q) for p, q in zip(a, b, strict=True)])
        new = segments_line_of_sight(g, a, b)
        ox, oy = g.origin
        oracle = _wall_oracle(g.free, (a - (ox, oy)) / g.cell_size, (b - (ox, oy)) / g.cell_size)
        assert new.tolist() == oracle.tolist()
        walls = unary_union([box(c, r, c + 1, r + 1) for r, c in np.argwhere(~g.free)])
        segs = shapely.linestrings(np.stack([(a - (ox, oy)) / g.cell_size,
                                             (b - (ox, oy)) / g.cell_size], axis=1))
        touch = shapely.intersects(segs, walls)
        # where the segment meets no wall cell at all, both see; where the two differ the
        # segment touches a wall cell: at a corner point only (exact sees: it grazes; a sample
        # rounded onto the corner read the wall) or entering it (exact refuses; the sampled rule
        # missed it between two samples)
        assert (old[~touch] == new[~touch]).all() and new[~touch].all() == old[~touch].all()
        assert touch[old != new].all()
        assert new.sum() > 100 and (old == new).mean() > 0.97


def test_one_call_per_segment_equals_the_batch_and_chunking(monkeypatch):
    g = load_venue("fourroom").grid()
    rng = np.random.default_rng(0)
    xy = g.cell_to_world(g.free_cells)
    a = xy[rng.integers(len(xy), size=300)] + rng.uniform(-0.4, 0.4, (300, 2))
    b = xy[rng.integers(len(xy), size=300)] + rng.uniform(-0.4, 0.4, (300, 2))
    for cl in (0.0, 0.25):
        batch = segments_line_of_sight(g, a, b, clearance=cl)
        one = [line_of_sight(g, p, q, clearance=cl) for p, q in zip(a, b, strict=True)]
        assert batch.tolist() == one
        fan = lines_of_sight(g, a[0], b, clearance=cl)
        assert fan.tolist() == [line_of_sight(g, a[0], q, clearance=cl) for q in b]
        monkeypatch.setattr(paths, "_LOS_CHUNK", 16)  # many chunks of a few segments
        assert segments_line_of_sight(g, a, b, clearance=cl).tolist() == batch.tolist()
        monkeypatch.undo()
    assert segments_line_of_sight(g, np.zeros((0, 2)), np.zeros((0, 2))).shape == (0,)


# --- a plan turned 37 deg with 0.3 m walls -----------------------------------------------------
ANGLE, OFFSET, T = 37.0, (2300.0, -4100.0), 0.3


def _office_walls(door: float = 2.4) -> list:
    """The wall pieces (local metres, axis-aligned boxes) of a 40 x 24 m office: three south
    rooms, a corridor, two north rooms; ``door``-wide gaps between pieces are the doorways."""
    pieces = []

    def run(fixed, lo, hi, gaps, horizontal):
        x = lo
        for g0 in [*sorted(gaps), hi]:
            a, b = x, g0
            pieces.append(box(a, fixed, b, fixed + T) if horizontal
                          else box(fixed, a, fixed + T, b))
            x = g0 + door

    run(9.7, 0, 40, [5.0, 20.0, 33.0], True)
    run(13.3, 0, 40, [8.0, 30.0], True)
    run(13.7, 0, 9.7, [3.0], False)
    run(27.7, 0, 9.7, [], False)
    run(19.85, 13.6, 24, [18.0], False)
    return pieces


def _place(geom):
    return affinity.translate(affinity.rotate(geom, ANGLE, origin=(0, 0)), *OFFSET)


@pytest.fixture(scope="module")
def turned():
    pieces = _office_walls()
    lay = Layout("turned-office", _place(box(0, 0, 40, 24).difference(unary_union(pieces))))
    return lay, rasterize(lay), pieces


def _crossing(pieces, a, b, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (world points): whether it goes through a wall piece (meets both of its long
    sides), and whether it does so farther than ``cell / 2`` from the piece's ends."""
    c, s = np.cos(np.radians(ANGLE)), np.sin(np.radians(ANGLE))

    def local(p):  # undo the turn about (0, 0) and the move
        q = np.asarray(p, float) - OFFSET
        return np.stack([c * q[:, 0] + s * q[:, 1], -s * q[:, 0] + c * q[:, 1]], axis=1)

    segs = shapely.linestrings(np.stack([local(a), local(b)], axis=1))
    through = np.zeros(len(a), bool)
    body = np.zeros(len(a), bool)
    for w in pieces:
        x0, y0, x1, y1 = w.bounds
        if x1 - x0 > y1 - y0:
            sides = [((x0, y0), (x1, y0)), ((x0, y1), (x1, y1))]
            core = box(x0 + cell / 2, y0, x1 - cell / 2, y1)
        else:
            sides = [((x0, y0), (x0, y1)), ((x1, y0), (x1, y1))]
            core = box(x0, y0 + cell / 2, x1, y1 - cell / 2)
        hit = (shapely.intersects(segs, shapely.LineString(sides[0]))
               & shapely.intersects(segs, shapely.LineString(sides[1])))
        through |= hit
        if not core.is_empty:
            body |= hit & shapely.intersects(segs, core)
    return through, body


def test_no_line_of_sight_through_a_wall_of_a_turned_plan(turned):
    lay, g, pieces = turned
    rng = np.random.default_rng(1)
    xy = g.cell_to_world(g.free_cells)
    i, j = rng.integers(len(xy), size=(2, 3000))
    a, b = xy[i], xy[j]
    new = segments_line_of_sight(g, a, b)
    old = np.array([sampled_line_of_sight(g, p, q) for p, q in zip(a, b, strict=True)])
    assert new.sum() > 500
    through_old, body_old = _crossing(pieces, a[old], b[old], g.cell_size)
    through_new, body_new = _crossing(pieces, a[new], b[new], g.cell_size)
    assert body_old.sum() >= 10  # the sampled rule saw through walls (about 5 % of its pairs)
    # the exact rule never sees through the body of a wall; a handful of segments graze through
    # a jamb's last half cell: a 1 m raster places a door's jamb to half a cell, no better
    assert body_new.sum() == 0
    assert through_new.sum() <= 0.01 * new.sum()


def test_smoothed_a_star_paths_on_the_turned_plan_stay_in_free_cells_and_off_walls(turned):
    lay, g, pieces = turned
    rng = np.random.default_rng(2)
    xy = g.cell_to_world(g.free_cells)
    area = lay.free_area
    worst = 0.0
    crossed_old = crossed_new = 0
    for _ in range(80):
        s, t = xy[rng.integers(len(xy), size=2)]
        new = shortest_path(g, s, t)
        old = shortest_path(g, s, t, sampled=True)
        assert new is not None and old is not None
        pts = new[0]
        assert segments_line_of_sight(g, pts[:-1], pts[1:]).all()
        crossed_new += int(_crossing(pieces, pts[:-1], pts[1:], g.cell_size)[1].sum())
        crossed_old += int(_crossing(pieces, old[0][:-1], old[0][1:], g.cell_size)[1].sum())
        raw = shortest_path(g, s, t, smooth=False)
        assert new[1] <= raw[1] + 1e-9
        out = shapely.difference(shapely.LineString(pts), area)
        for part in shapely.get_parts(out):
            probe = shapely.line_interpolate_point(part, np.linspace(0, 1, 40), normalized=True)
            worst = max(worst, float(shapely.distance(probe, area).max()))
    assert crossed_old >= 5  # the old smoothing went through the walls of this plan
    assert crossed_new == 0  # the exact one never goes through a wall's body ...
    # ... and leaves the free area only where a free cell holds part of a wall (a jamb's or
    # a wall's corner): never deeper than half a cell
    assert worst < 0.5 * g.cell_size


def test_generator_keeps_its_sampled_choice():
    # the suite generator's hidden-goal test is the old sampled one, so the committed seeds keep
    # their tasks; on this plan it differs from the exact rule
    from snap_behav.layouts import generate

    layout, _ = generate.generate_venue("office", 7, 37.0)
    pk = generate._Picker(layout, np.random.default_rng(0))
    g = pk.g0
    xy = g.cell_to_world(g.free_cells)
    cands = xy[::3][:64]  # one batch of the generator's (it tests 64 at a time)
    for goal in xy[::25]:
        got = pk.hidden(g, goal, cands)
        assert got.tolist() == (~sampled_lines_of_sight(g, goal, cands)).tolist()
    exact = np.concatenate([~lines_of_sight(g, goal, cands) for goal in xy[::25]])
    sampled = np.concatenate([pk.hidden(g, goal, cands) for goal in xy[::25]])
    assert (sampled < exact).any()  # the sampled rule saw through walls here
    # sampled-hidden => hidden, but for segments that only touch a wall corner (grazing)
    assert (sampled & ~exact).sum() <= 0.01 * sampled.sum()
