"""``snap-behav layouts list|show``."""

from __future__ import annotations

from pathlib import Path

import typer

from snap_behav.cli.app import app

layouts_app = typer.Typer(help="List and draw floorplans.", no_args_is_help=True)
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
) -> None:
    """Draw a layout: walls, doors coloured by state, starts, goal and a task's A* path.

    LAYOUT is a shipped name (fourroom, antmaze, deepmind, fep), a layout file (ASCII .txt,
    GeoJSON / IMDF .geojson, mesh .obj .glb .gltf .stl .ply) or a folder holding one layout file
    and tasks.yaml. With --task the task's test-time doors are applied.

    Examples:

      snap-behav layouts show deepmind --out deepmind.png

      snap-behav layouts show fep --task T5 --out fep_t5.png

      snap-behav layouts show plans/mall.geojson --out mall.png

      snap-behav layouts show scan.glb -o up=y -o height=1.2 --out scan.png
    """
    from snap_behav.catalog import load_venue
    from snap_behav.plots.layout import save_layout_figure

    venue = load_venue(layout, **parse_options(option))
    save_layout_figure(venue, venue.task(task) if task else None, out)
    typer.echo(str(out))
