"""``snap-behav subgoals``: discover SR-entropy / SR-options subgoals of a layout (paper 3.4)."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.errors import UsageError

METHOD_HELP = "sr-entropy (the paper's: max-entropy state per cluster) or sr-options (centroid)"


def subgoal_table(grid, sub) -> str:
    """CSV text of subgoals: x, y (m), cell (state id), row, col, cluster, entropy (nats)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["x", "y", "cell", "row", "col", "cluster", "entropy"])
    for s, (x, y), (r, c), cl in zip(sub.states, sub.xy, sub.cells, sub.clusters, strict=True):
        w.writerow([f"{x:.3f}", f"{y:.3f}", int(s), int(r), int(c), int(cl),
                    f"{sub.entropy[s]:.9f}"])
    return buf.getvalue()


@app.command("subgoals")
def subgoals(
    layout: str = typer.Option(..., "--layout", help="shipped name, or a layout file / folder"),
    k: int = typer.Option(..., "--k", help="number of subgoals (paper: 10 Four Room, 16 DeepMind)"),
    method: str = typer.Option("sr-entropy", "--method", help=METHOD_HELP),
    seed: int = typer.Option(0, "--seed", help="K-means++ seed: same seed, same file"),
    gamma: float = typer.Option(0.95, "--gamma", help="SR discount (paper silent; 0.95)"),
    out: Path = typer.Option(..., "--out", help="CSV: x, y, cell, row, col, cluster, entropy"),
    plot: Path | None = typer.Option(None, "--plot", help="also draw Figure 4 (png/svg/pdf)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="print nothing but errors"),
) -> None:
    """Discover subgoals on a layout's training grid and write them as CSV (atomic write).

    With --plot, draws the SR-entropy map with both subgoal sets (SR-entropy stars,
    SR-options crosses) and the optimal ARR from the goal (paper Figure 4).

    Example: snap-behav subgoals --layout fourroom --k 10 --out fourroom_subgoals.csv
    """
    from snap_behav.catalog import load_venue
    from snap_behav.cli.options import as_options
    from snap_behav.cognition.cogmap import CognitiveMapConfig
    from snap_behav.cognition.subgoals import discover_subgoals
    from snap_behav.io.safe import write_text_atomic

    with as_options():  # the map config checks k, method, gamma and seed
        cfg = CognitiveMapConfig(k=k, method=method, gamma=gamma, seed=seed)
    venue = load_venue(layout)
    grid = venue.grid()
    if k > grid.n_free:  # the plan's own bound
        raise UsageError(f"--k: expected 1 <= k <= {grid.n_free} (free cells of "
                         f"{venue.name}), got {k}")
    sub = discover_subgoals(grid, cfg.k, method=cfg.method, gamma=cfg.gamma, seed=cfg.seed)
    write_text_atomic(out, subgoal_table(grid, sub))
    if not quiet:
        typer.echo(str(out))
    if plot is not None:
        _plot(venue, grid, sub, k, gamma, seed, plot)
        if not quiet:
            typer.echo(str(plot))


def _plot(venue, grid, sub, k: int, gamma: float, seed: int, path: Path) -> None:
    import numpy as np

    from snap_behav.cognition.arr import OptimalARR
    from snap_behav.cognition.subgoals import discover_subgoals
    from snap_behav.cognition.topograph import TopologicalGraph
    from snap_behav.plots.cognition import save_subgoal_figure

    other = "sr-options" if sub.method == "sr-entropy" else "sr-entropy"
    sub2 = discover_subgoals(grid, k, method=other, gamma=gamma, seed=seed)
    ent, opt = (sub, sub2) if sub.method == "sr-entropy" else (sub2, sub)
    arr = OptimalARR(grid)
    target = venue.layout.points.get("goal") or (venue.tasks[0].goal if venue.tasks else None)
    arr_values = None
    if target is not None:
        t_state = int(grid.state_of_xy(np.asarray(target, dtype=float)[None, :])[0])
        arr_values = arr.value([t_state]).ravel() if t_state >= 0 else None
    graph = TopologicalGraph(grid, ent.states, arr)
    save_subgoal_figure(path, grid, sub.entropy, layout=venue.layout, entropy_xy=ent.xy,
                        options_xy=opt.xy, arr_values=arr_values, arr_target=target,
                        edges=graph.edges,
                        title=f"{venue.name}: k={k}, gamma={gamma}, seed={seed}; SR-entropy "
                              f"subgoal graph (tau = auto: relative neighbourhood in ARR)")
