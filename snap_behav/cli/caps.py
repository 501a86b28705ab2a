"""Grid-size caps of the commands (issue 20): ``--max-cells`` in force for a whole command.

A plan and resolution that would rasterise to an absurd number of cells are refused before any
grid is built (:func:`snap_behav.spatial.grid.check_cells`), in one line naming the layout, the
cell count, the cap and ``--max-cells``, never an out-of-memory crash. ``analyze`` caps every
grid at :data:`~snap_behav.spatial.grid.MAX_CELLS`; ``simulate`` and ``compare``, whose agents'
worlds hold a fine collision raster and BVC tables that grow with the plan's area, at the lower
:data:`~snap_behav.spatial.grid.MAX_SIMULATE_CELLS`.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any


def capped(purpose: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Run a command with its ``max_cells`` argument as the grid cap (:func:`cell_cap`).

    Typer reads the command's options through ``functools.wraps`` (``__wrapped__``), so the
    decorated command keeps its signature and help.
    """

    def deco(fn: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(fn)
        def run(*args: Any, **kwargs: Any) -> Any:
            from snap_behav.io.checks import option  # the CLI starts without numpy / shapely
            from snap_behav.spatial.grid import cell_cap

            cap = int(option(kwargs["max_cells"], "--max-cells", minimum=1, maximum=1e9))
            with cell_cap(cap, purpose, "--max-cells"):
                return fn(*args, **kwargs)

        return run

    return deco
