"""Benchmark: the mixed model of ``analyze`` on large per-trial tables (SYNTHETIC).

``path_length_m ~ source * task + (1 | source/subject)`` fitted by
:func:`snap_behav.analysis.stats.mixed_model` with the grouped REML (``reml-grouped``,
:mod:`snap_behav.analysis.lmm`) on per-trial tables of ``--sizes`` trials, and with statsmodels'
MixedLM too on those of at most ``--mixedlm-max`` trials (same estimates expected). The table:
half agent, half human; subjects of ``--per-subject`` consecutive trials; five tasks drawn at
random; path length = 30 + 3 * task index - 4 * agent + subject effect (sd 3) + noise (sd 5).

Each fit runs in its own process: wall and CPU seconds of the fit alone (the table is built
first), and the process's peak resident memory from the end of the table's building on
(``peak_mb``: the peak is reset there through Linux ``/proc/self/clear_refs``) and how far the
fit raised it above the resident memory before the fit (``fit_peak_over_table_mb``). Run::

    nice -n 10 .venv/bin/python benchmarks/bench_lmm.py --sizes 20000 1000000 10000000 \\
        --out benchmarks/results/dask

Two more measurements of the statistics phase, each on its own:

- ``--statistics TRIALS.parquet``: :func:`snap_behav.analysis.pipeline.summarise` (Tables 2-3,
  rates, both agent-vs-human tables with 2,000 bootstrap resamples, the mixed model) on a
  per-trial table, e.g. the one ``bench_dask.py`` wrote (``/tmp/snap-bench-dask/an-dask/``),
  with one agent-vs-human table and the mixed model also timed alone; wall / CPU seconds and
  peak memory;
- ``--bootstrap-trials N``: :func:`snap_behav.analysis.stats.bootstrap_diff_ci` on two SYNTHETIC
  groups of N values, at 20 and 200 resamples: traced peak memory (``tracemalloc``; numpy's
  arrays are traced) beside the size the ``n_boot x n`` index matrix would have.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path


def table(n: int, per_subject: int, seed: int):
    """The SYNTHETIC per-trial table (columns the mixed model reads, plus layout/synthetic)."""
    import numpy as np
    import pandas as pd

    rng = np.random.default_rng(seed)
    trial = np.arange(n)
    subj = trial // per_subject
    agent = subj % 2 == 1
    n_subj = int(subj[-1]) + 1
    task = rng.integers(0, 5, n)
    y = (30 + 3 * task - 4 * agent + rng.normal(0, 3, n_subj)[subj] + rng.normal(0, 5, n))
    return pd.DataFrame({
        "layout": "deepmind", "source": np.where(agent, "agent", "human"),
        "subject": pd.Series(subj).map("s{:07d}".format).to_numpy(),
        "task": np.array(["T1", "T2", "T3", "T4", "T5"])[task], "path_length_m": y,
        "synthetic": True})


def _status_mb(field: str) -> float:
    """A memory line of /proc/self/status (VmRSS: now, VmHWM: peak), in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024
    return float("nan")


def fit_once(n: int, per_subject: int, fitter: str) -> dict:
    from snap_behav.analysis.stats import mixed_model

    t0 = time.perf_counter()
    df = table(n, per_subject, 0)
    build = time.perf_counter() - t0
    Path("/proc/self/clear_refs").write_text("5")  # VmHWM := VmRSS (the table's peak is past)
    rss0 = _status_mb("VmRSS")
    load0 = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    res = mixed_model(df, "path_length_m", fitter=fitter)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    terms = res.terms.set_index("term")
    return {"trials": n, "subjects": res.n_groups, "fitter": fitter, "method": res.method,
            "converged": res.converged, "wall_s": wall, "cpu_s": cpu, "table_s": build,
            "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "rss_before_fit_mb": rss0, "fit_peak_over_table_mb": _status_mb("VmHWM") - rss0,
            "loadavg": [load0, os.getloadavg()[0]],
            "source_agent": float(terms.loc["source[agent]", "estimate"]),
            "source_agent_se": float(terms.loc["source[agent]", "se"]),
            "subject_variance": float(terms.loc["subject variance", "estimate"]),
            "warnings": list(res.warnings)}


