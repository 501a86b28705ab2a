"""``snap-behav evaluate``: the SNAP agent and its stand-ins on suites of plans nobody tuned on.

Protocol (issue 13, docs/architecture.md): the controller is trained on the generated ``train``
suite, anything adjusted by looking at outcomes is adjusted on ``dev``, results are reported on
``test``; the shipped study's tasks and MAGELLAN are never tuned on.

Agents, each on every task of every plan, ``n`` instances, the same seeds:

- ``snap``: the full agent (shipped portable controller in its default frame,
  :data:`~snap_behav.agent.policy.DEFAULT_FRAME`; default :class:`PlannerConfig`);
- ``paper-planner``: the same controller under :meth:`PlannerConfig.paper` (section 3.5 only);
- ``straight``: the planner's targets, the controller replaced by a straight heading at the
  target (:class:`~snap_behav.agent.baselines.StraightController`);
- ``random``: the controller replaced by a uniform random heading;
- ``paper-observation``: a controller with the paper's observation (Eq. 7 code + location +
  BVCs) trained on the train suite (when named in ``agents``; given one, it is always run on
  the local targets);
- ``snap-no-<extension>`` (``--ablation``): the full agent with one of its planner extensions
  off (those on by default, :data:`~snap_behav.agent.planner.KEPT`);
- ``snap-all-extensions``: the full agent with every named extension on (the default before
  the dev ablation dropped six of them);
- ``snap-with-<extension>[+<extension>...]``: the default agent with candidate extensions
  switched on as well (how a new extension is tried on the dev suite before it is kept);
- ``snap-frame-<frame>``: the default agent with its controller applied in another frame
  (:data:`~snap_behav.agent.policy.FRAMES`);
- ``snap-bvc-<metres>``: the default agent with its BVC rays cast on a raster of that cell
  size (:attr:`~snap_behav.agent.world.EnvConfig.bvc_resolution`; the default is 0.25,
  ``snap-bvc-1`` the plan's 1 m grid).

Trips are measured with the analysis layer's one definition for humans and agents
(:func:`snap_behav.analysis.metrics.trial_metrics`). Each controller is also run alone on local
targets within tau (no planner), in sight and hidden behind a wall
(:func:`snap_behav.agent.evaluate.local_target_success`).
"""

from __future__ import annotations

import json
import logging
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd

from snap_behav.agent.baselines import RandomController, StraightController
from snap_behav.agent.planner import EXTENSIONS, PlannerConfig
from snap_behav.agent.policy import FRAMES
from snap_behav.agent.simulate import SimConfig, clear_caches, simulate_agents
from snap_behav.catalog import Venue
from snap_behav.errors import UsageError

__all__ = ["EvalConfig", "EvalResult", "evaluate", "summary_table", "local_table",
           "BASE_AGENTS", "agent_names", "plan_kind", "targets_report", "ablation_table",
           "KEEP_POINTS", "paired_score_difference"]

log = logging.getLogger(__name__)

#: Agents run by default (``paper-observation`` joins when its controller is given).
BASE_AGENTS = ("snap", "paper-planner", "straight", "random")


@dataclass(frozen=True)
class EvalConfig:
    """What ``evaluate`` runs.

    Attributes
    ----------
    n
        Agent instances per task.
    seed
        Seed of every rollout (same seed, same tables).
    agents
        Agent names (:data:`BASE_AGENTS`, ``paper-observation``, ``snap-no-<extension>``).
    local_n
        Local-target episodes per plan and controller (0: skip that part).
    sim
        :class:`SimConfig` of the full agent (``n_maps`` subgoal seeds per plan).
    """

    n: int = 20
    seed: int = 0
    agents: tuple[str, ...] = BASE_AGENTS
    local_n: int = 100
    sim: SimConfig = field(default_factory=lambda: SimConfig(n_maps=2, study="evaluate"))

    def __post_init__(self) -> None:
        if self.n < 1:
            raise UsageError(f"--n: expected at least 1 agent per task, got {self.n}")
        if self.local_n < 0:
            raise UsageError(f"local_n: expected >= 0, got {self.local_n}")
        known = (set(agent_names(ablation=True)) | {"paper-observation", "snap-all-extensions"}
                 | {f"snap-no-{e}" for e in EXTENSIONS} | {f"snap-frame-{f}" for f in FRAMES})
        bad = [a for a in self.agents if a not in known and _bvc_resolution(a) is None
               and not (_candidates(a) and all(e in EXTENSIONS for e in _candidates(a)))]
        if bad:
            raise UsageError(f"--agents: unknown {bad}; known: {sorted(known)}")


