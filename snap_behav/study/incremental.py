"""The Algorithm 1 study (paper 3.3-3.4, Figures 5, 8, 9): three runs of
:func:`~snap_behav.agent.incremental.incremental_learning` on one layout, and their files.

:func:`run_incremental` runs SR-entropy and SR-options with the planner and SR-entropy without
it (:data:`RUNS`), then writes the per-episode log, the settings, the figures and, when the
controller trains, each run's per-plan agent. ``snap-behav train --incremental`` calls it; the
algorithm itself (episodes, map updates, in-loop PPO, checkpoints) is
:mod:`snap_behav.agent.incremental`'s.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import pandas as pd

from snap_behav.agent.incremental import IncrementalConfig, incremental_learning
from snap_behav.agent.incremental_checkpoint import CheckpointConfig
from snap_behav.agent.world import EnvConfig

__all__ = ["RUNS", "run_incremental"]


#: The three runs of :func:`run_incremental` (Figures 5, 8, 9).
RUNS = {"sr-entropy": {"method": "sr-entropy", "planner": True},
        "sr-options": {"method": "sr-options", "planner": True},
        "sr-entropy, no planner": {"method": "sr-entropy", "planner": False}}


def run_incremental(layout: str, config: IncrementalConfig, out: str | Path,
                    progress: bool = False, env: EnvConfig | None = None,
                    checkpoint_every: int | None = None, resume: bool = False) -> pd.DataFrame:
    """Algorithm 1 for SR-entropy and SR-options, with and without the planner.

    Writes into ``out``: ``incremental_log.csv`` (all runs, ``run`` column),
    ``incremental_config.json``, Figures 5, 8, 9 (``fig5_arr_mse.png``,
    ``fig8_subgoal_methods.png``, ``fig9_planner.png``), ``fig_controller_success.png`` and, when
    the controller trains, each run's per-plan agent ``<run>/`` (run names made safe by
    :func:`~snap_behav.io.safe.safe_filename`): ``controller.safetensors``, ``knowledge.npz``
    and ``agent.json`` (:class:`~snap_behav.agent.perplan.PlanAgent`; it runs on this plan
    only). ``env`` sets the observation of a ``scratch`` controller (``"paper"``: the paper's).

    ``checkpoint_every`` saves each run every that many episodes (and after its last) into
    ``out/checkpoints/<run>/`` (:mod:`~snap_behav.agent.incremental_checkpoint`, no pickle);
    ``resume`` continues every run that has a checkpoint there (saving every
    ``checkpoint_every`` episodes, default 1) and starts the others afresh; a finished run is
    restored without a new episode. ``config.episodes`` may be larger than the first sitting's.

    Parameters
    ----------
    layout
        A layout name or file (one plan).
    config
        :class:`~snap_behav.agent.incremental.IncrementalConfig`; each run of :data:`RUNS`
        overrides its ``method`` and ``planner`` (:meth:`~snap_behav.agent.incremental.
        IncrementalConfig.updated`).
    out
        The output folder.
    progress
        A progress bar over the runs (off without a terminal).
    env
        Environment settings (the observation of a ``scratch`` controller).
    checkpoint_every, resume
        See above.

    Returns
    -------
    pandas.DataFrame
        The log of the three runs (:data:`~snap_behav.agent.incremental.LOG_COLUMNS`, ``run``,
        ``layout``), as written to ``incremental_log.csv``.

    Examples
    --------
    >>> from snap_behav.agent.incremental import IncrementalConfig
    >>> from snap_behav.study.incremental import run_incremental
    >>> cfg = IncrementalConfig(episodes=2, max_steps=80, ppo_steps=64).updated(k=8)
    >>> log = run_incremental("fourroom", cfg, "runs/alg1")  # doctest: +SKIP
    >>> sorted(log["run"].unique())  # doctest: +SKIP
    ['sr-entropy', 'sr-entropy, no planner', 'sr-options']
    """
    from snap_behav.io.safe import atomic_path, safe_child
    from snap_behav.plots.agent import plot_arr_mse, plot_controller_success, plot_learning_curves
    from snap_behav.plots.base import save_figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    logs = []
    items = list(RUNS.items())
    if progress:
        from tqdm import tqdm

        items = tqdm(items, desc=f"Algorithm 1 {layout}", unit="run", disable=None)  # no TTY: off
    from snap_behav.agent.incremental_checkpoint import (
        POINTER,
        CheckpointError,
        has_checkpoint,
    )

    ck_root = out / "checkpoints"
    if resume and not any(has_checkpoint(safe_child(ck_root, name)) for name in RUNS):
        raise CheckpointError("no checkpoint to resume from (expected checkpoints/<run>/"
                              f"{POINTER}, written by train --incremental --checkpoint-every)",
                              source=ck_root, field="current")
    for name, overrides in items:
        run_cfg = config.updated(**overrides)
        ck = None
        if checkpoint_every is not None or resume:
            folder = safe_child(ck_root, name)
            ck = CheckpointConfig(folder, 1 if checkpoint_every is None else checkpoint_every,
                                  resume=resume and has_checkpoint(folder))
        res = incremental_learning(layout, run_cfg, env=env, checkpoint=ck)
        logs.append(res.log.assign(run=name, layout=str(layout)))
        if config.train_controller:
            from snap_behav.agent.perplan import PlanAgent

            PlanAgent(res.controller, res.knowledge, run_cfg,
                      res.controller.env_config(env)).save(safe_child(out, name))
    log = pd.concat(logs, ignore_index=True)
    with atomic_path(out / "incremental_log.csv") as tmp:
        log.to_csv(tmp, index=False)
    with atomic_path(out / "incremental_config.json") as tmp:
        tmp.write_text(json.dumps(asdict(config), indent=1))
    sel = log[log.run.isin(["sr-entropy", "sr-options"])]
    save_figure(plot_arr_mse(sel).figure, out / "fig5_arr_mse.png")
    save_figure(plot_learning_curves(sel, "Figure 8: subgoal methods"),
                out / "fig8_subgoal_methods.png")
    sel = log[log.run.isin(["sr-entropy", "sr-entropy, no planner"])]
    save_figure(plot_learning_curves(sel, "Figure 9: with / without planner"),
                out / "fig9_planner.png")
    save_figure(plot_controller_success(log).figure, out / "fig_controller_success.png")
    return log

