"""Element and assembled residual tangents against finite differences; exact identities of the kernel."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

import reissner
from oracle import reference_assembly
from oracle.linear import algorithmic_force
from reissner.assembly import Assembly
from reissner.elements.linear import strain_energy
from reissner.elements.linear_numba import compensated_properties, element_kernel, element_kernel_u
from reissner.integrators import State

from conftest import random_configuration, random_model


def central_fd_jacobian(fun, x, h=1e-6):
    cols = []
    for j in range(x.size):
        e = np.zeros_like(x)
        e[j] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.column_stack(cols)


def relative_error(A, B):
    return np.abs(A - B).max() / np.abs(B).max()


@pytest.mark.parametrize(
    "integrator",
    [
        reissner.EnergyConserving(),
        reissner.EnergyDecaying(alpha=0.1, beta=0.05),
        reissner.EnergyDecaying(alpha=0.0, beta=0.2),
        reissner.Midpoint(),
        reissner.Trapezoidal(),
    ],
    ids=lambda i: repr(i),
)
def test_step_residual_tangent_matches_central_differences(rng, integrator):
    model = random_model(rng)
    model.fix(0, ("x", "theta"))
    asm = Assembly(model)
    for _ in range(3):
        qn = random_configuration(rng, model)
        qn[asm.fixed] = model.initial_state()[0][asm.fixed]
        vn = np.zeros_like(qn)
        vn[asm.free] = rng.normal(0, 1.0, asm.free.size)
        fun = integrator.residual(asm, State(0.0, qn, vn), dt=0.07)
        x = qn[asm.free] + 0.07 * vn[asm.free] + rng.normal(0, 0.05, asm.free.size)
        R, A, _ = fun(x, True)
        K = asm.system.to_dense(A)
        Kfd = central_fd_jacobian(lambda y: fun(y, False)[0], x)
        assert relative_error(K, Kfd) <= 1e-6


def test_element_tangent_far_beyond_pi(rng):
    """Rotations up to ±40 rad and increments of several radians: the analytic ∂f/∂q_b and the static
    tangent stay exact (central differences to 1e-6 relative)."""
    model = random_model(rng, n_elements=4)
    asm = Assembly(model)
    for alpha in (0.0, 0.1):
        qa = random_configuration(rng, model, rotation_span=40.0)
        qb = qa + rng.normal(0, 0.2, qa.size) * np.tile([1, 1, 15], model.n_nodes)
        _, out = asm.algorithmic(qa, qb, alpha)
        Kfd = central_fd_jacobian(lambda y: asm.algorithmic(qa, y, alpha, tangent=False)[0], qb)
        K = np.zeros((asm.n_dofs, asm.n_dofs))
        for e, d in enumerate(asm.elements.dofs):
            K[np.ix_(d, d)] += out.tangent[e]
        assert relative_error(K, Kfd) <= 1e-6
    _, out = asm.internal(qb)
    Kfd = central_fd_jacobian(lambda y: asm.internal(y, tangent=False)[0], qb)
    K = np.zeros((asm.n_dofs, asm.n_dofs))
    for e, d in enumerate(asm.elements.dofs):
        K[np.ix_(d, d)] += out.tangent[e]
    assert relative_error(K, Kfd) <= 1e-6
    assert relative_error(K, K.T) <= 1e-12  # the static tangent of a hyperelastic element is symmetric


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), alpha=st.floats(0.0, 0.5), span=st.floats(0.1, 60.0))
def test_energy_identity_of_the_algorithmic_force(seed, alpha, span):
    """f_alg(a, b)·(q_b − q_a) = V_b − V_a + α Σ L(ΔΓᵀCΔΓ + EIΔκ²) to round-off, for any two configurations."""
    rng = np.random.default_rng(seed)
    model = random_model(rng, n_elements=5)
    asm = Assembly(model)
    qa = random_configuration(rng, model, rotation_span=span)
    qb = random_configuration(rng, model, rotation_span=span)
    f, out = asm.algorithmic(qa, qb, alpha, tangent=False)
    dV = asm.strain_energy(qb) - asm.strain_energy(qa)
    lhs = f @ (qb - qa)
    rhs = dV + asm.dissipation_alpha(out, alpha)
    scale = max(abs(asm.strain_energy(qa)), abs(asm.strain_energy(qb)))
    assert abs(lhs - rhs) <= 1e-12 * scale


def test_without_the_z_factors_energy_is_not_conserved(rng):
    """The plain operator at θ_m (Z₁ = Z₂ = 1, the seed's eq. 10) breaks the identity: the Z factors matter."""
    model = random_model(rng, n_elements=4)
    asm = Assembly(model)
    qa = random_configuration(rng, model, rotation_span=3.0)
    qb = qa + np.tile([0.01, 0.01, 0.6], model.n_nodes)
    f_plain, _ = asm.internal(0.5 * (qa + qb), tangent=False)  # f_int at the mid-point configuration
    dV = asm.strain_energy(qb) - asm.strain_energy(qa)
    f_alg, _ = asm.algorithmic(qa, qb, tangent=False)
    assert abs(f_alg @ (qb - qa) - dV) <= 1e-12 * abs(dV)
    assert abs(f_plain @ (qb - qa) - dV) > 1e-4 * abs(dV)


def test_rigid_motion_gives_zero_strain_and_force(rng):
    """A finite rigid rotation (any angle, also beyond ±π) plus translation of a random bent state:
    strains and internal force unchanged — zero from the reference, equal from a bent state."""
    model = random_model(rng, n_elements=7)
    asm = Assembly(model)
    q_ref, _ = model.initial_state()
    q_bent = random_configuration(rng, model, rotation_span=2.0, noise=0.05)

    def rigid(q, phi, t):
        out = q.copy()
        c, s = np.cos(phi), np.sin(phi)
        x, y = q[0::3], q[1::3]
        out[0::3] = c * x - s * y + t[0]
        out[1::3] = s * x + c * y + t[1]
        out[2::3] = q[2::3] + phi
        return out

    f_bent, _ = asm.internal(q_bent, tangent=False)
    res_bent = asm.resultants(q_bent)
    for phi in (0.3, np.pi, -2.5, 7.9, -31.0):
        t = rng.normal(0, 5, 2)
        moved = rigid(q_ref, phi, t)
        gam = asm.resultants(moved)
        assert np.abs(gam).max() <= 1e-12 * max(asm.elements.EA.max(), 1.0)
        f, _ = asm.internal(moved, tangent=False)
        assert np.abs(f).max() <= 1e-12 * asm.elements.EA.max()
        moved_bent = rigid(q_bent, phi, t)
        assert relative_error(asm.resultants(moved_bent), res_bent) <= 1e-12
        f_moved, _ = asm.internal(moved_bent, tangent=False)
        # the force rotates with the body: compare magnitudes per node and moments exactly
        fr = f_moved.reshape(-1, 3)
        fb = f_bent.reshape(-1, 3)
        assert relative_error(np.hypot(fr[:, 0], fr[:, 1]), np.hypot(fb[:, 0], fb[:, 1])) <= 1e-12
        assert np.abs(fr[:, 2] - fb[:, 2]).max() <= 1e-12 * np.abs(fb).max()


def test_strain_energy_gradient_is_the_internal_force(rng):
    model = random_model(rng, n_elements=5)
    asm = Assembly(model)
    q = random_configuration(rng, model, rotation_span=9.0)
    qe = asm.gather(q)
    grad = central_fd_jacobian(lambda y: np.atleast_1d(strain_energy(asm.elements, asm.gather(y)).sum()), q)
    f, _ = asm.internal(q, tangent=False)
    assert relative_error(f, grad.ravel()) <= 1e-7
    out = algorithmic_force(asm.elements, qe, qe, 0.0, 1.0, tangent=False)
    assert np.allclose(asm.scatter(out.force), f, rtol=0, atol=1e-14 * np.abs(f).max())


def test_consistent_mass_reproduces_mass_and_rotary_inertia(rng):
    model = random_model(rng, n_elements=5)
    asm = Assembly(model)
    ones_x = np.tile([1.0, 0, 0], model.n_nodes)
    ones_t = np.tile([0, 0, 1.0], model.n_nodes)
    e = asm.elements
    assert np.isclose(ones_x @ (asm.mass @ ones_x), (e.rhoA * e.length).sum(), rtol=1e-14)
    assert np.isclose(ones_t @ (asm.mass @ ones_t), (e.rhoI * e.length).sum(), rtol=1e-14)
    assert np.isclose(model.total_mass(), (e.rhoA * e.length).sum(), rtol=1e-14)


@pytest.mark.parametrize("alpha, s", [(0.0, 0.0), (0.15, 0.0), (0.0, 1.0)])
def test_compiled_kernel_agrees_with_numpy_reference(rng, alpha, s):
    model = random_model(rng, n_elements=9)
    asm = Assembly(model)
    ref = reference_assembly(model)
    qa = random_configuration(rng, model, rotation_span=30.0)
    qb = qa if s == 1.0 else qa + rng.normal(0, 0.3, qa.size)
    fn = asm.algorithmic if s == 0.0 else (lambda a, b, al: asm.internal(b))
    fr = ref.algorithmic if s == 0.0 else (lambda a, b, al: ref.internal(b))
    (f1, o1), (f2, o2) = fn(qa, qb, alpha), fr(qa, qb, alpha)
    assert relative_error(f1, f2) <= 1e-12
    assert relative_error(o1.tangent, o2.tangent) <= 1e-12
    assert relative_error(o1.stress, o2.stress) <= 1e-12
    np.testing.assert_allclose(o1.dstrain, o2.dstrain, rtol=0, atol=1e-14)


@njit
def _kernel_pair(props, qa, qb, ua, du, alpha, s):
    ne = qa.shape[0]
    f, K = np.zeros((2, ne, 6)), np.zeros((2, ne, 6, 6))
    st, ds = np.zeros((2, ne, 3)), np.zeros((2, ne, 3))
    for e in range(ne):
        element_kernel(props, e, qa, qb, e, alpha, s, True, f[0], K[0], st[0], ds[0], e)
        element_kernel_u(props, e, ua, du, e, alpha, s, True, f[1], K[1], st[1], ds[1], e)
    return f, K, st, ds


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), alpha=st.floats(0.0, 0.3), s=st.sampled_from([0.0, 1.0]))
def test_the_kernel_on_displacements_is_the_kernel_on_positions(seed, alpha, s):
    """element_kernel_u (displacements from the reference and increments) gives element_kernel's force,
    tangent, resultants and strain increments to round-off, and exactly zero force in the reference."""
    rng = np.random.default_rng(seed)
    model = random_model(rng)
    asm = Assembly(model)
    q0 = asm.q0
    props = compensated_properties(asm._props, asm.elements.dofs, q0)
    d = asm.elements.dofs
    qa = random_configuration(rng, model)
    qb = qa + rng.normal(0, 0.05, qa.size)
    f, K, stress, dstrain = _kernel_pair(props, qa[d], qb[d], (qa - q0)[d], (qb - qa)[d], alpha, s)
    scale = np.abs(f[0]).max()
    assert np.abs(f[1] - f[0]).max() <= 1e-10 * scale
    assert np.abs(K[1] - K[0]).max() <= 1e-10 * np.abs(K[0]).max()
    assert np.abs(stress[1] - stress[0]).max() <= 1e-10 * np.abs(stress[0]).max()
    assert np.abs(dstrain[1] - dstrain[0]).max() <= 1e-9 * np.abs(dstrain[0]).max() + 1e-15
    z = np.zeros_like(q0[d])
    f0, *_ = _kernel_pair(props, q0[d], q0[d], z, z, alpha, s)
    assert np.all(f0[1] == 0.0)  # the absolute form leaves the round-off of Γ₀ (f0[0] ≈ EA ε)
