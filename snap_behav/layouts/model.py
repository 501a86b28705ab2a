"""The floorplan model: walkable area, doors, named points and regions, in metres.

A :class:`Layout` is immutable. Its ``walkable`` polygon (with holes for obstacles) covers every
place a person could stand when all doors are open; each :class:`Door` is a footprint polygon inside
that area. A closed door is a wall: :attr:`Layout.free_area` is the walkable area minus the
footprints of the closed doors. Changing a door's state returns a new layout.

World frame (DESIGN.md): x east, y north, metres, origin at the plan's lower-left.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Any

import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

from snap_behav.errors import LayoutError

#: Longest layout name accepted.
MAX_NAME = 100


def check_name(name: object, source: object | None = None) -> str:
    """Refuse a layout name that could not be a file name: a path separator, ``..``, a leading
    dot, a control character, or more than :data:`MAX_NAME` characters.

    Output file names are made from layout names (always through
    :func:`snap_behav.io.safe.safe_filename` as well); a plan named
    ``x/../../../../elsewhere/ESCAPED`` is refused here, at the edge, with one line.
    """
    if not isinstance(name, str) or not name.strip():
        raise LayoutError(f"expected a non-empty text name, got {name!r}", source=source,
                          field="name")
    bad = next((ch for ch in name if ch in "/\\" or ord(ch) < 32 or ord(ch) == 127), None)
    if bad is not None or ".." in name or name.startswith(".") or len(name) > MAX_NAME:
        why = (f"holds {bad!r}" if bad is not None else
               f"is {len(name)} characters long" if len(name) > MAX_NAME else "holds '..' or "
               "starts with '.'")
        raise LayoutError(f"layout name {name[:MAX_NAME]!r} {why}; expected a plain name "
                          f"(letters, digits, '-', '_', '~', at most {MAX_NAME} characters)",
                          source=source, field="name")
    return name


#: Largest gap (m) between a door's footprint and a wall that still counts as touching it.
DOOR_WALL_TOLERANCE = 0.1
#: Walls thinner than this (m) are floating-point slivers, not walls (:func:`door_wall_contacts`).
SLIVER_M = 1e-3


def _door_width(geom: BaseGeometry) -> float:
    """Shorter side of the footprint's minimum rotated rectangle (its depth or its span)."""
    rect = shapely.minimum_rotated_rectangle(geom)
    if not isinstance(rect, Polygon):
        return 0.0
    (ax, ay), (bx, by), (cx, cy) = list(rect.exterior.coords)[:3]
    return float(min(((bx - ax) ** 2 + (by - ay) ** 2) ** 0.5,
                     ((cx - bx) ** 2 + (cy - by) ** 2) ** 0.5))


def door_wall_contacts(walkable: BaseGeometry, footprint: BaseGeometry) -> int:
    """How many separate places a door footprint touches the walls (non-walkable area).

    A door in a doorway bridges a gap in a wall, so it touches the wall on both sides of the gap
    (2 places, or more for a door across a junction); a door standing in open floor touches none
    and one leaning on a single wall touches one. "Touching" allows a gap of
    :data:`DOOR_WALL_TOLERANCE` m, or a quarter of the footprint's width when that is smaller.

    Floating-point slivers are not walls: a door and a walkable polygon turned (or rounded)
    separately meet along hairline cracks, sub-micron wide, which would join the two jamb
    contacts into one. Before counting, wall parts thinner than :data:`SLIVER_M` (1 mm) are
    removed (a morphological opening: shrink by half of it, grow back), and contact pieces of
    less than :data:`SLIVER_M` squared (1 mm^2) are not counted. A real wall, even 1 cm thin,
    is kept; a gap of 1 mm or more between door and wall still counts as a gap.

    Parameters
    ----------
    walkable
        The walkable area with every door open (the door footprints inside it).
    footprint
        The door's (or a group of touching doors') footprint.
    """
    tol = max(1e-6, min(DOOR_WALL_TOLERANCE, 0.25 * _door_width(footprint)))
    # walls near the footprint only (the area outside the walkable counts as wall); the margin
    # keeps the cut edges of the window far from the footprint's tolerance band
    fx0, fy0, fx1, fy1 = footprint.bounds
    m = tol + 10 * SLIVER_M + 0.01 * max(fx1 - fx0, fy1 - fy0, 1.0)
    window = shapely.box(fx0 - m, fy0 - m, fx1 + m, fy1 + m)
    walls = window.difference(walkable)
    walls = walls.buffer(-SLIVER_M / 2, join_style="mitre").buffer(SLIVER_M / 2,
                                                                  join_style="mitre")
    near = footprint.intersection(walls.buffer(tol, join_style="mitre"))
    return sum(1 for part in shapely.get_parts(near) if part.area >= SLIVER_M ** 2)


