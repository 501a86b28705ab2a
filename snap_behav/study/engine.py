"""Run work units on this process (``--engine local``) or on a Dask cluster (``--engine dask``).

One function (the per-trial metric kernel, one task's batched rollout, ...) is mapped over a
list of **work units**; both engines call the same function with the same arguments, and the
results are read back in the units' order, whatever order they finished in, so the outputs are
byte-identical between engines for the same inputs and seed (on one CPU type).

Checkpoints: every finished unit is written at once into ``OUT.partial/`` (one Parquet file per
table it returned, then a ``.done`` marker); ``--resume`` skips the units found there. ``OUT``
itself is written only when every unit is done, then ``OUT.partial/`` is removed. A unit that
fails is retried (``retries``, default once: by Dask on any worker, here in-process), then
reported with its label (plan / task / seed) after the other units have finished, and the
finished ones stay in ``OUT.partial/`` for ``--resume``.

Dask is imported only when the dask engine runs: ``--engine local`` never needs it.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import logging
import os
import shutil
import sys
import tempfile
from collections import Counter
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from snap_behav.errors import SnapBehavError, UsageError

__all__ = ["ENGINES", "EngineConfig", "Unit", "UnitFailed", "PartialStore", "partial_path",
           "run_units", "engine_session"]

log = logging.getLogger(__name__)

ENGINES = ("local", "dask")
_STORE_FORMAT = "snap-behav partial v1"


class UnitFailed(SnapBehavError):
    """Work units failed after their retries (the finished ones are kept for ``--resume``)."""


@dataclass(frozen=True)
class EngineConfig:
    """How to run work units.

    Attributes
    ----------
    engine
        ``local`` (this process, the default) or ``dask`` (dask.distributed).
    scheduler
        Address of a running Dask scheduler (``tcp://host:8786``); None starts a
        ``LocalCluster`` on this machine with ``workers`` processes.
    workers
        Worker processes of the LocalCluster (one thread each).
    retries
        Extra tries of a failed unit before it is reported.
    progress
        Progress bar (local and dask) and the dashboard link (dask).
    resume
        Continue from ``OUT.partial/`` (finished units are not run again).
    """

    engine: str = "local"
    scheduler: str | None = None
    workers: int = 2
    retries: int = 1
    progress: bool = True
    resume: bool = False

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise UsageError(f"--engine: expected local or dask, got {self.engine!r}")
        if self.scheduler is not None and self.engine != "dask":
            raise UsageError("--scheduler: only with --engine dask")
        if self.workers < 1:
            raise UsageError(f"--workers: expected at least 1, got {self.workers}")
        if self.retries < 0:
            raise UsageError(f"retries: expected >= 0, got {self.retries}")


@dataclass(frozen=True)
class Unit:
    """One work unit.

    Attributes
    ----------
    key
        Stable id (a file name: letters, digits, ``._-``), the same in every run of the same
        inputs, so ``--resume`` recognises finished units.
    label
        What a failure report names (``plan deepmind task T3 seed 0``).
    payload
        The unit's argument (a file to read, a task to run).
    """

    key: str
    label: str
    payload: Any = None


def partial_path(out: str | Path) -> Path:
    """``OUT.partial`` beside ``OUT``."""
    out = Path(out)
    return out.with_name(out.name + ".partial")


def _dumps(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, default=str)


class PartialStore:
    """The finished units of one run, in ``OUT.partial/``.

    ``run.json`` holds the run's fingerprint (command, inputs, settings); ``--resume`` refuses a
    folder written by a different run. Each unit's tables are ``units/<key>.<name>.parquet``,
    followed by ``units/<key>.done`` (written last: a unit without it is run again).

    Parameters
    ----------
    out
        The run's final output (file or folder).
    fingerprint
        JSON-able description of the run.
    resume
        Continue an existing ``OUT.partial`` (else one is refused, never overwritten).
    """

    def __init__(self, out: str | Path, fingerprint: dict[str, Any], resume: bool = False
                 ) -> None:
        self.out = Path(out)
        self.path = partial_path(out)
        self.units = self.path / "units"
        self.fingerprint = json.loads(_dumps(fingerprint))
        run = self.path / "run.json"
        if self.path.exists() or self.path.is_symlink():
            if not self.path.is_dir() or self.path.is_symlink():
                raise UsageError(f"{self.path}: in the way of this run's checkpoints (not a "
                                 "folder); move it away")
            if not resume:
                raise UsageError(f"{self.path} holds the finished units of an interrupted run; "
                                 "pass --resume to continue it, or delete the folder to start "
                                 "again")
            try:
                doc = json.loads(run.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                raise UsageError(f"{self.path}: not a snap-behav checkpoint folder (no readable "
                                 "run.json); delete it to start again") from None
            if not isinstance(doc, dict) or doc.get("format") != _STORE_FORMAT:
                raise UsageError(f"{run}: not a snap-behav checkpoint; delete {self.path}")
            old = doc.get("run", {})
            if old != self.fingerprint:
                diff = sorted(k for k in set(old) | set(self.fingerprint)
                              if old.get(k) != self.fingerprint.get(k))
                raise UsageError(f"--resume: {self.path} is from a different run ({diff[0]!r} "
                                 f"was {old.get(diff[0])!r}, now {self.fingerprint.get(diff[0])!r}"
                                 "); give the same inputs and options, or delete the folder")
        else:
            self.units.mkdir(parents=True)
            tmp = run.with_suffix(".tmp")
            tmp.write_text(json.dumps({"format": _STORE_FORMAT, "run": self.fingerprint},
                                      indent=1, sort_keys=True) + "\n", encoding="utf-8")
            os.replace(tmp, run)
        self.units.mkdir(exist_ok=True)

    def done(self, key: str) -> bool:
        """True when unit ``key`` has finished (its ``.done`` marker exists)."""
        return (self.units / f"{key}.done").is_file()

    def save(self, key: str, tables: dict[str, pd.DataFrame | None]) -> None:
        """Write one unit's tables, then its ``.done`` marker (each through a renamed temp)."""
        names = {}
        for name, df in tables.items():
            names[name] = df is not None
            if df is None:
                continue
            path = self.units / f"{key}.{name}.parquet"
            fd, tmp = tempfile.mkstemp(dir=self.units, prefix=f".{key}.", suffix=".tmp")
            os.close(fd)
            try:
                pq.write_table(pa.Table.from_pandas(df, preserve_index=False), tmp)
                os.replace(tmp, path)
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        tmp = self.units / f".{key}.done.tmp"
        tmp.write_text(_dumps(names), encoding="utf-8")
        os.replace(tmp, self.units / f"{key}.done")

    def load(self, key: str) -> dict[str, pd.DataFrame | None]:
        """One finished unit's tables (None for a table it did not return)."""
        names = json.loads((self.units / f"{key}.done").read_text(encoding="utf-8"))
        return {n: (pq.read_table(self.units / f"{key}.{n}.parquet").to_pandas() if have
                    else None) for n, have in names.items()}

    def finished(self) -> int:
        """Number of finished units in the store."""
        return sum(1 for _ in self.units.glob("*.done"))

    def remove(self) -> None:
        """Delete ``OUT.partial`` (the run is complete)."""
        shutil.rmtree(self.path, ignore_errors=True)


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().name)
    except (ImportError, ValueError):
        return "local"


