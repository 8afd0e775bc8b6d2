"""Compiled energy–momentum kernel (reissner.elements.energy_momentum_numba): agreement with the numpy
reference, tangent against central differences, exact discrete gradient f·x = V_{n+1} − V_n."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from oracle.energy_momentum import em_force
from oracle.linear import algorithmic_force
from reissner.elements.energy_momentum import cayley_angle
from reissner.elements.energy_momentum_numba import (
    em_element_kernel,
    em_force_compiled,
    em_force_compiled_full,
)
from reissner.elements.linear import ElementData, element_strains, strain_energy
from reissner.elements.linear_numba import element_properties

KINDS = ["zero", "tiny", "series", "equal", "translation", "large", "far", "mixed"]


def random_elements(rng, ne: int) -> ElementData:
    """Straight (Γ₀ = (1, 0)) and curved (Γ₀ = (cos δ, sin δ), |δ| < 0.6) elements, θ₀ anywhere in ±4π,
    lengths 0.01–10, EA, GA, EI spanning 1e2–1e9 independently."""
    L = 10.0 ** rng.uniform(-2.0, 1.0, ne)
    th0 = rng.uniform(-4 * np.pi, 4 * np.pi, ne)
    delta = np.where(rng.random(ne) < 0.5, 0.0, rng.uniform(-0.6, 0.6, ne))
    gamma0 = np.column_stack([np.cos(delta), np.sin(delta)])
    stiff = 10.0 ** rng.uniform(2.0, 9.0, (3, ne))
    dofs = np.arange(6 * ne).reshape(ne, 6)
    return ElementData(dofs, L, th0, gamma0, stiff[0], stiff[1], stiff[2], np.ones(ne), np.ones(ne))


def random_configuration(rng, data: ElementData) -> np.ndarray:
    """qe [ne, 6]: nodal rotations anywhere in ±20 rad with kinks θ₂ − θ₁ up to ±1.5, the chord strained
    by O(0.1) from the reference (Γ = Γ₀ + noise), positions anywhere."""
    ne = data.length.shape[0]
    qe = np.empty((ne, 6))
    qe[:, 0:2] = rng.normal(0.0, 3.0, (ne, 2))
    qe[:, 2] = rng.uniform(-20.0, 20.0, ne)
    qe[:, 5] = qe[:, 2] + rng.uniform(-1.5, 1.5, ne)
    thg = data.theta0 + 0.5 * (qe[:, 2] + qe[:, 5])
    gam = data.gamma0 + rng.normal(0.0, 0.1, (ne, 2))
    c, s = np.cos(thg), np.sin(thg)
    qe[:, 3] = qe[:, 0] + data.length * (c * gam[:, 0] - s * gam[:, 1])
    qe[:, 4] = qe[:, 1] + data.length * (s * gam[:, 0] + c * gam[:, 1])
    return qe


def random_increments(rng, data: ElementData, kind: str) -> np.ndarray:
    """xe = (Δr₁, w₁, Δr₂, w₂) [ne, 6] of one kind: exactly zero; tiny (1e-9); small rotations (1e-3 rad:
    both series branches); equal nodal rotations (u = 0 and φ = 0 exactly, Δθ up to 1.4); translations only;
    large (|Δθ| ≤ 1.4, |Δr| ~ 0.3 L); far (w₁w₂ < −2: the plain quotient of g); mixed (each element any)."""
    ne = data.length.shape[0]
    if kind == "mixed":
        pick = rng.integers(0, len(KINDS) - 1, ne)
        parts = [random_increments(rng, data, k) for k in KINDS[:-1]]
        return np.choose(pick[:, None], parts)
    x = np.zeros((ne, 6))
    if kind == "zero":
        return x
    scale_r = {"tiny": 1e-9, "series": 1e-3, "translation": 0.3}.get(kind, 0.3)
    x[:, [0, 1, 3, 4]] = scale_r * data.length[:, None] * rng.normal(0.0, 1.0, (ne, 4))
    if kind == "translation":
        return x
    if kind == "tiny":
        dth = rng.normal(0.0, 1e-9, (ne, 2))
    elif kind == "series":
        dth = rng.uniform(-1e-3, 1e-3, (ne, 2))
    elif kind == "equal":
        dth = np.repeat(rng.uniform(-1.4, 1.4, (ne, 1)), 2, axis=1)
    elif kind == "large":
        dth = rng.uniform(-1.4, 1.4, (ne, 2))
    else:  # far
        a = rng.uniform(1.3, 1.4, ne) * rng.choice([-1.0, 1.0], ne)
        dth = np.column_stack([a, -a * rng.uniform(0.97, 1.0, ne)])
    x[:, [2, 5]] = 2.0 * np.tan(0.5 * dth)
    return x


def case(seed: int, kind: str, ne: int = 60):
    rng = np.random.default_rng(seed)
    data = random_elements(rng, ne)
    qe = random_configuration(rng, data)
    return data, element_properties(data), qe, random_increments(rng, data, kind)


def assert_close(A, B, rtol, label, rtol_element=None):
    """|A − B| ≤ rtol max|B| over the whole array, and ≤ rtol_element (default rtol) of each element's
    (row's) max|B|."""
    A, B = A.reshape(A.shape[0], -1), B.reshape(B.shape[0], -1)
    diff = np.abs(A - B)
    assert diff.max() <= rtol * np.abs(B).max(), (label, diff.max() / np.abs(B).max())
    per = diff.max(axis=1) / np.maximum(np.abs(B).max(axis=1), 1e-300)
    assert per.max() <= (rtol if rtol_element is None else rtol_element), (label, per.max())


def assert_agrees(f, K, stress, phi, ref):
    """Compiled output against the numpy reference: 1e-12 of each array's max-abs. Per element the two
    can differ by more than that where a resultant is a small difference (|Γ| ≪ |Γ₀|, a stiff element at
    small strain), at the conditioning of that difference, not of the kernel: 1e-9 there, which still
    catches any wrong branch or row."""
    assert_close(f, ref.force, 1e-12, "force", 1e-9)
    assert_close(K, ref.tangent, 1e-12, "tangent", 1e-9)
    assert_close(stress, ref.stress, 1e-12, "stress", 1e-9)
    assert np.abs(phi - ref.phi_new).max() <= 1e-12 * max(np.abs(ref.phi_new).max(), 1.0)


@njit(cache=True)
def _direct(props, qe, xe, order, f, K, stress, phi):
    """em_element_kernel with distinct row indices: element e, input row order[e], output slot 0 copied out."""
    fe = np.empty((1, 6))
    Ke = np.empty((1, 6, 6))
    for e in range(props.shape[0]):
        i = order[e]
        phi[e] = em_element_kernel(props, e, qe, xe, i, True, fe, Ke, stress, 0)
        f[e] = fe[0]
        K[e] = Ke[0]


# ------------------------------------------------------------------------------------------ agreement
def test_branches_are_exercised():
    """The increment kinds reach both branches of sinc(φ/4), atan(u)/u and the divided rotation g."""
    for kind, series, far in [("zero", True, False), ("series", True, False), ("far", False, True)]:
        _, _, _, xe = case(1, kind)
        w1, w2 = xe[:, 2], xe[:, 5]
        phi = cayley_angle(w2) - cayley_angle(w1)
        c = 1.0 + 0.25 * w1 * w2
        assert np.all((np.abs(phi) / 4 < 1e-2) == series)
        assert np.all((np.abs((w2 - w1) / (2 * c)) < 1e-2) == series)
        assert np.all((c <= 0.5) == far)
    _, _, _, xe = case(1, "large")
    w1, w2 = xe[:, 2], xe[:, 5]
    assert np.any(np.abs(cayley_angle(w2) - cayley_angle(w1)) / 4 >= 1e-2)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", [0, 1])
def test_compiled_kernel_agrees_with_numpy_reference(seed, kind):
    data, props, qe, xe = case(seed, kind)
    ref = em_force(data, qe, xe)
    f, K, stress, phi = em_force_compiled(props, qe, xe)
    assert_agrees(f, K, stress, phi, ref)
    full = em_force_compiled_full(props, qe, xe, tangent=False)
    assert full.tangent is None
    np.testing.assert_array_equal(full.force, f)
    # strain increments: differences of O(1) strains, equal to round-off of the strains themselves
    gam, kap = element_strains(data, qe)
    g_scale = np.abs(gam).max() + np.abs(data.gamma0).max()
    np.testing.assert_allclose(full.dstrain[:, :2], ref.dstrain[:, :2], rtol=0, atol=1e-13 * g_scale)
    np.testing.assert_allclose(full.dstrain[:, 2], ref.dstrain[:, 2], rtol=0, atol=1e-13 * np.abs(kap).max())
    f2, K2, s2, p2 = em_force_compiled(props, qe, xe, tangent=False)
    assert K2 is None
    np.testing.assert_array_equal(f2, f)
    np.testing.assert_array_equal(s2, stress)
    np.testing.assert_array_equal(p2, phi)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_compiled_kernel_agrees_on_mixed_random_data(seed):
    data, props, qe, xe = case(seed, "mixed", ne=40)
    ref = em_force(data, qe, xe)
    f, K, stress, phi = em_force_compiled(props, qe, xe)
    assert_agrees(f, K, stress, phi, ref)


def test_element_kernel_row_indices(rng):
    """em_element_kernel reads props[e], qe[i], xe[i] and writes f[o], K[o], stress[e]."""
    data, props, qe, xe = case(3, "mixed", ne=20)
    order = rng.permutation(20)
    qp, xp = np.empty_like(qe), np.empty_like(xe)
    qp[order], xp[order] = qe, xe  # element e's rows at order[e]
    f, K, stress, phi = np.empty((20, 6)), np.empty((20, 6, 6)), np.empty((20, 3)), np.empty(20)
    _direct(props, qp, xp, order, f, K, stress, phi)
    ref = em_force(data, qe, xe)
    assert_agrees(f, K, stress, phi, ref)


# ------------------------------------------------------------------------------------------ tangent
@pytest.mark.parametrize("kind", ["zero", "tiny", "series", "equal", "large", "far", "mixed"])
def test_compiled_tangent_matches_central_differences(kind):
    _, props, qe, xe = case(2, kind, ne=40)
    _, K, _, _ = em_force_compiled(props, qe, xe)
    L = props[:, 0]
    Kfd = np.empty_like(K)
    for j in range(6):
        h = 1e-5 * (L if j not in (2, 5) else np.ones_like(L))  # round-off ~ 1e-16/h: EI/(EA L²) up to 1e11
        dx = np.zeros_like(xe)
        dx[:, j] = h
        fp = em_force_compiled(props, qe, xe + dx, tangent=False)[0]
        fm = em_force_compiled(props, qe, xe - dx, tangent=False)[0]
        Kfd[:, :, j] = (fp - fm) / (2 * h[:, None])
    assert_close(K, Kfd, 1e-6, "tangent")


# ------------------------------------------------------------------------------------------ energy
def _energy_condition(data, q):
    """Σ_j |∂V/∂q_j| |q_j| + |∂V/∂θ₀| |θ₀| per element: V's sensitivity to round-off in its inputs (large for
    small strains at rotations of many radians and positions far from the origin)."""
    fi = algorithmic_force(data, q, q, 0.0, 1.0, tangent=False).force  # ∂V/∂q
    return (np.abs(fi) * np.abs(q)).sum(axis=1) + (np.abs(fi[:, 2]) + np.abs(fi[:, 5])) * np.abs(data.theta0)


def _identity_error(data, props, qe, xe):
    """|f·x − (V_{n+1} − V_n)| per element and its round-off scale: the largest of V_n, V_{n+1}, Σ|f_i x_i|
    and the energies' input sensitivities at both states."""
    f = em_force_compiled(props, qe, xe, tangent=False)[0]
    q1 = qe + xe
    q1[:, [2, 5]] = qe[:, [2, 5]] + cayley_angle(xe[:, [2, 5]])
    V0, V1 = strain_energy(data, qe), strain_energy(data, q1)
    work = np.einsum("ei,ei->e", f, xe)
    scale = np.maximum.reduce(
        [V0, V1, np.abs(f * xe).sum(axis=1), _energy_condition(data, qe), _energy_condition(data, q1)]
    )
    return np.abs(work - (V1 - V0)), scale


@pytest.mark.parametrize("kind", KINDS)
def test_exact_discrete_gradient(kind):
    data, props, qe, xe = case(4, kind)
    err, scale = _identity_error(data, props, qe, xe)
    assert np.all(err <= 1e-13 * scale), (err / scale).max()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_exact_discrete_gradient_on_mixed_random_data(seed):
    data, props, qe, xe = case(seed, "mixed", ne=40)
    err, scale = _identity_error(data, props, qe, xe)
    assert np.all(err <= 1e-13 * scale), (err / scale).max()
