"""Longer-budget fuzzing of every reader (issue 20): the CI suite's engine with more cases.

Runs :mod:`tests.fuzz.engine` (seeded mutations of valid logs, tables, plans, tasks, mappings
and sweeps; every input must be accepted, with its oracle holding, or refused in one line with
the project's own error) and writes the counts -- cases, accepted, refused by error type, bugs
by kind with their first examples -- as JSON. With ``--doors``, also checks that every plan of
the generated suites (``snap_behav/layouts/suites.yaml``) passes the door rule of
:func:`snap_behav.layouts.model.check_doors_bridge_walls`.

    python benchmarks/fuzz_inputs.py --cases 300 --out benchmarks/results/fuzz/fuzz_300.json
    python benchmarks/fuzz_inputs.py --cases 0 --doors --out benchmarks/results/fuzz/doors.json

Same ``--cases`` and ``--seed``: the same inputs, so the same counts.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def door_survey() -> dict:
    """Every suite plan loaded and checked against the door rule."""
    import yaml

    from snap_behav.catalog import load_venue
    from snap_behav.errors import LayoutError
    from snap_behav.layouts.generate import spec_of
    from snap_behav.layouts.model import check_doors_bridge_walls

    suites = yaml.safe_load((ROOT / "snap_behav" / "layouts" / "suites.yaml").read_text())
    out: dict = {"plans": 0, "pass": 0, "doors": 0, "failures": []}
    for plans in suites["suites"].values():
        for p in plans:
            spec = spec_of(p["kind"], p["seed"], p.get("rotation"))
            lay = load_venue(spec).layout
            out["plans"] += 1
            out["doors"] += len(lay.doors)
            try:
                check_doors_bridge_walls(lay.walkable, [(d.name, d.geometry, d.name, "geometry")
                                                        for d in lay.doors], spec)
                out["pass"] += 1
            except LayoutError as exc:
                out["failures"].append(str(exc))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=300, help="mutated inputs per reader")
    ap.add_argument("--seed", type=int, default=1, help="seed of the mutations (CI uses 0)")
    ap.add_argument("--targets", default=None,
                    help="comma-separated readers to run (default: all; names as in the output)")
    ap.add_argument("--doors", action="store_true", help="also check every suite plan's doors")
    ap.add_argument("--out", type=Path, required=True, help="output JSON file")
    ap.add_argument("--keep-bugs", type=Path, default=None,
                    help="folder to save each bug's input in (default: beside --out)")
    args = ap.parse_args(argv)

    from tests.fuzz import engine

    doc: dict = {"benchmark": "fuzz_inputs", "cases_per_target": args.cases, "seed": args.seed,
                 "case_seconds_cap": engine.CASE_SECONDS, "python": platform.python_version(),
                 "machine": platform.machine()}
    t0 = time.time()
    if args.cases > 0:
        keep = args.keep_bugs or args.out.with_suffix("").with_name(args.out.stem + "_bugs")
        with tempfile.TemporaryDirectory() as d:
            chosen = [t for t in engine.targets()
                      if args.targets is None or t.name in args.targets.split(",")]
            if not chosen:
                ap.error(f"--targets {args.targets}: no such reader")
            doc["targets"] = [t.name for t in chosen]
            tally = engine.run(chosen, args.cases, Path(d), seed=args.seed, keep_bugs=keep)
        doc["fuzz"] = tally.as_dict()
        print(tally.table())
        for b in tally.bugs:
            print("BUG", json.dumps(b)[:300])
    if args.doors:
        doc["doors"] = door_survey()
        print(f"door rule: {doc['doors']['pass']} of {doc['doors']['plans']} suite plans pass "
              f"({doc['doors']['doors']} doors)")
    doc["wall_s"] = round(time.time() - t0, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    bugs = doc.get("fuzz", {}).get("totals", {}).get("bugs", 0)
    fails = len(doc.get("doors", {}).get("failures", []))
    return 1 if bugs or fails else 0


if __name__ == "__main__":
    raise SystemExit(main())
