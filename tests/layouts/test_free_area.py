"""A closed door seals its wall gap on a turned plan (Layout.sealed_free_area): the exact
geodesic, and the reference length every trip is measured against, must not pass through a
closed door by a floating-point crack."""

import numpy as np
import pytest

from snap_behav.catalog import load_venue
from snap_behav.spatial.grid import rasterize
from snap_behav.spatial.paths import shortest_path
from snap_behav.spatial.visibility import geodesic_to_disc


@pytest.fixture(scope="module")
def turned_hall():
    # a stranger's plan (session 13): turned 37 deg, door1 and door3 closed at test time left a
    # crack thinner than 1 mm through their walls, and D1's shortest way ran through door1
    return load_venue("gen:hall:7902:37")


def test_the_exact_shortest_way_goes_round_a_closed_door_on_a_turned_plan(turned_hall):
    for task in (t for t in turned_hall.tasks if t.kind == "detour"):
        test = task.test_layout(turned_hall.layout)
        exact = float(geodesic_to_disc(test.sealed_free_area, np.array([task.start]),
                                       task.goal, task.goal_radius)[0])
        grid = shortest_path(rasterize(test), task.start, task.goal)[1]
        # the exact way is never much shorter than the 8-connected grid's (which cannot pass a
        # sub-millimetre crack); through the closed door it was 0.34 x
        assert exact >= 0.8 * (grid - task.goal_radius - 1.0), (task.id, exact, grid)



def test_the_reference_length_of_a_trip_goes_round_the_closed_door(turned_hall):
    from snap_behav.analysis.reference import ReferenceCache

    ref = ReferenceCache({turned_hall.name: turned_hall})
    for task in (t for t in turned_hall.tasks if t.kind == "detour"):
        d = float(ref.geodesic(turned_hall.name, task.id, np.array([task.start]))[0])
        assert d > 50.0, (task.id, d)  # 23.9 / 23.0 m through the closed door before


def test_sealing_changes_only_the_cracks(turned_hall):
    # the sealed area differs from the free area by less than a square centimetre, and not at
    # all on an axis-aligned plan
    for task in turned_hall.tasks:
        test = task.test_layout(turned_hall.layout)
        assert test.free_area.area - test.sealed_free_area.area < 1e-4
    dm = load_venue("deepmind")
    t3 = dm.task("T3").test_layout(dm.layout)
    assert t3.sealed_free_area.equals(t3.free_area)
