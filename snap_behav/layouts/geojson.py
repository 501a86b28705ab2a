"""GeoJSON floorplans in local metres, and the indoor subset of Apple's IMDF in lon/lat.

Local-metre GeoJSON (schema ``data/schemas/geojson-layout.schema.json``): a FeatureCollection
whose features carry ``properties.role``:

========== =================== ===============================================================
role       geometry            meaning
========== =================== ===============================================================
walkable   Polygon, Multi-     floor people can stand on (features are united)
obstacle   Polygon, Multi-     removed from the walkable area (walls, pillars, counters)
door       Polygon, LineString doorway footprint (a line is buffered to ``door_depth``);
                               ``name``, ``open`` (default true); added to the walkable area;
                               it must fill a gap in a wall (touch walls on both sides)
start      Point               a named start (``name``)
goal       Point               a named goal (``name``, default ``goal``)
region     Polygon             a named region (room), optional
========== =================== ===============================================================

Coordinates are kept as given (x east, y north, metres). Top-level ``properties`` (or
``metadata``) of the collection become the layout's metadata (``name``, ``provenance``,
``licence``, ``approximation``, ...).

IMDF (Apple Indoor Mapping Data Format) is recognised when features carry ``feature_type``. The
indoor subset read here: ``level`` (the floor outline; pick one with ``level=`` ordinal or id),
``unit`` (rooms, walkways, ...; categories in :data:`IMDF_BLOCKED_UNITS` are not walkable) and
``opening`` (doorways, LineStrings along unit boundaries). Walls are drawn along every unit
boundary (``wall_thickness``), then cut open at each opening; openings on the building's outline
are entrances (``metadata["imdf_entrances"]``, kept without the wall check). Features with a
snap-behav ``properties.role`` (start, goal, region, ...) may be mixed in. Positions are WGS84
lon/lat, projected to local metres about the venue centroid (equirectangular tangent plane; error
well under 0.1 % across a building) and then shifted so the plan's lower-left is (0, 0). The
georeference (centroid, offset, projection) is kept in ``metadata["georeference"]``; see
:func:`local_to_lonlat`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import LineString, MultiPolygon, Point, Polygon, mapping, shape
from shapely.geometry.base import BaseGeometry

from snap_behav.errors import InputError, LayoutError
from snap_behav.io import checks
from snap_behav.io.text import decode, parse_json, read_text
from snap_behav.layouts.model import Door, Layout, check_doors_bridge_walls

ROLES = ("walkable", "obstacle", "door", "start", "goal", "region")
IMDF_TYPES = frozenset({
    "address", "amenity", "anchor", "building", "detail", "fixture", "footprint", "geofence",
    "kiosk", "level", "manifest", "occupant", "opening", "relationship", "section", "unit",
    "venue",
})
IMDF_BLOCKED_UNITS = frozenset({
    "structure", "shaft", "opentobelow", "nonpublic", "column", "wall", "elevator", "escalator",
    "stairs", "steps", "firstaid", "unenclosedarea",
})
"""IMDF unit categories treated as not walkable (no standing area on this level)."""
EARTH_RADIUS_M = 6_371_008.8  # IUGG mean Earth radius
#: Largest |coordinate| accepted in a local-metre plan, and the plan's largest and smallest
#: extent (m): a campus fits, a 1e9 m plan (whose grid would not fit in memory) does not, nor
#: a 1 cm one (lon/lat given as metres).
MAX_COORD_M = 1e7
MAX_EXTENT_M = 20_000.0
MIN_EXTENT_M = 1.0
#: Limits on an IMDF zip: bytes per member, bytes in all, and the inflation ratio of a member.
MAX_MEMBER_BYTES = 256 << 20
MAX_ARCHIVE_BYTES = 512 << 20
MAX_RATIO = 200


# --------------------------------------------------------------------------------------------
# geometry checks
# --------------------------------------------------------------------------------------------
def _position(p: Any, source: str, item: str) -> tuple[float, float]:
    if (isinstance(p, list | tuple) and len(p) >= 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in p[:2])
            and all(math.isfinite(v) and abs(v) <= MAX_COORD_M for v in p[:2])):
        return (float(p[0]), float(p[1]))
    raise LayoutError(f"expected a position [x, y] of two finite numbers of at most "
                      f"{MAX_COORD_M:g} in size, got {_short(p)}",
                      source=source, item=item, field="geometry.coordinates")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _props(feat: Mapping, source: str, item: str) -> Mapping:
    """A feature's ``properties`` (``{}`` when null); anything but an object is refused."""
    props = feat.get("properties")
    if props is None:
        return {}
    if not isinstance(props, Mapping):
        raise LayoutError(f"expected an object (or null), got {_short(props)}", source=source,
                          item=item, field="properties")
    return props


