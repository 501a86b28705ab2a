"""Map cache keys hold the code that made the map (issue 18): an edited SR / subgoal / graph
module never reads a map stored by the old code."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from snap_behav import cache
from snap_behav.catalog import load_venue
from snap_behav.cognition import cogmap
from snap_behav.cognition.cogmap import CognitiveMapConfig, build_cognitive_maps


@pytest.fixture(autouse=True)
def _tmp_cache(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV, str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_code_key_hashes_the_map_modules():
    key = cogmap.code_key()
    assert len(key) == 64 and int(key, 16) >= 0
    root = Path(cogmap.__file__).resolve().parent.parent
    assert all((root / name).is_file() for name in cogmap._MAP_CODE)
    assert "cognition/subgoals.py" in cogmap._MAP_CODE


def test_other_code_misses_the_stored_maps(_tmp_cache, monkeypatch):
    grid = load_venue("fourroom").grid()
    cfg = CognitiveMapConfig(k=10)
    first = build_cognitive_maps(grid, cfg, [0])[0]
    build_cognitive_maps(grid, cfg, [0])
    assert len(list((_tmp_cache / cogmap.MAP_KIND).glob("*.npz"))) == 1
    monkeypatch.setattr(cogmap, "code_key", lambda: "edited")
    again = build_cognitive_maps(grid, cfg, [0])[0]
    assert len(list((_tmp_cache / cogmap.MAP_KIND).glob("*.npz"))) == 2
    assert len(list((_tmp_cache / cogmap.FEATURES_KIND).glob("*.npz"))) <= 2
    np.testing.assert_array_equal(first.subgoals.states, again.subgoals.states)
