"""The agent's world, batched: motion with collision, the observation, the step reward.

One :class:`NavWorld` per (test-time) layout holds everything a step needs as numpy arrays, and
works on ``n`` agents at once. The gymnasium environment (:mod:`.env`, one agent), the training
vector environment (:mod:`.vecenv`, many) and the batched rollouts (:mod:`.simulate`) share it, so
the agent is the same object in all three.

Motion (paper 3.1: constant speed, any heading): each step moves ``step_length`` metres along the
heading (default 0.5 m per step of ``dt`` = 0.5 s: 1 m/s, the speed the shipped tasks' time limits
assume). A move is accepted only if the whole segment stays inside the free area shrunk by the
agent's radius, tested on a fine raster of that shrunk area (collision against the layout geometry,
not the 1 m grid); a blocked move slides: the nearest of the headings +-15, 30, ..., 75 degrees
whose move (the step's projection on it) is free, or, failing all, the agent stays put. Walls
are therefore never crossed.

Observation (3.3), one of two kinds (:attr:`EnvConfig.observation`):

``"portable"`` (the default; the shipped controller): ``[goal vector, BVC activity]`` and nothing
tied to absolute position:

- the goal vector read out from the grid cells (Eq. 7): the current and the target population's
  firing rates (Eq. 6), each rate with Gaussian noise of SD :attr:`EnvConfig.rate_noise`, decoded
  by the fixed phase-difference read-out of
  :class:`~snap_behav.cognition.gridcells.GridVectorReadout` (it sees only the two rate arrays);
  given as its unit direction and its length over ``goal_scale`` (clipped at 1);
- the BVC population's activity (Barry et al. 2006), allocentric (12 directions from east).

Shifting plan, agent and target by any vector leaves it unchanged; rotating them by a multiple
of 90 degrees turns it by the same angle (the direction rotates, the BVC directions roll by a
quarter). The controller is trained over plans at random rotations
(:func:`symmetry` gives the exact 90-degree turns and mirror images for augmentation).

``"paper"`` (the paper's per-plan controller, 3.3): ``[GC(agent) - GC(target) (Eq. 7) scaled to
[-1, 1], location xy / LOCATION_SCALE - 1 (one 25 m scale for every layout), BVC activity]``. It
can learn one plan's walls from the location, and so transfers to no other plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from snap_behav.cognition.bvc import BoundaryVectorCells, BVCConfig, BVCField
from snap_behav.cognition.gridcells import GridCellConfig, GridCells, GridVectorReadout
from snap_behav.layouts.model import Layout
from snap_behav.rasters import raster
from snap_behav.spatial.grid import GridMap

__all__ = ["EnvConfig", "NavWorld", "LOCATION_SCALE", "OBSERVATIONS", "symmetry",
           "observe_batch", "step_reward"]

#: Observation kinds (:attr:`EnvConfig.observation`).
OBSERVATIONS = ("portable", "paper")

#: Metres per unit of the location input (one scale for every layout).
LOCATION_SCALE = 25.0
#: Slide directions tried when a move is blocked (offsets from the heading, nearest first); the
#: slide covers the step's projection on that direction (step * cos(offset)).
_SLIDE_OFFSETS = tuple(s * math.radians(a) for a in (15, 30, 45, 60, 75) for s in (1, -1))


@dataclass(frozen=True)
class EnvConfig:
    """Parameters of the navigation environment (paper 3.1, 3.3; values the paper leaves open are
    chosen in docs/architecture.md).

    Attributes
    ----------
    step_length
        Metres moved per step.
    dt
        Seconds per step (speed = step_length / dt = 1 m/s).
    max_steps
        epsilon, steps before truncation (3.3: 3000).
    target_radius
        A subgoal / local target counts as reached within this distance (m); the task's goal
        uses the task's own ``goal_radius``.
    agent_radius
        The agent's body radius (m): the free area is shrunk by it for collisions.
    obstacle_distance
        "Close to obstacles" (3.1): nearest boundary seen by the BVC rays closer than this (m).
    obstacle_penalty
        Reward when close to an obstacle (3.1: -0.01).
    arr_lambda
        lambda of Eq. 1 for the shaping potential (3.1.1: 0.1 per metre).
    collision_resolution
        Cell size (m) of the collision raster and spacing of the segment test.
    observation
        ``"portable"`` (goal vector read out from the grid cells + BVCs) or ``"paper"`` (Eq. 7
        code + location + BVCs); see the module docstring.
    rate_noise
        SD of the Gaussian noise on every grid-cell rate before the read-out (rates peak at
        7.8; 0.1 gives a decoded goal vector off by 7 cm on average, docs/architecture.md).
    goal_scale
        Metres at which the goal-vector length input saturates (tau, 3.5: 16 m).
    bvc_resolution
        Cell size (m) of the occupancy raster the BVC rays are cast on (1 m: the plan's grid,
        what the shipped controller was trained with; walls of a plan turned off the grid's
        axes become staircases up to ~0.7 m off on it).
    """

    step_length: float = 0.5
    dt: float = 0.5
    max_steps: int = 3000
    target_radius: float = 0.75
    agent_radius: float = 0.1
    obstacle_distance: float = 0.5
    obstacle_penalty: float = 0.01
    arr_lambda: float = 0.1
    collision_resolution: float = 0.05
    observation: str = "portable"
    rate_noise: float = 0.1
    goal_scale: float = 16.0
    bvc_resolution: float = 1.0

    def __post_init__(self) -> None:
        from snap_behav.errors import ConfigError

        if self.observation not in OBSERVATIONS:
            raise ConfigError(f"EnvConfig.observation: expected one of {OBSERVATIONS}, "
                              f"got {self.observation!r}", field="observation")
        for name in ("step_length", "dt", "goal_scale", "target_radius", "bvc_resolution"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"EnvConfig.{name}: expected a finite number > 0, got {v!r}",
                                  field=name)
        if not (math.isfinite(self.rate_noise) and self.rate_noise >= 0):
            raise ConfigError(f"EnvConfig.rate_noise: expected a finite number >= 0, "
                              f"got {self.rate_noise!r}", field="rate_noise")

    @property
    def speed(self) -> float:
        """Metres per second."""
        return self.step_length / self.dt


def step_reward(phi_before, phi_after, near_obstacle, reached, config: EnvConfig):
    """The controller's reward for one step (paper 3.1, 3.3): ``-1 / max_steps``, plus the ARR
    shaping term of Eq. 8, ``phi(s') - phi(s)``, less ``obstacle_penalty`` when the nearest wall
    seen by the BVC rays is closer than ``obstacle_distance``, plus 1 on reaching the target.

    The one definition of the reward: :class:`~.env.SnapNavEnv`, the batched
    :class:`~.vecenv.BatchedNavVecEnv` and Algorithm 1's episodes
    (:func:`~.incremental.incremental_learning`) all call it; each supplies its own potential
    ``phi(s) = D[s, target]`` (the optimal ARR, or the agent's incremental one).

    Parameters
    ----------
    phi_before, phi_after
        The potential before and after the step (scalars or ``(n,)`` arrays).
    near_obstacle, reached
        Whether the agent ends the step near a wall / within ``target_radius`` of the target
        (bools or ``(n,)`` bool arrays).
    config
        :class:`EnvConfig` (``max_steps``, ``obstacle_penalty``).

    Returns
    -------
    float or numpy.ndarray
        The reward, shaped like the inputs.

    Examples
    --------
    >>> from snap_behav.agent.world import EnvConfig, step_reward
    >>> cfg = EnvConfig()
    >>> round(float(step_reward(0.5, 0.6, False, False, cfg)), 6)  # -1/3000 + 0.1
    0.099667
    >>> round(float(step_reward(0.5, 0.6, True, True, cfg)), 6)  # - 0.01 + 1
    1.089667
    """
    r = -1.0 / config.max_steps + (phi_after - phi_before)
    return r - config.obstacle_penalty * near_obstacle + reached


class NavWorld:
    """A layout as the agent meets it: collision raster, BVC field, grid cells.

    Parameters
    ----------
    layout
        The layout the agent moves in (a task's *test-time* layout in rollouts).
    config, gc_config, bvc_config
        Parameters.
    base
        A world of the same plan with other doors (e.g. the training layout's): its BVC table
        is reused wherever no door change is within the rays' range (same numbers, less work).
    cache
        Read the BVC tables and the collision raster from / write them to the disk cache
        (:mod:`snap_behav.cache`; off when ``$SNAP_BEHAV_CACHE`` is ``off``): a plan's tables
        are built once, by the first run that meets it. The numbers are the same either way.
    """

    def __init__(self, layout: Layout, config: EnvConfig | None = None,
                 gc_config: GridCellConfig | None = None,
                 bvc_config: BVCConfig | None = None, base: NavWorld | None = None,
                 cache: bool = True) -> None:
        self.layout = layout
        self.config = config or EnvConfig()
        self.gc = GridCells(gc_config)
        self.readout = GridVectorReadout(self.gc)
        self.bvc = BoundaryVectorCells(bvc_config)
        self.grid: GridMap = raster(layout, 1.0)  # the plan's one cached raster
        shrunk = layout.free_area.buffer(-self.config.agent_radius, join_style="mitre")
        self.body_area = shrunk
        shapely.prepare(shrunk)
        self.collision: GridMap = _collision_raster(layout, shrunk, self.grid, self.config,
                                                    cache)
        ray_grid = (self.grid if self.config.bvc_resolution == 1.0
                    else raster(layout, self.config.bvc_resolution))
        self.bvc_field = BVCField(self.bvc, ray_grid,
                                  base=base.bvc_field if base is not None else None,
                                  cache=cache)
        self.goal_dim = 3 if self.config.observation == "portable" else self.gc.n_cells + 2
        self.obs_dim = self.goal_dim + self.bvc.n_cells

    # --- motion ------------------------------------------------------------------------------
    def segment_free(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``(n,)``: does the straight segment from each ``p`` to ``q`` stay in the body area?"""
        c = self.config
        length = np.linalg.norm(q - p, axis=-1)
        longest = float(length.max(initial=0.0))
        k = max(2, int(math.ceil(longest / (c.collision_resolution / 2))) + 1)
        t = np.linspace(0.0, 1.0, k)
        pts = p[:, None, :] + (q - p)[:, None, :] * t[None, :, None]
        return self.collision.is_free_xy(pts).all(axis=1)

    def move(self, xy: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One step of ``step_length`` along ``heading`` for every agent, with wall sliding.

        Returns
        -------
        new_xy, blocked
            ``(n, 2)`` positions and ``(n,)`` True where the full move was refused.
        """
        xy = np.asarray(xy, dtype=float)
        L = self.config.step_length
        d = L * np.stack([np.cos(heading), np.sin(heading)], axis=-1)
        q = xy + d
        ok = self.segment_free(xy, q)
        out = np.where(ok[:, None], q, xy)
        blocked = ~ok
        if blocked.any():
            b = np.flatnonzero(blocked)
            p, hb = xy[b], np.asarray(heading, float)[b]
            done = np.zeros(len(b), dtype=bool)
            for delta in _SLIDE_OFFSETS:
                if done.all():
                    break
                h2 = hb + delta
                qq = p + (L * math.cos(delta)) * np.stack([np.cos(h2), np.sin(h2)], axis=-1)
                todo = np.flatnonzero(~done)
                free = self.segment_free(p[todo], qq[todo])
                ok_i = todo[free]
                out[b[ok_i]] = qq[ok_i]
                done[ok_i] = True
        return out, blocked

    def inside(self, xy: np.ndarray) -> np.ndarray:
        """Whether points lie in the body area (free area shrunk by the agent radius)."""
        return self.collision.is_free_xy(np.asarray(xy, float))

    # --- senses ------------------------------------------------------------------------------
    def location_input(self, xy: np.ndarray) -> np.ndarray:
        """The paper observation's location input, ``xy / LOCATION_SCALE - 1`` (``(n, 2)``)."""
        return np.asarray(xy, float) / LOCATION_SCALE - 1.0

    def goal_vector(self, xy: np.ndarray, target_xy: np.ndarray,
                    rng: np.random.Generator | list[np.random.Generator] | None = None, *,
                    noise: np.ndarray | None = None) -> np.ndarray:
        """``(n, 2)`` goal vectors read out from the two grid-cell populations' rates.

        ``rng``: one generator for the whole batch, one per row (rollouts: each agent its
        own), or None for the noise-free read-out; the noise SD is ``config.rate_noise``.
        ``noise``: the standard normals themselves, ``(2, n, n_cells)`` (agent's, target's),
        drawn ahead as one generator per row would draw them (batched rollouts), instead of
        ``rng``.
        """
        gc = self.gc
        ra, rt = gc.rates(xy), gc.rates(target_xy)
        sd = self.config.rate_noise
        z = None
        if sd > 0 and noise is not None:
            z = np.asarray(noise, dtype=float)
            if z.shape != (2,) + ra.shape:
                raise ValueError(f"goal_vector: noise of shape {z.shape}, expected "
                                 f"{(2,) + ra.shape}")
        elif sd > 0 and rng is not None:
            if isinstance(rng, np.random.Generator):
                z = rng.standard_normal((2,) + ra.shape)
            else:
                if len(rng) != len(ra):
                    raise ValueError(f"goal_vector: {len(ra)} points but {len(rng)} generators")
                z = np.stack([g.standard_normal((2, ra.shape[1])) for g in rng], axis=1)
        if z is not None:
            ra = np.maximum(0.0, ra + sd * z[0])
            rt = np.maximum(0.0, rt + sd * z[1])
        return self.readout.decode(ra, rt)

    def observe(self, xy: np.ndarray, target_xy: np.ndarray,
                rng: np.random.Generator | list[np.random.Generator] | None = None, *,
                bvc: np.ndarray | None = None, noise: np.ndarray | None = None) -> np.ndarray:
        """``(n, obs_dim)`` float32 observation of agents at ``xy`` with targets ``target_xy``.

        ``"portable"``: [goal direction (2), goal distance / goal_scale clipped at 1, BVC
        activity]; ``"paper"``: [GC(agent) - GC(target) (Eq. 7), location, BVC activity].
        ``rng`` draws the grid-cell rate noise (:meth:`goal_vector`; unused by ``"paper"``),
        or ``noise`` gives it (:meth:`goal_vector`). ``bvc``: the BVC rates at ``xy`` where
        already computed.
        """
        xy = np.atleast_2d(np.asarray(xy, float))
        target_xy = within_range(xy, np.broadcast_to(np.asarray(target_xy, float), xy.shape),
                                 self.config.goal_scale)
        if bvc is None:
            bvc = self.bvc_field.rates(xy)
        bvc = np.clip(bvc, 0.0, 5.0)
        if self.config.observation == "paper":
            code = self.gc.direction_code(xy, target_xy)
            loc = np.clip(self.location_input(xy), -2.0, 2.0)
            return np.hstack([code, loc, bvc]).astype(np.float32)
        v = self.goal_vector(xy, target_xy, rng, noise=noise)
        d = np.hypot(v[:, 0], v[:, 1])
        u = np.where(d[:, None] > 1e-9, v / np.where(d > 1e-9, d, 1.0)[:, None], 0.0)
        length = np.minimum(d / self.config.goal_scale, 1.0)
        return np.hstack([u, length[:, None], bvc]).astype(np.float32)

    def bvc_rates(self, xy: np.ndarray) -> np.ndarray:
        """``(n, n_bvc)`` BVC rates at positions ``xy`` (a table look-up of
        :class:`~snap_behav.cognition.bvc.BVCField`)."""
        return self.bvc_field.rates(np.atleast_2d(xy))

    def near_obstacle(self, xy: np.ndarray) -> np.ndarray:
        """3.1: "close to obstacles (computed using BVC input)": nearest ray hit < threshold."""
        return self.bvc_field.nearest_boundary(np.atleast_2d(xy)) < self.config.obstacle_distance

    def observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(low, high)`` float32 bounds of the observation (the gymnasium ``Box`` of
        :attr:`EnvConfig.observation`'s kind).
        """
        if self.config.observation == "paper":
            g_lo = np.concatenate([-np.ones(self.gc.n_cells), -2 * np.ones(2)])
            g_hi = np.concatenate([np.ones(self.gc.n_cells), 2 * np.ones(2)])
        else:
            g_lo, g_hi = np.array([-1.0, -1.0, 0.0]), np.ones(3)
        lo = np.concatenate([g_lo, np.zeros(self.bvc.n_cells)]).astype(np.float32)
        hi = np.concatenate([g_hi, 5 * np.ones(self.bvc.n_cells)]).astype(np.float32)
        return lo, hi

    # --- sampling ----------------------------------------------------------------------------
    def random_free_points(self, rng: np.random.Generator, states: np.ndarray) -> np.ndarray:
        """A random point of the body area inside each given 1 m cell (its centre as fallback)."""
        states = np.asarray(states, dtype=np.int64)
        centre = self.grid.xy_of_state(states)
        half = self.grid.cell_size / 2
        out = centre.copy()
        todo = np.ones(len(states), dtype=bool)
        for _ in range(8):
            if not todo.any():
                break
            cand = centre + rng.uniform(-half, half, (len(states), 2))
            ok = todo & self.inside(cand)
            out[ok] = cand[ok]
            todo &= ~ok
        return out


def within_range(xy: np.ndarray, target_xy: np.ndarray, reach: float) -> np.ndarray:
    """Targets farther than ``reach`` m brought to ``reach`` m along the straight line.

    The grid-cell read-out (Eq. 7) is unambiguous only within the large modules' range: a
    target 45 m west decoded as 1 m *east* (issue 13, dev gen:corridors:2001 D2, where a
    bridged 50 m graph edge sent agents into a dead end), and the controller only ever saw
    targets within ``goal_scale`` (= tau, 16 m) in training, where the length input saturates.
    The grid cells are therefore given the point ``reach`` m along the line to a farther
    target: same direction, same saturated length, no aliasing.

    Parameters
    ----------
    xy
        ``(n, 2)`` positions (m).
    target_xy
        ``(n, 2)`` targets (m).
    reach
        The largest distance kept (m).

    Returns
    -------
    numpy.ndarray
        ``(n, 2)`` targets (``target_xy`` itself when none is farther).

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.world import within_range
    >>> within_range(np.zeros((1, 2)), np.array([[30.0, 40.0]]), 10.0).tolist()
    [[6.0, 8.0]]
    """
    v = target_xy - xy
    d = np.hypot(v[..., 0], v[..., 1])
    far = d > reach
    if not far.any():
        return target_xy
    out = np.array(target_xy, dtype=float)
    out[far] = xy[far] + v[far] * (reach / d[far])[:, None]
    return out


def symmetry(obs: np.ndarray, action: np.ndarray | None, quarter_turns: int, mirror: bool,
             n_directions: int = 12) -> tuple[np.ndarray, np.ndarray | None]:
    """A portable observation (and direction action) as seen in the plan turned by
    ``quarter_turns`` x 90 degrees counter-clockwise, after mirroring x -> -x if ``mirror``.

    Exact for the BVC population (directions evenly spaced from east, a multiple of 4 of them;
    rays every 5 degrees): the turned plan's BVC activity is this one's with each distance
    band's directions rolled by a quarter (mirrored: direction ``i`` -> ``n/2 - i``). Used to
    augment the controller's imitation data with the plan symmetries it must respect.

    Parameters
    ----------
    obs
        ``(n, 3 + n_bvc)`` portable observations.
    action
        ``(n, 2)`` direction actions (or None).

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.world import symmetry
    >>> obs = np.zeros((1, 87))
    >>> obs[0, :3] = [1.0, 0.0, 0.5]  # goal straight east
    >>> turned, action = symmetry(obs, np.array([[1.0, 0.0]]), 1, False)
    >>> turned[0, :3].round(6).tolist(), action.round(6).tolist()
    ([0.0, 1.0, 0.5], [[0.0, 1.0]])
    """
    if n_directions % 4:
        raise ValueError("symmetry needs a multiple of 4 BVC directions")
    obs = np.array(obs, copy=True)
    act = None if action is None else np.array(action, copy=True)
    b = obs[:, 3:].reshape(len(obs), -1, n_directions)
    if mirror:
        obs[:, 0] = -obs[:, 0]
        b = b[:, :, (n_directions // 2 - np.arange(n_directions)) % n_directions]
        if act is not None:
            act[:, 0] = -act[:, 0]
    q = quarter_turns % 4
    if q:
        ang = q * math.pi / 2
        c, s_ = round(math.cos(ang)), round(math.sin(ang))
        ux, uy = obs[:, 0].copy(), obs[:, 1].copy()
        obs[:, 0], obs[:, 1] = c * ux - s_ * uy, s_ * ux + c * uy
        b = np.roll(b, q * n_directions // 4, axis=2)
        if act is not None:
            ax, ay = act[:, 0].copy(), act[:, 1].copy()
            act[:, 0], act[:, 1] = c * ax - s_ * ay, s_ * ax + c * ay
    obs[:, 3:] = b.reshape(len(obs), -1)
    return obs, act


def observe_batch(worlds: list[NavWorld], which: np.ndarray, xy: np.ndarray,
                  target_xy: np.ndarray, rng: np.random.Generator | None) -> np.ndarray:
    """:meth:`NavWorld.observe` of agents spread over several worlds in one call.

    Agent ``i`` is in ``worlds[which[i]]``: the BVC look-up runs per world, the rest (the
    grid-cell read-out, which does not depend on the plan) once for all. Training only (one
    generator for the whole batch's rate noise).

    Parameters
    ----------
    worlds
        Worlds of one configuration.
    which
        ``(n,)`` each agent's world index.
    xy, target_xy
        ``(n, 2)`` positions and targets (m).
    rng
        The batch's generator for the rate noise (None: noise-free).

    Returns
    -------
    numpy.ndarray
        ``(n, obs_dim)`` observations.

    Raises
    ------
    ValueError
        Worlds of different configurations.
    """
    which = np.asarray(which)
    w0 = worlds[0]
    if any(w.config != w0.config or w.gc.config != w0.gc.config for w in worlds):
        raise ValueError("observe_batch: every world needs the same configuration")
    bvc = np.empty((len(xy), w0.bvc.n_cells))
    for k in np.unique(which):
        sel = which == k
        bvc[sel] = worlds[int(k)].bvc_field.rates(xy[sel])
    return w0.observe(xy, target_xy, rng, bvc=bvc)


#: Cache kind of the collision rasters (:mod:`snap_behav.cache`).
COLLISION_KIND = "nav-collision"
#: Bump when what a stored collision raster means changes.
COLLISION_FORMAT = 1


def _collision_raster(layout: Layout, shrunk, grid: GridMap, config: EnvConfig,
                      cache: bool) -> GridMap:
    """The body-area raster (:func:`_raster`), from the disk cache where it is there.

    Stored as packed bits; keyed by the free area's exact geometry (WKB), the agent radius,
    the raster resolution, the 1 m grid's frame, :data:`COLLISION_FORMAT`, the shapely and
    GEOS versions (the shrinking buffer and the point test are theirs) and the SHA-256 of
    this function's and :func:`_raster`'s source.
    """
    from snap_behav import cache as disk

    res = config.collision_resolution
    if not cache or disk.cache_dir() is None:
        return _raster(shrunk, grid, res)
    key = disk.content_key(COLLISION_KIND, shapely.to_wkb(layout.free_area), float(
        config.agent_radius), float(res), list(grid.shape), float(grid.cell_size),
        [float(v) for v in grid.origin], COLLISION_FORMAT, shapely.__version__,
        shapely.geos_version_string, _code_hash())
    rows, cols = grid.shape
    shape = (int(round(rows * grid.cell_size / res)), int(round(cols * grid.cell_size / res)))
    free = disk.load_mask(COLLISION_KIND, key, shape)
    if free is not None:
        return GridMap(free, res, grid.origin)
    out = _raster(shrunk, grid, res)
    disk.save_mask(COLLISION_KIND, key, out.free)
    return out


#: Raster rows whose cell centres :func:`_raster` tests at once (bounds its coordinate arrays:
#: the whole raster's were ~1.2 GB at 160,000 m2 and 0.05 m; issue 18).
RASTER_ROWS = 256


def _raster(area, grid: GridMap, res: float) -> GridMap:
    rows, cols = grid.shape
    nr = int(round(rows * grid.cell_size / res))
    nc = int(round(cols * grid.cell_size / res))
    xs = grid.origin[0] + (np.arange(nc) + 0.5) * res
    ys = grid.origin[1] + (np.arange(nr) + 0.5) * res
    free = np.empty((nr, nc), dtype=bool)
    for r in range(0, nr, RASTER_ROWS):  # a point's test does not depend on the others
        gx, gy = np.meshgrid(xs, ys[r:r + RASTER_ROWS])
        free[r:r + RASTER_ROWS] = shapely.contains_xy(area, gx, gy)
    return GridMap(free, res, grid.origin)


_CODE = (_collision_raster, _raster)  # the functions as defined (not as patched in a test)


def _code_hash() -> str:
    """SHA-256 of the source of the collision raster's code (part of its cache key)."""
    import hashlib
    import inspect

    return hashlib.sha256("".join(inspect.getsource(f) for f in _CODE).encode()).hexdigest()
