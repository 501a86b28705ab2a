"""benchmarks/bench_simulate.py's budget (issue 18): the batched rollouts' CPU by part, on a
tiny run; the timed functions are put back afterwards and the rollouts do not change."""

import pytest

from snap_behav.agent import batch, navigator, planner
from snap_behav.agent.policy import Controller
from snap_behav.agent.simulate import simulate_agents
from snap_behav.agent.world import NavWorld
from snap_behav.cognition.gridcells import GridVectorReadout
from tests.conftest import load_benchmark


@pytest.fixture(scope="module")
def bench():
    return load_benchmark("bench_simulate")


def test_the_budget_parts_add_up_and_leave_the_code_as_it_was(bench, open_room, controller):
    spots = [(Controller, "act"), (GridVectorReadout, "decode"), (NavWorld, "observe"),
             (batch.BatchPlanner, "_quiet"), (planner.AdaptivePlanner, "step"),
             (planner.AdaptivePlanner, "sense"), (navigator, "sensed_changes"),
             (navigator, "percepts"), (navigator.Steps, "move")]
    before = [getattr(o, a) for o, a in spots]
    ref = simulate_agents(open_room, n=5, seed=2, controller=controller)
    parts = bench.budget([open_room], controller, 5)
    assert [getattr(o, a) for o, a in spots] == before
    assert batch.sensed_changes is navigator.sensed_changes
    assert len(parts) == len(spots) + 1
    # every part took time except those the open room never asks for (no changed boundary)
    assert parts["controller forward (quarter-turn mean)"] > 0
    assert parts["grid-cell goal vector read-out"] > 0
    assert parts["planner: sensed changes (revaluation, openings)"] == 0
    assert all(v >= 0 for k, v in parts.items() if k != "the rest (loop, noise, tables)")
    again = simulate_agents(open_room, n=5, seed=2, controller=controller)
    assert again[0].equals(ref[0]) and again[1].equals(ref[1])
