"""A run whose maps come from the disk cache does not import scikit-learn (issue 18: ~1.5 CPU-s
of every new process); the cache keys still carry its version."""

from __future__ import annotations

import subprocess
import sys


def test_simulate_import_leaves_sklearn_out():
    code = ("import sys; import snap_behav.agent.simulate, snap_behav.agent.batch, "
            "snap_behav.cognition.cogmap, snap_behav.cache as c; "
            "c.content_key('x', 1); "
            "print(sorted(m for m in ('sklearn', 'torch', 'scipy.stats') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


def test_cache_key_version_is_sklearns_own():
    import sklearn

    from snap_behav import cache

    assert cache._sklearn_version() == sklearn.__version__


def test_clustering_still_imports_what_it_needs():
    import numpy as np

    from snap_behav.cognition.subgoals import discover_subgoals
    from snap_behav.spatial.grid import GridMap

    free = np.ones((6, 14), dtype=bool)
    free[:, 7] = False
    free[2:4, 7] = True  # two rooms joined by a door
    grid = GridMap(free, cell_size=1.0)
    for kmeans in ("full", "minibatch"):  # KMeans and MiniBatchKMeans, imported when used
        sg = discover_subgoals(grid, k=2, seed=0, kmeans=kmeans)
        assert 1 <= len(sg.states) <= 2
        assert (np.asarray(sg.states) < grid.n_free).all()
