"""File names made from layout names inside compare / reproduce stay in their folder (issue 20)."""

from __future__ import annotations

import dataclasses

import pytest

from snap_behav.catalog import Venue, load_venue
from snap_behav.errors import UsageError
from snap_behav.study import compare as pipeline
from snap_behav.study.compare import shipped_cohort, simulate_side

from .standins import noisy_astar_table

HOSTILE = "x/../../../escaped"


def _renamed(venue: Venue, name: str) -> Venue:
    """A venue whose layout carries ``name`` (layouts refuse such names when loaded; this is the
    second line of defence, for a layout built in Python)."""
    layout = dataclasses.replace(venue.layout)
    object.__setattr__(layout, "name", name)
    return Venue(layout, venue.tasks)


def test_simulated_agents_table_stays_inside_trajectories(tmp_path):
    venue = _renamed(load_venue("fourroom"), HOSTILE)
    out = tmp_path / "a" / "b" / "out"

    def fake_simulate(v, tasks, n, seed, *, config=None, starts=None):
        return noisy_astar_table(v, ["a0"], source="agent", seed=seed), None

    side = simulate_side(venue, venue.tasks[:1], 1, 0, out, fake_simulate)
    files = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert [p.relative_to(tmp_path).as_posix() for p in files] == [
        "a/b/out/trajectories/agents-x_._._._escaped.parquet"]
    assert side.inputs[0].path == "trajectories/agents-x_._._._escaped.parquet"


def test_shipped_cohort_name_cannot_leave_the_cohorts_folder(tmp_path, monkeypatch):
    root = tmp_path / "cohorts"
    (root / "synthetic-x").mkdir(parents=True)
    (tmp_path / "secret.parquet").write_bytes(b"not a cohort")
    monkeypatch.setattr("snap_behav.resources.resource_dir", lambda kind: root)
    with pytest.raises(UsageError, match="no shipped synthetic cohort"):
        shipped_cohort("x/../../secret")
    (root / "synthetic-deepmind.parquet").write_bytes(b"")
    assert shipped_cohort("deepmind") == root / "synthetic-deepmind.parquet"
    assert pipeline.shipped_cohort is shipped_cohort
