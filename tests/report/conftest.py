"""Fixtures of the report tests: a hand-made analysis folder (tables + figures) and its Report."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import pytest

from snap_behav.catalog import load_venue
from snap_behav.plots.base import save_figure
from snap_behav.plots.layout import plot_task
from snap_behav.report.build import build_report
from snap_behav.report.manifest import InputRecord, Manifest

EVIL = "<script>alert(1)</script>"


def make_analysis_dir(folder: Path, n_figures: int = 2) -> Path:
    """A folder shaped like run_analysis's output: tables/*.csv and figures/*.png."""
    venue = load_venue("fourroom")
    (folder / "tables").mkdir(parents=True)
    (folder / "figures").mkdir(parents=True)
    pd.DataFrame({"layout": ["fourroom"] * 2, "task": ["T1", "T1"],
                  "source": ["human", "agent"], "subject": [EVIL, "agent-000"],
                  "mean_m": [18.1234, 17.5], "paper": ["18.12 ± 5.63", "–"]}
                 ).to_csv(folder / "tables" / "table2_path_length.csv", index=False)
    pd.DataFrame({"task": ["T1"], "welch_p": [0.000123], "cohen_d": [0.52]}
                 ).to_csv(folder / "tables" / "stats_per_task.csv", index=False)
    for i in range(n_figures):
        fig, ax = plt.subplots(figsize=(4, 4))
        plot_task(venue, venue.tasks[0], ax)
        ax.set_title(f"stand-in figure {i}")
        save_figure(fig, folder / "figures" / f"trajectories_{i}.png", dpi=60)
        plt.close(fig)
    return folder


@pytest.fixture
def report_factory(tmp_path):
    """Build a Report over a hand-made analysis folder; the human ids include an XSS probe."""
    def factory(n_figures: int = 2, synthetic: bool = True):
        adir = make_analysis_dir(tmp_path / f"analysis{n_figures}{synthetic}", n_figures)
        venue = load_venue("fourroom")
        src = tmp_path / "humans.bin"
        src.write_bytes(b"stand-in")
        manifest = Manifest(
            command="snap-behav compare --layout fourroom", seeds={"seed": 3},
            parameters={"n_agents": 2}, flags={"human_synthetic": synthetic},
            inputs=(InputRecord.from_file("humans", src, synthetic=synthetic,
                                          note=f"participant {EVIL}"),))
        return build_report(title="Test report", manifest=manifest, analysis_dir=adir,
                            layouts=[venue.layout], human_synthetic=synthetic,
                            methods=[("Run", {"seed": 3, "label": EVIL})],
                            summary=[f"one subject is called {EVIL}"])
    return factory
