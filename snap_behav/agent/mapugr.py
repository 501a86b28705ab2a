"""MAP-UGR baseline: planning on a landmark map of the replay buffer (paper 4.1, "Baseline 2";
Huang, Liu & Su 2019, "Mapping State Space using Landmarks for Universal Goal Reaching").

The method as read from the paper's text (written here, not taken from its code):

1. A goal-conditioned value ``V(s, g)`` is learned with HER (here: :mod:`.her`'s learner on
   :class:`~.goalenv.GoalNavEnv`). Under the sparse reward (-1 per step, 0 at the goal) the value
   is a discounted step count, so it gives a distance estimate ``d(s, g)``
   (:func:`~.goalenv.steps_from_value`, times the 0.5 m step). The estimate is trusted only
   locally: a UVFA is accurate for nearby pairs and unreliable for far ones.
2. Landmarks: a sample of states from the replay buffer (their achieved goals) is thinned by
   **farthest point sampling** in goal space to ``n_landmarks`` points, which spread over the
   visited space (better coverage, hence exploration, than uniform sampling).
3. The map: a directed graph on the landmarks whose edge ``i -> j`` weighs ``d(l_i, l_j)``; edges
   whose estimate exceeds a threshold ``tau`` are dropped (only local estimates are kept).
   All-pairs shortest paths on this graph.
4. Acting: the current state and the goal are joined to the graph through the value's estimates
   (again kept below ``tau``); the shortest path start -> landmarks -> goal is found and the
   HER policy is conditioned on its **first landmark** instead of the goal (re-planned every
   step; landmarks within the reach radius count as passed). When the goal itself is within
   ``tau`` by the estimate, or no path exists, the policy heads for the goal.
5. The planner guides the agent during training too (its data collection; epsilon-greedy on
   top), and the map is rebuilt from the growing buffer every ``rebuild_every`` steps.

The learner stores the *real* goal in its transitions; only the action choice sees the landmark,
so HER's relabelling and the value are those of :mod:`.her`. Same learner, same budget: MAP-UGR
differs from HER only by the map.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy.sparse import csgraph

from snap_behav.agent.goalenv import GoalNavEnv
from snap_behav.agent.her import (
    CurveCallback,
    HERConfig,
    greedy_action,
    make_learner,
    run_episodes,
    seeded,
    test_goals,
    value_distance,
)
from snap_behav.agent.incremental_checkpoint import CheckpointConfig

__all__ = ["MapUGRConfig", "farthest_point_sampling", "LandmarkGraph", "LandmarkPlanner",
           "buffer_goals", "train_mapugr", "planning_class"]

DistanceFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class MapUGRConfig:
    """Map parameters (Huang et al. 2019; values chosen for our plans in docs/architecture.md).

    Attributes
    ----------
    n_landmarks
        Landmarks kept by farthest point sampling.
    candidates
        Buffer states drawn (uniformly) before the farthest point sampling.
    edge_threshold
        tau (m): edges (and start / goal links) whose estimated length exceeds it are dropped.
    rebuild_every
        Training steps between map rebuilds.
    reach
        A landmark within this distance (m) of the agent counts as passed (None: the env's
        ``target_radius``).
    """

    n_landmarks: int = 64
    candidates: int = 2000
    edge_threshold: float = 6.0
    rebuild_every: int = 1000
    reach: float | None = None

    def __post_init__(self) -> None:
        if self.n_landmarks < 1:
            raise ValueError(f"MapUGRConfig.n_landmarks: expected >= 1, got {self.n_landmarks}")
        if not self.edge_threshold > 0:
            raise ValueError(f"MapUGRConfig.edge_threshold: expected > 0, got "
                             f"{self.edge_threshold!r}")


def farthest_point_sampling(points: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``k`` points chosen greedily, each the farthest (Euclidean) from those chosen
    so far; the first is random. Fewer points than ``k``: all of them.

    Parameters
    ----------
    points
        ``(n, d)`` points.
    k
        Points to choose.
    rng
        Draws the first point.

    Returns
    -------
    numpy.ndarray
        ``(min(k, n),)`` indices, in the order chosen.

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.mapugr import farthest_point_sampling
    >>> pts = np.array([[0.0, 0.0], [0.1, 0.0], [10.0, 0.0], [10.1, 0.0]])  # two clusters
    >>> idx = farthest_point_sampling(pts, 2, np.random.default_rng(1))
    >>> sorted((pts[idx, 0] > 5).tolist())  # one point of each
    [False, True]
    """
    points = np.asarray(points, float)
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    k = min(int(k), n)
    chosen = np.empty(k, dtype=np.int64)
    chosen[0] = rng.integers(n)
    d = np.linalg.norm(points - points[chosen[0]], axis=1)
    for i in range(1, k):
        chosen[i] = int(np.argmax(d))
        d = np.minimum(d, np.linalg.norm(points - points[chosen[i]], axis=1))
    return chosen


