"""Figures and animation are written for dynamic and static results."""

from __future__ import annotations

from pathlib import Path

import pytest

import reissner.io as rio
from reissner.analysis import simulate, solve_static
from reissner.io.dataset import result_to_dataset, static_to_dataset
from reissner.plotting import animate, plot_all
from reissner.plotting.figures import snapshot_indices

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.fixture(scope="module")
def dynamic_ds():
    mf = rio.load_model(EXAMPLES / "flying_spaghetti.toml")
    result = simulate(mf.model, "energy-conserving", dt=0.1, t_end=3.0)
    return result_to_dataset(result, attrs={"plot_nodes": [0, 10], "loaded_nodes": [0]})


def test_dynamic_figures(dynamic_ds, tmp_path):
    paths = plot_all(dynamic_ds, tmp_path, snapshot_times=[0, 1, 2, 3])
    assert sorted(p.name for p in paths) == sorted(
        ["energy.png", "momentum.png", "displacements.png", "resultants.png", "shapes.png"]
    )
    for p in paths:
        assert p.stat().st_size > 10_000


def test_static_figures_and_gif(tmp_path):
    mf = rio.load_model(EXAMPLES / "rollup.toml")
    ds = static_to_dataset(solve_static(mf.model, n_steps=4), mf.model)
    paths = plot_all(ds, tmp_path)
    assert {p.name for p in paths} == {"shapes.png", "displacements.png", "resultants.png"}
    gif = animate(ds, tmp_path / "a.gif", max_frames=5)
    assert gif.stat().st_size > 1000


def test_snapshot_indices(dynamic_ds):
    assert snapshot_indices(dynamic_ds, [0.0, 1.0, 1.04, 99.0]) == [0, 10]
    assert len(snapshot_indices(dynamic_ds, None, 4)) == 4


def test_animation_format_is_checked(dynamic_ds, tmp_path):
    with pytest.raises(ValueError, match=".gif or .mp4"):
        animate(dynamic_ds, tmp_path / "a.avi")


def test_round_off_resultants_are_not_drawn_as_signal(tmp_path):
    """The four-bar's weightless hinged rocker is a two-force member: its Q and M are round-off of the stiff
    section (about 1e-6 N and 1e-14 N m against N of a few N) and are stated, not drawn; the flexible
    coupler's are drawn."""
    from reissner.model.library import seed_four_bar
    from reissner.plotting.figures import negligible_resultants, plot_resultants

    model = seed_four_bar(4)
    ds = result_to_dataset(simulate(model, "energy-conserving", dt=2e-3, t_end=0.05), model=model)
    rocker, coupler = model.member("rocker").elements[0], model.member("coupler").elements[0]
    hidden = negligible_resultants(ds, rocker)
    assert set(hidden) == {"Q", "M"} and hidden["Q"] < 1e-4 and hidden["M"] < 1e-10
    assert negligible_resultants(ds, coupler) == {}
    path = plot_resultants(ds, tmp_path / "resultants.png", [coupler, rocker])
    assert path.stat().st_size > 10_000
