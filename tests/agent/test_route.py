"""The controller's aim on a topological leg: the remembered route, string-pulled."""

import numpy as np
import pytest

from snap_behav.agent.route import RouteAim, route_aim_for
from snap_behav.catalog import load_venue
from snap_behav.cognition.arr import OptimalARR
from snap_behav.spatial.paths import line_of_sight


@pytest.fixture(scope="module")
def fourroom():
    grid = load_venue("fourroom").grid()
    return grid, RouteAim(grid, OptimalARR(grid))


def test_a_visible_target_is_aimed_at_directly(fourroom):
    grid, ra = fourroom
    a, b = (int(grid.state_of_xy(np.array([p]))[0]) for p in ([1.5, 1.5], [4.5, 3.5]))
    assert line_of_sight(grid, grid.xy_of_state(a), grid.xy_of_state(b))
    target = np.array([4.6, 3.4])  # not a cell centre: the target itself is returned
    np.testing.assert_allclose(ra.aim(grid.xy_of_state(a), a, b, target), target)


def test_aims_lie_on_the_route_in_sight_and_make_progress(fourroom):
    grid, ra = fourroom
    arr = ra.arr
    xy = grid.xy_of_state(np.arange(grid.n_free))
    rng = np.random.default_rng(3)
    behind_a_wall = 0
    for _ in range(150):
        s, t = (int(v) for v in rng.choice(grid.n_free, 2, replace=False))
        a = ra.aim_state(s, t)
        d = lambda u, v: float(np.asarray(arr.distance([u], [v])).ravel()[0])  # noqa: E731
        # on a shortest route of the training map, strictly closer to the target
        assert d(s, a) + d(a, t) == pytest.approx(d(s, t), abs=1e-9)
        assert d(a, t) < d(s, t)
        # in straight line of sight from the state's centre (with the clearance)
        assert line_of_sight(grid, xy[s], xy[a], clearance=ra.clearance)
        if not line_of_sight(grid, xy[s], xy[t], clearance=ra.clearance):
            behind_a_wall += 1
            assert a != t  # never through a wall
    assert behind_a_wall >= 30  # the property was exercised on targets round corners


def test_an_aim_round_a_doorway_stops_at_the_corner(fourroom):
    grid, ra = fourroom
    # from the bottom-left room to the top-right room, two doorways on the way
    s = int(grid.state_of_xy(np.array([[1.5, 1.5]]))[0])
    t = int(grid.state_of_xy(np.array([[10.5, 10.5]]))[0])
    a = grid.xy_of_state(ra.aim_state(s, t))
    assert not (a[0] > 6.5 and a[1] > 5.5)  # never in the target room, behind two corners
    assert ra.aim_state(s, t) != s


def test_agents_of_a_map_share_its_route_aim_unless_the_arr_learns(deepmind):
    from dataclasses import replace

    from snap_behav.agent.simulate import SimConfig, agent_maps
    from snap_behav.cognition.arr import ARR

    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    assert route_aim_for(cmap) is route_aim_for(cmap)  # the optimal ARR never changes
    learning = replace(cmap, arr=ARR(cmap.grid.n_free))
    assert route_aim_for(learning) is not route_aim_for(learning)


def test_without_a_remembered_route_the_target_itself_is_aimed_at(fourroom):
    from snap_behav.cognition.arr import ARR

    grid, _ = fourroom
    ra = RouteAim(grid, ARR(grid.n_free))  # nothing learnt yet: no distances
    s, t = 0, grid.n_free - 1
    target = grid.xy_of_state(t)
    np.testing.assert_allclose(ra.aim(grid.xy_of_state(s), s, t, target), target)
