"""Energy–momentum scheme (docs/theory.md §3b): kernel identities and tangent, exact E, P and H, discrete balances
under load, supports, Newton cost and quadratic convergence, time order."""

import numpy as np
import pytest

import reissner
from oracle.energy_momentum import em_force
from reissner.assembly import Assembly
from reissner.elements.energy_momentum import cayley_angle
from reissner.elements.linear import element_strains, strain_energy
from reissner.integrators import EnergyMomentum, State, make_integrator
from reissner.model.library import flying_beam
from test_flying_beam import order_case  # noqa: F401  (module fixture: the Core order-test case)

from conftest import assert_step_tangent, random_model

T_PULSE = 2.5
TIGHT = reissner.NewtonOptions(rtol=1e-12)


def free_free_case(seed: int):
    """B1 data (EA = GA = 1e4, EI = 100, ρA = 1, ρI = 10) on a free straight beam of 10 elements, started
    from a random bent (half sine, amplitude 0.5–1.5), 1 %-stretched state with 0.02 position noise and
    random nodal velocities N(0, 1)."""
    rng = np.random.default_rng(seed)
    m = reissner.Model("free-free random")
    m.add_member((0.0, 0.0), (10.0, 0.0), 10, reissner.Section(EA=1e4, GA=1e4, EI=100.0, rhoA=1.0, rhoI=10.0))
    asm = Assembly(m)
    q, _ = m.initial_state()
    s = np.linspace(0.0, 10.0, 11)
    amp = rng.uniform(0.5, 1.5)
    q[0::3] = 1.01 * s + rng.normal(0, 0.02, 11)
    q[1::3] = 1.01 * amp * np.sin(np.pi * s / 10) + rng.normal(0, 0.02, 11)
    q[2::3] = np.arctan(amp * np.pi / 10 * np.cos(np.pi * s / 10)) + rng.normal(0, 0.1, 11)
    v = rng.normal(0.0, 1.0, q.size)
    return asm, State(0.0, q, v)


def run_by_hand(integ, asm, state, dt, n_steps, newton=TIGHT):
    """E, (Px, Py, H) [n_steps + 1] and Newton iterations [n_steps] of a manually stepped run."""
    E, P, its = [], [], []
    for _ in range(n_steps):
        E.append(asm.kinetic_energy(state.v) + asm.strain_energy(state.q))
        P.append(asm.momenta(state.q, state.v))
        state, info = integ.step(asm, state, dt, newton)
        its.append(info.newton.iterations)
    E.append(asm.kinetic_energy(state.v) + asm.strain_energy(state.q))
    P.append(asm.momenta(state.q, state.v))
    return np.array(E), np.array(P), np.array(its)


def _em_state(rng, model, rot=1.0):
    q, _ = model.initial_state()
    q[0::3] += rng.normal(0, 0.1, model.n_nodes)
    q[1::3] += rng.normal(0, 0.1, model.n_nodes)
    q[2::3] = rng.uniform(-rot, rot, model.n_nodes) * 0.8 + rng.integers(-3, 4) * 2 * np.pi
    return q


