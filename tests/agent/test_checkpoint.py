"""Checkpoint and resume without pickle (issue 14: "runs checkpoint and resume, so a long run can
span several sittings"): Algorithm 1 (every N episodes) and HER / MAP-UGR (every N steps).

The test that matters: 2 N in one sitting equals N, a resume and N more, with the same log /
curve and the same bytes of weights, buffers and RNG states; a corrupted or foreign checkpoint is
a clear error naming the file and field; nothing is ever unpickled. Tiny budgets."""

import json
import os
import pickle
import shutil
from dataclasses import replace

import numpy as np
import pytest

from snap_behav.agent.her import HERConfig, train_her
from snap_behav.agent.incremental_checkpoint import (
    ARRAYS,
    POINTER,
    STATE,
    TENSORS,
    CheckpointConfig,
    CheckpointError,
)
from snap_behav.agent.mapugr import MapUGRConfig, train_mapugr
from snap_behav.agent.perplan import plan_agent_config, train_plan_agent
from snap_behav.errors import InputError

ALG1 = plan_agent_config(episodes=4, max_steps=150, ppo_steps=256, n_train_agents=4, k=8, seed=0)
AGENT_FILES = ("controller.safetensors", "knowledge.npz", "agent.json")


def _files(folder):
    return {f: (folder / f).read_bytes() for f in (TENSORS, ARRAYS, STATE)}


def _current(folder):
    return folder / json.loads((folder / POINTER).read_text())["current"]


@pytest.fixture(scope="module")
def alg1_runs(tmp_path_factory):
    """Algorithm 1: 4 episodes without checkpoints; 4 saving every 2; 2 + resume + 2."""
    root = tmp_path_factory.mktemp("alg1")
    plain = train_plan_agent("fourroom", ALG1)
    whole = train_plan_agent("fourroom", ALG1, checkpoint=CheckpointConfig(root / "whole", 2))
    first = train_plan_agent("fourroom", replace(ALG1, episodes=2),
                             checkpoint=CheckpointConfig(root / "split", 2))
    seen = {}
    split = train_plan_agent("fourroom", ALG1, on_resume=seen.update,
                             checkpoint_extra=lambda: {"note": "caller state"},
                             checkpoint=CheckpointConfig(root / "split", 2, resume=True))
    return root, plain, whole, first, split, seen


def test_algorithm1_resume_gives_the_same_bytes(alg1_runs):
    root, plain, whole, first, split, seen = alg1_runs
    assert len(first[1]) == 2 and len(split[1]) == 4
    assert split[1].equals(whole[1]) and whole[1].equals(plain[1])  # same log, same columns
    assert split[1]["ppo_steps_total"].iloc[-1] > first[1]["ppo_steps_total"].iloc[-1]
    for name, (agent, _) in (("plain", plain), ("whole", whole), ("split", split)):
        agent.save(root / f"agent-{name}")
    for f in AGENT_FILES:  # weights, learnt map, settings: bytes for bytes
        ref = (root / "agent-plain" / f).read_bytes()
        assert (root / "agent-whole" / f).read_bytes() == ref
        assert (root / "agent-split" / f).read_bytes() == ref
    # the last checkpoints (policy, optimiser, ARR, transitions, generators) are the same too
    a, b = _current(root / "whole"), _current(root / "split")
    assert a.name == b.name == "episode-000004"
    fa, fb = _files(a), _files(b)
    assert fa[TENSORS] == fb[TENSORS] and fa[ARRAYS] == fb[ARRAYS]
    sa, sb = json.loads(fa[STATE]), json.loads(fb[STATE])
    assert sa["extra"] == {} and sb["extra"] == {"note": "caller state"}
    sa.pop("extra"), sb.pop("extra")
    assert sa == sb
    assert seen == {}  # the first sitting stored no caller state
    # files and folder get the modes of ordinary files (not mkdtemp's / safetensors' 0600)
    plain_file = root / "plain-file"
    plain_file.write_text("x")
    for f in (TENSORS, ARRAYS, STATE):
        assert (b / f).stat().st_mode & 0o777 == plain_file.stat().st_mode & 0o777
    (root / "plain-dir").mkdir()
    assert b.stat().st_mode & 0o777 == (root / "plain-dir").stat().st_mode & 0o777
    # one checkpoint is kept, no pickle anywhere
    assert sorted(p.name for p in (root / "split").iterdir()) == [POINTER, "episode-000004"]
    assert not list(root.rglob("*.pt")) and not list(root.rglob("*.pkl"))


