"""The optimal SR/ARR agent of the behavioural study (paper 5): n agents x every task.

Each agent's knowledge is the cognitive map of the TRAINING layout (``venue.layout``: shortcut door
closed, detour door open): the SR of the random walk on its whole free grid, the optimal ARR from
its geodesic distances, SR-entropy subgoals and the graph
(:func:`~snap_behav.cognition.cogmap.build_cognitive_map`). On each task it walks the task's
test-time layout (:meth:`Task.test_layout`), sensing it only through its BVCs.

Where agents differ (our reading of "100 episodes per task", paper 5):

- **policy sampling**: every heading is drawn from the controller's Gaussian with the agent's own
  generator, seeded by ``(seed, agent, crc32(task id))``;
- **subgoal discovery**: agent ``i`` uses the map built with K-means++ seed
  ``seed * 1000 + i % n_maps`` (``n_maps`` distinct maps per layout, default 5: building one
  per agent would dominate the run time, see docs/architecture.md).
"""

from __future__ import annotations

import logging
import zlib
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.agent.batch import run_agents_batched
from snap_behav.agent.navigator import max_steps_for, run_agents
from snap_behav.agent.planner import AdaptivePlanner, PlannerConfig
from snap_behav.agent.policy import Controller, default_controller
from snap_behav.agent.world import EnvConfig, NavWorld
from snap_behav.catalog import Venue
from snap_behav.cognition.cogmap import CognitiveMap, CognitiveMapConfig
from snap_behav.cognition.subgoals import subgoal_count
from snap_behav.errors import ConfigError, InputError
from snap_behav.layouts.tasks import Task
from snap_behav.lru import LRUDict

__all__ = ["SimConfig", "simulate_agents", "agent_maps", "make_planners", "prepare", "starts_like",
           "LikeStarts", "START_SNAP_M",
           "subgoal_count", "clear_caches", "failing_tasks", "REACHED_WARNING"]

#: Below this share of agents reaching the goal, a task is named in a warning (issue 13).
REACHED_WARNING = 0.95

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimConfig:
    """Settings of the simulated study.

    Attributes
    ----------
    study
        ``study`` column of the tables.
    source
        ``source`` column (``agent``).
    n_maps
        Distinct subgoal-discovery seeds per layout (agent ``i`` uses ``i % n_maps``).
    cogmap
        The agents' cognitive maps (:class:`~snap_behav.cognition.cogmap.CognitiveMapConfig`):
        ``k = "auto"`` by the plan's size (:func:`subgoal_count`: 32 on DeepMind), the SR
        discount ``gamma`` 0.95 and the graph's edge threshold ``tau`` = 16 m
        (docs/architecture.md: 12 leaves DeepMind's start and goal unconnected for most seeds
        at k = 16). Its ``seed`` must stay 0: map ``j`` of a run with seed ``s`` is clustered
        with K-means++ seed ``s * 1000 + j``.
    planner, env
        :class:`PlannerConfig`, :class:`EnvConfig`; the agent's BVC rays are cast on a 0.25 m
        raster (``bvc_resolution``, the BVC lattice's spacing) instead of the plan's 1 m grid:
        +4.7 points on the dev suite (docs/architecture.md, "Session 8"); training keeps
        :class:`EnvConfig`'s 1 m, what the shipped controller was trained with.
    deterministic
        Take the policy's mean heading (no sampling).

    Raises
    ------
    ConfigError
        ``n_maps`` below 1 or a ``cogmap.seed`` other than 0 (the cognitive map's own values
        are checked by :class:`~snap_behav.cognition.cogmap.CognitiveMapConfig`).

    Examples
    --------
    >>> from dataclasses import replace
    >>> from snap_behav.agent.simulate import SimConfig
    >>> cfg = SimConfig(n_maps=2)
    >>> cfg.cogmap.k, cfg.cogmap.tau
    ('auto', 16.0)
    >>> replace(cfg, cogmap=replace(cfg.cogmap, k=16)).cogmap.k
    16
    """

    study: str = "snap-agent"
    source: str = "agent"
    n_maps: int = 5
    cogmap: CognitiveMapConfig = CognitiveMapConfig(k="auto", tau=16.0)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    env: EnvConfig = field(default_factory=lambda: EnvConfig(bvc_resolution=0.25))
    deterministic: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.n_maps, bool) or not isinstance(self.n_maps, int) or self.n_maps < 1:
            raise ConfigError(f"expected a whole number of maps >= 1, got {self.n_maps!r}",
                              field="n_maps")
        if self.cogmap.seed != 0:
            raise ConfigError(f"must be 0 (map j of a run with seed s uses K-means++ seed "
                              f"s * 1000 + j), got {self.cogmap.seed!r}", field="cogmap.seed")

    def settings(self) -> dict[str, Any]:
        """The settings a run records (``manifest.json``, the report's Methods table).

        The map's ``k`` (``None`` for ``"auto"``), ``tau`` and ``gamma`` are recorded flat, where
        they stood before the map's settings moved into ``cogmap``, so the record of an agent is
        the same as before that move; the map's other fields (``lam``, ``method``, ...) are
        recorded under ``cogmap`` only where they differ from the default agent's.

        Returns
        -------
        dict
            The fields in declaration order, ``cogmap`` replaced as above; nested configs as
            dicts (:func:`dataclasses.asdict`).

        Examples
        --------
        >>> from dataclasses import replace
        >>> from snap_behav.agent.simulate import SimConfig
        >>> s = SimConfig().settings()
        >>> s["k"], s["tau"], s["gamma"], "cogmap" in s
        (None, 16.0, 0.95, False)
        >>> cfg = SimConfig()
        >>> replace(cfg, cogmap=replace(cfg.cogmap, method="sr-options")).settings()["cogmap"]
        {'method': 'sr-options'}
        """
        cm = self.cogmap
        default = asdict(SimConfig.__dataclass_fields__["cogmap"].default)
        other = {k: v for k, v in asdict(cm).items()
                 if k not in ("k", "tau", "gamma") and v != default[k]}
        out: dict[str, Any] = {}
        for f in fields(self):
            if f.name == "cogmap":
                out.update(k=None if cm.k == "auto" else cm.k, tau=cm.tau, gamma=cm.gamma)
                if other:
                    out["cogmap"] = other
            else:
                v = getattr(self, f.name)
                out[f.name] = asdict(v) if is_dataclass(v) else v
        return out


