"""The human-model fit (issue 19 item 3): recovery of a known wrong-turn rate from a SYNTHETIC
cohort simulated with it, common random numbers, and the parameter files."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.errors import InputError, UsageError
from snap_behav.study.humanfit import (
    FitConfig,
    config_with,
    fit,
    load_params,
    simulate_like,
    write_params,
)


@pytest.fixture(scope="module")
def venues():
    v = load_venue("fourroom")
    return {v.name: v}


@pytest.fixture(scope="module")
def trips():
    """SYNTHETIC hand-built trips: 8 people x 5 starts in the four-room plan, to T1's goal."""
    starts = [(1.5, 11.5), (2.5, 10.5), (4.5, 11.5), (1.5, 8.5), (3.5, 8.5)]
    rows = []
    for s in range(8):
        for j, (x, y) in enumerate(starts):
            for t, (px, py) in ((0.0, (x, y)), (1.0, (11.5, 1.5))):
                rows.append({"study": "hand", "layout": "fourroom", "task": "T1",
                             "source": "human", "subject": f"s{s}", "trial": j, "t": t,
                             "x": px, "y": py, "synthetic": True})
    return pd.DataFrame(rows)


def test_fit_recovers_the_wrong_turn_rate_a_cohort_was_simulated_with(venues, trips):
    truth = {"p_wrong_turn": 0.3, "ability_sd": 0.0, "cost_noise_sd": 0.25}
    people = simulate_like(venues, trips, truth, seed=100)  # another seed than the fit's
    cfg = FitConfig(grid={"p_wrong_turn": (0.0, 0.15, 0.3, 0.6), "ability_sd": (0.0,),
                          "cost_noise_sd": (0.25,)}, n_boot=50, wrong_turn_unit="metres")
    res = fit(venues, people, cfg)
    # tolerance: the true grid point itself (neighbours 0.15 and 0.6 are one step away);
    # metres wrong turns have no branch count to fit: it stays 1
    assert res.best == {**truth, "wrong_turn_edges": 1.0}
    assert len(res.table) == 4 and res.table["distance"].is_monotonic_increasing
    worst = res.table.set_index("p_wrong_turn")["distance"]
    assert worst[0.0] > worst[0.15] > worst[0.3] and worst[0.6] > worst[0.3]
    assert set(res.observed.index) == set(res.scales.index) and "turns_per_100m" in res.observed


@pytest.fixture(scope="module")
def town_trips():
    """A shipped MAGELLAN town (real geometry, 10 m per block) and SYNTHETIC hand-built trips:
    8 people x 15 deliveries, each from another store's goal (those >= 15 m away: 63 trips)."""
    import numpy as np

    from snap_behav.humans.magellan import town_venue

    v = town_venue("magellan:A", 10.0)
    tasks, rows = list(v.tasks), []
    for s in range(8):
        for k, task in enumerate(tasks):
            start = tasks[(k + 2 * s + 1) % len(tasks)].goal
            if np.hypot(*np.subtract(start, task.goal)) < 15.0:
                continue
            for t, (x, y) in ((0.0, start), (1.0, task.goal)):
                rows.append({"study": "hand", "layout": v.name, "task": task.id,
                             "source": "human", "subject": f"s{s}", "trial": 1, "t": t,
                             "x": x, "y": y, "synthetic": True})
    return {v.name: v}, pd.DataFrame(rows)


@pytest.mark.slow
def test_fit_recovers_the_wrong_turn_rate_and_length_in_junctions(town_trips):
    """Topological wrong turns on a town: rate and branch count recovered jointly (they
    trade off; the search moves them together). ~30 CPU-s. With 32 trips instead of 63 the
    moments vary too much between seeds to recover them (checked: the truth lost to 0.4 / 1);
    with 63 the truth wins for people's seeds 100, 101 and 102."""
    from snap_behav.humans.synthetic import SynthConfig

    venues, trips = town_trips
    truth = {"p_wrong_turn": 0.2, "wrong_turn_edges": 2.0, "ability_sd": 0.0,
             "cost_noise_sd": 0.25}
    people = simulate_like(venues, trips, truth, seed=100,
                           base=SynthConfig(wrong_turn_unit="junctions"))
    cfg = FitConfig(grid={"p_wrong_turn": (0.1, 0.2, 0.4),
                          "wrong_turn_edges": (1.0, 2.0, 4.0), "ability_sd": (0.0,),
                          "cost_noise_sd": (0.25,)}, n_boot=50, turn_window_m=3.0)
    res = fit(venues, people, cfg)
    # tolerance: the true grid point itself on both (neighbours 0.1 / 0.4 and 1 / 4)
    assert res.best == truth
    d = res.table.set_index(["p_wrong_turn", "wrong_turn_edges"])["distance"]
    assert len(d) == 9  # the whole rate x length block was searched
    assert d[(0.2, 2.0)] < min(d[(0.2, 1.0)], d[(0.2, 4.0)], d[(0.1, 2.0)], d[(0.4, 2.0)])
    assert d[(0.4, 4.0)] == d.max()


