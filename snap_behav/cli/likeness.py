"""``snap-behav likeness``: how well do SNAP and A* predict people's routes (issue 19)?

The command parses and checks its options and calls :func:`snap_behav.study.likeness.run_likeness`.
It scores every human trial with the energy score of each model's routes on the same start and goal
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
MAGELLAN_HELP = ("'magellan' (all 8 towns) or 'magellan:A,C' loads the MAGELLAN study; --humans "
                 "shipped then means the four shipped participants")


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
    """Route-prediction scores and decision points (see ``HELP``; the run is
    :func:`snap_behav.study.likeness.run_likeness`)."""
    from snap_behav.cli.compare import _command_line, _expand, _quiet_logging
    from snap_behav.io.safe import check_folder_target
    from snap_behav.study import likeness as study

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
    shipped = (layout.lower().startswith("magellan")
               and [h.lower() for h in humans] in (["shipped"], ["magellan"]))
    run = study.run_likeness(
        layout, None if shipped else _expand(humans), out,
        agents=_expand(agents) if agents else None, n_per_trial=n_per_trial, tasks=tasks,
        step=step, n_routes=n_routes, estimator=estimator, n_boot=n_boot, subgoals_k=subgoals_k,
        n_perm=n_perm, turn_deg=turn_deg, turn_window=turn_window, diverge=diverge,
        coverage_reps=coverage_reps, seed=seed, human_model=model_set, quiet=quiet,
        command=_command_line("likeness", layout=layout, humans=humans, agents=agents,
                              n_per_trial=None if agents else n_per_trial, tasks=tasks,
                              step=step, n_routes=n_routes, estimator=estimator,
                              n_boot=n_boot, subgoals_k=subgoals_k, n_perm=n_perm,
                              coverage_reps=coverage_reps,
                              seed=seed, human_model=human_model))
    if not quiet:
        _echo_summary(run.result, run.tests, run.n_participants)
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
