"""Opening sight (planner extension ``opening_sight``): an opened ray that reaches the BVCs'
range is followed on through the test-time layout, so ``openings`` joins the two ends of a new
passage longer than that range."""

from dataclasses import replace

import numpy as np
import pytest

from snap_behav.agent.navigator import opened_boundaries
from snap_behav.agent.planner import EXTENSIONS, AdaptivePlanner, PlannerConfig
from snap_behav.agent.simulate import SimConfig, agent_maps
from snap_behav.agent.world import NavWorld
from snap_behav.catalog import Venue
from snap_behav.layouts.ascii import parse_ascii
from tests.conftest import ascii_plan

# two streets (y 17-19 and 1-3) joined only down the west side (x 1-3); a passage 2 m wide and
# 14 m long (x 8-10, y 3-17) through the block between them opens at test time
BLOCK = "#..#####DD#########\n" * 14
PLAN = ascii_plan("passage", D="role: door, name: passage, open: false", rows=(
    "###################\n" + "#.................#\n" * 2 + BLOCK
    + "#.................#\n" * 2 + "###################\n"))
ABOVE = np.array([[9.0, 17.5]])  # in the north street, at the passage's mouth


@pytest.fixture(scope="module")
def worlds():
    train = parse_ascii(PLAN, source="passage.txt")
    test = replace(train, doors=tuple(replace(d, is_open=True) for d in train.doors))
    return Venue(train, ()), NavWorld(train), NavWorld(test)


def _south(segs):
    """The segment of the ray pointing straight down the passage."""
    d = segs[:, 1] - segs[:, 0]
    k = np.argmin(np.abs(np.arctan2(d[:, 1], d[:, 0]) + np.pi / 2))
    return segs[k]


def test_the_ray_down_the_passage_ends_at_the_range_or_at_the_far_wall(worlds):
    _, train, test = worlds
    short = _south(opened_boundaries(test, train, ABOVE, 0.5)[0])
    far = _south(opened_boundaries(test, train, ABOVE, 0.5, sight=100.0)[0])
    assert short[0] == pytest.approx(far[0])  # both start before the old boundary (y 17)
    assert short[0, 1] == pytest.approx(17.1, abs=0.3)
    assert short[1, 1] == pytest.approx(17.5 - 9.0, abs=0.3)  # the BVCs' range: in the passage
    assert far[1, 1] == pytest.approx(1.0, abs=0.3)  # the south street's far wall
    # sight past what the test-time layout holds adds nothing: the same wall at 30 m
    assert _south(opened_boundaries(test, train, ABOVE, 0.5, sight=30.0)[0]) == pytest.approx(far)
    # and nothing opened, nothing seen
    assert len(opened_boundaries(train, train, ABOVE, 0.5, sight=100.0)[0]) == 0


def test_only_with_sight_does_sensing_the_passage_join_the_two_streets(worlds):
    venue, train, test = worlds
    cmap = agent_maps(venue, SimConfig(n_maps=1), 0)[0]
    goal = (9.5, 2.5)
    out = {}
    for sight in (None, 100.0):
        cfg = replace(PlannerConfig(), opening_sight=sight)
        pl = AdaptivePlanner(cmap, goal, cfg)
        s = pl._state(ABOVE[0])
        before = float(pl.arr.distance([s], [pl.goal_state])[0, 0])
        segs = opened_boundaries(test, train, ABOVE, cfg.revalue_margin, cfg.opening_sight)[0]
        pl.sense(ABOVE[0], np.zeros((0, 2)), 0, segs)
        out[sight] = (before, float(pl.arr.distance([s], [pl.goal_state])[0, 0]), pl.opened)
    before, after, opened = out[None]
    assert not opened and after == before  # no training state within 9 m: no link
    before, after, opened = out[100.0]
    assert before > 28.0  # round by the west side
    # down the passage: the 15 m link from (8.5, 17.5) to (8.5, 2.5) and a cell either side
    assert after == pytest.approx(17.0)
    (a, b, w), = opened
    assert sorted(cmap.grid.xy_of_state(np.array([a, b]))[:, 1].tolist()) == [2.5, 17.5]
    assert w == pytest.approx(15.0)


def test_is_a_named_extension_off_by_default():
    e = EXTENSIONS["opening_sight"]
    assert PlannerConfig().opening_sight is None
    assert PlannerConfig().with_extensions("opening_sight").opening_sight == e.on["opening_sight"]
    assert "opening_sight" not in PlannerConfig().extensions_on()
