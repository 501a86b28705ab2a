"""A synthetic cohort of human-like wayfinders (SYNTHETIC data, for demos and tests).

This is a small, documented model of how people walk to a known goal in a building they learned
beforehand. It is deliberately **not** the SNAP agent (no successor representation, no subgoals,
no reinforcement learning) and none of its parameters is fitted to the SNAP paper's human
columns (Tables 2-3); they come from general knowledge of human walking and wayfinding, cited on
each field of :class:`SynthConfig`. Every row it writes has ``synthetic = True``,
``source = "human"`` and ``study = "synthetic-cohort"``.

The model, per trial (participant ``p``, task ``k``):

1. **Belief.** The participant knows the *training* layout (the layout as loaded: detour doors
   open, the shortcut door closed), as the paper's participants learned it before testing.
2. **Route choice with noisy costs.** Each trial draws a smooth log-normal cost field over the
   grid (``cost_noise_sd``, correlation length ``cost_noise_scale_m``); the route is the cheapest
   8-connected path on the believed layout under those costs (Dijkstra), then straightened by line
   of sight (people cut corners), keeping ``clearance_m`` from walls.
3. **Wayfinding ability.** Each participant draws one log-normal ability (``ability_sd``,
   median 1) that scales their wrong-turn probability, wrong-turn distance and route-cost noise
   and shifts their chance of noticing an opened door (:func:`personal_config`): people differ
   widely in wayfinding.
4. **Walking.** Speed is the participant's preferred speed (``speed_mean`` +- ``speed_sd``
   between people) times a per-leg factor (``speed_leg_sd``); a short orientation pause at the
   start; lateral sway at stride frequency.
5. **Wrong turns at decision points.** At each corner of the route (a direction change above
   ``decision_angle_deg``), and at the start (``start_decision``: the initial direction), the
   participant takes a wrong turn with their probability (``p_wrong_turn`` at median ability):
   goes straight on or turns the other way (at the start: sideways or back) for a few metres
   (``wrong_turn_m``), pauses, then recovers by replanning from where they stand.
   **Topological variant** (``wrong_turn_unit = "junctions"``; not the indoor default): the
   person keeps to the plan's roadmap (corridor / street centre lines,
   :mod:`snap_behav.humans.roadmap`; leaving it costs ``OFFROAD_COST`` times as much), the
   decision points are the roadmap's junctions the route passes (straight through or turning),
   and a wrong turn takes another branch than the route's (never the way back) and follows it
   to the next junction, then ``N - 1`` more branches chosen at random (never straight back),
   ``N`` geometric with mean ``wrong_turn_edges`` (after each branch the error is noticed with
   chance ``1 / wrong_turn_edges``), pauses and replans there. The error's length is the plan's
   own (junction spacing), not metres; walking speed, pauses and door behaviour are the
   indoor model's. No start decision in this variant (the first junction is the first
   decision point).
6. **Blocked door.** A door closed at test time is noticed only when seen: within
   ``view_distance_m`` and in line of sight (or on bumping into it). Then the belief is updated
   and the route replanned (a detour).
7. **Newly opened door.** A door opened at test time is noticed with probability
   ``p_notice_opened`` when first seen (within ``view_distance_m``, in line of sight); once
   noticed, it joins the belief and the route is replanned (it may become a shortcut).
8. **Logging.** Positions are logged at ``rate_hz`` with timing jitter and tracker noise, as a
   VR headset log downsampled for storage. A trial ends on entering the task's goal radius or at
   its time limit (then ``reached_goal = False``).

Same ``seed`` -> the same cohort, byte for byte: each trial's generator is seeded from
``SeedSequence([seed, participant, task])`` and its seed is stored in the trials table.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse import csgraph

from snap_behav.catalog import Venue
from snap_behav.humans.importer import goal_facts
from snap_behav.humans.roadmap import Roadmap, build_roadmap, geometric_count
from snap_behav.io.tables import KEY, check_table, write_trajectories
from snap_behav.layouts.model import Layout
from snap_behav.layouts.tasks import Task
from snap_behav.spatial.grid import GridMap
from snap_behav.spatial.paths import cast_rays, grid_adjacency, line_of_sight, smooth_path

STUDY = "synthetic-cohort"
#: ``SynthConfig.wrong_turn_unit`` values.
WRONG_TURN_UNITS = ("metres", "junctions")
#: Topological variant: cost factor of a grid step off the roadmap (a stated choice: above
#: sqrt(2), so a route never cuts across a block diagonally to save length; people keep to
#: streets and corridors and join them from where they stand).
OFFROAD_COST = 4.0
SYNTHETIC_LABEL = ("SYNTHETIC cohort generated by snap_behav.humans.synthetic (a human-like "
                   "wayfinding model, not real participants, not fitted to the SNAP paper)")


@dataclass(frozen=True)
class SynthConfig:
    """Parameters of the synthetic wayfinder. None of them is fitted to the SNAP paper.

    Parameters
    ----------
    speed_mean, speed_sd
        Preferred walking speed (m/s) across participants: comfortable gait speed of healthy
        adults is about 1.3-1.45 m/s (Bohannon 1997, Age Ageing 26:15-19) with a between-person
        SD of about 0.1-0.2 m/s; VR walking is a little slower, hence 1.3 +- 0.12.
    speed_min, speed_max
        Clip of the preferred speed (m/s).
    speed_leg_sd
        Relative speed change between route legs (gait speed varies a few per cent,
        Hausdorff et al. 1995, J Appl Physiol 78:349).
    cost_noise_sd, cost_noise_scale_m
        SD of the log route-cost noise and its spatial correlation length (m). People choose
        routes close to, but not always, the shortest (Golledge 1995, "Path selection and route
        preference in human navigation", COSIT); a 25% cost noise makes routes a few per cent
        longer than the shortest and varies them between people.
    clearance_m
        Distance kept from walls when cutting corners (about half a shoulder width).
    p_wrong_turn, decision_angle_deg, wrong_turn_m
        Probability of a wrong turn at a decision point (a route corner sharper than
        ``decision_angle_deg``) and the distance walked (m, uniform) before recovering. A chosen
        heuristic value: wrong turns at decision points are the typical wayfinding error in
        buildings (Hölscher, Meilinger et al. 2006, J Environ Psychol 26:284), their rate varies
        widely with the building; 0.08 per decision point is a modest, stated choice. These are
        the values of a participant of median ability; ``ability_sd`` spreads them between
        people.
    recovery_pause_s
        Standing time (s, uniform) when realising the error or seeing a blocked door.
    view_distance_m
        A door change is seen within this distance, in line of sight ("a few metres").
    p_notice_opened
        Probability of noticing a newly opened door when first seen: about half of observers
        miss real-world scene changes (Simons & Levin 1998, Psychon Bull Rev 5:644).
        At median ability; ``ability_notice`` spreads it between people.
    start_pause_s
        Orientation pause at the start (s, uniform).
    ability_sd
        Between-person spread of wayfinding ability: each participant draws, once and from their
        own generator, ``ability = exp(ability_sd * z)`` with ``z ~ N(0, 1)`` (log-normal, median
        1; higher is better) and its inverse ``m = 1 / ability`` scales that person's errors (see
        the ``ability_*`` exponents). Wayfinding ability differs widely between healthy adults:
        self-reported sense of direction spans most of its scale and predicts how fast and how
        well people learn routes and layouts (Hegarty et al. 2002, Intelligence 30:425); after
        the same exposure to a route some people know its layout almost perfectly and others
        hardly at all (Ishikawa & Montello 2006, Cogn Psychol 52:93; reviewed by Wolbers &
        Hegarty 2010, Trends Cogn Sci 14:138). 0.5 is a stated choice: the central 80% of people
        differ about 3.6-fold in error proneness and a cohort of 27 spans roughly 7-fold. Real
        human data shipped here are consistent with a spread of this order: the MAGELLAN
        drivers' median path / shortest ratios are 1.32-1.60 (excess 0.32-0.60, about 2-fold
        between four people; ``snap_behav.humans.magellan.path_ratios``). Nothing is fitted.
    ability_wrong_turn, ability_wrong_turn_m, ability_cost_noise
        Exponents of ``m`` on the wrong-turn probability (``p_wrong_turn * m``, capped at
        ``p_wrong_turn_max``), on the wrong-turn distance (``wrong_turn_m * m**e``: a poorer
        wayfinder walks farther before noticing the error) and on the route-cost noise
        (``cost_noise_sd * m**e``: a vaguer layout memory gives less consistent route choices).
        Stated choices: the error rate is taken as proportional to error proneness (exponent 1),
        distance and route scatter grow more slowly (0.5), so that the ability effect is carried
        mainly by the number of errors, the typical wayfinding error (Hölscher et al. 2006).
    p_wrong_turn_max
        Cap of a person's wrong-turn probability per decision point.
    wrong_turn_unit
        ``"metres"`` (the indoor model: corners of the route, ``wrong_turn_m``) or
        ``"junctions"`` (the topological variant of item 5 of the module docstring: junctions
        of the plan's roadmap, errors as long as its branches). Made for plans whose
        corridors or streets are several grid cells wide (MAGELLAN's streets are 9 cells at
        10 m per block); on the 1 m rasters of the indoor venues (corridors 1-2 cells) the
        roadmap is too coarse to mean much, and the indoor default stays ``"metres"``.
    wrong_turn_edges
        ``"junctions"`` only: mean number of roadmap branches followed on a wrong turn
        (geometric on 1, 2, ...; 1 = always back on track from the next junction). Scaled by
        ability like the wrong-turn distance: ``1 + (wrong_turn_edges - 1) * m**e`` with
        ``e = ability_wrong_turn_m``.
    ability_notice
        Slope of ``log(ability)`` on the log-odds of noticing a newly opened door:
        ``logit(p) = logit(p_notice_opened) + ability_notice * log(ability)`` (unchanged at 0 or
        1). People with a good sense of direction attend more to the layout while walking
        (Hegarty et al. 2002); 1.0 is a modest stated choice (about 0.38-0.62 between -1 and +1
        SD of ability at the default 0.5).
    start_decision
        Treat the start as a decision point (choosing the initial direction) with the same
        wrong-turn chance as a route corner. Heading off the wrong way after being placed at the
        start is a common orientation error, and the only decision point of a route without a
        sharp corner (in the paper's venue, routes T2 and T4 have none).
    sway_m, stride_hz
        Lateral sway amplitude (m) and frequency (Hz) of the walking path: medio-lateral
        centre-of-mass excursion is a few centimetres at the stride frequency of about 0.9-1 Hz
        (Orendurff et al. 2004, J Rehabil Res Dev 41:829).
    wander_m, wander_tau_s
        Slow lateral wander off the planned line (m, SD; s, time constant of an
        Ornstein-Uhlenbeck process): people do not walk on a ruled line; kept only where the
        displaced point stays on free ground, faded out (over ~0.3 s) while standing, at sharp
        turns and towards the walk's end, so the offset never reads as a jump.
    rate_hz, jitter_s, position_noise_m
        Logging rate of the stored log (Hz), timing jitter (s, SD) and tracker noise (m, SD):
        VR headsets track at 60-90 Hz with sub-centimetre precision (Niehorster, Li & Lappe 2017,
        i-Perception 8:3); logs are commonly stored downsampled. Times are written to the
        millisecond, positions to the millimetre.
    step_s
        Internal simulation step (s).
    heading
        Write the ``heading`` column (direction of motion).
    """

    speed_mean: float = 1.30
    speed_sd: float = 0.12
    speed_min: float = 0.9
    speed_max: float = 1.7
    speed_leg_sd: float = 0.04
    cost_noise_sd: float = 0.25
    cost_noise_scale_m: float = 3.0
    clearance_m: float = 0.3
    p_wrong_turn: float = 0.08
    decision_angle_deg: float = 35.0
    wrong_turn_m: tuple[float, float] = (2.0, 6.0)
    recovery_pause_s: tuple[float, float] = (0.3, 1.0)
    view_distance_m: float = 4.0
    p_notice_opened: float = 0.5
    start_pause_s: tuple[float, float] = (0.5, 1.5)
    ability_sd: float = 0.5
    ability_wrong_turn: float = 1.0
    ability_wrong_turn_m: float = 0.5
    ability_cost_noise: float = 0.5
    p_wrong_turn_max: float = 0.5
    ability_notice: float = 1.0
    wrong_turn_unit: str = "metres"
    wrong_turn_edges: float = 1.0
    start_decision: bool = True
    sway_m: float = 0.025
    stride_hz: float = 0.95
    wander_m: float = 0.2
    wander_tau_s: float = 3.0
    rate_hz: float = 10.0
    jitter_s: float = 0.004
    position_noise_m: float = 0.005
    step_s: float = 0.05
    heading: bool = False

    def __post_init__(self) -> None:
        if self.wrong_turn_unit not in WRONG_TURN_UNITS:
            raise ValueError(f"wrong_turn_unit must be one of {WRONG_TURN_UNITS}, got "
                             f"{self.wrong_turn_unit!r}")
        if not (math.isfinite(self.wrong_turn_edges) and self.wrong_turn_edges >= 1.0):
            raise ValueError(f"wrong_turn_edges must be a finite number >= 1, got "
                             f"{self.wrong_turn_edges!r}")


#: Fields added with the topological variant: left out of a cohort's metadata while at their
#: defaults, so cohorts written before them keep their bytes.
TOPOLOGICAL_FIELDS = ("wrong_turn_unit", "wrong_turn_edges")


@dataclass
class _TrialLog:
    t: np.ndarray
    xy: np.ndarray
    reached: bool
    replans: int
    wrong_turns: int
    saw_blocked: bool
    noticed_opened: bool | None


def _raster(layout: Layout) -> GridMap:
    """The 1 m grid of a layout with its door states, from the plan's one raster cache
    (:func:`snap_behav.rasters.raster`: rasterising seals thin walls, which is the slow part,
    and every trial of a cohort reuses a handful of door states)."""
    from snap_behav.rasters import raster

    return raster(layout)


def _free_at(grid: GridMap, p: np.ndarray) -> bool:
    """Scalar ``grid.is_free_xy`` for one point (the walking loop's hot path)."""
    c = math.floor((p[0] - grid.origin[0]) / grid.cell_size)
    r = math.floor((p[1] - grid.origin[1]) / grid.cell_size)
    rows, cols = grid.shape
    return 0 <= r < rows and 0 <= c < cols and bool(grid.free[r, c])


_ROADMAPS: dict[int, tuple[GridMap, Roadmap, GridMap]] = {}


def roadmap_of(grid: GridMap) -> tuple[Roadmap, GridMap]:
    """The roadmap of a (cached) raster and its lanes (axis cells and their neighbours, on free
    ground: where routes are straightened), cached per raster."""
    hit = _ROADMAPS.get(id(grid))
    if hit is None or hit[0] is not grid:
        if len(_ROADMAPS) > 64:
            _ROADMAPS.clear()
        rm = build_roadmap(grid)
        lanes = ndimage.binary_dilation(rm.axis, structure=np.ones((3, 3), dtype=bool))
        hit = (grid, rm, GridMap(lanes & grid.free, grid.cell_size, grid.origin))
        _ROADMAPS[id(grid)] = hit
    return hit[1], hit[2]


class _Planner:
    """Noisy-cost Dijkstra routes on the believed layout (one instance per trial).

    With ``wrong_turn_unit = "junctions"`` steps off the roadmap cost ``OFFROAD_COST`` times
    more, and :meth:`route` records in ``marks`` (route vertex -> junction id) the junctions
    the route passes."""

    def __init__(self, layout: Layout, goal: tuple[float, float], noise: np.ndarray,
                 cfg: SynthConfig) -> None:
        self.layout = layout
        self.goal = np.asarray(goal, dtype=float)
        self.noise = noise
        self.cfg = cfg
        self.topological = cfg.wrong_turn_unit == "junctions"
        self.marks: dict[int, int] = {}
        self.roadmap: Roadmap | None = None
        self._cache: dict[tuple, tuple[GridMap, np.ndarray]] = {}

    def _tree(self, doors: tuple) -> tuple[GridMap, np.ndarray]:
        if doors not in self._cache:
            grid = _raster(self.layout.with_doors(**dict(doors)))
            adj = grid_adjacency(grid).tocoo()
            cells = grid.free_cells
            fac = self.noise[cells[:, 0], cells[:, 1]]
            if self.topological:
                rm, _ = roadmap_of(grid)
                fac = fac * np.where(rm.axis[cells[:, 0], cells[:, 1]], 1.0, OFFROAD_COST)
            w = adj.data * 0.5 * (fac[adj.row] + fac[adj.col])
            noisy = sp.csr_matrix((w, (adj.row, adj.col)), shape=adj.shape)
            g = int(grid.state_of_xy(self.goal[None])[0])
            _, pred = csgraph.dijkstra(noisy, directed=False, indices=g,
                                       return_predecessors=True)
            self._cache[doors] = (grid, pred)
        return self._cache[doors]

    def route(self, doors: tuple, pos: np.ndarray) -> np.ndarray | None:
        """Polyline from ``pos`` to the goal under the believed door states, or None."""
        grid, pred = self._tree(doors)
        s = int(grid.state_of_xy(pos[None])[0])
        if s < 0:
            s = _nearest_free_state(grid, pos)
        states = [s]
        while pred[states[-1]] >= 0:
            states.append(int(pred[states[-1]]))
        g = int(grid.state_of_xy(self.goal[None])[0])
        if states[-1] != g:
            return None
        pts = grid.xy_of_state(np.array(states)).astype(float)
        pts = np.vstack([pos, pts[1:-1], self.goal]) if len(pts) > 1 else np.vstack([pos,
                                                                                      self.goal])
        if self.topological:
            return self._on_roadmap(grid, np.array(states), pts)
        return smooth_path(grid, pts, clearance=self.cfg.clearance_m)

    def _on_roadmap(self, grid: GridMap, states: np.ndarray, pts: np.ndarray) -> np.ndarray:
        """The cell path straightened within the lanes, a vertex kept at every junction it
        passes (``marks``)."""
        rm, lanes = roadmap_of(grid)
        self.roadmap = rm
        cells = grid.free_cells[states]
        jid = rm.junction[cells[:, 0], cells[:, 1]]
        keep, junction_of = [0], {}
        i = 1
        while i < len(pts) - 1:
            if jid[i] >= 0:
                run = i
                while run + 1 < len(pts) - 1 and jid[run + 1] == jid[i]:
                    run += 1
                seg = np.arange(i, run + 1)
                mid = int(seg[np.argmin(np.hypot(*(pts[seg] - rm.junction_xy[jid[i]]).T))])
                keep.append(mid)
                junction_of[mid] = int(jid[i])
                i = run + 1
            else:
                i += 1
        keep.append(len(pts) - 1)
        out = [pts[:1]]
        self.marks = {}
        for a, b in zip(keep[:-1], keep[1:], strict=True):
            piece = smooth_path(lanes, pts[a:b + 1])
            out.append(piece[1:])
            if b in junction_of:
                self.marks[sum(len(p) for p in out) - 1] = junction_of[b]
        return np.vstack(out)


def _nearest_free_state(grid: GridMap, pos: np.ndarray) -> int:
    centres = grid.xy_of_state(np.arange(grid.n_free))
    return int(np.argmin(np.hypot(*(centres - pos).T)))


def _noise_field(shape: tuple[int, int], cell: float, cfg: SynthConfig,
                 rng: np.random.Generator) -> np.ndarray:
    z = ndimage.gaussian_filter(rng.standard_normal(shape), cfg.cost_noise_scale_m / cell,
                                mode="nearest")
    sd = float(z.std()) or 1.0
    return np.exp(cfg.cost_noise_sd * z / sd)


def _turn_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    u, v = b - a, c - b
    nu, nv = np.hypot(*u), np.hypot(*v)
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    return math.degrees(math.acos(float(np.clip(np.dot(u, v) / (nu * nv), -1, 1))))


def draw_ability(cfg: SynthConfig, rng: np.random.Generator) -> float:
    """A participant's wayfinding ability: log-normal, median 1 (higher is better)."""
    return float(math.exp(cfg.ability_sd * rng.standard_normal()))


def personal_config(cfg: SynthConfig, ability: float) -> SynthConfig:
    """``cfg`` with the error parameters of a participant of the given ``ability``.

    ``m = 1 / ability`` scales the wrong-turn probability (``m ** ability_wrong_turn``, capped at
    ``p_wrong_turn_max``), the wrong-turn distance (``m ** ability_wrong_turn_m``) and the
    route-cost noise (``m ** ability_cost_noise``); ``log(ability)`` shifts the log-odds of
    noticing an opened door by ``ability_notice``. ``ability = 1`` returns ``cfg`` unchanged.
    """
    if ability == 1.0:
        return cfg
    m = 1.0 / ability
    p_notice = cfg.p_notice_opened
    if 0.0 < p_notice < 1.0:
        logit = math.log(p_notice / (1 - p_notice)) + cfg.ability_notice * math.log(ability)
        p_notice = 1.0 / (1.0 + math.exp(-logit))
    scale = m ** cfg.ability_wrong_turn_m
    return replace(cfg,
                   wrong_turn_edges=1.0 + (cfg.wrong_turn_edges - 1.0) * scale,
                   p_wrong_turn=min(cfg.p_wrong_turn * m ** cfg.ability_wrong_turn,
                                    max(cfg.p_wrong_turn, cfg.p_wrong_turn_max)),
                   wrong_turn_m=(cfg.wrong_turn_m[0] * scale, cfg.wrong_turn_m[1] * scale),
                   cost_noise_sd=cfg.cost_noise_sd * m ** cfg.ability_cost_noise,
                   p_notice_opened=p_notice)


def simulate_trial(venue: Venue, task: Task, speed: float, cfg: SynthConfig,
                   rng: np.random.Generator, ability: float = 1.0) -> _TrialLog:
    """Walk one trial with the model of the module docstring; times at ``cfg.step_s``.

    ``ability`` is the participant's wayfinding ability (1 = the median person, see
    :func:`personal_config`).
    """
    cfg = personal_config(cfg, ability)
    train = venue.layout
    real_layout = task.test_layout(train)
    real = _raster(real_layout)
    changed = [d.name for d in train.doors if d.is_open != real_layout.door(d.name).is_open]
    see_grid = _raster(train.with_doors(**{n: True for n in changed})) if changed else real
    belief = {d.name: d.is_open for d in train.doors}
    planner = _Planner(train, task.goal, _noise_field(real.shape, real.cell_size, cfg, rng), cfg)
    goal = np.asarray(task.goal, dtype=float)
    # people step well into the goal zone; the margin keeps the logged (noisy) end inside it
    arrive = max(task.goal_radius - 0.15, 0.5 * task.goal_radius)
    pos = np.asarray(task.start, dtype=float)
    t = float(rng.uniform(*cfg.start_pause_s))
    ts, xs = [0.0, t], [pos.copy(), pos.copy()]
    seen: set[str] = set()
    replans = wrong = 0
    saw_blocked = False
    noticed: bool | None = None if not any(real_layout.door(n).is_open for n in changed) else False

    def doors_key() -> tuple:
        return tuple(sorted(belief.items()))

    route = planner.route(doors_key(), pos)
    leg_speed = speed
    topological = planner.topological
    # the start is a decision point too: the initial direction may be wrong
    if cfg.start_decision and not topological and route is not None and len(route) > 1 and \
            rng.random() < cfg.p_wrong_turn:
        first = math.atan2(route[1][1] - pos[1], route[1][0] - pos[0])
        options = first + np.array([0.5 * math.pi, -0.5 * math.pi, math.pi])
        moved, t = _walk_wrong(real, options, pos, t, speed, cfg, rng, ts, xs)
        if moved is not pos:
            wrong += 1
            replans += 1
            pos = moved
            t += float(rng.uniform(*cfg.recovery_pause_s))
            ts.append(t)
            xs.append(pos.copy())
            route = planner.route(doors_key(), pos)
    while route is not None and t < task.time_limit:
        replan = False
        for k in range(1, len(route)):
            target = route[k]
            leg_speed = speed * float(np.clip(1 + cfg.speed_leg_sd * rng.standard_normal(),
                                              0.8, 1.2))
            while True:
                d = float(np.hypot(*(target - pos)))
                if np.hypot(*(goal - pos)) <= arrive or t >= task.time_limit:
                    return _TrialLog(np.array(ts), np.array(xs),
                                     bool(np.hypot(*(goal - pos)) <= arrive),
                                     replans, wrong, saw_blocked, noticed)
                if d < 1e-9:
                    break
                step = min(leg_speed * cfg.step_s, d)
                nxt = pos + (target - pos) / d * step
                if not _free_at(real, nxt):  # bumped into a closed door
                    for n in changed:
                        if not real_layout.door(n).is_open and belief[n]:
                            belief[n] = False
                            saw_blocked = True
                    replan = True
                    break
                pos = nxt
                t += step / leg_speed
                ts.append(t)
                xs.append(pos.copy())
                for n in changed:  # door changes are seen within view distance, in sight
                    if n in seen:
                        continue
                    c = np.asarray(real_layout.door(n).centre)
                    if np.hypot(*(c - pos)) <= cfg.view_distance_m and line_of_sight(
                            see_grid, pos, c):
                        seen.add(n)
                        if not real_layout.door(n).is_open and belief[n]:
                            belief[n] = False
                            saw_blocked = True
                            replan = True
                        elif real_layout.door(n).is_open and not belief[n]:
                            if rng.random() < cfg.p_notice_opened:
                                belief[n] = True
                                noticed = True
                                replan = True
                if replan:
                    break
            if replan:
                break
            if topological:  # a decision point: a roadmap junction the route passes
                j = planner.marks.get(k, -1)
                if j >= 0 and k + 1 < len(route):
                    moved = _wrong_branch(real, planner.roadmap, j, route, k, pos, t,
                                          leg_speed, cfg, rng, ts, xs)
                    if moved is not None:
                        wrong += 1
                        pos, t = moved
                        replan = True
                        break
            # a decision point: a route corner
            elif k + 1 < len(route) and _turn_angle(route[k - 1], route[k], route[k + 1]) > \
                    cfg.decision_angle_deg and rng.random() < cfg.p_wrong_turn:
                wrong += 1
                pos, t = _wrong_turn(real, route[k - 1], route[k], route[k + 1], pos, t,
                                     leg_speed, cfg, rng, ts, xs)
                replan = True
                break
        if not replan:
            break
        replans += 1
        t += float(rng.uniform(*cfg.recovery_pause_s))
        ts.append(t)
        xs.append(pos.copy())
        route = planner.route(doors_key(), pos)
    reached = bool(np.hypot(*(goal - pos)) <= arrive)
    return _TrialLog(np.array(ts), np.array(xs), reached, replans, wrong, saw_blocked, noticed)


#: Topological wrong turns: a branch within this angle (degrees) of the route's way on or of
#: the way back is not a wrong branch.
_SAME_WAY_DEG = 45.0


def _wrong_branch(real: GridMap, rm: Roadmap, j: int, route: np.ndarray, k: int, pos, t,
                  speed, cfg, rng, ts, xs):
    """A topological wrong turn at junction ``j`` (route vertex ``k``): ``(pos, t)`` after
    it, or None when the junction offers no wrong branch (then nothing is drawn).

    With chance ``p_wrong_turn`` the person takes one of the junction's other branches
    (uniformly), follows it to the next junction and keeps going for ``N - 1`` more branches
    (``N ~ geometric(1 / wrong_turn_edges)``, each chosen uniformly among those not straight
    back), then stops.
    """
    def unit(v: np.ndarray) -> np.ndarray:
        n = float(np.hypot(*v))
        return v / n if n > 0 else v

    on, back = unit(route[k + 1] - route[k]), unit(route[k - 1] - route[k])
    lim = math.cos(math.radians(_SAME_WAY_DEG))
    options = [b for b in rm.branches_at.get(j, [])
               if float(np.dot(rm.direction(j, b), on)) < lim
               and float(np.dot(rm.direction(j, b), back)) < lim]
    if not options or rng.random() >= cfg.p_wrong_turn:
        return None
    b = options[int(rng.integers(len(options)))]
    n_edges = geometric_count(cfg.wrong_turn_edges, rng)
    for step in range(n_edges):
        path, nxt = rm.follow(j, b)
        pos, t, blocked = _walk_path(real, path, pos, t, speed, cfg, ts, xs)
        if blocked or nxt < 0 or step + 1 == n_edges:
            break
        onward = [c for c in rm.branches_at.get(nxt, []) if c != b]
        if not onward:
            break
        j, b = nxt, onward[int(rng.integers(len(onward)))]
    return pos, t


def _walk_path(real: GridMap, path: np.ndarray, pos, t, speed, cfg, ts, xs):
    """Walk from ``pos`` through the points of ``path`` at ``speed``; stops short of a wall
    (``blocked``: a door the person believed open)."""
    for target in path:
        while True:
            d = float(np.hypot(*(target - pos)))
            if d < 1e-9:
                break
            step = min(speed * cfg.step_s, d)
            nxt = pos + (target - pos) / d * step
            if not _free_at(real, nxt):
                return pos, t, True
            pos = nxt
            t += step / speed
            ts.append(t)
            xs.append(pos.copy())
    return pos, t, False


def _wrong_turn(real: GridMap, a, b, c, pos, t, speed, cfg, rng, ts, xs):
    """Walk a few metres the wrong way at corner ``b`` (straight on, or the mirrored turn)."""
    incoming = math.atan2(b[1] - a[1], b[0] - a[0])
    outgoing = math.atan2(c[1] - b[1], c[0] - b[0])
    mirrored = 2 * incoming - outgoing
    return _walk_wrong(real, np.array([incoming, mirrored]), pos, t, speed, cfg, rng, ts, xs)


def _walk_wrong(real: GridMap, options: np.ndarray, pos, t, speed, cfg, rng, ts, xs):
    """Walk ``wrong_turn_m`` along one of the free ``options`` (radians); ``pos`` if none is."""
    free = cast_rays(real, pos[None], options, max_range=cfg.wrong_turn_m[1] + 1.0)[0]
    ok = free >= 1.5 + cfg.clearance_m
    if not ok.any():
        return pos, t
    pick = int(rng.choice(np.flatnonzero(ok)))
    dist = min(float(rng.uniform(*cfg.wrong_turn_m)), float(free[pick]) - cfg.clearance_m)
    direction = np.array([math.cos(options[pick]), math.sin(options[pick])])
    n = max(1, int(math.ceil(dist / (speed * cfg.step_s))))
    for _ in range(n):
        nxt = pos + direction * (dist / n)
        if not _free_at(real, nxt):
            break
        pos = nxt
        t += dist / n / speed
        ts.append(t)
        xs.append(pos.copy())
    return pos, t


def _log_samples(tr: _TrialLog, cfg: SynthConfig, rng: np.random.Generator,
                 real: GridMap) -> dict:
    """Resample the walked path at the logging rate with jitter, sway and tracker noise."""
    t_end = float(tr.t[-1])
    n = int(math.floor(t_end * cfg.rate_hz)) + 1
    tl = np.arange(n) / cfg.rate_hz + rng.normal(0.0, cfg.jitter_s, n)
    tl[0] = 0.0
    tl = np.clip(tl, 0.0, t_end)
    tl = np.maximum.accumulate(tl)
    # the walk's end is logged too; a regular sample less than half an interval before it is
    # dropped (else the two lie milliseconds apart and their noise reads as a teleport)
    tl = tl[tl < t_end - 0.5 / cfg.rate_hz]
    tl = np.unique(np.round(np.append(tl, t_end), 3))  # logged to the millisecond
    x = np.interp(tl, tr.t, tr.xy[:, 0])
    y = np.interp(tl, tr.t, tr.xy[:, 1])
    vx, vy = np.gradient(x, tl), np.gradient(y, tl)
    sp_ = np.hypot(vx, vy)
    moving = sp_ > 0.2
    nx = np.where(moving, -vy / np.maximum(sp_, 1e-9), 0.0)
    ny = np.where(moving, vx / np.maximum(sp_, 1e-9), 0.0)
    phase = rng.uniform(0, 2 * math.pi)
    lateral = cfg.sway_m * np.sin(2 * math.pi * cfg.stride_hz * tl + phase)
    lateral = lateral + _wander(tl, cfg, rng)
    # sway and wander fade out over the last second: the walk ends where it ended
    lateral = lateral * np.clip(t_end - tl, 0.0, 1.0)
    def on_free_ground(px: np.ndarray, py: np.ndarray) -> np.ndarray:
        return real.is_free_xy(np.stack([px, py], axis=-1)) & _clear(real, px, py,
                                                                    cfg.clearance_m / 2)

    ok = on_free_ground(x + lateral * nx, y + lateral * ny)
    # no offset while standing, where the direction turns sharply (the normal would flip) or
    # where the displaced point leaves free ground; it fades in and out over ~0.3 s either
    # side, so dropping it never reads as a jump
    k = max(1, int(round(0.3 * cfg.rate_hz)))
    i = np.arange(len(tl))
    a, b = np.maximum(i - k, 0), np.minimum(i + k, len(tl) - 1)
    straight = nx[a] * nx[b] + ny[a] * ny[b] > math.cos(math.radians(30))
    ok &= moving & straight
    ok[-1] = False  # the last sample is where the walk ended (inside the goal zone if reached)
    fade = ndimage.uniform_filter1d(
        ndimage.minimum_filter1d(ok.astype(float), 2 * k + 1, mode="nearest"), 2 * k + 1,
        mode="nearest")
    wx, wy = x + fade * lateral * nx, y + fade * lateral * ny
    inside = (fade > 0) & ~on_free_ground(wx, wy)
    x, y = np.where(inside, x, wx), np.where(inside, y, wy)
    x = x + rng.normal(0.0, cfg.position_noise_m, len(tl))
    y = y + rng.normal(0.0, cfg.position_noise_m, len(tl))
    # logged to the millimetre, as VR loggers commonly write (also keeps the files small)
    out = {"t": tl, "x": np.round(x, 3), "y": np.round(y, 3)}
    if cfg.heading:
        h = np.arctan2(vy, vx)
        out["heading"] = np.where(moving, h, np.nan)
        out["heading"] = pd.Series(out["heading"]).ffill().fillna(0.0).to_numpy()
    return out


def _wander(tl: np.ndarray, cfg: SynthConfig, rng: np.random.Generator) -> np.ndarray:
    """An Ornstein-Uhlenbeck lateral offset (SD ``wander_m``, time constant ``wander_tau_s``)."""
    out = np.zeros(len(tl))
    z = rng.standard_normal(len(tl))
    for i in range(1, len(tl)):
        a = math.exp(-(tl[i] - tl[i - 1]) / cfg.wander_tau_s)
        out[i] = a * out[i - 1] + cfg.wander_m * math.sqrt(1 - a * a) * z[i]
    return out


def _clear(grid: GridMap, x: np.ndarray, y: np.ndarray, r: float) -> np.ndarray:
    """Free ground within ``r`` of each point in the four axis directions."""
    ok = np.ones(len(x), dtype=bool)
    for dx, dy in ((r, 0), (-r, 0), (0, r), (0, -r)):
        ok &= grid.is_free_xy(np.stack([x + dx, y + dy], axis=-1))
    return ok


def trial_seed(seed: int, participant: int, task_index: int) -> int:
    """The recorded seed of one trial, derived from the cohort seed."""
    return int(np.random.SeedSequence([seed, participant, task_index]).generate_state(
        1, dtype=np.uint32)[0])


def synth_cohort(venue: Venue, n: int = 27, seed: int = 0, tasks: str | list[str] | None = None,
                 config: SynthConfig | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Generate a synthetic cohort: ``(samples, trials)`` tables (every row ``synthetic``).

    Parameters
    ----------
    venue
        Layout and tasks (``load_venue``).
    n
        Participants (27 as in the paper's behavioural study, section 5).
    seed
        Cohort seed; each participant's preferred speed and wayfinding ability come from
        ``SeedSequence([seed, p, 10000])``.
    tasks
        Task ids (all of the venue's tasks when None).

    Examples
    --------
    >>> from snap_behav.catalog import load_venue
    >>> from snap_behav.humans.synthetic import synth_cohort
    >>> samples, trials = synth_cohort(load_venue("fourroom"), n=2, seed=0)
    >>> trials[["study", "subject", "task", "synthetic", "reached_goal"]]
                  study subject task  synthetic  reached_goal
    0  synthetic-cohort     P01   T1       True          True
    1  synthetic-cohort     P02   T1       True          True
    >>> bool(samples["synthetic"].all())
    True
    >>> synth_cohort(load_venue("fourroom"), n=2, seed=0)[0].equals(samples)  # same seed
    True
    """
    cfg = config or SynthConfig()
    chosen = venue.select(tasks)
    rows, facts = [], []
    grids = {t.id: _raster(t.test_layout(venue.layout)) for t in chosen}
    for p in range(n):
        prng = np.random.default_rng(np.random.SeedSequence([seed, p, 10_000]))
        speed = float(np.clip(prng.normal(cfg.speed_mean, cfg.speed_sd), cfg.speed_min,
                              cfg.speed_max))
        ability = draw_ability(cfg, prng)
        subject = f"P{p + 1:02d}"
        for k, task in enumerate(chosen):
            ts = trial_seed(seed, p, k)
            rng = np.random.default_rng(ts)
            tr = simulate_trial(venue, task, speed, cfg, rng, ability)
            logged = _log_samples(tr, cfg, rng, grids[task.id])
            df = pd.DataFrame(logged)
            df.insert(0, "study", STUDY)
            df.insert(1, "layout", venue.name)
            df.insert(2, "task", task.id)
            df.insert(3, "source", "human")
            df.insert(4, "subject", subject)
            df.insert(5, "trial", 1)
            df["synthetic"] = True
            rows.append(df)
            facts.append({"study": STUDY, "layout": venue.name, "task": task.id,
                          "source": "human", "subject": subject, "trial": 1, "seed": ts,
                          "speed_m_s": speed,
                          "ability": ability, "replans": tr.replans,
                          "wrong_turns": tr.wrong_turns, "saw_blocked_door": tr.saw_blocked,
                          "noticed_opened_door": tr.noticed_opened})
    samples = check_table(pd.concat(rows, ignore_index=True), "trajectories")
    trials = goal_facts(samples, venue).merge(pd.DataFrame(facts), on=list(KEY), how="left")
    trials["noticed_opened_door"] = trials["noticed_opened_door"].astype("boolean")
    return samples, check_table(trials, "trials")


def cohort_metadata(venue: Venue, n: int, seed: int, tasks, cfg: SynthConfig,
                    layout_spec: str | None = None, parameter_set: str = "indoor") -> dict:
    """Metadata written with a cohort: the label, the seed, the config, the parameter set
    (``indoor``: the stated defaults; ``fitted-magellan`` or a file: ``synth-humans
    --params``), the command.

    The command omits ``--out`` so that the file's bytes do not depend on where it was written.
    """
    ids = [t.id for t in venue.select(tasks)]
    cmd = (f"snap-behav synth-humans --layout {layout_spec or venue.name} --n {n} --seed {seed}"
           + (f" --tasks {','.join(ids)}" if tasks else "")
           + (f" --rate-hz {cfg.rate_hz:g}" if cfg.rate_hz != SynthConfig().rate_hz else "")
           + (f" --params {parameter_set}" if parameter_set != "indoor" else ""))
    config = asdict(cfg)
    for name in TOPOLOGICAL_FIELDS:  # absent at the default (older cohorts keep their bytes)
        if config[name] == getattr(SynthConfig(), name):
            del config[name]
    meta = {"kind": "synthetic-cohort", "synthetic": True, "label": SYNTHETIC_LABEL,
            "generator": "snap_behav.humans.synthetic", "layout": venue.name, "n": n,
            "seed": seed, "tasks": ids, "config": config, "command": cmd}
    if parameter_set != "indoor":  # absent = indoor (the shipped cohorts' bytes stay the same)
        meta["parameter_set"] = parameter_set
    return meta


def write_cohort(venue: Venue, out: str | Path, n: int = 27, seed: int = 0, tasks=None,
                 config: SynthConfig | None = None, layout_spec: str | None = None,
                 parameter_set: str = "indoor") -> Path:
    """Generate and write a cohort (``OUT.parquet`` + ``OUT.trials.parquet``)."""
    cfg = config or SynthConfig()
    samples, trials = synth_cohort(venue, n, seed, tasks, cfg)
    meta = cohort_metadata(venue, n, seed, tasks, cfg, layout_spec, parameter_set)
    return write_trajectories(samples, out, trials, meta)
