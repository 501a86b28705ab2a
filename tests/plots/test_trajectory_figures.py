"""Trajectory, distribution and departure figures: they draw, label synthetic data, save."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from snap_behav.analysis.metrics import reference_paths, trial_metrics  # noqa: E402
from snap_behav.analysis.testing import noisy_walks  # noqa: E402
from snap_behav.catalog import load_venue  # noqa: E402
from snap_behav.plots.base import SYNTHETIC_NOTE, save_figure  # noqa: E402
from snap_behav.plots.departures import departure_figure, plot_departures  # noqa: E402
from snap_behav.plots.distributions import distribution_figure, plot_distribution  # noqa: E402
from snap_behav.plots.trajectories import (  # noqa: E402
    path_alpha,
    plot_trajectories,
    trajectory_figure,
)


@pytest.fixture(scope="module")
def data():
    v = load_venue("deepmind")
    s = pd.concat([noisy_walks(v, 4, source="agent", noise=0.1, seed=1),
                   noisy_walks(v, 4, source="human", noise=0.3, detour_share=0.5, seed=2)])
    m = trial_metrics(s, {"deepmind": v})
    return v, s, m, reference_paths(m, {"deepmind": v})


def _texts(fig) -> str:
    parts = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:
        parts.append(fig._suptitle.get_text())
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg:
            parts += [t.get_text() for t in leg.get_texts()]
    for leg in fig.legends:
        parts += [t.get_text() for t in leg.get_texts()]
    return " ".join(parts)


def test_alpha_falls_with_the_number_of_paths():
    assert path_alpha(1) > path_alpha(10) > path_alpha(100) >= 0.06
    assert path_alpha(1) <= 0.9


def test_panel_functions_take_and_return_ax(data):
    v, s, m, refs = data
    fig, axes = plt.subplots(1, 3)
    t5 = v.task("T5")
    assert plot_trajectories(v, t5, s[s.task == "T5"], axes[0],
                             reference=refs[("deepmind", "T5")]) is axes[0]
    assert plot_distribution(m, "path_length_m", axes[1]) is axes[1]
    assert plot_departures(m, v, t5, axes[2]) is axes[2]
    # one line collection per source, red humans under blue agents
    cols = [c for c in axes[0].collections if c.get_label().startswith(("human", "agent"))]
    assert [c.get_label().split()[0] for c in cols] == ["human", "agent"]
    plt.close(fig)


def test_figures_label_synthetic_humans_and_save_deterministically(data, tmp_path):
    v, s, m, refs = data
    fig = trajectory_figure(s, v, references=refs)
    assert len([a for a in fig.axes if a.has_data()]) == 5
    assert SYNTHETIC_NOTE in _texts(fig) and "SYNTHETIC" in _texts(fig)
    a = save_figure(fig, tmp_path / "a.png")
    b = save_figure(fig, tmp_path / "b.png")
    assert a.read_bytes() == b.read_bytes()
    for fmt in ("svg", "pdf"):
        assert save_figure(fig, tmp_path / f"f.{fmt}").stat().st_size > 1000
    plt.close(fig)
    for f in (distribution_figure(m), departure_figure(m, v, references=refs)):
        assert SYNTHETIC_NOTE in _texts(f)
        plt.close(f)


def test_real_humans_are_not_labelled_synthetic(data):
    v, s, m, refs = data
    real = s.assign(synthetic=False)
    fig = trajectory_figure(real, v, references=refs)
    assert "SYNTHETIC" not in _texts(fig)
    plt.close(fig)
