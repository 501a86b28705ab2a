"""The synthetic cohort: labelled, human-like, reproducible byte for byte (shipped files too)."""

from __future__ import annotations

import numpy as np
import pytest

from snap_behav.cli import main
from snap_behav.humans.synthetic import (
    SynthConfig,
    personal_config,
    simulate_trial,
    synth_cohort,
)
from snap_behav.io.tables import read_trajectories
from snap_behav.resources import resource_dir


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path):
    args = ["synth-humans", "--layout", "deepmind", "--n", "3", "--tasks", "T1,T5"]
    for name, seed in (("a", 4), ("b", 4), ("c", 5)):
        assert main([*args, "--seed", str(seed), "--out", str(tmp_path / f"{name}.parquet")]) == 0
    a, b, c = ((tmp_path / f"{n}.parquet").read_bytes() for n in "abc")
    assert a == b and a != c
    assert (tmp_path / "a.trials.parquet").read_bytes() == (tmp_path / "b.trials.parquet"
                                                            ).read_bytes()
    # a table is Parquet: another extension is refused rather than a Parquet file named .csv
    assert main([*args, "--out", str(tmp_path / "h.csv")]) == 1
    assert not (tmp_path / "h.csv").exists()


def test_cohort_is_labelled_synthetic_human(deepmind):
    samples, trials = synth_cohort(deepmind, n=2, seed=0, tasks="T2")
    assert samples["synthetic"].all() and trials["synthetic"].all()
    assert set(samples["source"]) == {"human"} and set(samples["study"]) == {"synthetic-cohort"}
    assert set(trials["subject"]) == {"P01", "P02"} and trials["seed"].notna().all()
    assert trials["reached_goal"].all()


def test_walking_speed_and_sampling_look_like_a_vr_log(deepmind):
    samples, trials = synth_cohort(deepmind, n=6, seed=3, tasks="T1,T2")
    assert trials["speed_m_s"].between(0.9, 1.7).all()
    for _, g in samples.groupby(["subject", "task"]):
        dt = np.diff(g["t"].to_numpy())
        assert (dt > 0).all() and abs(np.median(dt) - 0.1) < 0.01
        v = np.hypot(np.diff(g["x"]), np.diff(g["y"])) / dt
        assert 0.8 < np.median(v[v > 0.3]) < 1.9


def test_blocked_door_is_seen_then_detoured(deepmind):
    task = deepmind.task("T3")
    grid = deepmind.grid(task)
    for seed in range(3):
        tr = simulate_trial(deepmind, task, 1.3, SynthConfig(), np.random.default_rng(seed))
        assert tr.reached and tr.saw_blocked and tr.replans >= 1
        assert grid.is_free_xy(tr.xy).all()  # never walks through the closed door


def test_opened_door_noticed_with_its_probability(deepmind):
    task = deepmind.task("T5")
    never = SynthConfig(p_notice_opened=0.0, p_wrong_turn=0.0)
    always = SynthConfig(p_notice_opened=1.0, p_wrong_turn=0.0)
    door = np.asarray(deepmind.layout.door("shortcut_door").centre)

    def through(cfg, seed):
        tr = simulate_trial(deepmind, task, 1.3, cfg, np.random.default_rng(seed))
        return tr, bool((np.hypot(*(tr.xy - door).T) < 0.7).any())

    for seed in range(3):
        tr, used = through(never, seed)
        assert not used and tr.noticed_opened is False
        tr, used = through(always, seed)
        assert tr.noticed_opened and used


def test_each_participant_draws_one_ability(deepmind):
    _, trials = synth_cohort(deepmind, n=8, seed=2, tasks="T1,T2")
    per = trials.groupby("subject")["ability"]
    assert (per.nunique() == 1).all()  # one ability per person, the same in every task
    ab = per.first()
    assert ab.nunique() == 8 and (ab > 0).all()
    _, flat = synth_cohort(deepmind, n=3, seed=2, tasks="T2", config=SynthConfig(ability_sd=0.0))
    assert (flat["ability"] == 1.0).all()


def test_ability_scales_the_error_parameters():
    cfg = SynthConfig()
    assert personal_config(cfg, 1.0) == cfg
    poor, good = personal_config(cfg, 0.5), personal_config(cfg, 2.0)
    assert poor.p_wrong_turn == pytest.approx(2 * cfg.p_wrong_turn)
    assert good.p_wrong_turn == pytest.approx(cfg.p_wrong_turn / 2)
    assert poor.wrong_turn_m[1] > cfg.wrong_turn_m[1] > good.wrong_turn_m[1]
    assert poor.cost_noise_sd > cfg.cost_noise_sd > good.cost_noise_sd
    assert poor.p_notice_opened < cfg.p_notice_opened < good.p_notice_opened
    assert personal_config(cfg, 0.01).p_wrong_turn == cfg.p_wrong_turn_max  # capped
    for p in (0.0, 1.0):  # a certain (or impossible) notice stays so
        assert personal_config(SynthConfig(p_notice_opened=p), 0.3).p_notice_opened == p


def test_poor_wayfinders_make_more_wrong_turns(deepmind):
    task = deepmind.task("T1")

    def wrong(ability):
        return sum(simulate_trial(deepmind, task, 1.3, SynthConfig(), np.random.default_rng(s),
                                  ability).wrong_turns for s in range(40))

    assert wrong(0.4) > 2 * wrong(2.5)


@pytest.mark.parametrize("layout", ["deepmind", "fep"])
def test_shipped_cohort_passes_the_importers_own_checks(layout, tmp_path):
    """The synthetic cohort is what the importer would accept from a real study: no sample
    quarantined (no teleport faster than the 5 m/s check, none inside a wall)."""
    from snap_behav.catalog import load_venue
    from snap_behav.humans.importer import import_logs

    shipped = resource_dir("cohorts") / f"synthetic-{layout}.parquet"
    res = import_logs([shipped], load_venue(layout))
    assert res.report["totals"]["rows_quarantined"] == 0, res.report["reasons"]
    assert res.report["totals"]["rows_kept"] == res.report["totals"]["rows_read"] > 10_000


@pytest.mark.parametrize("layout", ["deepmind", "fep"])
def test_shipped_cohort_regenerates_from_its_recorded_command(layout, tmp_path):
    shipped = resource_dir("cohorts") / f"synthetic-{layout}.parquet"
    _, trials, meta = read_trajectories(shipped)
    assert meta["synthetic"] is True and meta["n"] == 27 and len(trials) == 27 * 5
    out = tmp_path / "again.parquet"
    argv = meta["command"].split()[1:] + ["--out", str(out)]
    assert main(argv) == 0
    assert out.read_bytes() == shipped.read_bytes()
    assert (tmp_path / "again.trials.parquet").read_bytes() == shipped.with_name(
        f"synthetic-{layout}.trials.parquet").read_bytes()
    assert shipped.stat().st_size < 700_000
