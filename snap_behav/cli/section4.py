"""``snap-behav section4``: train HER or MAP-UGR (paper 4.1) and write its Figure 7 curve.

The command checks its options and calls :func:`snap_behav.study.section4.train_baseline`. One
(method, plan) per call; ``benchmarks/section4.py`` runs all of them, Table 1 included, and
joins the parts (docs/architecture.md, "Section 4 baselines").
"""

from __future__ import annotations

from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.errors import UsageError

HELP = ("Train HER or MAP-UGR (paper 4.1) on a plan from the bottom-left start and write the "
        "success rate of ten test episodes every --eval-every steps (Figure 7) as "
        "OUT/curve_<method>_<plan>_s<seed>.csv with OUT/meta_<...>.json (steps, wall time, seeds)."
        "\n\nExample:  snap-behav section4 --method her --plan fourroom --steps 20000 --seed 0 "
        "--out runs/section4")


@app.command("section4", help=HELP)
def section4(
    method: str = typer.Option(..., help="her or mapugr"),
    plan: str = typer.Option("fourroom", "--plan", "--layout", help="shipped layout name"),
    steps: int = typer.Option(6000, min=1, help="environment steps of training"),
    seed: int = typer.Option(0, help="seed of the learner, its global RNG scope and test goals"),
    eval_every: int = typer.Option(2000, min=1, help="steps between checkpoints"),
    learner: str = typer.Option("dqn", help="dqn (16 headings) or sac (continuous)"),
    out: Path = typer.Option(..., help="output folder"),
    quiet: bool = typer.Option(False, "--quiet", help="do not print the curve"),
) -> None:
    """Check the options, train one HER or MAP-UGR baseline and write its curve (see ``HELP``).

    Raises :class:`UsageError` for a method other than ``her``/``mapugr`` or a learner other than
    ``dqn``/``sac``; prints the curve unless ``quiet``.
    """
    if method not in ("her", "mapugr"):
        raise UsageError(f"--method: expected her or mapugr, got {method!r}")
    if learner not in ("dqn", "sac"):
        raise UsageError(f"--learner: expected dqn or sac, got {learner!r}")
    from snap_behav.study.section4 import train_baseline

    curve, _ = train_baseline(method, plan, steps, out, seed=seed, eval_every=eval_every,
                              learner=learner)
    if not quiet:
        typer.echo(curve.to_string(index=False))
