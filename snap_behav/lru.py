"""A dictionary that keeps at most ``maxsize`` entries, dropping the least recently used.

The in-process caches of cognitive maps and worlds (:mod:`snap_behav.agent.simulate`) are
these, so a worker that runs units of many plans in turn (``sweep``, ``evaluate --engine
dask``) holds the maps of the last few plans, not of every plan it has seen.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Hashable, Iterator, MutableMapping
from typing import Any


class LRUDict(MutableMapping):
    """A mapping of at most ``maxsize`` entries; reading or writing an entry makes it the most
    recent, and adding one beyond ``maxsize`` drops the least recent.

    Parameters
    ----------
    maxsize
        Most entries kept (>= 1).
    """

    def __init__(self, maxsize: int) -> None:
        if int(maxsize) < 1:
            raise ValueError(f"maxsize must be >= 1, got {maxsize}")
        self.maxsize = int(maxsize)
        self._d: OrderedDict[Hashable, Any] = OrderedDict()

    def __getitem__(self, key: Hashable) -> Any:
        value = self._d[key]
        self._d.move_to_end(key)
        return value

    def __setitem__(self, key: Hashable, value: Any) -> None:
        self._d[key] = value
        self._d.move_to_end(key)
        while len(self._d) > self.maxsize:
            self._d.popitem(last=False)

    def __delitem__(self, key: Hashable) -> None:
        del self._d[key]

    def __contains__(self, key: object) -> bool:
        return key in self._d

    def __iter__(self) -> Iterator[Hashable]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __repr__(self) -> str:
        return f"LRUDict(maxsize={self.maxsize}, {len(self)} entries)"
