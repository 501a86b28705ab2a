"""Door events of a trial: passing a blocked door (detour tasks) and crossing an opened one
(shortcut tasks), vectorised over all samples of the trials concerned.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from snap_behav.layouts.model import Door, Layout

OTHER, SIDE_A, SIDE_B, IN_DOOR = 0, 1, 2, 3


def door_sides(layout: Layout, door: Door, radius: float = 2.0) -> tuple[BaseGeometry, ...]:
    """The free ground on either side of ``door`` within ``radius`` metres.

    Taken on the layout with the door closed: the pieces of free area near the door that touch
    its footprint, the two largest kept (a door in a wall separates exactly two). Returns fewer
    than two pieces when the door has no second side (then crossing cannot be told apart from
    entering).
    """
    closed = layout.with_doors(**{door.name: False}).free_area
    near = door.geometry.buffer(radius, join_style="mitre").intersection(closed)
    parts = [g for g in getattr(near, "geoms", [near])
             if g.geom_type == "Polygon" and not g.is_empty
             and g.distance(door.geometry) < 1e-6]
    parts.sort(key=lambda g: -g.area)
    return tuple(parts[:2])


def _inside(geom: BaseGeometry, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Vectorised point-in-geometry (boundary included), with a bounding-box pre-filter."""
    out = np.zeros(len(x), dtype=bool)
    if geom.is_empty or not len(x):
        return out
    x0, y0, x1, y1 = geom.bounds
    cand = np.flatnonzero((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
    if len(cand):
        shapely.prepare(geom)
        out[cand] = shapely.intersects_xy(geom, x[cand], y[cand])
    return out


def crossed_door(x: np.ndarray, y: np.ndarray, trial: np.ndarray, n_trials: int,
                 door: BaseGeometry, sides: tuple[BaseGeometry, ...]) -> np.ndarray:
    """Per trial: whether the path crosses ``door`` from one side to the other.

    Definition: label every sample as on side A, on side B, in the door footprint, or elsewhere;
    drop the in-door samples; the trial crosses when two consecutive remaining samples lie on
    opposite sides (so the path went A -> door -> B, or B -> A, without leaving the door's
    neighbourhood in between). With fewer than two sides, any sample in the footprint counts.

    Parameters
    ----------
    x, y, trial
        Samples (time order within each trial) and their trial numbers (non-decreasing).
    """
    out = np.zeros(n_trials, dtype=bool)
    in_door = _inside(door, x, y)
    if len(sides) < 2:
        out[np.unique(trial[in_door])] = True
        return out
    lab = np.full(len(x), OTHER, dtype=np.int8)
    lab[_inside(sides[0], x, y)] = SIDE_A
    lab[_inside(sides[1], x, y)] = SIDE_B
    lab[in_door] = IN_DOOR
    keep = lab != IN_DOOR
    lab, tr = lab[keep], trial[keep]
    if len(lab) < 2:
        return out
    a, b = lab[:-1], lab[1:]
    cross = (a != b) & (a != OTHER) & (b != OTHER) & (tr[1:] == tr[:-1])
    out[np.unique(tr[1:][cross])] = True
    return out


def entered_area(x: np.ndarray, y: np.ndarray, trial: np.ndarray, n_trials: int,
                 area: BaseGeometry, seg_start: np.ndarray | None = None) -> np.ndarray:
    """Per trial: whether any sample, or the midpoint of any segment, lies in ``area``.

    ``seg_start`` marks each trial's first sample (no segment ends there).
    """
    out = np.zeros(n_trials, dtype=bool)
    out[np.unique(trial[_inside(area, x, y)])] = True
    if len(x) > 1:
        mx, my = (x[1:] + x[:-1]) / 2, (y[1:] + y[:-1]) / 2
        ok = np.ones(len(mx), dtype=bool) if seg_start is None else ~seg_start[1:]
        hit = _inside(area, mx, my) & ok
        out[np.unique(trial[1:][hit])] = True
    return out
