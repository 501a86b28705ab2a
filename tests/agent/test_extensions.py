"""The paper's planner (3.5) and the named extensions beyond it (issue 13)."""

import math

import pandas as pd
import pytest

from snap_behav.agent.planner import EXTENSIONS, KEPT, PlannerConfig
from snap_behav.agent.simulate import failing_tasks, failure_warning


def test_paper_planner_has_every_extension_off_and_the_default_only_the_kept_ones():
    assert PlannerConfig.paper().extensions_on() == ()
    assert set(PlannerConfig().extensions_on()) == set(KEPT)
    assert set(KEPT) < set(EXTENSIONS)
    p = PlannerConfig.paper()
    assert p.switch_off == p.switch_on  # one threshold
    assert p.retry_clear is None and p.route_slack is None and not p.route_aim
    assert p.boundary_radius == 0.0 and p.max_detour is None and p.dwell_radius is None
    assert not p.bridge


@pytest.mark.parametrize("name", sorted(EXTENSIONS))
def test_without_and_with_switch_exactly_one_extension(name):
    base = set(PlannerConfig().extensions_on())
    assert set(PlannerConfig().without(name).extensions_on()) == base - {name}
    assert set(PlannerConfig().with_extensions(name).extensions_on()) == base | {name}
    assert set(PlannerConfig.paper().with_extensions(name).extensions_on()) == {name}
    assert EXTENSIONS[name].rationale


def test_unknown_extension_is_refused():
    with pytest.raises(ValueError, match="unknown planner extension 'teleport'"):
        PlannerConfig().without("teleport")


def _trials(reached):
    return pd.DataFrame({"layout": "L", "source": "agent", "task": [t for t, _ in reached],
                         "reached_goal": [r for _, r in reached]})


def test_failing_tasks_names_each_task_under_95_percent():
    rows = [("T1", True)] * 20 + [("T2", True)] * 19 + [("T2", False)] + \
        [("T3", True)] * 18 + [("T3", False)] * 2
    bad = failing_tasks(_trials(rows))
    assert bad["task"].tolist() == ["T3"]  # 19/20 = 95 % is not below 95 %
    assert math.isclose(bad["reached"].iloc[0], 0.9)
    line = failure_warning(_trials(rows))
    assert line.startswith("warning:") and "L T3 90% of 20" in line and "T2" not in line
    assert failure_warning(_trials([("T1", True)] * 5)) is None
