"""The agent's cognitive map in one object: SR-derived subgoals, the ARR and the subgoal graph.

:func:`build_cognitive_map` is the agent's one entry point (paper 3.1-3.5). With no experience
given it builds the "optimal" map of the behavioural study (paper 5): SR of the random walk on the
whole free grid and the optimal ARR from geodesic distances. With a replay buffer's transitions
and an incremental :class:`~snap_behav.cognition.arr.ARR`, it builds the map an exploring agent
has at the end of an episode (Algorithm 1, lines 14-24).

:func:`build_cognitive_maps` builds the maps of several K-means++ seeds on one plan: the SR,
entropies and embedding once (:func:`~snap_behav.cognition.subgoals.sr_features`), the
clustering and the graph per seed, and keeps the result in the disk cache
(:mod:`snap_behav.cache`) so that a later run on the same plan builds nothing.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Literal

import numpy as np

from snap_behav.cognition.arr import ARR, ARR_LAMBDA, OptimalARR
from snap_behav.cognition.subgoals import (
    LargePlan,
    SRFeatures,
    Subgoals,
    cluster_subgoals,
    discover_subgoals,
    sr_features,
)
from snap_behav.cognition.topograph import Route, TopologicalGraph
from snap_behav.spatial.grid import GridMap

__all__ = ["CognitiveMap", "CognitiveMapConfig", "build_cognitive_map", "build_cognitive_maps",
           "grid_fingerprint"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CognitiveMapConfig:
    """Parameters of the cognitive map; defaults from the paper where it states them.

    Attributes
    ----------
    k
        Number of subgoals (3.4: 10 Four Room, 10 Ant Maze, 16 DeepMind). Default 16 (DeepMind,
        the behavioural-study layout); ``"auto"``: by the plan's size
        (:func:`~snap_behav.cognition.subgoals.subgoal_count`, resolved by :meth:`for_grid`
        when a map is built).
    gamma
        SR discount (Eq. 4). The paper does not state it; 0.95 (horizon ~20 steps).
    lam
        ARR lambda of Eq. 1, per metre (3.1.1: lambda = 0.1).
    tau
        Graph edge rule (3.5): a threshold in metres (the paper's rule; it does not state the
        value, :data:`~snap_behav.cognition.topograph.DEFAULT_TAU` = 16 m suits DeepMind),
        ``"auto"`` (default: relative neighbourhood graph in ARR distance, no parameter) or
        ``"los"`` (line of sight and a near-straight ARR route).
    method
        ``"sr-entropy"`` (3.4, the paper's) or ``"sr-options"`` (Ramesh et al. 2019).
    seed
        K-means++ seed.
    embedding_dim
        Cluster this many leading eigenvectors of M instead of the full SR rows (None: full rows
        for small grids, 32 for large ones).
    large
        The large-plan rule (windowed entropies, mini-batch K-means) for plans above
        ``large.states`` states (:class:`~snap_behav.cognition.subgoals.LargePlan`).

    Raises
    ------
    ConfigError
        A value outside its range (k below 1, gamma outside (0, 1), lam not positive, tau
        neither a positive distance nor a rule of
        :data:`~snap_behav.cognition.topograph.TAU_RULES`, an unknown method, ...), naming the
        field.

    Examples
    --------
    >>> from snap_behav.cognition.cogmap import CognitiveMapConfig
    >>> CognitiveMapConfig(k="auto", tau=16.0).for_grid(599).k
    32
    """

    k: int | Literal["auto"] = 16
    gamma: float = 0.95
    lam: float = ARR_LAMBDA
    tau: float | Literal["auto", "los"] = "auto"
    method: str = "sr-entropy"
    seed: int = 0
    embedding_dim: int | None = None
    large: LargePlan = LargePlan()

    def __post_init__(self) -> None:
        from snap_behav.cognition.subgoals import METHODS
        from snap_behav.cognition.topograph import TAU_RULES
        from snap_behav.errors import ConfigError

        def number(v: object) -> bool:
            return isinstance(v, int | float | np.integer | np.floating) and not isinstance(
                v, bool) and math.isfinite(float(v))

        if self.k != "auto" and not (number(self.k) and int(self.k) == self.k and self.k >= 1):
            raise ConfigError(f"expected a whole number of subgoals >= 1 or 'auto', got "
                              f"{self.k!r}", field="k")
        if not (number(self.gamma) and 0 < self.gamma < 1):
            raise ConfigError(f"expected an SR discount in (0, 1), got {self.gamma!r}",
                              field="gamma")
        if not (number(self.lam) and self.lam > 0):
            raise ConfigError(f"expected an ARR lambda > 0 (per metre), got {self.lam!r}",
                              field="lam")
        if not (self.tau in TAU_RULES or (number(self.tau) and self.tau > 0)):
            raise ConfigError(f"expected a positive distance in metres or one of {TAU_RULES}, "
                              f"got {self.tau!r}", field="tau")
        if self.method not in METHODS:
            raise ConfigError(f"expected one of {METHODS}, got {self.method!r}", field="method")
        if not (number(self.seed) and int(self.seed) == self.seed):
            raise ConfigError(f"expected a whole-number seed, got {self.seed!r}", field="seed")
        if self.embedding_dim is not None and not (
                number(self.embedding_dim) and int(self.embedding_dim) == self.embedding_dim
                and self.embedding_dim >= 1):
            raise ConfigError(f"expected None or a whole number >= 1, got "
                              f"{self.embedding_dim!r}", field="embedding_dim")

    def for_grid(self, n_free: int) -> CognitiveMapConfig:
        """This configuration with ``k = "auto"`` resolved for a grid of ``n_free`` free cells
        (:func:`~snap_behav.cognition.subgoals.subgoal_count`); itself when ``k`` is a number.
        """
        if self.k != "auto":
            return self
        from snap_behav.cognition.subgoals import subgoal_count

        return replace(self, k=subgoal_count(int(n_free)))


@dataclass(frozen=True, eq=False)
class CognitiveMap:
    """Subgoals, ARR and topological graph of one grid.

    Attributes
    ----------
    grid, config, subgoals, arr, graph
        As built by :func:`build_cognitive_map`.
    """

    grid: GridMap
    config: CognitiveMapConfig
    subgoals: Subgoals
    arr: ARR | OptimalARR
    graph: TopologicalGraph

    def plan(self, start_xy, goal_xy) -> Route:
        """Route from ``start_xy`` to ``goal_xy`` through the subgoal graph (3.5)."""
        return self.graph.plan(start_xy, goal_xy)

    def arr_value(self, xy: np.ndarray, target_xy) -> np.ndarray:
        """ARR ``D[s, target]`` for world points ``xy`` (``(m, 2)``) and one target point.

        ``phi(s) = D[s, target]`` is the potential of the Eq. 8 shaping term: the reward for a
        step is ``phi(s') - phi(s)`` (positive when getting closer). Points off the free grid get
        0.
        """
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        target = int(self.grid.state_of_xy(np.asarray(target_xy, dtype=float)[None, :])[0])
        if target < 0:
            raise ValueError(f"arr_value: target {list(target_xy)} is not on a free cell")
        s = self.grid.state_of_xy(xy)
        out = np.zeros(len(xy))
        ok = s >= 0
        if ok.any():
            out[ok] = np.asarray(self.arr.distance([target], s[ok])).ravel()
            out[ok] = np.exp(-self.arr.lam * out[ok])
        return out

    def arr_distance(self, a_xy, b_xy) -> float:
        """ARR distance (m) between two world points (``inf`` if never experienced)."""
        s = self.grid.state_of_xy(np.stack([np.asarray(a_xy, float), np.asarray(b_xy, float)]))
        if (s < 0).any():
            raise ValueError("arr_distance: both points must be on free cells")
        return float(np.asarray(self.arr.distance([s[0]], [s[1]])).ravel()[0])


def build_cognitive_map(grid: GridMap, config: CognitiveMapConfig | None = None, *,
                        transitions: np.ndarray | None = None, visited: np.ndarray | None = None,
                        arr: ARR | OptimalARR | None = None) -> CognitiveMap:
    """Build the cognitive map of ``grid`` (paper 3.1-3.5).

    Parameters
    ----------
    grid
        Occupancy grid (for the behavioural study: the *training* layout).
    config
        Parameters (defaults from the paper).
    transitions
        Replay-buffer transitions ``(m, 2)`` to build the SR from; None = full knowledge (the
        random walk on the whole free grid).
    visited
        States to cluster; default all states, or the states in ``transitions`` when given.
    arr
        The ARR to weigh edges with; None = the optimal ARR of ``grid``.

    Examples
    --------
    Full knowledge of the four-room grid (104 free cells), default parameters:

    >>> from snap_behav.catalog import load_venue
    >>> from snap_behav.cognition.cogmap import build_cognitive_map
    >>> venue = load_venue("fourroom")
    >>> cmap = build_cognitive_map(venue.grid())
    >>> cmap.config.k, len(cmap.subgoals.states)
    (16, 16)
    >>> route = cmap.plan(venue.task("T1").start, venue.task("T1").goal)
    >>> route.connected, route.nodes[0], route.nodes[-1]
    (True, 'start', 'goal')
    >>> round(cmap.arr_distance((1.5, 11.5), (11.5, 1.5)), 3)  # optimal ARR: 8 + 6 sqrt(2) m
    16.485
    """
    config = (config or CognitiveMapConfig()).for_grid(grid.n_free)
    if transitions is not None and visited is None:
        visited = np.unique(np.asarray(transitions, dtype=np.int64))
    subgoals = discover_subgoals(grid, config.k, method=config.method, gamma=config.gamma,
                                 seed=config.seed, visited=visited, transitions=transitions,
                                 embedding_dim=config.embedding_dim, large=config.large)
    arr = arr if arr is not None else OptimalARR(grid, lam=config.lam)
    graph = TopologicalGraph(grid, subgoals.states, arr, tau=config.tau)
    return CognitiveMap(grid=grid, config=config, subgoals=subgoals, arr=arr, graph=graph)


#: Disk-cache kinds (:mod:`snap_behav.cache`) of the seed-independent features and of one map.
FEATURES_KIND = "srfeatures"
MAP_KIND = "cogmap"


#: The modules whose code makes a map (cognition/ and spatial/): their source is in every key.
_MAP_CODE = ("cognition/arr.py", "cognition/banded.py", "cognition/cogmap.py", "cognition/sr.py",
             "cognition/subgoals.py", "cognition/topograph.py", "spatial/grid.py",
             "spatial/paths.py")


def code_key() -> str:
    """SHA-256 of the source of the modules that make a map (:data:`_MAP_CODE`): an edited
    SR, subgoal or graph module never reads a map the old code stored (the package version
    alone does not change between commits)."""
    from snap_behav import cache as disk

    return disk.source_key(*_MAP_CODE)


def grid_fingerprint(grid: GridMap) -> dict:
    """What a cache key needs of a grid: its cells, cell size and origin (not its name)."""
    return {"free": np.packbits(grid.free, axis=None), "shape": list(grid.shape),
            "cell_size": float(grid.cell_size), "origin": [float(v) for v in grid.origin]}


def _config_key(config: CognitiveMapConfig) -> dict:
    d = asdict(config)
    d["tau"] = config.tau if isinstance(config.tau, str) else float(config.tau)
    return d


def _features(grid: GridMap, config: CognitiveMapConfig, cache: bool) -> SRFeatures:
    """:func:`sr_features` of the full-knowledge map, from the disk cache where it is there
    (only the embedding routes are stored: the full-rows route's ``n x n`` rows are cheap to
    remake and costly to store)."""
    from snap_behav import cache as disk

    parts = (grid_fingerprint(grid), config.gamma, config.embedding_dim, asdict(config.large),
             code_key())
    key = disk.content_key(FEATURES_KIND, *parts) if cache else ""
    hit = disk.load(FEATURES_KIND, key) if cache else None
    if hit is not None:
        a, info = hit
        try:
            return SRFeatures(members=np.arange(grid.n_free), features=a["features"],
                              entropy=a["entropy"], entropy_bound=a["entropy_bound"],
                              route=str(info["route"]), large=bool(info["large"]))
        except KeyError as exc:
            log.warning("cache: entry %s lacks %s; rebuilding", key[:12], exc)
    feats = sr_features(grid, config.gamma, embedding_dim=config.embedding_dim,
                        large=config.large)
    if cache and feats.route != "rows":
        disk.save(FEATURES_KIND, key, {"features": feats.features, "entropy": feats.entropy,
                                       "entropy_bound": feats.entropy_bound},
                  {"route": feats.route, "large": feats.large, "n_states": grid.n_free})
    return feats


def _from_cache(grid: GridMap, config: CognitiveMapConfig, a: dict, arr: OptimalARR
                ) -> CognitiveMap:
    states = np.asarray(a["states"], dtype=np.int64)
    sub = Subgoals(states=states, xy=grid.xy_of_state(states), cells=grid.free_cells[states],
                   labels=np.asarray(a["labels"], dtype=np.int64),
                   entropy=np.asarray(a["entropy"], dtype=float), method=config.method,
                   entropy_bound=np.asarray(a["entropy_bound"], dtype=float))
    if len(sub.labels) != grid.n_free or (len(states) and states.max() >= grid.n_free):
        raise ValueError("arrays do not fit the grid")
    graph = TopologicalGraph(grid, states, arr, tau=config.tau, dist=a["dist"])
    return CognitiveMap(grid=grid, config=config, subgoals=sub, arr=arr, graph=graph)


def build_cognitive_maps(grid: GridMap, config: CognitiveMapConfig, seeds: Sequence[int], *,
                         cache: bool = True, threads: int | None = None) -> list[CognitiveMap]:
    """Full-knowledge cognitive maps of one plan for several K-means++ seeds (issue 18).

    The same maps as ``[build_cognitive_map(grid, replace(config, seed=s)) for s in seeds]``,
    but the seed-independent work (SR, entropies, embedding) is done once, the seeds are
    clustered in parallel (one BLAS thread each: the arithmetic, hence the subgoals, do not
    depend on the core count), the maps share one optimal ARR (one cache of distance fields),
    and every map is read from / written to the disk cache (:mod:`snap_behav.cache`), keyed by
    the grid's content, the configuration, the seed and the package version.

    Parameters
    ----------
    grid
        The plan (its whole free grid is known).
    config
        Map parameters; its ``seed`` is replaced by each of ``seeds``.
    seeds
        K-means++ seeds, one map each.
    cache
        Use the disk cache (also off when ``$SNAP_BEHAV_CACHE`` is ``off``).
    threads
        Seeds clustered at once (default ``min(2, cores)``).
    """
    from concurrent.futures import ThreadPoolExecutor

    from threadpoolctl import threadpool_limits

    from snap_behav import cache as disk

    seeds = [int(s) for s in seeds]
    config = config.for_grid(grid.n_free)
    configs = [replace(config, seed=s) for s in seeds]
    cache = cache and disk.cache_dir() is not None
    arr = OptimalARR(grid, lam=config.lam)
    fp = grid_fingerprint(grid) if cache else None
    keys = [disk.content_key(MAP_KIND, fp, _config_key(c), code_key()) if cache else ""
            for c in configs]
    out: list[CognitiveMap | None] = [None] * len(seeds)
    for i, (c, key) in enumerate(zip(configs, keys, strict=True)):
        hit = disk.load(MAP_KIND, key) if cache else None
        if hit is None:
            continue
        try:
            out[i] = _from_cache(grid, c, hit[0], arr)
        except (KeyError, ValueError) as exc:
            log.warning("cache: map entry %s unusable (%s); rebuilding", key[:12], exc)
    todo = [i for i, m in enumerate(out) if m is None]
    if not todo:
        return out  # type: ignore[return-value]
    workers = threads or max(1, min(2, os.cpu_count() or 1))
    with threadpool_limits(1):
        feats = _features(grid, config, cache)
        with ThreadPoolExecutor(workers) as ex:
            subs = list(ex.map(lambda i: cluster_subgoals(
                grid, feats, configs[i].k, method=configs[i].method, seed=configs[i].seed,
                large=configs[i].large), todo))
        for i, sub in zip(todo, subs, strict=True):
            graph = TopologicalGraph(grid, sub.states, arr, tau=configs[i].tau)
            out[i] = CognitiveMap(grid=grid, config=configs[i], subgoals=sub, arr=arr,
                                  graph=graph)
            if cache:
                bound = sub.entropy_bound if sub.entropy_bound is not None else \
                    np.zeros(grid.n_free)
                disk.save(MAP_KIND, keys[i], {
                    "states": sub.states, "labels": sub.labels.astype(np.int32),
                    "entropy": sub.entropy, "entropy_bound": bound,
                    "dist": graph.distances}, {"seed": seeds[i], "k": configs[i].k,
                                               "n_states": grid.n_free})
    return out  # type: ignore[return-value]