def statistics_phase(path: Path) -> dict:
    import pandas as pd

    from snap_behav.analysis import stats as st
    from snap_behav.analysis.pipeline import AnalysisConfig, summarise

    tr = pd.read_parquet(path)
    out: dict = {"table": str(path), "trials": len(tr), "n_boot": 2000,
                 "subjects": int(tr.groupby(["source", "subject"]).ngroups),
                 "rss_before_mb": _status_mb("VmRSS"), "loadavg_before": os.getloadavg()[0]}

    def clock(name, f):
        t0, c0 = time.perf_counter(), time.process_time()
        r = f()
        out[name] = {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}
        return r

    clock("compare_sources_path_length",
          lambda: st.compare_sources(tr, "path_length_m", n_boot=2000, seed=0))
    layout = sorted(tr["layout"].unique())[0]
    mm = clock("mixed_model", lambda: st.mixed_model(tr, "path_length_m", layout=layout))
    out["mixed_model"].update(method=mm.method, n_obs=mm.n_obs, n_groups=mm.n_groups,
                              warnings=list(mm.warnings))
    clock("summarise", lambda: summarise(tr, AnalysisConfig(figures=False, n_boot=2000)))
    out["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out["loadavg_after"] = os.getloadavg()[0]
    return out


def bootstrap_memory(n: int) -> dict:
    import tracemalloc

    import numpy as np

    from snap_behav.analysis.stats import BOOT_BLOCK, bootstrap_diff_ci

    rng = np.random.default_rng(0)
    a, b = rng.normal(30, 5, n), rng.normal(26, 5, n)
    out: dict = {"trials_per_group": n, "synthetic": True, "boot_block": BOOT_BLOCK, "runs": []}
    for n_boot in (20, 200):
        tracemalloc.start()
        t0, c0 = time.perf_counter(), time.process_time()
        ci = bootstrap_diff_ci(a, b, n_boot=n_boot, seed=0)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
        out["runs"].append({"n_boot": n_boot, "ci": list(ci), "wall_s": wall, "cpu_s": cpu,
                            "traced_peak_mb": peak, "index_matrix_mb": n_boot * n * 8 / 1e6,
                            "draws_per_cpu_s": 2 * n_boot * n / cpu})
    out["loadavg"] = os.getloadavg()[0]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[20_000, 1_000_000])
    ap.add_argument("--per-subject", type=int, default=100)
    ap.add_argument("--mixedlm-max", type=int, default=20_000,
                    help="also fit statsmodels' MixedLM up to this many trials")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--statistics", type=Path, default=None, metavar="TRIALS.parquet",
                    help="time the statistics phase on this per-trial table (only that)")
    ap.add_argument("--bootstrap-trials", type=int, default=None, metavar="N",
                    help="measure the bootstrap's memory on two groups of N (only that)")
    ap.add_argument("--child", nargs=2, default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.statistics or a.bootstrap_trials:
        res = (statistics_phase(a.statistics) if a.statistics
               else bootstrap_memory(a.bootstrap_trials))
        text = json.dumps(res, indent=1, sort_keys=True) + "\n"
        print(text, end="")
        if a.out:
            a.out.mkdir(parents=True, exist_ok=True)
            name = (f"bench_statistics_{res['trials']}.json" if a.statistics
                    else f"bench_bootstrap_{a.bootstrap_trials}.json")
            (a.out / name).write_text(text)
        return
    if a.child:
        print(json.dumps(fit_once(int(a.child[0]), a.per_subject, a.child[1])))
        return
    runs = []
    for n in a.sizes:
        for fitter in (("mixedlm", "reml-grouped") if n <= a.mixedlm_max
                       else ("reml-grouped",)):
            r = subprocess.run([sys.executable, __file__, "--per-subject", str(a.per_subject),
                                "--child", str(n), fitter], capture_output=True, text=True)
            if r.returncode:
                raise SystemExit(r.stderr[-3000:])
            runs.append(json.loads(r.stdout.strip().splitlines()[-1]))
            x = runs[-1]
            print(f"SYNTHETIC {n:,} trials, {x['subjects']:,} subjects, {fitter}: "
                  f"{x['method']} in {x['wall_s']:.2f} s ({x['cpu_s']:.2f} CPU-s), peak "
                  f"{x['peak_mb']:.0f} MB (the fit {x['fit_peak_over_table_mb']:.0f} MB over the "
                  f"table), agent effect {x['source_agent']:.4f} "
                  f"(se {x['source_agent_se']:.4f}), subject variance "
                  f"{x['subject_variance']:.4f}; load {x['loadavg'][0]:.1f}", flush=True)
    if a.out:
        a.out.mkdir(parents=True, exist_ok=True)
        path = a.out / f"bench_lmm_{a.per_subject}_per_subject.json"
        path.write_text(json.dumps({"synthetic": True, "per_subject": a.per_subject,
                                    "cpus": os.cpu_count(), "runs": runs}, indent=1,
                                   sort_keys=True) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
