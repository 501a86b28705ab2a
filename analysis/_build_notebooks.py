"""Build the notebooks in ``analysis/`` from the cells below (saved without outputs).

Run ``python analysis/_build_notebooks.py`` after editing a cell; the ``.ipynb`` files are
generated, never edited by hand, so they stay free of outputs and execution counts.
``tests/test_notebooks.py`` checks that they match this script and runs each one top to bottom
with ``SNAP_BEHAV_SMALL=1`` (small settings, a few seconds to a minute each).
"""

from __future__ import annotations

import sys
from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).resolve().parent

SETUP = '''\
%matplotlib inline
import os
import tempfile
from pathlib import Path

import pandas as pd
from IPython.display import HTML, Image, Markdown, display

# SNAP_BEHAV_SMALL=1 (set by the test suite) runs everything on small settings.
SMALL = os.environ.get("SNAP_BEHAV_SMALL") == "1"
OUT = Path(tempfile.mkdtemp(prefix="snap-nb-")) if SMALL else Path("out") / "{name}"
print("small settings" if SMALL else "full settings", "->", OUT)
'''


def _nb(name: str, cells: list) -> nbformat.NotebookNode:
    nb = new_notebook(cells=cells, metadata={
        "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
        "language_info": {"name": "python"}})
    for i, cell in enumerate(nb.cells):   # stable ids: the files only change with the cells
        cell["id"] = f"{name.split('_')[0]}-{i:02d}"
    return nb


def reproduce_tables() -> nbformat.NotebookNode:
    return _nb("01_reproduce_tables", [
        new_markdown_cell(
            "# Reproduce the SNAP paper's behavioural study (Tables 2-3)\n\n"
            "The paper's section 5 compares 27 people and 100 SNAP agents per task on two layouts "
            "(`deepmind`, `fep`), five tasks each. This notebook runs the same study with "
            "`snap_behav.study.compare.reproduce` (what `snap-behav reproduce` runs) and shows "
            "the tables beside the paper's numbers.\n\n"
            "**The human side is SYNTHETIC** (the shipped cohorts from `synth-humans`, not real "
            "participants) and **the FEP plan is a stand-in** (the paper's floorplan is not "
            "public)."),
        new_code_cell(SETUP.format(name="reproduce")),
        new_code_cell(
            "from snap_behav.study.compare import reproduce\n\n"
            "N_AGENTS = 2 if SMALL else 100          # paper section 5: 100 agents per task\n"
            "TASKS = \"T1,T5\" if SMALL else None      # all five tasks at full settings\n"
            "FAST = {\"n_boot\": 200, \"formats\": (\"png\",)} if SMALL else None\n"
            "result = reproduce(OUT, n_agents=N_AGENTS, tasks=TASKS, seed=0, quiet=True,\n"
            "                   analysis_overrides=FAST)\n"
            "print(f\"{len(result.files)} files in {result.out}, {result.seconds:.1f} s\")"),
        new_markdown_cell("## Tables\nEvery table the analysis wrote, with the paper's values "
                          "in their own columns."),
        new_code_cell(
            "for csv in sorted((result.out / \"tables\").glob(\"*.csv\")):\n"
            "    display(Markdown(f\"### {csv.stem}\"))\n"
            "    display(pd.read_csv(csv))"),
        new_markdown_cell("## Trajectory figures (paper Figures 1 and 10)\nHumans red, agents "
                          "blue, the A* path dashed."),
        new_code_cell(
            "figures = sorted((result.out / \"figures\").glob(\"*.png\"))\n"
            "for png in figures[: 2 if SMALL else len(figures)]:\n"
            "    display(Markdown(f\"**{png.stem}**\"), Image(filename=str(png), width=700))"),
        new_markdown_cell("## The report\n`report.html` (self-contained) and `report.pdf` carry "
                          "the same content; `manifest.json` records seeds, parameters and input "
                          "hashes."),
        new_code_cell(
            "import json\n"
            "manifest = json.loads((result.out / \"manifest.json\").read_text())\n"
            "print(json.dumps({k: manifest[k] for k in (\"version\", \"seeds\", \"flags\")}, "
            "indent=1))\n"
            "assert manifest[\"flags\"][\"human_synthetic\"] is True"),
    ])


