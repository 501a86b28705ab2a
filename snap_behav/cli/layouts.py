"""``snap-behav layouts list|show|generate``."""

from __future__ import annotations

from pathlib import Path

import typer

from snap_behav.cli.app import app

layouts_app = typer.Typer(help="List, draw and generate floorplans.", no_args_is_help=True)
app.add_typer(layouts_app, name="layouts")


def parse_options(items: list[str]) -> dict[str, object]:
    """``["height=1.2", "up=y"]`` -> ``{"height": 1.2, "up": "y"}`` (values as YAML scalars)."""
    import yaml

    from snap_behav.errors import UsageError

    out: dict[str, object] = {}
    for it in items:
        key, sep, value = it.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"--option expects KEY=VALUE, got {it!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            out[key.strip()] = value
    return out


@layouts_app.command("list")
def list_layouts() -> None:
    """List the shipped layouts: name, size, free cells, tasks, provenance.

    Sizes are the walkable extent in metres; free cells are 1 m grid cells of the training
    layout; [stand-in] marks a labelled approximation (fep).

    Example:  snap-behav layouts list
    """
    from snap_behav.catalog import load_venue, shipped_names

    for name in shipped_names():
        v = load_venue(name)
        w, h = v.layout.size
        grid = v.grid()
        meta = v.layout.metadata
        prov = str(meta.get("title") or meta.get("provenance", "")).strip()
        prov = prov if len(prov) <= 70 else prov[:69].rstrip() + "…"
        flag = " [stand-in]" if v.layout.approximation else ""
        typer.echo(
            f"{name:10s} {w:5.0f} x {h:<4.0f} m  {grid.n_free:6d} free cells  "
            f"tasks: {','.join(t.id for t in v.tasks) or '-':24s} {prov}{flag}"
        )


@layouts_app.command("show")
def show_layout(
    layout: str = typer.Argument(..., help="shipped name or path to a layout file / folder"),
    task: str | None = typer.Option(None, "--task", help="task id whose A* path to draw"),
    out: Path = typer.Option(..., "--out", help="output image (.png, .svg or .pdf)"),
    option: list[str] = typer.Option(
        [], "--option", "-o",
        help="loader option KEY=VALUE for layout files, repeatable: height=1.2, up=y (meshes); "
             "level=1, wall_thickness=0.2 (IMDF); door_depth=0.5 (GeoJSON)"),
    trajectories: Path | None = typer.Option(
        None, "--trajectories",
        help="with --task: a trajectories table (simulate's --out, or people's logs) whose "
             "trips of this layout and task are drawn on the plan"),
) -> None:
    """Draw a layout: walls, doors coloured by state, starts, goal and a task's A* path.

    LAYOUT is a shipped name (fourroom, antmaze, deepmind, fep), a layout file (ASCII .txt,
    GeoJSON / IMDF .geojson, mesh .obj .glb .gltf .stl .ply) or a folder holding one layout file
    and tasks.yaml. With --task the task's test-time doors are applied. Starts are triangles,
    goals stars; open doors that the 1 m grid closes are hatched red. A plan whose tasks fail
    (an unreachable goal) is still drawn: each failure is printed as a warning and the exit code
    is 1, since no other command accepts the plan until it is fixed.

    Examples:

      snap-behav layouts show deepmind --out deepmind.png

      snap-behav layouts show fep --task T5 --out fep_t5.png

      snap-behav layouts show plans/mall.geojson --out mall.png

      snap-behav layouts show scan.glb -o up=y -o height=1.2 --out scan.png

      snap-behav layouts show fep --task T5 --trajectories agents.parquet --out t5_paths.png
    """
    from snap_behav.catalog import UnreachableTaskError, load_venue
    from snap_behav.errors import LayoutError, one_line
    from snap_behav.plots.layout import save_layout_figure

    try:
        venue, failed = load_venue(layout, **parse_options(option)), ()
    except UnreachableTaskError as exc:  # draw the plan anyway, so the user can look at it
        venue, failed = exc.venue, exc.errors
    for line in venue.warning_lines():
        typer.echo(line, err=True)
    if trajectories is not None:
        _show_trajectories(venue, task, trajectories, out)
    else:
        save_layout_figure(venue, venue.task(task) if task else None, out)
    typer.echo(str(out))
    if failed:
        for err in failed:
            typer.echo(f"warning: {one_line(err)}", err=True)
        raise LayoutError(f"drew {out}, but {len(failed)} of {len(venue.tasks)} task(s) fail "
                          "(the warnings above); no other command accepts this plan until "
                          "they are fixed", source=failed[0].source)


