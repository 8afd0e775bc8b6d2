"""Higher-order Lagrange elements (reissner.elements.higher_order): kernel checks, h-convergence on B4 and
B5 for orders 1, 2, 3, and the EC/ED energy identities on B1, each with a small standalone dense solver that
uses only the kernel (the elements are not yet wired into Model/Assembly)."""

import numpy as np
import pytest

from oracle.higher_order import algorithmic_force_ho
from oracle.linear import algorithmic_force
from reissner.elements.higher_order import (
    LagrangeElementData,
    consistent_mass_ho,
    lagrange_basis,
    line_mesh,
    strain_energy_ho,
)
from reissner.elements.linear import ElementData, consistent_mass


# ------------------------------------------------------------------------------------------ helpers
def line(order, n, start, end, EA, GA, EI, rhoA=0.0, rhoI=0.0):
    xy, conn, th = line_mesh([start, end], n, order)
    data = LagrangeElementData.from_arrays(order, xy, conn, th, EA, GA, EI, rhoA, rhoI)
    q0 = np.zeros(3 * xy.shape[0])
    q0[0::3], q0[1::3] = xy[:, 0], xy[:, 1]
    return data, q0


def assemble(data, qa, qb, alpha=0.0, s=0.0):
    """Global force [n] and dense tangent [n, n] of the whole mesh."""
    n = qa.size
    out = algorithmic_force_ho(data, qa[data.dofs], qb[data.dofs], alpha, s)
    f = np.bincount(data.dofs.ravel(), out.force.ravel(), minlength=n)
    K = np.zeros((n, n))
    np.add.at(K, (data.dofs[:, :, None], data.dofs[:, None, :]), out.tangent)
    return f, K, out


def dense_mass(data, n):
    M = np.zeros((n, n))
    np.add.at(M, (data.dofs[:, :, None], data.dofs[:, None, :]), consistent_mass_ho(data))
    return M


def static_tip(order, n, L, EA, GA, EI, tip_load, steps=5):
    """Cantilever clamped at x = 0 with a dead tip load (fx, fy, moment); load stepping with Newton."""
    data, q = line(order, n, (0.0, 0.0), (L, 0.0), EA, GA, EI)
    free = np.arange(3, q.size)
    F = np.zeros(q.size)
    F[-3:] = tip_load
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:
        for _ in range(30):
            f, K, _ = assemble(data, q, q, s=1.0)
            R = (f - lam * F)[free]
            if np.abs(R).max() <= 1e-10 * np.abs(f).max():
                break
            dx = np.linalg.solve(K[np.ix_(free, free)], R)
            q[free] -= dx
            if np.abs(dx).max() < 1e-14 * L:
                break
        else:
            raise AssertionError("static Newton did not converge")
    return q[-3:]


def fitted_order(ns, errors):
    return -np.polyfit(np.log(ns), np.log(errors), 1)[0]


# ------------------------------------------------------------------------------------------ kernel
def random_mesh(rng, order, ne=3):
    nn = ne * order + 1
    xy = np.cumsum(rng.uniform(0.2, 0.6, (nn, 2)), axis=0)
    conn = np.arange(ne)[:, None] * order + np.arange(order + 1)
    th0 = rng.uniform(-0.4, 0.4, (ne, order + 1))
    data = LagrangeElementData.from_arrays(
        order, xy, conn, th0, rng.uniform(50, 200, ne), rng.uniform(20, 100, ne), rng.uniform(1, 5, ne), 1, 1
    )
    nd = 3 * (order + 1)
    qa = np.concatenate([xy[conn], np.zeros((ne, order + 1, 1))], axis=2).reshape(ne, nd)
    qa = qa + 0.1 * rng.normal(size=(ne, nd))
    qa[:, 2::3] = rng.uniform(-5, 5, (ne, order + 1))
    return data, qa, qa + 0.4 * rng.normal(size=(ne, nd))


