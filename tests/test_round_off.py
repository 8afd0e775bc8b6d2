"""Newton's convergence test against the round-off actually made (docs/robustness.md, "The convergence
test"): the energy-exact schemes conserve energy to round-off with the default rtol, the dissipative ones
keep their per-step energy identity to round-off, a tolerance below round-off still converges, and the
floor the residual reports is its round-off (above the level where Newton stalls, below rtol·F)."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import reissner
from reissner.assembly import Assembly
from reissner.integrators import State, make_integrator
from reissner.io import load_model
from reissner.model.library import flying_beam, seed_four_bar
from reissner.solvers.newton import NewtonOptions

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
ENERGY_EXACT = ["energy-conserving", "energy-momentum"]


def drift(result: reissner.Result, after: float = 0.0) -> float:
    """max |E − E(after)| over the records from ``after`` on, relative to the run's energy scale."""
    k = result.time >= after - 1e-12
    E = result.energy_total[k]
    return float(np.abs(E - E[0]).max()) / result.energy_scale


def hinged_two_link() -> reissner.Model:
    """Two flexible links (1 m, 4 elements each) joined by a hinge, free, thrown spinning: no load."""
    sec = reissner.Section(EA=1e5, GA=1e5, EI=50.0, rhoA=1.0, rhoI=0.05)
    m = reissner.Model("hinged two-link free flight")
    a = m.add_member((0.0, 0.0), (1.0, 0.0), 4, sec, "a")
    m.add_member((1.0, 0.0), (1.5, 0.8), 4, sec, "b", start_node=m.add_hinge(a.end))
    for n in range(m.n_nodes):
        x, y = m.reference_positions[n]
        m.set_initial_velocity(n, vx=1.0 - 3.0 * y, vy=2.0 + 3.0 * x, omega=3.0)
    return m


@pytest.mark.parametrize("scheme", ENERGY_EXACT)
def test_the_flying_spaghetti_example_conserves_energy_to_round_off(scheme):
    """The example's model and settings (10 elements, Δt = 0.1, rtol 1e-10): after the pulse E stays
    within 1e-13 of the energy scale (it drifted 8e-11 when Newton stopped at rtol·F)."""
    mf = load_model(EXAMPLES / "flying_spaghetti.toml")
    a = mf.analysis
    r = reissner.simulate(
        mf.model, scheme, dt=a.dt, t_end=a.t_end, newton=NewtonOptions(**a.newton), save_every=1
    )
    assert drift(r, after=2.5) <= 1e-13
    assert np.abs(r.energy_balance_residual).max() <= 1e-13 * r.energy_scale


@pytest.mark.parametrize("scheme", ENERGY_EXACT)
def test_the_four_bar_under_gravity_conserves_energy_to_round_off(scheme):
    r = reissner.simulate(seed_four_bar(10), scheme, dt=1e-3, t_end=0.5, save_every=10)
    assert drift(r) <= 1e-13


@pytest.mark.parametrize("scheme", ENERGY_EXACT)
def test_a_hinged_two_link_in_free_flight_conserves_energy_to_round_off(scheme):
    r = reissner.simulate(hinged_two_link(), scheme, dt=0.01, t_end=3.0, save_every=10)
    assert drift(r) <= 1e-13
    assert r.energy_scale > 1.0  # it moves


def random_bent_beam(seed: int, n: int) -> reissner.Model:
    """A free beam through n + 1 random nodes (a bent polyline), random velocities and spins."""
    rng = np.random.default_rng(seed)
    sec = reissner.Section(EA=2e4, GA=1e4, EI=30.0, rhoA=1.0, rhoI=0.02)
    m = reissner.Model("random bent beam")
    pts = np.cumsum(np.c_[rng.uniform(0.3, 0.7, n + 1), rng.uniform(-0.3, 0.3, n + 1)], axis=0)
    start = None
    for k in range(n):
        seg = m.add_member(pts[k], pts[k + 1], 1, sec, f"s{k}", start_node=start)
        start = seg.end
    for node in range(m.n_nodes):
        vx, vy, w = rng.normal(0.0, [2.0, 2.0, 4.0])
        m.set_initial_velocity(node, vx=vx, vy=vy, omega=w)
    return m


@pytest.mark.parametrize("scheme", ["energy-decaying", "energy-decaying-2"])
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n=st.integers(2, 8), k=st.sampled_from([0, 1, 2]))
def test_dissipative_schemes_keep_their_energy_identity_to_round_off(scheme, seed, n, k):
    """E_{n+1} − E_n = W − D each step to 1e-13 of the energy scale on random bent beams (ED2 to 1e-12:
    its unknowns are the positions, so its velocities are resolved to ε|q|/Δt only, and its energy test
    allows that round-off; docs/robustness.md, "Small loads"). Δt from 1e-3 (ED) or 1e-2 (ED2)."""
    dt = (1e-3, 1e-2, 5e-2)[k] if scheme == "energy-decaying" else (1e-2, 2e-2, 5e-2)[k]
    integ = make_integrator(scheme, alpha=0.1, beta=0.1)
    r = reissner.simulate(random_bent_beam(seed, n), integ, dt=dt, t_end=10 * dt, save_every=1)
    assert r.dissipation[-1] > 0.0
    tol = 1e-13 if scheme == "energy-decaying" else 1e-12
    assert np.abs(np.diff(r.energy_balance_residual)).max() <= tol * r.energy_scale


@pytest.mark.parametrize("scheme", ["energy-conserving", "midpoint", "newmark", "energy-momentum"])
def test_a_tolerance_below_round_off_converges_at_the_floor(scheme):
    """rtol 1e-16 is below what the sums can resolve: Newton stops at the residual's round-off (the
    floor, or a correction at round-off), in a few iterations, and never fails."""
    r = reissner.simulate(flying_beam(100), scheme, dt=0.01, t_end=0.5, newton=NewtonOptions(rtol=1e-16))
    assert r.status == "completed"
    assert r.info["newton_iterations_max"] <= 6


@pytest.mark.parametrize("scheme", ["energy-conserving", "midpoint", "newmark", "energy-momentum"])
def test_the_floor_is_the_round_off_of_the_residual(scheme):
    """The floor each evaluation reports (c[4]) is the residual's round-off: a Newton asked for rtol 1e-30
    stops on it in a few iterations (so it lies above the level where the residual stalls), within 100 of
    the smallest residual reached (it is not a bound orders of magnitude above the round-off), and far
    below rtol·F at the default rtol on the flying beam at 1 000 elements, where the former estimate
    (8ε max(EA, GA, EI/L²)/L_min (|x| + ℓ)) exceeded rtol·F."""
    model = flying_beam(1000)
    asm = Assembly(model)
    integ = make_integrator(scheme)
    state = integ.init(asm, State(0.0, asm.q0.copy(), np.zeros(asm.n_dofs)))
    state = State(state.t, state.q, state.v + 1.0, state.extra)  # moving: the unknowns' terms count
    past = NewtonOptions(rtol=1e-30, xtol=1e-30, max_iterations=8, continuation=False)
    _, info = integ.step(asm, state, 0.01, past)
    runner = next(r for k, r in asm._step_runners.items() if k[3] == past)
    res = info.newton.residuals
    floor, scale = float(runner.c[4]), float(runner.c[7])
    assert info.newton.iterations <= 6
    assert res[-1] <= floor <= 1e-2 * 1e-10 * scale
    assert floor <= 100.0 * min(res)
