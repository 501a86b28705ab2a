"""ASCII grid maps: ``#``/``.`` or ``1``/``0`` for wall/free, optional YAML front matter.

Format (schema: ``data/schemas/ascii-layout.schema.json``)::

    ---
    name: fourroom
    cell_size: 1.0            # metres per character (default 1)
    legend:                   # letters other than # . 1 0
      A: {role: door, name: west, open: true}
      S: {role: start, name: S1}
      G: {role: goal, name: goal}
      R: {role: region, name: goal_room}
    metadata: {provenance: "...", licence: "..."}
    ---
    #####
    #S.G#
    #####

The map is written top row first; row ``r`` of the file (0 = top) becomes grid row ``n - 1 - r``
(row 0 = bottom, :func:`snap_behav.layouts.ascii.file_row_to_grid_row`). Cells marked by a door,
start, goal or region letter are walkable; a door's footprint is the union of its cells, a point is
its cell's centre. A door must fill a gap in a wall (walls on both sides,
:func:`snap_behav.layouts.model.check_doors_bridge_walls`); a door letter in open floor is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import shapely
from shapely.geometry import box

from snap_behav.errors import InputError, LayoutError
from snap_behav.io import checks
from snap_behav.io.text import parse_yaml, read_text
from snap_behav.layouts.model import Door, Layout, check_doors_bridge_walls

WALL = frozenset("#1")
FREE = frozenset(".0")
ROLES = ("door", "start", "goal", "region")
#: Most cells an ASCII map may hold (2000 x 2000); a larger plan is refused before any geometry.
MAX_CELLS = 4_000_000
#: Smallest and largest cell edge accepted, metres.
CELL_RANGE = (1e-3, 1e4)


def file_row_to_grid_row(file_row: int, n_rows: int) -> int:
    """Map a file line index (0 = top line) to a grid row (0 = bottom). The one frame flip."""
    return n_rows - 1 - file_row


def split_front_matter(text: str) -> tuple[dict[str, Any], list[str], int]:
    """Return (front matter, map lines, line number of the first map line, 1-based)."""
    lines = text.splitlines()
    if lines and lines[0].strip() == "---":
        try:
            end = next(i for i in range(1, len(lines)) if lines[i].strip() == "---")
        except StopIteration:
            raise LayoutError("front matter opened with '---' is never closed",
                              item="line 1") from None
        meta = parse_yaml("\n" + "\n".join(lines[1:end]), "front matter", LayoutError) or {}
        if not isinstance(meta, dict):
            raise LayoutError("front matter must be a YAML mapping", item="line 2")
        body, first = lines[end + 1 :], end + 2
    else:
        meta, body, first = {}, lines, 1
    # drop blank lines around the map, but not inside it
    while body and not body[0].strip():
        body, first = body[1:], first + 1
    while body and not body[-1].strip():
        body = body[:-1]
    return meta, [ln.rstrip("\r\n").rstrip() for ln in body], first


def parse_ascii(text: str, source: str = "<ascii>", name: str | None = None) -> Layout:
    """Parse an ASCII map (with optional front matter) into a :class:`Layout`.

    ``#`` (or ``1``) is wall and ``.`` (or ``0``) free ground, one cell per metre; letters are
    defined in the front matter's ``legend``.

    Examples
    --------
    >>> from snap_behav.layouts.ascii import parse_ascii
    >>> layout = parse_ascii("#####\\n#...#\\n#.#.#\\n#...#\\n#####\\n", name="ring")
    >>> layout.name, layout.free_area.area
    ('ring', 8.0)
    >>> layout.metadata["extent"]
    [0.0, 0.0, 5.0, 5.0]
    """
    try:
        meta, rows, first = split_front_matter(text)
    except LayoutError as exc:
        detail = exc.detail.replace("not valid YAML", "front matter is not valid YAML")
        raise LayoutError(detail, source=source, item=exc.item) from None
    if not rows:
        raise LayoutError("the map is empty", source=source)
    legend = meta.get("legend", {}) or {}
    if not isinstance(legend, dict):
        raise LayoutError("expected a mapping of letters", source=source, field="legend")
    for sym, spec in legend.items():
        if not (isinstance(sym, str) and len(sym) == 1) or sym in WALL | FREE:
            raise LayoutError(
                f"legend keys must be single letters other than # . 1 0, got {sym!r}",
                source=source,
                field="legend",
            )
        if not isinstance(spec, dict) or spec.get("role") not in ROLES:
            raise LayoutError(
                f"legend '{sym}' needs role one of {ROLES}, got {spec!r}",
                source=source,
                field="legend",
            )
    # closed schema: unknown keys in the front matter or a legend entry are refused, door
    # states are booleans ("open: maybe" is not), names are text
    checks.against_schema(meta, "ascii-layout", source=source, error=LayoutError)
    width = len(rows[0])
    n = len(rows)
    if width * n > MAX_CELLS:
        raise LayoutError(f"the map is {width} x {n} = {width * n} cells; at most {MAX_CELLS} "
                          "are accepted (use a coarser cell_size)", source=source)
    for r, line in enumerate(rows):
        if len(line) != width:
            raise LayoutError(
                f"ragged row: {len(line)} characters, expected {width} like the first map row",
                source=source,
                item=f"line {first + r}",
            )
        for c, ch in enumerate(line):
            if ch not in WALL and ch not in FREE and ch not in legend:
                raise LayoutError(
                    f"unknown symbol {ch!r} at column {c + 1}; expected # . 1 0 or a legend letter "
                    f"({''.join(sorted(legend)) or 'none defined'})",
                    source=source,
                    item=f"line {first + r}",
                )
    try:
        cs = checks.number(meta.get("cell_size", 1.0), source=source, field="cell_size",
                           minimum=CELL_RANGE[0], maximum=CELL_RANGE[1])
    except InputError as exc:
        raise LayoutError(exc.detail, source=source, field="cell_size") from None
    names: dict[tuple[str, str], str] = {}
    for sym, spec in legend.items():
        kind = "point" if spec["role"] in ("start", "goal") else spec["role"]
        nm = str(spec.get("name", sym))
        if (kind, nm) in names:
            raise LayoutError(f"{kind} name '{nm}' is given to letters '{names[kind, nm]}' and "
                              f"'{sym}'; names must be unique", source=source,
                              field=f"legend.{sym}")
        names[kind, nm] = sym
    chars = np.array([list(line) for line in rows])[::-1]  # grid rows, 0 = bottom
    walkable_mask = ~np.isin(chars, list(WALL))
    if not walkable_mask.any():
        raise LayoutError("the map has no free cell", source=source)
    rr, cc = np.nonzero(walkable_mask)
    cells = shapely.box(cc * cs, rr * cs, (cc + 1) * cs, (rr + 1) * cs)
    walkable = shapely.union_all(cells)
    walkable = shapely.make_valid(shapely.simplify(walkable, 0))
    doors, points, regions = [], {}, {}
    door_items: list = []
    for sym, spec in legend.items():
        rr, cc = np.nonzero(chars == sym)
        if len(rr) == 0:
            continue
        nm = str(spec.get("name", sym))
        if spec["role"] == "door":
            geom = shapely.union_all([box(c * cs, r * cs, (c + 1) * cs, (r + 1) * cs)
                                      for r, c in zip(rr, cc, strict=True)])
            doors.append(Door(nm, geom, bool(spec.get("open", True))))
            # the door's first cell as written (top line first)
            k = int(np.lexsort((cc, -rr))[0])
            door_items.append((nm, geom, f"line {first + n - 1 - int(rr[k])}, column "
                               f"{int(cc[k]) + 1}", f"legend.{sym}"))
        elif spec["role"] == "region":
            regions[nm] = shapely.union_all([box(c * cs, r * cs, (c + 1) * cs, (r + 1) * cs)
                                             for r, c in zip(rr, cc, strict=True)])
        else:
            if len(rr) != 1:
                raise LayoutError(
                    f"a {spec['role']} letter must mark exactly one cell, found {len(rr)}",
                    source=source,
                    field=f"legend.{sym}",
                )
            points[nm] = ((cc[0] + 0.5) * cs, (rr[0] + 0.5) * cs)
    # a door letter in open floor, or against one wall only, is refused (issue 20)
    check_doors_bridge_walls(walkable, door_items, source)
    metadata = {
        "units": "m",
        "cell_size": cs,
        "format": "ascii",
        "source_file": Path(source).name,
        "extent": [0.0, 0.0, width * cs, n * cs],
    }
    metadata.update(meta.get("metadata", {}) or {})
    lname = str(meta.get("name") or name or Path(source).stem)
    return Layout(lname, walkable, tuple(doors), points, regions, metadata)


def load_ascii(path: str | Path, name: str | None = None) -> Layout:
    """Load an ASCII map file."""
    path = Path(path)
    text = read_text(path, "an ASCII floorplan", max_bytes=64 << 20, error=LayoutError)
    return parse_ascii(text, source=str(path), name=name)


def layout_to_ascii(grid_free: np.ndarray) -> str:
    """Write an occupancy grid (row 0 = bottom) as ``#``/``.`` lines, top row first."""
    return "\n".join("".join("." if v else "#" for v in row) for row in grid_free[::-1]) + "\n"