def _call(fn: Callable, payload: Any, *shared: Any) -> tuple[dict, str]:
    """What a worker runs: ``fn(*shared, payload)``, and the worker's name."""
    return fn(*shared, payload), _worker_name()


_CALLS = itertools.count()


def _identity(x: Any) -> Any:
    return x


@dataclass
class Session:
    """A started engine: :func:`run_units` runs on it (a Dask client, or nothing for local)."""

    config: EngineConfig
    client: Any = None
    cluster: Any = None
    ran: Counter = field(default_factory=Counter)
    dashboard: str | None = None

    @property
    def n_workers(self) -> int:
        """Number of Dask workers the client sees (1 when running locally, without a client)."""
        if self.client is None:
            return 1
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))


@contextlib.contextmanager
def engine_session(config: EngineConfig) -> Iterator[Session]:
    """Start the engine (a LocalCluster, or a client of ``config.scheduler``) and stop it after.

    Raises
    ------
    UsageError
        Dask is not installed, or the scheduler cannot be reached.
    """
    if config.engine == "local":
        yield Session(config)
        return
    try:
        import dask  # noqa: F401
        from distributed import Client, LocalCluster
    except ImportError:  # pragma: no cover - a dependency of snap-behav
        raise UsageError("--engine dask needs dask and distributed: pip install "
                         "'dask[distributed]'") from None
    cluster = None
    try:
        if config.scheduler:
            try:
                client = Client(config.scheduler, timeout="20s")
            except (OSError, TimeoutError) as exc:
                raise UsageError(f"--scheduler {config.scheduler}: cannot connect "
                                 f"({' '.join(str(exc).split())[:160]}); expected the address "
                                 "of a running Dask scheduler, e.g. tcp://host:8786") from None
        else:
            import dask

            # Dask starts worker processes with MALLOC_TRIM_THRESHOLD_=65536, which also turns
            # off glibc's adaptive mmap threshold: every array over 128 KiB is then mapped and
            # unmapped again, and the analysis kernel ran 2.6x slower in a worker (2.3 against
            # 0.8 CPU-s per 500,000-sample unit); the other variables are kept
            environ = {k: v for k, v in
                       dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
                       if k != "MALLOC_TRIM_THRESHOLD_"}
            with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
                cluster = LocalCluster(n_workers=config.workers, threads_per_worker=1,
                                       processes=True, dashboard_address=":0",
                                       silence_logs=logging.ERROR)
            client = Client(cluster)
        s = Session(config, client, cluster, dashboard=client.dashboard_link)
        if config.progress:
            where = config.scheduler or f"LocalCluster, {config.workers} workers"
            print(f"dask: {where}; dashboard {s.dashboard}", file=sys.stderr)
        yield s
    finally:
        with contextlib.suppress(Exception):
            client.close()
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close()


