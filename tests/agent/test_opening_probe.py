"""Opening probe (planner extension ``opening_probe``): in topological navigation, the end of an
opened ray in space that was wall in the training map is walked to when the straight way through
it beats the known one, and the agent looks again from there."""

from dataclasses import replace

import numpy as np
import pytest

from snap_behav.agent.navigator import opened_boundaries
from snap_behav.agent.planner import (
    EXTENSIONS,
    KEPT,
    PROBE,
    TOPOLOGICAL,
    AdaptivePlanner,
    PlannerConfig,
)
from snap_behav.agent.simulate import SimConfig, agent_maps, simulate_agents
from snap_behav.agent.world import NavWorld
from snap_behav.catalog import Venue
from snap_behav.layouts.ascii import parse_ascii
from snap_behav.layouts.tasks import Task
from tests.agent.test_opening_sight import PLAN

BESIDE = np.array([10.5, 18.0])  # in the north street, beside the passage's mouth (x 8-10)
GOAL = (9.5, 2.5)  # in the south street below it: 29 m by the west side, 17 m by the passage


@pytest.fixture(scope="module")
def setup():
    train = parse_ascii(PLAN, source="passage.txt")
    test = replace(train, doors=tuple(replace(d, is_open=True) for d in train.doors))
    venue = Venue(train, (Task("C1", tuple(BESIDE), GOAL, time_limit=60.0, kind="shortcut",
                               doors_opened=("passage",)),))
    cmap = agent_maps(venue, SimConfig(n_maps=1), 0)[0]
    return venue, cmap, NavWorld(train), NavWorld(test)


def _sensed(setup, config):
    _, cmap, train, test = setup
    pl = AdaptivePlanner(cmap, GOAL, config)
    pl.step(BESIDE, 1.0, 1.0, 0)  # a boundary towards the goal: topological navigation
    assert pl.mode == TOPOLOGICAL
    segs = opened_boundaries(test, train, BESIDE[None], config.revalue_margin)[0]
    assert len(segs)  # the rays into the passage's mouth see past the old wall ...
    pl.sense(BESIDE, np.zeros((0, 2)), 1, segs)
    return pl


def test_without_it_the_passage_seen_aslant_teaches_nothing(setup):
    pl = _sensed(setup, PlannerConfig().without("opening_probe"))
    # ... but no ray runs down it to a training state: no link, no probe
    assert not pl.opened and pl.probe is None and pl.mode == TOPOLOGICAL


def test_the_agent_walks_into_the_new_space_and_the_probe_ends_there(setup):
    pl = _sensed(setup, PlannerConfig().with_extensions("opening_probe"))
    assert pl.mode == PROBE and pl.probes == 1
    q = pl.probe.copy()
    assert 8.0 < q[0] < 10.0 and 3.0 < q[1] < 17.0  # inside the passage (wall in training)
    assert pl.grid.state_of_xy(q[None])[0] < 0
    # the straight way through q is the shorter one, and q is nearer the goal
    assert np.hypot(*(q - GOAL)) <= np.hypot(*(BESIDE - GOAL)) - 2.0
    assert pl.step(BESIDE, 1.0, 1.0, 2).tolist() == q.tolist()  # the controller's target
    # at q the probe ends and the step decides afresh (here: the graph, the signal is high)
    out = pl.step(q, 1.0, 1.0, 3)
    assert pl.probe is None and pl.mode == TOPOLOGICAL and out.tolist() != q.tolist()
    assert len(pl.probed) == 1
    # the same place is not probed twice
    _, _, train, test = setup
    pl.sense(BESIDE, np.zeros((0, 2)), 4,
             opened_boundaries(test, train, BESIDE[None], pl.config.revalue_margin)[0])
    assert pl.probe is None and pl.probes == 1


def test_a_walk_that_makes_no_progress_is_given_up(setup):
    pl = _sensed(setup, PlannerConfig().with_extensions("opening_probe"))
    q = pl.probe.copy()
    for t in range(2, 40):  # the agent does not move: an RPE of the walk
        pl.step(BESIDE, 1.0, 1.0, t)
        if pl.probe is None:
            break
    assert pl.probe is None and pl.probed[0].tolist() == q.tolist()
    assert t - 2 <= 2.0 / (0.5 * 0.5) + 1  # rpe_threshold / (efficiency x step length)


def test_agents_that_probe_take_the_passage_and_batched_equals_per_agent(setup):
    venue = setup[0]
    out = {}
    for name, cfg in (("off", PlannerConfig().without("opening_probe")),
                      ("on", PlannerConfig())):
        sim = SimConfig(n_maps=1, planner=cfg)
        a, ta = simulate_agents(venue, n=4, seed=3, config=sim, batched=True)
        b, tb = simulate_agents(venue, n=4, seed=3, config=sim, batched=False)
        assert a.equals(b) and ta.equals(tb)
        out[name] = ta
    assert out["on"].reached_goal.all()
    assert out["on"].path_length.median() < 22.0 < out["off"].path_length.median()


def test_is_a_named_extension_on_by_default_and_off_in_the_paper():
    assert PlannerConfig().opening_probe == EXTENSIONS["opening_probe"].on["opening_probe"] == 2.0
    assert "opening_probe" in KEPT and "opening_probe" in PlannerConfig().extensions_on()
    assert PlannerConfig.paper().opening_probe is None
    assert "opening_probe" not in PlannerConfig().without("opening_probe").extensions_on()
