"""MAGELLAN: one participant's seek trips as trials on town layouts."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from snap_behav.errors import InputError
from snap_behav.humans.magellan import (
    MagellanConfig,
    import_magellan,
    load_magellan,
    read_participant,
    read_town,
    shipped_participants,
    store_deliveries,
    town_layout,
)
from snap_behav.resources import resource_dir
from snap_behav.spatial.grid import rasterize


@pytest.fixture(scope="module")
def mag003():
    path = [p for p in shipped_participants() if p.stem == "MAG003"]
    res = import_magellan(path, shortest=True)
    venues, _ = load_magellan(path)
    return path[0], res, venues


def test_trial_count_nan_policy_and_row_accounting(mag003):
    _, res, _ = mag003
    assert len(res.trials) == 120  # 8 towns x 15 deliveries
    assert set(res.trials["delivery"]) == set(range(1, 16))
    f = res.report["files"][0]
    assert f["rows_read"] == 16321 and f["rows_not_seek"] == 11348
    assert f["rows_kept"] + f["rows_quarantined"] == 4973
    assert f["reasons"] == {"non_finite": 11}  # NaN positions inside seek trips, set aside
    assert np.isfinite(res.samples[["x", "y"]].to_numpy()).all()
    assert not res.samples["synthetic"].any() and set(res.samples["study"]) == {"magellan"}


def test_path_lengths_positive_starts_and_goals_on_streets(mag003):
    _, res, venues = mag003
    s = res.samples
    lengths = s.groupby(["layout", "task"]).apply(
        lambda g: float(np.hypot(np.diff(g["x"]), np.diff(g["y"])).sum()), include_groups=False)
    assert len(lengths) == 120 and (lengths > 0).all()
    for name, venue in venues.items():
        grid = rasterize(venue.layout, 5.0)
        first = s[s["layout"] == name].groupby("task")[["x", "y"]].first().to_numpy()
        assert grid.is_free_xy(first).all()
        assert grid.is_free_xy(np.array([t.goal for t in venue.tasks])).all()
        assert len(venue.tasks) == 15
    assert res.trials["reached_goal"].all()
    assert (res.trials["shortest_m"] > 0).sum() >= 115


def test_delivery_numbering_and_heading(mag003):
    path, res, venues = mag003
    raw = read_participant(path)
    seek = raw[raw["mode"] == "seek"]
    env, delivery, target = seek.iloc[0][["env", "delivery", "target"]]
    town = read_town(resource_dir("magellan") / "towns" / f"{env}.json")
    assert store_deliveries(town)[int(delivery) + 1] == target  # town from 1, participant from 0
    task = venues[f"magellan-{env}"].task(f"D{int(delivery) + 1:02d}")
    assert target in task.description
    # heading: degrees CCW from north -> radians CCW from east
    row = seek[np.isfinite(seek["x"])].iloc[0]
    got = res.samples[(res.samples.layout == f"magellan-{env}") &
                      (res.samples.task == task.id)]["heading"].iloc[0]
    want = math.atan2(math.sin(math.radians(row["heading"]) + math.pi / 2),
                      math.cos(math.radians(row["heading"]) + math.pi / 2))
    assert got == pytest.approx(want)


def test_streets_are_wide_enough_for_real_lanes():
    town = read_town(resource_dir("magellan") / "towns" / "A.json")
    lay = town_layout("A", town, MagellanConfig())
    b = 100.0
    # 0.44 block off a centre line is street; a building's centre is not
    assert lay.is_free(0.45 * b + 2 * b + 0.44 * b, 0.45 * b + 3.5 * b)
    assert not lay.is_free(0.45 * b + 2.5 * b, 0.45 * b + 3.5 * b)


def test_wrong_target_is_our_error(tmp_path):
    src = [p for p in shipped_participants() if p.stem == "MAG003"][0]
    df = pd.read_parquet(src)
    first = df.index[df["mode"] == "seek"][0]
    df.loc[first, "target"] = "Nowhere Shop"
    bad = tmp_path / "MAG003.parquet"
    df.to_parquet(bad)
    with pytest.raises(InputError, match=r"MAG003.parquet: row \d+: field 'target': target"):
        import_magellan([bad], shortest=False)


def test_cli_import_magellan(tmp_path):
    from snap_behav.cli import main
    from snap_behav.io.tables import read_trajectories

    src = [p for p in shipped_participants() if p.stem == "MAG099"][0]
    out = tmp_path / "mag.parquet"
    assert main(["import", str(src), "--format", "magellan", "--out", str(out)]) == 0
    samples, trials, meta = read_trajectories(out)
    assert len(trials) == 120 and set(samples["subject"]) == {"MAG099"}
    assert sorted(set(samples["layout"])) == [f"magellan-{c}" for c in "ABCDEFGH"]
    assert meta["report"]["totals"]["rows_quarantined"] == 28  # its NaN samples
    text = (tmp_path / "mag.report.txt").read_text()
    assert "read 16548 = kept 4412 + quarantined 28 (non_finite 28) + not seek (forage) 12108" \
        in text