def test_algorithm1_interrupted_save_leaves_the_last_good_one(tmp_path, monkeypatch):
    import snap_behav.agent.incremental_checkpoint as ckmod

    folder = tmp_path / "ck"
    cfg = replace(ALG1, episodes=2)
    real = ckmod._write_npz
    calls = []

    def dies_on_second(path, arrays):
        calls.append(path)
        if len(calls) == 2:
            raise KeyboardInterrupt("power cut during the save")
        real(path, arrays)

    monkeypatch.setattr(ckmod, "_write_npz", dies_on_second)
    with pytest.raises(KeyboardInterrupt):
        train_plan_agent("fourroom", cfg, checkpoint=CheckpointConfig(folder, 1))
    monkeypatch.setattr(ckmod, "_write_npz", real)
    assert _current(folder).name == "episode-000001"  # the pointer still names the good one
    assert sorted(p.name for p in folder.iterdir()) == [POINTER, "episode-000001"]
    # a save killed outright leaves a hidden temporary folder: ignored, then cleaned up
    (folder / ".episode-000002.dead.tmp").mkdir()
    (folder / ".episode-000002.dead.tmp" / STATE).write_text("{")
    agent, log = train_plan_agent("fourroom", cfg,
                                  checkpoint=CheckpointConfig(folder, 1, resume=True))
    assert sorted(p.name for p in folder.iterdir()) == [POINTER, "episode-000002"]
    ref_agent, ref_log = train_plan_agent("fourroom", cfg)
    assert log.equals(ref_log)
    agent.save(tmp_path / "a")
    ref_agent.save(tmp_path / "b")
    for f in AGENT_FILES:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes()


def _copy(alg1_runs, tmp_path):
    root = alg1_runs[0]
    dst = tmp_path / "ck"
    shutil.copytree(root / "whole", dst)
    return dst


def _resume(folder, cfg=ALG1):
    return train_plan_agent("fourroom", cfg, checkpoint=CheckpointConfig(folder, 2, resume=True))


