"""Checkpoint and resume without pickle (issue 14: "runs checkpoint and resume, so a long run can
span several sittings").

Used by Algorithm 1 (:func:`~snap_behav.agent.incremental.incremental_learning`: every N
episodes) and by the HER / MAP-UGR baselines (:func:`~snap_behav.agent.her.train_her`,
:func:`~snap_behav.agent.mapugr.train_mapugr`: every N environment steps). Nothing here is a
pickle, and nothing is ever unpickled (stable-baselines3's own ``save`` / ``load`` use cloudpickle
and are not used):

- ``tensors.safetensors``: network parameters and optimiser tensors (flattened torch
  ``state_dict`` entries) and torch's RNG state, read with :func:`safetensors.torch.load_file`;
- ``arrays.npz``: buffers (replay buffers, the incremental ARR, transitions, the last
  observations) and numpy's legacy RNG keys, written member by member with a fixed timestamp
  (same state, same bytes) and read with ``allow_pickle=False``;
- ``state.json``: kind, format, the run's fingerprint (``run``: layout, seed, settings), the
  counters, the numpy ``Generator`` states (their ``bit_generator.state``), Python's RNG state,
  the optimisers' scalar settings, the log or curve so far, and the SHA-256 of the two files above.

A checkpoint is a folder ``<folder>/<name>/``; ``<folder>/checkpoint.json`` names the current one.
A save writes a hidden temporary folder, renames it into place and only then rewrites the pointer
(itself through a temporary file and a rename) and removes the older folder, so a save interrupted
at any point leaves the last good checkpoint in force. Reading checks kind, format, fingerprint and
hashes; a missing, corrupted or foreign checkpoint is a :class:`CheckpointError` naming the file
and the field.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from snap_behav.errors import ConfigError, InputError
from snap_behav.io.jsonable import jsonable
from snap_behav.io.safe import sha256_of

__all__ = ["CheckpointConfig", "CheckpointError", "Checkpoint", "write_checkpoint",
           "read_checkpoint", "has_checkpoint", "generator_state", "set_generator_state",
           "global_rng_state", "set_global_rng_state", "module_tensors", "load_module",
           "optimizer_state", "load_optimizer", "POINTER", "STATE", "TENSORS",
           "ARRAYS", "FORMAT"]

#: Format version of the checkpoint files.
FORMAT = 1
POINTER = "checkpoint.json"
STATE = "state.json"
TENSORS = "tensors.safetensors"
ARRAYS = "arrays.npz"


class CheckpointError(InputError):
    """A checkpoint that is missing, corrupted, of another kind or of another run."""


@dataclass(frozen=True)
class CheckpointConfig:
    """Where and how often a run saves its state.

    Attributes
    ----------
    folder
        The checkpoint folder (inside the run folder).
    every
        Save after every ``every`` episodes (Algorithm 1) or environment steps (HER, MAP-UGR);
        the run's last episode / step is always saved too.
    resume
        Continue from the folder's current checkpoint (an error if there is none).
    """

    folder: str | Path
    every: int
    resume: bool = False

    def __post_init__(self) -> None:
        if int(self.every) < 1:
            raise ConfigError(f"checkpoint every must be at least 1, got {self.every}",
                              field="every")


# --------------------------------------------------------------------------- RNG states
def generator_state(gen: np.random.Generator) -> dict[str, Any]:
    """A numpy ``Generator``'s bit-generator state (JSON: its integers are Python ints).

    Parameters
    ----------
    gen
        The generator.

    Returns
    -------
    dict
        Its ``bit_generator.state``, JSON-able.

    Examples
    --------
    >>> import numpy as np
    >>> from snap_behav.agent.incremental_checkpoint import generator_state, set_generator_state
    >>> a = np.random.default_rng(3)
    >>> saved = generator_state(a)
    >>> x = a.random()
    >>> set_generator_state(a, saved, "memory", "rng")
    >>> a.random() == x
    True
    """
    return jsonable(gen.bit_generator.state, strict=True)


def set_generator_state(gen: np.random.Generator, state: Any, source: object,
                        field: str) -> None:
    """Restore a state from :func:`generator_state`.

    Parameters
    ----------
    gen
        The generator to set (same bit generator as the saved one).
    state
        The saved state.
    source, field
        Named by the error if the state does not fit.

    Raises
    ------
    CheckpointError
        A state of another bit generator or a malformed one.
    """
    try:
        if not isinstance(state, dict) or state.get("bit_generator") != type(
                gen.bit_generator).__name__:
            raise ValueError(f"expected a {type(gen.bit_generator).__name__} state")
        gen.bit_generator.state = state
    except (TypeError, ValueError, KeyError) as exc:
        raise CheckpointError(f"not a numpy generator state ({exc})", source=source,
                              field=field) from None


def global_rng_state() -> tuple[dict[str, Any], dict[str, Any], dict[str, np.ndarray]]:
    """Python's, numpy's legacy and torch's global RNG states as ``(json, tensors, arrays)``."""
    import torch

    version, internal, gauss = random.getstate()
    name, keys, pos, has_gauss, cached = np.random.get_state()  # noqa: NPY002 - saved only
    js = {"python": {"version": version, "internal": list(internal), "gauss_next": gauss},
          "numpy": {"name": name, "pos": int(pos), "has_gauss": int(has_gauss),
                    "cached_gaussian": float(cached)}}
    return js, {"rng.torch": torch.get_rng_state().clone()}, {"rng.numpy_keys": keys}