def subgoals_learning() -> nbformat.NotebookNode:
    return _nb("03_sr_subgoals_arr_learning", [
        new_markdown_cell(
            "# SR subgoals and ARR learning (paper Figures 4-5)\n\n"
            "Figure 4: subgoals from the successor representation (SR) with the paper's "
            "SR-entropy rule and with SR-options (Ramesh et al. 2019), on Four Room and "
            "DeepMind (k = 10 and 16, paper 3.4). Figure 5: how fast the incremental "
            "approximate reward representation (ARR) approaches the optimal one, per episode, "
            "with subgoal-directed exploration under each subgoal method."),
        new_code_cell(SETUP.format(name="subgoals")),
        new_code_cell(
            "import matplotlib.pyplot as plt\n"
            "import numpy as np\n\n"
            "from snap_behav.catalog import load_venue\n"
            "from snap_behav.cognition.subgoals import discover_subgoals\n"
            "from snap_behav.plots.base import draw_layout\n\n"
            "K = {\"fourroom\": 10, \"deepmind\": 16}   # paper 3.4\n"
            "fig, axes = plt.subplots(2, 2, figsize=(10, 9))\n"
            "for row, (name, k) in enumerate(K.items()):\n"
            "    venue = load_venue(name)\n"
            "    grid = venue.grid()\n"
            "    for col, method in enumerate((\"sr-options\", \"sr-entropy\")):\n"
            "        sg = discover_subgoals(grid, k, method=method, seed=0)\n"
            "        ax = draw_layout(venue.layout, axes[row, col])\n"
            "        ent = np.full(grid.free.shape, np.nan)\n"
            "        cells = grid.free_cells\n"
            "        ent[cells[:, 0], cells[:, 1]] = sg.entropy\n"
            "        x0, y0 = grid.origin\n"
            "        h, w = grid.free.shape\n"
            "        ax.imshow(ent, origin=\"lower\", cmap=\"viridis\", alpha=0.55, zorder=0.8,\n"
            "                  extent=(x0, x0 + w * grid.cell_size, y0, y0 + h * grid.cell_size))\n"
            "        ax.scatter(sg.xy[:, 0], sg.xy[:, 1], c=\"#d62728\", s=40, zorder=5,\n"
            "                   edgecolors=\"k\", label=f\"{len(sg)} subgoals\")\n"
            "        ax.set_title(f\"{name}: {method}\")\n"
            "        ax.legend(loc=\"upper right\", fontsize=7)\n"
            "fig.suptitle(\"Figure 4 (ours): subgoals over the SR entropy of each state\")\n"
            "fig.tight_layout()\n"
            "display(fig)   # snap_behav draws with the Agg backend: show figures explicitly\n"
            "plt.close(fig)"),
        new_markdown_cell(
            "SR-entropy picks, in each cluster, the state whose SR row is most spread out: "
            "states near doorways and corridor junctions, from which many states are reachable. "
            "SR-options picks the cluster's centre, which tends to sit inside rooms."),
        new_markdown_cell(
            "## Figure 5: incremental ARR vs the optimal ARR\n"
            "Algorithm 1 (the agent package's `incremental_log`): episodes of subgoal-directed "
            "exploration update the SR, the subgoals and the ARR; after each episode the MSE "
            "between the learnt ARR and the optimal one (true geodesic distances) is logged. "
            "Small settings run a few short episodes only."),
        new_code_cell(
            "from snap_behav.agent.incremental import IncrementalConfig, incremental_log\n"
            "from snap_behav.plots.agent import plot_arr_mse\n\n"
            "EPISODES, STEPS = (3, 300) if SMALL else (20, 3000)   # paper 3.3: 3000 steps\n"
            "logs = []\n"
            "for method in (\"sr-entropy\", \"sr-options\"):\n"
            "    cfg = IncrementalConfig(episodes=EPISODES, max_steps=STEPS, seed=0).updated(\n"
            "        k=10, method=method)   # the map's settings live in cfg.cogmap\n"
            "    logs.append(incremental_log(\"fourroom\", cfg).assign(run=method))\n"
            "log = pd.concat(logs, ignore_index=True)\n"
            "display(log.groupby(\"run\")[[\"arr_mse\", \"success\", \"length\"]].agg("
            "[\"first\", \"last\"]))\n"
            "ax = plot_arr_mse(log)\n"
            "ax.set_title(\"Figure 5 (ours): Four Room\")\n"
            "display(ax.figure)\n"
            "plt.close(ax.figure)"),
    ])


