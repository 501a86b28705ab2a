"""``snap-behav fit-humans``: fit the synthetic cohort's scale-free parameters to real trips.

Issue 19 item 3: simulated method of moments (:mod:`snap_behav.study.humanfit`) on two of the
shipped MAGELLAN participants, checked on the other two (KS statistic and median difference of
the excess ratios). The written JSON is what ``synth-humans --params FILE`` reads; the shipped
one (``data/magellan/fitted-humans.json``) is ``--params fitted-magellan``.
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.errors import UsageError

HELP = (
    "Fit the synthetic human model's scale-free parameters (route noise, wrong-turn rate, "
    "ability spread, and with topological wrong turns the branches a wrong turn follows) to "
    "real MAGELLAN trips by the simulated method of moments, and check the fit on held-out "
    "participants.\n\n"
    "Writes OUT (JSON: the parameters, the moments, every evaluated grid point's distance, "
    "the held-out KS statistic and median difference, the command); synth-humans --params OUT "
    "uses them. Walking speed, door behaviour and lengths stay the indoor model's."
)
EPILOG = (
    "Examples:\n\n"
    "snap-behav fit-humans --study magellan --out fitted-humans.json\n\n"
    "snap-behav fit-humans --study magellan --fit MAG003,MAG020 --test MAG093,MAG099 "
    "--towns A,B --replicas 2 --out fit-AB.json"
)
#: Participants fitted on and held out by default (the four shipped, sorted ids: two and two).
DEFAULT_FIT = ("MAG003", "MAG020")
DEFAULT_TEST = ("MAG093", "MAG099")


def _ids(text: str | None, default: tuple[str, ...]) -> list[str]:
    return [t.strip() for t in text.split(",") if t.strip()] if text else list(default)


def parse_grid(items: list[str] | None) -> dict[str, tuple[float, ...]]:
    """``--grid NAME=v1,v2`` options -> the fit's grid (the default grid for the others).

    Raises
    ------
    UsageError
        A malformed item, an unknown name, a repeated name or a value that is not a number.
    """
    from snap_behav.study.humanfit import DEFAULT_GRID, FIT_PARAMETERS

    out = dict(DEFAULT_GRID)
    seen: set[str] = set()
    for item in items or ():
        name, sep, values = item.partition("=")
        name = name.strip()
        if not sep or name not in FIT_PARAMETERS:
            raise UsageError(f"--grid: expected NAME=v1,v2,... with NAME one of "
                             f"{list(FIT_PARAMETERS)}, got {item!r}")
        if name in seen:
            raise UsageError(f"--grid: {name} given twice")
        seen.add(name)
        try:
            out[name] = tuple(float(v) for v in values.split(",") if v.strip())
        except ValueError:
            raise UsageError(f"--grid: {name}: expected numbers, got {values!r}") from None
        if not out[name]:
            raise UsageError(f"--grid: {name} has no values")
    return out


@app.command("fit-humans", help=HELP, epilog=EPILOG)
def fit_humans_command(
    out: Path = typer.Option(..., "--out", "-o", help="output parameter file (.json)"),
    study: str = typer.Option("magellan", "--study", help="magellan (the shipped participants)"),
    fit_on: str | None = typer.Option(None, "--fit", help="participants fitted on "
                                      f"(default {','.join(DEFAULT_FIT)})"),
    test_on: str | None = typer.Option(None, "--test", help="held-out participants "
                                       f"(default {','.join(DEFAULT_TEST)})"),
    towns: str | None = typer.Option(None, "--towns", help="comma-separated town letters "
                                     "(default all 8)"),
    grid: list[str] | None = typer.Option(
        None, "--grid", help="a parameter's grid values, NAME=v1,v2,... (repeat; a single "
        "value fixes it; default: study.humanfit.DEFAULT_GRID)"),
    replicas: int = typer.Option(1, "--replicas", help="simulated trips per real trip"),
    max_cycles: int = typer.Option(3, "--max-cycles", help="coordinate-descent cycles at most"),
    turns: bool = typer.Option(True, "--turns/--no-turns", help="fit turns per 100 m too"),
    seed: int = typer.Option(0, "--seed", help="seed of the simulated trips and bootstrap"),
    wrong_turns: str = typer.Option(
        "junctions", "--wrong-turns", help="the model's wrong turns: junctions (topological: "
        "a wrong branch followed junction to junction, the default) or metres (the indoor "
        "model's 2-6 m; wrong_turn_edges then fixed)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress lines"),
) -> None:
    """Fit the human model (see ``HELP``)."""
    from snap_behav.cli.compare import _command_line
    from snap_behav.io.checks import option
    from snap_behav.io.safe import check_file_target
    from snap_behav.study.humanfit import FitConfig, fit_magellan

    t0 = time.perf_counter()
    if study != "magellan":
        raise UsageError(f"--study must be magellan (the only real trips shipped), got {study!r}")
    if not out.name.endswith(".json"):
        raise UsageError(f"--out must name a .json file, got '{out}'")
    option(replicas, "--replicas", minimum=1, maximum=100)
    option(max_cycles, "--max-cycles", minimum=1, maximum=20)
    from snap_behav.humans.synthetic import WRONG_TURN_UNITS

    if wrong_turns not in WRONG_TURN_UNITS:
        raise UsageError(f"--wrong-turns must be one of {', '.join(WRONG_TURN_UNITS)}, got "
                         f"{wrong_turns!r}")
    check_file_target(out)
    from snap_behav.study.magellan import MAGELLAN_BLOCK_M

    fit_ids, test_ids = _ids(fit_on, DEFAULT_FIT), _ids(test_on, DEFAULT_TEST)
    cfg = FitConfig(grid=parse_grid(grid), replicas=replicas, seed=seed,
                    max_cycles=max_cycles, turns=turns, turn_window_m=0.3 * MAGELLAN_BLOCK_M,
                    wrong_turn_unit=wrong_turns)
    cmd = _command_line("fit-humans", study=study, fit=",".join(fit_ids),
                        test=",".join(test_ids), towns=towns, grid=grid, replicas=replicas,
                        max_cycles=max_cycles, no_turns=not turns, seed=seed,
                        wrong_turns=wrong_turns)
    run = fit_magellan(out, fit_ids, test_ids, cfg, towns=towns.split(",") if towns else None,
                       command=cmd, progress=not quiet)
    res, held = run.result, run.held
    b = ", ".join(f"{k} {v:g}" for k, v in res.best.items())
    typer.echo(f"fitted on {run.fit_trips} trips of {','.join(fit_ids)} ({wrong_turns} wrong "
               f"turns): {b} (distance {res.table['distance'].iloc[0]:.3f}, "
               f"{len(res.table)} grid points)")
    typer.echo(f"held out {run.test_trips} trips of {','.join(test_ids)}: KS {held['ks']:.3f} "
               f"(p = {held['ks_p']:.3g}), median excess ratio model {held['median_model']:.3f}"
               f" vs people {held['median_observed']:.3f} (diff {held['median_diff']:+.3f})")
    typer.echo(f"wrote {out}; wall time {time.perf_counter() - t0:.1f} s")
