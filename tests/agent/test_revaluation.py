"""Transition revaluation (planner extension ``revaluation``): a boundary the BVCs sense where
the training layout had none blocks the training states behind it in the agent's ARR."""

import numpy as np
import pytest

from snap_behav.agent.navigator import changed_boundaries
from snap_behav.agent.planner import EXTENSIONS, KEPT, AdaptivePlanner, PlannerConfig
from snap_behav.agent.simulate import SimConfig, agent_maps, simulate_agents
from snap_behav.agent.world import NavWorld
from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.grid import GridMap

# a 3 x 3 room: blocking its centre sends the middle row's route round it
FREE = np.ones((3, 3), dtype=bool)


def test_revalued_arr_never_enters_a_blocked_state_but_leaves_it():
    arr = OptimalARR(GridMap(np.ones((1, 4), bool), 1.0))
    rev = arr.revalued([1])
    # 0 -> 1 enters the blocked cell; 0 -> 2, 3 can only pass through it
    assert rev.distance([0]).tolist() == [[0.0, np.inf, np.inf, np.inf]]
    # from the blocked cell itself the way out is open
    assert rev.distance([1]).tolist() == [[1.0, 0.0, 1.0, 2.0]]
    assert rev.distance([3]).tolist() == [[np.inf, np.inf, 1.0, 0.0]]
    # the original is untouched
    assert arr.distance([0]).tolist() == [[0.0, 1.0, 2.0, 3.0]]


def test_revalued_distances_go_round_and_are_never_shorter():
    grid = GridMap(FREE, 1.0)
    arr = OptimalARR(grid)
    centre = int(grid.state_of_xy(np.array([[1.5, 1.5]]))[0])
    rev = arr.revalued([centre])
    a = int(grid.state_of_xy(np.array([[0.5, 1.5]]))[0])
    b = int(grid.state_of_xy(np.array([[2.5, 1.5]]))[0])
    assert arr.distance([a], [b])[0, 0] == pytest.approx(2.0)
    assert rev.distance([a], [b])[0, 0] == pytest.approx(2 * np.sqrt(2))  # diagonally round
    d0, d1 = arr.distance([a])[0], rev.distance([a])[0]
    assert np.all(d1 >= d0)
    # bounded searches agree with whole fields on the revalued graph too
    within = rev.distance_within(a, np.arange(grid.n_free), 2.5)
    assert np.array_equal(within, np.where(d1 <= 2.5, d1, np.inf))
    assert np.array_equal(arr.revalued([]).distance([a])[0], d0)


@pytest.fixture(scope="module")
def t4_worlds(deepmind):
    task = deepmind.task("T4")
    return NavWorld(deepmind.layout), NavWorld(task.test_layout(deepmind.layout)), task


def test_rays_meet_the_closed_door_only_near_it(t4_worlds):
    train, test, _ = t4_worlds
    p = np.array([[9.4, 7.0], [2.5, 22.5]])  # facing the closed west door; far from it
    near, far = changed_boundaries(test, train, p, 0.5)
    assert len(near) > 0 and len(far) == 0
    # every point lies just behind the door: walkable in training, not now
    assert np.all(train.grid.is_free_xy(near))
    assert np.all(np.abs(near[:, 0] - 10.0) < 1.5)
    assert [len(h) for h in changed_boundaries(train, train, p, 0.5)] == [0, 0]


def test_an_opened_doorway_is_no_new_boundary(deepmind):
    # in the T5 shortcut door (closed in training) the training field holds the row of a point
    # beside the door: its rays are no memory of the doorway, so nothing counts as changed
    train = NavWorld(deepmind.layout)
    test = NavWorld(deepmind.task("T5").test_layout(deepmind.layout))
    p = np.array([[19.5, 10.4], [19.5, 10.6], [17.0, 10.5]])
    assert not train.bvc_field.reads_own_row(p[:2]).any() and test.bvc_field.reads_own_row(p).all()
    assert [len(h) for h in changed_boundaries(test, train, p, 0.5)] == [0, 0, 0]


def test_sensing_the_closed_door_replans_round_it(deepmind, t4_worlds):
    train, test, task = t4_worlds
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    xy = np.array([9.4, 7.0])
    pl = AdaptivePlanner(cmap, task.goal, PlannerConfig())
    pl.step(xy, 1.0, 1.0, 0)  # a boundary towards the goal: topological navigation
    s = pl._state(xy)
    before = float(pl.arr.distance([s], [pl.goal_state])[0, 0])
    hits = changed_boundaries(test, train, xy[None], 0.5)[0]
    pl.sense(xy, hits, 1)
    assert pl.blocked and pl.revaluations == 1
    after = float(pl.arr.distance([s], [pl.goal_state])[0, 0])
    assert after > before + 2.0  # the way round the west room
    assert pl.replans >= 1
    # no leg of the new plan enters a blocked state
    nodes = [n for n in pl.route if n >= 0]
    st = pl.graph.states
    for a, b in zip(nodes[:-1], nodes[1:], strict=True):
        assert np.isfinite(pl.arr.distance([int(st[a])], [int(st[b])])[0, 0])
    # the same points again teach nothing
    pl.sense(xy, hits, 2)
    assert pl.revaluations == 1
    # switched off, sensing is a no-op
    off = AdaptivePlanner(cmap, task.goal, PlannerConfig().without("revaluation"))
    off.sense(xy, hits, 1)
    assert not off.blocked and off.arr is cmap.arr


def test_on_by_default_off_in_the_paper_and_switchable():
    assert "revaluation" in EXTENSIONS and "revaluation" in KEPT
    assert PlannerConfig().revaluation and not PlannerConfig.paper().revaluation
    assert "revaluation" not in PlannerConfig().without("revaluation").extensions_on()
    assert "revaluation" in PlannerConfig().with_extensions("revaluation").extensions_on()


def test_agents_with_revaluation_detour_and_batched_equals_per_agent(deepmind, controller):
    cfg = SimConfig(n_maps=1)
    task = deepmind.task("T4")
    a, ta = simulate_agents(deepmind, tasks=[task], n=6, seed=1, config=cfg,
                            controller=controller, batched=True)
    b, tb = simulate_agents(deepmind, tasks=[task], n=6, seed=1, config=cfg,
                            controller=controller, batched=False)
    assert a.equals(b)
    assert ta.reached_goal.all()


def test_the_same_blocked_set_shares_one_revalued_arr_with_the_same_distances():
    grid = GridMap(FREE, 1.0)
    arr = OptimalARR(grid)
    a = arr.revalued([4])
    assert arr.revalued(np.array([4])) is a and arr.revalued([4, 3]) is not a
    fresh = OptimalARR(grid).revalued([4])
    assert np.array_equal(a.distance([0]), fresh.distance([0]))