def set_global_rng_state(js: Any, tensors: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
                         ck: Checkpoint) -> None:
    """Restore the states of :func:`global_rng_state` from a read checkpoint.

    Parameters
    ----------
    js, tensors, arrays
        The checkpoint's JSON entry and its tensors and arrays (as saved by
        :func:`global_rng_state`).
    ck
        The checkpoint (named in errors).
    """
    import torch

    try:
        py, npy = js["python"], js["numpy"]
        random.setstate((int(py["version"]), tuple(int(v) for v in py["internal"]),
                         py["gauss_next"]))
    except (TypeError, ValueError, KeyError) as exc:
        raise CheckpointError(f"not a Python RNG state ({exc})", source=ck.state_path,
                              field="rng.python") from None
    keys = ck.array("rng.numpy_keys", shape=(624,))
    try:
        np.random.set_state((str(npy["name"]), keys.astype(np.uint32), int(npy["pos"]),  # noqa: NPY002
                             int(npy["has_gauss"]), float(npy["cached_gaussian"])))
    except (TypeError, ValueError, KeyError) as exc:
        raise CheckpointError(f"not a numpy RNG state ({exc})", source=ck.state_path,
                              field="rng.numpy") from None
    t = ck.tensor("rng.torch")
    try:
        torch.set_rng_state(t)
    except (TypeError, RuntimeError) as exc:
        raise CheckpointError(f"not a torch RNG state ({exc})", source=ck.tensors_path,
                              field="rng.torch") from None


# --------------------------------------------------------------------------- torch state
def module_tensors(prefix: str, module: Any) -> dict[str, Any]:
    """A torch module's ``state_dict`` as ``{prefix.name: tensor}`` (detached copies).

    Parameters
    ----------
    prefix
        The name prefix (``"policy"``, ...).
    module
        A ``torch.nn.Module``.

    Returns
    -------
    dict
        The tensors by prefixed name.
    """
    return {f"{prefix}.{k}": v.detach().clone().contiguous()
            for k, v in module.state_dict().items()}


def load_module(module: Any, prefix: str, ck: Checkpoint) -> None:
    """Load ``prefix.*`` tensors of a checkpoint into ``module`` (strict: every parameter, same
    shapes).

    Parameters
    ----------
    module
        The ``torch.nn.Module`` to fill.
    prefix
        The prefix its tensors were saved under (:func:`module_tensors`).
    ck
        The read checkpoint.

    Raises
    ------
    CheckpointError
        A missing, extra or differently shaped tensor, naming it.
    """
    sd = {k[len(prefix) + 1:]: v for k, v in ck.tensors.items() if k.startswith(prefix + ".")}
    if not sd:
        raise CheckpointError(f"no tensors {prefix}.* (expected the network's parameters)",
                              source=ck.tensors_path, field=prefix)
    try:
        module.load_state_dict(sd, strict=True)
    except (RuntimeError, KeyError, ValueError) as exc:
        raise CheckpointError(f"tensors {prefix}.* do not fit this network ({exc})",
                              source=ck.tensors_path, field=prefix) from None