def test_simulated_trips_use_common_random_numbers(venues, trips):
    sub = trips[trips["subject"].isin(["s0", "s1"])]
    a = simulate_like(venues, sub, {"p_wrong_turn": 0.0}, seed=3, replicas=2)
    b = simulate_like(venues, sub, {"p_wrong_turn": 0.0}, seed=3, replicas=2)
    pd.testing.assert_frame_equal(a, b)
    assert a["synthetic"].all() and sorted(a["subject"].unique()) == [
        "s0~r0", "s0~r1", "s1~r0", "s1~r1"]
    first = a.groupby(["subject", "trial"]).head(1)
    assert first[["x", "y"]].round(1).drop_duplicates().shape[0] == 5  # the trips' own starts


def test_only_scale_free_parameters_are_fitted_and_set():
    with pytest.raises(UsageError, match="scale-free"):
        FitConfig(grid={"speed_mean": (1.0,)})
    with pytest.raises(InputError, match="p_wrong_turn"):
        FitConfig(grid={"p_wrong_turn": (float("nan"),)})
    with pytest.raises(UsageError, match="only"):
        config_with({"view_distance_m": 2.0})
    assert config_with({"p_wrong_turn": 0.2}).p_wrong_turn == 0.2


def test_parameter_files_round_trip_and_are_checked(venues, trips, tmp_path):
    from snap_behav.study.humanfit import FitResult

    res = FitResult({"cost_noise_sd": 0.5, "p_wrong_turn": 0.16, "ability_sd": 0.25,
                     "wrong_turn_edges": 2.0},
                    pd.DataFrame({"distance": [1.25]}), pd.Series({"m": 1.0}),
                    pd.Series({"m": 0.1}))
    path = write_params(tmp_path / "p.json", res, held={"ks": 0.2}, config=FitConfig(),
                        fit_on=["a"], test_on=["b"], command="snap-behav fit-humans")
    name, params = load_params(str(path))
    assert name == str(path) and params == {**res.best, "wrong_turn_unit": "junctions"}
    cfg = config_with(params)
    assert cfg.wrong_turn_unit == "junctions" and cfg.wrong_turn_edges == 2.0
    doc = json.loads(path.read_text())
    doc["wrong_turn_unit"] = "blocks"
    (tmp_path / "unit.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match="wrong_turn_unit"):
        load_params(str(tmp_path / "unit.json"))
    doc["wrong_turn_unit"] = "junctions"
    doc["parameters"]["wrong_turn_edges"] = 0.5
    (tmp_path / "edges.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match="wrong_turn_edges"):
        load_params(str(tmp_path / "edges.json"))
    assert load_params("indoor") == ("indoor", {})
    doc = json.loads(path.read_text())
    doc["parameters"]["speed_mean"] = 1.0
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(InputError, match="unknown parameter 'speed_mean'"):
        load_params(str(tmp_path / "bad.json"))
    (tmp_path / "kind.json").write_text(json.dumps({"kind": "other"}))
    with pytest.raises(InputError, match="fitted-human-parameters"):
        load_params(str(tmp_path / "kind.json"))
    with pytest.raises(UsageError, match="--params: expected indoor or fitted-magellan"):
        load_params("nonsense")


def test_synth_humans_records_the_parameter_set(tmp_path):
    from snap_behav.cli import main
    from snap_behav.io.tables import read_trajectories
    from snap_behav.study.humanfit import FitResult

    res = FitResult({"cost_noise_sd": 0.5, "p_wrong_turn": 0.16, "ability_sd": 0.25},
                    pd.DataFrame({"distance": [1.0]}), pd.Series(dtype=float),
                    pd.Series(dtype=float))
    p = write_params(tmp_path / "p.json", res, held=None, config=FitConfig(), fit_on=[],
                     test_on=[], command="x")
    out = tmp_path / "c.parquet"
    assert main(["synth-humans", "--layout", "fourroom", "--n", "2", "--params", str(p),
                 "--quiet", "--out", str(out)]) == 0
    _, _, meta = read_trajectories(out)
    assert meta["parameter_set"] == str(p) and meta["config"]["p_wrong_turn"] == 0.16
    assert f"--params {p}" in meta["command"]
    plain = tmp_path / "d.parquet"
    assert main(["synth-humans", "--layout", "fourroom", "--n", "2", "--quiet", "--out",
                 str(plain)]) == 0
    assert "parameter_set" not in read_trajectories(plain)[2]


@pytest.mark.parametrize("argv, message", [
    (["--out", "p.txt"], "--out must name a .json file"),
    (["--fit", "MAG003", "--test", "MAG003", "--out", "p.json"], "share participants"),
    (["--fit", "MAG999", "--out", "p.json"], "unknown participants ['MAG999']"),
    (["--grid", "speed_mean=1", "--out", "p.json"], "--grid: expected NAME=v1,v2"),
    (["--grid", "p_wrong_turn=a,b", "--out", "p.json"], "expected numbers"),
    (["--study", "eth", "--out", "p.json"], "--study must be magellan"),
])
def test_fit_humans_refuses_bad_options(argv, message, tmp_path, monkeypatch, capsys):
    from snap_behav.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["fit-humans", *argv]) == 1
    assert message in capsys.readouterr().err


def test_fit_humans_writes_what_synth_humans_reads(tmp_path, monkeypatch, capsys):
    """The CLI's wiring on one town and one participant a side, the fit itself stubbed (the
    recovery test above runs the real one)."""
    import snap_behav.study.humanfit as hf
    from snap_behav.cli import main

    seen = {}

    def fake_fit(venues, samples, config, progress=False):
        seen["fit"] = (sorted(samples["subject"].unique()), sorted(samples["layout"].unique()),
                       dict(config.grid))
        return hf.FitResult({"cost_noise_sd": 0.5, "p_wrong_turn": 0.1, "ability_sd": 0.0},
                            pd.DataFrame({"distance": [2.5]}), pd.Series({"m": 1.0}),
                            pd.Series({"m": 0.1}))

    def fake_held(venues, samples, params, config):
        seen["test"] = sorted(samples["subject"].unique())
        return {"ks": 0.25, "ks_p": 0.5, "median_observed": 1.3, "median_model": 1.2,
                "median_diff": -0.1, "n_observed": 15, "n_model": 15}

    monkeypatch.setattr(hf, "fit", fake_fit)
    monkeypatch.setattr(hf, "held_out_check", fake_held)
    out = tmp_path / "p.json"
    assert main(["fit-humans", "--fit", "MAG003", "--test", "MAG093", "--towns", "A", "--grid",
                 "p_wrong_turn=0.1,0.2", "--quiet", "--out", str(out)]) == 0
    assert seen["fit"][:2] == (["MAG003"], ["magellan-A"])
    assert seen["fit"][2]["p_wrong_turn"] == (0.1, 0.2) and seen["test"] == ["MAG093"]
    doc = json.loads(out.read_text())
    assert doc["held_out"]["ks"] == 0.25 and doc["fit_trips"] == 15
    assert "--grid p_wrong_turn=0.1,0.2" in doc["command"] and "--towns A" in doc["command"]
    assert load_params(str(out))[1] == {"cost_noise_sd": 0.5, "p_wrong_turn": 0.1,
                                        "ability_sd": 0.0, "wrong_turn_unit": "junctions"}
    assert "KS 0.250" in capsys.readouterr().out


def test_the_shipped_magellan_fit_loads_and_its_command_names_its_grid():
    import shlex

    from snap_behav.cli.fit import parse_grid
    from snap_behav.study.humanfit import FIT_PARAMETERS, shipped_params_path

    name, params = load_params("fitted-magellan")
    assert name == "fitted-magellan" and set(params) == {*FIT_PARAMETERS, "wrong_turn_unit"}
    doc = json.loads(shipped_params_path().read_text())
    argv = shlex.split(doc["command"])
    grid = parse_grid([argv[i + 1] for i, a in enumerate(argv) if a == "--grid"])
    assert {k: list(v) for k, v in grid.items()} == doc["config"]["grid"]
    assert doc["fit_on"] == ["MAG003", "MAG020"] and doc["test_on"] == ["MAG093", "MAG099"]
    assert 0.0 <= doc["held_out"]["ks"] <= 1.0 and doc["status"]
    assert doc["wrong_turn_unit"] == params["wrong_turn_unit"] == "junctions"
    assert len(doc["evaluated"]) == doc["grid_points_evaluated"]
    best = min(doc["evaluated"], key=lambda r: r["distance"])
    assert {k: best[k] for k in FIT_PARAMETERS} == doc["parameters"]
    assert set(doc["model_moments"]) == set(doc["observed_moments"])
