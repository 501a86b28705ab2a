"""A synthetic rooms-and-doors plan of any size: square rooms, walls one cell thick, a door to
every neighbouring room in the middle of the wall. Used to measure how the cognitive map, the
world tables and bridging scale with the number of cells (benchmarks, large-plan tests).

Examples
--------
>>> from snap_behav.spatial.rooms import rooms_grid, rooms_side
>>> rooms_side(10_000)
8
>>> rooms_grid(2, room=4).n_free  # 4 rooms of 16 cells + 4 doors of 2
72
"""

from __future__ import annotations

import math

import numpy as np

from snap_behav.spatial.grid import GridMap

__all__ = ["rooms_side", "rooms_free", "rooms_grid", "rooms_layout"]


def rooms_side(n_cells: int, room: int = 12, door: int = 2) -> int:
    """Rooms per side of the square plan with about ``n_cells`` free 1 m cells (at least 1)."""
    return max(1, int(round(math.sqrt(n_cells / (room * room + 2 * door)))))


def rooms_free(side: int, room: int = 12, door: int = 2) -> np.ndarray:
    """Free cells ``(rows, cols)`` of ``side x side`` rooms of ``room`` cells, walls of one cell
    and a ``door``-cell opening to each neighbour (row 0 is the plan's bottom)."""
    p = room + 1
    free = np.zeros((side * p + 1, side * p + 1), dtype=bool)
    m = room // 2 - door // 2
    for i in range(side):
        for j in range(side):
            r0, c0 = 1 + i * p, 1 + j * p
            free[r0:r0 + room, c0:c0 + room] = True
            if j + 1 < side:
                free[r0 + m:r0 + m + door, c0 + room] = True
            if i + 1 < side:
                free[r0 + room, c0 + m:c0 + m + door] = True
    return free


def rooms_grid(side: int, room: int = 12, door: int = 2) -> GridMap:
    """:func:`rooms_free` as a 1 m :class:`GridMap` named ``rooms<side>``."""
    return GridMap(rooms_free(side, room, door), name=f"rooms{side}")


def rooms_layout(side: int, room: int = 12, door: int = 2):
    """:func:`rooms_free` as a layout (through the ASCII format), labelled synthetic."""
    from snap_behav.layouts.ascii import parse_ascii

    rows = ["".join("." if f else "#" for f in row) for row in rooms_free(side, room, door)[::-1]]
    text = f"---\nname: rooms{side}\ncell_size: 1.0\n---\n" + "\n".join(rows) + "\n"
    return parse_ascii(text, source=f"<rooms {side}x{side}, synthetic>")
