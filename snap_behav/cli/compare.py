"""``snap-behav compare`` and ``snap-behav reproduce``: the comparisons users run.

Both call :mod:`snap_behav.study.compare` (notebooks call the same functions) and print the
output folder and the wall time at the end.
"""

from __future__ import annotations

import logging
import shlex
import time
from pathlib import Path

import typer

from snap_behav.cli.app import app
from snap_behav.cli.caps import capped
from snap_behav.errors import UsageError
from snap_behav.io.checks import ON_ERROR_DEFAULT, check_on_error

COMPARE_HELP = (
    "Compare humans with SNAP agents on one layout: tables, figures, HTML + PDF report.\n\n"
    "Writes OUT/tables/, OUT/figures/, OUT/trials.parquet, OUT/report.html, OUT/report.pdf and "
    "OUT/manifest.json; OUT appears only when everything is written (an interrupted run leaves "
    "nothing)."
)
COMPARE_EPILOG = (
    "Examples:\n\n"
    "snap-behav compare --layout deepmind --humans people.parquet --out results/\n\n"
    "snap-behav compare -l deepmind --humans people.parquet --agents agents.parquet "
    "--tasks T1,T3 --out results/\n\n"
    "snap-behav compare -l plans/mall/ --humans 'logs/*.csv' --mapping unity --n-agents 50 "
    "--seed 7 --out results/"
)
#: Most agents ``--n-agents`` accepts (per task, or per MAGELLAN seek trip).
MAX_AGENTS = 10_000

REPRODUCE_HELP = (
    "Reproduce the SNAP paper's behavioural study end to end (Tables 2-3, rates, figures).\n\n"
    "The human side of --study paper is SYNTHETIC (the shipped cohorts) and the FEP plan a "
    "stand-in; the report says so on its first page. --study magellan compares the real MAGELLAN "
    "participants with SNAP agents started where each seek trip started, and with the shortest "
    "street path (480 trips x 5 agents: about 14 minutes on 2 cores; --tasks or --n-agents 1 "
    "for a quicker look). Prints its wall time at the end."
)
REPRODUCE_EPILOG = (
    "Examples:\n\n"
    "snap-behav reproduce --out out/demo\n\n"
    "snap-behav reproduce --n-agents 20 --quiet --out out/quick\n\n"
    "snap-behav reproduce --study magellan --out out/magellan\n\n"
    "snap-behav reproduce --study magellan --humans 'raw/MAG*.json' --towns A,C "
    "--out out/magellan-mine"
)


def _command_line(name: str, **options: object) -> str:
    """The command rebuilt from its parsed options (the output folder written ``OUT``, so two
    runs into different folders record the same command)."""
    parts = ["snap-behav", name]
    for key, val in options.items():
        flag = "--" + key.replace("_", "-")
        if val is None or val is False:
            continue
        if val is True:
            parts.append(flag)
        elif isinstance(val, list | tuple):
            for v in val:
                parts += [flag, shlex.quote(str(v))]
        else:
            parts += [flag, shlex.quote(str(val))]
    return " ".join(parts + ["--out", "OUT"])


def _quiet_logging(quiet: bool) -> None:
    """``--quiet``: errors only (no progress bars, no warnings); otherwise warnings and bars."""
    logging.getLogger("snap_behav").setLevel(logging.ERROR if quiet else logging.WARNING)


def _expand(paths: list[str]) -> list[Path]:
    """Expand shell-style globs the shell left alone (quoted ``'logs/*.csv'``)."""
    out: list[Path] = []
    for p in paths:
        if any(c in p for c in "*?["):
            matches = sorted(Path().glob(p)) if not Path(p).is_absolute() else sorted(
                Path("/").glob(p.lstrip("/")))
            if not matches:
                raise UsageError(f"no file matches {p}")
            out.extend(matches)
        else:
            out.append(Path(p))
    return out