# ------------------------------------------------------------------------------------------ kernel
@pytest.mark.parametrize("scale", [1.0, 1e-4, 0.0])
def test_kernel_is_an_exact_discrete_gradient_with_exact_momenta(rng, scale):
    """f·x = ΔV and ΔS exactly; rows annihilate translations and the mid-point rigid rotation — on a
    curved reference with rigid corners, nodal rotations around ±6π, increments of up to ~2 rad."""
    model = random_model(rng, n_elements=6, curved=True)
    asm = Assembly(model)
    for _ in range(5):
        q = _em_state(rng, model)
        x = scale * rng.normal(0, 0.2, q.size) * np.tile([1, 1, 4], model.n_nodes)
        qe, xe = asm.gather(q), asm.gather(x)
        out = em_force(asm.elements, qe, xe)
        q1 = q.copy()
        q1[0::3] += x[0::3]
        q1[1::3] += x[1::3]
        q1[2::3] += cayley_angle(x[2::3])
        V0, V1 = strain_energy(asm.elements, qe), strain_energy(asm.elements, asm.gather(q1))
        work = np.einsum("ei,ei->e", out.force, xe)
        assert np.abs(work - (V1 - V0)).max() <= 1e-13 * max(V0.max(), 1.0)
        g0, k0 = element_strains(asm.elements, qe)
        g1, k1 = element_strains(asm.elements, asm.gather(q1))
        np.testing.assert_allclose(out.dstrain, np.column_stack([g1 - g0, k1 - k0]), rtol=0, atol=1e-12)
        f = out.force
        fs = np.abs(f).max()
        assert np.abs(f[:, 0:2] + f[:, 3:5]).max() <= 1e-14 * fs
        rm1, rm2 = qe[:, 0:2] + 0.5 * xe[:, 0:2], qe[:, 3:5] + 0.5 * xe[:, 3:5]
        cross = lambda r, F: r[:, 0] * F[:, 1] - r[:, 1] * F[:, 0]  # noqa: E731
        moment = cross(rm1, f[:, 0:2]) + cross(rm2, f[:, 3:5]) + f[:, 2] + f[:, 5]
        assert np.abs(moment).max() <= 1e-13 * fs * (1 + np.abs(qe).max())


def _complex_step(asm, qe, xe, h=1e-30):
    K = np.zeros((qe.shape[0], 6, 6))
    for j in range(6):
        xc = xe.astype(complex)
        xc[:, j] += 1j * h
        K[:, :, j] = em_force(asm.elements, qe, xc, tangent=False).force.imag / h
    return K