def _param(value: Any, name: str, source: str, **bounds: Any) -> float:
    """A numeric loading parameter (door depth, wall thickness), finite and in range."""
    try:
        return checks.number(value, source=source, field=name, **bounds)
    except InputError as exc:
        raise LayoutError(exc.detail, source=source, field=name) from None


def _check_extent(geom: BaseGeometry, source: str) -> None:
    x0, y0, x1, y1 = geom.bounds
    w, h = x1 - x0, y1 - y0
    if not (max(w, h) <= MAX_EXTENT_M):
        raise LayoutError(f"the plan spans {w:.4g} x {h:.4g} m; at most {MAX_EXTENT_M:g} m a side "
                          "is accepted (coordinates in metres?)", source=source,
                          field="geometry.coordinates")
    if max(w, h) < MIN_EXTENT_M:
        raise LayoutError(f"the plan spans {w:.4g} x {h:.4g} m; expected at least "
                          f"{MIN_EXTENT_M:g} m a side (were lon/lat given as metres, or metres "
                          "as lon/lat?)", source=source, field="geometry.coordinates")


def _check_ring(ring: Any, source: str, item: str, which: str) -> list[tuple[float, float]]:
    if not isinstance(ring, list) or len(ring) < 4:
        raise LayoutError(
            f"{which} must be a closed ring of at least 4 positions (first = last), got "
            f"{len(ring) if isinstance(ring, list) else ring!r}",
            source=source, item=item, field="geometry.coordinates")
    pts = [_position(p, source, item) for p in ring]
    if pts[0] != pts[-1]:
        raise LayoutError(
            f"{which} is not closed: first position {list(pts[0])} differs from the last "
            f"{list(pts[-1])}; expected the ring to end where it starts",
            source=source, item=item, field="geometry.coordinates")
    return pts


def _check_polygon_coords(geom: Mapping, source: str, item: str) -> None:
    kind = geom.get("type")
    polys = [geom.get("coordinates")] if kind == "Polygon" else geom.get("coordinates")
    if not isinstance(polys, list):
        raise LayoutError("expected a coordinates array", source=source, item=item,
                          field="geometry.coordinates")
    for pi, rings in enumerate(polys):
        if not isinstance(rings, list) or not rings:
            raise LayoutError("expected a list of rings", source=source, item=item,
                              field="geometry.coordinates")
        for ri, ring in enumerate(rings):
            label = "outer ring" if ri == 0 else f"hole {ri}"
            if kind == "MultiPolygon":
                label = f"polygon {pi} {label}"
            _check_ring(ring, source, item, label)


def _geometry(feat: Mapping, source: str, item: str, allowed: Sequence[str]) -> BaseGeometry:
    """The feature's geometry as shapely, after checking closure, type and validity."""
    geom = feat.get("geometry")
    if not isinstance(geom, Mapping) or "type" not in geom:
        raise LayoutError("expected a GeoJSON geometry object", source=source, item=item,
                          field="geometry")
    kind = geom["type"]
    if kind not in allowed:
        raise LayoutError(f"expected geometry type {' or '.join(allowed)}, got {kind!r}",
                          source=source, item=item, field="geometry.type")
    if kind in ("Polygon", "MultiPolygon"):
        _check_polygon_coords(geom, source, item)
    elif kind == "Point":
        _position(geom.get("coordinates"), source, item)
    elif kind == "LineString":
        coords = geom.get("coordinates")
        if not isinstance(coords, list) or len(coords) < 2:
            raise LayoutError("expected a LineString of at least 2 positions", source=source,
                              item=item, field="geometry.coordinates")
        for p in coords:
            _position(p, source, item)
    try:
        g = shape(geom)
    except Exception as exc:  # noqa: BLE001 - shapely raises several types
        raise LayoutError(f"not a valid {kind}: {exc}", source=source, item=item,
                          field="geometry") from None
    if kind in ("Polygon", "MultiPolygon") and not g.is_valid:
        reason = shapely.is_valid_reason(g)
        raise LayoutError(
            f"invalid polygon ({reason}); expected a simple polygon whose edges do not cross "
            "themselves", source=source, item=item, field="geometry")
    if g.is_empty:
        raise LayoutError("empty geometry", source=source, item=item, field="geometry")
    return g


