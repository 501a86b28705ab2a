"""``snap-behav likeness``: how well do SNAP and A* predict people's routes (issue 19)?

Scores every human trial with the energy score of each model's routes on the same start and goal
(:mod:`snap_behav.analysis.likeness`), and, unless ``--subgoals-k 0``, compares people's decision
points with SR-entropy and SR-options subgoals (:mod:`snap_behav.analysis.decisions`). Agent
routes come from ``--agents`` or, when absent, are simulated here with every agent started where
a human trial started (the agent's ``like`` mode). With ``--human-model SET`` the synthetic
human model (:mod:`snap_behav.humans.synthetic`, parameter set ``indoor``, ``fitted-magellan`` or
a ``fit-humans`` file) is a third candidate: ``--n-per-trial`` of its walks on every human
trial's own start and goal (:func:`snap_behav.study.humanfit.simulate_like`), scored like the
others, with the paired differences SNAP - human model and human model - A* beside SNAP - A*.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.errors import UsageError

log = logging.getLogger(__name__)

HELP = (
    "Score how well SNAP agents and the A* route predict people's routes, trial by trial.\n\n"
    "Writes OUT/tables/ (likeness_scores, likeness_summary, likeness_difference, "
    "bootstrap_coverage, decision_points, decision_subgoal_test, subgoals as CSV), "
    "OUT/figures/decisions_<layout>.png, OUT/agents.parquet when agents were simulated, and "
    "OUT/manifest.json; OUT appears only when everything is written."
)
EPILOG = (
    "Examples:\n\n"
    "snap-behav likeness --layout deepmind --humans people.parquet --agents agents.parquet "
    "--out out/likeness\n\n"
    "snap-behav likeness --layout magellan:A --humans shipped --n-per-trial 5 --out out/mag-A"
    "\n\nsnap-behav likeness --layout magellan --humans shipped --human-model fitted-magellan "
    "--out out/mag"
)
#: Model name of the synthetic human model in the tables.
HUMAN_MODEL = "human-model"
MAGELLAN_HELP = ("'magellan' (all 8 towns) or 'magellan:A,C' loads the MAGELLAN study; --humans "
                 "shipped then means the four shipped participants")


def _load(layout: str, humans: list[str], tasks: str | None):
    """(venues, human samples, block_m or None)."""
    from snap_behav.cli.compare import _expand

    if layout.lower().startswith("magellan"):
        from snap_behav.humans.magellan import load_magellan
        from snap_behav.study.magellan import MAGELLAN_BLOCK_M

        shipped = [h.lower() for h in humans] in (["shipped"], ["magellan"])
        files = None if shipped else _expand(humans)
        venues, samples = load_magellan(files, block_m=MAGELLAN_BLOCK_M)
        if ":" in layout:
            names = {f"magellan-{t.strip().upper()}" for t in layout.split(":", 1)[1].split(",")
                     if t.strip()}
            unknown = names - set(venues)
            if unknown:
                raise UsageError(f"--layout: MAGELLAN towns are A..H; unknown {sorted(unknown)}")
            samples = samples[samples["layout"].isin(names)]
        block_m = MAGELLAN_BLOCK_M
    else:
        from snap_behav.catalog import load_venue
        from snap_behav.study.compare import read_side

        venue = load_venue(layout)
        venues = {venue.name: venue}
        side = read_side(_expand(humans), "humans")
        samples = side.samples[side.samples["layout"] == venue.name]
        if not len(samples):
            raise UsageError(f"--humans: no rows for layout '{venue.name}' (layouts present: "
                             f"{sorted(side.samples['layout'].unique())})")
        block_m = None
    if "source" in samples.columns and (samples["source"] == "human").any():
        samples = samples[samples["source"] == "human"]
    if tasks:
        wanted = {t.strip() for t in tasks.split(",") if t.strip()}
        samples = samples[samples["task"].isin(wanted)]
        if not len(samples):
            raise UsageError(f"--tasks: no human trial on tasks {sorted(wanted)}")
    venues = {k: v for k, v in venues.items() if k in set(samples["layout"])}
    return venues, samples.reset_index(drop=True), block_m


def _agents(paths: list[str] | None, venues: dict, humans, per_trip: int, seed: int,
            quiet: bool):
    """(agent route table, its trials table or None, simulated?)."""
    import pandas as pd

    from snap_behav.analysis.likeness import with_like_columns

    if paths:
        from snap_behav.cli.compare import _expand
        from snap_behav.study.compare import read_side

        side = read_side(_expand(paths), "agents")
        s = with_like_columns(side.samples, side.trials)
        return s[s["source"] != "human"].reset_index(drop=True), side.trials, False
    from snap_behav.agent.simulate import START_SNAP_M, simulate_agents, starts_like

    frames, trial_frames = [], []
    for name in sorted(venues):
        venue = venues[name]
        h = humans[humans["layout"] == name]
        starts = starts_like(h, venue, source="--humans", snap_m=START_SNAP_M,
                             skip_off_grid=True)
        if not len(starts):
            raise UsageError(f"--humans: no trial on {name} starts within {START_SNAP_M:g} m "
                             f"of the free grid ({len(starts.skipped)} skipped)")
        tks = tuple(t for t in venue.tasks if t.id in starts)
        n = per_trip * max(len(v) for v in starts.values())
        s, t = simulate_agents(venue, tks, n=n, seed=seed, starts=starts, progress=not quiet)
        frames.append(with_like_columns(s, t))
        trial_frames.append(t)
    return pd.concat(frames, ignore_index=True), pd.concat(trial_frames, ignore_index=True), True


def _subgoals(venues: dict, k: int, seed: int):
    """``{method: {layout: SubgoalDistance}}`` and a table of the subgoals."""
    import pandas as pd

    from snap_behav.analysis.decisions import SubgoalDistance
    from snap_behav.cognition.subgoals import METHODS, discover_subgoals

    dist: dict[str, dict] = {m: {} for m in METHODS}
    rows = []
    for name in sorted(venues):
        grid = venues[name].grid()
        for method in METHODS:
            sub = discover_subgoals(grid, min(k, grid.n_free), method=method, seed=seed)
            dist[method][name] = SubgoalDistance.build(grid, sub.xy)
            rows += [{"layout": name, "method": method, "x": float(x), "y": float(y)}
                     for x, y in sub.xy]
    return dist, pd.DataFrame(rows)


def _figure(venue, points, subgoals, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from snap_behav.plots.base import draw_layout, save_figure

    fig, ax = plt.subplots(figsize=(7, 7))
    draw_layout(venue.layout, ax)
    marks = {"pause": ("o", "tab:red"), "slow": ("o", "tab:orange"), "turn": ("^", "tab:blue"),
             "divergence": ("s", "tab:purple")}
    for kind, g in points.groupby("kind"):
        m, c = marks.get(kind, ("o", "grey"))
        ax.scatter(g["x"], g["y"], s=10, marker=m, color=c, alpha=0.5, label=f"{kind} (people)")
    for method, g in subgoals.groupby("method"):
        ax.scatter(g["x"], g["y"], s=140, marker="*" if method == "sr-entropy" else "X",
                   color="black" if method == "sr-entropy" else "tab:green",
                   edgecolor="white", zorder=5, label=f"{method} subgoals")
    ax.set_title(f"{venue.name}: decision points vs subgoals")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    save_figure(fig, path)
    plt.close(fig)


def human_model_routes(venues: dict, people, params: dict, n: int, seed: int):
    """``n`` walks of the synthetic human model with ``params`` on every human trial's own start
    and goal (SYNTHETIC rows), linked to the trial by ``like_subject`` / ``like_trial``."""
    from snap_behav.study.humanfit import simulate_like

    walks = simulate_like(venues, people, params, replicas=n, seed=seed + 7)
    walks["like_subject"] = walks["subject"].str.rsplit("~r", n=1).str[0]
    walks["like_trial"] = walks["trial"].astype(int)
    return walks


#: Upper bounds of the numeric options (a typo such as --n-boot 4000000000 is refused up front
#: instead of running for days); agents per human trial at most MAX_PER_TRIAL.
MAX_PER_TRIAL = 1000
MAX_RESAMPLES = 1_000_000


def check_options(*, n_per_trial: int, n_routes: int | None, n_boot: int, step: float,
                  subgoals_k: int, n_perm: int, turn_deg: float, turn_window: float | None,
                  diverge: float | None, coverage_reps: int, simulate: bool) -> None:
    """Refuse a bad numeric option of ``likeness`` before anything is loaded or simulated
    (:func:`snap_behav.io.checks.option`: one line naming the option and the expectation).

    With agents simulated here, ``--n-routes`` may not exceed ``--n-per-trial`` (each trial
    would then be left unscored after the whole simulation).
    """
    from snap_behav.io.checks import option

    option(n_per_trial, "--n-per-trial", minimum=2, maximum=MAX_PER_TRIAL)
    option(n_routes, "--n-routes", minimum=1, maximum=MAX_PER_TRIAL)
    option(n_boot, "--n-boot", minimum=100, maximum=MAX_RESAMPLES)
    option(step, "--step", positive=True, maximum=1000.0)
    option(subgoals_k, "--subgoals-k", minimum=0, maximum=10_000)
    option(n_perm, "--n-perm", minimum=99, maximum=MAX_RESAMPLES)
    option(turn_deg, "--turn-deg", positive=True, maximum=180.0)
    option(turn_window, "--turn-window-m", positive=True, maximum=1e4)
    option(diverge, "--diverge-m", positive=True, maximum=1e4)
    option(coverage_reps, "--coverage-reps", minimum=10, maximum=100_000)
    if simulate and n_routes is not None and n_routes > n_per_trial:
        raise UsageError(f"--n-routes {n_routes} exceeds the {n_per_trial} agents simulated per "
                         "human trial (--n-per-trial); no trial could be scored")


@app.command("likeness", help=HELP, epilog=EPILOG)
def likeness_command(
    layout: str = typer.Option(..., "--layout", "-l",
                               help=f"shipped layout name, layout file or folder; {MAGELLAN_HELP}"),
    humans: list[str] = typer.Option(..., "--humans", help="human trajectories table(s) "
                                     "(.parquet); repeat or quote a glob"),
    out: Path = typer.Option(..., "--out", "-o", help="output folder (replaced when complete)"),
    agents: list[str] | None = typer.Option(None, "--agents", help="agent route table(s) with "
                                            "like_subject/like_trial (trials table) or starts "
                                            "matching the humans'; simulated when absent"),
    n_per_trial: int = typer.Option(5, "--n-per-trial",
                                    help="agents simulated per human trial (without --agents)"),
    tasks: str | None = typer.Option(None, "--tasks", help="comma-separated task ids"),
    step: float = typer.Option(1.0, "--step", help="arc step (m) of the resampled routes"),
    n_routes: int | None = typer.Option(None, "--n-routes", help="routes per model per "
                                        "trial (default: the fewest a stochastic model has)"),
    estimator: str = typer.Option("fair", "--estimator", help="energy score: fair or plain"),
    n_boot: int = typer.Option(4000, "--n-boot", help="bootstrap resamples (100 or more)"),
    subgoals_k: int = typer.Option(16, "--subgoals-k", help="subgoals per layout for "
                                   "the decision-point test (paper: 16 DeepMind); 0 skips it"),
    n_perm: int = typer.Option(2000, "--n-perm", help="permutations of that test"),
    turn_deg: float = typer.Option(45.0, "--turn-deg", help="smallest turn (degrees)"),
    turn_window: float | None = typer.Option(None, "--turn-window-m", help="arc (m) either side "
                                             "of a turn (default 2 m; MAGELLAN 0.3 block)"),
    diverge: float | None = typer.Option(None, "--diverge-m", help="together within (m) "
                                         "(default 2 m; MAGELLAN 0.5 block)"),
    coverage_reps: int = typer.Option(1000, "--coverage-reps", help="synthetic "
                                      "replicates of the bootstrap-coverage check"),
    seed: int = typer.Option(0, "--seed", help="seed of agents, subsampling, bootstrap, tests"),
    human_model: str | None = typer.Option(
        None, "--human-model", help="also score the synthetic human model with this parameter "
        "set: indoor, fitted-magellan or a fit-humans JSON file (--n-per-trial walks per trial)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar, no summary"),
) -> None:
    """Route-prediction scores and decision points (see ``HELP``)."""
    from dataclasses import asdict, replace

    import pandas as pd

    from snap_behav.analysis.decisions import DecisionConfig, decision_points, subgoal_test
    from snap_behav.analysis.likeness import (
        LikenessConfig,
        astar_routes,
        bootstrap_coverage,
        likeness,
    )
    from snap_behav.analysis.writers import write_csv
    from snap_behav.cli.compare import _command_line, _quiet_logging
    from snap_behav.io.safe import atomic_dir, check_folder_target, write_text_atomic
    from snap_behav.io.tables import write_trajectories

    _quiet_logging(quiet)
    t0 = time.perf_counter()
    check_options(n_per_trial=n_per_trial, n_routes=n_routes, n_boot=n_boot, step=step,
                  subgoals_k=subgoals_k, n_perm=n_perm, turn_deg=turn_deg,
                  turn_window=turn_window, diverge=diverge, coverage_reps=coverage_reps,
                  simulate=not agents)
    check_folder_target(out)
    model_set = None
    if human_model is not None:
        from snap_behav.study.humanfit import load_params

        try:  # refused here, before any simulation
            model_set = load_params(human_model)
        except UsageError as e:
            raise UsageError(str(e).replace("--params", "--human-model", 1)) from None
    cfg = LikenessConfig(step_m=step, n_routes=n_routes, estimator=estimator, n_boot=n_boot,
                         seed=seed)
    venues, people, block_m = _load(layout, humans, tasks)
    scale = block_m or 1.0
    defaults = (0.3 * scale, 0.5 * scale, 1.0 * scale) if block_m else (2.0, 2.0, 5.0)
    dcfg = DecisionConfig(turn_deg=turn_deg, turn_window_m=turn_window or defaults[0],
                          diverge_m=diverge or defaults[1], min_shared_m=defaults[2])
    agent_routes, agent_trials, simulated = _agents(agents, venues, people, n_per_trial, seed,
                                                    quiet)
    models = {"snap": agent_routes, "astar": astar_routes(people, venues)}
    if model_set is not None:
        models[HUMAN_MODEL] = human_model_routes(venues, people, model_set[1], n_per_trial,
                                                 seed)
    res = likeness(people, models, venues, cfg)
    if model_set is not None:
        from snap_behav.analysis.likeness import paired_difference

        extra = [paired_difference(res.scores, pair, n_boot=n_boot, level=cfg.level, seed=seed)
                 for pair in (("snap", HUMAN_MODEL), (HUMAN_MODEL, "astar"))]
        res = replace(res, difference=pd.concat([res.difference, *extra], ignore_index=True))
    n_part = int(people["subject"].nunique())
    cover = [bootstrap_coverage(n, 10, n_reps=coverage_reps, n_boot=1000, seed=seed)
             for n in sorted({20, max(n_part, 2)})]

    tests, points, subs = pd.DataFrame(), pd.DataFrame(), pd.DataFrame()
    if subgoals_k:
        points = decision_points(people, venues, dcfg)
        dist, subs = _subgoals(venues, subgoals_k, seed)
        tests = pd.concat([subgoal_test(points, people, d, venues, step_m=dcfg.step_m,
                                        n_perm=n_perm, seed=seed, label=m)
                           for m, d in dist.items()], ignore_index=True)
    with atomic_dir(out) as tmp:
        tabs = tmp / "tables"
        tabs.mkdir()
        write_csv(res.scores, tabs / "likeness_scores.csv", decimals=6)
        write_csv(res.summary, tabs / "likeness_summary.csv", decimals=6)
        write_csv(res.difference, tabs / "likeness_difference.csv", decimals=6)
        write_csv(pd.DataFrame(cover), tabs / "bootstrap_coverage.csv")
        if subgoals_k:
            write_csv(points, tabs / "decision_points.csv")
            write_csv(tests, tabs / "decision_subgoal_test.csv", decimals=6)
            write_csv(subs, tabs / "subgoals.csv")
            (tmp / "figures").mkdir()
            for name, venue in sorted(venues.items()):
                _figure(venue, points[points["layout"] == name], subs[subs["layout"] == name],
                        tmp / "figures" / f"decisions_{name}.png")
        if simulated:
            write_trajectories(agent_routes.drop(columns=["like_subject", "like_trial"],
                                                 errors="ignore"), tmp / "agents.parquet",
                               agent_trials, metadata={"seed": seed, "n_per_trial": n_per_trial})
        manifest = {
            "command": _command_line("likeness", layout=layout, humans=humans, agents=agents,
                                     n_per_trial=None if agents else n_per_trial, tasks=tasks,
                                     step=step, n_routes=n_routes, estimator=estimator,
                                     n_boot=n_boot, subgoals_k=subgoals_k, n_perm=n_perm,
                                     coverage_reps=coverage_reps,
                                     seed=seed, human_model=human_model),
            "likeness": {k: list(v) if isinstance(v, tuple) else v
                         for k, v in asdict(cfg).items()},
            "routes_per_model": res.scores.attrs.get("n_routes"),
            "decisions": asdict(dcfg), "block_m": block_m, "agents_simulated": simulated,
            "human_trials": int(people.groupby(["layout", "task", "subject", "trial"]).ngroups),
            "participants": n_part,
            "human_model": None if model_set is None else {
                "parameter_set": model_set[0], "parameters": model_set[1],
                "walks_per_trial": n_per_trial, "label": "SYNTHETIC walks of the human model"},
        }
        write_text_atomic(tmp / "manifest.json", json.dumps(manifest, indent=2, default=str))
    if not quiet:
        _echo_summary(res, tests, n_part)
    typer.echo(f"wrote {out}/ (tables/, manifest.json{', figures/' if subgoals_k else ''})")
    typer.echo(f"wall time {time.perf_counter() - t0:.1f} s")


def _echo_summary(res, tests, n_part: int) -> None:
    for r in res.difference.itertuples(index=False):
        typer.echo(f"{r.study} {r.measure}: {r.model_a} - {r.model_b} = {r.mean_diff_m:.3f} m "
                   f"(bootstrap {100 * r.level:.0f}% CI {r.boot_low_m:.3f} .. "
                   f"{r.boot_high_m:.3f}, {r.boot_distinct_resamples} distinct resamples of "
                   f"{r.n_participants} participants; t CI {r.t_low_m:.3f} .. {r.t_high_m:.3f})"
                   f"; {r.model_a} better on {100 * r.a_better_share:.1f}% of "
                   f"{r.n_trials} trials")
    for r in tests.itertuples(index=False) if len(tests) else ():
        if r.kind == "all":
            typer.echo(f"decision points vs {r.subgoals} subgoals: {r.observed_mean_m:.2f} m "
                       f"vs {r.null_mean_m:.2f} m along the same trips (p = {r.p_value:.4f}, "
                       f"{r.n_points} points)")
