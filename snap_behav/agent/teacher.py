"""The training-only teacher of the controller: a heading towards a local target from anywhere.

Used to warm-start the controller by behaviour cloning and to label the states the controller
itself visits (DAgger: Ross, Gordon & Bagnell 2011), never in rollouts: the policy sees only its
observation (grid code, location, BVCs).

The teacher's heading at ``xy`` towards ``target`` is straight at the target when the straight
segment is free, otherwise the heading of a one-step any-angle lookahead: along each of the BVC
field's ray directions, points every ``step`` metres up to the ray's free length (less a margin)
are scored by ``distance along the ray + geodesic distance of the point to the target`` (the
target's 8-connected distance field on the 1 m grid, plus the point's offset from its cell
centre); the heading of the best point wins. This is the first leg of the any-angle shortest path
up to the grid's resolution, for thousands of states in one vectorised call.
"""

from __future__ import annotations

import numpy as np

from snap_behav.agent.world import NavWorld
from snap_behav.cognition.arr import OptimalARR

__all__ = ["teacher_headings", "SensedChangeTeacher"]


def teacher_headings(world: NavWorld, xy: np.ndarray, target: np.ndarray, arr: OptimalARR, *,
                     step: float = 0.5, reach: float = 8.0, margin: float = 0.4,
                     max_tries: int = 8) -> np.ndarray:
    """Teacher headings (radians) ``(n,)`` from points ``xy`` to targets ``target``.

    Parameters
    ----------
    world
        The world (its grid, collision raster and BVC ray table).
    xy, target
        ``(n, 2)`` points and their targets (metres).
    arr
        Geodesic distance fields of the world's grid (:class:`OptimalARR`, cached per target).
    step, reach, margin
        Lookahead sampling along each ray (m), farthest point (m), and the clearance kept from
        the wall the ray meets (m).
    max_tries
        Re-choices when the best point's segment is blocked by the true geometry (the rays are
        cast on the 1 m grid); a point still unresolved keeps the straight heading.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` headings: straight at a target in line of sight, else toward the best
        reachable point of the BVC rays on the way to it.

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.teacher import teacher_headings
    >>> from snap_behav.agent.world import NavWorld
    >>> from snap_behav.catalog import load_layout
    >>> from snap_behav.cognition.arr import OptimalARR
    >>> world = NavWorld(load_layout("fourroom"))
    >>> xy = np.array([[1.5, 1.5]])
    >>> teacher_headings(world, xy, xy + [3.0, 0.0], OptimalARR(world.grid)).round(4).tolist()
    [0.0]
    """
    xy = np.atleast_2d(np.asarray(xy, float))
    target = np.atleast_2d(np.asarray(target, float))
    d = target - xy
    straight = np.arctan2(d[:, 1], d[:, 0])
    out = straight.copy()
    clear = world.segment_free(xy, target)
    todo = np.flatnonzero(~clear)
    if len(todo) == 0:
        return out
    g = world.grid
    field = world.bvc_field
    angles = world.bvc.ray_angles
    free_len = field.rays_at(xy[todo]) - margin  # (m, k)
    r = np.arange(step, reach + 1e-9, step)  # (p,)
    cos, sin = np.cos(angles), np.sin(angles)
    px = xy[todo, 0, None, None] + r[None, None, :] * cos[None, :, None]
    py = xy[todo, 1, None, None] + r[None, None, :] * sin[None, :, None]
    pts = np.stack([px, py], axis=-1)  # (m, k, p, 2)
    ok = r[None, None, :] <= free_len[:, :, None]
    states = g.state_of_xy(pts.reshape(-1, 2)).reshape(ok.shape)
    ok &= states >= 0
    tstates = g.state_of_xy(target[todo])
    cost = np.full(ok.shape, np.inf)
    uniq, inv = np.unique(tstates, return_inverse=True)
    centres = g.xy_of_state(np.clip(states, 0, None).ravel()).reshape(pts.shape)
    offset = np.hypot(*(pts - centres).transpose(3, 0, 1, 2))
    for u, t_state in enumerate(uniq):
        rows = np.flatnonzero(inv == u)
        if t_state < 0:
            continue
        dist = arr.distance([int(t_state)])[0]
        s = np.clip(states[rows], 0, None)
        c = r[None, None, :] + offset[rows] + dist[s]
        cost[rows] = np.where(ok[rows], c, np.inf)
    # the rays are cast on the 1 m grid; the body moves against the true geometry: the chosen
    # point's segment must be free there too, else that ray is cut at the point and we re-choose
    flat = cost.reshape(len(todo), -1)
    rows = np.arange(len(todo))
    pts_flat = pts.reshape(len(todo), -1, 2)
    pending = rows
    for _ in range(max_tries):
        best = flat[pending].argmin(axis=1)
        finite = np.isfinite(flat[pending, best])
        pending, best = pending[finite], best[finite]
        if len(pending) == 0:
            break
        good = world.segment_free(xy[todo[pending]], pts_flat[pending, best])
        for i, b in zip(pending[~good], best[~good], strict=True):
            k, j = divmod(int(b), len(r))
            cost[i, k, j:] = np.inf
        done = pending[good]
        out[todo[done]] = angles[best[good] // len(r)]
        pending = pending[~good]
    return out


class _MemoryField:
    """A plan's geodesic fields read on a variant's grid (states the plan lacks: ``inf``)."""

    def __init__(self, plan_arr: OptimalARR, to_plan: np.ndarray) -> None:
        self.plan_arr = plan_arr
        self.to_plan = to_plan  # variant state -> plan state, -1 where the plan has a wall

    def distance(self, targets) -> np.ndarray:
        """``(1, n_states)`` plan distances from ``targets[0]`` (a variant state the plan has),
        the one query :func:`teacher_headings` makes."""
        t = int(self.to_plan[int(targets[0])])
        d = np.asarray(self.plan_arr.distance([t])[0], float)
        return np.where(self.to_plan >= 0, d[np.clip(self.to_plan, 0, None)], np.inf)[None, :]


class SensedChangeTeacher:
    """The teacher of a wall variant whose labels depend only on what the agent can know.

    A variant differs from its plan by a few opened and closed cells. A label computed on the
    variant's own geodesic field everywhere would make the same observation (location, grid code,
    BVCs) point different ways in the plan and in its variants whenever a change lies out of
    sight, and the policy averages the two. So a state is labelled from the variant's true field
    only when a change is *sensed*: within ``sense_radius`` (the BVC rays' range,
    9 m) and in line of sight; elsewhere, and for every state when the target lies in a cell
    the plan lacks, from the plan's field (the memory), with the variant's true geometry still
    deciding what is free (:func:`teacher_headings`).

    Parameters
    ----------
    world
        The variant's world.
    arr
        Its own geodesic fields.
    plan_world, plan_arr
        The plan it varies, and the plan's fields.
    opened, closed
        Cell centres (m) opened and closed in the variant.
    sense_radius
        Metres within which a change in line of sight is sensed.
    """

    def __init__(self, world: NavWorld, arr: OptimalARR, plan_world: NavWorld,
                 plan_arr: OptimalARR, opened, closed, sense_radius: float = 9.0) -> None:
        self.world = world
        self.arr = arr
        g = world.grid
        self.memory = _MemoryField(plan_arr, plan_world.grid.state_of_xy(
            g.xy_of_state(np.arange(g.n_free))))
        ch = [np.asarray(c, float).reshape(-1, 2) for c in (opened, closed)]
        self.changes = np.vstack(ch)
        self.is_closed = np.r_[np.zeros(len(ch[0]), bool), np.ones(len(ch[1]), bool)]
        self.sense_radius = float(sense_radius)

    def sensed(self, xy: np.ndarray) -> np.ndarray:
        """``(n,)``: is a change within ``sense_radius`` and in line of sight of each point?"""
        xy = np.atleast_2d(np.asarray(xy, float))
        out = np.zeros(len(xy), bool)
        for c, closed in zip(self.changes, self.is_closed, strict=True):
            d = c[None, :] - xy
            dist = np.hypot(d[:, 0], d[:, 1])
            near = np.flatnonzero((dist <= self.sense_radius) & ~out)
            if len(near) == 0:
                continue
            # a closed cell is a wall: look at the face of it turned to the point
            back = 0.6 / np.maximum(dist[near], 1e-9) if closed else 0.0
            aim = c[None, :] - d[near] * (back[:, None] if closed else 0.0)
            out[near] = self.world.segment_free(xy[near], aim) | (dist[near] < 0.6)
        return out

    def headings(self, xy: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Teacher headings ``(n,)`` (radians), see the class docstring."""
        xy = np.atleast_2d(np.asarray(xy, float))
        target = np.atleast_2d(np.asarray(target, float))
        own = self.sensed(xy)
        own |= self.memory.to_plan[np.clip(self.world.grid.state_of_xy(target), 0, None)] < 0
        out = np.empty(len(xy))
        for mask, field in ((own, self.arr), (~own, self.memory)):
            if mask.any():
                out[mask] = teacher_headings(self.world, xy[mask], target[mask], field)
        return out