class LandmarkGraph:
    """Landmarks, thresholded estimated edges and their all-pairs shortest paths (steps 2-3).

    Parameters
    ----------
    landmarks
        ``(L, 2)`` landmark positions (m).
    distance
        ``f(a (n, 2), b (m, 2)) -> (n, m)`` estimated distances (m), e.g.
        :func:`~.her.value_distance`.
    threshold
        tau (m); ``inf`` keeps every edge.
    weights
        ``(L, L)`` edge estimates to use instead of ``distance`` (a map restored from a
        checkpoint keeps the estimates of the learner it was built with).
    """

    def __init__(self, landmarks: np.ndarray, distance: DistanceFn, threshold: float,
                 weights: np.ndarray | None = None) -> None:
        self.landmarks = np.atleast_2d(np.asarray(landmarks, float))
        self.distance = distance
        self.threshold = float(threshold)
        if weights is None:  # estimated now (``weights``: as estimated when it was built)
            w = np.asarray(distance(self.landmarks, self.landmarks), float).copy()
        else:
            w = np.array(weights, dtype=float)
        np.fill_diagonal(w, 0.0)
        w[w > self.threshold] = np.inf
        self.weights = w
        # csgraph treats 0 as "no edge": nudge kept zero-length edges off zero
        dense = np.where(np.isfinite(w), np.maximum(w, 1e-9), 0.0)
        np.fill_diagonal(dense, 0.0)
        self.dist, self._pred = csgraph.shortest_path(dense, method="D", directed=True,
                                                      return_predecessors=True)

    def __len__(self) -> int:
        return len(self.landmarks)

    def _links(self, d: np.ndarray) -> np.ndarray:
        d = np.asarray(d, float).copy()
        d[d > self.threshold] = np.inf
        return d

    def plan(self, xy: np.ndarray, goals: np.ndarray, reach: float
             ) -> tuple[np.ndarray, np.ndarray]:
        """Next waypoint of each agent (step 4).

        Returns
        -------
        first, cost
            ``(n,)`` index of the first landmark of the shortest start -> goal path, or ``-1``
            where the agent should head for the goal (goal within tau, or no path); ``(n,)``
            the path's estimated length (m; the direct estimate when ``-1``).
        """
        xy, goals = np.atleast_2d(xy), np.atleast_2d(goals)
        n, L = len(xy), len(self)
        to_lm = self._links(self.distance(xy, self.landmarks)) if n else np.zeros((0, L))
        passed = np.linalg.norm(xy[:, None, :] - self.landmarks[None], axis=-1) <= reach
        to_lm[passed] = np.inf
        from_lm = self._links(np.asarray(self.distance(self.landmarks, goals)).T)  # (n, L)
        direct = _paired(self.distance, xy, goals)
        # rest[i, j]: landmark j -> goal of agent i through the graph
        rest = np.min(self.dist[None, :, :] + from_lm[:, None, :], axis=2)
        total = to_lm + rest
        first = np.argmin(total, axis=1)
        best = total[np.arange(n), first]
        go_goal = (direct <= self.threshold) | ~np.isfinite(best)
        return np.where(go_goal, -1, first), np.where(go_goal, direct, best)

    def route(self, start: np.ndarray, goal: np.ndarray) -> np.ndarray | None:
        """The full shortest path ``start, landmarks..., goal`` as ``(k, 2)`` points (m), or None
        when start and goal are not connected (every edge kept below tau)."""
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        direct = float(self.distance(start[None], goal[None])[0, 0])
        to_lm = self._links(self.distance(start[None], self.landmarks)[0])
        from_lm = self._links(self.distance(self.landmarks, goal[None])[:, 0])
        via = to_lm[:, None] + self.dist + from_lm[None, :]
        i, j = np.unravel_index(int(np.argmin(via)), via.shape)
        best = via[i, j]
        if direct <= self.threshold:
            return np.stack([start, goal])
        if not np.isfinite(best):
            return None
        chain = [j]
        while chain[-1] != i:
            chain.append(int(self._pred[i, chain[-1]]))
        pts = self.landmarks[np.array(chain[::-1])]
        return np.vstack([start, pts, goal])