def check_doors_bridge_walls(walkable: BaseGeometry,
                             doors: list[tuple[str, BaseGeometry, object, str]],
                             source: object) -> None:
    """Refuse a door that stands in open floor or leans on one wall only.

    A door is a wall when closed, so it must fill a gap between walls: its footprint (together
    with any doors it touches, e.g. the two leaves of a double door) must touch the walls in at
    least two separate places (:func:`door_wall_contacts`). The error names the file, the door's
    feature (or line) and the field holding its footprint.

    Parameters
    ----------
    walkable
        Walkable area with every door open.
    doors
        ``(name, footprint, item, field)`` per door: ``item`` names its feature or line in the
        file, ``field`` the field holding its footprint (``geometry``, ``legend.D``).
    source
        The file, for the message.
    """
    geoms = [d[1] for d in doors]
    if not geoms:
        return
    tree = shapely.STRtree(geoms)
    group = list(range(len(geoms)))

    def root(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    for i, g in enumerate(geoms):
        for j in tree.query(g, predicate="intersects"):
            group[root(int(j))] = root(i)
    members: dict[int, list[int]] = {}
    for i in range(len(geoms)):
        members.setdefault(root(i), []).append(i)
    for idx in members.values():
        foot = geoms[idx[0]] if len(idx) == 1 else shapely.union_all([geoms[i] for i in idx])
        n = door_wall_contacts(walkable, foot)
        if n >= 2:
            continue
        name, _, item, field = doors[idx[0]]
        others = [doors[i][0] for i in idx[1:]]
        with_ = f" (with the doors it touches: {', '.join(others)})" if others else ""
        found = ("stands in open floor (touches no wall)" if n == 0
                 else "touches a wall in one place only")
        raise LayoutError(f"door '{name}'{with_} {found}; expected a door to fill a gap in a "
                          "wall, touching walls on both sides", source=source, item=item,
                          field=field)


def _frozen(mapping: Mapping | None) -> Mapping:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True)
class Door:
    """A named door: a footprint polygon inside the walkable area and its state.

    Parameters
    ----------
    name
        Identifier used by tasks (``doors_closed`` / ``doors_opened``).
    geometry
        Footprint polygon of the doorway, in metres.
    is_open
        Whether people can pass. A closed door is a wall.
    """

    name: str
    geometry: Polygon
    is_open: bool = True

    @property
    def centre(self) -> tuple[float, float]:
        """Centroid of the door's polygon, ``(x, y)`` in metres.

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> load_venue("deepmind").layout.door("west_door").centre
        (10.5, 7.0)
        """
        c = self.geometry.centroid
        return (float(c.x), float(c.y))