#: In-process cache of cognitive maps, least recently used dropped first (issue 16: a worker
#: running units of many plans keeps the maps of the last few plans only, ~13 plans at
#: n_maps = 5). The worlds (a plan's training world and one per changed-door task layout) are
#: kept with the plan's rasters (:mod:`snap_behav.rasters`).
MAX_MAPS = 64
_MAPS: LRUDict = LRUDict(MAX_MAPS)


def agent_maps(venue: Venue, config: SimConfig, seed: int) -> list[CognitiveMap]:
    """The ``n_maps`` cognitive maps of the TRAINING layout (cached in-process and on disk:
    :func:`~snap_behav.cognition.cogmap.build_cognitive_maps`).

    Map ``j`` is built with ``config.cogmap`` (``k = "auto"`` resolved for the plan) and
    K-means++ seed ``seed * 1000 + j``.

    Parameters
    ----------
    venue
        The plan (its training layout's grid).
    config
        :class:`SimConfig` (``n_maps``, ``cogmap``).
    seed
        The run's seed.

    Returns
    -------
    list of CognitiveMap
        ``n_maps`` maps; agent ``i`` knows map ``i % n_maps``.

    Examples
    --------
    >>> from snap_behav.agent.simulate import SimConfig, agent_maps
    >>> from snap_behav.catalog import load_venue
    >>> maps = agent_maps(load_venue("deepmind"), SimConfig(n_maps=2), seed=0)
    >>> len(maps), maps[0].config.k, maps[1].config.seed
    (2, 32, 1)
    """
    from snap_behav.cognition.cogmap import build_cognitive_maps

    grid = venue.grid()  # training layout
    grid.adjacency  # noqa: B018 - build the cached graph once, before the threads share it
    base = config.cogmap.for_grid(grid.n_free)
    keys = {}
    for j in range(config.n_maps):
        s = seed * 1000 + j
        keys[s] = (venue.name, _door_key(venue.layout), _geometry_key(venue.layout), base, s)
    got = {s: _MAPS[key] for s, key in keys.items() if key in _MAPS}
    todo = [s for s in keys if s not in got]
    # SR, entropies and embedding once, the seeds clustered in parallel on one BLAS thread each
    # (same seed, same subgoals whatever the core count), every map from / to the disk cache
    if todo:
        for s, cmap in zip(todo, build_cognitive_maps(grid, base, todo), strict=True):
            _MAPS[keys[s]] = got[s] = cmap
    return [got[s] for s in keys]


