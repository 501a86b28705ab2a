"""A disk cache of derived arrays (cognitive maps, layout tables), safe formats only (issue 13.6).

A user's new plan should cost its set-up once: what is expensive and depends only on the plan's
geometry and the configuration is written here and read back by later runs.

- **Format**: one ``.npz`` per entry, read with ``allow_pickle=False`` (arrays of numbers, bools
  and fixed-width strings only; no object arrays, nothing executable). Its metadata is JSON,
  stored in the same file as a ``uint8`` array, so one atomic rename publishes both.
- **Key**: :func:`content_key`: the SHA-256 of the entry's kind, the content of its inputs
  (arrays by dtype, shape and bytes; everything else as canonical JSON), the package version and
  :data:`FORMAT`. A changed plan, setting or release gives a new key; nothing is invalidated in
  place.
- **Place**: ``$SNAP_BEHAV_CACHE`` (``off``, ``0`` or an empty value: no cache), else
  ``~/.cache/snap-behav``; one folder per kind.
- **Writes** go to a temporary file in the same folder, then :func:`os.replace` (atomic on POSIX
  and Windows): a reader never sees half an entry, two writers of one key leave one whole file.
- **Damage**: an entry that cannot be read (truncated, not a zip, pickled objects, a key or
  version that does not match, missing arrays) is logged as a warning, removed and rebuilt by the
  caller; it never stops a run. A folder that cannot be written is a warning too.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["ENV", "FORMAT", "cache_dir", "content_key", "load", "load_mask", "save",
           "save_mask", "source_key"]

log = logging.getLogger(__name__)

#: Environment variable naming the cache folder (``off``, ``0`` or empty: no cache).
ENV = "SNAP_BEHAV_CACHE"
#: Layout of the entries; bump when what an entry holds changes meaning.
FORMAT = 1
_OFF = ("", "0", "off", "none", "false")
_META = "__meta__"


def cache_dir(kind: str | None = None) -> Path | None:
    """The cache folder (for one ``kind`` of entry), or None when caching is switched off."""
    env = os.environ.get(ENV)
    if env is not None and env.strip().lower() in _OFF:
        return None
    root = Path(env).expanduser() if env is not None else Path.home() / ".cache" / "snap-behav"
    return root / kind if kind else root


def _version() -> str:
    from snap_behav import __version__

    return __version__


def _feed(h: Any, value: Any) -> None:
    """Hash ``value`` unambiguously (type tags and lengths before contents)."""
    if isinstance(value, np.ndarray):
        arr = np.ascontiguousarray(value)
        h.update(f"nd:{arr.dtype.str}:{arr.shape};".encode())
        h.update(arr.tobytes())
    elif isinstance(value, Mapping):
        h.update(f"map:{len(value)};".encode())
        for k in sorted(value, key=str):
            _feed(h, str(k))
            _feed(h, value[k])
    elif isinstance(value, (list, tuple)):
        h.update(f"seq:{len(value)};".encode())
        for v in value:
            _feed(h, v)
    else:
        text = json.dumps(value, sort_keys=True, allow_nan=True, default=repr)
        h.update(f"js:{len(text)}:{text};".encode())


@functools.cache
def _sklearn_version() -> str:
    """scikit-learn's version from its installed metadata (the same string as
    ``sklearn.__version__``) without importing it: a run whose maps come from the disk cache
    never clusters, and the import costs a new process ~1.5 CPU-s (issue 18)."""
    from importlib import metadata

    try:
        return metadata.version("scikit-learn")
    except metadata.PackageNotFoundError:  # not installed as a distribution: ask the module
        import sklearn

        return str(sklearn.__version__)


@functools.cache
def source_key(*modules: str) -> str:
    """SHA-256 of the source of ``modules`` (paths inside the package, e.g.
    ``"spatial/paths.py"``), for a key that must change whenever the code that made an entry
    changes (the package version alone does not change between commits)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for name in modules:
        h.update(name.encode() + b"\0" + (root / name).read_bytes())
    return h.hexdigest()


