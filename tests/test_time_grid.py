"""The time grid and load jumps: t_k = t_start + k·dt computed from k (the last node exactly t_end), and a
rectangular pulse whose ends fall on time nodes delivers its exact impulse with every scheme."""

from pathlib import Path

import numpy as np
import pytest

import reissner
from reissner.model.library import flying_beam
from reissner.model.timefunctions import RectangularPulse

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_a_pulse_is_the_mean_of_its_limits_at_a_jump_and_each_limit_on_request():
    p = RectangularPulse(1.0, 2.0, value=3.0)
    t = np.array([0.5, 1.0, 1.5, 2.0, 2.5])
    np.testing.assert_array_equal(p(t), [0.0, 1.5, 3.0, 1.5, 0.0])
    np.testing.assert_array_equal(p.limit(t, -1), [0.0, 0.0, 3.0, 3.0, 0.0])
    np.testing.assert_array_equal(p.limit(t, +1), [0.0, 3.0, 3.0, 0.0, 0.0])
    np.testing.assert_array_equal(p.limit(t, 0), p(t))


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.025])
@pytest.mark.parametrize(
    "scheme", ["trapezoidal", "newmark", "hht", "generalized-alpha", "energy-conserving", "midpoint"]
)
def test_the_flying_beam_receives_the_exact_impulse_of_its_pulse(scheme, dt):
    """F = (8, 0) N for 2.5 s: P = (20, 0) kg m/s after the pulse, whichever side of the node at 2.5 s the
    round-off of a summed time would have put it (the end-point rules sampled it on one side: ±½ΔtF)."""
    r = reissner.simulate(flying_beam(10), scheme, dt=dt, t_end=3.0)
    after = r.time > 2.5
    assert np.abs(r.momentum_x[after] - 20.0).max() <= 1e-12 * 20.0
    assert np.abs(r.momentum_y[after]).max() <= 1e-12 * 20.0


def test_the_time_axis_is_on_the_grid_and_ends_at_t_end():
    r = reissner.simulate(flying_beam(6), "energy-conserving", dt=0.1, t_end=15.0)
    k = np.arange(r.time.size)
    np.testing.assert_array_equal(r.time, np.where(k == k[-1], 15.0, 0.1 * k))
    short = reissner.simulate(flying_beam(6), "energy-conserving", dt=0.1, t_end=1.05)
    assert short.time[-1] == 1.05 and short.time[-2] == 0.1 * 10


@pytest.mark.parametrize("file", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_every_example_selects_by_time(file, tmp_path):
    """``ds.sel(time=t_end)`` and ``ds.sel(time=k·dt)`` find their records in every example's results."""
    pytest.importorskip("xarray")
    mf = reissner.load_model(EXAMPLES / file)
    a = mf.analysis
    if a.kind != "dynamic":
        pytest.skip("a static analysis has no time axis")
    t_end = min(a.t_end, a.t_start + 20 * a.dt) if hasattr(a, "t_start") else min(a.t_end, 20 * a.dt)
    mf = reissner.load_model(EXAMPLES / file, overrides={"t_end": t_end})
    a = mf.analysis
    r = reissner.simulate(
        mf.model, a.make_integrator(), dt=a.dt, t_end=a.t_end, newton=a.newton_options(), save_every=1
    )
    ds = r.to_xarray()
    assert float(ds.sel(time=a.t_end).time) == a.t_end
    for k in (1, 7, int(round((a.t_end - r.time[0]) / a.dt)) - 1):
        t = r.time[0] + k * a.dt
        assert float(ds.sel(time=t).time) == t