def clear_caches() -> None:
    """Forget the in-process cognitive maps, worlds and rasters (a sweep over many plans).

    Examples
    --------
    >>> from snap_behav.agent.simulate import clear_caches
    >>> clear_caches()
    """
    from snap_behav import rasters

    _MAPS.clear()
    rasters.clear()


def failing_tasks(trials: pd.DataFrame, threshold: float = REACHED_WARNING) -> pd.DataFrame:
    """Tasks on which fewer than ``threshold`` of the agents reached the goal.

    Parameters
    ----------
    trials
        A trials table (:func:`simulate_agents`' second table).
    threshold
        The share below which a task fails.

    Returns
    -------
    pandas.DataFrame
        One row per (layout, source, task): ``reached`` (share), ``n`` (agents), sorted by
        layout, source and task; empty when every task is above the threshold.

    Examples
    --------
    >>> import pandas as pd
    >>> from snap_behav.agent.simulate import failing_tasks
    >>> trials = pd.DataFrame({"layout": "deepmind", "source": "agent", "task": ["T1", "T1", "T2"],
    ...                        "reached_goal": [True, False, True]})
    >>> failing_tasks(trials)[["task", "reached", "n"]].to_dict("records")
    [{'task': 'T1', 'reached': 0.5, 'n': 2}]
    """
    if trials.empty:
        return pd.DataFrame(columns=["layout", "source", "task", "reached", "n"])
    g = trials.groupby(["layout", "source", "task"], sort=True)["reached_goal"]
    df = pd.DataFrame({"reached": g.mean(), "n": g.size()}).reset_index()
    return df[df["reached"] < threshold].reset_index(drop=True)


def failure_warning(trials: pd.DataFrame, threshold: float = REACHED_WARNING) -> str | None:
    """One line naming every task where fewer than ``threshold`` of the agents reached the goal.

    Parameters
    ----------
    trials
        A trials table.
    threshold
        As in :func:`failing_tasks`.

    Returns
    -------
    str or None
        The warning, or None when no task fails.
    """
    bad = failing_tasks(trials, threshold)
    if bad.empty:
        return None
    items = ", ".join(f"{r.layout} {r.task} {100 * r.reached:.0f}% of {r.n}"
                      for r in bad.itertuples(index=False))
    return (f"warning: agents reached the goal in fewer than {100 * threshold:.0f}% of trials "
            f"on {len(bad)} task(s): {items}; the rest timed out (see the trials table's "
            "reached_goal / timed_out)")


def _door_key(layout) -> tuple:
    return tuple(sorted((d.name, d.is_open) for d in layout.doors))


def _geometry_key(layout) -> str:
    """A fingerprint of the plan's free area (a moved copy of a plan under the same name must
    not share another plan's world)."""
    import hashlib

    import shapely

    return hashlib.sha256(shapely.to_wkb(layout.free_area)).hexdigest()[:16]


def _world(layout, env: EnvConfig, base: NavWorld | None = None) -> NavWorld:
    """The world of ``layout`` (a venue's training or test-time layout), kept with the plan's
    rasters (:func:`snap_behav.rasters.derived`: one per door state and environment)."""
    from snap_behav.rasters import derived

    return derived(layout, ("world", env), lambda: NavWorld(layout, env, base=base))


def make_planners(maps: list[CognitiveMap], task: Task, n: int, config: SimConfig
                  ) -> list[AdaptivePlanner]:
    """One planner per agent; agent ``i`` knows map ``i % len(maps)`` (training layout).

    Parameters
    ----------
    maps
        The cognitive maps (:func:`agent_maps`).
    task
        The task (its goal).
    n
        Agents.
    config
        :class:`SimConfig` (planner settings, step length).

    Returns
    -------
    list of AdaptivePlanner
        ``n`` planners.

    Examples
    --------
    >>> from snap_behav.agent.simulate import SimConfig, agent_maps, make_planners
    >>> from snap_behav.catalog import load_venue
    >>> venue = load_venue("deepmind")
    >>> cfg = SimConfig(n_maps=2)
    >>> planners = make_planners(agent_maps(venue, cfg, 0), venue.tasks[0], 3, cfg)
    >>> len(planners), planners[0].cmap is planners[2].cmap
    (3, True)
    """
    return [AdaptivePlanner(maps[i % len(maps)], task.goal, config.planner,
                            config.env.step_length) for i in range(n)]


