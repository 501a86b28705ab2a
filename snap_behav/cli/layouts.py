"""``snap-behav layouts list|show``."""

from __future__ import annotations

from pathlib import Path

import typer

from snap_behav.cli.app import app

layouts_app = typer.Typer(help="List and draw floorplans.", no_args_is_help=True)
app.add_typer(layouts_app, name="layouts")


@layouts_app.command("list")
def list_layouts() -> None:
    """List the shipped layouts: name, size, free cells, tasks, provenance.

    Example: ``snap-behav layouts list``
    """
    from snap_behav.catalog import load_venue, shipped_names

    for name in shipped_names():
        v = load_venue(name)
        w, h = v.layout.size
        grid = v.grid()
        prov = str(v.layout.metadata.get("provenance", "")).split(".")[0][:70]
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
) -> None:
    """Draw a layout: walls, doors coloured by state, starts, goal and a task's A* path.

    Example: ``snap-behav layouts show deepmind --task T5 --out t5.png``
    """
    from snap_behav.catalog import load_venue
    from snap_behav.plots.layout import save_layout_figure

    venue = load_venue(layout)
    save_layout_figure(venue, venue.task(task) if task else None, out)
    typer.echo(str(out))
