"""Seeded-mutation fuzzing of every reader (issue 20): logs, tables, plans, tasks, mappings, sweeps.

Each *target* is one reader with a few valid seed inputs. A *case* is one mutation of one seed,
drawn from ``numpy.random.default_rng([seed, crc32(target), case])``, so any case can be re-made
alone and the same budget gives the same counts. The mutations are byte-level (flips, cuts, repeats,
hostile tokens, invalid UTF-8, NUL, a BOM) and structural (a JSON / YAML node replaced by a
hostile value or removed, an unknown key, a CSV cell, column or row changed, a Parquet column
given another type or non-finite values, a zip member duplicated or corrupted).

Every case must end in one of two ways:

* **accepted** -- the reader returns, and the target's oracle holds (a log import accounts for
  every row read as kept or quarantined; a plan's points lie on free floor and its doors fill
  wall gaps; ...);
* **refused** -- the reader raises one of the project's own errors
  (:class:`snap_behav.errors.SnapBehavError`) with a one-line message.

Anything else is a bug, counted by kind: ``crash:<ExceptionType>`` (a raw traceback),
``multiline:<ErrorType>``, ``timeout`` (over the per-case CPU-time cap), ``oracle`` (accepted
but the oracle fails). Cases run under an address-space limit, so a memory bomb is a
``crash:MemoryError`` rather than a killed process.
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import resource
import signal
import time
import warnings
import zipfile
import zlib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from snap_behav.errors import SnapBehavError

ROOT = Path(__file__).resolve().parents[2]

#: Per-case CPU-time cap (s): a reader that takes longer on a small input counts as a hang.
CASE_SECONDS = 10.0
#: Extra address space (bytes) a case may map above the process's size when the run starts.
CASE_MEMORY = 3 << 30

HOSTILE_VALUES: tuple[Any, ...] = (
    None, True, False, 0, -1, 2**63, 1e308, -1e308, float("nan"), float("inf"), float("-inf"),
    1e-300, -0.0, "", " ", "x" * 300, "NA", "null", "None", "007", "1e308", "nan", "é\u0301",
    "\x00", "../../x", "a/b", [], {}, [1, 2], [[0, 0], [1e308, 1e308]], {"a": 1}, "true",
)
HOSTILE_TOKENS: tuple[bytes, ...] = (
    b"nan", b"NaN", b"inf", b"-inf", b"1e308", b"-1e308", b"1e-300", b"-1", b"0", b"-0",
    b"99999999999999999999999", b"\xff\xfe", b"\xe9", b"\x00", b"null", b"true", b"~", b'"',
    b"'", b"{", b"}", b"[", b"]", b",", b":", b"\n", b"\r\n", b"---\n", b"&a ", b"*a",
    b"!!python/object/apply:os.system ['true']", b"\t", b"#", b";", b"..", b"/", b"\\",
)


class CaseTimeout(BaseException):
    """Raised in a case that runs past :data:`CASE_SECONDS` (BaseException: no reader eats it)."""


@dataclass(frozen=True)
class Target:
    """One reader under test.

    Parameters
    ----------
    name
        Short id (``ascii``, ``log_csv``, ...).
    suffix
        File name the mutated input is written under (``plan.txt``, ``log.csv``).
    kind
        Structure the structural mutations understand: ``text``, ``json``, ``yaml``, ``csv``,
        ``tsv``, ``jsonl``, ``parquet`` or ``zip``.
    seeds
        Valid inputs (bytes), made on first use.
    load
        Reads the file; its return value goes to ``oracle``.
    oracle
        Raises AssertionError when an accepted input's result is wrong (None: no check).
    """

    name: str
    suffix: str
    kind: str
    seeds: Callable[[], list[bytes]]
    load: Callable[[Path], Any]
    oracle: Callable[[Any, Path], None] | None = None


@dataclass
class Tally:
    """Counts of a run: cases, outcomes per target, first examples of each bug kind."""

    cases: int = 0
    seconds: float = 0.0
    slowest: float = 0.0
    outcomes: dict[str, Counter] = field(default_factory=dict)
    bugs: list[dict[str, Any]] = field(default_factory=list)

    def add(self, target: str, outcome: str, seconds: float, example: dict[str, Any]) -> None:
        self.cases += 1
        self.seconds += seconds
        self.slowest = max(self.slowest, seconds)
        self.outcomes.setdefault(target, Counter())[outcome] += 1
        if not outcome.startswith(("accepted", "refused")):
            if sum(b["outcome"] == outcome and b["target"] == target for b in self.bugs) < 3:
                self.bugs.append({"target": target, "outcome": outcome, **example})

    def totals(self) -> Counter:
        out: Counter = Counter()
        for c in self.outcomes.values():
            for k, v in c.items():
                out["accepted" if k == "accepted" else
                    "refused" if k.startswith("refused") else "bugs"] += v
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"cases": self.cases, "totals": dict(sorted(self.totals().items())),
                "seconds": round(self.seconds, 2), "slowest_case_s": round(self.slowest, 3),
                "per_target": {t: dict(sorted(c.items())) for t, c in sorted(
                    self.outcomes.items())},
                "bugs": self.bugs}

    def table(self) -> str:
        lines = [f"{'target':<14}{'cases':>6}{'accepted':>9}{'refused':>8}{'bugs':>5}  refused by "
                 "type"]
        for t, c in sorted(self.outcomes.items()):
            acc = c.get("accepted", 0)
            ref = {k.split(":", 1)[1]: v for k, v in c.items() if k.startswith("refused")}
            bug = sum(v for k, v in c.items() if k != "accepted" and not k.startswith("refused"))
            lines.append(f"{t:<14}{sum(c.values()):>6}{acc:>9}{sum(ref.values()):>8}{bug:>5}  "
                         + ", ".join(f"{k} {v}" for k, v in sorted(ref.items())))
        tot = self.totals()
        lines.append(f"{'all':<14}{self.cases:>6}{tot['accepted']:>9}{tot['refused']:>8}"
                     f"{tot['bugs']:>5}  ({self.seconds:.1f} s, slowest case "
                     f"{self.slowest:.2f} s)")
        return "\n".join(lines)


# --------------------------------------------------------------------------------------------
# mutations
# --------------------------------------------------------------------------------------------
def _pick(rng: np.random.Generator, seq):
    return seq[int(rng.integers(len(seq)))]


def mutate_bytes(data: bytes, rng: np.random.Generator) -> bytes:
    """One to three byte-level edits."""
    b = bytearray(data)
    for _ in range(int(rng.integers(1, 4))):
        op = int(rng.integers(8))
        n = len(b)
        i = int(rng.integers(n + 1)) if n else 0
        if op == 0 and n:  # flip a byte
            b[min(i, n - 1)] ^= 1 << int(rng.integers(8))
        elif op == 1 and n:  # cut a span
            j = min(n, i + int(rng.integers(1, 64)))
            del b[i:j]
        elif op == 2 and n:  # repeat a span
            j = min(n, i + int(rng.integers(1, 64)))
            b[i:i] = b[i:j] * int(rng.integers(1, 4))
        elif op == 3:  # a hostile token
            b[i:i] = _pick(rng, HOSTILE_TOKENS)
        elif op == 4 and n:  # truncate
            del b[i:]
        elif op == 5:  # replace a number by a hostile one
            digits = [k for k in range(n) if 48 <= b[k] <= 57]
            if digits:
                k = _pick(rng, digits)
                e = k
                while e < n and (48 <= b[e] <= 57 or b[e] == 46):
                    e += 1
                b[k:e] = _pick(rng, HOSTILE_TOKENS[:13])
        elif op == 6:  # invalid UTF-8 / latin-1
            b[i:i] = _pick(rng, (b"\xe9", b"\xff", b"\xc3", b"\x80\x80", b"\xed\xa0\x80"))
        else:  # BOM or CRLF
            b = bytearray(b"\xef\xbb\xbf" + bytes(b)) if rng.random() < 0.5 else \
                bytearray(bytes(b).replace(b"\n", b"\r\n"))
    return bytes(b)


def _nodes(doc: Any, path: tuple = ()) -> list[tuple]:
    out = [path]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _nodes(v, path + (k,))
    elif isinstance(doc, list):
        for k, v in enumerate(doc[:50]):
            out += _nodes(v, path + (k,))
    return out


def _hostile(rng: np.random.Generator) -> Any:
    v = _pick(rng, HOSTILE_VALUES)
    if rng.random() < 0.05:  # deep nesting
        for _ in range(int(rng.integers(50, 400))):
            v = [v]
    return copy.deepcopy(v)


def mutate_doc(doc: Any, rng: np.random.Generator) -> Any:
    """One to three structural edits of a parsed JSON / YAML document."""
    doc = copy.deepcopy(doc)
    for _ in range(int(rng.integers(1, 4))):
        paths = _nodes(doc)
        p = _pick(rng, paths)
        if not p:
            if rng.random() < 0.3:
                doc = _hostile(rng)
            continue
        parent = doc
        for k in p[:-1]:
            parent = parent[k]
        key = p[-1]
        op = int(rng.integers(5))
        if op <= 1:
            parent[key] = _hostile(rng)
        elif op == 2:
            del parent[key]
        elif op == 3 and isinstance(parent, dict):
            parent[_pick(rng, ("colour", "x", "open", "name", "type", "role", "extra"))] = \
                _hostile(rng)
        elif op == 3 and isinstance(parent, list):
            parent.insert(int(key), copy.deepcopy(parent[key]))
        else:  # swap the value's type
            v = parent[key]
            parent[key] = (str(v) if not isinstance(v, str) else
                           (float(v) if _is_number(v) else [v]))
    return doc


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _dump_json(doc: Any) -> bytes:
    try:
        return json.dumps(doc, allow_nan=True).encode()
    except (RecursionError, ValueError, TypeError):
        return b"[]"


def _dump_yaml(doc: Any) -> bytes:
    import yaml

    try:
        return yaml.safe_dump(doc, allow_unicode=True, sort_keys=False).encode()
    except (RecursionError, yaml.YAMLError, ValueError, TypeError):
        return b"[]"


def mutate_csv(data: bytes, rng: np.random.Generator, delimiter: str = ",") -> bytes:
    """A cell, a column or a row of a delimited text changed."""
    rows = list(csv.reader(io.StringIO(data.decode("utf-8", "replace")), delimiter=delimiter))
    if len(rows) < 2:
        return mutate_bytes(data, rng)
    for _ in range(int(rng.integers(1, 4))):
        op = int(rng.integers(6))
        r = int(rng.integers(len(rows)))
        width = max(len(rows[0]), 1)
        c = int(rng.integers(width))
        cell = _pick(rng, ("", "NA", "nan", "inf", "-inf", "1e308", "-1", "true", "007", "é",
                           "x" * 500, "0x1F", "1,5", '"', "\x00", "None", "1e-300", "-0"))
        if op <= 2 and c < len(rows[r]):
            rows[r][c] = cell
        elif op == 3:  # drop or duplicate a column
            for row in rows:
                if c < len(row):
                    if rng.random() < 0.5:
                        del row[c]
                    else:
                        row.insert(c, row[c])
        elif op == 4 and len(rows) > 2:  # duplicate / swap rows (time not increasing)
            k = int(rng.integers(1, len(rows)))
            rows[r], rows[k] = rows[k], rows[r]
        else:  # a ragged row
            rows[r] = rows[r][: int(rng.integers(len(rows[r]) + 1))]
    buf = io.StringIO()
    csv.writer(buf, delimiter=delimiter, lineterminator="\n").writerows(rows)
    return buf.getvalue().encode()


def mutate_jsonl(data: bytes, rng: np.random.Generator) -> bytes:
    lines = data.decode().splitlines()
    for _ in range(int(rng.integers(1, 4))):
        k = int(rng.integers(len(lines)))
        try:
            doc = json.loads(lines[k])
        except (json.JSONDecodeError, RecursionError):
            continue
        lines[k] = _dump_json(mutate_doc(doc, rng)).decode()
    return ("\n".join(lines) + "\n").encode()


def mutate_parquet(data: bytes, rng: np.random.Generator) -> bytes:
    """A column given another type, non-finite or huge values, dropped or renamed; or the file's
    key-value metadata replaced."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(io.BytesIO(data))
    df = table.to_pandas()
    meta = dict(table.schema.metadata or {})
    col = _pick(rng, list(df.columns))
    op = int(rng.integers(7))
    n = len(df)
    idx = rng.integers(n, size=max(1, n // 20))
    if op == 0:
        df[col] = df[col].astype(str)
    elif op == 1 and pd.api.types.is_numeric_dtype(df[col]):
        vals = df[col].to_numpy(dtype=float, copy=True)
        vals[idx] = _pick(rng, (np.nan, np.inf, -np.inf, 1e308, -1e308, -1.0))
        df[col] = vals
    elif op == 2:
        df = df.drop(columns=[col])
    elif op == 3:
        df = df.rename(columns={col: _pick(rng, ("T", "x ", "", "subject_id", "é"))})
    elif op == 4:
        df[col] = pd.Series([_pick(rng, (None, True, "1", 1.5))] * n, dtype=object).astype(str) \
            if rng.random() < 0.5 else pd.Series([True] * n)
    elif op == 5:
        meta[b"snap_behav"] = _pick(rng, (b"{", b"[]", b'{"synthetic": "maybe"}', b"\xff", b"1"))
    else:
        df = df.iloc[rng.permutation(n)].reset_index(drop=True)
    try:
        out = pa.Table.from_pandas(df, preserve_index=False)
    except (pa.ArrowInvalid, pa.ArrowTypeError, TypeError, ValueError):
        return mutate_bytes(data, rng)
    out = out.replace_schema_metadata({**(out.schema.metadata or {}), **meta})
    buf = io.BytesIO()
    pq.write_table(out, buf)
    return buf.getvalue()


def mutate_zip(data: bytes, rng: np.random.Generator) -> bytes:
    """A member's JSON mutated, a member duplicated under another folder, or the bytes hit."""
    if rng.random() < 0.25:
        return mutate_bytes(data, rng)
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        members = {n: z.read(n) for n in z.namelist()}
    name = _pick(rng, sorted(members))
    op = int(rng.integers(3))
    if op == 0 or op == 1:
        try:
            doc = json.loads(members[name])
            members[name] = _dump_json(mutate_doc(doc, rng))
        except (json.JSONDecodeError, RecursionError):
            members[name] = mutate_bytes(members[name], rng)
    else:
        members[f"copy/{name}"] = members[name]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    return buf.getvalue()


def mutate(target: Target, data: bytes, rng: np.random.Generator) -> bytes:
    """One mutation of a seed: structural about two times in three, else byte-level."""
    if rng.random() < 0.35 or target.kind == "text":
        return mutate_bytes(data, rng)
    if target.kind in ("json", "yaml"):
        import yaml

        try:
            doc = json.loads(data) if target.kind == "json" else yaml.safe_load(data)
        except (json.JSONDecodeError, yaml.YAMLError):
            return mutate_bytes(data, rng)
        new = mutate_doc(doc, rng)
        return _dump_json(new) if target.kind == "json" else _dump_yaml(new)
    if target.kind in ("csv", "tsv"):
        return mutate_csv(data, rng, "\t" if target.kind == "tsv" else ",")
    if target.kind == "jsonl":
        return mutate_jsonl(data, rng)
    if target.kind == "parquet":
        return mutate_parquet(data, rng)
    if target.kind == "zip":
        return mutate_zip(data, rng)
    raise ValueError(f"unknown target kind {target.kind!r}")


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------
def _alarm(signum, frame):  # noqa: ARG001 - signal handler signature
    raise CaseTimeout()


def run_case(target: Target, data: bytes, folder: Path, cap: float = CASE_SECONDS
             ) -> tuple[str, float, str]:
    """Write ``data`` under ``folder`` and read it: ``(outcome, CPU seconds, detail)``.

    The cap is on the process's CPU time (``ITIMER_PROF``), so a loaded machine does not turn a
    slow case into a hang; a wall-clock guard of six times the cap catches a case that waits.
    """
    path = folder / target.suffix
    path.write_bytes(data)
    old = {sig: signal.signal(sig, _alarm) for sig in (signal.SIGPROF, signal.SIGALRM)}
    signal.setitimer(signal.ITIMER_PROF, cap)
    signal.setitimer(signal.ITIMER_REAL, 6 * cap)
    t0 = time.process_time()
    detail = ""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = target.load(path)
            if target.oracle is not None:
                target.oracle(result, path)
        outcome = "accepted"
    except CaseTimeout:
        outcome = "timeout"
    except AssertionError as exc:
        outcome, detail = "oracle", str(exc)[:300]
    except SnapBehavError as exc:
        text = str(exc)
        if "\n" in text.strip() or not text.strip():
            outcome, detail = f"multiline:{type(exc).__name__}", text[:300]
        else:
            outcome, detail = f"refused:{type(exc).__name__}", text[:300]
    except RecursionError as exc:
        outcome, detail = "crash:RecursionError", str(exc)[:300]
    except Exception as exc:  # noqa: BLE001 - every other exception is the finding
        import traceback

        outcome = f"crash:{type(exc).__name__}"
        detail = (str(exc)[:200] + " | " +
                  " < ".join(f"{Path(f.filename).name}:{f.lineno}"
                             for f in traceback.extract_tb(exc.__traceback__)[::-1][:4]))
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
        for sig, handler in old.items():
            signal.signal(sig, handler)
    seconds = time.process_time() - t0
    if outcome.startswith(("accepted", "refused")) and seconds > cap:
        outcome = "timeout"
    return outcome, seconds, detail


def warm_up(target: Target, seed: bytes, folder: Path) -> None:
    """Read a seed once, untimed: the reader's first call imports its modules (seconds on a
    busy machine), which must not count against, or be cut by, the first case's cap."""
    path = folder / target.suffix
    path.write_bytes(seed)
    try:
        target.load(path)
    except Exception:  # noqa: BLE001, S110 - the cases report what goes wrong
        pass


def _vm_size() -> int:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def run(targets: list[Target], cases_per_target: int, folder: Path, *, seed: int = 0,
        cap: float = CASE_SECONDS, keep_bugs: Path | None = None) -> Tally:
    """Run ``cases_per_target`` mutated inputs through each target; return the counts.

    Case ``k`` of a target mutates its seed input ``k mod len(seeds)`` with the generator
    ``default_rng([seed, crc32(target name), k])``; every tenth case reads the seed unchanged
    (the readers must accept their own valid inputs). ``keep_bugs``: a folder to save each
    bug's input in.
    """
    tally = Tally()
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = _vm_size() + CASE_MEMORY
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        for target in targets:
            seeds = target.seeds()
            case_dir = folder / target.name
            case_dir.mkdir(parents=True, exist_ok=True)
            warm_up(target, seeds[0], case_dir)
            for k in range(cases_per_target):
                rng = np.random.default_rng([seed, zlib.crc32(target.name.encode()), k])
                base = seeds[k % len(seeds)]
                data = base if k % 10 == 0 else mutate(target, base, rng)
                outcome, seconds, detail = run_case(target, data, case_dir, cap)
                if k % 10 == 0 and outcome != "accepted":
                    outcome = f"seed-{outcome.split(':')[0]}"  # a valid input not accepted
                example = {"case": k, "detail": detail, "bytes": len(data)}
                if keep_bugs is not None and not outcome.startswith(("accepted", "refused")):
                    keep_bugs.mkdir(parents=True, exist_ok=True)
                    keep = keep_bugs / f"{target.name}-{k}-{target.suffix}"
                    keep.write_bytes(data)
                    example["input"] = keep.name
                tally.add(target.name, outcome, seconds, example)
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    return tally


# --------------------------------------------------------------------------------------------
# the targets
# --------------------------------------------------------------------------------------------
@cache
def _fourroom():
    from snap_behav.catalog import load_venue

    return load_venue("fourroom")


def _check_layout(layout, path: Path) -> None:
    from snap_behav.layouts.model import door_wall_contacts

    assert not layout.walkable.is_empty and layout.walkable.area > 0, "empty walkable area"
    assert layout.walkable.is_valid, "invalid walkable polygon"
    x0, y0, x1, y1 = layout.bounds
    assert all(math.isfinite(v) for v in (x0, y0, x1, y1)), "non-finite bounds"
    free = layout.free_area
    for name, xy in layout.points.items():
        assert all(math.isfinite(v) for v in xy), f"point {name} not finite"
        from shapely.geometry import Point

        assert free.buffer(1e-6).covers(Point(xy)), f"point {name} off the free floor"
    entrances = set(layout.metadata.get("imdf_entrances", ()))
    singles = [d for d in layout.doors if d.name not in entrances
               and not any(o is not d and o.geometry.intersects(d.geometry)
                           for o in layout.doors)]
    for d in singles:
        assert door_wall_contacts(layout.walkable, d.geometry) >= 2, f"door {d.name} in open floor"


def _load_layout(path: Path):
    from snap_behav.catalog import load_layout_file

    return load_layout_file(path)


def _load_tasks(path: Path):
    from snap_behav.catalog import check_tasks_reachable
    from snap_behav.layouts.tasks import load_tasks

    layout = _fourroom().layout
    tasks = load_tasks(path, layout)
    check_tasks_reachable(layout, tasks, str(path))
    return tasks


def _check_tasks(tasks, path: Path) -> None:
    ids = [t.id for t in tasks]
    assert len(set(ids)) == len(ids), "duplicate task ids"
    for t in tasks:
        assert math.isfinite(t.goal_radius) and t.goal_radius > 0, f"{t.id} goal_radius"
        assert t.time_limit is None or (math.isfinite(t.time_limit) and t.time_limit > 0), \
            f"{t.id} time_limit"
        assert not set(t.doors_closed) & set(t.doors_opened), f"{t.id} door closed and opened"


def _load_mapping(path: Path):
    from snap_behav.humans.mapping import load_mapping

    return load_mapping(path)


def _import(path: Path):
    from snap_behav.humans.importer import import_logs

    return import_logs([path], _fourroom())


def _check_import(res, path: Path) -> None:
    rep = res.report
    files = rep["files"]
    assert len(files) == 1, "one file in, one file reported"
    f = files[0]
    assert f["rows_read"] == f["rows_kept"] + f["rows_quarantined"], "rows lost in accounting"
    assert len(res.quarantine) == f["rows_quarantined"], "quarantine rows miscounted"
    assert len(res.samples) <= f["rows_kept"], "more samples than kept rows"
    for c in ("t", "x", "y"):
        v = res.samples[c].to_numpy(dtype=float)
        assert np.isfinite(v).all(), f"non-finite {c} accepted"


@cache
def _unity_log_bytes() -> bytes:
    """A fixed Unity-style log (ms, cm, ground x-z) for the mapping-import target."""
    import pandas as pd

    w = _walks()
    df = {"time_ms": (w["t"] * 1000).round(3), "participant": w["subject"], "task": w["task"],
          "trial": w["trial"], "pos_x": (w["x"] * 100).round(3), "pos_y": 170.0,
          "pos_z": (w["y"] * 100).round(3), "rot_y": 90.0}
    return pd.DataFrame(df).to_csv(index=False).encode()


def _import_mapped(path: Path):
    from snap_behav.humans.importer import import_logs

    log = path.with_name("unity_log.csv")  # beside the mutated mapping, never mutated
    if not log.exists():
        log.write_bytes(_unity_log_bytes())
    return import_logs([log], _fourroom(), mapping=path)


class CliRefusal(SnapBehavError):
    """The CLI refused an input: exit 1 and one ``error: ...`` line on stderr."""


_CLI_RUNS = iter(range(10**9))


def _cli_import(path: Path):
    """``snap-behav import LOG --layout fourroom --out ...`` in-process, through ``main(argv)``:
    exit 0 is an acceptance, exit 1 with one ``error:`` line a refusal; anything else (exit 2,
    the internal-error handler; several lines; an escaping exception) is a bug."""
    import contextlib

    from snap_behav.cli import main

    out = path.with_name(f"out{next(_CLI_RUNS)}.parquet")
    err, std = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(std):
        rc = main(["import", str(path), "--layout", "fourroom", "--out", str(out)])
    text = err.getvalue().strip()
    if rc == 1 and len(text.splitlines()) == 1 and text.startswith("error: "):
        raise CliRefusal(text[len("error: "):])
    assert rc == 0, f"exit {rc}: {text[:300]}"
    assert out.exists(), "exit 0 without the table"
    return rc


def _read_table(path: Path):
    from snap_behav.io.tables import read_trajectories

    return read_trajectories(path)


def _check_table(res, path: Path) -> None:
    samples = res[0]
    for c in ("t", "x", "y"):
        v = samples[c].to_numpy(dtype=float)
        assert np.isfinite(v).all(), f"non-finite {c} accepted"


def _load_sweep(path: Path):
    from snap_behav.study.sweep import load_sweep

    return load_sweep(path)


def _has_sweep() -> bool:
    try:
        import snap_behav.study.sweep  # noqa: F401
    except ImportError:
        return False
    return True


# --- seeds ------------------------------------------------------------------------------------
def _ascii_seeds() -> list[bytes]:
    return [(ROOT / "layouts" / n / "layout.txt").read_bytes() for n in ("fourroom", "deepmind")]


def _geojson_seeds() -> list[bytes]:
    from snap_behav.layouts.geojson import layout_to_geojson
    from tests.layouts.test_geojson_layout import two_rooms

    return [_dump_json(two_rooms()), _dump_json(layout_to_geojson(_fourroom().layout))]


def _imdf_seeds() -> list[bytes]:
    from tests.layouts.test_geojson_layout import imdf_sample

    return [_dump_json(imdf_sample())]


def _imdf_zip_seeds() -> list[bytes]:
    from tests.layouts.test_geojson_layout import imdf_sample

    by_type: dict[str, list] = {}
    for f in imdf_sample()["features"]:
        by_type.setdefault(f.get("feature_type", "snap"), []).append(f)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as z:
        for ft, feats in sorted(by_type.items()):
            z.writestr(f"venue/{ft}.geojson", json.dumps(
                {"type": "FeatureCollection", "features": feats}))
    return [buf.getvalue()]


def _mesh_seeds() -> list[bytes]:
    from tests.layouts.test_mesh_layout import room

    return [room().export(file_type="obj").encode()]


def _tasks_seeds() -> list[bytes]:
    return [(ROOT / "layouts" / "fourroom" / "tasks.yaml").read_bytes()]


def _mapping_seeds() -> list[bytes]:
    preset = ROOT / "snap_behav" / "humans" / "presets" / "unity.yaml"
    plain = (b"study: lab\nformat: csv\ncolumns: {t: time, subject: pid, task: task, trial: trial}"
             b"\nposition: {columns: {x: px, y: py}, unit: m}\ntime: {unit: s}\n"
             b"validation: {max_speed: 5.0, wall_tolerance: 0.5}\n")
    return [preset.read_bytes(), plain]


@cache
def _walks():
    from snap_behav.analysis.testing import noisy_walks

    df = noisy_walks(_fourroom(), 1, source="human", seed=1, dt=0.5)
    return df[["subject", "task", "trial", "t", "x", "y"]].copy()


def _csv_seeds() -> list[bytes]:
    return [_walks().to_csv(index=False).encode()]


def _tsv_seeds() -> list[bytes]:
    return [_walks().to_csv(index=False, sep="\t").encode()]


def _unity_mapping_seeds() -> list[bytes]:
    return [(ROOT / "snap_behav" / "humans" / "presets" / "unity.yaml").read_bytes()]


def _jsonl_seeds() -> list[bytes]:
    return [_walks().to_json(orient="records", lines=True).encode()]


def _parquet_log_seeds() -> list[bytes]:
    buf = io.BytesIO()
    _walks().to_parquet(buf, index=False)
    return [buf.getvalue()]


def _table_seeds() -> list[bytes]:
    import tempfile

    from snap_behav.analysis.testing import noisy_walks
    from snap_behav.io.tables import write_trajectories

    with tempfile.TemporaryDirectory() as d:
        p = write_trajectories(noisy_walks(_fourroom(), 1, seed=2, dt=0.5), Path(d) / "t.parquet")
        return [Path(p).read_bytes()]


def _sweep_seeds() -> list[bytes]:
    return [b"plans: [fourroom, deepmind]\nseeds: [0, 1]\nn: 4\nstudy: fuzz\n"
            b"agents:\n  full: {controller: shipped}\n"
            b"  novec: {vector_navigation: false, n_maps: 2}\n"]


def targets() -> list[Target]:
    """Every reader, in a fixed order (the order is part of each case's seed)."""
    out = [
        Target("ascii", "plan.txt", "text", _ascii_seeds, _load_layout, _check_layout),
        Target("geojson", "plan.geojson", "json", _geojson_seeds, _load_layout, _check_layout),
        Target("imdf", "venue.geojson", "json", _imdf_seeds, _load_layout, _check_layout),
        Target("imdf_zip", "venue.zip", "zip", _imdf_zip_seeds, _load_layout, _check_layout),
        Target("mesh_obj", "room.obj", "text", _mesh_seeds, _load_layout, _check_layout),
        Target("tasks", "tasks.yaml", "yaml", _tasks_seeds, _load_tasks, _check_tasks),
        Target("mapping", "mapping.yaml", "yaml", _mapping_seeds, _load_mapping),
        Target("log_csv", "log.csv", "csv", _csv_seeds, _import, _check_import),
        Target("log_tsv", "log.tsv", "tsv", _tsv_seeds, _import, _check_import),
        Target("cli_import", "log.csv", "csv", _csv_seeds, _cli_import),
        Target("mapped_log", "mapping.yaml", "yaml", _unity_mapping_seeds, _import_mapped,
               _check_import),
        Target("log_jsonl", "log.jsonl", "jsonl", _jsonl_seeds, _import, _check_import),
        Target("log_parquet", "log.parquet", "parquet", _parquet_log_seeds, _import,
               _check_import),
        Target("table", "trajectories.parquet", "parquet", _table_seeds, _read_table,
               _check_table),
    ]
    if _has_sweep():
        out.append(Target("sweep", "sweep.yaml", "yaml", _sweep_seeds, _load_sweep))
    return out
