"""The compiled ED2 element block against the numpy code of the integrator, its tangent against central
differences, its α = 0 limit (plain EC half-steps) and the element energy identity."""

import numpy as np
import pytest

from oracle import reference_assembly
from oracle.energy_decaying2 import ed2_element_block as oracle_ed2_block
from reissner.assembly import Assembly
from reissner.elements.energy_decaying2_numba import (
    ed2_dissipation,
    ed2_element_block,
    ed2_element_kernel,
)
from reissner.elements.linear import strain_energy
from reissner.elements.linear_numba import algorithmic_force_compiled, element_properties
from reissner.integrators import EnergyDecaying2, State

from conftest import random_configuration, random_model

ALPHAS = [0.0, 0.05, 0.3]


def numpy_block(asm, qn, qa, qb, alpha):
    """The element block of the oracle (numpy EC elements with shifted stresses, its K construction)."""
    return oracle_ed2_block(asm.elements, qn, qa, qb, alpha)


def random_stages(rng, model, asm, increment=0.3, rotation_increment=1.5):
    """Element configurations (q_n, q_a, q_b) [ne, 6], the stage increments random per element (the ends of
    one element move independently of its neighbours)."""
    qn = asm.gather(random_configuration(rng, model))
    scale = np.array([increment, increment, rotation_increment] * 2)
    qa = qn + rng.normal(0, 1.0, qn.shape) * scale
    qb = qa + rng.normal(0, 1.0, qn.shape) * scale
    qb[0] = qa[0] + 1e-4 * rng.normal(0, 1.0, 6)  # |Δθ/2| < 1e-2: the series branch of sin(x)/x
    return qn, qa, qb


def relative_error(A, B):
    return np.abs(A - B).max() / np.abs(B).max()


@pytest.mark.parametrize("curved", [False, True])
@pytest.mark.parametrize("alpha", ALPHAS)
def test_agrees_with_the_numpy_element_block(rng, curved, alpha):
    model = random_model(rng, n_elements=8, curved=curved)
    asm = reference_assembly(model)
    props = element_properties(asm.elements)
    for _ in range(3):
        qn, qa, qb = random_stages(rng, model, asm)
        ref = numpy_block(asm, qn, qa, qb, alpha)
        out = ed2_element_block(props, qn, qa, qb, alpha)
        for name, got, want in zip(("fa", "fb", "K", "stress_a", "stress_b", "dS"), out, ref, strict=True):
            assert relative_error(got, want) <= 1e-12, name
        fa, fb, K, *rest = ed2_element_block(props, qn, qa, qb, alpha, tangent=False)
        assert K is None
        for got, want in zip((fa, fb, *rest), (out[0], out[1], *out[3:]), strict=True):
            np.testing.assert_array_equal(got, want)


def test_element_kernel_writes_the_requested_rows(rng):
    """The per-element call: element e of props for row i of the configurations, outputs at row o."""
    model = random_model(rng, n_elements=5)
    asm = reference_assembly(model)
    props = element_properties(asm.elements)
    qn, qa, qb = random_stages(rng, model, asm)
    fa, fb, K, sa, sb, dS = ed2_element_block(props, qn, qa, qb, 0.05)
    e, i, o = 3, 1, 2
    rows = lambda q: np.concatenate([np.zeros((1, 6)), q[e : e + 1]])  # noqa: E731  row i = 1
    got_fa, got_fb, got_K = np.zeros((4, 6)), np.zeros((4, 6)), np.zeros((4, 12, 12))
    got_sa, got_sb, got_dS = (np.zeros((5, 3)) for _ in range(3))
    args = (props, e, rows(qn), rows(qa), rows(qb), i, 0.05, True, got_fa, got_fb, got_K)
    ed2_element_kernel(*args, got_sa, got_sb, got_dS, o)
    np.testing.assert_array_equal(got_fa[o], fa[e])
    np.testing.assert_array_equal(got_fb[o], fb[e])
    np.testing.assert_array_equal(got_K[o], K[e])
    for got, want in ((got_sa, sa), (got_sb, sb), (got_dS, dS)):
        np.testing.assert_array_equal(got[e], want[e])
    assert not got_fa[[0, 1, 3]].any() and not got_K[[0, 1, 3]].any() and not got_sa[[0, 1, 2, 4]].any()


