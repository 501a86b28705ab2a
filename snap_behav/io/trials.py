"""The trials of a trajectories table: which samples form each trial, in time order.

:func:`index_trials` is the one grouping of a samples table into trials by
:data:`~snap_behav.io.tables.KEY` that the analysis (metrics, similarity, likeness) and the
plots (trajectory figures) share; it lives here, below both, so that ``plots`` needs nothing
from ``analysis``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from snap_behav.errors import SchemaError
from snap_behav.io.tables import KEY


@dataclass(frozen=True)
class TrialIndex:
    """Trials of a samples table: ``order`` sorts the samples so trials are contiguous in time.

    Attributes
    ----------
    order
        ``(n_samples,)`` permutation (or None when the table is already grouped and in time order).
    starts
        ``(n_trials + 1,)`` offsets of each trial's first sample in the ordered samples.
    keys
        One row per trial: the :data:`~snap_behav.io.tables.KEY` columns.
    """

    order: np.ndarray | None
    starts: np.ndarray
    keys: pd.DataFrame

    @property
    def n_trials(self) -> int:
        """Number of trials.

        Examples
        --------
        >>> import numpy as np
        >>> import pandas as pd
        >>> from snap_behav.io.trials import TrialIndex
        >>> TrialIndex(None, np.array([0, 3, 5]), pd.DataFrame()).n_trials
        2
        """
        return len(self.starts) - 1

    @property
    def sizes(self) -> np.ndarray:
        """Samples per trial, ``(n_trials,)``.

        Examples
        --------
        >>> import numpy as np
        >>> import pandas as pd
        >>> from snap_behav.io.trials import TrialIndex
        >>> TrialIndex(None, np.array([0, 3, 5]), pd.DataFrame()).sizes.tolist()
        [3, 2]
        """
        return np.diff(self.starts)

    def trial_of_sample(self) -> np.ndarray:
        """``(n_samples,)`` trial number of each (ordered) sample."""
        return np.repeat(np.arange(self.n_trials), self.sizes)

    def take(self, values: np.ndarray) -> np.ndarray:
        """``values`` (one per sample, table order) in trial order."""
        v = np.asarray(values)
        return v if self.order is None else v[self.order]


def index_trials(samples: pd.DataFrame, source: str = "<samples>") -> TrialIndex:
    """Group ``samples`` into trials by :data:`KEY`, in time order within each trial.

    Already-grouped, time-ordered tables (what :func:`snap_behav.io.tables.check_table` writes)
    are used as they are; otherwise a stable sort by (trial, t) is applied.
    """
    missing = [c for c in (*KEY, "t", "x", "y") if c not in samples.columns]
    if missing:
        raise SchemaError(f"missing required column(s) {missing}", source=source, field=missing[0])
    codes = np.zeros(len(samples), dtype=np.int64)
    radix = 1
    # one integer code per key combination (mixed radix over the factorised key columns)
    for c in KEY:
        f, uniq = pd.factorize(samples[c], sort=False)
        n = max(len(uniq), 1)
        if radix * n > 2**62:  # keep the code compact instead of overflowing
            codes, u = pd.factorize(codes, sort=False)
            radix = max(len(u), 1)
        codes = codes * n + f
        radix *= n
    t = samples["t"].to_numpy(dtype=float)
    change = np.empty(len(codes), dtype=bool)
    if len(codes):
        change[0] = True
        np.not_equal(codes[1:], codes[:-1], out=change[1:])
    run_starts = np.flatnonzero(change)
    n_groups = len(np.unique(codes[run_starts])) if len(codes) else 0
    order = None
    back_in_time = len(t) > 1 and bool(np.any((np.diff(t) < 0) & ~change[1:]))
    if n_groups != len(run_starts) or back_in_time:
        order = np.lexsort((t, codes))
        codes_o = codes[order]
        change = np.empty(len(codes_o), dtype=bool)
        change[0] = True
        np.not_equal(codes_o[1:], codes_o[:-1], out=change[1:])
        run_starts = np.flatnonzero(change)
    first_rows = run_starts if order is None else order[run_starts]
    keys = samples.iloc[first_rows][list(KEY)].reset_index(drop=True)
    starts = np.append(run_starts, len(codes)).astype(np.int64)
    return TrialIndex(order, starts, keys)
