"""--engine local vs dask on a real distributed.LocalCluster (2 worker processes, 1 thread each):
byte-identical outputs for analyze, simulate and a small sweep, both workers used, a worker
killed mid-run survived, an interrupted run resumed. Data: SYNTHETIC (the shipped cohort)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import cloudpickle
import numpy as np
import pandas as pd
import pytest

from snap_behav.cli import main
from snap_behav.errors import UsageError
from snap_behav.io.dataset import list_dataset, write_dataset
from snap_behav.io.tables import read_trajectories, trials_from_samples, write_trajectories
from snap_behav.study.engine import (
    EngineConfig,
    PartialStore,
    Unit,
    UnitFailed,
    engine_session,
    partial_path,
    run_units,
)

distributed = pytest.importorskip("distributed")
cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers need not import tests/


@pytest.fixture(scope="module")
def cluster():
    """One LocalCluster for the module; the commands reach it through --scheduler."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as c:
        yield c


def _files(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def _same_folders(a: Path, b: Path) -> None:
    fa, fb = _files(a), _files(b)
    assert sorted(fa) == sorted(fb)
    assert [k for k in fa if fa[k] != fb[k]] == []


@pytest.fixture(scope="module")
def cohort(tmp_path_factory):
    """SYNTHETIC humans (4 subjects x T1, T2 of the shipped cohort) and a jittered copy labelled
    agent, as one table and as a dataset of 3 trials per file."""
    from snap_behav.resources import resource_dir

    d = tmp_path_factory.mktemp("cohort")
    h, _, _ = read_trajectories(resource_dir("cohorts") / "synthetic-deepmind.parquet")
    h = h[h["task"].isin(["T1", "T2"]) & h["subject"].isin(sorted(h["subject"].unique())[:4])]
    a = h.assign(source="agent", subject="a" + h["subject"].astype(str))
    rng = np.random.default_rng(0)
    a = a.assign(x=a["x"] + rng.normal(0, 0.05, len(a)), y=a["y"] + rng.normal(0, 0.05, len(a)))
    both = pd.concat([h, a], ignore_index=True)
    write_trajectories(both, d / "both.parquet", trials_from_samples(both))
    write_dataset(both, d / "ds", trials_from_samples(both), trials_per_file=3)
    return d


ANALYZE = ["--layout", "deepmind", "--n-boot", "200", "--formats", "png", "--quiet"]


def test_analyze_same_bytes_under_both_engines_and_as_before(cohort, cluster, tmp_path):
    from snap_behav.analysis.pipeline import AnalysisConfig, run_analysis
    from snap_behav.catalog import load_venue
    from snap_behav.study.analyze import load_tables

    ds = cohort / "ds"
    assert len(list_dataset(ds)[0]) == 6  # 2 partitions x 3 files of <= 3 trials: 6 units
    assert main(["analyze", str(ds), *ANALYZE, "--out", str(tmp_path / "loc")]) == 0
    assert main(["analyze", str(ds), *ANALYZE, "--engine", "dask", "--scheduler",
                 cluster.scheduler_address, "--out", str(tmp_path / "dsk")]) == 0
    _same_folders(tmp_path / "loc", tmp_path / "dsk")
    assert not partial_path(tmp_path / "dsk").exists()
    # a table cut into units of 2 trials gives the bytes of the one-process analysis (analyze
    # before work units): a trial's row depends on its own samples only, whatever the unit
    # split (the arc sums restart at each trial, segments.cumsum_per_trial)
    files = [cohort / "both.parquet"]
    assert main(["analyze", *map(str, files), *ANALYZE, "--no-figures", "--unit-trials",
                 "2", "--out", str(tmp_path / "units")]) == 0
    old = tmp_path / "old"
    old.mkdir()
    run_analysis(load_tables(files), {"deepmind": load_venue("deepmind")}, old,
                 AnalysisConfig(n_boot=200, formats=("png",), figures=False),
                 provenance=[str(f) for f in files])
    new = _files(tmp_path / "units")
    for name, data in _files(old).items():
        assert new[name] == data, name


def test_simulate_same_bytes_under_both_engines_and_as_one_batch_per_task(cluster, tmp_path):
    from snap_behav.agent.simulate import simulate_agents
    from snap_behav.catalog import load_venue

    args = ["simulate", "--layout", "fourroom", "--n", "3", "--seed", "4", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "loc.parquet")]) == 0
    assert main([*args, "--engine", "dask", "--scheduler", cluster.scheduler_address,
                 "--out", str(tmp_path / "dsk.parquet")]) == 0
    for name in ("loc.parquet", "loc.trials.parquet"):
        assert (tmp_path / name).read_bytes() == (tmp_path / name.replace("loc", "dsk")
                                                  ).read_bytes()
    # what simulate wrote before work units: every task in one call
    venue = load_venue("fourroom")
    s, t = simulate_agents(venue, n=3, seed=4)
    write_trajectories(s, tmp_path / "one.parquet", t,
                       {"generator": "snap-behav simulate", "layout": "fourroom", "n": 3,
                        "seed": 4, "tasks": [x.id for x in venue.tasks],
                        "vector_navigation": True, "like": None})
    assert (tmp_path / "one.parquet").read_bytes() == (tmp_path / "loc.parquet").read_bytes()
    # a dataset folder holds the same table
    assert main([*args, "--engine", "dask", "--scheduler", cluster.scheduler_address,
                 "--out", str(tmp_path / "ds")]) == 0
    back, _, _ = read_trajectories(tmp_path / "ds")
    pd.testing.assert_frame_equal(back.sort_values(["task", "subject", "t"]).reset_index(
        drop=True), s.sort_values(["task", "subject", "t"]).reset_index(drop=True),
        check_dtype=False)