@pytest.mark.parametrize("alpha, beta", [(0.05, 0.0), (0.3, 0.1)])
def test_agrees_with_the_assembled_step_residual(rng, alpha, beta):
    """Scattered, with the stage inertia: the residual of ``EnergyDecaying2.residual`` and its matrix (the
    difference of the two matrices is the configuration-independent inertia part)."""
    model = random_model(rng, n_elements=6)
    model.fix(0, ("x", "theta"))
    asm = reference_assembly(model)
    props = element_properties(asm.elements)
    integ = EnergyDecaying2(alpha, beta)
    system, _ = integ.stage_system(asm)
    free, dt = asm.free, 0.07
    qn = random_configuration(rng, model)
    qn[asm.fixed] = model.initial_state()[0][asm.fixed]
    vn = np.zeros_like(qn)
    vn[free] = rng.normal(0, 1.0, free.size)
    fun = integ.residual(asm, State(0.0, qn, vn), dt)
    f1, f2 = fun.fext
    inertia = []
    for _ in range(2):
        X = np.empty(2 * free.size)
        X[0::2] = qn[free] + 0.5 * dt * vn[free]
        X[1::2] = qn[free] + dt * vn[free]
        X += rng.normal(0, 0.1, X.size)
        R, A, _ = fun(X, True)
        qa, qb, va, vb, dS, sig_a, sig_b, _, _ = fun.last
        fa, fb, K, sa, sb, dS_c = ed2_element_block(
            props, asm.gather(qn), asm.gather(qa), asm.gather(qb), alpha
        )
        for got, want in ((sa, sig_a), (sb, sig_b), (dS_c, dS)):
            assert relative_error(got, want) <= 1e-12
        ra = asm.mass @ (va - vn) / (0.5 * dt) + asm.scatter(fa) - f1
        rb = asm.mass @ (vb - va) / (0.5 * dt) + asm.scatter(fb) - f2
        R_c = np.empty_like(R)
        R_c[0::2], R_c[1::2] = ra[free], rb[free]
        assert relative_error(R_c, R) <= 1e-12
        A_ref = system.to_dense(A)
        inertia.append(A_ref - system.to_dense(system.assemble(K)))
    assert np.abs(inertia[1] - inertia[0]).max() <= 1e-12 * np.abs(A_ref).max()


@pytest.mark.parametrize("alpha", ALPHAS)
def test_tangent_matches_central_differences_of_the_compiled_forces(rng, alpha):
    """K [ne, 12, 12] = ∂(f_a, f_b)/∂(q_a, q_b), per element, columns perturbed on all elements at once."""
    model = random_model(rng, n_elements=8)
    asm = Assembly(model)
    props = element_properties(asm.elements)
    qn, qa, qb = random_stages(rng, model, asm)
    K = ed2_element_block(props, qn, qa, qb, alpha)[2]
    Kfd = np.empty_like(K)
    h = 1e-6
    for j in range(12):
        cols = []
        for sgn in (1.0, -1.0):
            x = np.concatenate([qa, qb], axis=1)
            x[:, j] += sgn * h
            fa, fb = ed2_element_block(props, qn, x[:, :6], x[:, 6:], alpha, tangent=False)[:2]
            cols.append(np.concatenate([fa, fb], axis=1))
        Kfd[:, :, j] = (cols[0] - cols[1]) / (2 * h)
    for e in range(K.shape[0]):
        assert relative_error(K[e], Kfd[e]) <= 1e-6, e


def test_alpha_zero_is_the_ec_element_kernel_of_each_half_step(rng):
    model = random_model(rng, n_elements=8)
    asm = Assembly(model)
    props = element_properties(asm.elements)
    qn, qa, qb = random_stages(rng, model, asm)
    fa, fb, K, sa, sb, _ = ed2_element_block(props, qn, qa, qb, 0.0)
    ec_a = algorithmic_force_compiled(props, qn, qa, 0.0, 0.0)
    ec_b = algorithmic_force_compiled(props, qa, qb, 0.0, 0.0)
    ec_b1 = algorithmic_force_compiled(props, qa, qb, 0.0, 1.0)  # ∂/∂q_a + ∂/∂q_b
    # to round-off: the ED2 kernel takes cos, sin θ_m from the addition theorem, the EC kernel directly
    for got, want in (
        (fa, ec_a.force),
        (fb, ec_b.force),
        (sa, ec_a.stress),
        (sb, ec_b.stress),
        (K[:, :6, :6], ec_a.tangent),
        (K[:, 6:, 6:], ec_b.tangent),
    ):
        assert relative_error(got, want) <= 1e-13
    assert not K[:, :6, 6:].any()
    assert relative_error(K[:, 6:, :6], ec_b1.tangent - ec_b.tangent) <= 1e-12


@pytest.mark.parametrize("alpha", ALPHAS)
def test_stage_work_is_the_energy_change_plus_the_dissipation(rng, alpha):
    """f_a·(q_a − q_n) + f_b·(q_b − q_a) = V(q_b) − V(q_n) + α Σ L δSᵀ C δS, to round-off."""
    model = random_model(rng, n_elements=8)
    asm = Assembly(model)
    props = element_properties(asm.elements)
    qn, qa, qb = random_stages(rng, model, asm)
    fa, fb, _, _, _, dS = ed2_element_block(props, qn, qa, qb, alpha, tangent=False)
    work = np.sum(fa * (qa - qn)) + np.sum(fb * (qb - qa))
    V = lambda q: strain_energy(asm.elements, q).sum()  # noqa: E731
    D = ed2_dissipation(props, dS)
    e = asm.elements
    assert D == pytest.approx(
        np.sum(e.length * (e.EA * dS[:, 0] ** 2 + e.GA * dS[:, 1] ** 2 + e.EI * dS[:, 2] ** 2))
    )
    scale = V(qn) + V(qa) + V(qb)
    assert abs(work - (V(qb) - V(qn) + alpha * D)) <= 1e-12 * scale
