"""The fixed train / dev / test suites of generated plans (``suites.yaml`` beside this file).

Protocol (issue 13): train on ``train``, tune on ``dev``, report on ``test``. The seed lists are
fixed in ``suites.yaml``; an entry is a plan kind, a seed and optionally ``rotation: random`` (an
angle drawn from the seed) or a number of degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from snap_behav.errors import LayoutError, UsageError
from snap_behav.layouts.generate import KINDS, spec_of

if TYPE_CHECKING:
    from snap_behav.catalog import Venue

SUITES_FILE = Path(__file__).with_name("suites.yaml")
SUITE_NAMES = ("train", "dev", "dev2", "dev3", "test")


@dataclass(frozen=True)
class SuiteEntry:
    """One plan of a suite.

    Parameters
    ----------
    kind
        Plan kind (one of :data:`snap_behav.layouts.generate.KINDS`).
    seed
        Generator seed.
    rotation
        None (axis-aligned), ``"random"`` (seed-drawn angle) or degrees.
    """

    kind: str
    seed: int
    rotation: float | str | None = None

    @property
    def spec(self) -> str:
        """The ``gen:KIND:SEED[:ROT]`` name that :func:`snap_behav.catalog.load_venue` takes."""
        return spec_of(self.kind, self.seed, self.rotation)


@lru_cache(maxsize=4)
def _read(path: str) -> dict[str, tuple[SuiteEntry, ...]]:
    src = Path(path)
    doc = yaml.safe_load(src.read_text())
    if not isinstance(doc, dict) or not isinstance(doc.get("suites"), dict):
        raise LayoutError("expected a mapping with a 'suites' mapping", source=src,
                          field="suites")
    out: dict[str, tuple[SuiteEntry, ...]] = {}
    for name, rows in doc["suites"].items():
        if not isinstance(rows, list):
            raise LayoutError("expected a list of {kind, seed[, rotation]}", source=src,
                              item=f"suite {name}")
        entries = []
        for i, row in enumerate(rows):
            item = f"suite {name} entry {i}"
            if not isinstance(row, dict) or set(row) - {"kind", "seed", "rotation"}:
                raise LayoutError("expected a mapping with keys kind, seed[, rotation]",
                                  source=src, item=item)
            if row.get("kind") not in KINDS:
                raise LayoutError(f"expected one of {KINDS}, got {row.get('kind')!r}",
                                  source=src, item=item, field="kind")
            if not isinstance(row.get("seed"), int) or row["seed"] < 0:
                raise LayoutError(f"expected a non-negative integer, got {row.get('seed')!r}",
                                  source=src, item=item, field="seed")
            rot = row.get("rotation")
            if rot is not None and rot != "random" and not isinstance(rot, int | float):
                raise LayoutError(f"expected 'random' or degrees, got {rot!r}", source=src,
                                  item=item, field="rotation")
            entries.append(SuiteEntry(row["kind"], row["seed"],
                                      float(rot) if isinstance(rot, int | float) else rot))
        out[str(name)] = tuple(entries)
    return out


def suite(name: str, path: str | Path | None = None) -> list[SuiteEntry]:
    """The entries of suite ``name`` (``train``, ``dev``, ``dev2``, ``dev3`` or ``test``), in
    file order."""
    suites = _read(str(path or SUITES_FILE))
    if name not in suites:
        raise UsageError(f"unknown suite {name!r}; expected one of {', '.join(suites)}")
    return list(suites[name])


def suite_venues(name: str, path: str | Path | None = None) -> list[Venue]:
    """The suite's plans as venues (generated, tasks checked as :func:`load_venue` does)."""
    from snap_behav.catalog import load_venue

    return [load_venue(e.spec) for e in suite(name, path)]


def write_suite(name: str, folder: str | Path, path: str | Path | None = None) -> list[Path]:
    """Write every plan of suite ``name`` into ``folder`` as GeoJSON + tasks.yaml.

    One file pair per plan (:func:`~snap_behav.layouts.generate.write_venue`), named
    ``KIND-SEED[-rROT].geojson``; the tasks are the checked ones :func:`load_venue` gives.

    Parameters
    ----------
    name
        The suite (``train``, ``dev``, ``dev2``, ``dev3`` or ``test``).
    folder
        The output folder (not a ``.geojson`` file).
    path
        Another suites file (default :data:`SUITES_FILE`).

    Returns
    -------
    list of Path
        The written ``.geojson`` files, in suite order.

    Raises
    ------
    UsageError
        An unknown suite, or ``folder`` naming a ``.geojson`` file.

    Examples
    --------
    >>> from snap_behav.layouts.suites import write_suite
    >>> write_suite("dev", "plans/dev")[0].name  # doctest: +SKIP
    'office-100.geojson'
    """
    from snap_behav.catalog import load_venue
    from snap_behav.layouts.generate import write_venue

    folder = Path(folder)
    entries = suite(name, path)
    if folder.suffix.lower() == ".geojson":
        raise UsageError(f"--out {folder}: with --suite, expected a folder, not a .geojson file")
    written = []
    for e in entries:
        venue = load_venue(e.spec)  # generated and its tasks checked (cached)
        rot = venue.layout.metadata["generator"]["rotation_deg"]
        stem = f"{e.kind}-{e.seed}" + (f"-r{rot:g}" if rot else "")
        written.append(write_venue(venue.layout, venue.tasks, folder / f"{stem}.geojson")[0])
    return written


__all__ = ["SUITES_FILE", "SUITE_NAMES", "SuiteEntry", "suite", "suite_venues", "write_suite"]