def prepare(venues: list[Venue] | tuple[Venue, ...], config: SimConfig | None = None,
            seed: int = 0, controller: Controller | None = None) -> None:
    """Build, or read from the disk cache, what :func:`simulate_agents` needs before its
    rollouts for every task of each venue: the cognitive maps (:func:`agent_maps`) and the
    worlds (the training layout's and one per task's test-time layout), kept in this process.

    The worlds of all venues build in one thread beside the maps (shapely geometry in one
    thread only; the maps are numpy and scikit-learn, their seeds clustered in threads of
    their own). A process that forks workers after this call gives them all of it (issue 18:
    ``bench_simulate.py --processes --workers 2``). The same maps and worlds as
    :func:`simulate_agents` builds for itself: the trajectories do not change.

    Parameters
    ----------
    venues
        The plans.
    config, seed, controller
        As in :func:`simulate_agents` (the controller decides the worlds' observation).

    Examples
    --------
    >>> from snap_behav.agent.simulate import SimConfig, prepare
    >>> from snap_behav.catalog import load_venue
    >>> prepare([load_venue("fourroom")], SimConfig(n_maps=2))
    """
    from threadpoolctl import threadpool_limits

    config = config or SimConfig()
    env = (controller or default_controller()).env_config(config.env)
    with threadpool_limits(1):  # as simulate_agents builds them
        _prepare([(v, list(v.tasks)) for v in venues], config, seed, env)


def _prepare(work: list[tuple[Venue, list[Task]]], config: SimConfig, seed: int,
             env: EnvConfig) -> list[list[CognitiveMap]]:
    """:func:`prepare` of (venue, tasks) pairs; the maps of each venue."""

    def build_worlds() -> None:
        # the test-time worlds (BVC tables, collision rasters), each reusing the training
        # layout's BVC table away from its changed doors
        for venue, tasks in work:
            base = _world(venue.layout, env)
            for task in tasks:
                _world(task.test_layout(venue.layout), env, base)

    # the training grids first: shapely geometries are not safe to use from two threads at
    # once (rasterising one layout in both crashed GEOS), and from here on only the worlds'
    # thread touches geometry (the maps are numpy and scikit-learn)
    for venue, _ in work:
        venue.grid()
    with ThreadPoolExecutor(1) as ex:
        worlds = ex.submit(build_worlds)
        maps = [agent_maps(venue, config, seed) for venue, _ in work]
        worlds.result()
    return maps


def _task_seed(task_id: str) -> int:
    return zlib.crc32(task_id.encode())


