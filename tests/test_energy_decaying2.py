"""Second-order energy-decaying scheme (docs/theory.md §4b): tangent, energy identity and decay, spectral
properties from the code, time order, and the flying beam against ED."""

import numpy as np
import pytest

import reissner
from reissner.analysis.spectral import rho_infinity, spectral_properties
from reissner.assembly import Assembly
from reissner.integrators import EnergyDecaying2, State, make_integrator
from reissner.model.library import flying_beam
from test_element_kernel import central_fd_jacobian, relative_error
from test_energy_momentum import free_free_case
from test_flying_beam import order_case  # noqa: F401  (module fixture: the Core order-test case)

from conftest import random_configuration, random_model

T_PULSE = 2.5
TIGHT = reissner.NewtonOptions(rtol=1e-13)


@pytest.mark.parametrize("alpha, beta", [(0.1, 0.07), (0.0, 0.2), (0.125, 0.0)])
def test_stage_system_tangent_matches_central_differences(rng, alpha, beta):
    """The 2n tangent (EC tangents of both half-steps, stress couplings through δS, stage masses with a
    lumped mass) against central differences, with supports."""
    model = random_model(rng, n_elements=5)
    model.fix(0, ("x", "theta"))
    model.add_point_mass(3, mass=0.7, rotary_inertia=0.2)
    asm = Assembly(model)
    integ = EnergyDecaying2(alpha, beta)
    system, _ = integ.stage_system(asm)
    for _ in range(2):
        qn = random_configuration(rng, model)
        qn[asm.fixed] = model.initial_state()[0][asm.fixed]
        vn = np.zeros_like(qn)
        vn[asm.free] = rng.normal(0, 1.0, asm.free.size)
        fun = integ.residual(asm, State(0.0, qn, vn), dt=0.07)
        X = np.empty(2 * asm.free.size)
        X[0::2] = qn[asm.free] + 0.035 * vn[asm.free]
        X[1::2] = qn[asm.free] + 0.07 * vn[asm.free]
        X += rng.normal(0, 0.05, X.size)
        _, A, _ = fun(X, True)
        K = system.to_dense(A)
        assert relative_error(K, central_fd_jacobian(lambda y: fun(y, False)[0], X)) <= 1e-6


def _identity_run(integ, asm, state, dt, n_steps):
    """Per step: E_n [n+1], the identity residual ΔE − W + D_α + D_β relative to E_0, and the loads' work."""
    E, ident, work = [asm.kinetic_energy(state.v) + asm.strain_energy(state.q)], [], []
    for _ in range(n_steps):
        state, info = integ.step(asm, state, dt, TIGHT)
        E.append(asm.kinetic_energy(state.v) + asm.strain_energy(state.q))
        ident.append(E[-1] - E[-2] - info.work + info.dissipation_alpha + info.dissipation_beta)
        work.append(info.work)
    return np.array(E), np.array(ident) / E[0], np.array(work)


@pytest.mark.parametrize("dt", [0.1, 0.025])
def test_random_state_energy_never_increases_and_the_identity_closes(dt):
    asm, state = free_free_case(seed=1)
    E, ident, _ = _identity_run(EnergyDecaying2.from_rho_inf(0.5), asm, state, dt, 100)
    assert np.all(np.diff(E) <= 0.0)
    assert np.abs(ident).max() <= 1e-12
    assert E[-1] < E[0]


@pytest.fixture(scope="module")
def b1_runs():
    ed2 = reissner.simulate(
        flying_beam(10), EnergyDecaying2.from_rho_inf(0.5), dt=0.05, t_end=15.0, newton=TIGHT
    )
    ed = reissner.simulate(flying_beam(10), reissner.EnergyDecaying.from_rho_inf(0.5), dt=0.05, t_end=15.0)
    return ed2, ed


