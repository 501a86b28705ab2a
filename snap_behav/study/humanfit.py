"""Fit the synthetic cohort's scale-free parameters to real trips (issue 19 item 3).

The model is :mod:`snap_behav.humans.synthetic` (a human-like wayfinder, not the SNAP agent).
Every real trip is replayed by the model from the trip's own first sample to its task's goal on
the same test-time plan (:func:`simulate_like`), measured exactly as people are
(:func:`snap_behav.analysis.metrics.trial_metrics`, the decision points' turns), and the
parameters are chosen by the simulated method of moments
(:mod:`snap_behav.analysis.humanfit`): the point of a stated grid that minimises the weighted
distance between the model's and the people's moments.

Only scale-free parameters are fitted (:data:`FIT_PARAMETERS`): route-cost noise, wrong-turn
probability per decision point, the between-person spread of ability and, with topological
wrong turns (``FitConfig.wrong_turn_unit = "junctions"``, the default here), the mean number of
roadmap branches a wrong turn follows (``wrong_turn_edges``: its length in the plan's own unit,
junction to junction). Walking speed, door behaviour, logging and every length in metres
(cost-noise correlation length, view distance, the indoor wrong-turn distance) stay the indoor
model's (:class:`~snap_behav.humans.synthetic.SynthConfig` defaults): MAGELLAN participants
drove taxis through towns without doors, so nothing about walking or doors can be learnt from
them, and the fit is never the default indoor cohort. The wrong-turn unit is a model choice,
not fitted: ``"junctions"`` because the drivers' detours are whole blocks (a first fit with the
indoor ``"metres"`` wrong turns, 2-6 m, failed its held-out check: KS 0.667 on towns A-B).

Common random numbers: the seeds of every simulated trip, and each simulated participant's
ability draw ``z``, depend only on the seed, the trip and the replica, never on the parameters,
so the objective changes with the parameters alone (a smooth surface for the search).

Search: block-coordinate descent over the grid (:data:`SEARCH_BLOCKS`: each block in turn over
all combinations of its grid values, the other parameters held, until a full cycle changes
nothing, at most ``max_cycles`` cycles), starting from the indoor values; every evaluated point
is kept in the result's table. The wrong-turn rate and the wrong-turn length form one block:
both make detours, so they trade off along a ridge that one-at-a-time steps stop on (a recovery
run on SYNTHETIC town trips did: truth 0.2 / 2 branches, found 0.4 / 1).
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from snap_behav.analysis.humanfit import (
    TRIP_KEY,
    held_out,
    moment_scales,
    smm_distance,
    trip_moments,
)
from snap_behav.catalog import Venue
from snap_behav.errors import InputError, UsageError
from snap_behav.humans.synthetic import SynthConfig, _log_samples, simulate_trial

#: The fitted parameters (scale-free; module docstring).
FIT_PARAMETERS = ("cost_noise_sd", "p_wrong_turn", "ability_sd", "wrong_turn_edges")
#: Allowed range of each fitted parameter.
BOUNDS: dict[str, tuple[float, float]] = {"cost_noise_sd": (0.0, 10.0),
                                          "p_wrong_turn": (0.0, 1.0),
                                          "ability_sd": (0.0, 10.0),
                                          "wrong_turn_edges": (1.0, 10.0)}
#: The default search grid (the indoor values 0.25 / 0.08 / 0.5 / 1 are on it; it reaches far
#: beyond them because a first MAGELLAN fit on towns A-B, metres wrong turns, ended on the
#: edge of a narrower grid, cost_noise_sd 1.0 and p_wrong_turn 0.32, and a first junctions
#: fit there on cost_noise_sd 0.1 and wrong_turn_edges 5).
DEFAULT_GRID: dict[str, tuple[float, ...]] = {
    "cost_noise_sd": (0.0, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0),
    "p_wrong_turn": (0.0, 0.04, 0.08, 0.12, 0.16, 0.24, 0.32, 0.5, 0.75, 1.0),
    "ability_sd": (0.0, 0.25, 0.5, 1.0),
    "wrong_turn_edges": (1.0, 1.5, 2.0, 3.0, 5.0, 8.0),
}
#: Parameters searched together (module docstring), in search order.
SEARCH_BLOCKS: tuple[tuple[str, ...], ...] = (("p_wrong_turn", "wrong_turn_edges"),
                                               ("cost_noise_sd",), ("ability_sd",))
#: Study label of the model's simulated trips.
STUDY = "fitted-model"
#: The parameter sets ``synth-humans --params`` knows besides a JSON file.
PARAMETER_SETS = ("indoor", "fitted-magellan")


@dataclass(frozen=True)
class FitConfig:
    """Settings of a fit.

    Attributes
    ----------
    grid
        Parameter -> grid values (keys among :data:`FIT_PARAMETERS`; a single value fixes it).
    replicas
        Simulated trips per real trip.
    seed
        Seed of the simulated trips and of the moments' bootstrap.
    max_cycles
        Coordinate-descent cycles at most.
    n_boot
        Bootstrap resamples of the moments' standard errors.
    turns
        Include ``turns_per_100m`` (needs the decision points; off skips them).
    turn_window_m, turn_deg
        Turn detection (:class:`snap_behav.analysis.decisions.DecisionConfig`).
    wrong_turn_unit
        The model's wrong turns: ``"junctions"`` (topological, the default of a fit) or
        ``"metres"`` (the indoor model's; ``wrong_turn_edges`` is then fixed at 1).
    """

    grid: Mapping[str, tuple[float, ...]] = field(default_factory=lambda: dict(DEFAULT_GRID))
    replicas: int = 1
    seed: int = 0
    max_cycles: int = 3
    n_boot: int = 200
    turns: bool = True
    turn_window_m: float = 2.0
    turn_deg: float = 45.0
    wrong_turn_unit: str = "junctions"

    def __post_init__(self) -> None:
        from snap_behav.humans.synthetic import WRONG_TURN_UNITS
        from snap_behav.io.checks import number

        if self.wrong_turn_unit not in WRONG_TURN_UNITS:
            raise UsageError(f"wrong_turn_unit must be one of {list(WRONG_TURN_UNITS)}, got "
                             f"{self.wrong_turn_unit!r}")

        unknown = sorted(set(self.grid) - set(FIT_PARAMETERS))
        if unknown:
            raise UsageError(f"grid: only the scale-free parameters {list(FIT_PARAMETERS)} are "
                             f"fitted, got {unknown}")
        for name, values in self.grid.items():
            if not len(values):
                raise UsageError(f"grid: {name} has no values")
            for v in values:
                number(v, source="fit grid", field=name, minimum=BOUNDS[name][0],
                       maximum=BOUNDS[name][1])
        for name, lo in (("replicas", 1), ("max_cycles", 1), ("n_boot", 10)):
            number(getattr(self, name), source="fit", field=name, minimum=lo, maximum=1e6,
                   integer=True)


@dataclass(frozen=True)
class FitResult:
    """What :func:`fit` found.

    Attributes
    ----------
    best
        The fitted parameter values.
    table
        Every evaluated grid point: the parameters, ``distance`` and the simulated moments.
    observed, scales
        The people's moments and their bootstrap standard errors.
    """

    best: dict[str, float]
    table: pd.DataFrame
    observed: pd.Series
    scales: pd.Series


def trips(samples: pd.DataFrame) -> pd.DataFrame:
    """One row per trip of a trajectories table: key, first sample (``x0``, ``y0``)."""
    key = list(TRIP_KEY)
    first = samples.sort_values([*key, "t"], kind="mergesort").groupby(key, sort=True).head(1)
    return first[key].assign(x0=first["x"].to_numpy(dtype=float),
                             y0=first["y"].to_numpy(dtype=float)).reset_index(drop=True)


def config_with(params: Mapping[str, Any], base: SynthConfig | None = None) -> SynthConfig:
    """``base`` (indoor defaults) with the fitted parameters replaced (and
    ``wrong_turn_unit``, the one non-numeric key a parameter file may set)."""
    unknown = sorted(set(params) - set(FIT_PARAMETERS) - {"wrong_turn_unit"})
    if unknown:
        raise UsageError(f"only {list(FIT_PARAMETERS)} can be set, got {unknown}")
    return replace(base or SynthConfig(), **{k: (str(v) if k == "wrong_turn_unit" else float(v))
                                             for k, v in params.items()})


def fit_base(config: FitConfig, base: SynthConfig | None = None) -> SynthConfig:
    """The model a fit varies: ``base`` (indoor defaults) with the fit's wrong-turn unit."""
    return replace(base or SynthConfig(), wrong_turn_unit=config.wrong_turn_unit)


def simulate_like(venues: Mapping[str, Venue], samples: pd.DataFrame,
                  params: Mapping[str, float], *, replicas: int = 1, seed: int = 0,
                  base: SynthConfig | None = None) -> pd.DataFrame:
    """The model's trips on the real trips' own starts and goals (SYNTHETIC rows).

    Trip ``i`` (in key order) replica ``r`` is walked with generator
    ``SeedSequence([seed, i, r])``; simulated participant ``(subject, r)`` has preferred speed
    and ability ``exp(ability_sd * z)`` from ``SeedSequence([seed, subject index, r, 10000])``
    (the indoor speed model; ``z`` does not depend on the parameters). Subjects are written
    ``<subject>~r<r>``, study :data:`STUDY`.
    """
    cfg = config_with(params, base)
    tr = trips(samples)
    subjects = {s: i for i, s in enumerate(sorted(tr["subject"].astype(str).unique()))}
    person: dict[tuple[str, int], tuple[float, float]] = {}
    rows = []
    for i, rec in enumerate(tr.itertuples(index=False)):
        venue = venues[rec.layout]
        task = venue.task(rec.task)
        task = replace(task, start=(float(rec.x0), float(rec.y0)))
        grid = venue.grid(task)
        for r in range(int(replicas)):
            pk = (str(rec.subject), r)
            if pk not in person:
                prng = np.random.default_rng(np.random.SeedSequence(
                    [seed, subjects[pk[0]], r, 10_000]))
                speed = float(np.clip(prng.normal(cfg.speed_mean, cfg.speed_sd),
                                      cfg.speed_min, cfg.speed_max))
                person[pk] = (speed, float(prng.standard_normal()))
            speed, z = person[pk]
            ability = math.exp(cfg.ability_sd * z)
            rng = np.random.default_rng(np.random.SeedSequence([seed, i, r]))
            walk = simulate_trial(venue, task, speed, cfg, rng, ability)
            logged = _log_samples(walk, cfg, rng, grid)
            df = pd.DataFrame(logged)
            df.insert(0, "study", STUDY)
            df.insert(1, "layout", rec.layout)
            df.insert(2, "task", rec.task)
            df.insert(3, "source", "human")
            df.insert(4, "subject", f"{rec.subject}~r{r}")
            df.insert(5, "trial", int(rec.trial))
            df["synthetic"] = True
            rows.append(df)
    return pd.concat(rows, ignore_index=True)


def measure(venues: Mapping[str, Venue], samples: pd.DataFrame, config: FitConfig
            ) -> pd.DataFrame:
    """Per-trip metrics (and ``n_turns`` with ``config.turns``), the same for people and
    model."""
    from snap_behav.analysis.decisions import DecisionConfig, decision_points
    from snap_behav.analysis.humanfit import with_turn_counts
    from snap_behav.analysis.metrics import trial_metrics

    m = trial_metrics(samples, venues)
    if config.turns:
        dcfg = DecisionConfig(turn_deg=config.turn_deg, turn_window_m=config.turn_window_m)
        pts = decision_points(samples, venues, dcfg, kinds=("turn",))
        m = with_turn_counts(m, pts)
    return m


def fit(venues: Mapping[str, Venue], samples: pd.DataFrame, config: FitConfig = FitConfig(),
        *, base: SynthConfig | None = None, progress: bool = False) -> FitResult:
    """Fit :data:`FIT_PARAMETERS` to the trips of ``samples`` (module docstring)."""
    base = fit_base(config, base)
    observed_trips = measure(venues, samples, config)
    observed = trip_moments(observed_trips)
    scales = moment_scales(observed_trips, n_boot=config.n_boot, seed=config.seed)
    grid = {k: tuple(float(v) for v in config.grid.get(k, (getattr(base, k),)))
            for k in FIT_PARAMETERS}
    if base.wrong_turn_unit == "metres":  # no branches to count: the parameter has no effect
        grid["wrong_turn_edges"] = (base.wrong_turn_edges,)
    start = {k: min(vals, key=lambda v, k=k: abs(v - getattr(base, k)))
             for k, vals in grid.items()}
    seen: dict[tuple[float, ...], dict[str, Any]] = {}

    def evaluate(point: dict[str, float]) -> float:
        key = tuple(point[k] for k in FIT_PARAMETERS)
        if key not in seen:
            sim = simulate_like(venues, samples, point, replicas=config.replicas,
                                seed=config.seed, base=base)
            mom = trip_moments(measure(venues, sim, config))
            d = smm_distance(observed, mom, scales)
            seen[key] = {**point, "distance": d, **{f"model_{k}": v for k, v in mom.items()}}
            if progress:
                print(f"fit {point} -> {d:.3f}", flush=True)
        return seen[key]["distance"]

    best = dict(start)
    best_d = evaluate(best)
    for _ in range(config.max_cycles):
        changed = False
        for block in SEARCH_BLOCKS:
            for values in itertools.product(*(grid[k] for k in block)):
                cand = {**best, **dict(zip(block, values, strict=True))}
                d = evaluate(cand)
                if d < best_d - 1e-12:
                    best, best_d, changed = cand, d, True
        if not changed:
            break
    table = pd.DataFrame(list(seen.values())).sort_values("distance", kind="mergesort")
    return FitResult(best, table.reset_index(drop=True), observed, scales)


def held_out_check(venues: Mapping[str, Venue], samples: pd.DataFrame,
                   params: Mapping[str, float], config: FitConfig = FitConfig(), *,
                   base: SynthConfig | None = None) -> dict[str, float]:
    """The model with ``params`` on held-out people's trips: KS statistic and median
    difference of the excess ratios (:func:`snap_behav.analysis.humanfit.held_out`)."""
    people = measure(venues, samples, replace(config, turns=False))
    sim = simulate_like(venues, samples, params, replicas=config.replicas,
                        seed=config.seed + 1, base=fit_base(config, base))
    return held_out(people, measure(venues, sim, replace(config, turns=False)))


def write_params(path: str | Path, result: FitResult, *, held: Mapping[str, Any] | None,
                 config: FitConfig, fit_on: Sequence[str], test_on: Sequence[str],
                 command: str, extra: Mapping[str, Any] | None = None) -> Path:
    """The fitted parameter set as JSON (what ``synth-humans --params FILE`` reads)."""
    from snap_behav.io.safe import write_text_atomic

    doc = {
        "kind": "fitted-human-parameters",
        "parameters": {k: float(v) for k, v in result.best.items()},
        "wrong_turn_unit": config.wrong_turn_unit,
        "fitted": list(FIT_PARAMETERS),
        "kept_from_indoor_model": "walking speed, door behaviour, logging, lengths in metres",
        "fit_on": list(fit_on), "test_on": list(test_on),
        "observed_moments": {k: float(v) for k, v in result.observed.items()},
        "moment_scales": {k: float(v) for k, v in result.scales.items()},
        "best_distance": float(result.table["distance"].iloc[0]),
        "model_moments": {k[len("model_"):]: float(v) for k, v in result.table.iloc[0].items()
                          if str(k).startswith("model_")},
        "grid_points_evaluated": int(len(result.table)),
        "evaluated": [{k: float(r[k]) for k in (*FIT_PARAMETERS, "distance") if k in r}
                      for r in result.table.to_dict("records")],
        "held_out": dict(held) if held else None,
        "config": {k: (dict(v) if isinstance(v, Mapping) else v)
                   for k, v in asdict(config).items()},
        "command": command, **(dict(extra) if extra else {}),
    }
    write_text_atomic(Path(path), json.dumps(doc, indent=2, sort_keys=False, default=list) + "\n")
    return Path(path)


@dataclass(frozen=True)
class MagellanFit:
    """What :func:`fit_magellan` fitted, checked and wrote.

    Attributes
    ----------
    result
        The fit (:class:`FitResult`).
    held
        The held-out check (:func:`held_out_check`).
    fit_on, test_on
        The participants fitted on and held out.
    fit_trips, test_trips
        Their seek trips in the towns used.
    towns
        The towns used (layout names).
    path
        The written parameter file.
    """

    result: FitResult
    held: dict[str, float]
    fit_on: tuple[str, ...]
    test_on: tuple[str, ...]
    fit_trips: int
    test_trips: int
    towns: tuple[str, ...]
    path: Path


def fit_magellan(out: str | Path, fit_on: Sequence[str], test_on: Sequence[str],
                 config: FitConfig, *, towns: Sequence[str] | None = None, command: str = "",
                 progress: bool = False) -> MagellanFit:
    """Fit the model on shipped MAGELLAN participants, check it on others, write the JSON.

    Loads the participants' seek trips (at the stated scale,
    :data:`~snap_behav.study.magellan.MAGELLAN_BLOCK_M`), keeps the named towns, fits on
    ``fit_on`` (:func:`fit`), checks on ``test_on`` (:func:`held_out_check`) and writes the
    parameter file that ``synth-humans --params`` reads (:func:`write_params`).

    Parameters
    ----------
    out
        The parameter file (.json).
    fit_on, test_on
        Participant ids (disjoint; among the shipped four).
    config
        :class:`FitConfig` (its ``turn_window_m`` in metres of the towns: 0.3 of a block).
    towns
        Town letters (``A`` .. ``H``; default all).
    command
        The command line recorded in the file.
    progress
        Progress lines of the fit.

    Returns
    -------
    MagellanFit

    Raises
    ------
    UsageError
        Shared or unknown participants, unknown towns, or no trip left on either side.

    Examples
    --------
    >>> from snap_behav.study.humanfit import FitConfig, fit_magellan
    >>> run = fit_magellan("fit.json", ["MAG003"], ["MAG093"], FitConfig(),
    ...                    towns=["A"])  # doctest: +SKIP
    >>> run.held["ks"] < 0.5  # doctest: +SKIP
    True
    """
    from snap_behav.humans.magellan import load_magellan, select_towns, shipped_participants
    from snap_behav.study.magellan import MAGELLAN_BLOCK_M

    fit_ids, test_ids = list(fit_on), list(test_on)
    both = sorted(set(fit_ids) & set(test_ids))
    if both:
        raise UsageError(f"--fit and --test share participants {both}; hold out others")
    files = {p.stem: p for p in shipped_participants()}
    unknown = sorted(set(fit_ids + test_ids) - set(files))
    if unknown:
        raise UsageError(f"unknown participants {unknown}; shipped: {sorted(files)}")
    venues, samples = load_magellan([files[i] for i in sorted(set(fit_ids + test_ids))],
                                    block_m=MAGELLAN_BLOCK_M)
    if towns:
        samples = select_towns(samples, venues, towns, option="--towns")
    fit_s = samples[samples["subject"].isin(fit_ids)].reset_index(drop=True)
    test_s = samples[samples["subject"].isin(test_ids)].reset_index(drop=True)
    if not len(fit_s) or not len(test_s):
        raise UsageError("no seek trip of the --fit or the --test participants in those towns")
    res = fit(venues, fit_s, config, progress=progress)
    held = held_out_check(venues, test_s, res.best, config)
    keys = list(TRIP_KEY)
    fit_trips, test_trips = int(fit_s.groupby(keys).ngroups), int(test_s.groupby(keys).ngroups)
    used = tuple(sorted(set(samples["layout"])))
    path = write_params(out, res, held=held, config=config, fit_on=fit_ids, test_on=test_ids,
                        command=command,
                        extra={"study": "MAGELLAN (Manning et al. 2014), real",
                               "block_m": MAGELLAN_BLOCK_M, "fit_trips": fit_trips,
                               "test_trips": test_trips, "towns": list(used)})
    return MagellanFit(res, held, tuple(fit_ids), tuple(test_ids), fit_trips, test_trips, used,
                       path)


def shipped_params_path() -> Path:
    """``data/magellan/fitted-humans.json`` (the shipped MAGELLAN fit)."""
    from snap_behav.resources import resource_dir

    return resource_dir("magellan") / "fitted-humans.json"


def load_params(spec: str) -> tuple[str, dict[str, Any]]:
    """``(name, parameters)`` of a ``synth-humans --params`` value: ``indoor`` (the model's
    defaults, nothing replaced), ``fitted-magellan`` (the shipped fit) or a JSON file written
    by :func:`write_params`. The parameters include ``wrong_turn_unit`` when the file names
    one (files written before it existed have the indoor ``"metres"``).

    Raises
    ------
    InputError
        A file that is not such a document, or parameters outside :data:`FIT_PARAMETERS`.
    """
    from snap_behav.io import checks
    from snap_behav.io.text import parse_json, read_text

    if spec == "indoor":
        return "indoor", {}
    path = shipped_params_path() if spec == "fitted-magellan" else Path(spec)
    if spec not in PARAMETER_SETS and not path.is_file():
        raise UsageError(f"--params: expected {' or '.join(PARAMETER_SETS)} or a JSON file "
                         f"written by fit-humans, got {spec!r}")
    if not path.is_file():
        raise InputError("the shipped fitted parameter set is missing (run snap-behav "
                         "fit-humans --study magellan --out data/magellan/fitted-humans.json)",
                         source=path)
    doc = parse_json(read_text(path, "a fitted parameter set (JSON)", max_bytes=1 << 20), path)
    doc = checks.mapping_of(doc, source=path)
    if doc.get("kind") != "fitted-human-parameters":
        raise InputError("expected kind 'fitted-human-parameters'", source=path, field="kind")
    params = checks.mapping_of(doc.get("parameters"), source=path, field="parameters")
    checks.closed_keys(params, FIT_PARAMETERS, source=path, what="parameter")
    out: dict[str, Any] = {k: checks.number(v, source=path, field=f"parameters/{k}",
                                            minimum=BOUNDS[k][0], maximum=BOUNDS[k][1])
                           for k, v in params.items()}
    if "wrong_turn_unit" in doc:
        from snap_behav.humans.synthetic import WRONG_TURN_UNITS

        unit = doc["wrong_turn_unit"]
        if unit not in WRONG_TURN_UNITS:
            raise InputError(f"expected one of {list(WRONG_TURN_UNITS)}, got {unit!r}",
                             source=path, field="wrong_turn_unit")
        out["wrong_turn_unit"] = unit
    return (spec if spec in PARAMETER_SETS else str(path)), out
