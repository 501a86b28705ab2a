"""New openings (planner extension ``openings``): a boundary of the training layout that the BVC
rays now see through joins the states either side of it by a new transition in the agent's
ARR, the mirror of transition revaluation."""

import numpy as np
import pytest

from snap_behav.agent.navigator import opened_boundaries
from snap_behav.agent.planner import EXTENSIONS, KEPT, AdaptivePlanner, PlannerConfig
from snap_behav.agent.route import RouteAim
from snap_behav.agent.simulate import SimConfig, agent_maps, simulate_agents
from snap_behav.agent.world import NavWorld
from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.grid import GridMap

# two 1 x 3 corridors side by side with a wall between them, joined only at the west end
#   row 1: . . .
#   row 0: . # .      (the wall cell (0, 1) closes the east end)
U = np.array([[True, False, True], [True, True, True]])


def test_an_opened_link_shortens_routes_both_ways_and_only_through_it():
    grid = GridMap(np.ones((1, 5), bool), 1.0)
    arr = OptimalARR(grid)
    op = arr.revalued([], opened=[(0, 4, 1.5)])
    assert op.distance([0]).tolist() == [[0.0, 1.0, 2.0, 2.5, 1.5]]
    assert op.distance([4], [0])[0, 0] == pytest.approx(1.5)
    assert op.opened == frozenset({(0, 4, 1.5)})
    assert op.adjacency[0, 4] == pytest.approx(1.5)
    # the original is untouched, and the same sets give the same object
    assert arr.distance([0], [4])[0, 0] == pytest.approx(4.0) and not arr.opened
    assert arr.revalued([], opened=[(4, 0, 1.5)]) is op
    # a link is never entered into a blocked state; a longer link than the grid edge is not used
    both = arr.revalued([4], opened=[(0, 4, 1.5)])
    assert both.distance([0], [4])[0, 0] == np.inf
    assert arr.revalued([], opened=[(0, 1, 3.0)]).distance([0], [1])[0, 0] == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [(0, 0, 1.0), (0, 9, 1.0), (0, 2, 0.0), (0, 2, float("inf"))])
def test_a_bad_link_is_refused_naming_it(bad):
    arr = OptimalARR(GridMap(np.ones((1, 5), bool), 1.0))
    with pytest.raises(ValueError, match="opened transition"):
        arr.revalued([], opened=[bad])


def test_route_aims_step_through_an_opened_link():
    grid = GridMap(U, 1.0)
    arr = OptimalARR(grid)
    s = {tuple(grid.xy_of_state(np.array([i]))[0]): i for i in range(grid.n_free)}
    a, b = s[(0.5, 0.5)], s[(2.5, 0.5)]
    assert arr.distance([a], [b])[0, 0] == pytest.approx(4.0)  # round the west end
    op = arr.revalued([], opened=[(a, b, 2.0)])
    hops = RouteAim(grid, op).next_hops(b)
    assert hops[a] == b  # the remembered route now crosses the opened wall
    assert RouteAim(grid, arr).next_hops(b)[a] != b


@pytest.fixture(scope="module")
def t5(deepmind):
    task = deepmind.task("T5")  # the shortcut door at x 19-20, y 10-11, closed in training
    return NavWorld(deepmind.layout), NavWorld(task.test_layout(deepmind.layout)), task


def test_rays_through_the_opened_door_are_openings_and_nothing_else_is(t5):
    train, test, _ = t5
    p = np.array([[17.0, 10.5], [2.5, 22.5]])  # facing the door from the west; far from it
    near, far = opened_boundaries(test, train, p, 0.5)
    assert len(near) > 0 and len(far) == 0
    # each segment starts just before the training boundary and runs through the doorway
    assert np.all(np.abs(near[:, 0, 0] - 19.0) < 0.3)
    assert np.all(near[:, 1, 0] > 20.0)
    assert [len(h) for h in opened_boundaries(train, train, p, 0.5)] == [0, 0]