SWEEP = """
plans: [fourroom]
max_tasks: 2
seeds: [0, 1]
n: 2
agents:
  snap: {}
  straight: {controller: straight}
"""


def test_sweep_same_bytes_both_workers_ran(cluster, tmp_path):
    from snap_behav.study.sweep import load_sweep, run_sweep

    f = tmp_path / "sweep.yaml"
    f.write_text(SWEEP)
    sw = load_sweep(f)
    loc, ran_l = run_sweep(sw, tmp_path / "loc", EngineConfig(progress=False))
    dsk, ran_d = run_sweep(sw, tmp_path / "dsk", EngineConfig(
        engine="dask", scheduler=cluster.scheduler_address, progress=False))
    _same_folders(tmp_path / "loc", tmp_path / "dsk")
    from snap_behav.catalog import load_venue

    units = 2 * 2 * len(load_venue("fourroom").tasks[:2])  # agents x seeds x tasks
    assert units >= 4 and ran_l == {"local": units}
    assert sum(ran_d.values()) == units and len(ran_d) == 2, ran_d  # both workers ran units
    assert len(loc) == units * 2  # n agents per unit
    assert set(loc["agent"]) == {"snap", "straight"} and set(loc["seed"]) == {0, 1}


@pytest.mark.parametrize("bad, field", [
    ("plans: [fourroom]\nseeds: [0]\nagents: {snap: {}}\ncolour: red\n", "colour"),
    ("plans: [fourroom]\nseeds: [0, 0]\nagents: {snap: {}}\n", "seeds"),
    ("plans: [fourroom]\nseeds: [0]\nagents: {snap: {controller: ppo9}}\n",
     "agents/snap/controller"),
    ("plans: [fourroom]\nseeds: [0]\nagents: {snap: {without: [nothing]}}\n",
     "agents/snap/without"),
    ("plans: [fourroom]\nseeds: [0]\nagents: {snap: {without: 5}}\n", "agents/snap/without"),
    ("plans: [fourroom]\nseeds: [0]\nagents: {snap: {without: abc}}\n", "agents/snap/without"),
    ("plans: [fourroom]\nagents: {snap: {}}\n", "seeds"),
    ("seeds: [0]\nagents: {snap: {}}\n", "plans"),
])
def test_sweep_file_errors_name_file_and_field(tmp_path, capsys, bad, field):
    f = tmp_path / "s.yaml"
    f.write_text(bad)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert str(f) in err and f"'{field}'" in err and "\n" not in err


