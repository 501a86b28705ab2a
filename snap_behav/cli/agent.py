"""``snap-behav train`` and ``snap-behav simulate``: the SNAP agent's controller and rollouts."""

from __future__ import annotations

import logging
import shlex
import sys
from pathlib import Path

import typer

from snap_behav.cli.app import app

log = logging.getLogger(__name__)


@app.command("train")
def train(
    layout: str = typer.Option("deepmind,fourroom,antmaze,fep", "--layout",
                               help="layout(s) to train on, comma-separated (shipped names/paths)"),
    timesteps: int = typer.Option(2_000_000, "--timesteps", help="PPO environment steps"),
    seed: int = typer.Option(0, "--seed", help="seed (targets, PPO init, warm start)"),
    out: Path = typer.Option(..., "--out", help="output folder"),
    resume: bool = typer.Option(False, "--resume", help="continue from OUT/checkpoint.pt"),
    bc_samples: int = typer.Option(60_000, "--bc-samples",
                                   help="behaviour-cloning warm-start pairs (0: pure PPO)"),
    n_per_world: int = typer.Option(16, "--n-per-world", help="parallel agents per layout"),
    incremental: bool = typer.Option(False, "--incremental",
                                     help="Algorithm 1: exploration episodes that grow SR, ARR,"
                                          " subgoals and graph (writes a log and Figures 5, 8, 9)"),
    episodes: int = typer.Option(20, "--episodes", help="--incremental: episodes per run"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
) -> None:
    """Train the goal-conditioned PPO controller (paper 3.3), or run Algorithm 1.

    Writes OUT/controller.safetensors (weights only, no pickle), OUT/checkpoint.pt and
    OUT/train_log.json.

    Example:  snap-behav train --layout deepmind,fourroom --timesteps 200000 --out runs/ctrl
    """
    from dataclasses import replace

    from snap_behav.agent.controller import TrainConfig, train_controller

    names = tuple(n.strip() for n in layout.split(",") if n.strip())
    command = "snap-behav " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    if incremental:
        from snap_behav.agent.incremental import IncrementalConfig, run_incremental

        run_incremental(names[0], IncrementalConfig(episodes=episodes, seed=seed), out,
                        progress=not quiet)
        typer.echo(f"wrote {out}")
        return
    cfg = replace(TrainConfig(), layouts=names, timesteps=timesteps, seed=seed,
                  bc_samples=bc_samples, n_per_world=n_per_world)
    train_controller(cfg, out, resume=resume, progress=not quiet, command=command)
    typer.echo(f"wrote {out / 'controller.safetensors'}")


@app.command("simulate")
def simulate(
    layout: str = typer.Option(..., "--layout", help="shipped layout name or layout file/folder"),
    tasks: str | None = typer.Option(None, "--tasks", help="task ids, e.g. T1,T3 (default all)"),
    n: int = typer.Option(100, "--n", help="agent instances (each runs every task once)"),
    seed: int = typer.Option(0, "--seed", help="seed: same seed, identical tables"),
    like: Path | None = typer.Option(None, "--like",
                                     help="a trajectories table: run its tasks from its "
                                          "per-trial starts"),
    study: str | None = typer.Option(None, "--study", help="study column (default snap-agent)"),
    controller: Path | None = typer.Option(None, "--controller",
                                           help="controller.safetensors (default: shipped)"),
    no_vector: bool = typer.Option(False, "--no-vector",
                                   help="ablation: topological navigation only"),
    out: Path = typer.Option(..., "--out", help="output FILE.parquet (+ FILE.trials.parquet)"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
) -> None:
    """Simulate the optimal SR/ARR SNAP agent (paper 5) and write the trajectories table.

    Example:  snap-behav simulate --layout deepmind --tasks T1,T3 --n 100 --seed 0 --out a.parquet
    """
    from dataclasses import replace

    from snap_behav.agent.controller import Controller
    from snap_behav.agent.simulate import SimConfig, simulate_agents, starts_like
    from snap_behav.catalog import load_venue
    from snap_behav.errors import UsageError
    from snap_behav.io.tables import read_trajectories, write_trajectories

    if not str(out).endswith(".parquet"):
        raise UsageError(f"--out: expected a FILE.parquet path, got {out}")
    venue = load_venue(layout)
    cfg = SimConfig()
    if study:
        cfg = replace(cfg, study=study)
    if no_vector:
        cfg = replace(cfg, planner=replace(cfg.planner, vector_navigation=False))
    starts = None
    task_list = venue.select(tasks)
    if like is not None:
        table, _, _ = read_trajectories(like)
        starts = starts_like(table, venue, source=str(like))
        if not tasks:
            task_list = tuple(t for t in venue.tasks if t.id in starts)
    ctrl = Controller.load(controller) if controller else None
    samples, trials = simulate_agents(venue, task_list, n=n, seed=seed, config=cfg,
                                      controller=ctrl, starts=starts, progress=not quiet)
    meta = {"generator": "snap-behav simulate", "layout": venue.name, "n": n, "seed": seed,
            "tasks": [t.id for t in task_list], "vector_navigation": not no_vector,
            "like": str(like) if like else None}
    write_trajectories(samples, out, trials, meta)
    typer.echo(f"wrote {out} ({len(trials)} trials)")
