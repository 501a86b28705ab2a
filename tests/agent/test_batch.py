"""Batched rollouts (issue 18): the planners stepped together and the noise drawn ahead give
the per-agent loop's trajectory tables, byte for byte."""

import io
import logging

import numpy as np
import pytest

from snap_behav.agent import batch
from snap_behav.agent.simulate import simulate_agents
from snap_behav.catalog import load_venue


def _bytes(samples, trials) -> tuple[bytes, bytes]:
    out = []
    for df in (samples, trials):
        buf = io.BytesIO()
        df.to_parquet(buf)
        out.append(buf.getvalue())
    return out[0], out[1]


def _both(venue, tasks, n, controller, monkeypatch, **kw):
    stats = []
    real = batch.run_agents_batched

    def counted(*a, **k):
        r = real(*a, **k)
        stats.append(r.planner_steps)
        return r

    monkeypatch.setattr("snap_behav.agent.simulate.run_agents_batched", counted)
    one = simulate_agents(venue, tasks, n=n, seed=3, controller=controller, batched=False, **kw)
    two = simulate_agents(venue, tasks, n=n, seed=3, controller=controller, batched=True, **kw)
    return one, two, stats


@pytest.fixture
def mirrored(monkeypatch):
    """The batched planner on, whatever the planner's source digest is right now (the
    identity itself is what these tests check)."""
    monkeypatch.setattr(batch, "MIRROR_SHA256", batch.mirror_source_sha256())


@pytest.mark.parametrize("venue_name, task_ids, n", [
    ("deepmind", ("T1", "T5"), 12),
    ("gen:office:2002", ("D1", "C1"), 8),
])
def test_batched_rollouts_give_the_same_bytes(venue_name, task_ids, n, controller, mirrored,
                                              monkeypatch):
    venue = load_venue(venue_name)
    tasks = [t for t in venue.tasks if t.id in task_ids]
    (s1, t1), (s2, t2), stats = _both(venue, tasks, n, controller, monkeypatch)
    assert _bytes(s1, t1) == _bytes(s2, t2)
    quiet = sum(q for q, _ in stats)
    events = sum(e for _, e in stats)
    # the array path did most steps, the planners' own step the rest
    assert quiet > events > 0
    assert quiet + events == int(t2["steps"].sum())


def test_deterministic_rollouts_give_the_same_bytes(controller, mirrored, monkeypatch):
    from snap_behav.agent.simulate import SimConfig

    venue = load_venue("deepmind")
    tasks = [t for t in venue.tasks if t.id == "T3"]
    (s1, t1), (s2, t2), _ = _both(venue, tasks, 6, controller, monkeypatch,
                                  config=SimConfig(deterministic=True))
    assert _bytes(s1, t1) == _bytes(s2, t2)


def test_a_changed_planner_step_runs_per_agent_with_the_same_bytes(controller, monkeypatch,
                                                                   caplog):
    monkeypatch.setattr(batch, "MIRROR_SHA256", "0" * 64)
    batch._WARNED.clear()
    venue = load_venue("deepmind")
    tasks = [t for t in venue.tasks if t.id == "T5"]
    with caplog.at_level(logging.WARNING, logger="snap_behav.agent.batch"):
        (s1, t1), (s2, t2), stats = _both(venue, tasks, 6, controller, monkeypatch)
    assert _bytes(s1, t1) == _bytes(s2, t2)
    assert all(q == 0 for q, _ in stats)  # every step was the planner's own
    assert "every planner step runs per agent" in caplog.text


def test_the_mirror_matches_the_planner_source():
    """Tripwire: AdaptivePlanner.step / _aim / _state changed. Check BatchPlanner._quiet against
    the new code (the byte tests above must pass), then set batch.MIRROR_SHA256 to
    batch.mirror_source_sha256()."""
    assert batch.mirror_source_sha256() == batch.MIRROR_SHA256


def test_noise_drawn_ahead_is_the_noise_drawn_per_step():
    # the property the batched path rests on: a generator's normals in one call are the same
    # numbers as in many smaller calls, in order
    a = np.random.default_rng([0, 1, 2])
    b = np.random.default_rng([0, 1, 2])
    ahead = a.standard_normal((5, 2 * 36 + 2))
    for row in ahead:
        assert row[:72].tobytes() == b.standard_normal((2, 36)).tobytes()
        assert row[72:].tobytes() == b.standard_normal(2).tobytes()


def test_goal_vector_refuses_noise_of_the_wrong_shape():
    from snap_behav.agent.world import NavWorld

    world = NavWorld(load_venue("deepmind").layout)
    xy = np.array([[10.0, 10.0], [12.0, 10.0]])
    with pytest.raises(ValueError, match="noise of shape"):
        world.goal_vector(xy, xy + 1.0, noise=np.zeros((2, 3, world.gc.n_cells)))


