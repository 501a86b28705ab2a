"""Wall variants of a training layout, so the controller reads its BVCs instead of memorising walls.

The controller's observation carries the location (the grid code needs it, docs/architecture.md),
so a policy trained on one plan can learn *where* that plan's walls are and route around them from
memory. At test time a wall may have a new opening (the shortcut task) and such a policy walks past
it. Training also on variants of each plan, in which a few random wall cells are opened (gaps
between two free cells) and a few random one-cell passages are closed, makes location alone an
unreliable guide: only the BVCs tell whether the way ahead is open (domain randomisation).

Door footprints (open or closed) are never touched: a variant never reproduces a test-time layout
by opening a closed door or closing an open one.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import shapely
from shapely.geometry import box

from snap_behav.layouts.model import Layout
from snap_behav.rasters import raster

__all__ = ["wall_variants"]


def _candidates(layout: Layout) -> tuple[list[tuple[float, float]], list[tuple[float, float]],
                                         float]:
    """Wall cells between two free cells (gaps) and free cells between two wall cells (passages),
    as cell-centre coordinates, away from every door."""
    g = raster(layout, 1.0)
    free = g.free
    pad = np.pad(free, 1, constant_values=False)
    up, down = pad[2:, 1:-1], pad[:-2, 1:-1]
    left, right = pad[1:-1, :-2], pad[1:-1, 2:]
    gap = ~free & ((up & down & ~left & ~right) | (left & right & ~up & ~down))
    passage = free & ((~up & ~down & left & right) | (~left & ~right & up & down))
    doors = shapely.union_all([d.geometry for d in layout.doors]) if layout.doors else None
    half = g.cell_size / 2

    def centres(mask: np.ndarray) -> list[tuple[float, float]]:
        rc = np.argwhere(mask)
        xy = g.cell_to_world(rc)
        out = []
        for x, y in xy:
            cell = box(x - half, y - half, x + half, y + half)
            if doors is not None and cell.buffer(1.0).intersects(doors):
                continue
            out.append((float(x), float(y)))
        return out

    return centres(gap), centres(passage), g.cell_size


def wall_variants(layout: Layout, n: int, seed: int, *, gaps: int = 6,
                  closures: int = 3) -> list[Layout]:
    """``n`` variants of ``layout`` with ``gaps`` wall cells opened and ``closures`` one-cell
    passages closed, chosen at random (seeded) away from the doors.

    Parameters
    ----------
    layout
        A training layout.
    n
        Number of variants.
    seed
        Seeds the choice of cells; the same seed gives the same variants.
    gaps, closures
        Cells opened / closed per variant (fewer when the plan has fewer candidates).

    Returns
    -------
    list of Layout
        Named ``<name>~wall<i>``; doors, points and metadata kept, metadata gains
        ``variant_of``, ``opened`` and ``closed`` (cell centres).

    Examples
    --------
    >>> from snap_behav.agent.augment import wall_variants
    >>> from snap_behav.catalog import load_layout
    >>> [v.name for v in wall_variants(load_layout("fourroom"), 2, seed=0)]
    ['fourroom~wall0', 'fourroom~wall1']
    """
    gap_xy, pass_xy, size = _candidates(layout)
    rng = np.random.default_rng([seed, n, gaps, closures])
    out = []
    half = size / 2

    def cells(xy: list[tuple[float, float]]):
        return shapely.union_all([box(x - half, y - half, x + half, y + half) for x, y in xy])

    for i in range(n):
        o = [gap_xy[j] for j in rng.permutation(len(gap_xy))[:gaps]]
        c = [pass_xy[j] for j in rng.permutation(len(pass_xy))[:closures]]
        area = layout.walkable
        if o:
            area = area.union(cells(o))
        if c:
            area = area.difference(cells(c))
        meta = dict(layout.metadata)
        meta.update(variant_of=layout.name, opened=o, closed=c)
        out.append(replace(layout, name=f"{layout.name}~wall{i}", walkable=area,
                           metadata=meta))
    return out