def test_corrupted_checkpoint_names_file_and_field(alg1_runs, tmp_path):
    folder = _copy(alg1_runs, tmp_path)
    cur = _current(folder)
    data = bytearray((cur / ARRAYS).read_bytes())
    data[len(data) // 2] ^= 0xFF
    (cur / ARRAYS).write_bytes(bytes(data))
    with pytest.raises(CheckpointError) as e:
        _resume(folder)
    msg = str(e.value)
    assert str(cur / ARRAYS) in msg and "corrupted" in msg and "files.arrays.npz" in msg
    # a state.json without its counters
    folder = tmp_path / "ck2"
    shutil.copytree(alg1_runs[0] / "whole", folder)
    sp = _current(folder) / STATE
    st = json.loads(sp.read_text())
    del st["counters"]
    sp.write_text(json.dumps(st))
    with pytest.raises(CheckpointError, match="field 'counters.episodes'") as e:
        _resume(folder)
    assert str(sp) in str(e.value)
    # truncated pointer
    (folder / POINTER).write_text("{not json")
    with pytest.raises(CheckpointError, match=r"checkpoint\.json.*field 'current'"):
        _resume(folder)
    # no checkpoint at all
    with pytest.raises(CheckpointError, match="no checkpoint to resume from"):
        _resume(tmp_path / "empty")


def test_foreign_checkpoint_names_the_differing_field(alg1_runs, tmp_path):
    folder = _copy(alg1_runs, tmp_path)
    sp = _current(folder) / STATE
    with pytest.raises(CheckpointError, match=r"field 'run.incremental_config'") as e:
        _resume(folder, replace(ALG1, seed=1))
    assert str(sp) in str(e.value) and "another run" in str(e.value)
    with pytest.raises(CheckpointError, match=r"field 'run.layout'"):
        train_plan_agent("antmaze", ALG1, checkpoint=CheckpointConfig(folder, 2, resume=True))
    with pytest.raises(InputError, match="more than the 3 asked for"):
        _resume(folder, replace(ALG1, episodes=3))
    # a checkpoint of another kind (a HER run's) is refused by its kind
    ptr = json.loads((folder / POINTER).read_text())
    (folder / POINTER).write_text(json.dumps({**ptr, "kind": "her"}))
    with pytest.raises(CheckpointError, match=r"kind 'her'.*expects 'algorithm1'"):
        _resume(folder)


def test_a_pickle_in_place_of_the_weights_is_refused_unopened(alg1_runs, tmp_path):
    folder = _copy(alg1_runs, tmp_path)
    cur = _current(folder)
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    (cur / TENSORS).write_bytes(pickle.dumps(Evil()))
    st = json.loads((cur / STATE).read_text())  # a forger would fix the hash too
    import hashlib

    st["files"][TENSORS] = hashlib.sha256((cur / TENSORS).read_bytes()).hexdigest()
    (cur / STATE).write_text(json.dumps(st))
    with pytest.raises(CheckpointError, match="not a safetensors file") as e:
        _resume(folder)
    assert str(cur / TENSORS) in str(e.value)
    assert not marker.exists()


# --------------------------------------------------------------------------- HER / MAP-UGR
HER = HERConfig(learning_starts=200, buffer_size=5000, batch_size=32, net_arch=(32, 32),
                target_update_interval=100, max_steps=100)
MAP = MapUGRConfig(n_landmarks=12, candidates=200, rebuild_every=200)


def _weights(model):
    return b"".join(v.numpy().tobytes() for v in model.policy.state_dict().values())


def _mapugr(**kw):
    return train_mapugr("fourroom", 1200, seed=3, config=HER, map_config=MAP, eval_every=300,
                        n_test=4, **kw)


@pytest.mark.slow
def test_mapugr_resume_gives_the_same_bytes(tmp_path):
    plain_curve, plain = _mapugr()
    whole_curve, whole = _mapugr(checkpoint=CheckpointConfig(tmp_path / "whole", 400))
    # first sitting stops at 700 steps: the map then was built at 600 by an older network
    part, _ = _mapugr(checkpoint=CheckpointConfig(tmp_path / "split", 400), stop_at=700)
    assert part["steps"].tolist() == [300, 600]
    assert _current(tmp_path / "split").name == "step-000000700"
    st = json.loads((_current(tmp_path / "split") / STATE).read_text())
    assert st["replay"]["rows"] == 700 and st["extra"]["map_built"]
    split_curve, split = _mapugr(checkpoint=CheckpointConfig(tmp_path / "split", 400,
                                                             resume=True))
    cols = ["steps", "success"]  # wall_s is a time
    assert split_curve[cols].equals(whole_curve[cols]) and whole_curve[cols].equals(
        plain_curve[cols])
    assert _weights(split) == _weights(whole) == _weights(plain)
    assert np.array_equal(split.planner.graph.weights, whole.planner.graph.weights)
    fa, fb = _files(_current(tmp_path / "whole")), _files(_current(tmp_path / "split"))
    assert fa[TENSORS] == fb[TENSORS] and fa[ARRAYS] == fb[ARRAYS]  # buffers, RNGs, map


def test_her_resume_gives_the_same_bytes_and_refuses_other_runs(tmp_path):
    def her(**kw):
        return train_her("fourroom", 800, seed=5, config=HER, eval_every=400, n_test=4, **kw)

    whole_curve, whole = her(checkpoint=CheckpointConfig(tmp_path / "whole", 400))
    her(checkpoint=CheckpointConfig(tmp_path / "split", 400), stop_at=400)
    split_curve, split = her(checkpoint=CheckpointConfig(tmp_path / "split", 400, resume=True))
    assert split_curve[["steps", "success"]].equals(whole_curve[["steps", "success"]])
    assert _weights(split) == _weights(whole)
    assert _files(_current(tmp_path / "whole"))[ARRAYS] == _files(
        _current(tmp_path / "split"))[ARRAYS]
    with pytest.raises(CheckpointError, match=r"field 'run.total_steps'"):
        train_her("fourroom", 1600, seed=5, config=HER, eval_every=400, n_test=4,
                  checkpoint=CheckpointConfig(tmp_path / "whole", 400, resume=True))
    with pytest.raises(CheckpointError, match=r"kind 'her'.*expects 'mapugr'"):
        train_mapugr("fourroom", 800, seed=5, config=HER, map_config=MAP, eval_every=400,
                     n_test=4, checkpoint=CheckpointConfig(tmp_path / "whole", 400,
                                                           resume=True))
    with pytest.raises(InputError, match="multiple of train_freq"):
        train_her("fourroom", 800, seed=5, config=HER, checkpoint=CheckpointConfig(
            tmp_path / "odd", 401))


def test_her_sac_resume_gives_the_same_bytes(tmp_path):
    """SAC (``learner="sac"``): actor, two critics and their targets, three optimisers and the
    learnt entropy coefficient (``log_ent_coef``, a tensor variable, not a module) all travel
    through the checkpoint; 400 + resume + 400 equals 800 in one call, byte for byte."""
    sac = replace(HER, learner="sac")

    def her(**kw):
        return train_her("fourroom", 800, seed=7, config=sac, eval_every=400, n_test=4, **kw)

    plain_curve, plain = her()
    assert type(plain).__name__ == "SAC" and plain.ent_coef_optimizer is not None
    whole_curve, whole = her(checkpoint=CheckpointConfig(tmp_path / "whole", 400))
    her(checkpoint=CheckpointConfig(tmp_path / "split", 400), stop_at=400)
    st = json.loads((_current(tmp_path / "split") / STATE).read_text())
    assert st["counters"]["num_timesteps"] == 400
    from safetensors import safe_open

    with safe_open(str(_current(tmp_path / "split") / TENSORS), "pt") as f:
        keys = set(f.keys())
    assert "var.log_ent_coef" in keys and any(k.startswith("opt.ent_coef_optimizer") for k in keys)
    split_curve, split = her(checkpoint=CheckpointConfig(tmp_path / "split", 400, resume=True))
    cols = ["steps", "success"]
    assert split_curve[cols].equals(whole_curve[cols]) and whole_curve[cols].equals(
        plain_curve[cols])
    assert _weights(split) == _weights(whole) == _weights(plain)
    assert split.log_ent_coef.item() == plain.log_ent_coef.item() != 0.0  # it was learnt
    for opt in ("actor", "critic"):
        a = getattr(split, opt).optimizer.state_dict()["state"]
        b = getattr(plain, opt).optimizer.state_dict()["state"]
        assert all(np.array_equal(a[k]["exp_avg"].numpy(), b[k]["exp_avg"].numpy()) for k in b)
    fa, fb = _files(_current(tmp_path / "whole")), _files(_current(tmp_path / "split"))
    assert fa[TENSORS] == fb[TENSORS] and fa[ARRAYS] == fb[ARRAYS]


# --------------------------------------------------------------------------- CLI
def test_train_incremental_checkpoint_every_and_resume(tmp_path, capsys):
    import pandas as pd

    from snap_behav.cli import main

    base = ["train", "--incremental", "--layout", "fourroom", "--controller-init", "scratch",
            "--observation", "paper", "--max-steps", "80", "--ppo-steps", "64", "--seed", "0",
            "--quiet"]
    one, two = tmp_path / "one", tmp_path / "two"
    assert main([*base, "--episodes", "3", "--out", str(one)]) == 0
    assert main([*base, "--episodes", "2", "--checkpoint-every", "1", "--out", str(two)]) == 0
    runs = sorted(p.name for p in (two / "checkpoints").iterdir())
    assert runs == ["sr-entropy", "sr-entropy_no_planner", "sr-options"]
    assert main([*base, "--episodes", "3", "--checkpoint-every", "1", "--resume",
                 "--out", str(two)]) == 0
    a, b = pd.read_csv(one / "incremental_log.csv"), pd.read_csv(two / "incremental_log.csv")
    assert len(b) == 9 and a.equals(b)
    for run in runs:
        for f in AGENT_FILES:
            assert (one / run / f).read_bytes() == (two / run / f).read_bytes()
    capsys.readouterr()
    # --resume of a folder without checkpoints, --checkpoint-every without --incremental
    assert main([*base, "--episodes", "3", "--resume", "--out", str(one)]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no checkpoint to resume from" in err
    assert "checkpoints" in err
    assert main(["train", "--layout", "fourroom", "--checkpoint-every", "2", "--out",
                 str(tmp_path / "y")]) == 1
    assert "only with --incremental" in capsys.readouterr().err