def _paired(distance: DistanceFn, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(n,)`` estimates ``d(a_i, b_i)``."""
    if len(a) <= 32:
        return np.diag(np.asarray(distance(a, b), float)).copy()
    return np.array([float(distance(a[i:i + 1], b[i:i + 1])[0, 0]) for i in range(len(a))])


def buffer_goals(model: Any) -> np.ndarray:
    """``(n, 2)`` achieved goals (goal-space units) stored in the learner's replay buffer.

    Parameters
    ----------
    model
        A HER learner (:func:`~.her.make_learner`).

    Returns
    -------
    numpy.ndarray
        The achieved goals of the stored transitions (empty ``(0, 2)`` before any).
    """
    rb = model.replay_buffer
    n = rb.buffer_size if rb.full else rb.pos
    return rb.next_observations["achieved_goal"][:n].reshape(-1, 2)


class LandmarkPlanner:
    """Builds the map from a learner's buffer and redirects its goal to the next landmark.

    Parameters
    ----------
    env
        The goal env (units, reach radius).
    config
        :class:`MapUGRConfig`.
    gamma
        The learner's discount (for the value -> steps conversion).
    """

    def __init__(self, env: GoalNavEnv, config: MapUGRConfig, gamma: float) -> None:
        self.env = env
        self.config = config
        self.gamma = gamma
        self.graph: LandmarkGraph | None = None
        self.reach = env.radius if config.reach is None else float(config.reach)

    def rebuild(self, model: Any, rng: np.random.Generator) -> LandmarkGraph | None:
        """Farthest point sampling of the buffer's states and the thresholded value graph."""
        pts = buffer_goals(model)
        if len(pts) == 0:
            return None
        c = self.config
        cand = pts[rng.choice(len(pts), size=min(c.candidates, len(pts)), replace=False)]
        idx = farthest_point_sampling(cand, c.n_landmarks, rng)
        lm = self.env.decode_goal(cand[idx])
        self.graph = LandmarkGraph(lm, value_distance(model, self.env, self.gamma),
                                   c.edge_threshold)
        return self.graph

    def redirect(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``obs`` with each ``desired_goal`` replaced by the planned next landmark."""
        if self.graph is None:
            return obs
        xy = self.env.decode_goal(np.atleast_2d(obs["achieved_goal"]))
        goals = self.env.decode_goal(np.atleast_2d(obs["desired_goal"]))
        first, _ = self.graph.plan(xy, goals, self.reach)
        sub = goals.copy()
        use = first >= 0
        sub[use] = self.graph.landmarks[first[use]]
        out = dict(obs)
        dg = self.env.encode_goal(sub)
        out["desired_goal"] = dg.reshape(np.shape(obs["desired_goal"]))
        return out


def planning_class(base: type) -> type:
    """A subclass of a stable-baselines3 learner whose ``predict`` (training rollouts and
    evaluation) conditions on the planner's next landmark (step 5).

    Parameters
    ----------
    base
        The stable-baselines3 class (``DQN`` or ``SAC``).

    Returns
    -------
    type
        The subclass (its ``planner`` attribute is set by :func:`train_mapugr`).
    """

    class Planning(base):  # type: ignore[misc, valid-type]
        planner: LandmarkPlanner | None = None

        def predict(self, observation, state=None, episode_start=None, deterministic=False):
            if self.planner is not None and isinstance(observation, dict):
                observation = self.planner.redirect(observation)
            return super().predict(observation, state, episode_start, deterministic)

    Planning.__name__ = f"MapUGR{base.__name__}"
    return Planning


def train_mapugr(layout: str | Any = "fourroom", total_steps: int = 20_000, seed: int = 0,
                 config: HERConfig | None = None, map_config: MapUGRConfig | None = None,
                 eval_every: int = 2000, n_test: int = 10, env: GoalNavEnv | None = None,
                 checkpoint: CheckpointConfig | None = None, stop_at: int | None = None
                 ) -> tuple[pd.DataFrame, Any]:
    """Train MAP-UGR for ``total_steps`` environment steps; its success-rate curve (Figure 7).

    Same learner, test goals and columns as :func:`~.her.train_her` (``method="mapugr"``).
    The map is rebuilt every ``rebuild_every`` steps and before every evaluation.
    ``checkpoint`` / ``stop_at`` as in :func:`~.her.train_her`; a checkpoint also holds the
    map (landmarks and edge estimates as built) and the landmark draw's generator.

    Parameters
    ----------
    layout, total_steps
        The plan and the run's environment steps, as in :func:`~.her.train_her`.
    seed
        Seeds the learner, the env, the landmarks and (with ``+ 10000``) the test goals.
    config
        The learner's :class:`~.her.HERConfig`.
    map_config
        :class:`MapUGRConfig` (landmarks, rebuilds, edge rule).
    eval_every, n_test, env, checkpoint, stop_at
        As in :func:`~.her.train_her`.

    Returns
    -------
    curve, model
        As :func:`~.her.train_her`'s, ``method="mapugr"``.

    Examples
    --------
    >>> from snap_behav.agent.mapugr import train_mapugr
    >>> curve, model = train_mapugr("fourroom", total_steps=4000)  # doctest: +SKIP
    """
    from stable_baselines3 import DQN, SAC
    from stable_baselines3.common.callbacks import BaseCallback

    from snap_behav.agent.her import _run_fingerprint, learn_resumable
    from snap_behav.agent.incremental_checkpoint import generator_state, set_generator_state

    config = config or HERConfig()
    map_config = map_config or MapUGRConfig()
    env = env or GoalNavEnv(layout, n_headings=config.headings, max_steps=config.max_steps)
    goals = test_goals(env, n_test, seed + 10_000)
    planner = LandmarkPlanner(env, map_config, config.gamma)
    rng = np.random.default_rng(seed + 20_000)

    def evaluate(model: Any) -> float:
        planner.rebuild(model, rng)
        ok, _ = run_episodes(env, goals, lambda o, g: greedy_action(model, planner.redirect(o)))
        return float(ok.mean())

    class Rebuild(BaseCallback):
        def _on_step(self) -> bool:
            if (self.num_timesteps >= config.learning_starts
                    and self.num_timesteps % map_config.rebuild_every == 0):
                planner.rebuild(self.model, rng)
            return True

    curve_cb = CurveCallback(eval_every, evaluate)
    cls = planning_class(DQN if config.learner == "dqn" else SAC)
    t0 = time.perf_counter()
    def extra_state() -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        g = planner.graph
        arrays = {} if g is None else {"map.landmarks": g.landmarks, "map.weights": g.weights}
        return {"map_rng": generator_state(rng), "map_built": g is not None}, arrays

    def restore_extra(ck) -> None:
        set_generator_state(rng, ck.get("extra.map_rng", dict), ck.state_path, "extra.map_rng")
        planner.graph = None
        if ck.get("extra.map_built", bool):
            lm = ck.array("map.landmarks", shape=(None, 2))
            w = ck.array("map.weights", shape=(len(lm), len(lm)))
            planner.graph = LandmarkGraph(lm, value_distance(model, env, config.gamma),
                                          map_config.edge_threshold, weights=w)

    with seeded(seed):
        env.reset(seed=seed)
        env.action_space.seed(seed)
        model = make_learner(env, config, seed, cls=cls)
        model.planner = planner
        run = _run_fingerprint("mapugr", env, total_steps, seed, config, eval_every, n_test,
                               map_config=asdict(map_config))
        learn_resumable(model, env, int(total_steps), curve_cb, checkpoint, "mapugr", run,
                        stop_at, callbacks=[Rebuild()], extra_state=extra_state,
                        restore_extra=restore_extra)
    curve = pd.DataFrame(curve_cb.rows, columns=["steps", "success", "wall_s"])
    curve.insert(0, "seed", seed)
    curve.insert(0, "layout", env.world.layout.name)
    curve.insert(0, "method", "mapugr")
    curve.attrs["config"] = asdict(config)
    curve.attrs["map_config"] = asdict(map_config)
    curve.attrs["eval_s"] = curve_cb.eval_s
    curve.attrs["elapsed_s"] = time.perf_counter() - curve_cb.t0  # every sitting's
    curve.attrs["wall_s"] = time.perf_counter() - t0
    return curve, model