def _label(value: Any) -> str | None:
    """A plain name, or the first label of an IMDF ``{"en": "..."}`` labels object."""
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping) and value:
        return str(next(iter(value.values())))
    return None


def _feature_item(i: int, feat: Any) -> str:
    """How a message names feature ``i`` (0-based index into ``features``): its number counted
    from 1, as log rows are, with its ``id`` and ``properties.name`` when it has them, e.g.
    ``feature 12 (name 'G')``, ``feature 6 (id o1, name 'door_a')``."""
    tags = []
    if isinstance(feat, Mapping):
        if feat.get("id") is not None:
            tags.append(f"id {feat['id']}")
        props = feat.get("properties")
        nm = _label(props.get("name")) if isinstance(props, Mapping) else None
        if nm:
            tags.append(f"name {nm[:60]!r}")
    return f"feature {i + 1}" + (f" ({', '.join(tags)})" if tags else "")


# --------------------------------------------------------------------------------------------
# assembling a layout
# --------------------------------------------------------------------------------------------
def _assemble(name: str, walkable: BaseGeometry, obstacles: list[BaseGeometry],
              doors: list[tuple[str, BaseGeometry, bool, str]],
              points: list[tuple[str, tuple[float, float], str, str]],
              regions: dict[str, BaseGeometry], metadata: dict[str, Any],
              source: str, entrances: frozenset[str] = frozenset()) -> Layout:
    """Combine the parts; check doors fill gaps in walls and points lie on free ground.

    ``entrances`` (IMDF openings on the building's outline, which lead outdoors) are kept
    without the wall check: the plan holds no floor beyond them.
    """
    _check_extent(walkable, source)
    if obstacles:
        walkable = walkable.difference(shapely.union_all(obstacles))
    door_objs = []
    for dname, geom, is_open, item in doors:
        if not geom.intersects(walkable):
            raise LayoutError(
                f"door '{dname}' touches no walkable area; expected its footprint to overlap "
                "or border the walkable floor", source=source, item=item, field="geometry")
        door_objs.append(Door(dname, geom, is_open))
    if door_objs:
        walkable = shapely.union_all([walkable] + [d.geometry for d in door_objs])
    walkable = shapely.make_valid(walkable)
    walkable = _polygonal(walkable)
    if walkable.is_empty or walkable.area <= 0:
        raise LayoutError("no walkable area (after removing obstacles)", source=source,
                          field="role")
    # a door standing in open floor (or leaning on one wall) is refused (issue 20)
    check_doors_bridge_walls(walkable, [(d.name, d.geometry, item, "geometry")
                                        for d, (_, _, _, item) in zip(door_objs, doors,
                                                                      strict=True)
                                        if d.name not in entrances], source)
    layout = Layout(name, walkable, tuple(door_objs), {}, regions, metadata)
    free = layout.free_area
    pts: dict[str, tuple[float, float]] = {}
    for pname, xy, role, item in points:
        if pname in pts:
            raise LayoutError(f"point name '{pname}' is used twice; expected unique names",
                              source=source, item=item, field="properties.name")
        if not free.covers(Point(xy)):
            raise LayoutError(
                f"{role} '{pname}' at ({xy[0]:.2f}, {xy[1]:.2f}) lies inside a wall or outside "
                "the walkable area; expected a point on free floor",
                source=source, item=item, field="geometry")
        pts[pname] = xy
    return Layout(name, walkable, tuple(door_objs), pts, regions, metadata)


def _polygonal(geom: BaseGeometry) -> Polygon | MultiPolygon:
    """Keep the polygonal part of a geometry (make_valid may add stray lines)."""
    if isinstance(geom, Polygon | MultiPolygon):
        return geom
    parts = [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon | MultiPolygon)]
    polys: list[Polygon] = []
    for p in parts:
        polys.extend(p.geoms if isinstance(p, MultiPolygon) else [p])
    if not polys:
        return Polygon()
    return polys[0] if len(polys) == 1 else MultiPolygon(polys)


def _door_footprint(geom: BaseGeometry, depth: float) -> BaseGeometry:
    if isinstance(geom, LineString):
        return geom.buffer(depth / 2.0, cap_style="flat")
    return geom


def _collection_meta(doc: Mapping) -> dict[str, Any]:
    meta: dict[str, Any] = {}
    for key in ("metadata", "properties"):
        if isinstance(doc.get(key), Mapping):
            meta.update(doc[key])
    return meta