def test_b1_identity_decay_and_momentum(b1_runs):
    r, _ = b1_runs
    assert np.abs(r.energy_balance_residual).max() <= 1e-12 * r.energy_scale
    k = r.time >= T_PULSE - 1e-12
    E = r.energy_total[k]
    assert np.all(np.diff(E) <= 0.0)
    assert np.all(np.diff(r.dissipation_alpha) >= 0) and np.all(np.diff(r.dissipation_beta) >= 0)
    assert np.abs(r.momentum_x[k] - 20.0).max() <= 1e-10 * 20
    assert np.abs(r.momentum_y[k]).max() <= 1e-10 * 20
    assert r.info["newton_iterations_mean"] <= 5.5


def test_b1_keeps_the_physical_response_where_ed_does_not(b1_runs):
    """Δt = 0.05, ρ∞ = 0.5, 12.5 s after the pulse: ED2 loses 0.27 % of the energy, ED 38 %."""
    ed2, ed = b1_runs
    lost = lambda r: 1.0 - r.energy_total[-1] / r.energy_total[r.time >= T_PULSE - 1e-12][0]  # noqa: E731
    assert 0.0 < lost(ed2) < 0.01
    assert lost(ed) > 0.30


@pytest.mark.parametrize("alpha, beta", [(0.05, 0.05), (0.02, 0.1), (0.3, 0.01), (0.125, 0.125)])
def test_rho_inf_from_the_code_matches_the_formula(alpha, beta):
    integ = EnergyDecaying2(alpha, beta)
    expected = max(abs(1 - 8 * alpha) / (1 + 8 * alpha), abs(1 - 8 * beta) / (1 + 8 * beta))
    assert integ.rho_inf == pytest.approx(expected, abs=1e-15)
    assert abs(rho_infinity(integ) - expected) <= 1e-8


def test_from_rho_inf_and_registry():
    for rho in (0.0, 0.5, 1.0):
        assert EnergyDecaying2.from_rho_inf(rho).rho_inf == pytest.approx(rho, abs=1e-14)
    assert make_integrator("energy-decaying-2", rho_inf=0.5).alpha == pytest.approx(1 / 24)
    assert make_integrator("energy-decaying-2", alpha=0.1, beta=0.0).parameters == {"alpha": 0.1, "beta": 0.0}
    with pytest.raises(ValueError, match="not both"):
        make_integrator("energy-decaying-2", rho_inf=0.5, alpha=0.1)
    with pytest.raises(ValueError, match="rho_inf must be in"):
        EnergyDecaying2.from_rho_inf(1.5)
    with pytest.raises(ValueError, match="alpha"):
        EnergyDecaying2(alpha=-0.1)


def test_damping_ratio_and_period_error_slopes_at_small_omega():
    """ξ = (α+β)Ω³/32 and period error Ω²/48: slopes 3 and 2 from the integrator's own steps."""
    integ = EnergyDecaying2.from_rho_inf(0.5)
    W = np.array([0.02, 0.04, 0.08])
    p = spectral_properties(integ, W)
    assert abs(np.polyfit(np.log(W), np.log(p.damping_ratio), 1)[0] - 3.0) <= 0.1
    assert abs(np.polyfit(np.log(W), np.log(p.period_error), 1)[0] - 2.0) <= 0.1
    np.testing.assert_allclose(p.damping_ratio, (integ.alpha + integ.beta) * W**3 / 32, rtol=1e-2)
    np.testing.assert_allclose(p.period_error, W**2 / 48, rtol=1e-2)


def test_time_order_in_the_asymptotic_range(order_case):  # noqa: F811
    model, newton, q_ref = order_case
    dts = 0.0125 / 2.0 ** np.arange(4)
    errors = []
    for dt in dts:
        r = reissner.simulate(
            model, EnergyDecaying2.from_rho_inf(0.5), dt=dt, t_end=2.0, newton=newton, save_every=10**6
        )
        errors.append(np.abs(r.q[-1, :, :2] - q_ref[:, :2]).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 2.0) <= 0.15, (slope, errors)
