"""``snap-behav likeness``: how well do SNAP and A* predict people's routes (issue 19)? A study.

Scores every human trial with the energy score of each model's routes on the same start and goal
(:mod:`snap_behav.analysis.likeness`), and, unless ``subgoals_k = 0``, compares people's decision
points with SR-entropy and SR-options subgoals (:mod:`snap_behav.analysis.decisions`). Agent
routes come from given tables or, when none is given, are simulated here with every agent
started where a human trial started (the agent's ``like`` mode). With a human-model parameter
set the synthetic human model (:mod:`snap_behav.humans.synthetic`) is a third candidate:
``n_per_trial`` of its walks on every human trial's own start and goal
(:func:`snap_behav.study.humanfit.simulate_like`), scored like the others, with the paired
differences SNAP - human model and human model - A* beside SNAP - A*.

Output (``out`` appears only when everything is written)::

    out/tables/     likeness_scores, likeness_summary, likeness_difference, bootstrap_coverage,
                    decision_points, decision_subgoal_test, subgoals (CSV)
    out/figures/    decisions_<layout>.png (:func:`snap_behav.plots.decisions.decision_figure`)
    out/agents.parquet   the agents' routes when simulated here
    out/manifest.json
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd

from snap_behav.errors import UsageError

#: Model name of the synthetic human model in the tables.
HUMAN_MODEL = "human-model"


@dataclass(frozen=True)
class LikenessRun:
    """What :func:`run_likeness` wrote and computed (the CLI prints its summary)."""

    out: Path
    #: :class:`~snap_behav.analysis.likeness.LikenessResult` (scores, summary, difference)
    result: Any
    #: the decision-point test per subgoal method (empty with ``subgoals_k = 0``)
    tests: pd.DataFrame
    n_participants: int


def load_humans(layout: str, humans: Sequence[Path] | None, tasks: str | None):
    """(venues, human samples, block_m or None).

    ``layout`` ``magellan`` (all 8 towns) or ``magellan:A,C`` loads the MAGELLAN study at
    :data:`~snap_behav.study.magellan.MAGELLAN_BLOCK_M` (``humans`` None: the four shipped
    participants); anything else is a layout spec for :func:`snap_behav.catalog.load_venue` and
    ``humans`` its trajectories tables.
    """
    if layout.lower().startswith("magellan"):
        from snap_behav.humans.magellan import load_magellan, select_towns
        from snap_behav.study.magellan import MAGELLAN_BLOCK_M

        venues, samples = load_magellan(list(humans) if humans is not None else None,
                                        block_m=MAGELLAN_BLOCK_M)
        if ":" in layout:
            samples = select_towns(samples, venues, layout.split(":", 1)[1].split(","),
                                   option="--layout")
        block_m = MAGELLAN_BLOCK_M
    else:
        from snap_behav.catalog import load_venue
        from snap_behav.study.compare import read_side

        venue = load_venue(layout)
        venues = {venue.name: venue}
        side = read_side(list(humans or ()), "humans")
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


def agent_routes(paths: Sequence[Path] | None, venues: dict, humans: pd.DataFrame,
                 per_trip: int, seed: int, quiet: bool):
    """(agent route table, its trials table or None, simulated?): the given tables, or
    ``per_trip`` SNAP agents simulated at every human trial's start."""
    from snap_behav.analysis.likeness import with_like_columns

    if paths:
        from snap_behav.study.compare import read_side

        side = read_side(list(paths), "agents")
        s = with_like_columns(side.samples, side.trials)
        return s[s["source"] != "human"].reset_index(drop=True), side.trials, False
    from snap_behav.study.compare import simulate_at_trial_starts

    frames, trial_frames = [], []
    for name in sorted(venues):
        s, t, _ = simulate_at_trial_starts(
            venues[name], humans[humans["layout"] == name], per_trip, seed, source="--humans",
            label=f"--humans: no trial on {name}", quiet=quiet)
        frames.append(with_like_columns(s, t))
        trial_frames.append(t)
    return pd.concat(frames, ignore_index=True), pd.concat(trial_frames, ignore_index=True), True


def layout_subgoals(venues: dict, k: int, seed: int):
    """``{method: {layout: SubgoalDistance}}`` and a table of the subgoals (``k`` per layout
    and method of :data:`snap_behav.cognition.subgoals.METHODS`)."""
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


def human_model_routes(venues: dict, people, params: dict, n: int, seed: int):
    """``n`` walks of the synthetic human model with ``params`` on every human trial's own start
    and goal (SYNTHETIC rows), linked to the trial by ``like_subject`` / ``like_trial``."""
    from snap_behav.study.humanfit import simulate_like

    walks = simulate_like(venues, people, params, replicas=n, seed=seed + 7)
    walks["like_subject"] = walks["subject"].str.rsplit("~r", n=1).str[0]
    walks["like_trial"] = walks["trial"].astype(int)
    return walks