def _bvc_resolution(name: str) -> float | None:
    """The raster cell size (m) of a ``snap-bvc-<metres>`` agent name (None otherwise)."""
    if not name.startswith("snap-bvc-"):
        return None
    try:
        res = float(name[len("snap-bvc-"):])
    except ValueError:
        return None
    return res if 0 < res <= 5 else None


def _candidates(name: str) -> list[str]:
    """The extensions a ``snap-with-<ext>[+<ext>...]`` agent name switches on ([] otherwise)."""
    return name[len("snap-with-"):].split("+") if name.startswith("snap-with-") else []


def agent_names(ablation: bool = False) -> tuple[str, ...]:
    """The base agents, and with ``ablation`` one ``snap-no-<extension>`` per extension."""
    extra = tuple(f"snap-no-{e}" for e in PlannerConfig().extensions_on()) if ablation else ()
    return BASE_AGENTS + extra


@dataclass
class EvalResult:
    """``trials``: one row per trial (metrics + ``agent``, ``plan``, ``plan_kind``);
    ``local``: one row per local-target episode (``controller``, ``plan``, ``los``, ...);
    ``seconds``: wall time per plan."""

    trials: pd.DataFrame
    local: pd.DataFrame
    seconds: dict[str, float]


def plan_kind(venue: Venue) -> str:
    """A generated plan's kind (office, hall, ...), else ``"user"``."""
    gen = venue.layout.metadata.get("generator")
    if isinstance(gen, dict) and gen.get("kind"):
        return str(gen["kind"])
    return "user"


def _agent_rows(metrics: pd.DataFrame, trials: pd.DataFrame, agent: str, plan: str,
                kind: str) -> pd.DataFrame:
    """An agent's per-trial metrics on one plan, labelled, with each trial's vector share."""
    metrics["agent"] = agent
    metrics["plan"] = plan
    metrics["plan_kind"] = kind
    metrics["vector_share"] = trials.set_index(["task", "subject"]).loc[
        list(zip(metrics["task"], metrics["subject"], strict=True)), "vector_share"].to_numpy()
    return metrics


def _local_controllers(controller, paper_controller) -> dict:
    """The controllers run alone on local targets, by name."""
    ctrls = {"controller": controller, "straight": StraightController()}
    if paper_controller is not None:
        ctrls["paper-observation"] = paper_controller
    return ctrls


def _agent_setup(name: str, config: EvalConfig, controller, paper_controller):
    """(controller, SimConfig) of an agent name."""
    sim = config.sim
    if name == "snap":
        return controller, sim
    if name == "paper-planner":
        return controller, replace(sim, planner=PlannerConfig.paper())
    if name == "straight":
        return StraightController(), sim
    if name == "random":
        return RandomController(), sim
    if name == "paper-observation":
        if paper_controller is None:
            raise UsageError("agent 'paper-observation' needs --paper-controller FILE")
        return paper_controller, sim
    if name == "snap-all-extensions":
        return controller, replace(sim, planner=sim.planner.with_extensions(*EXTENSIONS))
    if name.startswith("snap-no-"):
        ext = name[len("snap-no-"):]
        return controller, replace(sim, planner=sim.planner.without(ext))
    if _bvc_resolution(name) is not None:
        return controller, replace(sim, env=replace(sim.env, bvc_resolution=_bvc_resolution(name)))
    if name.startswith("snap-frame-"):
        return controller.with_frame(name[len("snap-frame-"):]), sim
    if _candidates(name):  # candidate extensions on top of the default
        return controller, replace(sim, planner=sim.planner.with_extensions(*_candidates(name)))
    raise UsageError(f"unknown agent {name!r}")


