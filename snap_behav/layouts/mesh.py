"""3D meshes (OBJ, GLB/glTF, STL, PLY) to floorplans: a horizontal cross-section via trimesh.

The floor is the lowest point of the mesh along the up axis. The plan is cut at ``height`` metres
above it (default 1.0 m: above skirting and kerbs, below most windows): every closed loop of the
section is a wall or obstacle footprint. The walkable area is the **floor footprint** (the union of
the upward-facing horizontal faces lying below the cut, projected onto the plan) minus those
footprints; a mesh without floor faces falls back to the areas enclosed by the walls (the holes of
the section's polygons). Meshes carry no doors, starts or goals: give tasks as ``[x, y]``
positions, or convert the plan to GeoJSON (:func:`snap_behav.layouts.geojson.write_geojson`) and
annotate it there.

Axes: ``up="z"`` reads plan (x, y) with height z; ``up="y"`` (glTF, and Unity scenes exported to
glTF/OBJ, which are converted to right-handed y-up) reads plan (x, -z) with height y, so that the
plan is seen from above without mirroring. The plan is shifted so that its lower-left is (0, 0);
the shift is kept in ``metadata["mesh_offset"]``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import shapely
import shapely.affinity

from snap_behav.errors import LayoutError
from snap_behav.layouts.model import Layout

UP_AXES = ("z", "y")
#: Largest |vertex coordinate| (m) and file size accepted.
MAX_COORD_M = 1e5
MAX_MESH_BYTES = 256 << 20


def _load(path: Path):
    import trimesh

    try:
        mesh = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types on bad files
        raise LayoutError(f"cannot read the mesh: {exc}", source=path) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise LayoutError("the file holds no triangles; expected a surface mesh", source=path)
    # check the vertices as written (processing would drop a NaN vertex silently)
    v = np.asarray(mesh.vertices, dtype=float)
    if v.ndim != 2 or v.shape[1] != 3:  # e.g. OBJ "v x y" lines: a 2D drawing, not a mesh
        raise LayoutError(f"the vertices have {v.shape[1] if v.ndim == 2 else v.ndim} "
                          "coordinates; expected 3D vertices (x y z)", source=path,
                          field="vertices")
    bad = ~np.isfinite(v).all(axis=1) | (np.abs(v) > MAX_COORD_M).any(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise LayoutError(f"vertex {k + 1} is {v[k].tolist()}; expected finite coordinates of "
                          f"at most {MAX_COORD_M:g} m", source=path, item=f"vertex {k + 1}",
                          field="coordinates")
    try:
        mesh.process()
    except Exception as exc:  # noqa: BLE001 - trimesh raises many types on bad meshes
        raise LayoutError(f"cannot read the mesh: {exc}", source=path) from None
    return mesh


def _to_z_up(vertices: np.ndarray, up: str) -> np.ndarray:
    """Vertices as (plan x, plan y, height)."""
    if up == "z":
        return vertices.copy()
    return np.stack([vertices[:, 0], -vertices[:, 2], vertices[:, 1]], axis=1)


def mesh_section(vertices: np.ndarray, faces: np.ndarray, z: float):
    """Solid footprint of the cross-section of a z-up mesh at height ``z`` (shapely geometry).

    The section segments are noded and polygonized; a face of that arrangement is solid when its
    winding number is non-zero. Each segment is oriented so that the outward normal of the
    triangle it cuts lies on its right (solid on its left), so the rule is exact for closed,
    outward-facing bodies and also handles separate bodies that overlap or share edges (wall
    boxes meeting at corners, a floor slab under the walls).
    """
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    segs, fidx = trimesh.intersections.mesh_plane(
        mesh, [0.0, 0.0, 1.0], [0.0, 0.0, z], return_faces=True)
    if len(segs) == 0:
        return shapely.Polygon()
    seg = np.round(np.asarray(segs, dtype=float)[:, :, :2], 6) + 0.0  # snap float noise (1 um)
    keep = np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1) > 1e-12
    seg, fidx = seg[keep], np.asarray(fidx)[keep]
    if len(seg) == 0:
        return shapely.Polygon()
    nxy = np.asarray(mesh.face_normals)[fidx][:, :2]
    d = seg[:, 1] - seg[:, 0]
    flip = d[:, 1] * nxy[:, 0] - d[:, 0] * nxy[:, 1] < 0  # outward normal must be right of d
    seg[flip] = seg[flip][:, ::-1]
    lines = shapely.linestrings(seg)
    arrangement = shapely.get_parts(shapely.polygonize(
        shapely.get_parts(shapely.node(shapely.multilinestrings(lines)))))
    arrangement = arrangement[shapely.area(arrangement) > 0]
    if len(arrangement) == 0:
        return shapely.Polygon()
    reps = shapely.get_coordinates(shapely.point_on_surface(arrangement))  # (m, 2)
    qx, qy = reps[:, None, 0], reps[:, None, 1]
    y0, y1 = seg[None, :, 0, 1], seg[None, :, 1, 1]
    x0, x1 = seg[None, :, 0, 0], seg[None, :, 1, 0]
    up = (y0 <= qy) & (qy < y1)
    down = (y1 <= qy) & (qy < y0)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = x0 + (qy - y0) * (x1 - x0) / (y1 - y0)
    right = xc > qx
    winding = ((up & right).sum(axis=1) - (down & right).sum(axis=1))
    solids = arrangement[winding != 0]
    if len(solids) == 0:
        return shapely.Polygon()
    return shapely.make_valid(shapely.union_all(solids))


def floor_footprint(vertices: np.ndarray, faces: np.ndarray, below: float) -> Any:
    """Union of the upward-facing horizontal faces under height ``below`` (z-up mesh)."""
    tri = vertices[faces]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(nrm, axis=1)
    ok = length > 1e-12
    up = np.zeros(len(faces), dtype=bool)
    up[ok] = nrm[ok, 2] / length[ok] > 0.99
    low = tri[:, :, 2].max(axis=1) < below
    sel = tri[up & low][:, :, :2]
    if len(sel) == 0:
        return shapely.Polygon()
    polys = shapely.polygons(np.concatenate([sel, sel[:, :1]], axis=1))
    return shapely.union_all(polys[shapely.area(polys) > 0])


def load_mesh(path: str | Path, height: float = 1.0, up: str = "z", name: str | None = None,
              metadata: dict[str, Any] | None = None) -> Layout:
    """Load a mesh floorplan: the cross-section ``height`` m above the floor.

    Parameters
    ----------
    path
        OBJ, GLB/glTF, STL or PLY file, in metres.
    height
        Cut height above the floor (lowest vertex along ``up``), metres.
    up
        ``"z"`` or ``"y"`` (see the module docstring).
    name
        Layout name (default the file stem).
    metadata
        Extra metadata (provenance, licence, ...).

    Raises
    ------
    LayoutError
        Unreadable file, unknown ``up``, non-positive ``height``, or an empty section / no
        walkable area at that height.
    """
    path = Path(path)
    if up not in UP_AXES:
        raise LayoutError(f"expected up axis one of {UP_AXES}, got {up!r}", source=path,
                          field="up")
    if isinstance(height, bool) or not isinstance(height, int | float) or not (
            math.isfinite(height) and 0 < height <= 1e3):
        raise LayoutError(f"expected a finite cut height > 0 m and <= 1000, got {height!r}",
                          source=path, field="height")
    if path.is_file() and path.stat().st_size > MAX_MESH_BYTES:
        raise LayoutError(f"is {path.stat().st_size} bytes; at most {MAX_MESH_BYTES} are "
                          "accepted for a mesh floorplan", source=path)
    mesh = _load(path)
    v = _to_z_up(np.asarray(mesh.vertices, dtype=float), up)
    f = np.asarray(mesh.faces)
    floor = float(v[:, 2].min())
    cut = floor + float(height)
    if cut >= float(v[:, 2].max()):
        raise LayoutError(
            f"the cross-section at {height} m above the floor is empty: the mesh is only "
            f"{v[:, 2].max() - floor:.2f} m tall (up axis {up!r}); expected walls taller than "
            "the cut height", source=path, field="height")
    walls = mesh_section(v, f, cut)
    footprint = floor_footprint(v, f, cut)
    if footprint.is_empty:
        holes = [shapely.Polygon(r) for p in shapely.get_parts(walls) for r in p.interiors]
        footprint = shapely.union_all(holes) if holes else shapely.Polygon()
    if walls.is_empty and footprint.is_empty:
        raise LayoutError(
            f"the cross-section at {height} m above the floor is empty (up axis {up!r}); "
            "expected wall loops at that height", source=path, field="height")
    walkable = shapely.make_valid(footprint.difference(walls))
    from snap_behav.layouts.geojson import _polygonal

    walkable = _polygonal(walkable)
    if walkable.is_empty or walkable.area <= 0:
        raise LayoutError(
            f"no walkable area in the cross-section at {height} m above the floor (up axis "
            f"{up!r}); expected a floor or rooms enclosed by walls", source=path, field="height")
    dx, dy = walkable.bounds[0], walkable.bounds[1]
    walkable = shapely.affinity.translate(walkable, -dx, -dy)
    meta = {
        "units": "m",
        "format": "mesh",
        "source_file": path.name,
        "section_height": float(height),
        "up_axis": up,
        "mesh_offset": [float(dx), float(dy)],
    }
    meta.update(metadata or {})
    return Layout(name or path.stem, walkable, (), {}, {}, meta)
