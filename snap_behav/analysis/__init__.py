"""Per-trial metrics, the paper's group tables (Tables 2-3), statistics and the analysis run.

Public entry points:

- :func:`trial_metrics` -- one row of metrics per trial (definitions in
  :data:`METRIC_DEFINITIONS`);
- :func:`table2`, :func:`table3`, :func:`rates` -- group tables beside the paper's numbers
  (:mod:`snap_behav.paper`);
- :func:`compare_sources`, :func:`mixed_model` -- statistics;
- :func:`similarity_to_astar`, :func:`source_similarity` -- Frechet / DTW / Hausdorff;
- :func:`likeness` -- route-prediction scores of candidate models on human trials
  (:mod:`snap_behav.analysis.likeness`); decision points in :mod:`snap_behav.analysis.decisions`;
- :func:`run_analysis` -- all of it, written to a folder (used by ``analyze`` and ``compare``).
"""

from snap_behav.analysis.likeness import LikenessConfig, LikenessResult, likeness
from snap_behav.analysis.metrics import (
    METRIC_COLUMNS,
    METRIC_DEFINITIONS,
    MetricsConfig,
    reference_paths,
    trial_metrics,
)
from snap_behav.analysis.pipeline import AnalysisConfig, AnalysisResult, analyse, run_analysis
from snap_behav.analysis.similarity import (
    discrete_frechet,
    dtw,
    hausdorff,
    similarity_to_astar,
    source_similarity,
)
from snap_behav.analysis.stats import MixedModelResult, compare_sources, mixed_model
from snap_behav.analysis.tables import ResultTable, rates, table2, table3

__all__ = [
    "METRIC_COLUMNS", "METRIC_DEFINITIONS", "AnalysisConfig", "AnalysisResult", "LikenessConfig",
    "LikenessResult", "MetricsConfig",
    "MixedModelResult", "ResultTable", "analyse", "compare_sources", "discrete_frechet", "dtw",
    "hausdorff", "likeness", "mixed_model", "rates", "reference_paths", "run_analysis",
    "similarity_to_astar", "source_similarity", "table2", "table3", "trial_metrics",
]
