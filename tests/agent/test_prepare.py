"""simulate.prepare (issue 18): every map and world a study needs, built before its rollouts
(a process forks its workers after it); the rollouts then build nothing and give the same
bytes as a run that built its own."""

import io

import pytest

from snap_behav.agent import simulate as sim
from snap_behav.cognition import cogmap


def _bytes(samples, trials) -> bytes:
    out = b""
    for df in (samples, trials):
        buf = io.BytesIO()
        df.to_parquet(buf)
        out += buf.getvalue()
    return out


def test_prepared_run_builds_nothing_and_gives_the_same_bytes(deepmind, controller,
                                                              monkeypatch):
    cfg = sim.SimConfig(n_maps=2)
    tasks = deepmind.select("T1,T3")
    sim.clear_caches()
    own = _bytes(*sim.simulate_agents(deepmind, tasks, n=4, seed=2, config=cfg,
                                      controller=controller))
    sim.clear_caches()
    sim.prepare([deepmind], cfg, seed=2, controller=controller)

    def refuse(*a, **k):
        raise AssertionError("built after prepare")

    monkeypatch.setattr(cogmap, "build_cognitive_maps", refuse)
    monkeypatch.setattr(sim, "NavWorld", refuse)
    got = _bytes(*sim.simulate_agents(deepmind, tasks, n=4, seed=2, config=cfg,
                                      controller=controller))
    assert got == own
    # a seed prepare did not see still builds its maps (the guard above works)
    with pytest.raises(AssertionError, match="built after prepare"):
        sim.simulate_agents(deepmind, tasks, n=1, seed=3, config=cfg, controller=controller)
    sim.clear_caches()
