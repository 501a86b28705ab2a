"""The one in-process cache of a plan's rasters and of the tables derived from them (issue 17).

A :class:`~snap_behav.catalog.Venue` owns its rasters and derived tables: ``venue.grid(task)``
and ``venue.derived(kind, build, task=task)`` ask this cache, and code that holds only a layout
(a :class:`~snap_behav.agent.world.NavWorld` built from a task's test-time layout, a synthetic
cohort's believed layouts, the task checks run while a venue loads) asks it through
:func:`raster` and :func:`derived`. Before, five caches (the venue's grids, the validator's wall
rasters, the synthetic cohort's rasters, ``simulate``'s worlds, the plots') rasterised the same
plan again at eight call sites.

Entries are keyed by what a raster is made of, not by the layout object: the layout's name, its
walkable geometry, each door's geometry and state and the drawing's extent (so a task's test-time
layout, a new object at every :meth:`~snap_behav.layouts.tasks.Task.test_layout` call, finds the
raster of an earlier one with the same doors), plus the cell size and the sealing rule. Shapely
geometries are immutable; each entry keeps the geometries its key names alive, so an ``id`` in a
key is never reused while the entry lives. At most :data:`MAX_ITEMS` entries are kept, the least
recently used dropped first (a worker that runs many plans keeps the last few). The disk cache of
cognitive maps and of collision rasters (:mod:`snap_behav.cache`) is separate and unchanged.

Rasters are read-only (:class:`~snap_behav.spatial.grid.GridMap`): every caller gets the same
object, and so shares its cached adjacency graph.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Hashable
from typing import TYPE_CHECKING, Any, TypeVar

from snap_behav.lru import LRUDict

if TYPE_CHECKING:
    from snap_behav.layouts.model import Layout
    from snap_behav.spatial.grid import GridMap

__all__ = ["MAX_ITEMS", "clear", "derived", "layout_key", "raster"]

T = TypeVar("T")

#: Most entries (rasters and derived tables together) kept in the process.
MAX_ITEMS = 96

_CACHE: LRUDict = LRUDict(MAX_ITEMS)
_LOCK = threading.Lock()


def layout_key(layout: Layout) -> tuple[Hashable, ...]:
    """What a raster of ``layout`` is made of, as a hashable key: its name, walkable geometry,
    doors (name, open, geometry) and drawing extent (geometries by identity).

    Examples
    --------
    >>> from snap_behav.catalog import load_venue
    >>> from snap_behav.rasters import layout_key
    >>> venue = load_venue("deepmind")
    >>> task = venue.tasks[0]
    >>> layout_key(task.test_layout(venue.layout)) == layout_key(task.test_layout(venue.layout))
    True
    """
    extent = layout.metadata.get("extent")
    return (layout.name, id(layout.walkable),
            tuple((d.name, bool(d.is_open), id(d.geometry)) for d in layout.doors),
            None if extent is None else tuple(float(v) for v in extent))


def _pins(layout: Layout) -> tuple[Any, ...]:
    """The objects whose ids :func:`layout_key` holds (kept alive with the entry)."""
    return (layout.walkable, *(d.geometry for d in layout.doors))


def derived(layout: Layout, kind: Hashable, build: Callable[[], T]) -> T:
    """The table ``kind`` derived from ``layout``, built by ``build()`` on the first request.

    Parameters
    ----------
    layout
        The layout the table is made from (its content is the key, :func:`layout_key`).
    kind
        What the table is, with every setting it depends on, e.g. ``("world", env_config)``.
    build
        Makes the table (called outside the cache's lock; two threads asking at once may both
        build it, and the first one stored is kept).

    Examples
    --------
    >>> from snap_behav.catalog import load_layout
    >>> from snap_behav.rasters import derived
    >>> lay = load_layout("fourroom")
    >>> a = derived(lay, ("doors", "demo"), lambda: len(lay.doors))
    >>> derived(lay, ("doors", "demo"), lambda: -1) == a  # the stored one
    True
    """
    key = (layout_key(layout), kind)
    with _LOCK:
        hit = _CACHE.get(key)
    if hit is not None:
        return hit[0]
    value = build()
    with _LOCK:
        hit = _CACHE.get(key)
        if hit is None:
            hit = _CACHE[key] = (value, _pins(layout))
    return hit[0]


def raster(layout: Layout, cell_size: float = 1.0, *, seal: bool = True,
           max_cells: int | None = None) -> GridMap:
    """:func:`~snap_behav.spatial.grid.rasterize` of ``layout``, built once per content, cell
    size and sealing rule (the cell cap is checked at every call, before the cache is read).

    Examples
    --------
    >>> from snap_behav.catalog import load_layout
    >>> from snap_behav.rasters import raster
    >>> lay = load_layout("fourroom")
    >>> raster(lay) is raster(lay.with_doors())  # same content, same grid
    True
    """
    from snap_behav.spatial.grid import check_cells

    check_cells(layout, cell_size, max_cells)
    return derived(layout, ("raster", float(cell_size), bool(seal)),
                   lambda: _rasterize(layout, cell_size, seal, max_cells))


#: Cache kind of large rasters on disk (:mod:`snap_behav.cache`).
RASTER_KIND = "raster"
#: Rasters of at least this many cells are kept in the disk cache too (a 160,000 m2 plan's
#: 0.25 m grid of the BVC rays, 2.6 million cells, costs seconds to seal; a 1 m grid of a
#: building, milliseconds).
DISK_CELLS = 1_000_000


def _rasterize(layout: Layout, cell_size: float, seal: bool, max_cells: int | None) -> GridMap:
    """:func:`~snap_behav.spatial.grid.rasterize`, read from / written to the disk cache for
    rasters of :data:`DISK_CELLS` cells or more (issue 18: a second run on a large plan builds
    nothing). Keyed by the free area's exact geometry (WKB), the grid's frame, the cell size,
    the sealing rule, the shapely and GEOS versions and the source of ``spatial/grid.py``;
    stored as packed bits."""
    import shapely

    from snap_behav import cache as disk
    from snap_behav.spatial.grid import GridMap, grid_frame, rasterize

    x0, y0, rows, cols = grid_frame(layout, cell_size)
    if rows * cols < DISK_CELLS or disk.cache_dir() is None:
        return rasterize(layout, cell_size, seal=seal, max_cells=max_cells)
    key = disk.content_key(RASTER_KIND, shapely.to_wkb(layout.free_area),
                           [float(x0), float(y0), int(rows), int(cols)], float(cell_size),
                           bool(seal), shapely.__version__, shapely.geos_version_string,
                           disk.source_key("spatial/grid.py"))
    free = disk.load_mask(RASTER_KIND, key, (rows, cols))
    if free is not None:
        return GridMap(free, cell_size, (x0, y0), name=layout.name)
    out = rasterize(layout, cell_size, seal=seal, max_cells=max_cells)
    disk.save_mask(RASTER_KIND, key, out.free, {"cell_size": float(cell_size)})
    return out


def clear() -> None:
    """Forget every raster and derived table (a sweep over many plans, or a test)."""
    with _LOCK:
        _CACHE.clear()