# --------------------------------------------------------------------------------------------
# local-metre GeoJSON
# --------------------------------------------------------------------------------------------
def parse_geojson(doc: Any, source: str = "<geojson>", name: str | None = None, *,
                  door_depth: float = 0.5, level: int | str | None = None,
                  wall_thickness: float = 0.3) -> Layout:
    """Build a :class:`Layout` from a parsed GeoJSON document (local metres or IMDF).

    Parameters
    ----------
    doc
        The parsed FeatureCollection.
    source
        File name used in error messages.
    name
        Layout name (default: the collection's ``name`` property, else the file stem).
    door_depth
        Depth (m) given to doors drawn as LineStrings.
    level, wall_thickness
        IMDF only: the level (ordinal or id) to read, and the thickness of the walls drawn along
        unit boundaries.
    """
    if not isinstance(doc, Mapping) or doc.get("type") != "FeatureCollection":
        raise LayoutError("expected a GeoJSON FeatureCollection", source=source, field="type")
    door_depth = _param(door_depth, "door_depth", source, positive=True, maximum=100.0)
    wall_thickness = _param(wall_thickness, "wall_thickness", source, positive=True,
                            maximum=100.0)
    feats = doc.get("features")
    if not isinstance(feats, list):
        raise LayoutError("expected a 'features' array", source=source, field="features")
    for i, f in enumerate(feats):
        if not isinstance(f, Mapping) or f.get("type") != "Feature":
            raise LayoutError("expected a GeoJSON Feature object", source=source,
                              item=_feature_item(i, f), field="type")
    for i, f in enumerate(feats):
        ft = f.get("feature_type")
        if ft is not None and not isinstance(ft, str):
            raise LayoutError(f"expected an IMDF feature type name (text), got {_short(ft)}",
                              source=source, item=_feature_item(i, f), field="feature_type")
        _props(f, source, _feature_item(i, f))
    if any("feature_type" in f for f in feats):
        return _parse_imdf(doc, feats, source, name, level=level,
                           wall_thickness=wall_thickness, door_depth=door_depth)
    meta = _collection_meta(doc)
    walk, obstacles, doors, points, regions = [], [], [], [], {}
    for i, feat in enumerate(feats):
        item, props, role = _tagged(i, feat, source)
        _role_feature(role, feat, props, item, source, walk, obstacles, doors, points, regions,
                      door_depth)
    if not walk:
        raise LayoutError("no feature with role 'walkable'; expected at least one floor polygon",
                          source=source, field="properties.role")
    walkable = shapely.union_all(walk)
    metadata = {"units": "m", "format": "geojson", "source_file": Path(source).name}
    metadata.update(meta)
    lname = str(name or meta.get("name") or Path(source).stem)
    return _assemble(lname, walkable, obstacles, doors, points, regions, metadata, source)


def _tagged(i: int, feat: Mapping, source: str) -> tuple[str, Mapping, str]:
    """The item label, properties and role of the ``i``-th feature, a snap-behav role.

    Raises
    ------
    LayoutError
        The feature's ``properties.role`` is not one of :data:`ROLES` (names the feature).
    """
    item = _feature_item(i, feat)
    props = _props(feat, source, item)
    role = props.get("role")
    if role not in ROLES:
        raise LayoutError(f"unknown role {role!r}; expected one of {', '.join(ROLES)}",
                          source=source, item=item, field="properties.role")
    return item, props, role


def _role_feature(role: str, feat: Mapping, props: Mapping, item: str, source: str,
                  walk: list, obstacles: list, doors: list, points: list, regions: dict,
                  door_depth: float) -> None:
    """Sort one role-tagged feature into its list (shared by GeoJSON and IMDF)."""
    poly = ("Polygon", "MultiPolygon")
    if role == "walkable":
        walk.append(_geometry(feat, source, item, poly))
    elif role == "obstacle":
        obstacles.append(_geometry(feat, source, item, poly))
    elif role == "region":
        rname = _label(props.get("name"))
        if not rname:
            raise LayoutError("a region needs a 'name'", source=source, item=item,
                              field="properties.name")
        if rname in regions:
            raise LayoutError(f"region name '{rname}' is used twice; expected unique names",
                              source=source, item=item, field="properties.name")
        regions[rname] = _geometry(feat, source, item, poly)
    elif role == "door":
        g = _door_footprint(_geometry(feat, source, item, ("Polygon", "LineString")), door_depth)
        dname = _label(props.get("name")) or f"door{len(doors)}"
        is_open = props.get("open", True)
        if not isinstance(is_open, bool):
            raise LayoutError(f"expected true or false, got {is_open!r}", source=source,
                              item=item, field="properties.open")
        doors.append((dname, g, is_open, item))
    else:  # start / goal
        g = _geometry(feat, source, item, ("Point",))
        pname = _label(props.get("name")) or (role if role == "goal" else f"start{len(points)}")
        points.append((pname, (float(g.x), float(g.y)), role, item))


