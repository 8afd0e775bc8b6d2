"""Compiled (numba) element block of the second-order energy-decaying scheme (ED2, docs/theory.md §4b).

Per element, with the configurations q_n, q_a, q_b of the step start and of the two stages, the block of
:meth:`reissner.integrators.energy_decaying2.EnergyDecaying2.residual` is

    δS = S_b − 2S_a + S_n ,
    f_a = L B_alg(q_n, q_a)ᵀ C[½(S_n + S_a) − α δS] ,   f_b = L B_alg(q_a, q_b)ᵀ C[½(S_a + S_b) + α δS] ,

(the EC force between two configurations with the stress shifted, the Γ part of the shift entering as a
shift of Γ₀, the κ part on the moment rows) and the 12×12 tangent ∂(f_a, f_b)/∂(q_a, q_b) (no inertia):

    K_aa = ∂f_a/∂q_a + 2α L B_aᵀ C ∂S/∂q(q_a) ,   K_ab = −α L B_aᵀ C ∂S/∂q(q_b) ,
    K_ba = ∂f_b/∂q_a − 2α L B_bᵀ C ∂S/∂q(q_a) ,   K_bb = ∂f_b/∂q_b + α L B_bᵀ C ∂S/∂q(q_b) ,

with B_a = B_alg(q_n, q_a), B_b = B_alg(q_a, q_b). The EC parts come from
:func:`reissner.elements.linear_numba.element_kernel` (α = 0 there, the shift through a scratch property
row); ∂f_b/∂q_a is the ∂/∂q_b tangent of the swapped pair (q_b, q_a), the EC force with α = 0 being
symmetric in its two configurations. The α couplings are written out from the structure of B_alg (rows
Γ₁, Γ₂ with ∓Z₁Rᵀ on the translations and one shared θ entry, row κ with ∓1).

``tests/test_ed2_kernel.py`` checks the agreement with the numpy code to 1e-12 and the tangent against
central differences. Measured on the 2-core development machine, busy at the time (the EC kernel of
:mod:`~reissner.elements.linear_numba` ran at 170 ns per element with tangent in the same runs), force and
tangent, α = 0.05, random configurations, warm cache, the loop :func:`ed2_block_kernel` on preallocated
outputs against the numpy element block of the integrator (three EC forces, four increment operators,
the einsums): 10 elements 8.9 µs (numpy 1.4 ms), 1 000 elements 0.80 ms (numpy 7.9 ms), 10 000 elements
8.3 ms (numpy 79 ms): about 800 ns per element, 10–160× faster than numpy; forces alone about 390 ns per
element; :func:`ed2_element_block` adds the allocation of the outputs (5 µs at 10 elements). Almost all of
it is sines and cosines (about 37 per element, 20 ns each): each of the three EC kernel calls evaluates
its own.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.elements.linear_numba import EA_, EI_, G0X, G0Y, GA_, L_, TH0, element_kernel

__all__ = ["ed2_scratch", "ed2_element_kernel", "ed2_block_kernel", "ed2_element_block", "ed2_dissipation"]


def ed2_scratch() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The scratch arrays (ps, fs, ds, Ks) of :func:`ed2_element_kernel`: ps [1, 7] (the shifted property
    row), fs [2, 6] (forces and stress of the EC kernel), ds [1, 3] (its strain increments), Ks [2, 6, 6]
    (the two b-stage EC tangents). Allocate once, reuse for every element."""
    return np.empty((1, 7)), np.empty((2, 6)), np.empty((1, 3)), np.empty((2, 6, 6))


@njit(cache=True, error_model="numpy", inline="always")
def _increment_rows(L, tha, thb, cb, sb, rmx, rmy):  # pragma: no cover
    """Γ rows of L·B_alg between two configurations with θ_g = tha, thb (cb, sb = cos thb, sin thb) and
    mid-point r′ = (rmx, rmy): (a00, a01, a10, a11, t0, t1), the translation entries ±(a_k0, a_k1) =
    ±Z₁ R(θ_m)ᵀ (− at node 1) and the θ entry t_k shared by both nodes."""
    half = 0.5 * (thb - tha)
    z1 = np.cos(half)
    sh = np.sin(half)
    if abs(half) < 1e-2:
        x2 = half * half
        z2 = 1.0 - x2 / 6.0 + x2 * x2 / 120.0
    else:
        z2 = sh / half
    c = cb * z1 + sb * sh  # θ_m = θ_b − Δθ/2
    s = sb * z1 - cb * sh
    RTr0 = c * rmx + s * rmy
    RTr1 = -s * rmx + c * rmy
    hz = -0.5 * (L * z2)
    return z1 * c, z1 * s, -(z1 * s), z1 * c, hz * -RTr1, hz * RTr0


