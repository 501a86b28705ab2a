"""Benchmark: ``analyze`` and ``sweep`` under ``--engine dask`` (LocalCluster) beside ``local``.

Problem (SYNTHETIC, printed with the results): ``--trials`` trials of ``--samples`` samples on
the DeepMind layout (:func:`bench_metrics.make_samples`: the five tasks' A* paths with smooth
sideways noise), half labelled agent, half human, generated once on disk as a partitioned
dataset (``--trials-per-file`` trials per file = one work unit). The issue's target size is
1,000,000 x 100 = 100 M samples; pass ``--trials 1000000`` on a machine that has the time.

Timed, each engine in its own process (peak memory of that process and, for dask, of each
worker process, from ``getrusage``):

- local: ``analyse_units`` with the local engine (this process reads one file at a time);
- dask: the same on a ``LocalCluster`` of ``--workers`` processes (one thread each);
- the two ``trials.parquet`` files must be byte-identical;
- sweep: ``--sweep-plans`` generated plans x ``--sweep-tasks`` tasks x ``--sweep-n`` agents,
  one seed, local vs dask, outputs compared byte for byte.

Both analyses run without figures, and without the similarity measures unless ``--similarity``.

The issue's run (results in ``benchmarks/results/dask/``)::

    nice -n 10 .venv/bin/python benchmarks/bench_dask.py --trials 1000000 --similarity \
        --local-units 20 --out benchmarks/results/dask

The driver fits the mixed model on the whole per-trial table (above
:data:`~snap_behav.analysis.stats.MIXEDLM_MAX_ROWS` trials with the grouped REML,
``reml-grouped``); ``--mixed-subjects N`` (off by default) fits it on the first N subjects
only, as the runs before the grouped REML had to (:func:`_cap_mixed_model`).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _worker_peak_mb() -> float:
    import resource as r

    return r.getrusage(r.RUSAGE_SELF).ru_maxrss / 1024


def generate(folder: Path, n_trials: int, k: int, per_file: int, seed: int,
             per_subject: int = 100) -> dict:
    """Write the SYNTHETIC dataset in chunks of whole trials (bounded memory); ``per_subject``
    consecutive trials share a subject (the mixed model's cost grows with the subjects)."""
    import pandas as pd
    from bench_metrics import make_samples

    from snap_behav.io.dataset import DatasetWriter
    from snap_behav.io.safe import atomic_dir

    t0 = time.perf_counter()
    import numpy as np

    chunk = per_file * max(1, 50_000 // per_file)
    with atomic_dir(folder) as tmp:
        w = DatasetWriter(tmp, {"synthetic": True, "generator": "benchmarks/bench_dask.py",
                                "trials": n_trials, "samples_per_trial": k, "seed": seed,
                                "trials_per_subject": per_subject},
                          trials_per_file=per_file)
        for lo in range(0, n_trials, chunk):
            n = min(chunk, n_trials - lo)
            s = make_samples(n, k, seed + lo).drop(columns="_traj_id")
            ids = np.arange(lo, lo + n)
            subj = pd.Series(ids // per_subject).map("s{:07d}".format)
            s["subject"] = np.repeat(subj.to_numpy(dtype=object), k)
            s["trial"] = np.repeat(ids % per_subject, k).astype(np.int64)
            w.add(s, source="bench")
        w.close()
    return {"seconds": time.perf_counter() - t0, "files": len(list(folder.rglob("part-*")))}


def _cap_mixed_model(subjects: int) -> None:
    """Fit the mixed model on the first ``subjects`` subjects only (this process; off unless
    ``--mixed-subjects`` is given).

    Kept for comparison with the earlier runs: statsmodels' MixedLM on the whole per-trial
    table (one Python loop over the subjects per likelihood evaluation) stopped unconverged
    after 20+ CPU-min at 1 M trials on this SYNTHETIC data, so those runs capped it; the
    grouped REML now fits the whole table in seconds."""
    import snap_behav.analysis.stats as st

    real = st.mixed_model

    def capped(trials, metric="path_length_m", **kw):
        keep = sorted(trials["subject"].unique())[:subjects]
        return real(trials[trials["subject"].isin(keep)], metric, **kw)

    st.mixed_model = capped


def run_analysis(folder: Path, out: Path, engine: str, workers: int, similarity: bool,
                 max_units: int | None = None, mixed_subjects: int | None = None) -> dict:
    from snap_behav.analysis.pipeline import AnalysisConfig
    from snap_behav.catalog import load_venue
    from snap_behav.study.analyze import analyse_units
    from snap_behav.study.engine import EngineConfig
    from snap_behav.study.kernels import plan_analysis

    if mixed_subjects:
        _cap_mixed_model(mixed_subjects)
    inputs = plan_analysis([folder])
    if max_units:
        inputs.units = inputs.units[:max_units]
    venues = {"deepmind": load_venue("deepmind")}
    cfg = AnalysisConfig(similarity=similarity, figures=False, n_boot=2000)
    ecfg = EngineConfig(engine=engine, workers=workers, progress=False)
    worker_peaks = {}
    load0 = os.getloadavg()
    t0 = time.perf_counter()
    if engine == "dask":
        import snap_behav.study.analyze as an

        real = an.engine_session

        def keep(config):  # read the workers' peak memory before the cluster closes
            import contextlib

            @contextlib.contextmanager
            def session():
                with real(config) as s:
                    yield s
                    worker_peaks.update(s.client.run(_worker_peak_mb))
            return session()

        an.engine_session = keep
    res = analyse_units(inputs, venues, out, cfg, engine=ecfg, provenance=[str(folder)])
    wall = time.perf_counter() - t0
    data = (out / "trials.parquet").read_bytes()
    tm = res.timings
    samples = int(res.trials["n_samples"].sum())
    unit_cpu = (sum(tm["workers_cpu_s"].values()) if tm["workers_cpu_s"]
                else None)  # local: the units run in the driver (see driver_cpu_s)
    return {"engine": engine, "wall_s": wall, "units": len(inputs.units),
            "trials": len(res.trials), "samples": samples,
            "samples_per_s": samples / wall, "units_samples_per_s": samples / tm["units_s"],
            "seconds_per_unit": tm["units_s"] * (workers if engine == "dask" else 1)
            / len(inputs.units), "phases_s": {k: v for k, v in tm.items() if k.endswith("_s")
                                              and not k.endswith("cpu_s")},
            "driver_cpu_s": tm["driver_cpu_s"], "workers_cpu_s": tm["workers_cpu_s"],
            "workers_cpu_total_s": unit_cpu,
            "loadavg_before": load0, "loadavg_after": os.getloadavg(),
            "driver_peak_mb": peak_mb(),
            "worker_peak_mb": sorted(worker_peaks.values()), "units_per_worker": res.workers,
            "trials_sha256": hashlib.sha256(data).hexdigest(),
            "mixed_models": {k: {"method": m.method, "n_obs": m.n_obs, "n_groups": m.n_groups,
                                 "converged": m.converged, "warnings": list(m.warnings)}
                             for k, m in res.mixed.items()}}


#: The sweep's plans: the 20 generated plans with the fewest free 1 m cells among the five kinds
#: x seeds 3000-3011 (558-1,244 cells; each has >= 5 tasks), so 20 plans' cognitive maps fit
#: the benchmark's time.
SMALL_PLANS = (
    "gen:office:3007", "gen:corridors:3004", "gen:maze:3010", "gen:corridors:3007",
    "gen:corridors:3011", "gen:corridors:3003", "gen:office:3003", "gen:office:3010",
    "gen:corridors:3008", "gen:corridors:3001", "gen:corridors:3000", "gen:hall:3009",
    "gen:hall:3002", "gen:office:3005", "gen:office:3011", "gen:office:3002",
    "gen:corridors:3010", "gen:office:3000", "gen:office:3009", "gen:office:3008")


def _sweep_file(plans: int, tasks: int, n: int, out: Path) -> Path:
    spec = out.with_suffix(".yaml")
    spec.write_text(json.dumps({"plans": list(SMALL_PLANS[:plans]), "max_tasks": tasks,
                                "seeds": [0], "n": n, "agents": {"snap": {}}}))
    return spec


def warm_sweep(plans: int, tasks: int, n: int, out: Path) -> dict:
    """Build the sweep plans' cognitive maps into the disk cache (both engines then read them)."""
    from snap_behav.agent.simulate import agent_maps, clear_caches
    from snap_behav.catalog import load_venue
    from snap_behav.study.sweep import load_sweep

    sw = load_sweep(_sweep_file(plans, tasks, n, out))
    t0, c0 = time.perf_counter(), time.process_time()
    for name in sw.plans:
        venue = load_venue(name)
        for setting in sw.agents:
            for seed in sw.seeds:
                agent_maps(venue, setting.sim(sw.study), seed)
        clear_caches()
    return {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0}


def run_sweep(plans: int, tasks: int, n: int, out: Path, engine: str, workers: int) -> dict:
    from snap_behav.study.engine import EngineConfig
    from snap_behav.study.sweep import load_sweep, run_sweep

    spec = _sweep_file(plans, tasks, n, out)
    load0 = os.getloadavg()
    t0, c0 = time.perf_counter(), time.process_time()
    trials, ran = run_sweep(load_sweep(spec), out, EngineConfig(engine=engine, workers=workers,
                                                                 progress=False))
    wall = time.perf_counter() - t0
    digest = hashlib.sha256()
    for p in sorted(out.rglob("*")):
        if p.is_file() and p.name != ".snap-behav-output":
            digest.update(p.relative_to(out).as_posix().encode() + p.read_bytes())
    return {"engine": engine, "wall_s": wall, "driver_cpu_s": time.process_time() - c0,
            "trials": len(trials), "units_per_worker": ran, "loadavg_before": load0,
            "loadavg_after": os.getloadavg(), "peak_mb": peak_mb(),
            "outputs_sha256": digest.hexdigest()}


def _rows_same(local: Path, dask: Path) -> bool:
    """Whether every row of the local run's trials table is, value for value, the dask run's
    row of that trial (per-trial rows do not depend on the other trials of a unit)."""
    import pandas as pd

    from snap_behav.io.tables import KEY

    lo = pd.read_parquet(local / "trials.parquet")
    da = pd.read_parquet(dask / "trials.parquet")
    da = da.merge(lo[list(KEY)], on=list(KEY), how="inner")
    return len(da) == len(lo) and lo.reset_index(drop=True).equals(da.reset_index(drop=True))


def _child(args: list[str]) -> dict:
    r = subprocess.run([sys.executable, __file__, *args], capture_output=True, text=True)
    if r.returncode:
        raise SystemExit(r.stderr[-3000:])
    return json.loads(r.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=50_000)
    ap.add_argument("--samples", type=int, default=100, help="samples per trial")
    ap.add_argument("--trials-per-file", type=int, default=5_000)
    ap.add_argument("--trials-per-subject", type=int, default=100,
                    help="consecutive trials of one subject (half agent, half human)")
    ap.add_argument("--generate-only", action="store_true")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--similarity", action="store_true")
    ap.add_argument("--sweep-plans", type=int, default=20)
    ap.add_argument("--sweep-tasks", type=int, default=5)
    ap.add_argument("--sweep-n", type=int, default=20)
    ap.add_argument("--no-sweep", action="store_true")
    ap.add_argument("--no-analysis", action="store_true")
    ap.add_argument("--local-units", type=int, default=None,
                    help="the local engine analyses only the first N units (files)")
    ap.add_argument("--max-units", type=int, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--mixed-subjects", type=int, default=None,
                    help="fit the mixed model on the first N subjects only (default: all; "
                    "see _cap_mixed_model)")
    ap.add_argument("--work", type=Path, default=Path("/tmp/snap-bench-dask"))
    ap.add_argument("--out", type=Path, default=None, help="folder for results.json")
    ap.add_argument("--phase", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args()
    ds = a.work / (f"dataset-{a.trials}x{a.samples}-{a.trials_per_file}"
                   f"-{a.trials_per_subject}")
    if a.phase in ("local", "dask"):
        print(json.dumps(run_analysis(ds, a.work / f"an-{a.phase}", a.phase, a.workers,
                                      a.similarity, a.max_units, a.mixed_subjects)))
        return
    if a.phase == "sweep-warm":
        print(json.dumps(warm_sweep(a.sweep_plans, a.sweep_tasks, a.sweep_n,
                                    a.work / "sweep-warm")))
        return
    if a.phase in ("sweep-local", "sweep-dask"):
        eng = a.phase.split("-")[1]
        print(json.dumps(run_sweep(a.sweep_plans, a.sweep_tasks, a.sweep_n,
                                   a.work / f"sweep-{eng}", eng, a.workers)))
        return
    a.work.mkdir(parents=True, exist_ok=True)
    for p in a.work.glob("an-*"):
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    for p in a.work.glob("sweep-*"):
        shutil.rmtree(p) if p.is_dir() else p.unlink()
    n_samples = a.trials * a.samples
    print(f"problem: {a.trials:,} trials x {a.samples} samples = {n_samples:,} samples "
          f"(SYNTHETIC), {a.trials_per_file:,} trials per file; {os.cpu_count()} CPUs; "
          f"{a.workers} dask workers", flush=True)
    res: dict = {"problem": {"trials": a.trials, "samples_per_trial": a.samples,
                             "samples": n_samples, "trials_per_file": a.trials_per_file,
                             "trials_per_subject": a.trials_per_subject,
                             "workers": a.workers, "similarity": a.similarity,
                             "cpus": os.cpu_count(), "synthetic": True}}
    if not ds.exists():
        res["generate"] = generate(ds, a.trials, a.samples, a.trials_per_file, 0,
                                   a.trials_per_subject)
        print(f"generated {ds} in {res['generate']['seconds']:.1f} s", flush=True)
    if a.generate_only:
        return
    common = ["--trials", str(a.trials), "--samples", str(a.samples), "--trials-per-file",
              str(a.trials_per_file), "--trials-per-subject", str(a.trials_per_subject),
              "--workers", str(a.workers), "--work", str(a.work)]
    if a.similarity:
        common.append("--similarity")
    if a.mixed_subjects:
        common += ["--mixed-subjects", str(a.mixed_subjects)]
    res["problem"]["mixed_model_subjects"] = a.mixed_subjects

    def save() -> None:  # after every phase, so a run cut short keeps what it measured
        if a.out:
            a.out.mkdir(parents=True, exist_ok=True)
            name = f"bench_dask_{a.trials}x{a.samples}.json"
            (a.out / name).write_text(json.dumps(res, indent=1, sort_keys=True) + "\n")
    if not a.no_analysis:
        for eng in ("dask", "local"):
            extra = ["--max-units", str(a.local_units)] if eng == "local" and a.local_units \
                else []
            r = _child([*common, *extra, "--phase", eng])
            res[eng] = r
            save()
            print(f"{eng}: {r['samples']:,} samples in {r['units']} units: {r['wall_s']:.1f} s "
                  f"({r['samples_per_s']:,.0f} samples/s; units phase "
                  f"{r['phases_s']['units_s']:.1f} s, {r['units_samples_per_s']:,.0f} "
                  "samples/s), driver CPU "
                  f"{r['driver_cpu_s']:.0f} s, workers CPU {r['workers_cpu_s']}, driver peak "
                  f"{r['driver_peak_mb']:.0f} MB, worker peaks {r['worker_peak_mb']} MB, units "
                  f"per worker {r['units_per_worker']}, load {r['loadavg_before'][0]:.1f} -> "
                  f"{r['loadavg_after'][0]:.1f}", flush=True)
        res["dask_over_local_throughput"] = (res["dask"]["samples_per_s"]
                                             / res["local"]["samples_per_s"])
        res["dask_over_local_units_throughput"] = (res["dask"]["units_samples_per_s"]
                                                   / res["local"]["units_samples_per_s"])
        res["same_trials_bytes"] = res["local"]["trials_sha256"] == res["dask"]["trials_sha256"]
        res["local_rows_same_in_dask"] = _rows_same(a.work / "an-local", a.work / "an-dask")
        print(f"dask / local throughput: {res['dask_over_local_throughput']:.2f} (units phase "
              f"{res['dask_over_local_units_throughput']:.2f}); same trials table bytes: "
              f"{res['same_trials_bytes']}; the local run's rows identical in the dask table: "
              f"{res['local_rows_same_in_dask']}", flush=True)
    if not a.no_sweep:
        sw = ["--sweep-plans", str(a.sweep_plans), "--sweep-tasks", str(a.sweep_tasks),
              "--sweep-n", str(a.sweep_n)]
        res["sweep_warm"] = _child([*common, *sw, "--phase", "sweep-warm"])
        print(f"sweep: cognitive maps of {a.sweep_plans} plans built into the disk cache in "
              f"{res['sweep_warm']['wall_s']:.1f} s ({res['sweep_warm']['cpu_s']:.1f} CPU-s; "
              "not timed in either engine)", flush=True)
        for eng in ("local", "dask"):
            r = _child([*common, *sw, "--phase", f"sweep-{eng}"])
            res[f"sweep_{eng}"] = r
            save()
            print(f"sweep {a.sweep_plans} plans x {a.sweep_tasks} tasks x {a.sweep_n} agents, "
                  f"{eng}: {r['wall_s']:.1f} s, units per worker {r['units_per_worker']}",
                  flush=True)
        res["sweep_same_outputs"] = (res["sweep_local"]["outputs_sha256"]
                                     == res["sweep_dask"]["outputs_sha256"])
        res["sweep_dask_over_local_wall"] = (res["sweep_dask"]["wall_s"]
                                             / res["sweep_local"]["wall_s"])
        res["sweep"] = {"plans": a.sweep_plans, "tasks": a.sweep_tasks, "n": a.sweep_n}
        print(f"sweep: same outputs {res['sweep_same_outputs']}", flush=True)
    save()
    if a.out:
        print(f"wrote {a.out}/bench_dask_{a.trials}x{a.samples}.json")


if __name__ == "__main__":
    main()