# --------------------------------------------------------------------------------------------
# IMDF
# --------------------------------------------------------------------------------------------
def lonlat_to_local(lonlat: np.ndarray, lon0: float, lat0: float) -> np.ndarray:
    """Equirectangular projection of ``(..., 2)`` lon/lat degrees to metres about (lon0, lat0)."""
    ll = np.asarray(lonlat, dtype=float)
    k = math.radians(1.0) * EARTH_RADIUS_M
    x = (ll[..., 0] - lon0) * k * math.cos(math.radians(lat0))
    y = (ll[..., 1] - lat0) * k
    return np.stack([x, y], axis=-1)


def local_to_lonlat(layout: Layout, xy: np.ndarray) -> np.ndarray:
    """Inverse of the IMDF projection: plan metres ``(..., 2)`` -> lon/lat degrees."""
    geo = layout.metadata.get("georeference")
    if not geo:
        raise LayoutError("the layout has no georeference (it was not loaded from lon/lat)",
                          source=layout.name, field="metadata.georeference")
    lon0, lat0 = geo["centroid_lonlat"]
    dx, dy = geo["offset_m"]
    p = np.asarray(xy, dtype=float)
    k = math.radians(1.0) * EARTH_RADIUS_M
    lon = lon0 + (p[..., 0] + dx) / (k * math.cos(math.radians(lat0)))
    lat = lat0 + (p[..., 1] + dy) / k
    return np.stack([lon, lat], axis=-1)


def _project(g: BaseGeometry, f) -> BaseGeometry:
    return shapely.transform(g, f)


