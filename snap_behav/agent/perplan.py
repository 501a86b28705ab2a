"""Per-plan SNAP agent: Algorithm 1 from scratch with the paper's observation (issue 14, item 1).

The paper's SNAP learns each environment by itself (3.3, Algorithm 1): a fresh PPO policy, the
paper's observation (Eq. 7 grid-cell code of agent and target, the current location, BVCs) and
reward (Eq. 8 shaping with the agent's own ARR, the step and obstacle terms), and a map (SR of the
replay buffers, Eq. 5; incremental ARR, Eqs. 1-2; k subgoals; graph) grown from its own
exploration. Nothing comes from the true map or the shipped controller.

What it learns belongs to one plan: the location input ties the actor to that plan's walls and
the map is that plan's. A :class:`PlanAgent` therefore records the plan's geometry key (the
fingerprint of its free area, :func:`~snap_behav.agent.simulate._geometry_key`) in its files and
refuses any plan whose key differs (:class:`PlanMismatchError`). The portable agent (shipped
controller + the plan's true map) stays the default everywhere else.

Files of a saved agent (a folder, no pickle anywhere):

- ``controller.safetensors``: the actor, its metadata holding ``plan_geometry_key``;
- ``knowledge.npz``: the learnt ARR ``D``, the replay transitions, visited states, the start
  (read with ``allow_pickle=False``);
- ``agent.json``: kind, plan, geometry key, the Algorithm 1 and environment settings, the budget
  (episodes, exploration and PPO steps).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.agent.incremental import IncrementalConfig, Knowledge, incremental_learning
from snap_behav.agent.planner import PlannerConfig
from snap_behav.agent.policy import Controller
from snap_behav.agent.world import EnvConfig, NavWorld
from snap_behav.errors import InputError

__all__ = ["PLAN_AGENT_KIND", "PlanAgent", "PlanMismatchError", "train_plan_agent",
           "plan_agent_config", "simulate_plan_agent", "check_controller_plan",
           "is_plan_agent"]

#: ``kind`` of a per-plan agent's ``agent.json``.
PLAN_AGENT_KIND = "snap-behav per-plan agent (Algorithm 1)"
_FILES = ("agent.json", "knowledge.npz", "controller.safetensors")


class PlanMismatchError(InputError):
    """A per-plan agent was asked to run on a plan other than the one it learnt."""


def plan_agent_config(**overrides: Any) -> IncrementalConfig:
    """Algorithm 1 settings of a per-plan agent: a fresh PPO policy (``controller_init=
    "scratch"``), the controller trained in the loop; ``overrides`` set the budget (episodes,
    max_steps, ppo_steps), k, seed, ...

    Examples
    --------
    >>> from snap_behav.agent.perplan import plan_agent_config
    >>> cfg = plan_agent_config(episodes=3, k=8, seed=2)
    >>> cfg.controller_init, cfg.episodes, cfg.cogmap.k, cfg.seed
    ('scratch', 3, 8, 2)
    """
    cfg = IncrementalConfig(controller_init="scratch", train_controller=True)
    return cfg.updated(**overrides)


def _incremental_config(ic: dict[str, Any]) -> IncrementalConfig:
    """An :class:`IncrementalConfig` from its ``asdict`` record in ``agent.json``; a file
    written before the map's settings moved into ``cogmap`` holds them at the top level (``k``,
    ``method``, ``gamma``, ``tau``), where :meth:`IncrementalConfig.updated` still takes them."""
    from snap_behav.cognition.cogmap import CognitiveMapConfig
    from snap_behav.cognition.subgoals import LargePlan

    pc = ic.pop("planner_config", None)
    cm = ic.pop("cogmap", None)
    if cm is not None:
        cm = dict(cm)
        large = cm.pop("large", None)
        ic["cogmap"] = CognitiveMapConfig(**cm, **({"large": LargePlan(**large)} if large
                                                   else {}))
    if pc:
        ic["planner_config"] = PlannerConfig(**pc)
    return IncrementalConfig().updated(**ic)


def _mismatch(where: str, name: str, key: str, layout) -> PlanMismatchError:
    from snap_behav.agent.simulate import _geometry_key

    return PlanMismatchError(
        f"{where}: this per-plan agent learnt plan {name!r} (geometry {key}) and refuses plan "
        f"{layout.name!r} (geometry {_geometry_key(layout)}): its controller reads the location "
        "of that plan and its map is that plan's; train one on this plan (snap-behav train "
        "--incremental --controller-init scratch --observation paper) or use the portable agent",
        field="plan_geometry_key")


def check_controller_plan(controller: Controller, layout, where: str = "controller") -> None:
    """Raise :class:`PlanMismatchError` if ``controller`` was learnt on one plan
    (``plan_geometry_key`` in its metadata) with the paper's location-bearing observation and
    ``layout`` is another plan. Controllers without the key (the shipped ones) pass.

    Parameters
    ----------
    controller
        The controller to run.
    layout
        The plan it is asked to run on.
    where
        Named in the error (the controller's file).

    Raises
    ------
    PlanMismatchError
        A per-plan controller on another plan.

    Examples
    --------
    >>> from snap_behav.agent.perplan import check_controller_plan
    >>> from snap_behav.agent.policy import default_controller
    >>> from snap_behav.catalog import load_layout
    >>> check_controller_plan(default_controller(), load_layout("fep"))  # portable: passes
    """
    from snap_behav.agent.simulate import _geometry_key

    key = controller.meta.get("plan_geometry_key")
    if key is None or controller.observation != "paper":
        return
    if key != _geometry_key(layout):
        raise _mismatch(where, str(controller.meta.get("layout", "?")), str(key), layout)


def is_plan_agent(folder: str | Path) -> bool:
    """Whether ``folder`` holds a saved :class:`PlanAgent`.

    Parameters
    ----------
    folder
        A folder (e.g. ``train --incremental``'s ``OUT/<run>``).

    Returns
    -------
    bool
        True when ``agent.json``, ``knowledge.npz`` and ``controller.safetensors`` are there.

    Examples
    --------
    >>> from snap_behav.agent.perplan import is_plan_agent
    >>> is_plan_agent("no/such/folder")
    False
    """
    return all((Path(folder) / f).is_file() for f in _FILES)


def _write_npz(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """A compressed ``.npz`` with fixed member timestamps (``np.savez_compressed`` stamps the
    current time: same seed, same bytes needs a fixed one); read back by ``np.load``."""
    import io
    import zipfile

    with zipfile.ZipFile(path, "w") as zf:
        for name, a in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(a), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


@dataclass(frozen=True, eq=False)
class PlanAgent:
    """An Algorithm 1 agent of one plan: its controller and what it learnt of the plan.

    Attributes
    ----------
    controller
        The in-loop trained PPO actor.
    knowledge
        :class:`~snap_behav.agent.incremental.Knowledge` (ARR, transitions, visited, start).
    config
        The Algorithm 1 settings it was trained with.
    env
        Its environment settings (observation kind included).
    source
        Where it was loaded from (messages), or ``"memory"``.
    """

    controller: Controller
    knowledge: Knowledge
    config: IncrementalConfig
    env: EnvConfig
    source: str = "memory"

    # ------------------------------------------------------------------ files
    def save(self, folder: str | Path) -> Path:
        """Write the agent into ``folder`` (see the module docstring); returns the folder."""
        from snap_behav.io.jsonable import jsonable
        from snap_behav.io.safe import atomic_path

        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        k = self.knowledge
        meta = {**self.controller.meta, "plan_geometry_key": k.geometry_key,
                "layout": k.layout}
        Controller(self.controller.layers, self.controller.log_std, meta).save(
            folder / "controller.safetensors")
        with atomic_path(folder / "knowledge.npz") as tmp:
            _write_npz(tmp, {"D": k.D.astype(np.float64),
                             "transitions": k.transitions.astype(np.int64),
                             "visited": k.visited.astype(np.int64),
                             "start": np.asarray(k.start, dtype=np.float64)})
        info = {"kind": PLAN_AGENT_KIND, "layout": k.layout, "plan_geometry_key": k.geometry_key,
                "observation": self.env.observation, "episodes": int(k.episodes),
                "explore_steps": int(k.explore_steps),
                "ppo_steps": int(self.controller.meta.get("timesteps", 0)),
                "incremental_config": jsonable(asdict(self.config), finite=True),
                "env_config": asdict(self.env)}
        with atomic_path(folder / "agent.json") as tmp:
            tmp.write_text(json.dumps(info, indent=1, sort_keys=True))
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> PlanAgent:
        """Read a folder written by :meth:`save`; a missing file or a malformed field is an
        :class:`~snap_behav.errors.InputError` naming the file and field."""
        folder = Path(folder)
        for name in _FILES:
            if not (folder / name).is_file():
                raise InputError(f"{folder}: not a per-plan agent folder (no {name}; expected "
                                 f"{', '.join(_FILES)}, as written by snap-behav train "
                                 "--incremental)", field=name)
        src = str(folder / "agent.json")
        try:
            info = json.loads((folder / "agent.json").read_text())
        except (OSError, ValueError) as exc:
            raise InputError(f"{src}: not readable JSON ({exc})", field="agent.json") from None
        if not isinstance(info, dict) or info.get("kind") != PLAN_AGENT_KIND:
            raise InputError(f"{src}: field 'kind' must be {PLAN_AGENT_KIND!r}", field="kind")
        for key in ("layout", "plan_geometry_key", "incremental_config", "env_config"):
            if key not in info:
                raise InputError(f"{src}: field {key!r} is missing", field=key)
        try:
            config = _incremental_config(dict(info["incremental_config"]))
            env = EnvConfig(**info["env_config"])
        except (TypeError, ValueError) as exc:
            raise InputError(f"{src}: incremental_config / env_config do not match this "
                             f"version's settings ({exc})", field="incremental_config") from None
        npz = folder / "knowledge.npz"
        try:
            with np.load(npz, allow_pickle=False) as z:
                arrays = {n: z[n] for n in ("D", "transitions", "visited", "start")}
        except (OSError, ValueError, KeyError) as exc:
            raise InputError(f"{npz}: expected arrays D, transitions, visited, start ({exc})",
                             field="knowledge.npz") from None
        D = arrays["D"]
        if D.ndim != 2 or D.shape[0] != D.shape[1] or not np.isfinite(D).all():
            raise InputError(f"{npz}: field 'D' must be a finite square matrix, got shape "
                             f"{D.shape}", field="D")
        tr = arrays["transitions"]
        if tr.ndim != 2 or (len(tr) and tr.shape[1] != 2):
            raise InputError(f"{npz}: field 'transitions' must be (m, 2), got {tr.shape}",
                             field="transitions")
        n = D.shape[0]
        for name in ("transitions", "visited"):
            a = arrays[name]
            if a.size and (a.min() < 0 or a.max() >= n):
                raise InputError(f"{npz}: field {name!r} holds state ids outside [0, {n})",
                                 field=name)
        controller = Controller.load(folder / "controller.safetensors")
        if controller.meta.get("plan_geometry_key") != info["plan_geometry_key"]:
            raise InputError(f"{folder / 'controller.safetensors'}: its plan_geometry_key "
                             f"{controller.meta.get('plan_geometry_key')!r} differs from "
                             f"agent.json's {info['plan_geometry_key']!r}",
                             field="plan_geometry_key")
        k = Knowledge(str(info["layout"]), str(info["plan_geometry_key"]), D, tr.reshape(-1, 2),
                      arrays["visited"], arrays["start"], int(info.get("explore_steps", 0)),
                      int(info.get("episodes", 0)))
        return cls(controller, k, config, env, source=str(folder))

    # ------------------------------------------------------------------ plan check
    def check_plan(self, layout) -> None:
        """Raise :class:`PlanMismatchError` unless ``layout`` is the plan the agent learnt
        (same geometry key)."""
        from snap_behav.agent.simulate import _geometry_key

        if _geometry_key(layout) != self.knowledge.geometry_key:
            raise _mismatch(self.source, self.knowledge.layout, self.knowledge.geometry_key,
                            layout)

    # ------------------------------------------------------------------ running
    def cognitive_map(self, grid):
        """The agent's own cognitive map of ``grid``: SR from its transitions (Eq. 5), its
        incremental ARR, k subgoals by its method and seed, the graph (3.4-3.5)."""
        from snap_behav.cognition.arr import ARR
        from snap_behav.cognition.cogmap import build_cognitive_map

        k = self.knowledge
        if grid.n_free != k.D.shape[0]:
            raise InputError(f"{self.source}: the ARR has {k.D.shape[0]} states, the plan's grid "
                             f"{grid.n_free}", field="D")
        arr = ARR(grid.n_free, self.env.arr_lambda, dense=True)
        arr._D = np.array(k.D, dtype=float)  # the learnt matrix (ARR has no setter)
        cfg = self.config.map_config(len(k.visited))
        if cfg.k < 2 or len(k.transitions) == 0:
            raise InputError(f"{self.source}: too little experience for a map "
                             f"({len(k.visited)} states visited)", field="visited")
        from threadpoolctl import threadpool_limits

        with threadpool_limits(1):
            return build_cognitive_map(grid, cfg, transitions=k.transitions, visited=k.visited,
                                       arr=arr)

    def world(self, layout) -> NavWorld:
        """The agent's world on ``layout`` (checked to be its plan)."""
        self.check_plan(layout)
        return NavWorld(layout, self.controller.env_config(self.env))

    def run(self, layout, goals: np.ndarray, start: np.ndarray | None = None,
            max_steps: int | None = None, seed: int = 0, goal_radius: float | None = None,
            world: NavWorld | None = None, cmap=None) -> tuple[np.ndarray, np.ndarray]:
        """One episode per goal from ``start`` (default: its own start, the bottom-left) with
        its planner, map and controller (as :func:`~snap_behav.agent.navigator.run_agents`).

        Returns ``(reached (n,) bool, steps (n,) int)``. ``max_steps`` defaults to the
        configuration's epsilon scaled to 0.5 m steps (6,000); ``goal_radius`` to the env's
        ``target_radius``.
        """
        from snap_behav.agent.navigator import run_agents
        from snap_behav.agent.planner import AdaptivePlanner

        self.check_plan(layout)  # also when a world is given
        world = world or NavWorld(layout, self.controller.env_config(self.env))
        cmap = cmap if cmap is not None else self.cognitive_map(world.grid)
        goals = np.atleast_2d(np.asarray(goals, dtype=float))
        st = np.asarray(self.knowledge.start if start is None else start, dtype=float)
        T = int(max_steps or 2 * self.config.max_steps)
        r = float(goal_radius or world.config.target_radius)
        reached = np.zeros(len(goals), dtype=bool)
        steps = np.zeros(len(goals), dtype=np.int64)
        for i, g in enumerate(goals):
            planner = AdaptivePlanner(cmap, g, self.config.planner_config,
                                      world.config.step_length)
            roll = run_agents(world, [planner], st[None], g, r, T, self.controller,
                              [np.random.default_rng([seed, i])])
            reached[i] = bool(np.asarray(roll.reached).reshape(-1)[0])
            steps[i] = int(np.asarray(roll.n_steps).reshape(-1)[0])
        return reached, steps


def train_plan_agent(layout, config: IncrementalConfig | None = None, *,
                     env: EnvConfig | None = None,
                     on_knowledge: Callable[[int, Controller, Knowledge], None] | None = None,
                     checkpoint=None, checkpoint_extra: Callable[[], dict] | None = None,
                     on_resume: Callable[[dict], None] | None = None
                     ) -> tuple[PlanAgent, pd.DataFrame]:
    """Algorithm 1 from a random initialisation with the paper's observation on one plan.

    Parameters
    ----------
    layout
        Shipped layout name or :class:`~snap_behav.layouts.model.Layout`.
    config
        Algorithm 1 settings (default :func:`plan_agent_config`); the budget is ``episodes`` x
        (``max_steps`` walked at most + ``ppo_steps``). Must start from scratch.
    env
        Environment settings; default :class:`EnvConfig` with ``observation="paper"``.
    on_knowledge
        Passed to :func:`~snap_behav.agent.incremental.incremental_learning` (a learning
        curve's checkpoints).
    checkpoint, checkpoint_extra, on_resume
        Save / resume the run (:class:`~snap_behav.agent.incremental_checkpoint.CheckpointConfig`;
        passed to :func:`~snap_behav.agent.incremental.incremental_learning`).

    Returns
    -------
    agent, log
        The :class:`PlanAgent` and Algorithm 1's per-episode log.

    Examples
    --------
    >>> from snap_behav.agent.perplan import plan_agent_config, train_plan_agent
    >>> cfg = plan_agent_config(episodes=3, max_steps=200, ppo_steps=256, n_train_agents=4, k=8)
    >>> agent, log = train_plan_agent("fourroom", cfg)  # doctest: +SKIP
    >>> agent.save("runs/fourroom-agent")  # doctest: +SKIP
    """
    config = config or plan_agent_config()
    if config.controller_init != "scratch" or not config.train_controller:
        raise InputError("a per-plan agent learns its controller from scratch: "
                         "controller_init='scratch' with train_controller", field="controller_init")
    env = env or EnvConfig(observation="paper")
    res = incremental_learning(layout, config, env=env, on_knowledge=on_knowledge,
                               checkpoint=checkpoint, checkpoint_extra=checkpoint_extra,
                               on_resume=on_resume)
    return PlanAgent(res.controller, res.knowledge, config, env), res.log


def simulate_plan_agent(agent: PlanAgent, venue, tasks=None, n: int = 1, seed: int = 0,
                        study: str = "snap-agent-per-plan", progress: bool = False
                        ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run a per-plan agent ``n`` times on each task of ``venue`` (its own plan only).

    The trajectories and trials tables have :func:`~snap_behav.agent.simulate.simulate_agents`'
    columns (``source = "agent"``, ``study`` as given); every agent uses the one learnt map (its
    knowledge is single) and differs by its action noise, seeded by ``(seed, agent, task)``.

    Parameters
    ----------
    agent
        The :class:`PlanAgent` (:meth:`PlanAgent.load`).
    venue
        Its plan and tasks (:class:`~snap_behav.catalog.Venue`).
    tasks
        Tasks to run (default all of the venue's).
    n
        Agents per task.
    seed
        Seeds every agent's noise.
    study
        The ``study`` column.
    progress
        A progress bar over the tasks.

    Returns
    -------
    samples, trials
        The trajectories table and its trials table.

    Raises
    ------
    PlanMismatchError
        ``venue`` is not the agent's plan.
    InputError
        ``n`` below 1.

    Examples
    --------
    >>> from snap_behav.agent.perplan import PlanAgent, simulate_plan_agent
    >>> from snap_behav.catalog import load_venue
    >>> agent = PlanAgent.load("runs/alg1/sr-entropy")  # doctest: +SKIP
    >>> samples, trials = simulate_plan_agent(agent, load_venue("fourroom"), n=5)  # doctest: +SKIP
    """
    from snap_behav.agent.navigator import max_steps_for, run_agents
    from snap_behav.agent.planner import AdaptivePlanner
    from snap_behav.agent.simulate import _samples_table, _task_seed

    agent.check_plan(venue.layout)
    if n < 1:
        raise InputError(f"expected n >= 1 agents, got {n}", field="n")
    env = agent.controller.env_config(agent.env)
    cmap = agent.cognitive_map(NavWorld(venue.layout, env).grid)
    tasks = list(tasks if tasks is not None else venue.tasks)
    cols: dict[str, list] = {k: [] for k in ("task", "subject", "t", "x", "y", "heading",
                                              "event")}
    rows = []
    it = tasks
    if progress:
        from tqdm import tqdm

        it = tqdm(tasks, desc=f"per-plan agent {venue.name}", unit="task", disable=None)
    from snap_behav.agent.simulate import SimConfig

    sim = replace(SimConfig(), study=study)
    for task in it:
        world = NavWorld(task.test_layout(venue.layout), env)
        ts = _task_seed(task.id)
        planners = [AdaptivePlanner(cmap, task.goal, agent.config.planner_config,
                                    env.step_length) for _ in range(n)]
        rngs = [np.random.default_rng([seed, i, ts]) for i in range(n)]
        roll = run_agents(world, planners, np.tile(task.start, (n, 1)), task.goal,
                          task.goal_radius, max_steps_for(task.time_limit, env.dt),
                          agent.controller, rngs)
        for i in range(n):
            m = int(roll.n_steps[i])
            xy = roll.xy[: m + 1, i]
            subject = f"agent{i:03d}"
            cols["task"].append(np.full(m + 1, task.id, dtype=object))
            cols["subject"].append(np.full(m + 1, subject, dtype=object))
            cols["t"].append(np.arange(m + 1) * env.dt)
            cols["x"].append(xy[:, 0])
            cols["y"].append(xy[:, 1])
            cols["heading"].append(np.append(roll.heading[:m, i], np.nan))
            modes = np.where(roll.mode[:m, i] == 0, "vector", "topological").tolist() + ["end"]
            cols["event"].append(np.array(modes, dtype=object))
            pl = roll.planners[i]
            rows.append({"study": study, "layout": venue.name, "task": task.id,
                         "source": "agent", "subject": subject, "trial": 0, "synthetic": False,
                         "reached_goal": bool(roll.reached[i]),
                         "timed_out": not bool(roll.reached[i]), "seed": int(seed), "steps": m,
                         "duration": m * env.dt,
                         "policy_step_share": float(roll.policy_steps[i]) / max(m, 1),
                         "mode_switches": pl.mode_switches, "edges_removed": pl.edges_removed,
                         "replans": pl.replans, "vector_share": pl.vector_steps / max(m, 1),
                         "path_length": float(np.hypot(*np.diff(xy, axis=0).T).sum())})
    return _samples_table(cols, venue.name, sim), pd.DataFrame(rows)