@njit(cache=True, error_model="numpy", inline="always")
def _add_coupling(K, o, r0, c0, w, LB, D, EA, GA, EI, L):  # pragma: no cover
    """K[o, r0:r0+6, c0:c0+6] += w · (L B)ᵀ C D with the Γ rows of L B given by LB = (a00, a01, a10, a11,
    t0, t1) (:func:`_increment_rows`), those of D = ∂S/∂q by D = (d00, d01, d10, d11, u0, u1) (translations
    ±d_k·, − at node 1; θ entry u_k), and the κ rows ∓1 and ∓1/L."""
    a00, a01, a10, a11, t0, t1 = LB
    d00, d01, d10, d11, u0, u1 = D
    # translation-translation, translation-θ, θ-translation and θ-θ sums over the Γ rows
    P00 = a00 * (EA * d00) + a10 * (GA * d10)
    P01 = a00 * (EA * d01) + a10 * (GA * d11)
    P10 = a01 * (EA * d00) + a11 * (GA * d10)
    P11 = a01 * (EA * d01) + a11 * (GA * d11)
    Q0 = a00 * (EA * u0) + a10 * (GA * u1)
    Q1 = a01 * (EA * u0) + a11 * (GA * u1)
    R0 = t0 * (EA * d00) + t1 * (GA * d10)
    R1 = t0 * (EA * d01) + t1 * (GA * d11)
    T = t0 * (EA * u0) + t1 * (GA * u1)
    Tk = EI / L
    for r, sr in ((0, -1.0), (3, 1.0)):
        for j, sj in ((0, -1.0), (3, 1.0)):
            g = w * (sr * sj)
            K[o, r0 + r, c0 + j] += g * P00
            K[o, r0 + r, c0 + j + 1] += g * P01
            K[o, r0 + r + 1, c0 + j] += g * P10
            K[o, r0 + r + 1, c0 + j + 1] += g * P11
        g = w * sr
        K[o, r0 + r, c0 + 2] += g * Q0
        K[o, r0 + r, c0 + 5] += g * Q0
        K[o, r0 + r + 1, c0 + 2] += g * Q1
        K[o, r0 + r + 1, c0 + 5] += g * Q1
    for r, sr in ((2, -1.0), (5, 1.0)):
        for j, sj in ((0, -1.0), (3, 1.0)):
            g = w * sj
            K[o, r0 + r, c0 + j] += g * R0
            K[o, r0 + r, c0 + j + 1] += g * R1
        K[o, r0 + r, c0 + 2] += w * (T + (sr * -1.0) * Tk)
        K[o, r0 + r, c0 + 5] += w * (T + sr * Tk)