def evaluate(venues: list[Venue], config: EvalConfig | None = None, controller=None,
             paper_controller=None, progress: bool = False) -> EvalResult:
    """Run every agent on every task of every venue; measure trips alike.

    Parameters
    ----------
    venues
        Plans with their tasks (a suite: :func:`snap_behav.layouts.suites.suite_venues`).
    config
        :class:`EvalConfig`.
    controller
        The portable controller (default: the shipped one).
    paper_controller
        A controller with the paper's observation (for ``paper-observation``).

    Examples
    --------
    Two baseline agents, 2 instances per task, on the four-room plan, without the local-target
    part (the rollouts take about 15 s, so the call is skipped under doctest):

    >>> from snap_behav.catalog import load_venue
    >>> from snap_behav.study.evaluate import EvalConfig, evaluate
    >>> config = EvalConfig(n=2, agents=("straight", "random"), local_n=0)
    >>> result = evaluate([load_venue("fourroom")], config)  # doctest: +SKIP
    >>> sorted(result.trials["agent"].unique()), len(result.local)  # doctest: +SKIP
    (['random', 'straight'], 0)
    """
    from snap_behav.agent.evaluate import local_target_success
    from snap_behav.agent.policy import default_controller
    from snap_behav.agent.targets import TargetConfig
    from snap_behav.agent.world import NavWorld
    from snap_behav.analysis.metrics import trial_metrics

    config = config or EvalConfig()
    controller = controller or default_controller()
    agents = list(config.agents)
    frames, local, seconds = [], [], {}
    it = venues
    if progress:
        from tqdm import tqdm

        it = tqdm(venues, desc="evaluate", unit="plan", disable=None)
    for venue in it:
        t0 = time.perf_counter()
        kind = plan_kind(venue)
        for name in agents:
            ctrl, sim = _agent_setup(name, config, controller, paper_controller)
            samples, trials = simulate_agents(venue, n=config.n, seed=config.seed,
                                              config=replace(sim, source=name),
                                              controller=ctrl)
            m = trial_metrics(samples, {venue.name: venue}, source=f"{venue.name} {name}")
            frames.append(_agent_rows(m, trials, name, venue.name, kind))
        if config.local_n:
            for cname, ctrl in _local_controllers(controller, paper_controller).items():
                world = NavWorld(venue.layout, ctrl.env_config(config.sim.env))
                df = local_target_success(world, ctrl, n=config.local_n, seed=config.seed,
                                          targets=TargetConfig(tau=16.0, p_los=0.5))
                df["controller"] = cname
                df["plan"] = venue.name
                df["plan_kind"] = kind
                local.append(df)
        clear_caches()
        seconds[venue.name] = time.perf_counter() - t0
        log.info("evaluate %s: %.1f s", venue.name, seconds[venue.name])
    trials = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()
    loc = pd.concat(local, ignore_index=True) if local else pd.DataFrame()
    return EvalResult(trials, loc, seconds)


def _pct(s: pd.Series) -> float:
    s = s.dropna()
    return float(100.0 * s.astype(bool).mean()) if len(s) else float("nan")


def summary_table(trials: pd.DataFrame, by: tuple[str, ...] = ("agent", "plan_kind", "kind")
                  ) -> pd.DataFrame:
    """Per group: plans, tasks, trials, reached %, detour success %, shortcut taken %, median
    path / shortest (excess ratio), time-outs (trials that did not reach the goal)."""
    rows = []
    if trials.empty:
        return pd.DataFrame(columns=[*by, "plans", "tasks", "trials", "reached_pct",
                                     "detour_success_pct", "shortcut_taken_pct",
                                     "median_excess", "timeouts"])
    for key, g in trials.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        rows.append({**dict(zip(by, key, strict=True)),
                     "plans": g["plan"].nunique(),
                     "tasks": g[["plan", "task"]].drop_duplicates().shape[0],
                     "trials": len(g),
                     "reached_pct": _pct(g["reached_goal"]),
                     "detour_success_pct": _pct(g["detour_success"]),
                     "shortcut_taken_pct": _pct(g["shortcut_taken"]),
                     "median_excess": float(g["excess_ratio"].median()),
                     "timeouts": int((~g["reached_goal"].astype(bool)).sum())})
    return pd.DataFrame(rows)


#: An extension is kept when the full agent's score beats the agent without it by at least
#: this many points on dev (the rule was fixed before the dev ablation was run; ties go to the
#: paper's mechanism, i.e. the extension is dropped).
KEEP_POINTS = 1.0


def _task_scores(g: pd.DataFrame) -> pd.DataFrame:
    """Per (plan, task): trials, reached %, and the task's kind measure (% of detour success
    on detours, of shortcut taken on shortcuts, of reached on shortest tasks)."""
    rows = []
    for (plan, task), t in g.groupby(["plan", "task"], sort=True):
        kind = str(t["kind"].iloc[0])
        col = {"detour": "detour_success", "shortcut": "shortcut_taken"}.get(kind,
                                                                          "reached_goal")
        rows.append({"plan": plan, "task": task, "kind": kind,
                     "reached": _pct(t["reached_goal"]), "measure": _pct(t[col])})
    return pd.DataFrame(rows)


