"""Locate the files the package ships (layouts, schemas, report templates, MAGELLAN subset).

In a wheel they live in ``snap_behav/_data/``; in a source checkout (editable install) they are the
repository's top-level folders. Both are found through this one module.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

_IN_WHEEL = {
    "layouts": "layouts",
    "schemas": "schemas",
    "templates": "templates",
    "magellan": "magellan",
    "cohorts": "cohorts",
}
_IN_REPO = {
    "layouts": Path("layouts"),
    "schemas": Path("data") / "schemas",
    "templates": Path("reports") / "templates",
    "magellan": Path("data") / "magellan",
    "cohorts": Path("data") / "cohorts",
}


def resource_dir(kind: str) -> Path:
    """Return the folder of shipped resources of ``kind`` (layouts, schemas, templates, magellan).

    Raises
    ------
    FileNotFoundError
        If the installation lacks that folder.
    """
    if kind not in _IN_WHEEL:
        raise KeyError(f"unknown resource kind {kind!r}; expected one of {sorted(_IN_WHEEL)}")
    packaged = Path(str(resources.files("snap_behav"))) / "_data" / _IN_WHEEL[kind]
    if packaged.is_dir():
        return packaged
    repo = Path(__file__).resolve().parents[1] / _IN_REPO[kind]
    if repo.is_dir():
        return repo
    raise FileNotFoundError(f"shipped resource folder '{kind}' not found (looked in {packaged})")