def bring_your_own() -> nbformat.NotebookNode:
    return _nb("02_bring_your_own_study", [
        new_markdown_cell(
            "# Bring your own study: import logs, then compare with SNAP agents\n\n"
            "Your experiment wrote one CSV per session (Unity-style: centimetres, milliseconds, "
            "y up). A column mapping says how its columns map onto ours; `import_logs` converts "
            "and validates them (every row accounted for), and `compare` simulates SNAP agents "
            "on the same tasks and writes tables, figures and the report.\n\n"
            "**Stand-in logs:** this notebook has no real logs to ship, so it writes the "
            "shipped SYNTHETIC cohort out as Unity-style CSVs first. Because those rows are "
            "generated, they are marked `synthetic = true` after the import; real logs stay "
            "`false`."),
        new_code_cell(SETUP.format(name="byo")),
        new_code_cell(
            "from snap_behav.catalog import load_venue\n"
            "from snap_behav.humans.synthetic import synth_cohort\n\n"
            "venue = load_venue(\"deepmind\")\n"
            "N_PEOPLE = 4 if SMALL else 27\n"
            "TASKS = \"T1,T3\" if SMALL else None\n"
            "cohort, _ = synth_cohort(venue, n=N_PEOPLE, seed=7, tasks=TASKS)\n"
            "logs = OUT / \"logs\"\n"
            "logs.mkdir(parents=True, exist_ok=True)\n"
            "for subject, g in cohort.groupby(\"subject\"):\n"
            "    pd.DataFrame({\"participant\": g.subject, \"task\": g.task, \"trial\": g.trial,\n"
            "                  \"time_ms\": (g.t * 1000).round(1),\n"
            "                  \"pos_x\": (g.x * 100).round(2), \"pos_y\": 170.0,\n"
            "                  \"pos_z\": (g.y * 100).round(2)}\n"
            "                 ).to_csv(logs / f\"{subject}.csv\", index=False)\n"
            "print(sorted(p.name for p in logs.iterdir()))\n"
            "print((logs / \"P01.csv\").read_text().splitlines()[:3])"),
        new_markdown_cell("## Import with the `unity` mapping preset\nCopy "
                          "`snap_behav/humans/presets/unity.yaml` and change column names or "
                          "units to match your logger."),
        new_code_cell(
            "from snap_behav.humans.importer import import_logs, write_import\n\n"
            "imported = import_logs([str(logs / \"*.csv\")], venue, \"unity\", "
            "on_error=\"quarantine\")\n"
            "print(imported.report[\"totals\"])\n"
            "samples = imported.samples.assign(synthetic=True)      # stand-in logs: generated\n"
            "trials = imported.trials.assign(synthetic=True)\n"
            "imported.samples, imported.trials = samples, trials\n"
            "paths = write_import(imported, OUT / \"humans.parquet\")\n"
            "samples.head()"),
        new_markdown_cell("## Compare with SNAP agents\nThe same call as `snap-behav compare "
                          "--layout deepmind --humans humans.parquet --out results/`."),
        new_code_cell(
            "from snap_behav.study.compare import compare\n\n"
            "result = compare(\"deepmind\", [OUT / \"humans.parquet\"], OUT / \"results\",\n"
            "                 n_agents=3 if SMALL else 100, tasks=TASKS, seed=0, quiet=True,\n"
            "                 analysis_overrides={\"n_boot\": 200} if SMALL else None)\n"
            "print(f\"{len(result.files)} files, {result.seconds:.1f} s\")\n"
            "display(pd.read_csv(result.out / \"tables\" / \"table2_path_length.csv\"))"),
        new_code_cell(
            "png = result.out / \"figures\" / \"trajectories_deepmind.png\"\n"
            "display(Image(filename=str(png), width=800))\n"
            "print(\"report:\", result.out / \"report.html\")"),
    ])


