"""optimise.seeds: the shipped start points, how they move to another speed, and the start list."""

import json

import numpy as np
import pytest

from optimise import seeds
from optimise.layout import GaitLayout
from optimise.parameters import DEFAULT_ROBOT


@pytest.mark.parametrize("gait", [1, 2])
def test_shipped_seeds_fit_their_layout_and_lie_inside_its_bounds(gait):
    layout = GaitLayout.for_gait(gait)
    shipped = seeds.load_seeds(layout)
    assert len(shipped) >= 10
    assert all(round(v * 20) == v * 20 for v in shipped)  # every 0.05 m/s
    for p in shipped.values():
        assert p.shape == (layout.n_params,)
        assert np.all(p >= layout.lower - 1e-12) and np.all(p <= layout.upper + 1e-12)
    grids = seeds.load_seed_grids(layout)
    assert set(grids) <= set(shipped)
    assert all(n % 2 == 1 for g in grids.values() for n in g)


def test_seeds_of_another_layout_are_not_served():
    other = GaitLayout.for_gait(1, n_ss=6)
    assert seeds.load_seeds(other) == {}


def test_rescaling_keeps_the_geometry_and_scales_the_rates():
    layout = GaitLayout.for_gait(2)
    shipped = seeds.load_seeds(layout)
    v = sorted(shipped)[len(shipped) // 2]
    p = shipped[v]
    q = seeds.rescale_to_speed(layout, p, v, 2 * v)
    rates = [layout.slices[n] for n in ("ds_end_rates", "ss_end_rates")]
    for sl in layout.slices.values():
        if sl in rates:
            np.testing.assert_allclose(q[sl], 2 * p[sl])
        else:
            np.testing.assert_array_equal(q[sl], p[sl])
    assert not np.shares_memory(p, q)


def test_a_cold_start_tries_the_two_nearest_seeds_then_the_nominal_walk():
    layout = GaitLayout.for_gait(1)
    starts = seeds.start_points(DEFAULT_ROBOT, layout, 0.52)
    labels = [label for label, _, _ in starts]
    assert labels == ["shipped seed at 0.50 m/s", "shipped seed at 0.55 m/s", "nominal walk"]
    assert all(p.shape == (layout.n_params,) and np.all(np.isfinite(p)) for _, p, _ in starts)


def test_a_cold_start_on_other_knots_starts_from_the_seeds_moved_onto_them():
    from optimise.trajectory import reknot

    layout = GaitLayout.for_gait(1, n_ss=6, n_ds=3)
    starts = seeds.start_points(DEFAULT_ROBOT, layout, 0.52)
    labels = [label for label, _, _ in starts]
    assert labels == ["shipped seed at 0.50 m/s", "shipped seed at 0.55 m/s", "nominal walk"]
    assert all(p.shape == (layout.n_params,) and np.all(np.isfinite(p)) for _, p, _ in starts)
    shipped = GaitLayout.for_gait(1)
    np.testing.assert_allclose(
        starts[0][1], seeds.rescale_to_speed(
            layout, reknot(DEFAULT_ROBOT, shipped, seeds.load_seeds(shipped)[0.5], 0.5, layout),
            0.5, 0.52))


def test_written_seeds_read_back(tmp_path):
    layout = GaitLayout.for_gait(1)
    p = seeds.load_seeds(layout)[0.5]
    path = seeds.write_seeds(1, layout, {0.5: p}, tmp_path / "gait1.json", grids={0.5: (21, 61)})
    doc = json.loads(path.read_text())
    assert doc["P_names"] == list(layout.entry_names) and doc["grids"] == {"0.50": [21, 61]}
    np.testing.assert_array_equal(doc["seeds"]["0.50"], p)