def test_lagrange_basis_partition_of_unity_and_nodal_property():
    for p in (1, 2, 3):
        nodes = np.linspace(-1, 1, p + 1)
        N, dN = lagrange_basis(p, nodes)
        np.testing.assert_allclose(N, np.eye(p + 1), atol=1e-14)
        xi = np.linspace(-1, 1, 7)
        N, dN = lagrange_basis(p, xi)
        np.testing.assert_allclose(N.sum(axis=1), 1.0, atol=1e-14)
        np.testing.assert_allclose(dN.sum(axis=1), 0.0, atol=1e-13)
        np.testing.assert_allclose(N @ nodes, xi, atol=1e-14)  # reproduces ξ
        np.testing.assert_allclose(dN @ nodes, 1.0, atol=1e-13)


def test_order_one_reproduces_the_linear_kernel(rng):
    xy = np.cumsum(rng.uniform(0.4, 1.2, (6, 2)), axis=0)
    conn = np.column_stack([np.arange(5), np.arange(1, 6)])
    th0 = rng.uniform(-0.4, 0.4, (5, 2))
    EA, GA, EI = rng.uniform(50, 200, 5), rng.uniform(20, 100, 5), rng.uniform(1, 5, 5)
    lin = ElementData.from_arrays(xy, conn, th0, EA, GA, EI, np.ones(5), np.full(5, 0.5))
    ho = LagrangeElementData.from_arrays(1, xy, conn, th0, EA, GA, EI, 1.0, 0.5)
    qa = rng.normal(size=(5, 6))
    qb = qa + 0.3 * rng.normal(size=(5, 6))
    for s in (0.0, 0.5):
        a, b = algorithmic_force(lin, qa, qb, 0.1, s), algorithmic_force_ho(ho, qa, qb, 0.1, s)
        np.testing.assert_allclose(b.force, a.force, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b.tangent, a.tangent, rtol=0, atol=1e-12)
    np.testing.assert_allclose(consistent_mass_ho(ho), consistent_mass(lin), atol=1e-14)


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("alpha", [0.0, 0.2])
def test_energy_identity_holds_pointwise(rng, order, alpha):
    """f_alg(q_a, q_b)·Δq = V_b − V_a + α Σ_g w_g J_g (ΔΓᵀCΔΓ + EIΔκ²) to round-off, rotations far beyond ±π."""
    data, qa, qb = random_mesh(rng, order)
    out = algorithmic_force_ho(data, qa, qb, alpha, tangent=False)
    d = out.dstrain
    diss = alpha * np.sum(
        data.weight * (data.EA[:, None] * d[..., 0] ** 2 + data.GA[:, None] * d[..., 1] ** 2)
        + data.weight * data.EI[:, None] * d[..., 2] ** 2,
        axis=1,
    )
    dV = strain_energy_ho(data, qb) - strain_energy_ho(data, qa)
    work = np.einsum("ek,ek->e", out.force, qb - qa)
    assert np.abs(work - dV - diss).max() <= 1e-13 * np.abs(dV).max()


@pytest.mark.parametrize("order", [2, 3])
@pytest.mark.parametrize("alpha, s", [(0.0, 0.0), (0.2, 0.0), (0.0, 0.5), (0.1, 1.0)])
def test_tangent_matches_finite_differences(rng, order, alpha, s):
    data, qa, qb = random_mesh(rng, order)
    if s == 1.0:
        qb = qa
    out = algorithmic_force_ho(data, qa, qb, alpha, s)
    nd = qa.shape[1]
    h = 1e-6
    fd = np.zeros_like(out.tangent)
    for k in range(nd):
        e = np.zeros(nd)
        e[k] = h
        fp = algorithmic_force_ho(data, qa + s * e, qb + e, alpha, tangent=False).force
        fm = algorithmic_force_ho(data, qa - s * e, qb - e, alpha, tangent=False).force
        fd[:, :, k] = (fp - fm) / (2 * h)
    assert np.abs(out.tangent - fd).max() <= 1e-8 * np.abs(fd).max()
    if s == 1.0:  # the static tangent is a Hessian
        np.testing.assert_allclose(out.tangent, out.tangent.transpose(0, 2, 1), atol=1e-10)