def optimizer_state(prefix: str, optimizer: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """An optimiser's ``state_dict`` split into JSON (param groups, scalar state) and tensors
    (``prefix.state.<param>.<key>``).

    Parameters
    ----------
    prefix
        The name prefix of its tensors.
    optimizer
        A ``torch.optim.Optimizer``.

    Returns
    -------
    json, tensors
        The JSON-able part and the tensors.
    """
    import torch

    sd = optimizer.state_dict()
    tensors: dict[str, Any] = {}
    scalars: dict[str, dict[str, Any]] = {}
    keys: dict[str, list[str]] = {}
    for pid, st in sd["state"].items():
        keys[str(pid)] = sorted(st)
        for k, v in st.items():
            if isinstance(v, torch.Tensor):
                tensors[f"{prefix}.state.{pid}.{k}"] = v.detach().clone().contiguous()
            else:
                scalars.setdefault(str(pid), {})[k] = v
    js = {"param_groups": jsonable(sd["param_groups"], strict=True), "keys": keys,
          "scalars": jsonable(scalars, strict=True)}
    return js, tensors


def load_optimizer(optimizer: Any, prefix: str, js: Any, ck: Checkpoint) -> None:
    """Restore an optimiser saved by :func:`optimizer_state`.

    Parameters
    ----------
    optimizer
        The optimiser to fill (same parameters as the saved one).
    prefix
        The prefix of its tensors.
    js
        The JSON part.
    ck
        The read checkpoint (its tensors).
    """
    try:
        groups = []
        for g in js["param_groups"]:
            g = dict(g)
            for k, v in g.items():  # tuples (betas) come back as lists
                if k != "params" and isinstance(v, list):
                    g[k] = tuple(v)
            groups.append(g)
        state = {}
        for pid, names in js["keys"].items():
            st = {}
            for k in names:
                name = f"{prefix}.state.{pid}.{k}"
                st[k] = (ck.tensors[name] if name in ck.tensors
                         else js["scalars"][pid][k])
            state[int(pid)] = st
        optimizer.load_state_dict({"state": state, "param_groups": groups})
    except (TypeError, ValueError, KeyError, RuntimeError) as exc:
        raise CheckpointError(f"optimiser state {prefix} does not fit this optimiser ({exc})",
                              source=ck.state_path, field=prefix) from None


# --------------------------------------------------------------------------- files
def _write_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """An ``.npz`` (deflated) with fixed member timestamps: same arrays, same bytes."""
    import io
    import zipfile

    with zipfile.ZipFile(path, "w") as zf:
        for name in sorted(arrays):
            a = np.asarray(arrays[name])
            if a.dtype == object:
                raise TypeError(f"array {name!r} has dtype object (it would need pickle)")
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(a), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buf.getvalue())


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _safe_name(name: str) -> bool:
    return bool(name) and name not in (".", "..") and "/" not in name and "\\" not in name \
        and not name.startswith(".")