def magellan() -> nbformat.NotebookNode:
    return _nb("04_magellan_real_humans", [
        new_markdown_cell(
            "# MAGELLAN: real people, real trajectories\n\n"
            "Manning et al. (2014) had participants drive a taxi through virtual towns and "
            "deliver passengers to named stores. Four participants and all eight towns ship "
            "with snap-behav (MIT licence, `data/magellan/`). Each town is a layout, each "
            "delivery a task and each seek trip a trial; the SNAP agent starts where each trip "
            "started. These humans are **real**, not synthetic. The metres-per-block scale is "
            "not given: the comparison states 10 m per block (so the agent's 1 m state grid "
            "stays the size of the paper's layouts); the ratios are scale-free."),
        new_code_cell(SETUP.format(name="magellan")),
        new_code_cell(
            "from snap_behav.humans.magellan import load_magellan\n"
            "from snap_behav.study.magellan import MAGELLAN_BLOCK_M\n\n"
            "venues, samples = load_magellan(block_m=MAGELLAN_BLOCK_M)\n"
            "trips = samples.groupby([\"subject\", \"layout\", \"task\"]).ngroups\n"
            "print(f\"{samples.subject.nunique()} participants, {trips} seek trips, \"\n"
            "      f\"{len(venues)} towns; synthetic: {bool(samples.synthetic.any())}\")\n"
            "samples.groupby(\"subject\").agg(samples=(\"t\", \"size\"), "
            "towns=(\"layout\", \"nunique\"))"),
        new_markdown_cell("## Humans vs SNAP agents vs the shortest street path\nSmall "
                          "settings: one town, two deliveries, one agent per trip (the full "
                          "run: 8 towns, 15 deliveries, 5 agents per trip)."),
        new_code_cell(
            "from snap_behav.study.magellan import reproduce_magellan\n\n"
            "kw = dict(towns=\"A\", tasks=\"D02,D03\", n_agents=1,\n"
            "          analysis_overrides={\"n_boot\": 200}) if SMALL else {}\n"
            "result = reproduce_magellan(OUT / \"report\", seed=0, quiet=True, **kw)\n"
            "print(f\"{len(result.files)} files, {result.seconds:.1f} s\")\n"
            "display(pd.read_csv(result.out / \"tables\" / \"magellan_street_paths.csv\"))"),
        new_code_cell(
            "trips = pd.read_csv(result.out / \"tables\" / \"magellan_trips.csv\")\n"
            "trips.head(10)"),
    ])


NOTEBOOKS = {
    "01_reproduce_tables.ipynb": reproduce_tables,
    "02_bring_your_own_study.ipynb": bring_your_own,
    "03_sr_subgoals_arr_learning.ipynb": subgoals_learning,
    "04_magellan_real_humans.ipynb": magellan,
}


def build(folder: Path = HERE) -> dict[str, str]:
    """The notebooks' JSON text by file name (what :func:`main` writes)."""
    return {name: nbformat.writes(fn(), version=4) for name, fn in NOTEBOOKS.items()}


def main(argv: list[str] | None = None) -> int:
    for name, text in build().items():
        (HERE / name).write_text(text, encoding="utf-8")
        print(HERE / name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
