"""One analysis run: per-trial metrics, Tables 2-3, rates and statistics, written to a folder.
``snap-behav analyze`` and ``snap-behav compare`` both call it (through :mod:`snap_behav.study`).

The analysis computes and writes tables only; it draws nothing. The figures
(``DIR/figures/<name>.png|svg|pdf``) are asked for by the study
(:func:`snap_behav.study.figures.write_figures`), which reads ``AnalysisConfig.figures`` and
``formats``.

Output folder layout::

    DIR/trials.parquet            per-trial metrics (+ similarity to A*)
    DIR/tables/<name>.csv|md|tex  table2_path_length, table3_astar_overlap, rates,
                                  stats_path_length, stats_overlap, mixed_model_<layout>,
                                  similarity_sources

Every file is written through a temporary file renamed on success.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from snap_behav.analysis import stats as st
from snap_behav.analysis import tables as tb
from snap_behav.analysis.metrics import (
    METRIC_DEFINITIONS,
    MetricsConfig,
    _trial_metrics,
)
from snap_behav.analysis.similarity import similarity_from_metrics, source_similarity
from snap_behav.analysis.writers import write_result_table
from snap_behav.catalog import Venue
from snap_behav.io.tables import KEY, write_table

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AnalysisConfig:
    """Settings of one run (the CLI maps onto these one to one).

    Attributes
    ----------
    metrics
        :class:`~snap_behav.analysis.metrics.MetricsConfig`.
    similarity
        Compute Frechet / DTW / Hausdorff to A* per trial, and between sources.
    similarity_step
        Resampling step (m) of the similarity measures.
    n_boot
        Bootstrap resamples of the CI of the agent - human difference.
    seed
        Seed of the bootstrap, the pair sampling and the plot jitter.
    figures
        Whether the study draws the figures (:func:`snap_behav.study.figures.write_figures`;
        the analysis itself draws none).
    formats
        Figure formats (the study's figure step).
    """

    metrics: MetricsConfig = MetricsConfig()
    similarity: bool = True
    similarity_step: float = 1.0
    n_boot: int = 10_000
    seed: int = 0
    figures: bool = True
    formats: tuple[str, ...] = ("png", "svg", "pdf")


@dataclass
class AnalysisResult:
    """What :func:`run_analysis` computed and wrote.

    ``tables`` maps a table name to its :class:`~snap_behav.analysis.tables.ResultTable`;
    ``mixed`` maps a layout id to its :class:`~snap_behav.analysis.stats.MixedModelResult`;
    ``files`` maps a name (``trials``, ``<table>.<fmt>``, ``<figure>.<fmt>``) to its path.
    """

    trials: pd.DataFrame
    tables: dict[str, tb.ResultTable] = field(default_factory=dict)
    mixed: dict[str, st.MixedModelResult] = field(default_factory=dict)
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def synthetic(self) -> bool:
        """True when any trial analysed is synthetic."""
        return bool(self.trials["synthetic"].any())


def per_trial(samples: pd.DataFrame, venues: Mapping[str, Venue],
              config: AnalysisConfig = AnalysisConfig(), *, source: str = "<samples>"
              ) -> pd.DataFrame:
    """The per-trial table of :func:`analyse`: metrics (+ similarity to A*), sorted by key.

    Each trial's row depends on that trial's samples only, so the table of a set of trials is
    the concatenation of the tables of any split of it into whole trials (the work units of
    ``analyze --engine dask``, :mod:`snap_behav.study.kernels`)."""
    trials, internals = _trial_metrics(samples, venues, config.metrics, source)
    if config.similarity:
        sim = similarity_from_metrics(internals, step=config.similarity_step)
        trials = trials.merge(sim, on=list(KEY), how="left", validate="one_to_one")
    return trials


def analyse(samples: pd.DataFrame, venues: Mapping[str, Venue],
            config: AnalysisConfig = AnalysisConfig()) -> AnalysisResult:
    """Compute everything of :func:`run_analysis` without writing files."""
    trials = per_trial(samples, venues, config)
    sources_sim = None
    if config.similarity and trials["source"].nunique() >= 1:
        sources_sim = source_similarity(samples, step=config.similarity_step,
                                        max_pairs=SOURCE_PAIRS, seed=config.seed)
    return summarise(trials, config, sources_sim)


#: Trial pairs drawn per (layout, task, pair of sources) for the between-source similarity.
SOURCE_PAIRS = 200


def summarise(trials: pd.DataFrame, config: AnalysisConfig = AnalysisConfig(),
              sources_sim: pd.DataFrame | None = None) -> AnalysisResult:
    """Tables 2-3, rates, statistics and mixed models from the per-trial table alone, plus the
    between-source similarity table ``sources_sim`` (:func:`source_similarity`) when given."""
    res = AnalysisResult(trials)
    for table in (tb.table2(trials), tb.table3(trials), tb.rates(trials)):
        res.tables[table.name] = table
    sources = set(trials["source"])
    if {"agent", "human"} <= sources:
        for metric, name in (("path_length_m", "stats_path_length"),
                             ("overlap_pct", "stats_overlap")):
            df = st.compare_sources(trials, metric, n_boot=config.n_boot, seed=config.seed)
            res.tables[name] = tb.ResultTable(name, df, tb._caption(
                f"Agent vs human on {metric} per task: Welch t, Mann-Whitney U (Holm-corrected "
                "across each layout's tasks), Cohen's d, bootstrap 95% CI of the difference "
                f"(agent - human, {config.n_boot} resamples, seed {config.seed}).", df))
        for layout in sorted(trials["layout"].unique()):
            sub = trials[trials["layout"] == layout]
            if sub["source"].nunique() < 2:
                continue
            mm = st.mixed_model(sub, "path_length_m", layout=layout)
            res.mixed[layout] = mm
            df = mm.terms.assign(layout=layout, method=mm.method, converged=mm.converged,
                                 n_obs=mm.n_obs, n_groups=mm.n_groups,
                                 synthetic=bool(sub["synthetic"].any()))
            name = f"mixed_model_{layout}"
            res.tables[name] = tb.ResultTable(name, df, tb._caption(
                f"Linear mixed model {mm.formula} on {layout} ({_fit_text(mm)}); "
                f"{_baselines_text(mm)}.", df))
    if sources_sim is not None:
        df = sources_sim
        if len(df):
            syn = trials.groupby(["layout", "task"])["synthetic"].any().rename("synthetic")
            df = df.merge(syn.reset_index(), on=["layout", "task"], how="left")
            res.tables["similarity_sources"] = tb.ResultTable("similarity_sources", df,
                                                              tb._caption(
                "Path similarity between trials of two sources per task (discrete Frechet, DTW, "
                f"Hausdorff, m; paths resampled every {config.similarity_step} m; up to 200 "
                f"pairs drawn with seed {config.seed}).", df))
    return res


def _fit_text(mm: st.MixedModelResult) -> str:
    if mm.method == "mixedlm":
        return "REML, statsmodels MixedLM"
    if mm.method == "reml-grouped":
        return "REML from per-subject sums, reml-grouped (snap_behav.analysis.lmm)"
    if mm.fitter == "reml-grouped":
        return "grouped REML failed: OLS with subject-clustered standard errors"
    return "MixedLM failed: OLS with subject-clustered standard errors"


def _baselines_text(mm: st.MixedModelResult) -> str:
    """The caption's baseline levels, as fitted (the intercept's source and task)."""
    parts = []
    if mm.reference_source:
        parts.append(f"source {mm.reference_source}")
    if mm.reference_task:
        parts.append(f"task {mm.reference_task}")
    if not parts:
        return "no factor with more than one level"
    return " and ".join(parts) + (" are the baselines" if len(parts) > 1 else " is the baseline")


def run_analysis(samples: pd.DataFrame, venues: Mapping[str, Venue], out_dir: str | Path,
                 config: AnalysisConfig = AnalysisConfig(), *,
                 provenance: Sequence[str] = ()) -> AnalysisResult:
    """Analyse a trajectories table and write the trials table and the tables under ``out_dir``
    (no figures: :func:`snap_behav.study.figures.write_figures` draws them).

    Parameters
    ----------
    samples
        One trajectories table (humans, agents or both; concatenate several first).
    venues
        ``layout id -> Venue`` for every layout in ``samples``.
    out_dir
        Output folder (created).
    config
        :class:`AnalysisConfig`.
    provenance
        Input file names, stored in the trials table's metadata.

    Examples
    --------
    One short (synthetic) trial on the four-room plan, analysed into a temporary folder:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import pandas as pd
    >>> from snap_behav.analysis.pipeline import run_analysis
    >>> from snap_behav.catalog import load_venue
    >>> samples = pd.DataFrame({"study": "demo", "layout": "fourroom", "task": "T1",
    ...                         "source": "human", "subject": "P01", "trial": 1,
    ...                         "t": [0.0, 0.5, 1.0], "x": [1.5, 2.5, 3.5], "y": 11.5,
    ...                         "synthetic": True})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     res = run_analysis(samples, {"fourroom": load_venue("fourroom")}, Path(tmp) / "out")
    ...     written = sorted(p.relative_to(tmp).as_posix() for p in Path(tmp).rglob("*.csv"))
    >>> sorted(res.tables), res.synthetic, len(res.trials)
    (['rates', 'table2_path_length', 'table3_astar_overlap'], True, 1)
    >>> written  # doctest: +NORMALIZE_WHITESPACE
    ['out/tables/rates.csv', 'out/tables/table2_path_length.csv',
     'out/tables/table3_astar_overlap.csv']
    """
    out = Path(out_dir)
    res = analyse(samples, venues, config)
    return write_analysis(res, out, config, provenance=provenance)


def write_analysis(res: AnalysisResult, out_dir: str | Path,
                   config: AnalysisConfig = AnalysisConfig(), *,
                   provenance: Sequence[str] = ()) -> AnalysisResult:
    """Write what :func:`analyse` / :func:`summarise` computed: the trials table (its metadata
    records ``config`` and ``provenance``) and the tables; the figures are the study's
    (:func:`snap_behav.study.figures.write_figures`)."""
    out = Path(out_dir)
    meta = {"definitions": METRIC_DEFINITIONS, "config": repr(config),
            "inputs": list(provenance), "synthetic": res.synthetic}
    res.files["trials"] = write_table(res.trials, out / "trials.parquet", meta)
    for name, table in res.tables.items():
        display = tb.wide(table) if name in ("table2_path_length", "table3_astar_overlap") else None
        for fmt, path in write_result_table(table, out / "tables", display=display).items():
            res.files[f"{name}.{fmt}"] = path
    return res