@pytest.mark.parametrize("order", [2, 3])
def test_rigid_motion_gives_zero_force_and_reference_is_stress_free(order):
    data, q0 = line(order, 3, (0.0, 0.0), (3.0, 1.0), 100.0, 50.0, 2.0)
    f0, _, _ = assemble(data, q0, q0, s=1.0)
    assert np.abs(f0).max() <= 1e-12
    a = 2.3 + 2 * np.pi  # any rotation, also beyond ±π
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    qr = q0.copy()
    pts = (R @ q0.reshape(-1, 3)[:, :2].T).T + [0.7, -1.1]
    qr[0::3], qr[1::3], qr[2::3] = pts[:, 0], pts[:, 1], a
    fr, _, _ = assemble(data, qr, qr, s=1.0)
    assert np.abs(fr).max() <= 1e-11 * 100


# ------------------------------------------------------------------------------------------ h-convergence
#: meshes (number of elements) per order: in the asymptotic range and above the round-off floor
MESHES = {1: [4, 8, 16, 32], 2: [2, 4, 8, 16], 3: [2, 3, 4, 6]}


@pytest.mark.parametrize("order", [1, 2, 3])
def test_rollup_tip_converges_at_order_2p(order):
    """B4 at λ = 1/2. The exact solution has N = Q = 0 and θ linear in s (exactly representable), so the
    discrete r′ equals (cos θ, sin θ) at the p Gauss points and the tip position is the p-point Gauss rule
    of ∫(cos θ, sin θ) ds: error O(h^{2p}) — expected rates 2, 4, 6."""
    L, EI, lam = 10.0, 500.0, 0.5
    a = 2 * np.pi * lam
    exact = np.array([L * np.sin(a) / a, L * (1 - np.cos(a)) / a])
    ns = MESHES[order]
    errors = []
    for n in ns:
        tip = static_tip(order, n, L, 1e4, 1e4, EI, (0.0, 0.0, lam * 2 * np.pi * EI / L))
        assert abs(tip[2] - a) <= 1e-9
        errors.append(np.hypot(*(tip[:2] - exact)))
    rate = fitted_order(ns, errors)
    assert abs(rate - 2 * order) <= 0.3, (rate, errors)


@pytest.mark.parametrize("order", [1, 2, 3])
def test_mattiasson_tip_deflection_converges_at_order_2p(order):
    """B5 at PL²/EI = 1 (EA = GA = 1e6 EI/L²): tip deflection against a fine order-3 solution (32
    elements); measured rates 2.00, 3.94, 6.03 — expected 2p (nodal superconvergence of the reduced-
    integration Lagrange element, as for B4). The fine solution matches Mattiasson's 0.30172 and 0.46135."""
    ref = static_tip(3, 32, 1.0, 1e6, 1e6, 1.0, (0.0, -1.0, 0.0))
    assert abs(-ref[1] - 0.30172) < 5e-6 and abs(-ref[2] - 0.46135) < 5e-6
    ns = MESHES[order]
    errors = [abs(static_tip(order, n, 1.0, 1e6, 1e6, 1.0, (0.0, -1.0, 0.0))[1] - ref[1]) for n in ns]
    rate = fitted_order(ns, errors)
    assert abs(rate - 2 * order) <= 0.3, (rate, errors)


