"""The ``spanner`` planner extension: the agent's graph gets the edges the tau rule left out
where it is connected only the long way round (street blocks longer than tau)."""

from dataclasses import replace

import numpy as np

from snap_behav.agent.planner import EXTENSIONS, KEPT, AdaptivePlanner, PlannerConfig
from snap_behav.cognition.cogmap import CognitiveMap, CognitiveMapConfig
from tests.cognition.test_spanner import _ring

START = np.array([4.5, 0.5])
GOAL = np.array([20.5, 0.5])  # 16 m along the bottom street, 44 m the other way round


def _route(config: PlannerConfig) -> tuple[list[int], AdaptivePlanner]:
    g = _ring()
    cmap = CognitiveMap(g.grid, CognitiveMapConfig(tau=12.0), None, g.arr, g)
    pl = AdaptivePlanner(cmap, GOAL, replace(config, route_aim=False))
    pl.step(START, 1.0, 1.0, 0)  # a boundary towards the goal: topological navigation
    return [pl.target_node, *pl.route[1:]], pl


def test_the_plan_goes_along_the_street_not_round_the_block():
    route, pl = _route(PlannerConfig().without("spanner"))
    assert route == [2, 3, 4, 5, -2]  # round the block (9 + 9 + 8 + 9 + 9 = 44 m)
    route, pl = _route(PlannerConfig())
    assert route == [0, 1, -2]  # A, B, the goal (2 + 20 + 2 = 24 m)
    assert pl.graph.neighbours(0)[1] == 20.0
    assert 1 not in pl.cmap.graph.neighbours(0)  # the map's own graph is never changed


def test_spanner_is_a_named_extension_on_by_default():
    assert PlannerConfig().stretch == 1.5 and "spanner" in KEPT
    assert PlannerConfig.paper().stretch is None
    off = PlannerConfig().without("spanner")
    assert off.stretch is None and "spanner" not in off.extensions_on()
    assert off.with_extensions("spanner") == PlannerConfig()
    assert EXTENSIONS["spanner"].rationale


def test_spanner_batched_rollouts_give_the_per_agent_bytes(controller):
    from snap_behav.agent.simulate import SimConfig, simulate_agents
    from snap_behav.catalog import load_venue

    venue = load_venue("gen:streets:4001:random")
    tasks = [t for t in venue.tasks if t.id == "D1"]
    cfg = SimConfig(n_maps=2, planner=PlannerConfig())
    out = []
    for batched in (False, True):
        s, t = simulate_agents(venue, tasks, n=3, seed=0, config=cfg, controller=controller,
                               batched=batched)
        out.append((s.to_csv(index=False), t.to_csv(index=False)))
    assert out[0] == out[1]
    assert t.reached_goal.all()  # the street the tau rule left out (2 of 5 reached without)
