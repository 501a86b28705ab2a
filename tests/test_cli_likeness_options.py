"""``likeness`` refuses bad numeric options before it loads or simulates anything (issue 19)."""

from __future__ import annotations

import pytest

from snap_behav.cli import main

BASE = ["likeness", "--layout", "fourroom", "--humans", "people.parquet"]


@pytest.mark.parametrize("extra, message", [
    (["--n-boot", "50"], "--n-boot must be a finite number >= 100 and <= 1e+06, got 50"),
    (["--n-boot", "4000000000"], "--n-boot must be a finite number >= 100"),
    (["--n-per-trial", "1"], "--n-per-trial must be a finite number >= 2 and <= 1000, got 1"),
    (["--n-per-trial", "100000"], "--n-per-trial must be a finite number >= 2"),
    (["--n-per-trial", "3", "--n-routes", "5"],
     "--n-routes 5 exceeds the 3 agents simulated per human trial"),
    (["--step", "nan"], "--step must be a finite number > 0"),
    (["--turn-deg", "inf"], "--turn-deg must be a finite number > 0 and <= 180"),
    (["--diverge-m", "-1"], "--diverge-m must be a finite number > 0"),
    (["--n-perm", "10"], "--n-perm must be a finite number >= 99"),
    (["--coverage-reps", "0"], "--coverage-reps must be a finite number >= 10"),
])
def test_bad_options_are_refused_up_front(extra, message, tmp_path, monkeypatch, capsys):
    import snap_behav.agent.simulate as sim
    import snap_behav.study.likeness as lk

    def never(*a, **k):
        raise AssertionError("loaded or simulated before the options were checked")

    monkeypatch.setattr(lk, "load_humans", never)
    monkeypatch.setattr(sim, "simulate_agents", never)
    monkeypatch.chdir(tmp_path)
    assert main([*BASE, *extra, "--out", "out"]) == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_n_routes_above_n_per_trial_is_fine_with_given_agents(monkeypatch, tmp_path, capsys):
    """With --agents nothing is simulated, so --n-per-trial does not bound --n-routes: the
    run goes past the checks to load the tables (stubbed here to stop right there)."""
    import snap_behav.study.likeness as lk

    class LoadReached(Exception):
        pass

    def stop(*a, **k):
        raise LoadReached("past the option checks")

    monkeypatch.setattr(lk, "load_humans", stop)
    monkeypatch.chdir(tmp_path)
    rc = main([*BASE, "--agents", "a.parquet", "--n-per-trial", "3", "--n-routes", "5",
               "--out", "out"])
    assert rc == 2 and "LoadReached: past the option checks" in capsys.readouterr().err