def _score(ts: pd.DataFrame) -> float:
    """The ablation score: mean of (reached % over all tasks, detour success %, shortcut
    taken %), each the mean over its tasks (tasks weigh equally)."""
    parts = [ts["reached"].mean()]
    for kind in ("detour", "shortcut"):
        m = ts.loc[ts["kind"] == kind, "measure"]
        if len(m):
            parts.append(m.mean())
    return float(np.mean(parts))


def paired_score_difference(a: pd.DataFrame, b: pd.DataFrame, rng: np.random.Generator,
                            n_boot: int = 2000) -> tuple[float, float, float]:
    """Score of ``a`` minus score of ``b`` (per-task measures of two agents on the same tasks,
    row for row) and its paired 95 % bootstrap interval: tasks resampled with replacement,
    both agents' values of a task kept together; ``rng`` draws the resamples."""
    diff = _score(a) - _score(b)
    if not len(a):
        return diff, np.nan, np.nan
    idx = rng.integers(0, len(a), size=(n_boot, len(a)))
    boots = [_score(a.iloc[i]) - _score(b.iloc[i]) for i in idx]
    lo, hi = np.nanpercentile(boots, [2.5, 97.5])
    return diff, float(lo), float(hi)


def ablation_table(trials: pd.DataFrame, n_boot: int = 2000, seed: int = 0) -> pd.DataFrame:
    """The planner extensions' ablation: per ``snap-no-<extension>`` agent, its measures beside
    the full agent's on the same tasks, the score difference (full minus ablated, points) with
    a 95 % bootstrap interval over tasks (tasks resampled, both agents' values of a task kept
    together: paired), and whether the extension is kept (difference >= :data:`KEEP_POINTS`).

    Score: the mean of reached % over all tasks, detour success % and shortcut taken % (each a
    mean over its tasks). Rows for agents that are not ``snap-no-*`` are left out.
    """
    cols = ["extension", "tasks", "reached_pct", "detour_success_pct", "shortcut_taken_pct",
            "score", "full_score", "difference", "ci_low", "ci_high", "kept"]
    if trials.empty or "snap" not in set(trials["agent"]):
        return pd.DataFrame(columns=cols)
    full = _task_scores(trials[trials["agent"] == "snap"]).set_index(["plan", "task"])
    rng = np.random.default_rng(seed)
    rows = []
    for agent in sorted(a for a in set(trials["agent"]) if str(a).startswith("snap-no-")):
        ab = _task_scores(trials[trials["agent"] == agent]).set_index(["plan", "task"])
        common = full.index.intersection(ab.index)
        f, a = full.loc[common].reset_index(), ab.loc[common].reset_index()
        diff, lo, hi = paired_score_difference(f, a, rng, n_boot)
        rows.append({"extension": agent[len("snap-no-"):], "tasks": len(common),
                     "reached_pct": a["reached"].mean(),
                     "detour_success_pct": a.loc[a["kind"] == "detour", "measure"].mean(),
                     "shortcut_taken_pct": a.loc[a["kind"] == "shortcut", "measure"].mean(),
                     "score": _score(a), "full_score": _score(f), "difference": diff,
                     "ci_low": float(lo), "ci_high": float(hi),
                     "kept": bool(diff >= KEEP_POINTS)})
    return pd.DataFrame(rows, columns=cols)


def local_table(local: pd.DataFrame) -> pd.DataFrame:
    """Local targets within tau, per controller: reached % in sight and hidden, episodes."""
    if local.empty:
        return pd.DataFrame()
    rows = []
    for name, g in local.groupby("controller", sort=True):
        rows.append({"controller": name,
                     "in_sight_pct": 100.0 * float(g.loc[g["los"], "reached"].mean()),
                     "hidden_pct": 100.0 * float(g.loc[~g["los"], "reached"].mean()),
                     "episodes": len(g), "plans": g["plan"].nunique()})
    return pd.DataFrame(rows)