def _parse_imdf(doc: Mapping, feats: list, source: str, name: str | None, *,
                level: int | str | None, wall_thickness: float, door_depth: float) -> Layout:
    for i, f in enumerate(feats):
        ft = f.get("feature_type")
        if ft is not None and ft not in IMDF_TYPES:
            raise LayoutError(f"unknown IMDF feature_type {ft!r}; expected one of "
                              f"{', '.join(sorted(IMDF_TYPES))}", source=source,
                              item=_feature_item(i, f), field="feature_type")
    levels = [(i, f) for i, f in enumerate(feats) if f.get("feature_type") == "level"]
    level_id = None
    if levels:
        if level is None:
            chosen = [x for x in levels if _props(x[1], source, "level").get("ordinal", 0) == 0]
            chosen = chosen or levels[:1]
        else:
            chosen = [x for x in levels if x[1].get("id") == level
                      or _props(x[1], source, "level").get("ordinal") == level]
            if not chosen:
                known = [(f.get("id"), _props(f, source, "feature").get("ordinal"))
                         for _, f in levels]
                raise LayoutError(
                    f"no IMDF level with ordinal or id {level!r}; levels (id, ordinal): {known}",
                    source=source, field="level")
        li, lfeat = chosen[0]
        level_id = lfeat.get("id")
        level_geom = _geometry(lfeat, source, _feature_item(li, lfeat), ("Polygon", "MultiPolygon"))
    else:
        level_geom = None

    def on_level(f: Mapping) -> bool:
        lid = _props(f, source, "feature").get("level_id")
        return level_id is None or lid is None or lid == level_id

    units = [(i, f) for i, f in enumerate(feats) if f.get("feature_type") == "unit" and on_level(f)]
    openings = [(i, f) for i, f in enumerate(feats)
                if f.get("feature_type") == "opening" and on_level(f)]
    tagged = [(i, f) for i, f in enumerate(feats)
              if "role" in _props(f, source, "feature") and on_level(f)]
    if not units and level_geom is None:
        raise LayoutError("IMDF input without 'unit' or 'level' features; expected the indoor "
                          "subset (units, openings, level)", source=source, field="feature_type")
    # geometry in lon/lat, checked, then projected about the centroid of everything used
    unit_geoms = []
    for i, f in units:
        item = _feature_item(i, f)
        g = _geometry(f, source, item, ("Polygon", "MultiPolygon"))
        cat = str(_props(f, source, "feature").get("category", "unspecified")).lower()
        unit_geoms.append((g, cat not in IMDF_BLOCKED_UNITS, item))
    open_geoms = [(i, f, _geometry(f, source, _feature_item(i, f), ("LineString", "Polygon")))
                  for i, f in openings]
    everything = [g for g, _, _ in unit_geoms] + ([level_geom] if level_geom is not None else [])
    lon_min, lat_min, lon_max, lat_max = shapely.union_all(everything).bounds
    if not (-180 <= lon_min and lon_max <= 180 and -90 <= lat_min and lat_max <= 90):
        raise LayoutError(f"IMDF positions are WGS84 lon/lat; expected longitudes within "
                          f"[-180, 180] and latitudes within [-90, 90], got lon "
                          f"[{lon_min:g}, {lon_max:g}], lat [{lat_min:g}, {lat_max:g}]",
                          source=source, field="geometry.coordinates")
    c = shapely.union_all(everything).centroid
    lon0, lat0 = float(c.x), float(c.y)

    def proj(a: np.ndarray) -> np.ndarray:
        return lonlat_to_local(a, lon0, lat0)

    units_m = [(_project(g, proj), walk, item) for g, walk, item in unit_geoms]
    level_m = _project(level_geom, proj) if level_geom is not None else None
    if units_m:
        walk_units = [g for g, walk, _ in units_m if walk]
        if not walk_units:
            raise LayoutError("every IMDF unit has a non-walkable category "
                              f"({', '.join(sorted(IMDF_BLOCKED_UNITS))})", source=source,
                              field="properties.category")
        floor = shapely.union_all(walk_units)
        walls = shapely.union_all([g.boundary for g, _, _ in units_m]).buffer(
            wall_thickness / 2.0, cap_style="flat", join_style="mitre")
        blocked = [g for g, walk, _ in units_m if not walk]
    else:
        floor, walls, blocked = level_m, level_m.boundary.buffer(wall_thickness / 2.0), []
    walkable = floor.difference(walls)
    doors: list[tuple[str, BaseGeometry, bool, str]] = []
    entrances: set[str] = set()
    for k, (i, f, g) in enumerate(open_geoms):
        props = _props(f, source, _feature_item(i, f))
        gm = _project(g, proj)
        depth = max(door_depth, wall_thickness * 1.5)
        whole = _door_footprint(gm, depth)
        foot = whole.intersection(floor)
        dname = _label(props.get("name")) or f"opening{k}"
        if whole.difference(floor).area > 0.25 * whole.area:
            entrances.add(dname)  # on the outline: it leads outdoors
        is_open = props.get("open", True)
        if not isinstance(is_open, bool):
            raise LayoutError(f"expected true or false, got {is_open!r}", source=source,
                              item=_feature_item(i, f), field="properties.open")
        if foot.is_empty:
            foot = _door_footprint(gm, depth)
        doors.append((dname, _polygonal(shapely.make_valid(foot)), is_open, _feature_item(i, f)))
    extra_walk: list = []
    obstacles: list = list(blocked)
    points: list = []
    regions: dict = {}
    for i, f in tagged:
        item, props, role = _tagged(i, f, source)
        projected = dict(f)
        g = _geometry(f, source, item, ("Point", "Polygon", "MultiPolygon", "LineString"))
        projected["geometry"] = mapping(_project(g, proj))
        _role_feature(role, projected, props, item, source, extra_walk, obstacles, doors,
                      points, regions, door_depth)
    if extra_walk:
        walkable = shapely.union_all([walkable] + extra_walk)
    # shift so the lower-left of the plan is (0, 0)
    frame = shapely.union_all([walkable] + ([level_m] if level_m is not None else []))
    dx, dy = float(frame.bounds[0]), float(frame.bounds[1])

    def shift(g: BaseGeometry) -> BaseGeometry:
        return shapely.affinity.translate(g, -dx, -dy)

    walkable = shift(walkable)
    obstacles = [shift(g) for g in obstacles]
    doors = [(n, shift(g), o, it) for n, g, o, it in doors]
    points = [(n, (xy[0] - dx, xy[1] - dy), r, it) for n, xy, r, it in points]
    regions = {k: shift(v) for k, v in regions.items()}
    for (_i, f), (g, _, _) in zip(units, units_m, strict=True):
        nm = _label(_props(f, source, "feature").get("name"))
        if nm and nm not in regions:
            regions[nm] = shift(g)
    meta = _collection_meta(doc)
    metadata: dict[str, Any] = {
        "units": "m",
        "format": "imdf",
        "source_file": Path(source).name,
        "georeference": {
            "crs": "EPSG:4326",
            "projection": "equirectangular tangent plane about the centroid, then shifted",
            "centroid_lonlat": [lon0, lat0],
            "offset_m": [dx, dy],
            "level_id": level_id,
        },
        "wall_thickness": wall_thickness,
        "extent": [0.0, 0.0, float(frame.bounds[2] - dx), float(frame.bounds[3] - dy)],
    }
    if entrances:
        metadata["imdf_entrances"] = sorted(entrances)
    metadata.update(meta)
    lname = str(name or meta.get("name") or Path(source).stem)
    return _assemble(lname, walkable, obstacles, doors, points, regions, metadata, source,
                     frozenset(entrances))


