"""``snap-behav train`` and ``snap-behav simulate``: the SNAP agent's controller and rollouts."""

from __future__ import annotations

import logging
import shlex
import sys
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.cli.caps import capped
from snap_behav.cli.options import ENGINE, SCHEDULER, WORKERS

log = logging.getLogger(__name__)


@app.command("train")
def train(
    layout: str | None = typer.Option(
        None, "--layout",
        help="layout(s) to train on as well, comma-separated (shipped names, paths, "
             "gen:KIND:SEED) [default: none; --incremental: one layout, deepmind]"),
    suite: str = typer.Option(
        "train", "--suite",
        help="generated plans to train on (a suite of snap_behav/layouts/suites.yaml; 'none': "
             "only --layout)"),
    observation: str | None = typer.Option(
        None, "--observation",
        help="portable (grid-cell goal vector + BVCs: transfers to new plans) or paper "
             "(Eq. 7 code + location + BVCs, section 3.3) [default: portable; --incremental "
             "from scratch: paper]"),
    timesteps: int = typer.Option(100_000, "--timesteps", help="PPO environment steps"),
    seed: int = typer.Option(0, "--seed", help="seed (targets, PPO init, warm start)"),
    out: Path = typer.Option(..., "--out", help="output folder"),
    resume: bool = typer.Option(False, "--resume",
                                help="continue from OUT/checkpoint.pt (--incremental: from "
                                     "OUT/checkpoints/<run>/)"),
    bc_samples: int = typer.Option(60_000, "--bc-samples",
                                   help="behaviour-cloning warm-start pairs (0: pure PPO)"),
    n_per_world: int = typer.Option(4, "--n-per-world", help="parallel agents per layout"),
    bc_epochs: int = typer.Option(15, "--bc-epochs",
                                  help="passes over the behaviour-cloning pairs"),
    dagger_rounds: int = typer.Option(6, "--dagger-rounds",
                                      help="DAgger rounds after the warm start (0: none)"),
    wall_variants: int = typer.Option(0, "--wall-variants",
                                      help="wall variants trained on per layout (0: none)"),
    incremental: bool = typer.Option(False, "--incremental",
                                     help="Algorithm 1: exploration episodes that grow SR, ARR,"
                                          " subgoals and graph (writes a log and Figures 5, 8, 9)"),
    episodes: int | None = typer.Option(None, "--episodes",
                                        help="--incremental: episodes per run [default: 20]"),
    max_steps: int | None = typer.Option(None, "--max-steps",
                                         help="--incremental: steps per episode (epsilon) "
                                              "[default: 3000]"),
    ppo_steps: int | None = typer.Option(None, "--ppo-steps",
                                         help="--incremental: PPO steps after each episode "
                                              "[default: 4096]"),
    controller_init: str | None = typer.Option(
        None, "--controller-init",
        help="--incremental: scratch (a fresh PPO policy, as in the paper's Algorithm 1) or "
             "shipped (fine-tune the shipped controller: given-map knowledge) [default: "
             "scratch]"),
    no_controller_training: bool = typer.Option(
        False, "--no-controller-training",
        help="--incremental: keep the shipped controller fixed during the episodes (implies "
             "--controller-init shipped)"),
    checkpoint_every: int | None = typer.Option(
        None, "--checkpoint-every",
        help="--incremental: save each run every N episodes into OUT/checkpoints/<run>/ "
             "(safetensors, npz, JSON: no pickle); --resume continues from there"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
) -> None:
    """Train the goal-conditioned PPO controller (paper 3.3), or run Algorithm 1.

    Writes OUT/controller.safetensors (weights only, no pickle), OUT/checkpoint.pt and
    OUT/train_log.json. With --incremental: OUT/incremental_log.csv, Figures 5, 8, 9, the
    controller-success figure and each run's per-plan agent OUT/<run>/ (controller, learnt map;
    simulate --agent OUT/<run> runs it on that plan only). --incremental is the paper's
    Algorithm 1 (a fresh PPO policy with the paper's observation: no shipped weights, no true
    map); --controller-init shipped fine-tunes the shipped controller instead.

    Example:  snap-behav train --suite train --timesteps 200000 --out runs/ctrl
    Example:  snap-behav train --suite none --layout deepmind,fourroom --observation paper
              --out runs/paper-ctrl
    Example:  snap-behav train --incremental --layout fourroom --episodes 20 --ppo-steps 4096
              --out runs/alg1
    Example:  snap-behav train --incremental --layout fourroom --controller-init shipped
              --episodes 20 --out runs/alg1-finetune
    Example:  snap-behav train --incremental --layout fourroom --episodes 40 --checkpoint-every 5
              --out runs/alg1   (later: the same command with --resume, --episodes may grow)
    """
    from dataclasses import replace

    from snap_behav.agent.training import TrainConfig, train_controller
    from snap_behav.cli.options import as_options
    from snap_behav.errors import UsageError

    if layout is None:
        layout = "deepmind" if incremental else ""
    names = tuple(n.strip() for n in layout.split(",") if n.strip())
    command = "snap-behav " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    alg1 = {"--episodes": episodes, "--max-steps": max_steps, "--ppo-steps": ppo_steps,
            "--controller-init": controller_init, "--checkpoint-every": checkpoint_every}
    if not incremental:
        given = [k for k, v in alg1.items() if v is not None]
        if no_controller_training:
            given.append("--no-controller-training")
        if given:
            raise UsageError(f"{', '.join(given)}: only with --incremental")
    else:
        from snap_behav.agent.incremental import IncrementalConfig
        from snap_behav.agent.incremental_checkpoint import CheckpointConfig
        from snap_behav.agent.world import EnvConfig
        from snap_behav.study.incremental import run_incremental

        if len(names) != 1:
            raise UsageError(f"--incremental runs on one layout, got {len(names)}: {layout}")
        init = controller_init or ("shipped" if no_controller_training else "scratch")
        observation = observation or ("paper" if init == "scratch" else "portable")
        sizes = {"episodes": episodes, "max_steps": max_steps, "ppo_steps": ppo_steps}
        with as_options(every="--checkpoint-every"):  # the dataclasses check the values
            cfg = IncrementalConfig(seed=seed, controller_init=init,
                                    train_controller=not no_controller_training,
                                    **{k: v for k, v in sizes.items() if v is not None})
            env = EnvConfig(observation=observation)
            if checkpoint_every is not None:
                CheckpointConfig(out, checkpoint_every)
        if init == "shipped" and observation != "portable":
            raise UsageError("--observation paper needs --controller-init scratch (the shipped "
                             "controller has the portable observation)")
        run_incremental(names[0], cfg, out, progress=not quiet, env=env,
                        checkpoint_every=checkpoint_every, resume=resume)
        typer.echo(f"wrote {out}")
        return
    if suite == "none" and not names:
        raise UsageError("nothing to train on: give --suite or --layout")
    with as_options():  # TrainConfig checks the counts, the observation and the suite
        cfg = replace(TrainConfig(), suite=None if suite == "none" else suite, layouts=names,
                      observation=observation or "portable", timesteps=timesteps, seed=seed,
                      bc_samples=bc_samples, bc_epochs=bc_epochs, n_per_world=n_per_world,
                      dagger_rounds=dagger_rounds,
                      wall_variants=wall_variants)
    train_controller(cfg, out, resume=resume, progress=not quiet, command=command)
    typer.echo(f"wrote {out / 'controller.safetensors'}")


@app.command("simulate")
@capped("simulate")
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
    agent: Path | None = typer.Option(None, "--agent",
                                      help="a per-plan agent folder (train --incremental "
                                           "OUT/<run>): its own controller and learnt map, on "
                                           "its own plan only [default: the portable agent]"),
    no_vector: bool = typer.Option(False, "--no-vector",
                                   help="ablation: topological navigation only"),
    out: Path = typer.Option(..., "--out", help="output FILE.parquet (+ FILE.trials.parquet), "
                                                "or a folder: a partitioned dataset"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    engine: str = ENGINE,
    scheduler: str | None = SCHEDULER,
    workers: int = WORKERS,
    resume: bool = typer.Option(False, "--resume",
                                help="continue an interrupted run from OUT.partial/"),
    max_cells: int = typer.Option(
        100_000, "--max-cells",
        help="largest 1 m grid of the plan, in cells (a larger plan is refused before any "
             "world is built)"),
) -> None:
    """Simulate the optimal SR/ARR SNAP agent (paper 5) and write the trajectories table.

    One work unit per task (all its agents in one batch) on this process or a Dask cluster
    (--engine dask, docs/scaling.md); same seed, same bytes under both engines.
    Example:  snap-behav simulate --layout deepmind --n 1000 --engine dask --out agents/

    Example:  snap-behav simulate --layout deepmind --tasks T1,T3 --n 100 --seed 0 --out a.parquet
    Example:  snap-behav simulate --layout fourroom --agent runs/alg1-paper/sr-entropy --n 5
              --out per-plan.parquet
    """
    from dataclasses import replace

    from snap_behav.agent.policy import load_controller
    from snap_behav.agent.simulate import SimConfig, starts_like
    from snap_behav.catalog import load_venue
    from snap_behav.errors import UsageError
    from snap_behav.io.tables import read_trajectories
    from snap_behav.study.engine import EngineConfig
    from snap_behav.study.rollouts import simulate_units

    ecfg = EngineConfig(engine=engine, scheduler=scheduler, workers=workers,
                        progress=not quiet, resume=resume)
    if not str(out).endswith(".parquet"):  # a folder: a partitioned dataset (issue 16)
        from snap_behav.io.safe import check_folder_target

        check_folder_target(out)
    if n < 1:
        raise UsageError(f"--n: expected at least 1 agent, got {n}")
    venue = load_venue(layout)
    for line in venue.warning_lines(venue.select(tasks)):  # door changes that change nothing
        typer.echo(line, err=True)
    if agent is not None:
        _simulate_plan_agent(agent, venue, tasks, n, seed, study, controller, like, no_vector,
                             out, quiet)
        return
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
    ctrl = load_controller(controller) if controller else None
    if ctrl is not None:
        from snap_behav.agent.perplan import check_controller_plan

        check_controller_plan(ctrl, venue.layout, where=str(controller))
    meta = {"generator": "snap-behav simulate", "layout": venue.name, "n": n, "seed": seed,
            "tasks": [t.id for t in task_list], "vector_navigation": not no_vector,
            "like": str(like) if like else None}
    trials, _ = simulate_units(venue, task_list, n, seed, cfg, out, controller=ctrl,
                               starts=starts, engine=ecfg, metadata=meta)
    typer.echo(f"wrote {out} ({len(trials)} trials)")
    from snap_behav.agent.simulate import failure_warning

    warning = failure_warning(trials)
    if warning:
        typer.echo(warning, err=True)


@app.command("evaluate")
def evaluate(
    suite: str | None = typer.Option(None, "--suite",
                                     help="generated plans: dev, dev2, dev3 or test (or train)"),
    layout: str | None = typer.Option(None, "--layout",
                                      help="instead of --suite: layout(s), comma-separated"),
    n: int = typer.Option(20, "--n", help="agents per task"),
    seed: int = typer.Option(0, "--seed", help="seed of every rollout"),
    agents: str | None = typer.Option(
        None, "--agents",
        help="comma-separated agents [default: snap,paper-planner,straight,random]"),
    ablation: bool = typer.Option(False, "--ablation",
                                  help="add snap-no-<extension> per extension on by default"),
    limit: int | None = typer.Option(None, "--limit", help="only the first N plans"),
    local_n: int = typer.Option(100, "--local-n",
                                help="local-target episodes per plan and controller (0: skip)"),
    controller: Path | None = typer.Option(None, "--controller",
                                           help="portable controller (default: shipped)"),
    paper_controller: Path | None = typer.Option(
        None, "--paper-controller",
        help="a controller with the paper's observation, run as agent paper-observation"),
    merge: str | None = typer.Option(
        None, "--merge",
        help="instead of running: combine earlier evaluate outputs (folders, comma-separated)"),
    out: Path = typer.Option(..., "--out", help="output folder"),
    quiet: bool = typer.Option(False, "--quiet", help="no progress bar"),
    engine: str = typer.Option("local", "--engine",
                               help="local (this process, plan by plan) or dask (one unit per "
                                    "plan, agent and task; docs/scaling.md)"),
    scheduler: str | None = SCHEDULER,
    workers: int = WORKERS,
    resume: bool = typer.Option(False, "--resume",
                                help="--engine dask: continue from OUT.partial/"),
) -> None:
    """Evaluate SNAP and its stand-ins on plans nobody tuned on (tune on dev, report on test).

    Per plan kind and task kind: reached %, detour success %, shortcut taken %, median path /
    shortest, time-outs, for the full agent, the paper-only planner, the controller replaced by
    a straight heading and by a random one; each controller alone on local targets. Writes
    OUT/summary.md, summary.csv, overall.csv, local_targets.csv, targets.csv, trials.parquet
    and evaluate.png. The agents know 2 cognitive maps per plan (simulate: 5), so a task's
    trajectories differ from simulate's at the same --seed; each command repeats its own bytes.

    Example:  snap-behav evaluate --suite dev --n 20 --out runs/eval-dev
    Example:  snap-behav evaluate --suite dev --ablation --agents snap --out runs/ablation-dev
    Example:  snap-behav evaluate --layout deepmind,gen:office:7 --n 10 --out runs/eval-mine
    Example:  snap-behav evaluate --merge runs/part1,runs/part2 --out runs/eval-test
    """
    from snap_behav.agent.policy import load_controller
    from snap_behav.catalog import load_venue
    from snap_behav.errors import UsageError
    from snap_behav.study.evaluate import BASE_AGENTS, EvalConfig, agent_names, write_evaluation
    from snap_behav.study.evaluate import evaluate as run_evaluation

    command = "snap-behav " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    if merge is not None:
        from snap_behav.study.evaluate import read_evaluations

        if suite is not None or layout is not None:
            raise UsageError("--merge combines earlier outputs: give no --suite or --layout")
        folders = [Path(x.strip()) for x in merge.split(",") if x.strip()]
        res = read_evaluations(folders)
        files = write_evaluation(res, out, title=f"evaluate: merged {merge}", command=command)
        typer.echo((out / "summary.md").read_text())
        typer.echo("wrote " + ", ".join(str(f) for f in files))
        _evaluation_warnings(res)
        return
    if (suite is None) == (layout is None):
        raise UsageError("give exactly one of --suite or --layout")
    if suite is not None:
        from snap_behav.layouts.suites import suite_venues

        venues = suite_venues(suite)
        title = f"evaluate: suite {suite}"
    else:
        venues = [load_venue(x.strip()) for x in layout.split(",") if x.strip()]
        title = f"evaluate: {layout}"
    if limit is not None:
        if limit < 1:
            raise UsageError(f"--limit: expected a positive count, got {limit}")
        venues = venues[:limit]
    names = (tuple(a.strip() for a in agents.split(",") if a.strip()) if agents is not None
             else BASE_AGENTS)
    if agents == "none":
        names = ()  # local targets only
    if ablation:
        names = tuple(dict.fromkeys(names + agent_names(ablation=True)[len(BASE_AGENTS):]))
    cfg = EvalConfig(n=n, seed=seed, agents=names, local_n=local_n)
    ctrl = load_controller(controller) if controller else None
    pctrl = load_controller(paper_controller) if paper_controller else None
    if pctrl is not None and pctrl.observation != "paper":
        raise UsageError(f"--paper-controller: {paper_controller} has the "
                         f"{pctrl.observation!r} observation, expected 'paper'")
    from snap_behav.study.engine import EngineConfig

    ecfg = EngineConfig(engine=engine, scheduler=scheduler, workers=workers,
                        progress=not quiet, resume=resume)
    if engine == "dask":
        from snap_behav.io.safe import check_replaceable
        from snap_behav.study.rollouts import evaluate_units

        check_replaceable(out)
        res, store = evaluate_units(venues, cfg, ctrl, pctrl, out=out, engine=ecfg,
                                    fingerprint={"venues": [v.name for v in venues]})
        files = write_evaluation(res, out, title=title, command=command)
        store.remove()
    else:
        if resume:
            raise UsageError("--resume: only with --engine dask")
        res = run_evaluation(venues, cfg, ctrl, pctrl, progress=not quiet)
        files = write_evaluation(res, out, title=title, command=command)
    typer.echo((out / "summary.md").read_text() if (out / "summary.md").exists() else "")
    typer.echo("wrote " + ", ".join(str(f) for f in files))
    _evaluation_warnings(res)


def _evaluation_warnings(res) -> None:
    """``evaluate``'s warnings on stderr: every target the run misses, and (as ``simulate``
    does) every task where fewer than 95 % of the full agent's trials reached the goal (the
    stand-ins fail on purpose and are not listed)."""
    from snap_behav.agent.simulate import failure_warning
    from snap_behav.study.evaluate import targets_report

    for what, value, target, met in targets_report(res.trials, res.local):
        if not met:
            typer.echo(f"warning: {what} = {value:.3g} (target {target})", err=True)
    trials = res.trials
    if "agent" in trials.columns and not trials.empty:
        line = failure_warning(trials[trials["agent"] == "snap"])
        if line:
            typer.echo(line.replace("warning: agents", "warning: snap agents", 1), err=True)


def _simulate_plan_agent(folder: Path, venue, tasks: str | None, n: int, seed: int,
                         study: str | None, controller: Path | None, like: Path | None,
                         no_vector: bool, out: Path, quiet: bool) -> None:
    """``simulate --agent DIR``: a per-plan agent on its own plan's tasks."""
    from snap_behav.agent.perplan import PlanAgent, simulate_plan_agent
    from snap_behav.errors import UsageError
    from snap_behav.io.tables import write_trajectories

    given = [o for o, v in (("--controller", controller), ("--like", like),
                            ("--no-vector", no_vector)) if v]
    if given:
        raise UsageError(f"--agent: {', '.join(given)} do not apply (the agent brings its own "
                         "controller and map)")
    if n < 1:
        raise UsageError(f"--n: expected at least 1, got {n}")
    plan_agent = PlanAgent.load(folder)
    plan_agent.check_plan(venue.layout)
    task_list = venue.select(tasks)
    samples, trials = simulate_plan_agent(plan_agent, venue, task_list, n=n, seed=seed,
                                          study=study or "snap-agent-per-plan",
                                          progress=not quiet)
    meta = {"generator": "snap-behav simulate --agent", "layout": venue.name, "n": n,
            "seed": seed, "tasks": [t.id for t in task_list], "agent": str(folder),
            "agent_kind": "per-plan (Algorithm 1, learnt map)",
            "plan_geometry_key": plan_agent.knowledge.geometry_key}
    write_trajectories(samples, out, trials, meta)
    typer.echo(f"wrote {out} ({len(trials)} trials, per-plan agent {folder})")
