"""CognitiveMapConfig checks its own values (issue 17: one owner per value) and resolves k."""

import pytest

from snap_behav.cognition.cogmap import CognitiveMapConfig
from snap_behav.cognition.subgoals import subgoal_count
from snap_behav.errors import ConfigError, InputError


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"k": 0}, "k"), ({"k": 2.5}, "k"), ({"k": "many"}, "k"), ({"k": True}, "k"),
    ({"gamma": 1.0}, "gamma"), ({"gamma": 0.0}, "gamma"), ({"gamma": float("nan")}, "gamma"),
    ({"lam": 0.0}, "lam"), ({"tau": -1.0}, "tau"), ({"tau": "near"}, "tau"),
    ({"method": "k-means"}, "method"), ({"seed": 1.5}, "seed"), ({"embedding_dim": 0},
                                                                  "embedding_dim"),
])
def test_bad_values_name_their_field(kwargs, field):
    with pytest.raises(ConfigError, match=f"field '{field}'") as info:
        CognitiveMapConfig(**kwargs)
    # one error type for the CLI (InputError) and for callers that caught ValueError before
    assert isinstance(info.value, InputError) and isinstance(info.value, ValueError)
    assert info.value.field == field


def test_good_values_pass():
    for kw in ({}, {"k": "auto"}, {"tau": "los"}, {"tau": 12}, {"method": "sr-options"},
               {"embedding_dim": 8}, {"gamma": 0.5, "lam": 0.2}):
        CognitiveMapConfig(**kw)


def test_auto_k_follows_the_plan_size():
    cfg = CognitiveMapConfig(k="auto", tau=16.0)
    for n in (100, 599, 1964, 10_000):
        got = cfg.for_grid(n)
        assert got.k == subgoal_count(n) and got.tau == 16.0
    fixed = CognitiveMapConfig(k=10)
    assert fixed.for_grid(599) is fixed
