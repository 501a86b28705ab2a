"""Incremental learning (paper Algorithm 1, 3.3-3.4): exploration that grows SR, ARR and subgoals.

Episode 0 walks with random headings for ``max_steps`` steps (Algorithm 1, line 13). After every
episode the replay buffer updates the agent's knowledge (lines 14-24): the transitions seen build
the SR (:func:`~snap_behav.cognition.cogmap.build_cognitive_map` with ``transitions``), the
buffer's arc lengths update the incremental ARR (Eq. 2), the SR of the visited states gives k
subgoals (SR-entropy or SR-options) and the graph. Later episodes navigate from the fixed start
(the bottom-left free cell, 3.3) to a random goal with the adaptive planner
(:class:`~.planner.AdaptivePlanner`: graph route, or the ARR-sum fallback while no path exists)
and the controller; ``planner=False`` conditions the controller on the goal directly (Figure 9's
"without planner").

Per episode the log holds: success, cumulative reward (the environment's reward terms with the
agent's current ARR as the Eq. 8 potential), episode length and the MSE between the incremental
and the optimal ARR (Figure 5).

The controller is the trained one and is not updated here (ours differs from Algorithm 1, where
PPO trains during exploration: see docs/architecture.md).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.agent.controller import Controller, default_controller
from snap_behav.agent.planner import AdaptivePlanner, PlannerConfig
from snap_behav.agent.world import EnvConfig, NavWorld
from snap_behav.cognition.arr import ARR, arr_mse, optimal_arr
from snap_behav.cognition.cogmap import CognitiveMapConfig, build_cognitive_map

__all__ = ["IncrementalConfig", "run_incremental", "incremental_log"]


@dataclass(frozen=True)
class IncrementalConfig:
    """Algorithm 1 settings.

    Attributes
    ----------
    episodes
        N, episodes.
    max_steps
        epsilon, steps per episode (3.3: 3000).
    k
        Subgoals (3.4: 10 Four Room, 16 DeepMind).
    method
        ``sr-entropy`` or ``sr-options`` (Figures 5, 8).
    planner
        Use the subgoal planner (Figure 9: with / without).
    gamma, tau
        SR discount and graph threshold (m).
    seed
        Seeds goals, action noise and K-means++.
    """

    episodes: int = 20
    max_steps: int = 3000
    k: int = 16
    method: str = "sr-entropy"
    planner: bool = True
    gamma: float = 0.95
    tau: float = 16.0
    seed: int = 0


def incremental_log(layout, config: IncrementalConfig, controller: Controller | None = None,
                    env: EnvConfig | None = None) -> pd.DataFrame:
    """Run Algorithm 1 on one layout; one row per episode.

    Columns: episode, goal_x, goal_y, success, cumulative_reward, length (steps), arr_mse,
    n_visited, n_subgoals.
    """
    from threadpoolctl import threadpool_limits

    from snap_behav.catalog import load_layout

    if isinstance(layout, str):
        layout = load_layout(layout)
    env = env or EnvConfig()
    controller = controller or default_controller()
    world = NavWorld(layout, env)
    grid = world.grid
    rng = np.random.default_rng(config.seed)
    d_opt = optimal_arr(grid, env.arr_lambda)
    arr = ARR(grid.n_free, env.arr_lambda)
    transitions: list[np.ndarray] = []
    centres = grid.xy_of_state(np.arange(grid.n_free))
    usable = np.flatnonzero(world.inside(centres))
    start = centres[usable[np.lexsort((centres[usable, 0], centres[usable, 1]))[0]]]
    cmap = None
    rows = []
    for ep in range(config.episodes):
        goal = centres[rng.choice(usable)]
        xy = start.copy()
        goal_state = int(grid.state_of_xy(goal[None])[0])
        planner = None
        if ep > 0 and cmap is not None and config.planner:
            planner = AdaptivePlanner(cmap, goal, PlannerConfig(vector_navigation=True),
                                      env.step_length)
        path = [xy.copy()]
        reward = 0.0
        phi = float(arr.value([goal_state], [int(grid.state_of_xy(xy[None])[0])])[0, 0])
        success = False
        arng = np.random.default_rng([config.seed, ep])
        target = goal
        for t in range(config.max_steps):
            if ep == 0:
                heading = arng.uniform(-math.pi, math.pi)
            else:
                if planner is not None:
                    rates = world.bvc_rates(xy[None])
                    dg = goal - xy
                    sig_g = world.bvc.boundary_signal(
                        rates, np.array([math.atan2(dg[1], dg[0])]),
                        np.array([min(4.5, float(np.hypot(*dg)) - 1.0)]))[0]
                    dt_ = target - xy
                    h_t = math.atan2(dt_[1], dt_[0])
                    sig_t = world.bvc.boundary_signal(
                        rates, np.array([h_t]), np.array([min(4.5, np.hypot(*dt_) - 0.5)]))[0]
                    clear = bool(world.bvc_field.ray_toward(xy[None], np.array([h_t]))[0]
                                 >= np.hypot(*dt_) - 0.25)
                    target = planner.step(xy, float(sig_g), float(sig_t), t, clear)
                obs = world.observe(xy[None], target[None])
                heading = float(controller.heading(obs, [arng])[0])
            new, _ = world.move(xy[None], np.array([heading]))
            xy = new[0]
            path.append(xy.copy())
            s_now = int(grid.state_of_xy(xy[None])[0])
            phi_new = float(arr.value([goal_state], [s_now])[0, 0]) if s_now >= 0 else 0.0
            reward += -1.0 / env.max_steps + (phi_new - phi)
            phi = phi_new
            if bool(world.near_obstacle(xy[None])[0]):
                reward -= env.obstacle_penalty
            if np.hypot(*(xy - goal)) <= env.target_radius:
                reward += 1.0
                success = True
                break
        pts = np.asarray(path)
        states = grid.state_of_xy(pts)
        keep = states >= 0
        states, pts = states[keep], pts[keep]
        # the replay buffer: states visited and their transitions (Algorithm 1, lines 14-19)
        change = np.r_[True, states[1:] != states[:-1]]
        seq = states[change]
        if len(seq) > 1:
            transitions.append(np.stack([seq[:-1], seq[1:]], axis=1))
        arr.update(states, pts)
        trans = np.vstack(transitions) if transitions else np.zeros((0, 2), dtype=np.int64)
        visited = np.unique(trans) if len(trans) else np.unique(states)
        k = min(config.k, len(visited))
        if k >= 2 and len(trans):
            with threadpool_limits(1):
                cmap = build_cognitive_map(grid, CognitiveMapConfig(
                    k=k, gamma=config.gamma, tau=config.tau, method=config.method,
                    seed=config.seed), transitions=trans, visited=visited, arr=arr)
        rows.append({"episode": ep, "goal_x": float(goal[0]), "goal_y": float(goal[1]),
                     "success": success, "cumulative_reward": reward, "length": len(path) - 1,
                     "arr_mse": arr_mse(arr.D, d_opt), "n_visited": int(len(visited)),
                     "n_subgoals": int(len(cmap.subgoals)) if cmap is not None else 0})
    return pd.DataFrame(rows)


def run_incremental(layout: str, config: IncrementalConfig, out: str | Path,
                    progress: bool = False) -> pd.DataFrame:
    """Algorithm 1 for SR-entropy and SR-options, with and without the planner; writes
    ``incremental_log.csv`` and Figures 5, 8, 9 (``fig5_arr_mse.png``,
    ``fig8_subgoal_methods.png``, ``fig9_planner.png``) into ``out``."""
    from dataclasses import replace

    from snap_behav.plots.agent import plot_arr_mse, plot_learning_curves
    from snap_behav.plots.base import save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs = {"sr-entropy": replace(config, method="sr-entropy", planner=True),
            "sr-options": replace(config, method="sr-options", planner=True),
            "sr-entropy, no planner": replace(config, method="sr-entropy", planner=False)}
    logs = []
    for name, cfg in runs.items():
        df = incremental_log(layout, cfg)
        logs.append(df.assign(run=name, layout=str(layout)))
    log = pd.concat(logs, ignore_index=True)
    log.to_csv(out / "incremental_log.csv", index=False)
    (out / "incremental_config.json").write_text(json.dumps(asdict(config), indent=1))
    sel = log[log.run.isin(["sr-entropy", "sr-options"])]
    save_figure(plot_arr_mse(sel).figure, out / "fig5_arr_mse.png")
    save_figure(plot_learning_curves(sel, "Figure 8: subgoal methods"),
                out / "fig8_subgoal_methods.png")
    sel = log[log.run.isin(["sr-entropy", "sr-entropy, no planner"])]
    save_figure(plot_learning_curves(sel, "Figure 9: with / without planner"),
                out / "fig9_planner.png")
    return log