@njit(cache=True, error_model="numpy")
def ed2_element_kernel(
    props, e, qn, qa, qb, i, alpha, tangent, fa, fb, K, stress_a, stress_b, dS, o, ps, fs, ds, Ks
):  # pragma: no cover
    """ED2 block of element ``e`` (row of props [ne, 7]) for the configurations qn[i], qa[i], qb[i] (rows
    of [m, 6] arrays) and the stress parameter ``alpha``. Writes fa[o] [6], fb[o] [6] (the two stage
    forces), K[o] [12, 12] (if tangent; rows (f_a, f_b), columns (q_a, q_b); no inertia), stress_a[e],
    stress_b[e] (the shifted stage resultants C[½(S_n + S_a) − α δS], C[½(S_a + S_b) + α δS]) and dS[e]
    (δS = S_b − 2S_a + S_n). Scratch (:func:`ed2_scratch`): ps [1, 7], fs [2, 6], ds [1, 3], Ks [2, 6, 6].
    Definitions in the module docstring. Not inlined into callers: that tripled the compile time (about
    8 s → 20 s) for no measurable gain."""
    L = props[e, L_]
    th0 = props[e, TH0]
    g0x = props[e, G0X]
    g0y = props[e, G0Y]
    EA = props[e, EA_]
    GA = props[e, GA_]
    EI = props[e, EI_]
    # strains S = (Γ₁, Γ₂, κ) of the three configurations, Γ = R(θ_g)ᵀ r′ − Γ₀
    rnx = (qn[i, 3] - qn[i, 0]) / L
    rny = (qn[i, 4] - qn[i, 1]) / L
    rax = (qa[i, 3] - qa[i, 0]) / L
    ray = (qa[i, 4] - qa[i, 1]) / L
    rbx = (qb[i, 3] - qb[i, 0]) / L
    rby = (qb[i, 4] - qb[i, 1]) / L
    thn = th0 + 0.5 * (qn[i, 2] + qn[i, 5])
    tha = th0 + 0.5 * (qa[i, 2] + qa[i, 5])
    thb = th0 + 0.5 * (qb[i, 2] + qb[i, 5])
    cn, sn = np.cos(thn), np.sin(thn)
    ca, sa = np.cos(tha), np.sin(tha)
    cb, sb = np.cos(thb), np.sin(thb)
    RTn0 = cn * rnx + sn * rny
    RTn1 = -sn * rnx + cn * rny
    RTa0 = ca * rax + sa * ray
    RTa1 = -sa * rax + ca * ray
    RTb0 = cb * rbx + sb * rby
    RTb1 = -sb * rbx + cb * rby
    d0 = ((RTb0 - g0x) - 2.0 * (RTa0 - g0x)) + (RTn0 - g0x)
    d1 = ((RTb1 - g0y) - 2.0 * (RTa1 - g0y)) + (RTn1 - g0y)
    d2 = ((qb[i, 5] - qb[i, 2]) / L - 2.0 * ((qa[i, 5] - qa[i, 2]) / L)) + (qn[i, 5] - qn[i, 2]) / L
    dS[e, 0] = d0
    dS[e, 1] = d1
    dS[e, 2] = d2
    for k in range(7):
        ps[0, k] = props[e, k]

    # One call site of the (inlined) EC kernel, three uses: stage a (q_n, q_a) with the shift X = +α δS,
    # ∂/∂q_a into K[o, :6, :6]; stage b (q_a, q_b) with X = −α δS, force and ∂/∂q_b to fs[1], Ks[1];
    # with the tangent, ∂f_b/∂q_a as the ∂/∂q_b tangent of the swapped pair (q_b, q_a) into Ks[0]. The EC
    # kernel writes its force at the tangent's row and the stress at fs[0, :3].
    for stage in range(3 if tangent else 2):
        if stage == 0:
            q1, q2, f, Kt, r, x = qn, qa, fa, K, o, alpha
        elif stage == 1:
            q1, q2, f, Kt, r, x = qa, qb, fs, Ks, 1, -alpha
        else:
            q1, q2, f, Kt, r, x = qb, qa, fs, Ks, 0, -alpha
        ps[0, G0X] = g0x + x * d0
        ps[0, G0Y] = g0y + x * d1
        element_kernel(ps, 0, q1, q2, i, 0.0, 0.0, tangent, f, Kt, fs, ds, r)
        dM = EI * (x * d2)
        if stage == 0:
            fa[o, 2] += dM
            fa[o, 5] -= dM
            stress_a[e, 0] = fs[0, 0]
            stress_a[e, 1] = fs[0, 1]
            stress_a[e, 2] = fs[0, 2] - dM
        elif stage == 1:
            for k in range(6):
                fb[o, k] = fs[1, k]
            fb[o, 2] += dM
            fb[o, 5] -= dM
            stress_b[e, 0] = fs[0, 0]
            stress_b[e, 1] = fs[0, 1]
            stress_b[e, 2] = fs[0, 2] - dM
    if not tangent:
        return

    for r in range(6):
        for c in range(6):
            K[o, r, 6 + c] = 0.0
            K[o, 6 + r, c] = Ks[0, r, c]
            K[o, 6 + r, 6 + c] = Ks[1, r, c]
    if alpha == 0.0:
        return
    # α couplings through δS: L B_a, L B_b and ∂S/∂q at q_a, q_b
    rx = 0.5 * ((qn[i, 3] - qn[i, 0]) + (qa[i, 3] - qa[i, 0])) / L
    ry = 0.5 * ((qn[i, 4] - qn[i, 1]) + (qa[i, 4] - qa[i, 1])) / L
    LBa = _increment_rows(L, thn, tha, ca, sa, rx, ry)
    rx = 0.5 * ((qa[i, 3] - qa[i, 0]) + (qb[i, 3] - qb[i, 0])) / L
    ry = 0.5 * ((qa[i, 4] - qa[i, 1]) + (qb[i, 4] - qb[i, 1])) / L
    LBb = _increment_rows(L, tha, thb, cb, sb, rx, ry)
    # ∂S/∂q: Γ rows ∓R(θ_g)ᵀ/L on the translations, −½ J Rᵀ r′ on each θ; κ row ∓1/L
    invL = 1.0 / L
    dSa = (ca * invL, sa * invL, -sa * invL, ca * invL, 0.5 * RTa1, -0.5 * RTa0)
    dSb = (cb * invL, sb * invL, -sb * invL, cb * invL, 0.5 * RTb1, -0.5 * RTb0)
    _add_coupling(K, o, 0, 0, 2.0 * alpha, LBa, dSa, EA, GA, EI, L)
    _add_coupling(K, o, 0, 6, -alpha, LBa, dSb, EA, GA, EI, L)
    _add_coupling(K, o, 6, 0, -2.0 * alpha, LBb, dSa, EA, GA, EI, L)
    _add_coupling(K, o, 6, 6, alpha, LBb, dSb, EA, GA, EI, L)


