"""Algorithm 1 (incremental learning), a small setting."""

import numpy as np

from snap_behav.agent.incremental import IncrementalConfig, incremental_log


def test_incremental_log_small_run(controller):
    cfg = IncrementalConfig(episodes=3, max_steps=150, k=8, seed=0)
    log = incremental_log("fourroom", cfg, controller=controller)
    assert list(log["episode"]) == [0, 1, 2]
    assert {"success", "cumulative_reward", "length", "arr_mse"} <= set(log.columns)
    # experience brings the ARR towards the optimal one
    assert log["arr_mse"].iloc[-1] < log["arr_mse"].iloc[0]
    assert np.isfinite(log["cumulative_reward"]).all()
    assert log["n_visited"].is_monotonic_increasing
    again = incremental_log("fourroom", cfg, controller=controller)
    assert log.equals(again)
