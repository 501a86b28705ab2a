"""Planner extension ``retry_elsewhere``: vector navigation is retried from farther than where it
last failed when no failed attempt's end lies near the new straight line to the goal."""

import numpy as np

from snap_behav.agent.planner import (
    EXTENSIONS,
    KEPT,
    TOPOLOGICAL,
    VECTOR,
    AdaptivePlanner,
    PlannerConfig,
)
from snap_behav.agent.simulate import SimConfig, agent_maps


def _failed_once(cmap, config):
    # an attempt towards the goal (15.5, 11.5) ended 6 m from it, its ray meeting a wall at
    # (15.5, 17.0); the agent then walked on in topological navigation
    pl = AdaptivePlanner(cmap, (15.5, 11.5), config)
    pl.step(np.array([15.5, 17.5]), 0.0, 0.0, 0)
    assert pl.mode == VECTOR
    pl.step(np.array([15.5, 17.5]), 1.0, 1.0, 1, goal_ray=0.5)
    assert pl.mode == TOPOLOGICAL and pl.vector_fail_distance == 6.0
    return pl


def test_a_line_clear_of_the_failure_is_tried_again_from_farther(deepmind):
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    on = PlannerConfig().with_extensions("retry_elsewhere")
    # 9 m east of the goal: the line to it runs 5.5 m from where the attempt failed
    pl = _failed_once(cmap, on)
    pl.step(np.array([24.5, 11.5]), 0.0, 0.0, 2)
    assert pl.mode == VECTOR
    # 7 m north of the goal: the line runs through the failure's place, so no retry
    pl = _failed_once(cmap, on)
    pl.step(np.array([15.5, 18.5]), 0.0, 0.0, 2)
    assert pl.mode == TOPOLOGICAL
    # without the extension, only closer than 6 m
    pl = _failed_once(cmap, PlannerConfig())
    pl.step(np.array([24.5, 11.5]), 0.0, 0.0, 2)
    assert pl.mode == TOPOLOGICAL
    pl.step(np.array([20.5, 11.5]), 0.0, 0.0, 3)
    assert pl.mode == VECTOR


def test_off_by_default_and_switchable():
    assert "retry_elsewhere" in EXTENSIONS and "retry_elsewhere" not in KEPT
    assert not PlannerConfig().retry_elsewhere
    assert PlannerConfig().with_extensions("retry_elsewhere").retry_elsewhere


def test_batched_equals_per_agent_with_it_on(deepmind, controller):
    from snap_behav.agent.simulate import simulate_agents

    cfg = SimConfig(n_maps=1, planner=PlannerConfig().with_extensions("retry_elsewhere"))
    task = deepmind.task("T3")
    a, ta = simulate_agents(deepmind, tasks=[task], n=6, seed=2, config=cfg,
                            controller=controller, batched=True)
    b, tb = simulate_agents(deepmind, tasks=[task], n=6, seed=2, config=cfg,
                            controller=controller, batched=False)
    assert a.equals(b) and ta.equals(tb)