@app.command("compare", help=COMPARE_HELP, epilog=COMPARE_EPILOG)
@capped("compare")
def compare_command(
    layout: str = typer.Option(..., "--layout", "-l",
                               help="shipped layout name, layout file or folder, generated "
                                    "plan (gen:KIND:SEED) or MAGELLAN town (magellan:A:10 = "
                                    "town A at 10 m per block, the --block-m of the import)"),
    humans: list[str] = typer.Option(..., "--humans",
                                     help="human trajectories table(s) (.parquet), or raw logs "
                                          "with --mapping; repeat or quote a glob"),
    out: Path = typer.Option(..., "--out", "-o", help="output folder (replaced when complete)"),
    agents: list[str] | None = typer.Option(None, "--agents",
                                            help="agent trajectories table(s); simulated when "
                                                 "absent"),
    n_agents: int = typer.Option(100, "--n-agents", min=1,
                                 help="SNAP agents to simulate, each running every task once "
                                      "(paper section 5: 100)"),
    tasks: str | None = typer.Option(None, "--tasks", help="comma-separated task ids (default: "
                                                            "all the layout's tasks)"),
    seed: int = typer.Option(0, "--seed", help="seed of the agents and the bootstrap"),
    mapping: str | None = typer.Option(None, "--mapping",
                                       help="column mapping (file or preset, e.g. unity) to "
                                            "import raw human logs"),
    on_error: str = typer.Option(ON_ERROR_DEFAULT, "--on-error",
                                 help="raw-log import: raise (stop at the first bad row) or "
                                      "quarantine (set bad rows aside, counted in the report; "
                                      "the default, as for import)"),
    max_quarantined: float = typer.Option(
        0.5, "--max-quarantined-share",
        help="raw-log import: refuse the run when more than this share of the rows is "
             "quarantined (as for import); 1: no limit"),
    likeness: int | None = typer.Option(
        None, "--likeness", help="add the human-likeness section: score each human trial "
        "against this many SNAP routes and the A* route (energy score, Frechet and DTW; issue "
        "19); each task needs at least this many agents starting at the trial's start"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar"),
    max_cells: int = typer.Option(
        100_000, "--max-cells",
        help="largest 1 m grid of the plan, in cells (a larger plan is refused before any "
             "grid or agent world is built)"),
) -> None:
    """Compare humans with SNAP agents on one layout (see ``COMPARE_HELP``)."""
    from snap_behav.io.checks import option
    from snap_behav.io.safe import check_folder_target
    from snap_behav.study.compare import compare

    _quiet_logging(quiet)
    check_on_error(on_error)
    n_agents = int(option(n_agents, "--n-agents", minimum=1, maximum=MAX_AGENTS))
    max_quarantined = option(max_quarantined, "--max-quarantined-share", minimum=0.0,
                             maximum=1.0)
    if likeness is not None:
        likeness = int(option(likeness, "--likeness", minimum=2, maximum=1000))
        if not agents and likeness > n_agents:
            raise UsageError(f"--likeness {likeness} exceeds the {n_agents} agents simulated "
                             "per task (--n-agents); no trial could be scored")
    check_folder_target(out)
    res = compare(layout, _expand(humans), out, agents=_expand(agents) if agents else None,
                  n_agents=n_agents, tasks=tasks, seed=seed, mapping=mapping, on_error=on_error,
                  max_quarantined_share=max_quarantined,
                  quiet=quiet, likeness_routes=likeness,
                  command=_command_line("compare", layout=layout, humans=humans, agents=agents,
                                        n_agents=None if agents else n_agents, tasks=tasks,
                                        seed=seed, mapping=mapping,
                                        on_error=on_error if mapping else None,
                                        likeness=likeness))
    _warn_shortfalls(res)
    typer.echo(f"wrote {res.out}/ ({len(res.files)} files): report.html, report.pdf, "
               f"manifest.json, tables/, figures/")
    typer.echo(f"wall time {res.seconds:.1f} s")


def _warn_shortfalls(res: object) -> None:
    """One warning line naming the tasks where fewer than 95% of the agents reached the goal."""
    from snap_behav.report.caveats import shortfall_line

    line = shortfall_line(getattr(res, "agent_shortfalls", ()))
    if line:
        typer.echo(line, err=True)
    for w in getattr(res, "task_warnings", ()):  # door changes that change nothing
        typer.echo(f"warning: {w}", err=True)


@app.command("reproduce", help=REPRODUCE_HELP, epilog=REPRODUCE_EPILOG)
def reproduce_command(
    out: Path = typer.Option(Path("out/reproduce"), "--out", "-o", help="output folder"),
    study: str = typer.Option("paper", "--study",
                              help="paper: the behavioural study on deepmind + fep with the "
                                   "shipped SYNTHETIC cohorts; magellan: the real MAGELLAN "
                                   "participants; section4: the paper's section 4 (Table 1, "
                                   "Figures 5-9) from the shipped HER / MAP-UGR / SNAP runs, "
                                   "beside the paper's numbers"),
    n_agents: int | None = typer.Option(None, "--n-agents", min=1,
                                        help="SNAP agents per task (default 100, paper section "
                                             "5) or, for magellan, per seek trip (default 5)"),
    tasks: str | None = typer.Option(None, "--tasks", help="comma-separated task ids (default: "
                                                            "T1-T5)"),
    seed: int = typer.Option(0, "--seed", help="seed of the agents and the bootstrap"),
    humans: list[str] | None = typer.Option(
        None, "--humans", help="--study magellan only: MAGELLAN participant files (the "
        "published JSON or the shipped Parquet) instead of the four shipped participants; "
        "repeat or quote a glob"),
    towns: str | None = typer.Option(None, "--towns", help="--study magellan only: "
                                     "comma-separated town letters (default: every town the "
                                     "participants drove)"),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress bar"),
) -> None:
    """Reproduce the paper's behavioural study (see ``REPRODUCE_HELP``)."""
    from snap_behav.io.checks import option
    from snap_behav.io.safe import check_folder_target
    from snap_behav.study import compare as comparison

    _quiet_logging(quiet)
    t0 = time.perf_counter()
    if n_agents is not None:
        n_agents = int(option(n_agents, "--n-agents", minimum=1, maximum=MAX_AGENTS))
    check_folder_target(out)
    if study == "section4":
        _reproduce_section4(out, n_agents, tasks, humans, towns, t0)
        return
    if study != "magellan" and (humans or towns):
        raise UsageError(f"--humans and --towns are for --study magellan (the paper study's "
                         f"human side is the shipped synthetic cohorts), got --study {study}")
    files = _expand(list(humans)) if humans else None
    for f in files or ():
        if not f.is_file():
            raise UsageError(f"--humans: no such file {f}")
    if n_agents is None:   # record the effective value (per task, or per seek trip)
        from snap_behav.study.magellan import MAGELLAN_N_AGENTS

        n_agents = MAGELLAN_N_AGENTS if study == "magellan" else comparison.PAPER_N_AGENTS
    cmd = _command_line("reproduce", study=study, n_agents=n_agents, tasks=tasks, seed=seed,
                        humans=[str(f) for f in files] if files else None, towns=towns)
    if study == "paper":
        res = comparison.reproduce(out, n_agents=n_agents, seed=seed, tasks=tasks, quiet=quiet,
                                 command=cmd)
        typer.echo("the human side is SYNTHETIC (shipped cohorts); the FEP plan is a stand-in")
    elif study == "magellan":
        from snap_behav.study.magellan import reproduce_magellan

        res = reproduce_magellan(out, n_agents=n_agents, seed=seed, tasks=tasks, quiet=quiet,
                                 participants=files, towns=towns, command=cmd)
        typer.echo(f"the human side is {len(files)} MAGELLAN participant file(s) given with "
                   "--humans" if files else "the human side is the four shipped MAGELLAN "
                   "participants (real)")
    if study in ("paper", "magellan"):
        _warn_shortfalls(res)
    else:
        raise UsageError(f"--study must be paper, magellan or section4, got {study!r}")
    typer.echo(f"wrote {res.out}/report.html, report.pdf, tables/, figures/, manifest.json")
    typer.echo(f"wall time {time.perf_counter() - t0:.1f} s")


def _reproduce_section4(out: Path, n_agents, tasks, humans, towns, t0: float) -> None:
    """``reproduce --study section4``: tables, figures and report from the shipped runs."""
    given = [o for o, v in (("--n-agents", n_agents), ("--tasks", tasks), ("--humans", humans),
                            ("--towns", towns)) if v]
    if given:
        raise UsageError(f"--study section4: {', '.join(given)} do not apply (it redraws the "
                         "shipped section 4 runs; benchmarks/section4.py makes new ones)")
    from snap_behav.study.section4 import reproduce_section4

    res = reproduce_section4(out, command=_command_line("reproduce", study="section4"))
    for line in res.claims:
        typer.echo(line)
    typer.echo("ours: small budgets on a 2-core CPU (steps in every row), learned-map unless "
               "labelled given-map; paper rows: 1 M steps")
    typer.echo(f"wrote {res.out}/report.html, tables/, figures/, manifest.json")
    typer.echo(f"wall time {time.perf_counter() - t0:.1f} s")
