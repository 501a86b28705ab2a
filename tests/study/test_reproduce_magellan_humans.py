"""``reproduce --study magellan --humans FILES`` (issue 15 item 5): other participants' files."""

from __future__ import annotations

import shutil

import pytest

from snap_behav.humans.magellan import shipped_participants


@pytest.fixture()
def mag099(tmp_path):
    src = [p for p in shipped_participants() if p.stem == "MAG099"][0]
    dst = tmp_path / "raw" / "MAG099.parquet"
    dst.parent.mkdir()
    shutil.copy(src, dst)
    return dst


def test_reproduce_magellan_passes_the_given_files_and_towns(mag099, tmp_path, monkeypatch,
                                                             capsys):
    import snap_behav.study.magellan as mag
    from snap_behav.cli import main
    from snap_behav.study.compare import ComparisonResult

    seen = {}

    def fake(out, **kw):
        seen.update(kw)
        return ComparisonResult(out, (), {}, 0.0, ())

    monkeypatch.setattr(mag, "reproduce_magellan", fake)
    monkeypatch.chdir(tmp_path)
    rc = main(["reproduce", "--study", "magellan", "--humans", "raw/MAG*.parquet", "--towns",
               "A", "--tasks", "D01", "--n-agents", "1", "--quiet", "--out", "out"])
    assert rc in (0, None)
    assert [p.name for p in seen["participants"]] == ["MAG099.parquet"]
    assert seen["towns"] == "A" and seen["tasks"] == "D01" and seen["n_agents"] == 1
    assert "--humans raw/MAG099.parquet --towns A" in seen["command"]
    assert "1 MAGELLAN participant file(s) given with --humans" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--study", "paper", "--humans", "x.json"], "--humans and --towns are for --study magellan"),
    (["--study", "magellan", "--humans", "nothing/*.json"], "no file matches nothing/*.json"),
    (["--study", "magellan", "--humans", "missing.json"], "--humans: no such file missing.json"),
])
def test_reproduce_refuses_humans_it_cannot_use(argv, message, tmp_path, monkeypatch, capsys):
    from snap_behav.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["reproduce", *argv, "--out", "out"]) == 1
    assert message in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_reproduce_magellan_reads_only_the_given_participant(mag099, tmp_path):
    """The human side is the given file's seek trips (town A, D01: one trip), named as such in
    the manifest; the agents are a stub that walks the human trip (no simulation)."""
    from snap_behav.study.magellan import reproduce_magellan

    seen = {}

    def like(venue, humans, k, seed):
        seen["subjects"] = sorted(humans["subject"].unique())
        seen["trips"] = humans.groupby(["task", "subject", "trial"]).ngroups
        a = humans.assign(source="agent", subject="agent000", study="stub", synthetic=True)
        return a, None

    res = reproduce_magellan(tmp_path / "out", n_agents=1, tasks="D01", towns="A",
                             participants=[mag099], quiet=True, simulate_like=like,
                             analysis_overrides={"formats": ("png",)})
    assert seen == {"subjects": ["MAG099"], "trips": 1}
    roles = [i["role"] for i in res.manifest["inputs"]]
    assert "humans (MAGELLAN participant file)" in roles
    assert "humans (MAGELLAN, real)" not in roles
