"""The goal cone (planner extension ``goal_cone``): a boundary lies towards the goal only when
every heading near the goal's is blocked."""

import math

import numpy as np
import pytest

from snap_behav.agent.navigator import percepts
from snap_behav.agent.planner import EXTENSIONS, PlannerConfig
from snap_behav.agent.world import NavWorld
from snap_behav.layouts.ascii import parse_ascii

# a wall at x = 7..8 with an opening at y = 1..3 (the two rows above the bottom wall)
MAP = """\
##############
#......#.....#
#......#.....#
#......#.....#
#......#.....#
#......#.....#
#......#.....#
#............#
#............#
##############
"""
GOAL = np.array([12.5, 8.5])


@pytest.fixture(scope="module")
def world():
    return NavWorld(parse_ascii(MAP, source="jamb.txt"))


def _goal_signal(world, p, cone):
    p = np.asarray(p, float)
    return percepts(world, p, GOAL, np.tile(GOAL, (len(p), 1)), 4.5, cone)[1]


def test_jamb_on_the_line_blocks_only_without_the_cone(world):
    # at the opening's top edge the line to the goal (45 deg) clips the jamb 0.5 m away;
    # 30 deg lower the way through the opening is clear
    threshold = PlannerConfig().switch_on
    plain = _goal_signal(world, [[6.6, 3.1]], 0.0)[0]
    coned = _goal_signal(world, [[6.6, 3.1]], math.radians(30))[0]
    assert plain > threshold > coned


def test_a_wall_with_no_opening_near_the_heading_still_blocks(world):
    threshold = PlannerConfig().switch_on
    assert _goal_signal(world, [[6.5, 6.0]], math.radians(30))[0] > threshold


def test_the_cone_only_lowers_the_signal_and_more_cone_lowers_it_more(world):
    rng = np.random.default_rng(3)
    states = rng.integers(0, world.grid.n_free, 200)
    p = world.random_free_points(rng, states)
    s0 = _goal_signal(world, p, 0.0)
    s15 = _goal_signal(world, p, math.radians(15))
    s30 = _goal_signal(world, p, math.radians(30))
    assert np.all(s15 <= s0) and np.all(s30 <= s15)
    assert np.any(s30 < s0)


def test_extension_is_named_off_in_the_paper_and_on_by_default():
    assert EXTENSIONS["goal_cone"].on == {"goal_cone": pytest.approx(math.radians(30))}
    assert PlannerConfig.paper().goal_cone == 0.0
    assert PlannerConfig().goal_cone == pytest.approx(math.radians(30))
    assert "goal_cone" not in PlannerConfig().without("goal_cone").extensions_on()
