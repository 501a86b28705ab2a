"""``reproduce --study magellan``: the comparison on the real MAGELLAN participants (a study).

Manning et al. (2014): taxi drivers in 8 virtual towns; each town is a layout, each (town,
delivery) a task, each seek trip a trial (the humans package's
:func:`~snap_behav.humans.magellan.load_magellan`). SNAP agents start where each trip started
(the agent's ``like`` mode), and the report adds human vs agent vs shortest street path per trip
and per town (:func:`snap_behav.analysis.magellan.street_path_tables`, from the analysis's
per-trial metrics). The run itself is :func:`snap_behav.study.compare.run_comparison`'s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from snap_behav.catalog import Venue
from snap_behav.errors import UsageError
from snap_behav.io.safe import safe_child
from snap_behav.io.tables import KEY, write_trajectories
from snap_behav.report.manifest import InputRecord, sha256_file
from snap_behav.study.compare import (
    AnalysisFn,
    ComparisonResult,
    Side,
    config_dict,
    default_agent_config,
    display_path,
    run_comparison,
    simulate_at_trial_starts,
)

#: Agents per human seek trip in ``reproduce --study magellan`` when not given (each agent starts
#: where that trip started; 4 participants x 120 trips make 480 starts).
MAGELLAN_N_AGENTS = 5
#: Metres per MAGELLAN block in the agent comparison (a stated scale; the data give none). The
#: SNAP agent's states are 1 m cells (paper 3.1): at the humans package's 100 m per block a town
#: has ~470,000 free cells, far beyond an SR; at 10 m it has ~4,700, the size of the paper's
#: layouts. Path / shortest ratios do not depend on the scale.
MAGELLAN_BLOCK_M = 10.0



def simulate_like_trips(venue: Venue, humans: pd.DataFrame, per_trip: int, seed: int, *,
                        quiet: bool = True) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """SNAP agents started at every human trial's first sample (the agent's ``--like`` mode):
    ``per_trip`` agents per human trial of each task."""
    samples, trials, starts = simulate_at_trial_starts(
        venue, humans, per_trip, seed, source="MAGELLAN seek trips",
        label=f"no seek trip of {venue.name}", quiet=quiet)
    # the starts moved onto the grid or skipped, for the report's methods and caveats
    trials.attrs["start_adjustments"] = starts.per_task()
    return samples, trials


def reproduce_magellan(
    out: str | Path,
    *,
    n_agents: int | None = None,
    seed: int = 0,
    tasks: str | None = None,
    block_m: float = MAGELLAN_BLOCK_M,
    participants: Sequence[str | Path] | None = None,
    towns: str | Sequence[str] | None = None,
    quiet: bool = False,
    analysis: AnalysisFn | None = None,
    analysis_overrides: dict[str, Any] | None = None,
    simulate_like: Callable[..., Any] | None = None,
    command: str | None = None,
) -> ComparisonResult:
    """The same comparison on the real MAGELLAN participants (Manning et al. 2014).

    Each town is a layout, each (town, delivery) a task and each seek trip a trial; agents start
    where each trip started (the agent's ``like`` mode), ``n_agents`` per trip (default
    :data:`MAGELLAN_N_AGENTS`). The report adds human vs agent vs shortest street path per trip.
    ``towns`` (letters, e.g. ``"A,C"``) and ``tasks`` (``D01`` .. ``D15``) select a subset.
    """
    from snap_behav.analysis.magellan import street_path_tables
    from snap_behav.analysis.tables import ResultTable
    from snap_behav.analysis.writers import write_result_table
    from snap_behav.humans.magellan import load_magellan, select_towns, shipped_participants

    n = MAGELLAN_N_AGENTS if n_agents is None else int(n_agents)
    files = [Path(p) for p in participants] if participants else shipped_participants()
    venues_map, samples = load_magellan(files, block_m=block_m)
    if tasks:
        wanted = {t.strip() for t in tasks.split(",") if t.strip()}
        unknown = wanted - set(samples["task"])
        if unknown:
            raise UsageError(f"MAGELLAN tasks are D01..D15; unknown: {sorted(unknown)}")
        samples = samples[samples["task"].isin(wanted)].reset_index(drop=True)
    if towns:
        samples = select_towns(samples, venues_map,
                               towns.split(",") if isinstance(towns, str) else towns
                               ).reset_index(drop=True)
    layouts = sorted(samples["layout"].unique())
    venues = [venues_map[name] for name in layouts]
    role, note = (("humans (MAGELLAN participant file)", "given with --humans, seek trips")
                  if participants else ("humans (MAGELLAN, real)", "real participant, seek trips"))
    humans = Side(samples, None, tuple(InputRecord.from_file(
        role, p, note=note, shown_as=display_path(p)) for p in files),
        parameters={"block_m (stated scale)": block_m})
    like = simulate_like or (lambda v, h, k, sd: simulate_like_trips(v, h, k, sd, quiet=quiet))
    selected = {v.name: v.select(tasks) for v in venues}

    agent_trials: list[pd.DataFrame] = []

    def agents_for(v: Venue, tmp: Path) -> Side:
        h = samples[samples["layout"] == v.name]
        s, t = like(v, h, n, seed)
        if t is not None and "like_subject" in t.columns:
            agent_trials.append(t[[*KEY, "like_subject", "like_trial"]])
        path = safe_child(tmp / "trajectories", f"agents-{v.name}", suffix=".parquet")
        write_trajectories(s, path, t, metadata={"seed": seed, "n_agents_per_trip": n,
                                                 "layout": v.name, "like": "MAGELLAN seek trips"})
        rec = InputRecord(f"agents {v.name}", f"trajectories/{path.name}", sha256_file(path),
                          False, f"simulated here: {n} SNAP agents per seek trip, seed {seed}")
        return Side(s, t, (rec,), parameters=config_dict(default_agent_config()),
                    seeds={f"agents:{v.name}": seed}, simulated=True,
                    starts={(v.name, tid): "human" for tid in sorted(h["task"].unique())},
                    start_adjustments={(v.name, k): a for k, a in (
                        (t.attrs.get("start_adjustments") or {}) if t is not None
                        else {}).items()})

    def extra(tmp: Path, result: Any) -> list:
        trials = result.trials
        if agent_trials:
            trials = trials.merge(pd.concat(agent_trials, ignore_index=True), on=list(KEY),
                                  how="left")
        trips, towns = street_path_tables(trials, block_m)
        # the headline says how often each side reached the store (summary is read after this)
        rates = result.trials.groupby("source")["reached_goal"].agg(["mean", "size"])
        summary.append("goal reached: " + "; ".join(
            f"{'SNAP agents' if src == 'agent' else 'humans'} {100 * r['mean']:.1f}% of "
            f"{int(r['size'])} trials" for src, r in rates.iterrows()))
        cap = (f"MAGELLAN seek trips: human vs SNAP agent vs shortest street path (medians). "
               f"Real participants (Manning et al. 2014). Metres at the stated scale of "
               f"{block_m:g} m per block; the ratios are scale-free.")
        tabs = [ResultTable("magellan_street_paths", towns, cap),
                ResultTable("magellan_trips", trips, "One row per human seek trip; agent "
                            "columns average the agents started at that trip's start.")]
        for tab in tabs:
            write_result_table(tab, tmp / "tables")
        return tabs

    params = {"study": "MAGELLAN (real participants)", "participants": len(files),
              "towns": ",".join(layouts), "seed": seed, "n_agents per seek trip": n,
              "block_m (stated scale)": block_m, "agent speed (m/s)": 1.0}
    summary = [f"MAGELLAN: {samples['subject'].nunique()} real participants, "
               f"{samples.groupby(['layout', 'task', 'subject']).ngroups} seek trips in "
               f"{len(layouts)} towns; agents start where each trip started."]
    caveats = [f"MAGELLAN gives no metres-per-block scale: metres use a stated {block_m:g} m "
               "per block (small enough for the SNAP agent's 1 m state grid to stay the size of "
               "the paper's layouts); compare the scale-free ratios.",
               "MAGELLAN drivers drove a taxi on streets; the SNAP agent walks the same street "
               "network at 1.0 m/s, so times are not comparable, lengths are."]
    # Frechet / DTW between thousands of long street trips is the slow part of the analysis and
    # not part of this comparison; figures as PNG only (the report inlines PNG).
    overrides = {"formats": ("png",), "similarity": False, **(analysis_overrides or {})}
    return run_comparison(
        out=Path(out), command=command or "reproduce --study magellan",
        title="MAGELLAN real participants vs SNAP agents", venues=venues, layout_records=[],
        tasks=selected, humans=humans, agents_for=agents_for, seed=seed, parameters=params,
        summary_extra=summary, caveats=caveats, analysis=analysis, analysis_overrides=overrides,
        quiet=quiet, extra_tables=extra)
