"""Values made JSON-safe: the one sanitiser of the package's JSON files (manifests, headers).

:func:`json_default` is the ``default=`` hook of :func:`json.dumps` (called only for what JSON
cannot write itself); :func:`jsonable` converts a whole value ahead of time, for a caller that
stores or compares the converted value rather than writing it at once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["json_default", "jsonable"]


def json_default(value: Any, *, strict: bool = False) -> Any:
    """One value JSON cannot write, as something it can.

    numpy arrays become lists, mappings that are not dicts (e.g. a layout's read-only
    metadata) dicts, numpy scalars (anything with ``.item()``) Python numbers, tuples and sets
    lists, paths strings; anything else its ``str`` (or, with ``strict``, a ``TypeError``
    naming its type).

    Examples
    --------
    >>> import json
    >>> import numpy as np
    >>> json.dumps({"n": np.int64(3), "p": Path("a/b")}, default=json_default)
    '{"n": 3, "p": "a/b"}'
    """
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return dict(value)
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    if isinstance(value, tuple | set | frozenset):
        return list(value)
    if isinstance(value, Path):
        return str(value)
    if strict:
        raise TypeError(f"not JSON-serialisable: {type(value).__name__}")
    return str(value)


def jsonable(value: Any, *, strict: bool = False, finite: bool = False) -> Any:
    """``value`` as JSON types all the way down.

    Mappings become dicts with ``str`` keys, lists / tuples / sets lists; ``None``, ``bool``,
    ``int``, ``float`` and ``str`` stay as they are; everything else goes through
    :func:`json_default` (``strict`` as there). With ``finite``, ``nan`` / ``inf`` become the
    strings ``"nan"`` / ``"inf"`` (strict JSON has no non-finite numbers).

    Examples
    --------
    >>> import numpy as np
    >>> jsonable({1: (np.float64(0.5), float("inf"))}, finite=True)
    {'1': [0.5, 'inf']}
    """
    if isinstance(value, np.generic):  # numpy scalars (np.float64 is also a float)
        value = value.item()
    if isinstance(value, Mapping):
        return {str(k): jsonable(v, strict=strict, finite=finite) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [jsonable(v, strict=strict, finite=finite) for v in value]
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return str(value) if finite and not math.isfinite(value) else value
    return jsonable(json_default(value, strict=strict), strict=strict, finite=finite)