def run_likeness(
    layout: str,
    humans: Sequence[Path] | None,
    out: str | Path,
    *,
    agents: Sequence[Path] | None = None,
    n_per_trial: int = 5,
    tasks: str | None = None,
    step: float = 1.0,
    n_routes: int | None = None,
    estimator: str = "fair",
    n_boot: int = 4000,
    subgoals_k: int = 16,
    n_perm: int = 2000,
    turn_deg: float = 45.0,
    turn_window: float | None = None,
    diverge: float | None = None,
    coverage_reps: int = 1000,
    seed: int = 0,
    human_model: tuple[str, dict] | None = None,
    quiet: bool = False,
    command: str = "likeness",
) -> LikenessRun:
    """Score people's routes against SNAP, A* (and the human model) and write ``out``.

    Parameters
    ----------
    layout, humans, tasks
        What :func:`load_humans` loads (``humans`` None: the shipped MAGELLAN participants).
    agents
        Agent route tables; when None, ``n_per_trial`` agents per human trial are simulated.
    step, n_routes, estimator, n_boot
        :class:`~snap_behav.analysis.likeness.LikenessConfig` (arc step in m, routes per model
        per trial, energy-score estimator, bootstrap resamples).
    subgoals_k, n_perm, turn_deg, turn_window, diverge
        The decision-point test (:class:`~snap_behav.analysis.decisions.DecisionConfig`):
        subgoals per layout (0 skips the test), permutations, smallest turn (degrees), arc
        either side of a turn and together-within distance (m; defaults 2 m, MAGELLAN 0.3 and
        0.5 block).
    coverage_reps
        Synthetic replicates of the bootstrap-coverage check.
    human_model
        ``(parameter set name, parameters)`` of the synthetic human model
        (:func:`snap_behav.study.humanfit.load_params`), a third candidate; None: not scored.
    command
        The command line recorded in the manifest.

    Examples
    --------
    >>> run = run_likeness("deepmind", [Path("people.parquet")], "out/likeness")  # doctest: +SKIP
    >>> run.result.summary                                                        # doctest: +SKIP
    """
    from dataclasses import asdict, replace

    from snap_behav.analysis.decisions import DecisionConfig, decision_points, subgoal_test
    from snap_behav.analysis.likeness import (
        LikenessConfig,
        astar_routes,
        bootstrap_coverage,
        likeness,
    )
    from snap_behav.analysis.writers import write_csv
    from snap_behav.io.safe import atomic_dir, write_text_atomic
    from snap_behav.io.tables import write_trajectories
    from snap_behav.plots.decisions import decision_figure

    out = Path(out)
    cfg = LikenessConfig(step_m=step, n_routes=n_routes, estimator=estimator, n_boot=n_boot,
                         seed=seed)
    venues, people, block_m = load_humans(layout, humans, tasks)
    scale = block_m or 1.0
    defaults = (0.3 * scale, 0.5 * scale, 1.0 * scale) if block_m else (2.0, 2.0, 5.0)
    dcfg = DecisionConfig(turn_deg=turn_deg, turn_window_m=turn_window or defaults[0],
                          diverge_m=diverge or defaults[1], min_shared_m=defaults[2])
    routes, route_trials, simulated = agent_routes(agents, venues, people, n_per_trial, seed,
                                                   quiet)
    models = {"snap": routes, "astar": astar_routes(people, venues)}
    if human_model is not None:
        models[HUMAN_MODEL] = human_model_routes(venues, people, human_model[1], n_per_trial,
                                                 seed)
    res = likeness(people, models, venues, cfg)
    if human_model is not None:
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
        dist, subs = layout_subgoals(venues, subgoals_k, seed)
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
                decision_figure(venue, points[points["layout"] == name],
                                subs[subs["layout"] == name],
                                tmp / "figures" / f"decisions_{name}.png")
        if simulated:
            write_trajectories(routes.drop(columns=["like_subject", "like_trial"],
                                           errors="ignore"), tmp / "agents.parquet",
                               route_trials, metadata={"seed": seed, "n_per_trial": n_per_trial})
        manifest = {
            "command": command,
            "likeness": {k: list(v) if isinstance(v, tuple) else v
                         for k, v in asdict(cfg).items()},
            "routes_per_model": res.scores.attrs.get("n_routes"),
            "decisions": asdict(dcfg), "block_m": block_m, "agents_simulated": simulated,
            "human_trials": int(people.groupby(["layout", "task", "subject", "trial"]).ngroups),
            "participants": n_part,
            "human_model": None if human_model is None else {
                "parameter_set": human_model[0], "parameters": human_model[1],
                "walks_per_trial": n_per_trial, "label": "SYNTHETIC walks of the human model"},
        }
        write_text_atomic(tmp / "manifest.json", json.dumps(manifest, indent=2, default=str))
    return LikenessRun(out, res, tests, n_part)