def _central(asm, qe, xe, h=1e-6):
    K = np.zeros((qe.shape[0], 6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        K[:, :, j] = (
            em_force(asm.elements, qe, xe + e, False).force - em_force(asm.elements, qe, xe - e, False).force
        ) / (2 * h)
    return K


@pytest.mark.parametrize("scale", [1.0, 1e-3, 1e-7, 0.0])
def test_kernel_tangent_matches_complex_step_and_central_differences(rng, scale):
    """Analytic ∂f/∂x against complex-step (exact to round-off: 1e-12) and central differences (1e-6),
    through the series branches of sinc and atan(u)/u (small increments)."""
    model = random_model(rng, n_elements=5, curved=True)
    asm = Assembly(model)
    for _ in range(3):
        q = _em_state(rng, model)
        x = scale * rng.normal(0, 0.3, q.size) * np.tile([1, 1, 3], model.n_nodes)
        qe, xe = asm.gather(q), asm.gather(x)
        K = em_force(asm.elements, qe, xe).tangent
        Kcs = _complex_step(asm, qe, xe)
        assert np.abs(K - Kcs).max() <= 1e-12 * np.abs(Kcs).max()
        Kfd = _central(asm, qe, xe)
        assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(Kfd).max()


def test_kernel_far_branch_of_the_divided_rotation_difference(rng):
    """w₁w₂ < −2 (opposite nodal increments over 70°): the plain quotient branch of g[w], still exact."""
    model = random_model(rng, n_elements=3, curved=False)
    asm = Assembly(model)
    q = _em_state(rng, model, rot=0.2)
    x = np.zeros(q.size)
    x[2::3] = np.array([1.5, -1.6, 1.7, -1.5])
    qe, xe = asm.gather(q), asm.gather(x)
    assert np.all(1 + 0.25 * xe[:, 2] * xe[:, 5] < 0.5)
    out = em_force(asm.elements, qe, xe)
    Kcs = _complex_step(asm, qe, xe)
    assert np.abs(out.tangent - Kcs).max() <= 1e-12 * np.abs(Kcs).max()
    q1 = q + np.where(np.arange(q.size) % 3 == 2, cayley_angle(x), x)
    dV = strain_energy(asm.elements, asm.gather(q1)) - strain_energy(asm.elements, qe)
    assert np.abs(np.einsum("ei,ei->e", out.force, xe) - dV).max() <= 1e-12 * np.abs(dV).max()


def test_step_residual_tangent_with_supports_and_point_masses(rng):
    model = random_model(rng, n_elements=6)
    model.fix(0, ("x", "theta"))
    model.add_point_mass(3, mass=0.7, rotary_inertia=0.2)
    model.add_nodal_load(5, fx=1.0, moment=2.0)
    asm = Assembly(model)
    integ = EnergyMomentum()
    for _ in range(3):
        q = _em_state(rng, model, rot=0.5)
        q[asm.fixed] = model.initial_state()[0][asm.fixed]
        v = np.zeros_like(q)
        v[asm.free] = rng.normal(0, 1.0, asm.free.size)
        fun = integ.residual(asm, State(0.0, q, v), dt=0.07)
        x = 0.07 * v[asm.free] + rng.normal(0, 0.05, asm.free.size)
        assert_step_tangent(fun, asm.system, x, h=1e-6)


# ------------------------------------------------------------------------------------------ invariants
@pytest.mark.parametrize("dt", [0.1, 0.05, 0.025])
def test_free_free_random_state_conserves_energy_momentum_and_angular_momentum(dt):
    asm, state = free_free_case(seed=1)
    E, P, _ = run_by_hand(EnergyMomentum(), asm, state, dt, 200)
    assert np.ptp(E) / E[0] <= 1e-10
    assert np.ptp(P[:, 2]) / np.abs(P[:, 2]).max() <= 1e-10
    p_scale = np.abs(P[:, :2]).max()
    assert np.ptp(P[:, :2], axis=0).max() <= 1e-10 * p_scale
    # EC on the same run: energy yes, angular momentum only to O(Δθ²)
    if dt == 0.1:
        E_ec, P_ec, _ = run_by_hand(reissner.EnergyConserving(), asm, state, dt, 200)
        assert np.ptp(E_ec) / E_ec[0] <= 1e-10
        assert np.ptp(P_ec[:, 2]) / np.abs(P_ec[:, 2]).max() > 1e-6


@pytest.mark.parametrize("seed", [1, 2])
def test_newton_cost_at_dt_0_1(seed):
    asm, state = free_free_case(seed)
    _, _, its = run_by_hand(EnergyMomentum(), asm, state, 0.1, 200, newton=reissner.NewtonOptions())
    # 5.01 and 5.04 measured: the energy test (docs/robustness.md) asks for a last correction now and then
    assert its.mean() <= 5.1, its.mean()


def test_newton_converges_quadratically():
    """Residual history of one step (random case, Δt = 0.1, exact analytic tangent)."""
    asm, state = free_free_case(seed=1)
    integ = EnergyMomentum()
    for _ in range(20):
        state, _ = integ.step(asm, state, 0.1, TIGHT)
    fun = integ.residual(asm, state, 0.1)
    x = 0.1 * state.v[asm.free]
    res = []
    for _ in range(8):
        R, A, scale = fun(x, True)
        res.append(np.abs(R).max() / scale)
        if res[-1] < 1e-13:
            break
        x = x + asm.system.solve(A, -R)
    res = np.array(res)
    assert res[-1] < 1e-13 and len(res) <= 7
    # quadratic: r_{k+1} ≤ C r_k² with a modest C on every pair above the round-off floor (~1e-14);
    # measured r = 1, 1.04, 0.21, 9.2e-5, 4.1e-11, 7.5e-15: C ≈ 5e-3
    pairs = [(a, b) for a, b in zip(res[:-1], res[1:], strict=True) if a < 0.5 and b > 1e-13]
    assert len(pairs) >= 2, res
    assert all(b <= 0.1 * a * a for a, b in pairs), res


def test_violent_state_is_rescued_by_the_ec_predictor():
    """A 5 %-noise state at Δt = 0.1 (stiff modes 30× unresolved): Newton from the explicit predictor can
    jump past an element's ±π relative rotation; the step restarts from the EC solution and E, H stay
    exact."""
    rng = np.random.default_rng(0)
    asm, state = free_free_case(seed=0)
    q = state.q.copy()
    q[0::3] += rng.normal(0, 0.05, 11)
    q[1::3] += rng.normal(0, 0.05, 11)
    E, P, its = run_by_hand(EnergyMomentum(), asm, State(0.0, q, state.v), 0.1, 40)
    assert np.ptp(E) / E[0] <= 1e-10
    assert np.ptp(P[:, 2]) / np.abs(P[:, 2]).max() <= 1e-10


@pytest.fixture(scope="module")
def b1_em():
    return reissner.simulate(flying_beam(10), EnergyMomentum(), dt=0.1, t_end=15.0, newton=TIGHT)


def test_b1_after_the_pulse_conserves_energy_momentum_and_angular_momentum(b1_em):
    r = b1_em
    k = r.time >= T_PULSE - 1e-12
    E, H = r.energy_total[k], r.angular_momentum[k]
    assert np.ptp(E) / E[0] <= 1e-10
    assert np.ptp(H) / np.abs(H).max() <= 1e-10
    assert np.abs(r.momentum_x[k] - 20.0).max() <= 1e-10 * 20
    assert np.abs(r.momentum_y[k]).max() <= 1e-10 * 20
    assert r.info["newton_iterations_mean"] <= 5.0


def test_b1_discrete_balances_under_load(b1_em):
    """ΔE = f_ext·x (the accounting closes) and ΔH = Δt (r_m × F + M) at every step, with the load at
    t_{n+½} and the moment's work M·w."""
    r = b1_em
    assert np.abs(r.energy_balance_residual).max() <= 1e-10 * r.energy_scale
    dt = np.diff(r.time)
    tm = r.time[:-1] + 0.5 * dt
    on = (tm < T_PULSE).astype(float)
    rm = 0.5 * (r.q[1:, 0, :2] + r.q[:-1, 0, :2])  # the loaded node, mid-point position
    dH_expected = dt * on * (rm[:, 0] * 0.0 - rm[:, 1] * 8.0 - 80.0)
    dH = np.diff(r.angular_momentum)
    assert np.abs(dH - dH_expected).max() <= 1e-10 * np.abs(r.angular_momentum).max()
    # the energy input of the moment is M·w, not M·Δθ: both differ by O(Δθ³)
    assert np.abs(r.work_external[-1]) > 0


def test_supports_pinned_spinning_beam_and_clamped_cantilever():
    """A beam pinned at the origin (reaction without moment about it) keeps H about the origin; a clamped
    cantilever (fixed rotation: w = 0) keeps E. Both with a tip point mass."""
    sec = reissner.Section(EA=1e4, GA=1e4, EI=100.0, rhoA=1.0, rhoI=10.0)
    m = reissner.Model("pinned")
    b = m.add_member((0.0, 0.0), (10.0, 0.0), 8, sec)
    m.pin(b.start)
    m.add_point_mass(b.end, mass=2.0, rotary_inertia=1.0)
    for i, n in enumerate(range(b.start + 1, b.end + 1), start=1):
        m.set_initial_velocity(n, vy=1.25 * i, omega=1.0 + 0.1 * i)
    r = reissner.simulate(m, EnergyMomentum(), dt=0.1, t_end=10.0, newton=TIGHT)
    assert np.ptp(r.energy_total) / r.energy_total[0] <= 1e-10
    assert np.ptp(r.angular_momentum) / np.abs(r.angular_momentum).max() <= 1e-10
    assert np.abs(r.energy_balance_residual).max() <= 1e-10 * r.energy_scale
    m.fix(b.start, "theta")
    r = reissner.simulate(m, EnergyMomentum(), dt=0.1, t_end=10.0, newton=TIGHT)
    assert np.ptp(r.energy_total) / r.energy_total[0] <= 1e-10
    assert np.all(r.q[:, b.start, 2] == 0.0)


def test_registry_and_validation():
    assert make_integrator("energy-momentum").name == "energy-momentum"
    with pytest.raises(ValueError, match="energy-momentum takes no parameters"):
        make_integrator("energy-momentum", alpha=0.1)


# ------------------------------------------------------------------------------------------ order
def test_time_order_in_the_asymptotic_range(order_case):  # noqa: F811
    model, newton, q_ref = order_case
    dts = 0.0125 / 2.0 ** np.arange(4)
    errors = []
    for dt in dts:
        r = reissner.simulate(model, EnergyMomentum(), dt=dt, t_end=2.0, newton=newton, save_every=10**6)
        errors.append(np.abs(r.q[-1, :, :2] - q_ref[:, :2]).max())
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 2.0) <= 0.15, (slope, errors)
