"""Compiled (numba) element block of the second-order energy-decaying scheme (ED2, docs/theory.md §4b).

Per element, with the configurations q_n, q_a, q_b of the step start and of the two stages, the block of
:meth:`reissner.integrators.energy_decaying2.EnergyDecaying2.residual` is

    δS = S_b − 2S_a + S_n ,
    f_a = L B_alg(q_n, q_a)ᵀ C[½(S_n + S_a) − α δS] ,   f_b = L B_alg(q_a, q_b)ᵀ C[½(S_a + S_b) + α δS] ,

(the EC force between two configurations with the stress shifted, the Γ part of the shift entering as a
shift of Γ₀, the κ part on the moment rows) and the 12×12 tangent ∂(f_a, f_b)/∂(q_a, q_b) (no inertia):

    K_aa = ∂f_a/∂q_a + 2α L B_aᵀ C ∂S/∂q(q_a) ,   K_ab = −α L B_aᵀ C ∂S/∂q(q_b) ,
    K_ba = ∂f_b/∂q_a − 2α L B_bᵀ C ∂S/∂q(q_a) ,   K_bb = ∂f_b/∂q_b + α L B_bᵀ C ∂S/∂q(q_b) ,

with B_a = B_alg(q_n, q_a), B_b = B_alg(q_a, q_b). The EC parts are the arithmetic of
:func:`reissner.elements.linear_numba.element_kernel` (α = 0, the shift as a shift of Γ₀) in
:func:`_ec_pair`, which takes the trigonometric functions from the caller; ∂f_b/∂q_a is the ∂/∂q_b tangent
of the swapped pair (q_b, q_a), the EC force with α = 0 being symmetric in its two configurations. The α
couplings are written out from the structure of B_alg (rows Γ₁, Γ₂ with ∓Z₁Rᵀ on the translations and one
shared θ entry, row κ with ∓1).

One set of trigonometric functions serves the whole block: cos, sin of θ_g at n, a, b and of the two half
increments (10 evaluations; the mid-point angles by the addition theorem, which is why the stage forces
agree with the EC kernel's to round-off, not bit for bit). Three separate EC kernel calls evaluated about
37. ``tests/test_ed2_kernel.py`` checks the agreement with the numpy code to 1e-12 and the tangent against
central differences. Measured on the 2-core development machine under a load of about 7 (best of 50, warm
cache, α = 0.05, the loop :func:`ed2_block_kernel` on preallocated outputs, P1 flying-beam configurations),
force and tangent: 10 elements 6.4 µs, 1 000 elements 0.48 ms (three EC kernel calls: 9.4 µs, 0.72 ms;
the EC kernel with tangent alone 2.8 µs, 0.16 ms); forces alone 0.26 ms at 1 000 elements (0.32 ms).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.elements.linear_numba import EA_, EI_, G0X, G0Y, GA_, L_, TH0

__all__ = ["ed2_element_kernel", "ed2_block_kernel", "ed2_element_block", "ed2_dissipation"]


@njit(cache=True, error_model="numpy", inline="always")
def _increment_rows(L, half, z1, sh, c, s, rmx, rmy):  # pragma: no cover
    """Γ rows of L·B_alg between two configurations with the half increment half = (θ_b − θ_a)/2 (z1, sh =
    its cos, sin), the mid-point angle's c, s = cos, sin θ_m and mid-point r′ = (rmx, rmy): (a00, a01, a10,
    a11, t0, t1), the translation entries ±(a_k0, a_k1) = ±Z₁ R(θ_m)ᵀ (− at node 1) and the θ entry t_k
    shared by both nodes."""
    if abs(half) < 1e-2:
        x2 = half * half
        z2 = 1.0 - x2 / 6.0 + x2 * x2 / 120.0
    else:
        z2 = sh / half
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


@njit(cache=True, error_model="numpy", inline="always")
def _ec_pair(
    L, EA, GA, EI, g0x, g0y, q1, q2, i, c1, s1, c2, s2, half, z1, sh, cm, sm, tangent, f, fo, K, ko, r0, c0
):  # pragma: no cover
    """The EC force (α = 0) between the configurations q1[i], q2[i] for the reference strains (g0x, g0y),
    given the trigonometry of the step (c1, s1, c2, s2 = cos, sin θ_g at 1 and 2; half = (θ_g2 − θ_g1)/2,
    z1, sh = cos, sin half; cm, sm = cos, sin θ_m): the arithmetic of
    :func:`reissner.elements.linear_numba.element_kernel` with its trigonometric functions passed in. Writes
    f[fo] [6] if fo ≥ 0, K[ko, r0:r0+6, c0:c0+6] = ∂f/∂q2 if tangent; returns the stress (N, Q, M)."""
    r1x = (q1[i, 3] - q1[i, 0]) / L
    r1y = (q1[i, 4] - q1[i, 1]) / L
    r2x = (q2[i, 3] - q2[i, 0]) / L
    r2y = (q2[i, 4] - q2[i, 1]) / L
    k1 = (q1[i, 5] - q1[i, 2]) / L
    k2 = (q2[i, 5] - q2[i, 2]) / L
    RT10 = c1 * r1x + s1 * r1y
    RT11 = -s1 * r1x + c1 * r1y
    RT20 = c2 * r2x + s2 * r2y
    RT21 = -s2 * r2x + c2 * r2y
    N0 = EA * (0.5 * (RT20 - g0x) + 0.5 * (RT10 - g0x))
    N1 = GA * (0.5 * (RT21 - g0y) + 0.5 * (RT11 - g0y))
    M = EI * (0.5 * k2 + 0.5 * k1)
    rmx = 0.5 * (r1x + r2x)
    rmy = 0.5 * (r1y + r2y)
    if abs(half) < 1e-2:
        x2 = half * half
        z2 = 1.0 - x2 / 6.0 + x2 * x2 / 120.0
        dz2 = half * (-1.0 / 3.0 + x2 / 30.0 - x2 * x2 / 840.0)
    else:
        z2 = sh / half
        dz2 = (half * z1 - sh) / (half * half)
    F0 = cm * N0 - sm * N1
    F1 = sm * N0 + cm * N1
    Jr0 = -rmy
    Jr1 = rmx
    h = F0 * Jr0 + F1 * Jr1
    if fo >= 0:
        shm = -0.5 * L * z2 * h
        f[fo, 0] = -z1 * F0
        f[fo, 1] = -z1 * F1
        f[fo, 3] = z1 * F0
        f[fo, 4] = z1 * F1
        f[fo, 2] = shm - M
        f[fo, 5] = shm + M
    if not tangent:
        return N0, N1, M
    invL = 1.0 / L
    RmJN0 = -cm * N1 - sm * N0
    RmJN1 = -sm * N1 + cm * N0
    dz1c = -0.5 * sh
    dz2c = 0.5 * dz2

    def column(dR0, dR1, gk):
        """(∂f_x1, ∂f_y1, ∂f_θ-shear) along a dof of q2 with ∂r′ = (dR0, dR1) and ∂θ_g = gk."""
        dN0 = EA * (0.5 * (c2 * dR0 + s2 * dR1 + RT21 * gk))
        dN1 = GA * (0.5 * (-s2 * dR0 + c2 * dR1 - RT20 * gk))
        dF0 = 0.5 * RmJN0 * gk + cm * dN0 - sm * dN1
        dF1 = 0.5 * RmJN1 * gk + sm * dN0 + cm * dN1
        dh = Jr0 * dF0 + Jr1 * dF1 + 0.5 * (F1 * dR0 - F0 * dR1)
        Kr0 = -(F0 * dz1c * gk + z1 * dF0)
        Kr1 = -(F1 * dz1c * gk + z1 * dF1)
        dsh = -0.5 * L * (h * dz2c * gk + z2 * dh)
        return Kr0, Kr1, dsh

    for k, sgn in ((0, 1.0), (3, -1.0)):
        a0, a1, a2 = column(-sgn * invL, 0.0, 0.0)
        c = c0 + k
        K[ko, r0, c], K[ko, r0 + 1, c], K[ko, r0 + 3, c], K[ko, r0 + 4, c] = a0, a1, -a0, -a1
        K[ko, r0 + 2, c], K[ko, r0 + 5, c] = a2, a2
    for k, sgn in ((1, 1.0), (4, -1.0)):
        a0, a1, a2 = column(0.0, -sgn * invL, 0.0)
        c = c0 + k
        K[ko, r0, c], K[ko, r0 + 1, c], K[ko, r0 + 3, c], K[ko, r0 + 4, c] = a0, a1, -a0, -a1
        K[ko, r0 + 2, c], K[ko, r0 + 5, c] = a2, a2
    b0, b1, b2 = column(0.0, 0.0, 0.5)
    bm = (EI * 0.5) * invL
    for k, sgn in ((2, 1.0), (5, -1.0)):
        c = c0 + k
        K[ko, r0, c], K[ko, r0 + 1, c], K[ko, r0 + 3, c], K[ko, r0 + 4, c] = b0, b1, -b0, -b1
        K[ko, r0 + 2, c] = b2 + sgn * bm
        K[ko, r0 + 5, c] = b2 - sgn * bm
    return N0, N1, M


@njit(cache=True, error_model="numpy")
def ed2_element_kernel(
    props, e, qn, qa, qb, i, alpha, tangent, fa, fb, K, stress_a, stress_b, dS, o
):  # pragma: no cover
    """ED2 block of element ``e`` (row of props [ne, 7]) for the configurations qn[i], qa[i], qb[i] (rows
    of [m, 6] arrays) and the stress parameter ``alpha``. Writes fa[o] [6], fb[o] [6] (the two stage
    forces), K[o] [12, 12] (if tangent; rows (f_a, f_b), columns (q_a, q_b); no inertia), stress_a[e],
    stress_b[e] (the shifted stage resultants C[½(S_n + S_a) − α δS], C[½(S_a + S_b) + α δS]) and dS[e]
    (δS = S_b − 2S_a + S_n). Definitions in the module docstring. The three EC evaluations share one set
    of trigonometric functions (cos, sin of θ_g at n, a, b and of the two half increments; the mid-point
    angles by the addition theorem). Not inlined into callers: that tripled the compile time (about 8 s →
    20 s) for no measurable gain."""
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
    # the half increments of the two stages and the mid-point angles θ_m = θ₂ − half
    ha = 0.5 * (tha - thn)
    za, sha = np.cos(ha), np.sin(ha)
    cma, sma = ca * za + sa * sha, sa * za - ca * sha
    hb = 0.5 * (thb - tha)
    zb, shb = np.cos(hb), np.sin(hb)
    cmb, smb = cb * zb + sb * shb, sb * zb - cb * shb

    # stage a (q_n, q_a) with the shift +α δS, ∂/∂q_a into K[o, :6, :6]; stage b (q_a, q_b) with −α δS,
    # ∂/∂q_b into K[o, 6:, 6:]; ∂f_b/∂q_a as the ∂/∂q_b tangent of the swapped pair (q_b, q_a) (the EC
    # force with α = 0 is symmetric in its two configurations) into K[o, 6:, :6]
    x = alpha
    N0, N1, M = _ec_pair(
        L, EA, GA, EI, g0x + x * d0, g0y + x * d1, qn, qa, i, cn, sn, ca, sa, ha, za, sha, cma, sma,
        tangent, fa, o, K, o, 0, 0,
    )  # fmt: skip
    dM = EI * (x * d2)
    fa[o, 2] += dM
    fa[o, 5] -= dM
    stress_a[e, 0] = N0
    stress_a[e, 1] = N1
    stress_a[e, 2] = M - dM
    x = -alpha
    gx, gy = g0x + x * d0, g0y + x * d1
    N0, N1, M = _ec_pair(
        L, EA, GA, EI, gx, gy, qa, qb, i, ca, sa, cb, sb, hb, zb, shb, cmb, smb, tangent, fb, o, K, o, 6, 6
    )
    dM = EI * (x * d2)
    fb[o, 2] += dM
    fb[o, 5] -= dM
    stress_b[e, 0] = N0
    stress_b[e, 1] = N1
    stress_b[e, 2] = M - dM
    if not tangent:
        return
    _ec_pair(
        L, EA, GA, EI, gx, gy, qb, qa, i, cb, sb, ca, sa, -hb, zb, -shb, cmb, smb, tangent, fb, -1, K, o, 6, 0
    )
    for r in range(6):
        for c in range(6):
            K[o, r, 6 + c] = 0.0
    if alpha == 0.0:
        return
    # α couplings through δS: L B_a, L B_b and ∂S/∂q at q_a, q_b
    rx = 0.5 * ((qn[i, 3] - qn[i, 0]) + (qa[i, 3] - qa[i, 0])) / L
    ry = 0.5 * ((qn[i, 4] - qn[i, 1]) + (qa[i, 4] - qa[i, 1])) / L
    LBa = _increment_rows(L, ha, za, sha, cma, sma, rx, ry)
    rx = 0.5 * ((qa[i, 3] - qa[i, 0]) + (qb[i, 3] - qb[i, 0])) / L
    ry = 0.5 * ((qa[i, 4] - qa[i, 1]) + (qb[i, 4] - qb[i, 1])) / L
    LBb = _increment_rows(L, hb, zb, shb, cmb, smb, rx, ry)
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
    props, qn, qa, qb, alpha, tangent, fa, fb, K, stress_a, stress_b, dS
):  # pragma: no cover
    """:func:`ed2_element_kernel` for every element (props [ne, 7], qn, qa, qb [ne, 6]); K may be a dummy
    [1, 12, 12] when not tangent."""
    for e in range(props.shape[0]):
        ed2_element_kernel(props, e, qn, qa, qb, e, alpha, tangent, fa, fb, K, stress_a, stress_b, dS, e)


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
    ed2_block_kernel(*args, fa, fb, K, stress_a, stress_b, dS)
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
