"""Batched stepping of n SNAP agents on one task (issue 18): the same trajectories, bit for bit.

:func:`~snap_behav.agent.navigator.run_agents` already senses, observes and runs the controller's
actor for all agents at once, but asks each agent's :class:`~.planner.AdaptivePlanner` for its
target in a Python loop, and draws every agent's noise with two generator calls per step.
:func:`run_agents_batched` advances the same agents with:

- **the planner's quiet steps as array operations** (:class:`BatchPlanner`): most steps change
  no plan (an agent in vector navigation that keeps seeing no boundary towards the goal; an
  agent on a leg of topological navigation that neither reaches its subgoal, nor exceeds the
  reward-prediction error, nor switches mode). For those, the state updates of
  :meth:`AdaptivePlanner.step` are done for all agents together with the same floating-point
  operations (the state is kept in arrays between events, written back to the planners before
  every event and at the end). Every other step (a mode switch, a subgoal reached, an edge
  removed, a replan, an open line to check) is the planner's own :meth:`~.AdaptivePlanner.step`
  for that agent: the decision logic stays in one place. Where a decision depends on a
  Euclidean distance (``math.hypot`` in the planner, which can differ from ``numpy.hypot`` in
  the last bit), an agent within ``1e-9`` relative of the threshold takes the planner's step;
- **noise drawn ahead**: each agent still draws from its own generator in the same order (the
  grid-cell rate noise, then the action noise, every step), but 64 steps at a time in one call;
  the numbers are the same (a generator's normals do not depend on how many are asked for at
  once), the generators end further advanced than after :func:`run_agents`;
- the BVC rates of the percepts reused for the observation (computed twice before).

The mirrored part of the planner is pinned by the SHA-256 of the source of
:meth:`AdaptivePlanner.step`, ``_aim`` and ``_state`` (:data:`MIRROR_SHA256`): if that code
changes, every step goes to the planner (the same results, without the speed-up) and a warning
says so, until this module is checked against the new code and the digest updated.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import logging
import math

import numpy as np

from snap_behav.agent.navigator import Rollout, Steps, revaluing, sensed_changes, sensed_steps
from snap_behav.agent.planner import _GOAL, PROBE, VECTOR, AdaptivePlanner
from snap_behav.agent.policy import Controller
from snap_behav.agent.world import NavWorld
from snap_behav.cognition.arr import OptimalARR

__all__ = ["run_agents_batched", "BatchPlanner", "MIRROR_SHA256", "mirror_source_sha256"]

log = logging.getLogger(__name__)

#: SHA-256 of the source of the planner methods :class:`BatchPlanner` mirrors (see the module
#: docstring); :func:`mirror_source_sha256` is the digest of the code that is running.
MIRROR_SHA256 = "b546726a23627941b6476f0d0c1696368ba118a649ba936941e66f8a838d30a0"
_MIRRORED = ("step", "_aim", "_state")
#: Noise rows drawn per refill (steps ahead).
CHUNK = 64
#: Fewer active agents than this: every planner step per agent (the array path's fixed cost
#: per step, ~100 us, is more than a few agents' quiet steps, ~30 us each, in the planner).
MIN_BATCH = 4
#: Relative margin around thresholds compared with a Euclidean distance.
_TOL = 1e-9
#: Largest table of route aims (entries: training states x (map, subgoal) pairs in use) and of
#: the agents' target ARR rows (agents x states) kept as arrays; beyond, per agent look-ups.
MAX_TABLE = 1 << 24


@functools.cache
def mirror_source_sha256() -> str:
    """SHA-256 of the source of :meth:`AdaptivePlanner.step`, ``_aim`` and ``_state``, read once.

    The batched loop mirrors that code; the digest is compared with :data:`MIRROR_SHA256`
    (the code the mirror was written against), so an edit of the planner that the mirror does
    not follow is caught.

    Returns
    -------
    str
        The hex digest of the code this process runs (not a later edit on disk), or ``''`` when
        the source cannot be read.
    """
    h = hashlib.sha256()
    try:
        for name in _MIRRORED:
            h.update(inspect.getsource(getattr(AdaptivePlanner, name)).encode())
    except (OSError, TypeError):
        return ""
    return h.hexdigest()


_WARNED: set[str] = set()


def _mirror_ok() -> bool:
    sha = mirror_source_sha256()
    if sha == MIRROR_SHA256:
        return True
    if sha not in _WARNED:
        _WARNED.add(sha)
        log.warning("AdaptivePlanner.step changed since snap_behav.agent.batch mirrored it "
                    "(source digest %s, expected %s): every planner step runs per agent "
                    "(same results, slower) until batch.py is checked against it",
                    sha[:12], MIRROR_SHA256[:12])
    return False


class BatchPlanner:
    """The planners of one task's agents, stepped together (see the module docstring).

    Parameters
    ----------
    planners
        One :class:`AdaptivePlanner` per agent, all for the same goal and configuration.
    """

    _HOT = ("vector_steps", "topological_steps", "leg_steps", "_prev_d", "_leg_d0", "rpe",
            "_heading_to_target")

    def __init__(self, planners: list[AdaptivePlanner]) -> None:
        self.planners = list(planners)
        n = len(self.planners)
        p0 = self.planners[0] if n else None
        self.fast = bool(n) and _mirror_ok() and all(
            p.config == p0.config and p.grid is p0.grid and p.L == p0.L
            and np.array_equal(p.goal, p0.goal) for p in self.planners)
        self.config = p0.config if n else None
        self.goal = p0.goal.copy() if n else np.zeros(2)
        # the topological quiet step mirrors dwell_radius None only (the default)
        self.fast_topo = self.fast and self.config.dwell_radius is None
        self.mode = np.full(n, -1, dtype=np.int8)  # -1 none yet, 0 vector, 1 topological
        self.probing = np.zeros(n, dtype=bool)  # opening_probe (recorded as topological)
        self.vector_steps = np.zeros(n, dtype=np.int64)
        self.topological_steps = np.zeros(n, dtype=np.int64)
        self.leg_steps = np.zeros(n, dtype=np.int64)
        self.prev_d = np.zeros(n)
        self.leg_d0 = np.zeros(n)
        self.rpe = np.zeros(n)
        self.heading = np.zeros(n)
        # the boundary the BVC ray met on the last quiet topological step, computed when the
        # planner needs it (:meth:`_flush`): position, vector to the aim, ray distance
        self.b_xy = np.zeros((n, 2))
        self.b_dt = np.zeros((n, 2))
        self.b_ray = np.zeros(n)
        self.topo_dirty = np.zeros(n, dtype=bool)
        self.target = np.zeros((n, 2))
        self.aim = np.zeros((n, 2))
        self.target_node = np.zeros(n, dtype=np.int64)
        self.target_state = np.zeros(n, dtype=np.int64)
        self.fail_distance = np.zeros(n)
        # vector_rpe: where the current vector attempt began (vector steps, goal distance)
        self.vec_since = np.zeros(n, dtype=np.int64)
        self.vec_r0 = np.zeros(n)
        self.leg_budget = np.zeros(n)
        self.rows: list[np.ndarray | None] = [None] * n
        self.dirty = np.zeros(n, dtype=bool)
        self.events = 0
        self.quiet = 0
        n_free = p0.grid.n_free if n else 0
        # the agents' target ARR rows stacked (one gather per step), where small enough
        self._R = np.empty((n, n_free)) if 0 < n * n_free <= MAX_TABLE else None
        # route aims per (route, target state) and training state: -1 not looked up yet
        self._slot = np.full(n, -1, dtype=np.int64)  # -1 no route aim, -2 per agent
        self._slots: dict[tuple[int, int], int] = {}
        # the routes the slots were made for, kept alive: a slot is keyed by the route's id(),
        # and a route dropped by its planner (revaluation makes a new one) could otherwise
        # free its id for a new route, which would then read the old route's aims
        self._slot_routes: list = []
        self._aims = np.full((0, n_free), -1, dtype=np.int32)
        # plans shared by the agents of one map (AdaptivePlanner.shared_plans): same goal and
        # configuration, an ARR that never changes
        if n and all(p.config == p0.config and p.grid is p0.grid
                     and np.array_equal(p.goal, p0.goal) and isinstance(p.arr, OptimalARR)
                     for p in self.planners):
            shared: dict[int, dict] = {}
            for p in self.planners:
                p.shared_plans = shared.setdefault(id(p.cmap), {})
        if n:
            g = p0.grid
            self._origin = (float(g.origin[0]), float(g.origin[1]))
            self._cell = float(g.cell_size)
            self._index = g.state_index
            self._centres = g.xy_of_state(np.arange(g.n_free))
            for i in range(n):
                self._load(i)

    # --- state between the arrays and the planner objects ------------------------------------
    def _load(self, i: int) -> None:
        p = self.planners[i]
        self.mode[i] = -1 if p.mode is None else (0 if p.mode == VECTOR else 1)
        self.probing[i] = p.mode == PROBE  # its steps are the planner's own (events)
        for name, arr in (("vector_steps", self.vector_steps),
                          ("topological_steps", self.topological_steps),
                          ("leg_steps", self.leg_steps), ("_prev_d", self.prev_d),
                          ("_leg_d0", self.leg_d0), ("rpe", self.rpe),
                          ("_heading_to_target", self.heading)):
            arr[i] = getattr(p, name, 0.0)  # _leg_d0: set by the first plan
        self.target[i] = p.target
        self.aim[i] = p.aim
        self.target_node[i] = p.target_node
        tn = p.target_node
        self.target_state[i] = p.goal_state if tn == _GOAL else (
            int(p.graph.states[tn]) if tn >= 0 else -1)
        self.fail_distance[i] = p.vector_fail_distance
        self.vec_since[i] = getattr(p, "_vector_since", 0)
        self.vec_r0[i] = getattr(p, "_vector_r0", 0.0)
        self.leg_budget[i] = p.leg_budget
        row = p._target_row
        if row is not self.rows[i]:
            self.rows[i] = row
            if self._R is not None and row is not None:
                self._R[i] = row
        self._slot[i] = self._aim_slot(p._route, int(self.target_state[i]))
        self.dirty[i] = False

    def _aim_slot(self, route, ts: int) -> int:
        """Row of the route-aim table for ``route`` towards state ``ts`` (-1: no route aim,
        -2: the table is full, look up per agent)."""
        if route is None or not self.fast_topo:
            return -1
        key = (id(route), ts)
        slot = self._slots.get(key)
        if slot is None:
            slot = len(self._slots)
            rows, n_free = self._aims.shape
            if (slot + 1) * n_free > MAX_TABLE:
                return -2
            if slot >= rows:  # grow by doubling
                grown = np.full((max(8, 2 * rows), n_free), -1, dtype=np.int32)
                grown[:rows] = self._aims
                self._aims = grown
            self._slots[key] = slot
            self._slot_routes.append(route)
        return slot

    def _flush(self, i: int) -> None:
        if not self.dirty[i]:
            return
        p = self.planners[i]
        p.vector_steps = int(self.vector_steps[i])
        if self.topo_dirty[i]:  # a quiet step of topological navigation
            p.topological_steps = int(self.topological_steps[i])
            p.leg_steps = int(self.leg_steps[i])
            p._prev_d = float(self.prev_d[i])
            p._leg_d0 = float(self.leg_d0[i])
            p.rpe = float(self.rpe[i])
            h = float(self.heading[i])
            p._heading_to_target = h
            # the planner's own operations (math.hypot, math.cos / math.sin)
            r = min(float(self.b_ray[i]), math.hypot(*self.b_dt[i]))
            p._boundary_xy = self.b_xy[i] + r * np.array([math.cos(h), math.sin(h)])
            self.topo_dirty[i] = False
        p.target = self.target[i].copy()
        p.aim = self.aim[i].copy()
        self.dirty[i] = False

    def flush_all(self) -> None:
        """Write the array state back into every planner (after the rollout)."""
        for i in np.flatnonzero(self.dirty):
            self._flush(int(i))

    # --- one step -----------------------------------------------------------------------------
    def step(self, idx: np.ndarray, p: np.ndarray, sig_g: np.ndarray, sig_t: np.ndarray,
             t: int, clear_t: np.ndarray, ray_t: np.ndarray, ray_g: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        """Targets ``(m, 2)`` and modes ``(m,)`` (0 vector, 1 topological) of agents ``idx``
        at positions ``p`` with their percepts (as :meth:`AdaptivePlanner.step` takes them)."""
        m = len(idx)
        out = np.empty((m, 2))
        event = np.ones(m, dtype=bool)
        if self.fast and m >= MIN_BATCH:
            event = self._quiet(idx, p, sig_g, sig_t, clear_t, ray_t, ray_g, out)
        for k in np.flatnonzero(event):
            i = int(idx[k])
            self._flush(i)
            pl = self.planners[i]
            out[k] = pl.step(p[k], float(sig_g[k]), float(sig_t[k]), t, bool(clear_t[k]),
                             float(ray_t[k]), float(ray_g[k]))
            self._load(i)
        self.events += int(event.sum())
        self.quiet += m - int(event.sum())
        modes = self.mode[idx].copy()
        return out, modes

    def _quiet(self, idx, p, sig_g, sig_t, clear_t, ray_t, ray_g, out) -> np.ndarray:
        """Do the quiet steps (writing their targets into ``out``); returns the event mask."""
        c = self.config
        mode = self.mode[idx]
        gd = self.goal - p
        r_goal = np.hypot(gd[:, 0], gd[:, 1])  # for decisions with a margin only
        tol = _TOL * (1.0 + r_goal)
        # vector navigation goes on: the BVCs still see no boundary towards the goal
        qv = (mode == 0) & (sig_g < c.switch_on) & (r_goal < c.vector_lookahead - tol)
        if c.vector_rpe and qv.any():
            # the planner's progress check (AdaptivePlanner.step), surely passed: the RPE
            # stays below its threshold by more than the rounding of the goal distance
            i = idx[qv]
            steps = self.vector_steps[i] - self.vec_since[i]
            rpe = (c.rpe_efficiency * self.planners[0].L * steps
                   - (self.vec_r0[i] - r_goal[qv]))
            qv[qv] = rpe < c.rpe_threshold - tol[qv]
        event = ~qv
        if qv.any():
            k = np.flatnonzero(qv)
            i = idx[k]
            self.vector_steps[i] += 1
            self.target[i] = self.goal
            self.aim[i] = self.goal
            self.dirty[i] = True
            out[k] = self.goal
        if not self.fast_topo:
            return event
        cand = (mode == 1) & ~self.probing[idx]
        if not cand.any():
            return event
        k = np.flatnonzero(cand)
        i = idx[k]
        pk = p[k]
        rg, tl, sg = r_goal[k], tol[k], sig_g[k]
        # 1. surely no switch to vector navigation
        if c.vector_navigation:
            no_a = (sg >= c.switch_off) | (rg >= self.fail_distance[i] - c.retry_margin + tl)
            if c.retry_elsewhere:  # a retry from farther away may come: the planner decides
                no_a = sg >= c.switch_off
            if c.retry_clear is None:
                no_b = np.ones(len(k), dtype=bool)
            else:
                thr = c.switch_on if c.open_line_upper else c.switch_off
                need = np.minimum(c.retry_clear, rg - 0.5) - 1e-6
                no_b = (sg >= thr) | (ray_g[k] < need - tl)
            ok = no_a & no_b
        else:
            ok = np.ones(len(k), dtype=bool)
        # 2. surely not at the subgoal (nor within half a cell of it: the route guard)
        td = pk - self.target[i]
        r_t = np.hypot(td[:, 0], td[:, 1])
        tn = self.target_node[i]
        reach = np.where(clear_t[k], max(c.subgoal_radius, 0.5), 0.5)
        ok &= (tn < 0) | (r_t > reach * (1.0 + _TOL) + _TOL)
        # 3. the agent's training state (the planner looks further where it is off the map)
        x0, y0 = self._origin
        rr = np.floor((pk[:, 1] - y0) / self._cell)
        cc = np.floor((pk[:, 0] - x0) / self._cell)
        rows, cols = self._index.shape
        inside = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
        s = np.full(len(k), -1, dtype=np.int64)
        s[inside] = self._index[rr[inside].astype(np.int64), cc[inside].astype(np.int64)]
        ok &= s >= 0
        if not ok.any():
            return event
        k, i, pk, s = k[ok], i[ok], pk[ok], s[ok]
        if self._R is not None:
            d = self._R[i, s]
        else:
            d = np.array([float(self.rows[a][b]) for a, b in zip(i.tolist(), s.tolist(),
                                                                  strict=True)])
        # 4. the reward-prediction error of the leg (the planner's operations, in arrays)
        prev = self.prev_d[i]
        fin = np.isfinite(d)
        leg_d0 = np.where(fin & ~np.isfinite(prev), d, self.leg_d0[i])
        prev = np.where(fin, d, prev)
        legs = self.leg_steps[i] + 1
        with np.errstate(invalid="ignore"):
            progress = np.where(np.isfinite(prev), leg_d0 - prev, 0.0)
        rpe = c.rpe_efficiency * self.planners[0].L * legs - progress
        blocked = (rpe > c.rpe_threshold) & (sig_t[k] > c.rpe_signal)
        quiet = ~blocked & ~(legs > self.leg_budget[i])
        if not quiet.any():
            return event
        k, i, pk, s = k[quiet], i[quiet], pk[quiet], s[quiet]
        self.prev_d[i] = prev[quiet]
        self.leg_d0[i] = leg_d0[quiet]
        self.leg_steps[i] = legs[quiet]
        self.rpe[i] = rpe[quiet]
        dt = self.aim[i] - pk
        h = np.arctan2(dt[:, 1], dt[:, 0])
        self.heading[i] = h
        self.b_xy[i] = pk
        self.b_dt[i] = dt
        self.b_ray[i] = ray_t[k]
        self.topo_dirty[i] = True
        self.topological_steps[i] += 1
        # the aim: the farthest point of the remembered route in sight (or the subgoal)
        ts = self.target_state[i]
        aim = self.target[i]
        sl = self._slot[i]
        got = np.full(len(i), -1, dtype=np.int64)
        tab = sl >= 0
        got[tab] = self._aims[sl[tab], s[tab]]
        pls = self.planners
        for j in np.flatnonzero((got < 0) & (sl != -1)).tolist():  # not looked up yet
            a, sj = int(i[j]), int(s[j])
            got[j] = pls[a]._route.aim_state(sj, int(ts[j]))
            if sl[j] >= 0:
                self._aims[sl[j], sj] = got[j]
        other = (sl != -1) & (got != ts)
        aim[other] = self._centres[got[other]]
        self.aim[i] = aim
        self.dirty[i] = True
        out[k] = aim
        event[k] = False
        return event


def _draws(world: NavWorld, controller: Controller, deterministic: bool) -> tuple[int, int]:
    """Normals per agent per step: (grid-cell rate noise, action noise), as
    :meth:`NavWorld.observe` and :meth:`Controller.sample` draw them; (-1, -1) where the
    controller is not a plain :class:`Controller` (its draws are its own: nothing ahead)."""
    kind = type(controller)  # stand-ins (straight, random) have neither method
    plain = (getattr(kind, "sample", None) is Controller.sample
             and getattr(kind, "heading", None) is Controller.heading)
    if not plain:
        return -1, -1
    obs = 2 * world.gc.n_cells if (world.config.observation != "paper"
                                   and world.config.rate_noise > 0) else 0
    return obs, 0 if deterministic else 2


def run_agents_batched(world: NavWorld, planners: list[AdaptivePlanner], starts: np.ndarray,
                       goal_xy, goal_radius: float, max_steps: int, controller: Controller,
                       rngs: list[np.random.Generator], deterministic: bool = False,
                       training: NavWorld | None = None) -> Rollout:
    """:func:`~snap_behav.agent.navigator.run_agents` with the planners stepped together and
    the noise drawn ahead (module docstring): the same :class:`Rollout`, bit for bit, and the
    same planner statistics; the generators end further advanced.

    Parameters
    ----------
    world, planners, starts, goal_xy, goal_radius, max_steps, controller, rngs, deterministic
        As in :func:`~snap_behav.agent.navigator.run_agents`.
    training
        As in :func:`~snap_behav.agent.navigator.run_agents`: with ``revaluation`` on, an
        agent whose BVCs sense a changed boundary has its planner brought up to date, told
        (:meth:`~snap_behav.agent.planner.AdaptivePlanner.sense`) and read back before the
        step, as run_agents does for every agent.
    """
    n = len(planners)
    run = Steps(starts, goal_xy, goal_radius, max_steps, n)
    mode, prev_target = run.mode, run.prev_target
    bp = BatchPlanner(planners)
    n_obs, n_act = _draws(world, controller, deterministic)
    width = n_obs + n_act if n_obs >= 0 else 0
    ahead = np.zeros((n, CHUNK, width)) if width else None
    revalue = revaluing(world, training, planners)
    for t, idx, p, sensed in sensed_steps(world, run, planners, max_steps):
        rates, sig_g, ray_g, sig_t, ray_t, clear_t = sensed
        for k, h, o in (sensed_changes(world, training, planners, p) if revalue else ()):
            i = int(idx[k])
            bp._flush(i)
            planners[i].sense(p[k], h, t, o)
            bp._load(i)
        targets, modes = bp.step(idx, p, sig_g, sig_t, t, clear_t, ray_t, ray_g)
        mode[t, idx] = modes
        prev_target[idx] = targets
        if n_obs < 0:  # the controller draws its own noise: as run_agents does
            gens = [rngs[i] for i in idx]
            obs = world.observe(p, targets, gens, bvc=rates)
            h = controller.heading(obs, gens, deterministic)
        else:
            row = t % CHUNK
            if width and row == 0:  # every active agent has used exactly t rows
                rows_ = min(CHUNK, max_steps - t)
                for i in idx:
                    ahead[i, :rows_] = rngs[i].standard_normal((rows_, width))
            z = ahead[idx, row] if width else None
            noise = (z[:, :n_obs].reshape(len(idx), 2, -1).transpose(1, 0, 2)
                     if n_obs else None)
            obs = world.observe(p, targets, None, bvc=rates, noise=noise)
            a = controller.act(obs, z[:, n_obs:] if n_act else None)
            h = np.arctan2(a[:, 1], a[:, 0])
        run.move(world, t, idx, p, h)
    bp.flush_all()
    # the route aims computed in this run, to the disk cache (the next process reads them)
    for ra in {id(r): r for p in planners if (r := getattr(p, "_route", None)) is not None
               }.values():
        ra.store()
    out = run.rollout(planners)
    out.planner_steps = (bp.quiet, bp.events)  # type: ignore[attr-defined]
    return out