# --------------------------------------------------------------------------------------------
# files
# --------------------------------------------------------------------------------------------
def load_geojson(path: str | Path, name: str | None = None, *, door_depth: float = 0.5,
                 level: int | str | None = None, wall_thickness: float = 0.3) -> Layout:
    """Load a GeoJSON (local metres) or IMDF (lon/lat) floorplan file.

    Parameters
    ----------
    path
        ``.geojson`` / ``.json`` file holding one FeatureCollection.
    name
        Layout name; default the collection's ``name`` property or the file stem.
    door_depth, level, wall_thickness
        See :func:`parse_geojson`.

    Examples
    --------
    A 6 x 3 m hall with one start point, written to a temporary file and read back:

    >>> import json, tempfile
    >>> from pathlib import Path
    >>> from snap_behav.layouts.geojson import load_geojson
    >>> doc = {"type": "FeatureCollection", "properties": {"name": "hall"}, "features": [
    ...     {"type": "Feature", "properties": {"role": "walkable"}, "geometry": {
    ...         "type": "Polygon", "coordinates": [[[0, 0], [6, 0], [6, 3], [0, 3], [0, 0]]]}},
    ...     {"type": "Feature", "properties": {"role": "start", "name": "S"},
    ...      "geometry": {"type": "Point", "coordinates": [1, 1]}}]}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp) / "hall.geojson"
    ...     _ = path.write_text(json.dumps(doc))
    ...     layout = load_geojson(path)
    >>> layout.name, layout.walkable.area, layout.point("S")
    ('hall', 18.0, (1.0, 1.0))
    """
    path = Path(path)
    text = read_text(path, "a GeoJSON floorplan", error=LayoutError)
    doc = parse_json(text, path, LayoutError)
    return parse_geojson(doc, source=str(path), name=name, door_depth=door_depth, level=level,
                         wall_thickness=wall_thickness)


IMDF_FILES = ("level", "unit", "opening", "venue", "building", "footprint", "section",
              "amenity", "anchor", "fixture", "kiosk", "occupant", "detail", "geofence",
              "relationship", "address")


def is_imdf_archive(path: str | Path) -> bool:
    """Whether ``path`` is an IMDF archive: a folder or ``.zip``/``.imdf`` with ``unit.geojson``."""
    import zipfile

    path = Path(path)
    if path.is_dir():
        return (path / "unit.geojson").is_file() or (path / "level.geojson").is_file()
    if path.suffix.lower() in (".zip", ".imdf") and zipfile.is_zipfile(path):
        try:
            with zipfile.ZipFile(path) as z:
                return any(Path(n).name in ("unit.geojson", "level.geojson")
                           for n in z.namelist())
        except (zipfile.BadZipFile, OSError, ValueError) as exc:
            raise LayoutError(f"not a readable zip archive: {exc}", source=path) from None
    return False


def _zip_texts(path: Path) -> dict[str, str]:
    """The ``.geojson`` members of an IMDF zip, by base name, decoded; with limits on each
    member's size, the total and the inflation ratio (no zip bomb), and on duplicate names."""
    import zipfile

    texts: dict[str, str] = {}
    where: dict[str, str] = {}
    total = 0
    try:
        with zipfile.ZipFile(path) as z:
            for info in sorted(z.infolist(), key=lambda i: i.filename):
                n = info.filename
                if not n.endswith(".geojson") or info.is_dir():
                    continue
                src = f"{path}/{n}"
                base = Path(n).name
                if base in texts:
                    raise LayoutError(f"two members are named {base} ({where[base]} and {n}); "
                                      "expected one file per feature type", source=path)
                size = info.file_size
                if size > MAX_MEMBER_BYTES or total + size > MAX_ARCHIVE_BYTES or (
                        size > (1 << 20) and size > MAX_RATIO * max(info.compress_size, 1)):
                    raise LayoutError(
                        f"inflates to {size} bytes from {info.compress_size}; at most "
                        f"{MAX_MEMBER_BYTES} bytes a member, {MAX_ARCHIVE_BYTES} in all and a "
                        f"ratio of {MAX_RATIO} are accepted", source=src)
                with z.open(info) as f:
                    data = f.read(size + 1)
                if len(data) > size:  # the header lied about the size
                    raise LayoutError("member is larger than its header says", source=src)
                total += len(data)
                texts[base] = decode(data, src, "GeoJSON", LayoutError)
                where[base] = n
    except LayoutError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError,
            NotImplementedError) as exc:
        raise LayoutError(f"not a readable zip archive: {exc}", source=path) from None
    return texts