def write_checkpoint(folder: str | Path, name: str, kind: str, run: Mapping[str, Any],
                     state: Mapping[str, Any], tensors: Mapping[str, Any],
                     arrays: Mapping[str, np.ndarray]) -> Path:
    """Write one checkpoint atomically and make it the current one.

    Parameters
    ----------
    folder
        The checkpoint folder.
    name
        The checkpoint's folder name (e.g. ``episode-000012``).
    kind
        What wrote it (``algorithm1``, ``her``, ``mapugr``): a reader of another kind refuses it.
    run
        The run's fingerprint; :func:`read_checkpoint` compares it field by field.
    state
        JSON-able counters, RNG states, logs.
    tensors
        ``{name: torch.Tensor}`` (safetensors).
    arrays
        ``{name: np.ndarray}`` (no object arrays).

    Returns
    -------
    Path
        The checkpoint's folder.
    """
    from safetensors.torch import save_file

    from snap_behav.io.safe import atomic_path

    if not _safe_name(name):
        raise ValueError(f"write_checkpoint: bad checkpoint name {name!r}")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    current = _current_name(folder)
    final = folder / name
    if final.exists() and name == current:  # never remove the checkpoint in force
        name = f"{name}-b" if not (folder / f"{name}-b").exists() else f"{name}-c"
        final = folder / name
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", suffix=".tmp", dir=folder))
    try:
        save_file(dict(tensors), str(tmp / TENSORS))
        _write_npz(tmp / ARRAYS, arrays)
        doc = {"kind": kind, "format": FORMAT, "name": name,
               "run": jsonable(dict(run), strict=True),
               "files": {TENSORS: sha256_of(tmp / TENSORS), ARRAYS: sha256_of(tmp / ARRAYS)},
               **jsonable(dict(state), strict=True)}
        (tmp / STATE).write_text(json.dumps(doc, indent=1, sort_keys=True))
        mask = _umask()  # mkdtemp makes 0700 (and safetensors may write 0600): normal modes
        for f in (TENSORS, ARRAYS, STATE):
            _fsync(tmp / f)
            os.chmod(tmp / f, 0o666 & ~mask)
        os.chmod(tmp, 0o777 & ~mask)
        if final.exists():
            shutil.rmtree(final)
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    with atomic_path(folder / POINTER) as p:
        p.write_text(json.dumps({"kind": kind, "format": FORMAT, "current": name}, indent=1))
        _fsync(p)
    for old in folder.iterdir():  # the previous checkpoint, and leftovers of interrupted saves
        if old.is_dir() and old.name != name and (
                (old / STATE).is_file() or (old.name.startswith(".") and old.name.endswith(
                    ".tmp"))):
            shutil.rmtree(old, ignore_errors=True)
    return final


def _current_name(folder: Path) -> str | None:
    try:
        return str(json.loads((folder / POINTER).read_text()).get("current"))
    except (OSError, ValueError, AttributeError):
        return None


def has_checkpoint(folder: str | Path) -> bool:
    """Whether ``folder`` has a checkpoint pointer.

    Parameters
    ----------
    folder
        A checkpoint folder.

    Returns
    -------
    bool
        True when its pointer file exists.

    Examples
    --------
    >>> from snap_behav.agent.incremental_checkpoint import has_checkpoint
    >>> has_checkpoint("no/such/folder")
    False
    """
    return (Path(folder) / POINTER).is_file()


