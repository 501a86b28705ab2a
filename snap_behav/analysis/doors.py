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
                 door: BaseGeometry, sides: tuple[BaseGeometry, ...],
                 goal: tuple[float, float] | None = None,
                 reached: np.ndarray | None = None) -> np.ndarray:
    """Per trial: whether the path crosses ``door`` from one side to the other.

    Definition: label every sample as on side A, on side B, in the door footprint, or elsewhere;
    drop the in-door samples; the trial crosses when two consecutive remaining samples lie on
    opposite sides (so the path went A -> door -> B, or B -> A, without leaving the door's
    neighbourhood in between). A trial that reached the goal ends at the goal: with ``goal``
    and ``reached`` given, the goal point is its last sample. A trip is cut where it first
    enters the goal disc, and where the goal lies beside the door that point can still be in
    the door's footprint, so a path A -> door -> goal on side B would otherwise never show a
    sample on B. With fewer than two sides, any sample in the footprint counts.

    Parameters
    ----------
    x, y, trial
        Samples (time order within each trial) and their trial numbers (non-decreasing).
    n_trials
        Number of trials (the length of the result).
    door, sides
        The door's footprint and the free ground either side (:func:`door_sides`).
    goal, reached
        The task's goal and, per trial, whether it was reached (both or neither).

    Examples
    --------
    >>> import numpy as np
    >>> from shapely.geometry import box
    >>> door, sides = box(1, 0, 2, 1), (box(0, 0, 1, 1), box(2, 0, 3, 1))
    >>> x, y, trial = np.array([0.5, 1.2, 1.9]), np.full(3, 0.5), np.zeros(3, int)
    >>> crossed_door(x, y, trial, 1, door, sides).tolist()  # cut inside the door
    [False]
    >>> crossed_door(x, y, trial, 1, door, sides, (2.3, 0.5), np.array([True])).tolist()
    [True]
    """
    out = np.zeros(n_trials, dtype=bool)
    if (goal is None) != (reached is None):
        raise ValueError("crossed_door: give both `goal` and `reached`, or neither")
    if goal is not None:
        ends = np.flatnonzero(np.asarray(reached, dtype=bool))
        if len(ends):  # the goal as the last sample of every trial that reached it
            x = np.concatenate([x, np.full(len(ends), float(goal[0]))])
            y = np.concatenate([y, np.full(len(ends), float(goal[1]))])
            trial = np.concatenate([trial, ends])
            order = np.argsort(trial, kind="stable")
            x, y, trial = x[order], y[order], trial[order]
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
