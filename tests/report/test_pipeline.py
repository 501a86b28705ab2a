"""The compare pipeline's orchestration: atomic output folder, inputs recorded, errors named.

The analysis here is a small test double (``_counting_analysis``) so these tests exercise only
the orchestration; the end-to-end run with the package's real analysis and agents is in
``tests/test_cli_compare.py``.
"""

from __future__ import annotations

import json

import pytest

from snap_behav.catalog import load_venue
from snap_behav.errors import UsageError
from snap_behav.io.tables import write_trajectories
from snap_behav.study.compare import compare

from .standins import noisy_astar_table


def _counting_analysis(samples, venues, out_dir, *args, **kwargs):
    """Write one table of trial counts per (layout, task, source) and nothing else."""
    (out_dir / "tables").mkdir(parents=True, exist_ok=True)
    (out_dir / "figures").mkdir(parents=True, exist_ok=True)
    counts = (samples.groupby(["layout", "task", "source"])["subject"].nunique()
              .rename("subjects").reset_index())
    counts.to_csv(out_dir / "tables" / "counts.csv", index=False)
    return None


@pytest.fixture
def tables(tmp_path):
    venue = load_venue("fourroom")
    h = write_trajectories(noisy_astar_table(venue, ["p1", "p2"], source="human", seed=1),
                           tmp_path / "humans.parquet")
    a = write_trajectories(noisy_astar_table(venue, ["a0", "a1", "a2"], source="agent", seed=2,
                                             noise=0.05), tmp_path / "agents.parquet")
    return h, a


def test_writes_report_manifest_and_tables(tables, tmp_path):
    h, a = tables
    res = compare("fourroom", [h], tmp_path / "out", agents=[a], quiet=True,
                  analysis=_counting_analysis)
    out = tmp_path / "out"
    names = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert {"report.html", "report.pdf", "manifest.json", "tables/counts.csv"} <= names
    man = json.loads((out / "manifest.json").read_text())
    roles = [i["role"] for i in man["inputs"]]
    assert "humans" in roles and "agents" in roles and "layout fourroom" in roles
    assert man["flags"]["human_synthetic"] is True
    assert set(res.manifest) == set(man)
    assert "3" in (out / "tables" / "counts.csv").read_text()  # three agents reached analysis
    assert not list(tmp_path.glob(".out.*"))


def test_interrupted_run_leaves_no_folder(tables, tmp_path):
    h, a = tables

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        compare("fourroom", [h], tmp_path / "out", agents=[a], quiet=True, analysis=interrupted)
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agents.parquet", "humans.parquet"]


def test_failed_run_keeps_the_previous_folder(tables, tmp_path):
    h, a = tables
    compare("fourroom", [h], tmp_path / "out", agents=[a], quiet=True,
            analysis=_counting_analysis)
    before = (tmp_path / "out" / "manifest.json").read_bytes()

    def broken(*args, **kwargs):
        raise RuntimeError("analysis crashed")

    with pytest.raises(RuntimeError):
        compare("fourroom", [h], tmp_path / "out", agents=[a], quiet=True, analysis=broken)
    assert (tmp_path / "out" / "manifest.json").read_bytes() == before


def test_wrong_layout_named_in_the_error(tables, tmp_path):
    h, a = tables
    with pytest.raises(UsageError, match=r"no trajectories on layout 'deepmind'.*'fourroom'"):
        compare("deepmind", [h], tmp_path / "out", agents=[a], quiet=True,
                analysis=_counting_analysis)
    with pytest.raises(UsageError, match=r"no task 'T9'"):
        compare("fourroom", [h], tmp_path / "out", agents=[a], tasks="T9", quiet=True,
                analysis=_counting_analysis)
    assert not (tmp_path / "out").exists()


def test_killed_run_leaves_neither_folder_nor_temporary(tables, tmp_path):
    """SIGTERM in the middle of a run (a CI timeout, ``kill``) removes the temporary folder."""
    import subprocess
    import sys
    import textwrap

    h, a = tables
    code = textwrap.dedent(f"""
        import os, signal, time
        from snap_behav.study.compare import compare

        def killed(samples, venues, out_dir, *args, **kwargs):
            (out_dir / "tables").mkdir()
            (out_dir / "tables" / "half.csv").write_text("a,b\\n")
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(30)

        compare("fourroom", [{str(h)!r}], {str(tmp_path / "out")!r}, agents=[{str(a)!r}],
                quiet=True, analysis=killed)
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 128 + 15, proc.stderr[-1000:]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["agents.parquet", "humans.parquet"]


def test_report_warnings_name_stand_in_plans_and_reconstructed_tasks():
    """fep is a stand-in plan; deepmind's grid is published but its doors, starts and goal are
    ours; fourroom is as published: each layout gets exactly the warning that fits it."""
    from snap_behav.report.build import synthetic_warnings

    def warnings(name, synthetic=False):
        return synthetic_warnings(synthetic, [load_venue(name).layout])

    assert len(warnings("fep")) == 1 and "FEP plan is a stand-in" in warnings("fep")[0]
    assert len(warnings("deepmind")) == 1 and "reconstruction" in warnings("deepmind")[0]
    assert warnings("fourroom") == ()
    assert "SYNTHETIC" in warnings("fourroom", synthetic=True)[0]