@dataclass(frozen=True, eq=False)
class Checkpoint:
    """A checkpoint read by :func:`read_checkpoint` (its files' contents and paths)."""

    path: Path
    state: dict[str, Any]
    tensors: dict[str, Any]
    arrays: dict[str, np.ndarray]

    @property
    def state_path(self) -> Path:
        """The checkpoint's JSON state file."""
        return self.path / STATE

    @property
    def tensors_path(self) -> Path:
        """The checkpoint's safetensors file."""
        return self.path / TENSORS

    @property
    def arrays_path(self) -> Path:
        """The checkpoint's ``.npz`` arrays file."""
        return self.path / ARRAYS

    def get(self, key: str | tuple[str, ...], kind: type | tuple[type, ...] | None = None
            ) -> Any:
        """A field of ``state.json`` (dotted: ``counters.episode``, or a tuple of its parts);
        missing or of the wrong type: :class:`CheckpointError` naming the file and field."""
        parts = key if isinstance(key, tuple) else tuple(key.split("."))
        key = ".".join(parts)
        v: Any = self.state
        for part in parts:
            if not isinstance(v, dict) or part not in v:
                raise CheckpointError("field missing", source=self.state_path, field=key)
            v = v[part]
        if kind is not None and (not isinstance(v, kind) or isinstance(v, bool) and kind is int):
            want = kind.__name__ if isinstance(kind, type) else "/".join(k.__name__ for k in kind)
            raise CheckpointError(f"expected {want}, got {type(v).__name__}",
                                  source=self.state_path, field=key)
        return v

    def array(self, name: str, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
        """An array of ``arrays.npz``; missing or of another shape (``None``: any length)."""
        if name not in self.arrays:
            raise CheckpointError("array missing", source=self.arrays_path, field=name)
        a = self.arrays[name]
        if shape is not None and (a.ndim != len(shape) or any(
                s is not None and s != n for s, n in zip(shape, a.shape, strict=True))):
            raise CheckpointError(f"expected shape {shape}, got {a.shape}",
                                  source=self.arrays_path, field=name)
        return a

    def tensor(self, name: str) -> Any:
        """A tensor of ``tensors.safetensors``."""
        if name not in self.tensors:
            raise CheckpointError("tensor missing", source=self.tensors_path, field=name)
        return self.tensors[name]


def read_checkpoint(folder: str | Path, kind: str, run: Mapping[str, Any]) -> Checkpoint:
    """Read and check the current checkpoint of ``folder``.

    Parameters
    ----------
    folder
        The checkpoint folder.
    kind
        The kind expected (see :func:`write_checkpoint`).
    run
        The resuming run's fingerprint: every field must equal the checkpoint's.

    Raises
    ------
    CheckpointError
        No checkpoint; a pointer, ``state.json`` or file that does not parse; another kind or
        format; a fingerprint field that differs (a foreign checkpoint: the message gives both
        values); a file whose SHA-256 differs from the recorded one (corrupted).
    """
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    folder = Path(folder)
    pointer = folder / POINTER
    if not pointer.is_file():
        raise CheckpointError(f"no checkpoint to resume from (expected {POINTER}, written by a "
                              "run with checkpoints)", source=pointer, field="current")
    try:
        ptr = json.loads(pointer.read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"not readable JSON ({exc})", source=pointer,
                              field="current") from None
    if not isinstance(ptr, dict):
        raise CheckpointError("expected a JSON object", source=pointer, field="current")
    if ptr.get("kind") != kind:
        raise CheckpointError(f"a checkpoint of kind {ptr.get('kind')!r}, this run expects "
                              f"{kind!r}", source=pointer, field="kind")
    name = ptr.get("current")
    if not isinstance(name, str) or not _safe_name(name) or not (folder / name).is_dir():
        raise CheckpointError(f"names no checkpoint folder here ({name!r})", source=pointer,
                              field="current")
    path = folder / name
    sp = path / STATE
    try:
        state = json.loads(sp.read_text())
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"not readable JSON ({exc})", source=sp, field="state") from None
    if not isinstance(state, dict):
        raise CheckpointError("expected a JSON object", source=sp, field="state")
    if state.get("kind") != kind:
        raise CheckpointError(f"a checkpoint of kind {state.get('kind')!r}, this run expects "
                              f"{kind!r}", source=sp, field="kind")
    if state.get("format") != FORMAT:
        raise CheckpointError(f"format {state.get('format')!r}, this version reads {FORMAT}",
                              source=sp, field="format")
    theirs = state.get("run")
    if not isinstance(theirs, dict):
        raise CheckpointError("expected the run's fingerprint (an object)", source=sp,
                              field="run")
    for key, want in jsonable(dict(run), strict=True).items():
        if theirs.get(key) != want:
            raise CheckpointError(
                f"this checkpoint is of another run: {theirs.get(key)!r}, this run has "
                f"{want!r} (resume with the first sitting's settings, or use another folder)",
                source=sp, field=f"run.{key}")
    files = state.get("files")
    for f in (TENSORS, ARRAYS):
        fp = path / f
        if not fp.is_file():
            raise CheckpointError("file missing", source=fp, field=f)
        want = files.get(f) if isinstance(files, dict) else None
        if sha256_of(fp) != want:
            raise CheckpointError(f"corrupted: its SHA-256 differs from {sp}'s field "
                                  f"'files.{f}'", source=fp, field=f)
    try:
        tensors = load_file(str(path / TENSORS))
    except (SafetensorError, OSError, ValueError) as exc:
        raise CheckpointError(f"not a safetensors file ({exc})", source=path / TENSORS,
                              field=TENSORS) from None
    try:
        with np.load(path / ARRAYS, allow_pickle=False) as z:
            arrays = {n: z[n] for n in z.files}
    except (OSError, ValueError, KeyError) as exc:
        raise CheckpointError(f"not a numeric .npz ({exc})", source=path / ARRAYS,
                              field=ARRAYS) from None
    return Checkpoint(path, state, tensors, arrays)