@njit(cache=True, error_model="numpy")
def ed2_block_kernel(
    props, qn, qa, qb, alpha, tangent, fa, fb, K, stress_a, stress_b, dS, ps, fs, ds, Ks
):  # pragma: no cover
    """:func:`ed2_element_kernel` for every element (props [ne, 7], qn, qa, qb [ne, 6]); K may be a dummy
    [1, 12, 12] when not tangent."""
    for e in range(props.shape[0]):
        ed2_element_kernel(
            props, e, qn, qa, qb, e, alpha, tangent, fa, fb, K, stress_a, stress_b, dS, e, ps, fs, ds, Ks
        )


def ed2_element_block(props, qn, qa, qb, alpha, tangent=True):
    """The ED2 element block of all elements: (fa [ne, 6], fb [ne, 6], K [ne, 12, 12] or None, stress_a,
    stress_b [ne, 3], dS [ne, 3]) for the property table props [ne, 7]
    (:func:`~reissner.elements.linear_numba.element_properties`) and element configurations qn, qa, qb
    [ne, 6]."""
    ne = props.shape[0]
    fa, fb = np.empty((ne, 6)), np.empty((ne, 6))
    K = np.empty((ne, 12, 12)) if tangent else np.empty((1, 12, 12))
    stress_a, stress_b, dS = np.empty((ne, 3)), np.empty((ne, 3)), np.empty((ne, 3))
    as_c = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
    args = (as_c(props), as_c(qn), as_c(qa), as_c(qb), float(alpha), bool(tangent))
    ed2_block_kernel(*args, fa, fb, K, stress_a, stress_b, dS, *ed2_scratch())
    return fa, fb, (K if tangent else None), stress_a, stress_b, dS


@njit(cache=True, error_model="numpy")
def ed2_dissipation(props, dS):  # pragma: no cover
    """Σ_e L (EA δS₀² + GA δS₁² + EI δS₂²) (J, without the factor α) for props [ne, 7] and δS [ne, 3]."""
    total = 0.0
    for e in range(dS.shape[0]):
        total += props[e, L_] * (
            props[e, EA_] * dS[e, 0] ** 2 + props[e, GA_] * dS[e, 1] ** 2 + props[e, EI_] * dS[e, 2] ** 2
        )
    return total