def content_key(kind: str, *parts: Any) -> str:
    """SHA-256 (hex) of ``kind``, ``parts``, the package version and :data:`FORMAT`.

    ``parts`` may hold arrays (hashed by dtype, shape and bytes), mappings, sequences and JSON
    scalars (floats by their shortest round-trip repr, so 0.1 and 0.1000000001 differ).
    """
    import scipy

    h = hashlib.sha256()
    _feed(h, ["snap-behav-cache", FORMAT, kind, _version(), np.__version__, scipy.__version__,
              _sklearn_version()])
    _feed(h, list(parts))
    return h.hexdigest()


def _path(kind: str, key: str) -> Path | None:
    folder = cache_dir(kind)
    return None if folder is None else folder / f"{key}.npz"


def load(kind: str, key: str) -> tuple[dict[str, np.ndarray], dict[str, Any]] | None:
    """The arrays and metadata stored under ``key``, or None (absent, off, or damaged).

    A damaged entry is removed with a logged warning, so the caller rebuilds it.
    """
    path = _path(kind, key)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
        meta = json.loads(arrays.pop(_META).tobytes().decode("utf-8"))
        if meta.get("key") != key or meta.get("format") != FORMAT or meta.get("kind") != kind:
            raise ValueError("its key, kind or format does not match its name")
    except Exception as exc:  # noqa: BLE001 - any damage: rebuild, never crash
        log.warning("cache: ignoring damaged entry %s (%s: %s); it will be rebuilt", path,
                    type(exc).__name__, exc)
        try:
            path.unlink()
        except OSError:
            pass
        return None
    return arrays, meta.get("info", {})


def save(kind: str, key: str, arrays: Mapping[str, np.ndarray],
         info: Mapping[str, Any] | None = None, *, compress: bool = False) -> Path | None:
    """Store ``arrays`` (and JSON ``info``) under ``key`` atomically; the path, or None.

    Object arrays are refused (they would need pickle). A folder that cannot be written is
    logged and skipped. ``compress``: deflate the arrays (``np.savez_compressed``; lossless,
    read back by :func:`load` the same way).
    """
    path = _path(kind, key)
    if path is None:
        return None
    out = {}
    for name, a in arrays.items():
        a = np.asarray(a)
        if a.dtype.hasobject:
            raise TypeError(f"cache.save: array {name!r} holds Python objects (needs pickle)")
        out[name] = a
    meta = {"key": key, "kind": kind, "format": FORMAT, "version": _version(),
            "info": dict(info or {})}
    out[_META] = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key[:16]}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            (np.savez_compressed if compress else np.savez)(fh, **out)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        log.warning("cache: could not write %s (%s); continuing without it", path, exc)
        return None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return path


def load_mask(kind: str, key: str, shape: tuple[int, int]) -> np.ndarray | None:
    """A boolean ``shape`` array stored by :func:`save_mask` under ``key``, or None (absent,
    off, damaged, or of another size: logged, and the caller rebuilds it)."""
    hit = load(kind, key)
    if hit is None:
        return None
    bits = hit[0].get("free")
    n = int(shape[0]) * int(shape[1])
    if bits is None or bits.dtype != np.uint8 or bits.size != -(-n // 8):
        log.warning("cache: %s entry %s does not fit its plan (%s); rebuilding", kind, key[:12],
                    "x".join(str(int(v)) for v in shape))
        return None
    return np.unpackbits(bits, count=n).astype(bool).reshape(shape)


def save_mask(kind: str, key: str, mask: np.ndarray,
              info: Mapping[str, Any] | None = None) -> Path | None:
    """Store the boolean array ``mask`` under ``key`` as packed bits (deflated), with its shape
    and ``info``; read back by :func:`load_mask`."""
    mask = np.asarray(mask, dtype=bool)
    return save(kind, key, {"free": np.packbits(mask, axis=None)},
                {"shape": [int(v) for v in mask.shape], **dict(info or {})}, compress=True)