def simulate_agents(venue: Venue, tasks: list[Task] | tuple[Task, ...] | None = None,
                    n: int = 100, seed: int = 0, config: SimConfig | None = None,
                    controller: Controller | None = None,
                    starts: dict[str, list[tuple[float, float, str, int]]] | None = None,
                    progress: bool = False, batched: bool = True
                    ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run ``n`` agent instances on every task once; the trajectories and trials tables.

    Parameters
    ----------
    venue
        Layout (training) and tasks.
    tasks
        Tasks to run (default all of the venue's).
    n
        Agent instances; ``subject`` = ``agent000`` ...
    seed
        Fixes every trajectory (same seed -> identical tables).
    config
        :class:`SimConfig`.
    controller
        PPO actor (default: the shipped one).
    starts
        Per task id, a list of ``(x, y, like_subject, like_trial)``: agent ``i`` starts at
        entry ``i % len`` (``simulate --like``: the human trials' starts).
    batched
        Step the agents' planners together and draw their noise ahead
        (:func:`~snap_behav.agent.batch.run_agents_batched`); False: one planner step per
        agent per step (:func:`~snap_behav.agent.navigator.run_agents`). The tables are the
        same bytes either way (issue 18).

    Returns
    -------
    samples, trials
        DESIGN.md trajectories table (``source = "agent"``, ``synthetic = False``) and its trials
        table (reached_goal, timed_out, seed, steps, duration, policy_step_share, mode_switches,
        edges_removed, revaluations (times the agent blocked states it sensed changed, the
        planner's ``revaluation``), replans, time_to_first_replan, time_to_first_edge_removal,
        vector_share, subgoal_seed, path_length).

    Examples
    --------
    >>> from snap_behav.agent.simulate import SimConfig, simulate_agents
    >>> from snap_behav.catalog import load_venue
    >>> venue = load_venue("deepmind")
    >>> samples, trials = simulate_agents(venue, venue.select("T1"), n=2, seed=0,
    ...                                   config=SimConfig(n_maps=2))
    >>> sorted(trials["subject"]), bool(trials["reached_goal"].all())
    (['agent000', 'agent001'], True)
    """
    from threadpoolctl import threadpool_limits

    # small matrices: BLAS threads only contend (a batched forward took 18 ms instead of 0.1 ms
    # with two threads on a busy two-core box)
    with threadpool_limits(1):
        return _simulate(venue, tasks, n, seed, config, controller, starts, progress, batched)


def _simulate(venue, tasks, n, seed, config, controller, starts, progress, batched=True):
    config = config or SimConfig()
    controller = controller or default_controller()
    tasks = list(tasks if tasks is not None else venue.tasks)
    if n < 1:
        raise InputError(f"expected n >= 1 agents, got {n}", field="n")
    # the controller owns its observation kind: the worlds observe what it was trained on
    env = controller.env_config(config.env)
    maps = _prepare([(venue, tasks)], config, seed, env)[0]
    cols: dict[str, list] = {k: [] for k in _SAMPLE_COLUMNS}
    trial_rows = []
    it = tasks
    if progress:
        from tqdm import tqdm

        it = tqdm(tasks, desc=f"simulate {venue.name}", unit="task", disable=None)  # off if no TTY
    for task in it:
        world = _world(task.test_layout(venue.layout), env)
        ts = _task_seed(task.id)
        like = (starts or {}).get(task.id)
        st = np.empty((n, 2))
        like_cols = []
        for i in range(n):
            if like:
                x, y, subj, trial = like[i % len(like)]
                st[i] = (x, y)
                like_cols.append((subj, trial))
            else:
                st[i] = task.start
        planners = make_planners(maps, task, n, config)
        rngs = [np.random.default_rng([seed, i, ts]) for i in range(n)]
        rollout = run_agents_batched if batched else run_agents
        roll = rollout(world, planners, st, task.goal, task.goal_radius,
                       max_steps_for(task.time_limit, env.dt), controller, rngs,
                       config.deterministic, training=_world(venue.layout, env))
        for i in range(n):
            m = int(roll.n_steps[i])
            xy = roll.xy[: m + 1, i]
            head = np.append(roll.heading[:m, i], np.nan)
            modes = np.where(roll.mode[:m, i] == 0, "vector", "topological").tolist() + ["end"]
            subject = f"agent{i:03d}"
            for key, value in (("task", task.id), ("subject", subject)):
                cols[key].append(np.full(m + 1, value, dtype=object))
            cols["t"].append(np.arange(m + 1) * env.dt)
            cols["x"].append(xy[:, 0])
            cols["y"].append(xy[:, 1])
            cols["heading"].append(head)
            cols["event"].append(np.array(modes, dtype=object))
            pl = roll.planners[i]
            row = {"study": config.study, "layout": venue.name, "task": task.id,
                   "source": config.source, "subject": subject, "trial": 0, "synthetic": False,
                   "reached_goal": bool(roll.reached[i]), "timed_out": not bool(roll.reached[i]),
                   "seed": int(seed), "steps": m, "duration": m * env.dt,
                   "policy_step_share": float(roll.policy_steps[i]) / max(m, 1),
                   "mode_switches": pl.mode_switches, "edges_removed": pl.edges_removed,
                   "revaluations": pl.revaluations,
                   "replans": pl.replans,
                   "time_to_first_replan": (np.nan if pl.first_replan_step is None
                                            else pl.first_replan_step * env.dt),
                   "time_to_first_edge_removal": (np.nan if pl.first_removal_step is None
                                                  else pl.first_removal_step * env.dt),
                   "vector_share": pl.vector_steps / max(m, 1),
                   "subgoal_seed": seed * 1000 + i % len(maps),
                   "path_length": float(np.hypot(*np.diff(xy, axis=0).T).sum())}
            if like:
                row["like_subject"], row["like_trial"] = like_cols[i]
            trial_rows.append(row)
    samples = _samples_table(cols, venue.name, config)
    trials = pd.DataFrame(trial_rows)
    return samples, trials


_SAMPLE_COLUMNS = ("task", "subject", "t", "x", "y", "heading", "event")


def _samples_table(cols: dict[str, list], layout: str, config: SimConfig) -> pd.DataFrame:
    """The trajectories table (DESIGN.md column order) from per-agent column pieces, in one go
    (one frame per agent and a concat took a third of a rollout's time)."""
    data = {k: np.concatenate(v) for k, v in cols.items()}
    n = len(data["t"])
    return pd.DataFrame({
        "study": np.full(n, config.study, dtype=object),
        "layout": np.full(n, layout, dtype=object), "task": data["task"],
        "source": np.full(n, config.source, dtype=object), "subject": data["subject"],
        "trial": np.zeros(n, dtype=np.int64), "t": data["t"], "x": data["x"], "y": data["y"],
        "synthetic": np.zeros(n, dtype=bool), "heading": data["heading"],
        "event": data["event"]})


#: Default ``snap_m`` of the comparisons (compare, reproduce, likeness): a human start off the
#: training grid moves to the nearest free cell centre within this distance (m). At 1 m cells a
#: sample the importer accepts (at most its 0.3 m wall tolerance inside a wall) lies within
#: sqrt(0.8^2 + 0.5^2) = 0.94 m of a free cell's centre.
START_SNAP_M = 1.0


@dataclass(frozen=True, eq=False)
class LikeStarts(Mapping):
    """What :func:`starts_like` found: per task id, the ``(x, y, like_subject, like_trial)``
    starts (read like a dict: ``starts[task_id]``), and every start it moved or left out.

    Attributes
    ----------
    starts
        Per task id, the agents' starts in trial order.
    snapped
        ``(task, subject, trial, x, y, to_x, to_y, distance_m)`` of every human start that lay
        off the free grid and was moved to the nearest free cell centre within ``snap_m``.
    skipped
        ``(task, subject, trial, x, y, distance_m)`` of every start farther than ``snap_m`` from
        any free cell (``skip_off_grid``): no agent starts there.
    snap_m
        The snapping distance used (m).
    """

    starts: dict[str, list[tuple[float, float, str, int]]]
    snapped: tuple[tuple[str, str, int, float, float, float, float, float], ...] = ()
    skipped: tuple[tuple[str, str, int, float, float, float], ...] = ()
    snap_m: float = 0.0

    def __getitem__(self, key: str) -> list[tuple[float, float, str, int]]:
        return self.starts[key]

    def __iter__(self):
        return iter(self.starts)

    def __len__(self) -> int:
        return len(self.starts)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, LikeStarts):
            return (self.starts, self.snapped, self.skipped, self.snap_m) == (
                other.starts, other.snapped, other.skipped, other.snap_m)
        return isinstance(other, Mapping) and dict(self.starts) == dict(other)

    __hash__ = None  # type: ignore[assignment]

    def per_task(self) -> dict[str, tuple[int, int, float]]:
        """``task -> (snapped, skipped, largest snap in m)`` for the tasks with either."""
        out: dict[str, list] = {}
        for task, *_, d in self.snapped:
            c = out.setdefault(task, [0, 0, 0.0])
            c[0] += 1
            c[2] = max(c[2], d)
        for task, *_ in self.skipped:
            out.setdefault(task, [0, 0, 0.0])[1] += 1
        return {k: (v[0], v[1], v[2]) for k, v in sorted(out.items())}

    def summary(self, layout: str = "") -> str:
        """One line for a log or a report ('' when nothing was moved or left out)."""
        if not self.snapped and not self.skipped:
            return ""
        where = f" of {layout}" if layout else ""
        parts = []
        if self.snapped:
            parts.append(f"{len(self.snapped)} moved to the nearest free cell (up to "
                         f"{max(s[-1] for s in self.snapped):.2f} m, within {self.snap_m:g} m)")
        if self.skipped:
            parts.append(f"{len(self.skipped)} skipped (more than {self.snap_m:g} m from any "
                         "free cell: no agent starts there)")
        return (f"human trial starts off the free training grid{where}: " + "; ".join(parts)
                + " [per task: " + ", ".join(f"{t} {a} moved / {b} skipped" for t, (a, b, _)
                                              in self.per_task().items()) + "]")


def starts_like(table: pd.DataFrame, venue: Venue, source: str = "<table>", *,
                snap_m: float = 0.0, skip_off_grid: bool = False) -> LikeStarts:
    """Per task, the first sample of every trial of ``venue``'s layout in a trajectories table:
    the agents' starts of the ``like`` mode (agent ``i`` of a task starts at entry ``i % len``).

    A first sample off the free grid of the TRAINING layout (in a wall cell, or outside the
    grid) is moved to the centre of the nearest free cell when that centre lies within
    ``snap_m`` metres; farther, it is skipped when ``skip_off_grid`` (no agent starts there),
    else refused. Nothing is dropped silently: every moved or skipped start is listed in the
    result (:attr:`LikeStarts.snapped`, :attr:`LikeStarts.skipped`) and counted in a warning.

    Parameters
    ----------
    table
        Trajectories table (rows of other layouts are ignored).
    venue
        The layout and its tasks.
    source
        Name of the table in messages.
    snap_m
        Largest move (m) of a start onto the free grid; 0 moves none.
    skip_off_grid
        Skip starts beyond ``snap_m`` instead of refusing them.

    Raises
    ------
    InputError
        No rows for the layout, a task the layout lacks, or (without ``skip_off_grid``) a start
        farther than ``snap_m`` from the free grid, naming the trial and the distance.

    Examples
    --------
    >>> import pandas as pd
    >>> from snap_behav.agent.simulate import starts_like
    >>> from snap_behav.catalog import load_venue
    >>> venue = load_venue("deepmind")
    >>> x, y = venue.task("T1").start
    >>> table = pd.DataFrame({"layout": "deepmind", "task": "T1", "subject": "p1", "trial": 0,
    ...                       "t": [0.0, 0.5], "x": [x, x], "y": [y, y]})
    >>> starts_like(table, venue)["T1"] == [(x, y, "p1", 0)]
    True
    """
    from snap_behav.io.checks import number

    snap_m = number(snap_m, source="starts_like", field="snap_m", minimum=0.0, maximum=1e6)
    rows = table[table["layout"] == venue.name]
    if rows.empty:
        raise InputError(f"has no rows for layout '{venue.name}' (layouts present: "
                         f"{sorted(table['layout'].unique())})", source=source, field="layout")
    known = {t.id for t in venue.tasks}
    first = rows.sort_values(["task", "subject", "trial", "t"], kind="mergesort").groupby(
        ["task", "subject", "trial"], sort=True).head(1)
    unknown = first[~first["task"].isin(known)]
    if len(unknown):
        rec = unknown.iloc[0]
        raise InputError(f"names task '{rec.task}', but layout '{venue.name}' has tasks "
                         f"{sorted(known)}", source=source, item=f"subject {rec.subject}",
                         field="task")
    grid = venue.grid()
    xy = first[["x", "y"]].to_numpy(dtype=float)
    off = grid.state_of_xy(xy) < 0
    to = xy.copy()
    dist = np.zeros(len(xy))
    if off.any():
        from scipy.spatial import cKDTree

        centres = grid.xy_of_state(np.arange(grid.n_free))
        dist[off], idx = cKDTree(centres).query(xy[off])
        to[off] = centres[idx]
    out: dict[str, list[tuple[float, float, str, int]]] = {}
    snapped, skipped = [], []
    for i, rec in enumerate(first.itertuples(index=False)):
        key = (str(rec.task), str(rec.subject), int(rec.trial))
        if off[i] and dist[i] > snap_m:
            if not skip_off_grid:
                raise InputError(
                    f"starts at ({rec.x:.2f}, {rec.y:.2f}), which is not on the free area of "
                    f"the training layout; the nearest free cell's centre is {dist[i]:.2f} m "
                    f"away (snap_m = {snap_m:g} m)", source=source,
                    item=f"subject {rec.subject} trial {rec.trial}", field="x, y")
            skipped.append((*key, float(rec.x), float(rec.y), float(dist[i])))
            continue
        if off[i]:
            snapped.append((*key, float(rec.x), float(rec.y), float(to[i, 0]),
                            float(to[i, 1]), float(dist[i])))
        out.setdefault(key[0], []).append((float(to[i, 0]), float(to[i, 1]), key[1], key[2]))
    result = LikeStarts(out, tuple(snapped), tuple(skipped), snap_m)
    line = result.summary(venue.name)
    if line:
        log.warning("%s: %s", source, line)
    return result