def test_shared_plans_are_searched_once_and_change_nothing(controller, mirrored, monkeypatch):
    from snap_behav.agent import planner as planner_mod

    searched = []
    real = planner_mod.AdaptivePlanner._search

    def counted(self, xy):
        searched.append(1)
        return real(self, xy)

    monkeypatch.setattr(planner_mod.AdaptivePlanner, "_search", counted)
    venue = load_venue("deepmind")
    tasks = [t for t in venue.tasks if t.id in ("T1", "T5")]
    shared = simulate_agents(venue, tasks, n=12, seed=3, controller=controller)
    n_shared = len(searched)
    searched.clear()
    # an ARR the batch cannot vouch for: every planner searches every plan itself
    monkeypatch.setattr(batch, "OptimalARR", type("Learning", (), {}))
    own = simulate_agents(venue, tasks, n=12, seed=3, controller=controller)
    assert _bytes(*shared) == _bytes(*own)
    assert int(shared[1]["replans"].sum()) > 0
    assert 0 < n_shared < len(searched)


def test_a_plan_is_shared_only_while_the_planner_removed_nothing(controller):
    from snap_behav.agent.planner import AdaptivePlanner
    from snap_behav.agent.simulate import SimConfig, agent_maps

    venue = load_venue("deepmind")
    cmap = agent_maps(venue, SimConfig(), 0)[0]
    task = venue.tasks[0]
    p = AdaptivePlanner(cmap, task.goal)
    xy = np.asarray(task.start, float)
    assert p._shared_key(xy) is None  # nothing shared unless the batch sets it
    p.shared_plans = {}
    assert p._shared_key(xy) == ("state", p._state(xy))
    p.leg_bans = {0}
    assert p._shared_key(xy) is None  # a banned hop from here: this agent's own route
    p.origin = 3
    assert p._shared_key(xy) == ("subgoal", 3)
    p.edges_removed = 1
    assert p._shared_key(xy) is None
    p.edges_removed, p.goal_bans = 0, {2}
    assert p._shared_key(xy) is None
    # a shared route is the one the planner finds itself
    q = AdaptivePlanner(cmap, task.goal)
    q.shared_plans = {}
    q.step(xy, 1.0, 1.0, 0)  # the BVCs see a boundary towards the goal: topological
    r = AdaptivePlanner(cmap, task.goal)
    r.step(xy, 1.0, 1.0, 0)
    assert q.shared_plans and q.target_node == r.target_node and q.route == r.route


def test_per_agent_look_ups_beyond_the_table_limit_give_the_same_bytes(controller, mirrored,
                                                                        monkeypatch):
    # a large plan's agents: no stacked ARR rows, no route-aim table (look-ups per agent)
    monkeypatch.setattr(batch, "MAX_TABLE", 1)
    seen = []
    real = batch.BatchPlanner.__init__

    def init(self, planners):
        real(self, planners)
        seen.append((self._R is None, set(self._slot.tolist())))

    monkeypatch.setattr(batch.BatchPlanner, "__init__", init)
    venue = load_venue("deepmind")
    tasks = [t for t in venue.tasks if t.id == "T5"]
    (s1, t1), (s2, t2), stats = _both(venue, tasks, 8, controller, monkeypatch)
    assert _bytes(s1, t1) == _bytes(s2, t2)
    assert seen and all(no_rows and slots <= {-1, -2} for no_rows, slots in seen)
    assert sum(q for q, _ in stats) > 0


def test_a_route_aim_slot_outlives_the_route_its_planner_dropped(deepmind, controller):
    # revaluation gives a planner a new RouteAim; the slot table is keyed by id(route), so the
    # dropped route must stay alive or a new route could take its id and read its aims
    from snap_behav.agent.planner import AdaptivePlanner, PlannerConfig
    from snap_behav.agent.route import RouteAim
    from snap_behav.agent.simulate import SimConfig, agent_maps

    cmap = agent_maps(deepmind, SimConfig(), 0)[0]
    bp = batch.BatchPlanner([AdaptivePlanner(cmap, deepmind.task("T3").goal, PlannerConfig())
                             for _ in range(4)])
    first = RouteAim(cmap.grid, cmap.arr)
    slot = bp._aim_slot(first, 7)
    del first
    later = [RouteAim(cmap.grid, cmap.arr) for _ in range(20)]
    assert all(bp._aim_slot(r, 7) != slot for r in later)


@pytest.mark.slow
def test_revaluing_agents_batched_give_the_per_agent_bytes(deepmind, controller, mirrored,
                                                           monkeypatch):
    # deepmind T3 at the study's 100 agents: revaluing planners drop their route aims many
    # times (a stale id once gave one agent another route's aims)
    task = deepmind.task("T3")
    (s1, t1), (s2, t2), _ = _both(deepmind, [task], 100, controller, monkeypatch)
    assert (t2["revaluations"] > 0).mean() > 0.5
    assert _bytes(s1, t1) == _bytes(s2, t2)