def targets_report(trials: pd.DataFrame, local: pd.DataFrame) -> list[tuple[str, float, str,
                                                                              bool]]:
    """The issue's targets, measured: ``(what, value, target, met)`` rows."""
    out = []
    snap = trials[trials["agent"] == "snap"] if "agent" in trials else trials.iloc[0:0]
    if not snap.empty:
        sh = snap[snap["kind"] == "shortest"]
        de = snap[snap["kind"] == "detour"]
        sc = snap[snap["kind"] == "shortcut"]
        for what, v, tgt, ok in (
                ("shortest tasks reached %", _pct(sh["reached_goal"]), ">= 97",
                 lambda x: x >= 97),
                ("detour success %", _pct(de["detour_success"]), ">= 95", lambda x: x >= 95),
                ("shortcut taken %", _pct(sc["shortcut_taken"]), ">= 90", lambda x: x >= 90),
                ("median path / shortest, shortest tasks", float(sh["excess_ratio"].median()),
                 "<= 1.3", lambda x: x <= 1.3),
                ("median path / shortest, detour tasks", float(de["excess_ratio"].median()),
                 "<= 1.8", lambda x: x <= 1.8)):
            out.append((what, v, tgt, bool(np.isfinite(v) and ok(v))))
        st = trials[trials["agent"] == "straight"]
        if not st.empty:
            a, b = _pct(snap["reached_goal"]), _pct(st["reached_goal"])
            out.append(("full agent minus straight-heading stand-in, reached % (all tasks)",
                        a - b, ">= 0", a - b >= 0))
    if not local.empty:
        lt = local_table(local).set_index("controller")
        if "controller" in lt.index:
            c = lt.loc["controller"]
            out.append(("controller alone, local targets in sight %", c["in_sight_pct"],
                        ">= 98", c["in_sight_pct"] >= 98))
            out.append(("controller alone, local targets hidden %", c["hidden_pct"], ">= 95",
                        c["hidden_pct"] >= 95))
            if "straight" in lt.index:
                d = c["hidden_pct"] - lt.loc["straight", "hidden_pct"]
                out.append(("controller minus straight heading, hidden targets (points)", d,
                            ">= 20", d >= 20))
    return out


def read_evaluations(folders: list[str | Path]) -> EvalResult:
    """The union of earlier ``evaluate`` outputs (e.g. a suite run in parts, or the local
    targets run apart from the whole tasks): their ``trials.parquet``, ``local.parquet`` and
    ``seconds.json``, concatenated in the order given. A (plan, agent) or (plan, controller)
    found in two folders is refused: it would be counted twice."""
    from snap_behav.errors import InputError

    trials, local, seconds = [], [], {}
    seen_t: set = set()
    seen_l: set = set()
    for f in folders:
        f = Path(f)
        tp = f / "trials.parquet"
        if not tp.is_file():
            raise InputError("is not an evaluate output (no trials.parquet)", source=f)
        t = pd.read_parquet(tp)
        keys = set(map(tuple, t[["plan", "agent"]].drop_duplicates().to_numpy())) if len(t) \
            else set()
        if keys & seen_t:
            raise InputError(f"plan and agent already read from another folder: "
                             f"{sorted(keys & seen_t)[:3]}", source=f, field="trials")
        seen_t |= keys
        trials.append(t)
        lp = f / "local.parquet"
        if lp.is_file():
            lo = pd.read_parquet(lp)
            keys = (set(map(tuple, lo[["plan", "controller"]].drop_duplicates().to_numpy()))
                    if len(lo) else set())
            if keys & seen_l:
                raise InputError(f"plan and controller already read from another folder: "
                                 f"{sorted(keys & seen_l)[:3]}", source=f, field="local")
            seen_l |= keys
            local.append(lo)
        if (f / "seconds.json").is_file():
            for k, v in json.loads((f / "seconds.json").read_text()).items():
                seconds[k] = seconds.get(k, 0.0) + float(v)
    trials = [t for t in trials if len(t)]
    local = [x for x in local if len(x)]
    tr = pd.concat(trials, ignore_index=True) if trials else pd.DataFrame()
    lo = pd.concat(local, ignore_index=True) if local else pd.DataFrame()
    return EvalResult(tr, lo, seconds)