# ------------------------------------------------------------------ engine: kills and resumes


def square_kernel(marker_dir, p):
    """A unit: a small table; with ``marker_dir``, the first attempt of unit 3 kills its worker
    process outright (no exception: the process is gone, as under the OOM killer)."""
    if marker_dir is not None and p == 3:
        m = Path(marker_dir) / "killed"
        if not m.exists():
            m.write_text(str(os.getpid()))
            os._exit(1)
    return {"t": pd.DataFrame({"unit": [p], "sq": [p * p]})}


def failing_kernel(fail, p):
    if p in fail:
        raise ValueError(f"unit {p} cannot be computed")
    return {"t": pd.DataFrame({"unit": [p], "sq": [p * p]})}


def _units(n):
    return [Unit(f"u{i}", f"plan p{i} task T1 seed 0", i) for i in range(n)]


def test_killed_worker_is_survived_nothing_lost_or_duplicated(cluster, tmp_path):
    store = PartialStore(tmp_path / "out", {"run": 1})
    cfg = EngineConfig(engine="dask", scheduler=cluster.scheduler_address, progress=False)
    with engine_session(cfg) as s:
        ran = run_units(s, square_kernel, _units(8), store, shared=(str(tmp_path),))
    assert (tmp_path / "killed").exists()
    assert sum(ran.values()) == 8
    got = pd.concat([store.load(u.key)["t"] for u in _units(8)], ignore_index=True)
    assert got["unit"].tolist() == list(range(8)) and got["sq"].tolist() == [i * i for i in
                                                                            range(8)]


def test_failed_unit_reported_with_label_then_resumed(tmp_path):
    out = tmp_path / "out"
    cfg = EngineConfig(progress=False)
    store = PartialStore(out, {"run": 1})
    with engine_session(cfg) as s, pytest.raises(UnitFailed, match=r"1 work unit\(s\) failed "
                                                 r"after 2 tries: plan p5 task T1 seed 0: "
                                                 r"ValueError: unit 5 cannot"):
        run_units(s, failing_kernel, _units(7), store, shared=({5},))
    assert store.finished() == 6
    with pytest.raises(UsageError, match="pass --resume"):
        PartialStore(out, {"run": 1})
    with pytest.raises(UsageError, match="different run"):
        PartialStore(out, {"run": 2}, resume=True)
    store = PartialStore(out, {"run": 1}, resume=True)
    with engine_session(cfg) as s:
        ran = run_units(s, failing_kernel, _units(7), store, shared=(set(),))
    assert ran == {"local": 1}  # only the unit that failed ran again
    assert [store.load(u.key)["t"]["sq"].item() for u in _units(7)] == [i * i for i in range(7)]


def test_interrupted_analyze_resumes_to_the_same_bytes(cohort, tmp_path, monkeypatch, capsys):
    import snap_behav.study.kernels as k

    ds = cohort / "ds"
    args = ["analyze", str(ds), *ANALYZE, "--no-figures"]
    assert main([*args, "--out", str(tmp_path / "clean")]) == 0
    real = k.analysis_kernel
    calls = []
    stop = [True]

    def flaky(venues, config, p):
        calls.append(p.name)
        if stop[0] and len(calls) == 3:
            raise KeyboardInterrupt  # the user's Ctrl-C in the middle of the run
        return real(venues, config, p)

    monkeypatch.setattr("snap_behav.study.analyze.analysis_kernel", flaky)
    assert main([*args, "--out", str(tmp_path / "run")]) == 130  # as a shell's Ctrl-C
    assert "interrupted" in capsys.readouterr().err
    assert not (tmp_path / "run").exists() and partial_path(tmp_path / "run").is_dir()
    assert main([*args, "--out", str(tmp_path / "run")]) == 1  # refused without --resume
    calls.clear()
    stop[0] = False
    assert main([*args, "--resume", "--out", str(tmp_path / "run")]) == 0
    assert len(calls) == len(list_dataset(ds)[0]) - 2  # the two finished units were kept
    _same_folders(tmp_path / "clean", tmp_path / "run")
    assert not partial_path(tmp_path / "run").exists()
