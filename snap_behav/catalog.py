"""Find and load a layout and its tasks: a shipped name, a layout file or a folder.

A *venue* is a layout together with its tasks. ``load_venue("deepmind")`` loads a shipped layout;
``load_venue("plans/mall.geojson")`` a user's file (tasks from a ``*.tasks.yaml`` beside it, if
any); ``load_venue("plans/mall/")`` a folder holding one layout file and ``tasks.yaml``;
``load_venue("gen:office:3")`` (or ``gen:KIND:SEED:ROT``, ROT degrees or ``random``) a plan drawn
by :mod:`snap_behav.layouts.generate`.
Loading checks every task: start and goal on free ground, the goal reachable on the task's
test-time layout (an unreachable goal is explained: doors the 1 m grid closes are named,
:mod:`snap_behav.layouts.taskcheck`), and a detour / shortcut task must change a door. Door
changes that change nothing (a no-op door, or an A* length left at its training value) are
kept as :attr:`Venue.warnings`, which ``layouts show``, ``simulate`` and ``compare`` print and
the report lists under Caveats.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import TypeVar

from snap_behav.errors import LayoutError, UsageError
from snap_behav.layouts.ascii import load_ascii
from snap_behav.layouts.model import Layout
from snap_behav.layouts.taskcheck import check_task_changes, reachability_errors, task_warnings
from snap_behav.layouts.tasks import Task, load_tasks
from snap_behav.resources import resource_dir
from snap_behav.spatial.grid import GridMap

ASCII_EXT = {".txt", ".map", ".ascii"}
GEOJSON_EXT = {".geojson", ".json"}
MESH_EXT = {".obj", ".glb", ".gltf", ".stl", ".ply"}
IMDF_EXT = {".zip", ".imdf"}
LAYOUT_EXT = ASCII_EXT | GEOJSON_EXT | MESH_EXT | IMDF_EXT

T = TypeVar("T")


@dataclass(frozen=True)
class Venue:
    """A layout with its tasks. ``layout`` is the training layout (paper section 5).

    The venue owns its rasters and the tables derived from them: :meth:`grid` and
    :meth:`derived` ask the one in-process cache (:mod:`snap_behav.rasters`), so every part of
    a run (agents, validator, synthetic cohort, plots) shares one raster per door state.

    Attributes
    ----------
    layout
        The training layout.
    tasks
        Its tasks.
    warnings
        ``(task id, one-line warning)`` of door changes that change nothing
        (:func:`snap_behav.layouts.taskcheck.task_warnings`).
    sources
        The files the venue was loaded from (layout file, then tasks file; empty for a
        generated plan or one built in memory). Not part of equality.

    Examples
    --------
    >>> from snap_behav.catalog import load_venue
    >>> venue = load_venue("deepmind")
    >>> [p.name for p in venue.sources]
    ['layout.txt', 'tasks.yaml']
    >>> venue.grid() is venue.grid()  # one raster, cached
    True
    """

    layout: Layout
    tasks: tuple[Task, ...] = ()
    warnings: tuple[tuple[str, str], ...] = ()
    sources: tuple[Path, ...] = field(default=(), compare=False)

    @property
    def name(self) -> str:
        """The layout's name (the venue's id).

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> load_venue("deepmind").name
        'deepmind'
        """
        return self.layout.name

    def task(self, task_id: str) -> Task:
        """The task with id ``task_id``.

        Parameters
        ----------
        task_id
            A task id of this venue.

        Returns
        -------
        Task
            The task.

        Raises
        ------
        UsageError
            No task of that id; the message lists the venue's task ids.

        Examples
        --------
        >>> from snap_behav.catalog import load_venue
        >>> load_venue("deepmind").task("T1").id
        'T1'
        """
        for t in self.tasks:
            if t.id == task_id:
                return t
        raise UsageError(
            f"layout '{self.name}' has no task '{task_id}'; its tasks are "
            f"{[t.id for t in self.tasks]}"
        )

    def warning_lines(self, tasks: Sequence[Task] | None = None) -> list[str]:
        """The :attr:`warnings` of ``tasks`` (all tasks when None), as ``warning: ...`` lines."""
        ids = None if tasks is None else {t.id for t in tasks}
        return [f"warning: {w}" for tid, w in self.warnings if ids is None or tid in ids]

    def select(self, task_ids: str | list[str] | None) -> tuple[Task, ...]:
        """Tasks named by a comma-separated list (or list); all tasks when None/empty."""
        if not task_ids:
            return self.tasks
        ids = task_ids.split(",") if isinstance(task_ids, str) else list(task_ids)
        return tuple(self.task(t.strip()) for t in ids if t.strip())

    def layout_of(self, task: Task | None = None) -> Layout:
        """The training layout, or ``task``'s test-time layout
        (:meth:`~snap_behav.layouts.tasks.Task.test_layout`)."""
        return task.test_layout(self.layout) if task else self.layout

    def grid(self, task: Task | None = None, cell_size: float = 1.0, *,
             seal: bool = True) -> GridMap:
        """Occupancy grid of the training layout, or of ``task``'s test-time layout.

        Grids are read-only and cached (:func:`snap_behav.rasters.raster`): repeated calls,
        and tasks with the same door states, return the same :class:`GridMap` (and so reuse
        its cached adjacency graph). ``seal`` as in
        :func:`~snap_behav.spatial.grid.rasterize`.
        """
        from snap_behav.rasters import raster

        return raster(self.layout_of(task), cell_size, seal=seal)

    def derived(self, kind: Hashable, build: Callable[[], T], task: Task | None = None) -> T:
        """A table derived from the training layout (or ``task``'s test-time layout), built by
        ``build()`` once and kept in the same cache as the rasters
        (:func:`snap_behav.rasters.derived`); ``kind`` names it with every setting it depends
        on, e.g. ``("world", env_config)``."""
        from snap_behav.rasters import derived

        return derived(self.layout_of(task), kind, build)


def shipped_names() -> list[str]:
    """Names of the layouts shipped in ``layouts/``."""
    root = resource_dir("layouts")
    return sorted(p.name for p in root.iterdir()
                  if p.is_dir() and not p.name.startswith(("_", ".")))


def _call(loader, path: Path, options: dict, kind: str) -> Layout:
    """Call ``loader(path, **options)``, refusing options it does not take (typos)."""
    import inspect

    accepted = [n for n in inspect.signature(loader).parameters if n != "path"]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise UsageError(f"unknown option(s) {unknown} for {kind} layouts; expected "
                         f"{', '.join(accepted) or 'none'}")
    return loader(path, **options)


def load_layout_file(path: str | Path, **options) -> Layout:
    """Load one layout file by its extension (ASCII, GeoJSON/IMDF, mesh)."""
    path = Path(path)
    ext = path.suffix.lower()
    if not path.exists():
        raise LayoutError("file not found", source=path)
    if ext in ASCII_EXT:
        return _call(load_ascii, path, options, "ASCII")
    if ext in GEOJSON_EXT:
        from snap_behav.layouts.geojson import load_geojson

        return _call(load_geojson, path, options, "GeoJSON/IMDF")
    if ext in MESH_EXT:
        from snap_behav.layouts.mesh import load_mesh

        return _call(load_mesh, path, options, "mesh")
    if ext in IMDF_EXT:
        from snap_behav.layouts.geojson import is_imdf_archive, load_imdf_archive

        if is_imdf_archive(path):
            return _call(load_imdf_archive, path, options, "IMDF")
        raise LayoutError("expected an IMDF archive holding unit.geojson / level.geojson",
                          source=path)
    raise LayoutError(f"unknown layout format '{ext}'; expected one of {sorted(LAYOUT_EXT)}",
                      source=path)


class UnreachableTaskError(LayoutError):
    """A task whose start or goal is off the free grid, or whose goal cannot be reached.

    The message is the first failing task's; ``errors`` holds one error per failing task and
    ``venue`` the layout with its tasks as loaded, so ``layouts show`` can still draw the plan.
    """

    def __init__(self, errors: Sequence[LayoutError], venue: Venue) -> None:
        first = errors[0]
        super().__init__(first.detail, source=first.source, item=first.item, field=first.field)
        self.errors = tuple(errors)
        self.venue = venue


def check_tasks_reachable(layout: Layout, tasks: tuple[Task, ...], source: str) -> None:
    """Raise :class:`UnreachableTaskError` when a task's start or goal is off the free grid or
    its goal cannot be reached from its start; the message says why, naming the open doors the
    1 m grid closes (:func:`snap_behav.layouts.taskcheck.reachability_errors`)."""
    errors = reachability_errors(layout, tasks, source)
    if errors:
        raise UnreachableTaskError(errors, Venue(layout, tasks))


def checked_venue(layout: Layout, tasks: tuple[Task, ...], source: str) -> Venue:
    """The venue of ``layout`` and its loaded ``tasks``, after every task check: a detour /
    shortcut must change a door (:func:`~snap_behav.layouts.taskcheck.check_task_changes`),
    goals must be reachable (:func:`check_tasks_reachable`); door changes that change nothing
    become :attr:`Venue.warnings`."""
    check_task_changes(layout, tasks, source)
    check_tasks_reachable(layout, tasks, source)
    return Venue(layout, tasks, tuple(task_warnings(layout, tasks)))


def _load_folder(folder: Path, **options) -> Venue:
    from snap_behav.layouts.geojson import is_imdf_archive, load_imdf_archive

    if is_imdf_archive(folder):  # an unpacked IMDF archive (+ optional tasks.yaml)
        layout = _call(load_imdf_archive, folder, options, "IMDF")
    else:
        files = sorted(p for p in folder.iterdir()
                       if p.suffix.lower() in LAYOUT_EXT and not p.name.startswith("tasks"))
        if len(files) != 1:
            raise LayoutError(
                f"expected exactly one layout file ({sorted(LAYOUT_EXT)}) in the folder, found "
                f"{[p.name for p in files]}", source=folder)
        layout = load_layout_file(files[0], **options)
    read = (folder,) if is_imdf_archive(folder) else (files[0],)
    for cand in ("tasks.yaml", "tasks.yml", "tasks.json"):
        if (folder / cand).exists():
            venue = checked_venue(layout, load_tasks(folder / cand, layout), str(folder / cand))
            return replace(venue, sources=(*read, folder / cand))
    return Venue(layout, (), sources=read)


@lru_cache(maxsize=128)
def _load_generated(spec: str) -> Venue:
    from snap_behav.layouts.generate import generate_venue, parse_spec

    kind, seed, rot = parse_spec(spec)
    layout, tasks = generate_venue(kind, seed, rot)
    return checked_venue(layout, tasks, spec)


@lru_cache(maxsize=32)
def _load_shipped(name: str) -> Venue:
    return _load_folder(resource_dir("layouts") / name)


def load_venue(spec: str | Path, **options) -> Venue:
    """Load a venue from a shipped layout name, a layout file or a folder (layout + tasks).

    Examples
    --------
    >>> from snap_behav.catalog import load_venue
    >>> venue = load_venue("fourroom")
    >>> venue.name, [t.id for t in venue.tasks]
    ('fourroom', ['T1'])
    >>> venue.task("T1").start, venue.task("T1").goal
    ((1.5, 11.5), (11.5, 1.5))
    >>> venue.grid().shape
    (13, 13)
    """
    s = str(spec)
    if s.startswith("gen:") and not Path(s).exists():
        if options:
            raise UsageError(f"generated plan {s!r} takes no loader options, got "
                             f"{sorted(options)}")
        return _load_generated(s)
    if not options and s in shipped_names() and not Path(s).exists():
        return _load_shipped(s)
    path = Path(spec)
    if path.is_dir():
        return _load_folder(path, **options)
    if path.is_file():
        layout = load_layout_file(path, **options)
        for cand in (path.with_suffix(".tasks.yaml"), path.parent / "tasks.yaml"):
            if cand.exists():
                venue = checked_venue(layout, load_tasks(cand, layout), str(cand))
                return replace(venue, sources=(path, cand))
        return Venue(layout, (), sources=(path,))
    raise UsageError(
        f"layout '{s}' is neither a shipped layout ({', '.join(shipped_names())}), a generated "
        "plan (gen:KIND:SEED) nor an existing file or folder"
    )


def load_layout(spec: str | Path, **options) -> Layout:
    """The layout of :func:`load_venue`.

    Examples
    --------
    >>> from snap_behav.catalog import load_layout
    >>> layout = load_layout("deepmind")
    >>> layout.name
    'deepmind'
    >>> sorted(layout.points)
    ['S1', 'S2', 'S5', 'goal']
    """
    return load_venue(spec, **options).layout
