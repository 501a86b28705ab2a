"""The one JSON sanitiser (io/jsonable.py): what each kind of value becomes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from snap_behav.io.jsonable import json_default, jsonable


def test_default_hook_writes_numpy_paths_tuples_and_sets():
    doc = {"i": np.int64(3), "f": np.float32(0.5), "a": np.arange(3), "p": Path("a/b"),
           "s": {2}, "b": np.bool_(True)}
    assert json.loads(json.dumps(doc, default=json_default)) == {
        "i": 3, "f": 0.5, "a": [0, 1, 2], "p": "a/b", "s": [2], "b": True}
    assert json_default(object).startswith("<class")  # anything else: its str


def test_strict_refuses_what_it_cannot_convert():
    with pytest.raises(TypeError, match="not JSON-serialisable: object"):
        json_default(object(), strict=True)
    with pytest.raises(TypeError, match="object"):
        jsonable({"x": [object()]}, strict=True)


def test_jsonable_converts_all_the_way_down():
    out = jsonable({1: (np.float64(2.5), [np.int32(1), None]), "n": float("nan"),
                    "inf": np.float64(np.inf)}, finite=True)
    assert out == {"1": [2.5, [1, None]], "n": "nan", "inf": "inf"}
    assert type(out["1"][0]) is float and type(out["1"][1][0]) is int
    kept = jsonable({"n": float("nan")})["n"]
    assert kept != kept  # without finite, NaN stays a float
    assert jsonable((True, 1, "s")) == [True, 1, "s"]


def test_read_only_mappings_become_dicts():
    from types import MappingProxyType

    meta = MappingProxyType({"gen": MappingProxyType({"seed": np.int64(4), "size": (2, 3)})})
    assert jsonable(meta, strict=True) == {"gen": {"seed": 4, "size": [2, 3]}}
    text = json.dumps({"m": meta}, default=lambda v: json_default(v, strict=True))
    assert json.loads(text) == {"m": {"gen": {"seed": 4, "size": [2, 3]}}}


def test_a_config_header_is_plain_json():
    """What the controller / agent headers record: tuples as lists, inf as a string."""
    from dataclasses import asdict

    from snap_behav.agent.training import TrainConfig

    cfg = TrainConfig(layouts=("a", "b"), net_arch=(64, 32))
    out = jsonable(asdict(cfg), finite=True)
    assert out["layouts"] == ["a", "b"] and out["net_arch"] == [64, 32]
    assert json.loads(json.dumps(out, allow_nan=False)) == out
    assert jsonable({"max_detour": float("inf")}, finite=True) == {"max_detour": "inf"}