def test_sensing_the_opened_door_links_its_sides_and_replans(deepmind, t5):
    train, test, task = t5
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    xy = np.array([21.5, 10.5])  # east of the door; the goal lies west of it
    pl = AdaptivePlanner(cmap, task.goal, PlannerConfig())
    pl.step(xy, 1.0, 1.0, 0)  # a boundary towards the goal: topological navigation
    s = pl._state(xy)
    before = float(pl.arr.distance([s], [pl.goal_state])[0, 0])
    segs = opened_boundaries(test, train, xy[None], 0.5)[0]
    pl.sense(xy, np.zeros((0, 2)), 1, segs)
    assert len(pl.opened) == 1 and pl.revaluations == 1
    (a, b, w), = pl.opened
    ends = cmap.grid.xy_of_state(np.array([a, b]))
    assert sorted(ends[:, 0].tolist()) == [18.5, 20.5] and w == pytest.approx(2.0)
    after = float(pl.arr.distance([s], [pl.goal_state])[0, 0])
    assert after < before - 10.0  # through the door instead of round the building
    assert pl.replans >= 1
    assert pl._aim(xy).tolist() == [20.5, 10.5]  # the route now runs to the door
    # the same segments again teach nothing; switched off, sensing them is a no-op
    pl.sense(xy, np.zeros((0, 2)), 2, segs)
    assert pl.revaluations == 1
    off = AdaptivePlanner(cmap, task.goal, PlannerConfig().without("openings"))
    off.sense(xy, np.zeros((0, 2)), 1, segs)
    assert not off.opened and off.arr is cmap.arr


def test_a_ray_past_known_space_is_no_opening(deepmind):
    # a segment whose far end the training map reaches straight (no boundary crossed) adds nothing
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    pl = AdaptivePlanner(cmap, (15.5, 11.5), PlannerConfig())
    seg = np.array([[[5.0, 22.5], [12.0, 22.5]]])  # along a free row: 4.5 .. 13.5 m
    assert cmap.grid.is_free_xy(np.linspace(*seg[0], 30)).all()
    pl.sense(np.array([4.6, 22.5]), np.zeros((0, 2)), 0, seg)
    assert not pl.opened and pl.arr is cmap.arr


def test_on_by_default_off_in_the_paper_and_switchable():
    assert "openings" in EXTENSIONS and "openings" in KEPT
    assert PlannerConfig().openings and not PlannerConfig.paper().openings
    assert "openings" not in PlannerConfig().without("openings").extensions_on()
    assert "openings" in PlannerConfig.paper().with_extensions("openings").extensions_on()


def test_agents_with_openings_batched_equals_per_agent(deepmind, controller):
    cfg = SimConfig(n_maps=1, planner=PlannerConfig())
    task = deepmind.task("T5")
    a, ta = simulate_agents(deepmind, tasks=[task], n=6, seed=1, config=cfg,
                            controller=controller, batched=True)
    b, tb = simulate_agents(deepmind, tasks=[task], n=6, seed=1, config=cfg,
                            controller=controller, batched=False)
    assert a.equals(b)
    assert ta.equals(tb)


def test_a_door_subgoal_joins_what_lies_within_tau_of_either_side(deepmind, t5):
    # 20.7 m from the goal through the opened door (more than tau = 16 m), each side within tau:
    # only with door_subgoal does the plan lead through the door to the goal directly
    train, test, task = t5
    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    segs = opened_boundaries(test, train, np.array([[21.5, 10.5]]), 0.5)[0]
    xy = np.array([25.5, 10.5])
    routes = {}
    for on in (False, True):
        pl = AdaptivePlanner(cmap, task.goal, PlannerConfig(door_subgoal=on))
        pl.sense(np.array([21.5, 10.5]), np.zeros((0, 2)), 0, segs)
        pl.step(xy, 1.0, 1.0, 1)
        s = pl._state(xy)
        assert pl.arr.distance([s], [pl.goal_state])[0, 0] > float(cmap.graph.tau)
        routes[on] = list(pl.route)
    assert routes[True] == [-2] and routes[False] != [-2]
    assert "door_subgoal" in KEPT and PlannerConfig().door_subgoal
    assert not PlannerConfig.paper().door_subgoal
