"""B1, the flying beam: conservation, decay, exact accounting, Newton cost, time order."""

import numpy as np
import pytest
import scipy.linalg

import reissner
from reissner.assembly import Assembly
from reissner.integrators import State
from reissner.model.library import flying_beam

T_PULSE = 2.5


@pytest.fixture(scope="module")
def b1_ec():
    return reissner.simulate(flying_beam(10), reissner.EnergyConserving(), dt=0.1, t_end=15.0)


@pytest.fixture(scope="module")
def b1_ed():
    return reissner.simulate(flying_beam(10), reissner.EnergyDecaying(0.1, 0.1), dt=0.1, t_end=15.0)


def after_pulse(result):
    return result.time >= T_PULSE - 1e-12


def test_ec_conserves_energy_and_momentum_after_the_pulse(b1_ec):
    k = after_pulse(b1_ec)
    E = b1_ec.energy_total[k]
    assert np.abs(E - E[0]).max() / E[0] <= 1e-10
    # the pulse's impulse: 8 N for 2.5 s, with the load taken at t_{n+½}
    assert np.abs(b1_ec.momentum_x[k] - 20.0).max() <= 1e-10 * 20
    assert np.abs(b1_ec.momentum_y[k]).max() <= 1e-10 * 20
    assert np.isclose(flying_beam(10).total_mass(), 10.0, rtol=1e-14)


def test_ec_energy_drift_scales_with_the_newton_tolerance():
    r = reissner.simulate(
        flying_beam(10), "energy-conserving", dt=0.1, t_end=15.0, newton=reissner.NewtonOptions(rtol=1e-12)
    )
    E = r.energy_total[after_pulse(r)]
    assert np.abs(E - E[0]).max() / E[0] <= 1e-11


def test_ec_energy_balance_under_load(b1_ec):
    """While the load acts E_n − E_0 = W_n exactly (the discrete work of the mid-point load)."""
    assert np.abs(b1_ec.energy_balance_residual).max() <= 1e-10 * b1_ec.energy_scale
    assert b1_ec.dissipation.max() == 0.0


def test_ed_energy_decays_with_closed_balance(b1_ed):
    k = after_pulse(b1_ed)
    E = b1_ed.energy_total[k]
    assert np.all(np.diff(E) <= 1e-12 * E[0])
    assert E[-1] < 0.9 * E[0]
    assert np.abs(b1_ed.energy_balance_residual).max() <= 1e-9 * b1_ed.energy_scale
    assert np.all(np.diff(b1_ed.dissipation_alpha) >= 0) and np.all(np.diff(b1_ed.dissipation_beta) >= 0)
    # linear momentum stays exact with dissipation
    assert np.abs(b1_ed.momentum_x[k] - 20.0).max() <= 1e-10 * 20


def test_newton_cost_budget(b1_ec):
    assert b1_ec.info["newton_iterations_mean"] <= 4.0
    assert b1_ec.info["newton_iterations_max"] <= 8


def test_newton_converges_quadratically():
    """Residual history of one step of the tumbling beam: each ratio log(r_{k+1})/log(r_k) → 2."""
    model = flying_beam(10)
    r = reissner.simulate(model, "energy-conserving", dt=0.1, t_end=4.0)
    asm = Assembly(model)
    q = r.q[-1].ravel()
    v = r.v[-1].ravel()
    integ = reissner.EnergyConserving()
    fun = integ.residual(asm, State(r.time[-1], q, v), 0.1)
    x = q[asm.free] + 0.1 * v[asm.free]
    res = []
    for _ in range(5):
        R, A, scale = fun(x, True)
        res.append(np.abs(R).max() / scale)
        if res[-1] < 1e-12:  # the round-off floor of this residual is ~1e-13
            break
        x = x + asm.system.solve(A, -R)
    res = np.array(res)
    assert res[-1] < 1e-12
    # quadratic: e_{k+1} ≈ C e_k² — the slope of log e_{k+1} against log e_k is 2 (well above linear)
    usable = res
    slopes = np.diff(np.log(usable))[1:] / np.diff(np.log(usable))[:-1]
    assert len(usable) >= 3
    assert np.all(slopes >= 1.7)


def test_midpoint_conserves_angular_momentum_ec_does_not_exactly(b1_ec):
    r = reissner.simulate(flying_beam(10), reissner.Midpoint(), dt=0.1, t_end=15.0)
    k = after_pulse(r)
    H = r.angular_momentum[k]
    assert np.ptp(H) <= 1e-10 * np.abs(H).max()
    H_ec = b1_ec.angular_momentum[after_pulse(b1_ec)]
    drift = np.ptp(H_ec) / np.abs(H_ec).max()
    assert 1e-5 < drift < 1e-2  # docs/theory.md §3: O(Δθ²), measured 1.2e-3 at Δt = 0.1


def _omega_max(model):
    asm = Assembly(model)
    q0, _ = model.initial_state()
    _, out = asm.internal(q0)
    K = np.zeros((asm.n_dofs, asm.n_dofs))
    for e, d in enumerate(asm.elements.dofs):
        K[np.ix_(d, d)] += out.tangent[e]
    w2 = scipy.linalg.eigh(K, asm.mass.toarray(), eigvals_only=True)
    return float(np.sqrt(w2.max()))


@pytest.fixture(scope="module")
def order_case():
    """Soft B1 variant (EA = GA = 25, EI = 10) under a hat load 0 → 1 → 0 over 2 s; T = 2."""
    model = flying_beam(10, EA=25.0, GA=25.0, EI=10.0, time_function=reissner.Hat(0.0, 1.0, 2.0))
    newton = reissner.NewtonOptions(rtol=1e-13)
    ref = reissner.simulate(
        model, "energy-conserving", dt=0.0125 / 32, t_end=2.0, newton=newton, save_every=10**6
    )
    return model, newton, ref.q[-1]


@pytest.mark.parametrize(
    "integrator, expected",
    [
        (reissner.EnergyConserving(), 2.0),
        (reissner.Trapezoidal(), 2.0),
        (reissner.Midpoint(), 2.0),
        (reissner.EnergyDecaying(0.05, 0.05), 1.0),
    ],
    ids=lambda x: repr(x),
)
def test_time_order_in_the_asymptotic_range(order_case, integrator, expected):
    model, newton, q_ref = order_case
    dts = 0.0125 / 2.0 ** np.arange(4)
    omega_dt = _omega_max(model) * dts.max()
    assert omega_dt < 1.0  # every linearised mode is resolved: ω_max·Δt ≈ 0.22
    errors = []
    for dt in dts:
        r = reissner.simulate(model, integrator, dt=dt, t_end=2.0, newton=newton, save_every=10**6)
        errors.append(np.abs(r.q[-1, :, :2] - q_ref[:, :2]).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - expected) <= 0.15, (slope, errors)
