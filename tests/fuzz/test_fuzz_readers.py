"""Bounded fuzzing of every reader in CI (issue 20; the engine: :mod:`tests.fuzz.engine`).

A fixed budget of seeded mutations per reader (:data:`CASES`; the same cases on every run):
each input is either accepted (and the reader's oracle holds) or refused with the project's own
error in one line; no traceback, no multi-line message, no case over the time cap. The counts
are printed at the end of the run; ``benchmarks/fuzz_inputs.py`` runs a larger budget and ships
its counts in ``benchmarks/results/fuzz/``.
"""

from __future__ import annotations

import json

import pytest

from tests.fuzz import engine

#: Mutated inputs per reader in CI (375 in all; ~10 ms of CPU a case, a few seconds in all).
CASES = 25

TARGETS = {t.name: t for t in engine.targets()}


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_reader_accepts_or_refuses_in_one_line(name, tmp_path, record_property):
    tally = engine.run([TARGETS[name]], CASES, tmp_path, seed=0)
    record_property("fuzz_counts", json.dumps(tally.as_dict()))  # printed by conftest.py
    bugs = [f"{b['outcome']} (case {b['case']}): {b['detail']}" for b in tally.bugs]
    assert not bugs, f"{name}: " + " || ".join(bugs)
    counts = tally.outcomes[name]
    assert sum(counts.values()) == CASES
    # the seeds (every tenth case) are accepted and the mutations reach the refusals
    assert counts["accepted"] >= len(range(0, CASES, 10)), counts
    assert any(k.startswith("refused:") for k in counts), counts
    assert tally.slowest < engine.CASE_SECONDS


def test_the_cases_are_the_same_on_every_run():
    import numpy as np

    t = TARGETS["tasks"]
    seed = t.seeds()[0]
    a = [engine.mutate(t, seed, np.random.default_rng([0, 5, k])) for k in range(1, 6)]
    b = [engine.mutate(t, seed, np.random.default_rng([0, 5, k])) for k in range(1, 6)]
    assert a == b and len(set(a)) > 1


def test_the_harness_counts_a_crash_a_multiline_refusal_and_a_hang(tmp_path):
    import time

    from snap_behav.errors import LayoutError, UsageError

    def crash(path):
        raise KeyError("boom")

    def multi(path):  # InputError and its kin fold line breaks; UsageError does not
        raise UsageError("line one\nline two")

    def hang(path):
        time.sleep(5)

    def fine(path):
        raise LayoutError("one line", source=path)

    seeds = lambda: [b"x"]  # noqa: E731
    outcomes = [engine.run_case(engine.Target(n, "f.txt", "text", seeds, f), b"x", tmp_path,
                                cap=0.5)[0]
                for n, f in (("c", crash), ("m", multi), ("h", hang), ("f", fine))]
    assert outcomes == ["crash:KeyError", "multiline:UsageError", "timeout",
                        "refused:LayoutError"]