def _show_trajectories(venue, task: str | None, path: Path, out: Path) -> None:
    """``layouts show --trajectories``: the table's trips of ``venue``'s task ``task``."""
    from snap_behav.errors import UsageError
    from snap_behav.io.tables import read_trajectories
    from snap_behav.plots.trajectories import save_task_trajectories

    if task is None:
        raise UsageError("--trajectories draws one task's trips: give --task too")
    samples, _, _ = read_trajectories(path)
    mine = samples[(samples["layout"] == venue.name) & (samples["task"] == task)]
    if mine.empty:
        pairs = sorted({f"{a} {b}" for a, b in zip(samples["layout"], samples["task"],
                                                   strict=True)})
        raise UsageError(f"{path}: no trips of layout '{venue.name}' task '{task}'; the table "
                         f"holds {', '.join(pairs[:12]) or 'no trips'}"
                         + (" ..." if len(pairs) > 12 else ""))
    save_task_trajectories(venue, venue.task(task), mine, out)


@layouts_app.command("generate")
def generate_layout(
    out: Path = typer.Option(..., "--out",
                             help="output .geojson (with --kind) or folder (with --suite)"),
    kind: str | None = typer.Option(
        None, "--kind", help="plan kind: office, hall, corridors, maze or streets"),
    seed: int = typer.Option(0, "--seed", help="generator seed (a non-negative integer)"),
    rotation: str | None = typer.Option(
        None, "--rotation", help="turn the plan: degrees counter-clockwise, or 'random' "
                                 "(an angle drawn from the seed)"),
    suite: str | None = typer.Option(
        None, "--suite", help="write every plan of a fixed suite: train, dev, dev2, dev3 or test"),
) -> None:
    """Generate floorplans with shortest, detour and shortcut tasks (GeoJSON + tasks.yaml).

    With --kind: one plan, written to OUT (.geojson) and OUT's .tasks.yaml beside it. With
    --suite: one file pair per plan of the suite (snap_behav/layouts/suites.yaml) into the folder
    OUT, named KIND-SEED[-rROT].geojson. The same kind and seed always give the same plan; load a
    plan with any command as the written file or as gen:KIND:SEED[:ROT].

    Examples:

      snap-behav layouts generate --kind office --seed 3 --out office3.geojson

      snap-behav layouts generate --kind streets --seed 7 --rotation random --out town7.geojson

      snap-behav layouts generate --suite dev --out plans/dev

      snap-behav layouts show gen:maze:5 --task D1 --out maze5_d1.png
    """
    from snap_behav.errors import UsageError
    from snap_behav.layouts.generate import KINDS, generate_venue, write_venue

    if (kind is None) == (suite is None):
        raise UsageError("layouts generate: give either --kind K (with --seed) or --suite "
                         "train|dev|test")
    if suite is not None:
        from snap_behav.layouts.suites import write_suite

        for path in write_suite(suite, out):
            typer.echo(str(path))
        return
    if kind not in KINDS:
        raise UsageError(f"--kind {kind!r}: expected one of {', '.join(KINDS)}")
    if out.suffix.lower() != ".geojson":
        raise UsageError(f"--out {out}: expected a .geojson file")
    layout, tasks = generate_venue(kind, seed, rotation)
    path, tpath = write_venue(layout, tasks, out)
    w, h = layout.size
    typer.echo(f"{path}  ({w:.0f} x {h:.0f} m, tasks {','.join(t.id for t in tasks)})")
    typer.echo(str(tpath))