@dataclass(frozen=True)
class Layout:
    """An immutable floorplan in metres.

    Parameters
    ----------
    name
        Layout id (``fourroom``, ``deepmind``, ...).
    walkable
        Walkable area with all doors open (holes are obstacles).
    doors
        Named doors, footprints inside ``walkable``.
    points
        Named points (starts, goals), ``name -> (x, y)``.
    regions
        Optional named regions (rooms).
    metadata
        Provenance, licence, ``approximation`` flag, units, georeference, ...
    """

    name: str
    walkable: Polygon | MultiPolygon
    doors: tuple[Door, ...] = ()
    points: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    regions: Mapping[str, Polygon] = field(default_factory=dict)
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_name(self.name)
        object.__setattr__(self, "doors", tuple(self.doors))
        object.__setattr__(
            self, "points", _frozen({k: (float(v[0]), float(v[1])) for k, v in self.points.items()})
        )
        object.__setattr__(self, "regions", _frozen(self.regions))
        object.__setattr__(self, "metadata", _frozen(self.metadata))
        names = [d.name for d in self.doors]
        if len(set(names)) != len(names):
            raise LayoutError(f"door names must be unique, got {names}", source=self.name)

    # --- geometry ---------------------------------------------------------------------------
    @property
    def free_area(self) -> BaseGeometry:
        """Walkable area minus closed doors: where an agent may be."""
        closed = [d.geometry for d in self.doors if not d.is_open]
        if not closed:
            return self.walkable
        return self.walkable.difference(shapely.union_all(closed))

    @property
    def sealed_free_area(self) -> BaseGeometry:
        """:attr:`free_area` without cracks beside its closed doors: what exact geometry
        (the reference geodesic, :class:`~snap_behav.analysis.reference.ReferenceCache`)
        measures in.

        Within :data:`SLIVER_M` (1 mm) of a closed door, free ground thinner than that is
        removed (a morphological opening of the free area near the doors). On a turned plan a
        door's footprint and the wall gap it fills do not meet exactly, and the difference
        kept a crack thinner than a millimetre through the wall, which the exact geodesic
        walked through (a stranger's hall plan turned 37 deg, session 13: shortest 23.9 m
        through the closed door, 66.8 m round it). :attr:`free_area` itself is left as it
        was: the rasters and the generator's task picks (the committed suites) are built
        from it, and no cell centre lies in such a crack.
        """
        free = self.free_area
        closed = [d.geometry for d in self.doors if not d.is_open]
        if not closed:
            return free
        near = free.intersection(shapely.union_all(closed).buffer(2 * SLIVER_M,
                                                                  join_style="mitre"))
        kept = near.buffer(-SLIVER_M / 2, join_style="mitre").buffer(SLIVER_M / 2,
                                                                      join_style="mitre")
        cracks = near.difference(kept.buffer(1e-9, join_style="mitre"))
        return free.difference(cracks) if not cracks.is_empty else free

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the walkable area (all doors included)."""
        return tuple(float(b) for b in self.walkable.bounds)  # type: ignore[return-value]

    @property
    def size(self) -> tuple[float, float]:
        """Width and height of the layout's bounds, ``(x, y)`` in metres.

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> load_venue("deepmind").layout.size
        (29.0, 26.0)
        """
        xmin, ymin, xmax, ymax = self.bounds
        return (xmax - xmin, ymax - ymin)

    @property
    def approximation(self) -> bool:
        """True for a labelled stand-in (e.g. the shipped FEP plan)."""
        return bool(self.metadata.get("approximation", False))

    def is_free(self, x: float, y: float) -> bool:
        """Whether the point lies in the free area (closed doors are walls)."""
        return bool(self.free_area.covers(Point(x, y)))

    # --- doors ------------------------------------------------------------------------------
    def door(self, name: str) -> Door:
        """The door called ``name``.

        Raises
        ------
        LayoutError
            No door of that name; the message lists the layout's doors.

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> load_venue("deepmind").layout.door("west_door").name
        'west_door'
        """
        for d in self.doors:
            if d.name == name:
                return d
        raise LayoutError(
            f"unknown door '{name}'; this layout has {[d.name for d in self.doors]}",
            source=self.name,
        )

    def with_doors(self, **states: bool) -> Layout:
        """Return a copy with the named doors set open (True) or closed (False)."""
        for n in states:
            self.door(n)
        doors = tuple(
            replace(d, is_open=bool(states[d.name])) if d.name in states else d for d in self.doors
        )
        return replace(self, doors=doors)

    def with_metadata(self, **items: Any) -> Layout:
        """A copy of the layout with ``items`` added to (or replacing entries of) its metadata.

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> layout = load_venue("deepmind").layout
        >>> layout.with_metadata(note="copy").metadata["note"]
        'copy'
        >>> "note" in layout.metadata
        False
        """
        meta = dict(self.metadata)
        meta.update(items)
        return replace(self, metadata=meta)

    def point(self, name: str) -> tuple[float, float]:
        """The named point ``name`` (e.g. a start or the goal), ``(x, y)`` in metres.

        Raises
        ------
        LayoutError
            No point of that name; the message lists the layout's points.

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> layout = load_venue("deepmind").layout
        >>> layout.point("goal") == layout.points["goal"]
        True
        """
        if name not in self.points:
            raise LayoutError(
                f"unknown point '{name}'; this layout names {sorted(self.points)}", source=self.name
            )
        return self.points[name]