def _bar(total: int, initial: int, desc: str, on: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="unit", disable=None if on else True)


def run_units(session: Session, fn: Callable[..., dict[str, pd.DataFrame | None]],
              units: Sequence[Unit], store: PartialStore, *, shared: tuple = (),
              desc: str = "units") -> Counter:
    """Run ``fn(*shared, unit.payload)`` for every unit not yet in ``store``; save each result.

    ``fn`` must be a module-level function returning ``name -> DataFrame`` (or None); read the
    results back with :meth:`PartialStore.load` in the units' order.

    Returns
    -------
    Counter
        Units run per worker (``local`` for the local engine) in this call.

    Raises
    ------
    UnitFailed
        After every other unit finished: the units that failed ``1 + retries`` times, by label.
    """
    keys = [u.key for u in units]
    if len(set(keys)) != len(keys):
        raise ValueError("work unit keys must be unique")
    todo = [u for u in units if not store.done(u.key)]
    ran: Counter = Counter()
    failures: list[tuple[Unit, BaseException]] = []
    cfg = session.config
    bar = _bar(len(units), len(units) - len(todo), desc, cfg.progress)
    try:
        if session.client is None:
            for u in todo:
                for attempt in range(cfg.retries + 1):
                    try:
                        res = fn(*shared, u.payload)
                        break
                    except Exception as exc:  # noqa: BLE001 - reported with the unit's label
                        if attempt == cfg.retries:
                            failures.append((u, exc))
                        res = None
                if res is not None:
                    store.save(u.key, res)
                    ran["local"] += 1
                bar.update(1)
        elif todo:
            from distributed import as_completed

            client = session.client
            prefix = f"{desc.split()[0]}-{os.getpid()}-{next(_CALLS)}"
            # the shared objects as tasks, not scattered data: a worker lost with their only
            # copy gets them recomputed from the task (scattered data would be gone for good)
            shared_f = [client.submit(_identity, x, key=f"{prefix}-shared-{i}", pure=False)
                        for i, x in enumerate(shared)]
            by_key = {}
            futures = []
            for u in todo:
                f = client.submit(_call, fn, u.payload, *shared_f, key=f"{prefix}-{u.key}",
                                  retries=cfg.retries, pure=False)
                by_key[f.key] = u
                futures.append(f)
            for f in as_completed(futures):
                u = by_key[f.key]
                if f.status == "error":
                    failures.append((u, f.exception()))
                elif f.status == "cancelled":
                    failures.append((u, RuntimeError("cancelled by the scheduler")))
                else:
                    try:
                        res, worker = f.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. cancelled: the scheduler
                        failures.append((u, exc))  # connection dropped after it finished
                    else:
                        store.save(u.key, res)
                        ran[worker] += 1
                f.release()
                bar.update(1)
    finally:
        bar.close()
    session.ran.update(ran)
    if failures:
        u, exc = failures[0]
        more = f" (and {len(failures) - 1} more: " + ", ".join(
            x.label for x, _ in failures[1:4]) + (", ..." if len(failures) > 4 else "") + ")" \
            if len(failures) > 1 else ""
        raise UnitFailed(f"{len(failures)} work unit(s) failed after {cfg.retries + 1} tries: "
                         f"{u.label}: {type(exc).__name__}: {' '.join(str(exc).split())[:300]}"
                         f"{more}; the {store.finished()} finished units are kept in "
                         f"{store.path}: fix the cause and rerun with --resume")
    return ran


def unit_key(*parts: object) -> str:
    """A unit key from its parts (file-name safe, distinct for distinct parts)."""
    import hashlib

    from snap_behav.io.safe import safe_filename

    text = "\x00".join(map(str, parts))
    return safe_filename(*parts)[:60] + "-" + hashlib.sha256(text.encode()).hexdigest()[:10]