def load_imdf_archive(path: str | Path, name: str | None = None, *, door_depth: float = 0.5,
                      level: int | str | None = None, wall_thickness: float = 0.3) -> Layout:
    """Load an IMDF archive (one ``<feature_type>.geojson`` per type, as Apple ships it).

    ``path`` is the unpacked folder or the ``.zip`` / ``.imdf`` file. The files listed in
    :data:`IMDF_FILES` are merged into one collection and read by :func:`parse_geojson`;
    features without ``feature_type`` get it from their file name. A ``snap.geojson`` file may add
    role-tagged starts and goals (lon/lat).
    """
    path = Path(path)
    texts: dict[str, str] = {}
    if path.is_dir():
        for p in sorted(path.glob("*.geojson")):
            texts[p.name] = read_text(p, "GeoJSON", error=LayoutError)
    else:
        texts = _zip_texts(path)
    features: list[Any] = []
    for fname, text in texts.items():
        stem = fname[: -len(".geojson")]
        if stem not in IMDF_FILES and stem != "snap":
            continue
        doc = parse_json(text, f"{path}/{fname}", LayoutError)
        feats = doc.get("features") if isinstance(doc, Mapping) else None
        if not isinstance(feats, list):
            raise LayoutError("expected a FeatureCollection with a 'features' array",
                              source=f"{path}/{fname}", field="features")
        for f in feats:
            if isinstance(f, Mapping) and stem in IMDF_FILES and "feature_type" not in f:
                f = {**f, "feature_type": stem}
            features.append(f)
    if not features:
        raise LayoutError("no IMDF features found; expected unit.geojson, opening.geojson and "
                          "level.geojson", source=path)
    merged = {"type": "FeatureCollection", "features": features}
    return parse_geojson(merged, source=str(path), name=name or path.stem, door_depth=door_depth,
                         level=level, wall_thickness=wall_thickness)


def layout_to_geojson(layout: Layout) -> dict[str, Any]:
    """The layout as a local-metre GeoJSON FeatureCollection (inverse of :func:`parse_geojson`).

    Walkable area (with its holes), doors, points (role ``goal`` for names starting with
    ``goal``, else ``start``) and regions, metadata in the collection's ``properties``.
    """
    feats: list[dict[str, Any]] = [
        {"type": "Feature", "properties": {"role": "walkable"},
         "geometry": mapping(layout.walkable)}]
    for d in layout.doors:
        feats.append({"type": "Feature",
                      "properties": {"role": "door", "name": d.name, "open": d.is_open},
                      "geometry": mapping(d.geometry)})
    for pname, xy in layout.points.items():
        role = "goal" if pname.startswith("goal") else "start"
        feats.append({"type": "Feature", "properties": {"role": role, "name": pname},
                      "geometry": {"type": "Point", "coordinates": [xy[0], xy[1]]}})
    for rname, g in layout.regions.items():
        feats.append({"type": "Feature", "properties": {"role": "region", "name": rname},
                      "geometry": mapping(g)})
    meta = {k: v for k, v in layout.metadata.items() if _jsonable(v)}
    meta["name"] = layout.name
    return {"type": "FeatureCollection", "properties": meta, "features": feats}


def _jsonable(v: Any) -> bool:
    try:
        json.dumps(v)
    except TypeError:
        return False
    return True


def write_geojson(layout: Layout, path: str | Path) -> Path:
    """Write :func:`layout_to_geojson` to ``path`` atomically."""
    from snap_behav.io.jsonable import json_default
    from snap_behav.io.safe import write_text_atomic

    doc = layout_to_geojson(layout)
    text = json.dumps(doc, indent=1, default=partial(json_default, strict=True))
    return write_text_atomic(path, text + "\n")