def write_evaluation(result: EvalResult, out: str | Path, *, title: str, command: str = ""
                     ) -> list[Path]:
    """Write ``trials.parquet``, ``summary.csv`` (by agent x plan kind x task kind),
    ``overall.csv`` (by agent x task kind), ``local_targets.csv``, ``targets.csv``,
    ``evaluate.png`` and ``summary.md`` into ``out`` (atomically: all or nothing)."""
    from snap_behav.io.safe import atomic_dir

    written = []
    with atomic_dir(out) as tmp:
        tmp = Path(tmp)
        tr = result.trials
        tr.to_parquet(tmp / "trials.parquet", index=False)
        result.local.to_parquet(tmp / "local.parquet", index=False)
        (tmp / "seconds.json").write_text(json.dumps(result.seconds, indent=1, sort_keys=True))
        summ = summary_table(tr)
        summ.to_csv(tmp / "summary.csv", index=False, float_format="%.4f")
        overall = summary_table(tr, by=("agent", "kind"))
        overall.to_csv(tmp / "overall.csv", index=False, float_format="%.4f")
        lt = local_table(result.local)
        lt.to_csv(tmp / "local_targets.csv", index=False, float_format="%.4f")
        tg = pd.DataFrame(targets_report(tr, result.local),
                          columns=["what", "value", "target", "met"])
        tg.to_csv(tmp / "targets.csv", index=False, float_format="%.4f")
        ab = ablation_table(tr)
        if len(ab):
            ab.to_csv(tmp / "ablation.csv", index=False, float_format="%.4f")
        _figure(overall, lt, tmp / "evaluate.png", title)
        (tmp / "summary.md").write_text(_markdown(title, command, overall, summ, lt, tg,
                                                  result, ab))
        written = [out / p.name for p in sorted(tmp.iterdir()) if not p.name.startswith(".")]
    return written


def _md_table(df: pd.DataFrame) -> str:
    if df.empty:
        return "(none)\n"
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for rec in df.itertuples(index=False):
        cells = []
        for v in rec:
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _markdown(title, command, overall, summ, lt, tg, result, ab=None) -> str:
    secs = result.seconds
    tr = result.trials
    n_tasks = 0 if tr.empty else tr[["plan", "task"]].drop_duplicates().shape[0]
    return (f"# {title}\n\n`{command}`\n\n"
            f"{len(secs)} plans, {n_tasks} tasks; wall time {sum(secs.values()):.0f} s.\n\n"
            "## Targets (issue 13)\n\n" + _md_table(tg) +
            "\n## By agent and task kind\n\n" + _md_table(overall) +
            "\n## Controller alone on local targets within tau (no planner)\n\n" +
            _md_table(lt) +
            ("" if ab is None or ab.empty else
             "\n## Planner extensions ablated (full agent minus agent without it; score = "
             "mean of reached % over all tasks, detour success %, shortcut taken %; 95 % "
             f"bootstrap over tasks; kept when >= {KEEP_POINTS:g} point)\n\n" + _md_table(ab)) +
            "\n## By agent, plan kind and task kind\n\n" + _md_table(summ))


def _figure(overall: pd.DataFrame, lt: pd.DataFrame, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [3, 1.3]})
    ax = axes[0]
    kinds = [k for k in ("shortest", "detour", "shortcut")
             if "kind" in overall and k in set(overall["kind"])]
    agents = list(dict.fromkeys(overall["agent"]))
    w = 0.8 / max(len(agents), 1)
    for j, a in enumerate(agents):
        vals = []
        for k in kinds:
            row = overall[(overall["agent"] == a) & (overall["kind"] == k)]
            col = {"detour": "detour_success_pct", "shortcut": "shortcut_taken_pct"}.get(
                k, "reached_pct")
            vals.append(float(row[col].iloc[0]) if len(row) else np.nan)
        ax.bar(np.arange(len(kinds)) + (j - (len(agents) - 1) / 2) * w, vals, w, label=a)
    ax.set_xticks(np.arange(len(kinds)),
                  [{"shortest": "shortest: reached", "detour": "detour: success",
                    "shortcut": "shortcut: taken"}[k] for k in kinds])
    ax.set_ylabel("% of trials")
    ax.set_ylim(0, 105)
    # below the bars: with many agents a legend inside covers them
    ax.legend(fontsize=7, ncol=min(3, max(len(agents), 1)), loc="upper center",
              bbox_to_anchor=(0.5, -0.1), frameon=False)
    ax.set_title("whole tasks", fontsize=10)
    ax = axes[1]
    if not lt.empty:
        x = np.arange(len(lt))
        ax.bar(x - 0.2, lt["in_sight_pct"], 0.4, label="in sight")
        ax.bar(x + 0.2, lt["hidden_pct"], 0.4, label="hidden")
        ax.set_xticks(x, lt["controller"], fontsize=8, rotation=15)
        ax.set_ylim(0, 105)
        ax.legend(fontsize=7, loc="lower right")
    else:
        ax.text(0.5, 0.5, "not run in this evaluation", ha="center", va="center", fontsize=9,
                transform=ax.transAxes)
        ax.set_xticks([])
        ax.set_yticks([])
    ax.set_title("controller alone, local targets", fontsize=10)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