# ------------------------------------------------------------------------------------------ B1 energy
def flying_beam_run(order, n_elements, alpha=0.0, beta=0.0, dt=0.1, t_end=5.0):
    """B1 with elements of ``order`` by the EC (α = β = 0) or ED scheme: returns per-step arrays of the
    total energy, the external work and the dissipation D_α + D_β."""
    data, q = line(order, n_elements, (6.0, 0.0), (0.0, 8.0), 1e4, 1e4, 100.0, 1.0, 10.0)
    n = q.size
    M = dense_mass(data, n)
    v = np.zeros(n)
    F = np.zeros(n)
    F[0:3] = (8.0, 0.0, -80.0)
    energy = [strain_energy_ho(data, q[data.dofs]).sum()]
    work, diss = [0.0], [0.0]
    c = 1.0 / (0.5 + beta)
    for k in range(int(round(t_end / dt))):
        fext = F if (k + 0.5) * dt <= 2.5 else np.zeros(n)
        qb = q + dt * v
        for _ in range(30):
            vb = c * ((qb - q) / dt - (0.5 - beta) * v)
            fa, Ka, out = assemble(data, q, qb, alpha)
            R = M @ (vb - v) / dt + fa - fext
            if np.abs(R).max() <= 1e-11 * max(np.abs(fa).max(), np.abs(fext).max(), 1.0):
                break
            qb = qb - np.linalg.solve(c * M / dt**2 + Ka, R)
        else:
            raise AssertionError("dynamic Newton did not converge")
        vb = c * ((qb - q) / dt - (0.5 - beta) * v)
        d = out.dstrain
        d_alpha = alpha * np.sum(
            data.weight * (1e4 * d[..., 0] ** 2 + 1e4 * d[..., 1] ** 2 + 100.0 * d[..., 2] ** 2)
        )
        d_beta = beta * (vb - v) @ M @ (vb - v)
        work.append(work[-1] + fext @ (qb - q))
        diss.append(diss[-1] + d_alpha + d_beta)
        q, v = qb, vb
        energy.append(0.5 * v @ M @ v + strain_energy_ho(data, q[data.dofs]).sum())
    return np.array(energy), np.array(work), np.array(diss)


@pytest.mark.parametrize("order, n", [(2, 5), (3, 4)])
def test_flying_beam_energy_conserving_and_decaying_with_higher_order_elements(order, n):
    """EC: E_n − E_0 − W_n = 0 to solver tolerance, E constant after the pulse (t > 2.5). ED (α = β = 0.1):
    E_n − E_0 − W_n + D_n = 0 and E decreasing after the pulse."""
    E, W, D = flying_beam_run(order, n)
    assert np.abs(E - E[0] - W).max() <= 1e-8 * E.max()
    after = E[26:]
    assert np.ptp(after) <= 1e-8 * after.mean()
    E, W, D = flying_beam_run(order, n, alpha=0.1, beta=0.1)
    assert np.abs(E - E[0] - W + D).max() <= 1e-8 * E.max()
    assert np.all(np.diff(E[26:]) <= 1e-9 * E.max()) and E[-1] < 0.99 * E[26]


def test_slender_cantilever_frequencies_with_higher_order_elements():
    """The B6 check with a dense eigen-solve on the kernel's static tangent and consistent mass (r/L = 1e-3):
    order 2 at 20 elements and order 3 at 10 give the first four Euler–Bernoulli frequencies within 1e-3
    (the remaining −2.5e-4 on mode 4 is the beam's own shear and rotary inertia); order 1 needs ~120."""
    import scipy.linalg

    beta_l = np.array([1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349])
    r = 1e-3
    for order, n in ((2, 20), (3, 10)):
        data, q = line(order, n, (0.0, 0.0), (1.0, 0.0), 1 / r**2, 0.4 / r**2, 1.0, 1.0, r * r)
        _, K, _ = assemble(data, q, q, s=1.0)
        M = dense_mass(data, q.size)
        fr = np.arange(3, q.size)
        lam = scipy.linalg.eigh(
            K[np.ix_(fr, fr)], M[np.ix_(fr, fr)], eigvals_only=True, subset_by_index=[0, 3]
        )
        assert np.all(np.abs(np.sqrt(lam) / beta_l**2 - 1) <= 1e-3), (order, np.sqrt(lam) / beta_l**2 - 1)
