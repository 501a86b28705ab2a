"""The agent's BVC rays on a finer raster (EnvConfig.bvc_resolution): closer to the true walls
in a plan turned off the grid's axes, and the default of the simulated agent."""

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString

from snap_behav.agent.simulate import SimConfig
from snap_behav.agent.world import EnvConfig, NavWorld
from snap_behav.catalog import load_venue
from snap_behav.layouts.transform import moved


def _exact_rays(area, xy, angles, max_range):
    """Distance to the free area's boundary along each ray (shapely), capped."""
    out = np.full((len(xy), len(angles)), max_range)
    edge = area.boundary
    for i, p in enumerate(xy):
        for j, a in enumerate(angles):
            q = p + max_range * np.array([np.cos(a), np.sin(a)])
            hit = LineString([tuple(p), tuple(q)]).intersection(edge)
            if not hit.is_empty:
                out[i, j] = min(max_range, shapely.distance(shapely.Point(p), hit))
    return out


@pytest.fixture(scope="module")
def turned():
    venue = load_venue("fourroom")
    layout, _ = moved(venue.layout, offset=(300.0, -200.0), rotation_deg=-52.0)
    return layout


def test_finer_raster_rays_are_closer_to_the_walls_of_a_turned_plan(turned):
    coarse = NavWorld(turned, EnvConfig(bvc_resolution=1.0), cache=False)
    fine = NavWorld(turned, EnvConfig(bvc_resolution=0.25), cache=False)
    rng = np.random.default_rng(0)
    xy = coarse.random_free_points(rng, rng.choice(coarse.grid.n_free, 40))
    xy = xy[[turned.free_area.contains(shapely.Point(p)) for p in xy]]
    angles = fine.bvc_field.bvc.ray_angles
    truth = _exact_rays(turned.free_area, xy, angles, 6.0)
    err = {}
    for name, w in (("coarse", coarse), ("fine", fine)):
        rays = np.minimum(w.bvc_field.rays_at(xy), 6.0)
        err[name] = float(np.median(np.abs(rays - truth)))
    assert err["fine"] < 0.5 * err["coarse"], err
    assert err["fine"] < 0.25


def test_the_simulated_agent_casts_its_bvc_rays_on_the_fine_raster():
    assert SimConfig().env.bvc_resolution == 0.25
    assert EnvConfig().bvc_resolution == 1.0  # training: what the shipped controller learnt on
    with pytest.raises(ValueError, match="bvc_resolution"):
        EnvConfig(bvc_resolution=0.0)
