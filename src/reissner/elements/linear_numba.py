"""The algorithmic force and tangent of :mod:`reissner.elements.linear`, compiled (numba).

Same mathematics, one loop over elements with scalar arithmetic, writing into preallocated outputs. The
numpy transcription ``tests/oracle/linear.py`` is the tests' reference (``tests/test_element_kernel.py``).
Measured on the 2-core development machine (force and tangent, random configurations, warm cache):
10 elements 1.8 µs (numpy 185 µs), 1 000 elements 95 µs (numpy 0.94 ms), 10 000 elements 1.1 ms
(numpy 9.1 ms): about 100 ns per element, and no per-call Python overhead worth the name.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "element_properties",
    "element_kernel",
    "element_kernel_u",
    "compensated_properties",
    "algorithmic_force_kernel",
    "algorithmic_force_compiled",
]

# Columns of the per-element property table, and the further columns of the compensated kernel's.
L_, TH0, G0X, G0Y, EA_, GA_, EI_ = range(7)
R0X, R0Y, C0, S0, THR, K0 = range(7, 13)


def compensated_properties(props: np.ndarray, dofs: np.ndarray, q0: np.ndarray) -> np.ndarray:
    """[ne, 13] table of :func:`element_kernel_u`: the columns of ``props`` [ne, 7]
    (:func:`element_properties`), then the reference configuration's r₀′ (2), cos θ_r, sin θ_r, θ_r (rad)
    and κ₀ (1/m), computed from q0 [nd] (dofs [ne, 6]) with the arithmetic of :func:`element_kernel`."""
    L, th0 = props[:, L_], props[:, TH0]
    x = q0[dofs]
    th_r = th0 + 0.5 * (x[:, 2] + x[:, 5])
    cols = [(x[:, 3] - x[:, 0]) / L, (x[:, 4] - x[:, 1]) / L, np.cos(th_r), np.sin(th_r), th_r]
    cols.append((x[:, 5] - x[:, 2]) / L)
    return np.ascontiguousarray(np.column_stack([props, *cols]))


def element_properties(data) -> np.ndarray:
    """[ne, 7] table (L, θ₀,g, Γ₀x, Γ₀y, EA, GA, EI) of an :class:`~reissner.elements.ElementData`."""
    return np.ascontiguousarray(
        np.column_stack(
            [data.length, data.theta0, data.gamma0[:, 0], data.gamma0[:, 1], data.EA, data.GA, data.EI]
        )
    )


@njit(cache=True, fastmath=False, inline="always")
def element_kernel(props, e, qa, qb, i, alpha, s, tangent, f, K, stress, dstrain, o):  # pragma: no cover
    """Element ``e`` (row of props [ne, 7]) between configurations qa[i], qb[i] (rows of [m, 6] arrays);
    writes f[o] [6], K[o] [6, 6] (if tangent), stress[e] (N_alg, Q_alg, M_alg) and dstrain[e]
    (ΔΓ₁, ΔΓ₂, Δκ). Scalar arithmetic only (no views, no scratch arrays): with them the loop ran 2.5× slower.
    Definitions in the module docstring of :mod:`reissner.elements.linear`."""
    L = props[e, L_]
    th0 = props[e, TH0]
    rax = (qa[i, 3] - qa[i, 0]) / L
    ray = (qa[i, 4] - qa[i, 1]) / L
    rbx = (qb[i, 3] - qb[i, 0]) / L
    rby = (qb[i, 4] - qb[i, 1]) / L
    tha = th0 + 0.5 * (qa[i, 2] + qa[i, 5])
    thb = th0 + 0.5 * (qb[i, 2] + qb[i, 5])
    ka = (qa[i, 5] - qa[i, 2]) / L
    kb = (qb[i, 5] - qb[i, 2]) / L
    ca, sa = np.cos(tha), np.sin(tha)
    cb, sb = np.cos(thb), np.sin(thb)
    ga0 = (ca * rax + sa * ray) - props[e, G0X]
    ga1 = (-sa * rax + ca * ray) - props[e, G0Y]
    gb0 = (cb * rbx + sb * rby) - props[e, G0X]
    gb1 = (-sb * rbx + cb * rby) - props[e, G0Y]
    _element_core(
        props, e, rax, ray, rbx, rby, ca, sa, cb, sb, 0.5 * (tha + thb), 0.5 * (thb - tha), ka, kb,
        ga0, ga1, gb0, gb1, alpha, s, tangent, f, K, stress, dstrain, o,
    )  # fmt: skip


@njit(cache=True, fastmath=False, inline="always")
def element_kernel_u(props, e, ua, du, i, alpha, s, tangent, f, K, stress, dstrain, o):  # pragma: no cover
    """:func:`element_kernel` on displacements: the configurations q0 + ua[i] and q0 + ua[i] + du[i] (rows
    of [m, 6] arrays of displacements from the reference q0 and of the step's increments), props [ne, 12]
    the table of :func:`compensated_properties`. The strains are formed from the displacements,
    ``Γ = (R(θ) − R(θ_r))ᵀ r₀′ + R(θ)ᵀ u′`` with ``R(θ) − R(θ_r)`` from sin φ and ``cos φ − 1 = −2 sin²(φ/2)``
    (φ = θ − θ_r), so that they keep their relative precision however small they are (the absolute form
    rounds them to ε); exactly zero in the reference configuration. Same outputs as
    :func:`element_kernel`."""
    L = props[e, L_]
    r0x, r0y, c0, s0, th_r, k0 = (
        props[e, R0X], props[e, R0Y], props[e, C0], props[e, S0], props[e, THR], props[e, K0]
    )  # fmt: skip
    uax = (ua[i, 3] - ua[i, 0]) / L
    uay = (ua[i, 4] - ua[i, 1]) / L
    dux = (du[i, 3] - du[i, 0]) / L
    duy = (du[i, 4] - du[i, 1]) / L
    ubx = uax + dux
    uby = uay + duy
    pa = 0.5 * (ua[i, 2] + ua[i, 5])
    dp = 0.5 * (du[i, 2] + du[i, 5])
    pb = pa + dp
    ka = k0 + (ua[i, 5] - ua[i, 2]) / L
    kb = k0 + ((ua[i, 5] + du[i, 5]) - (ua[i, 2] + du[i, 2])) / L
    spa, ha = np.sin(pa), np.sin(0.5 * pa)
    spb, hb = np.sin(pb), np.sin(0.5 * pb)
    cma, cmb = -2.0 * ha * ha, -2.0 * hb * hb  # cos φ − 1
    dca, dsa = c0 * cma - s0 * spa, s0 * cma + c0 * spa  # cos θ − cos θ_r, sin θ − sin θ_r
    dcb, dsb = c0 * cmb - s0 * spb, s0 * cmb + c0 * spb
    ca, sa, cb, sb = c0 + dca, s0 + dsa, c0 + dcb, s0 + dsb
    ga0 = (dca * r0x + dsa * r0y) + (ca * uax + sa * uay)
    ga1 = (-dsa * r0x + dca * r0y) + (-sa * uax + ca * uay)
    gb0 = (dcb * r0x + dsb * r0y) + (cb * ubx + sb * uby)
    gb1 = (-dsb * r0x + dcb * r0y) + (-sb * ubx + cb * uby)
    _element_core(
        props, e, r0x + uax, r0y + uay, r0x + ubx, r0y + uby, ca, sa, cb, sb, th_r + 0.5 * (pa + pb),
        0.5 * dp, ka, kb, ga0, ga1, gb0, gb1, alpha, s, tangent, f, K, stress, dstrain, o,
    )  # fmt: skip


@njit(cache=True, fastmath=False, inline="always")
def _element_core(
    props, e, rax, ray, rbx, rby, ca, sa, cb, sb, thm, half, ka, kb, ga0, ga1, gb0, gb1, alpha, s, tangent,
    f, K, stress, dstrain, o,
):  # fmt: skip  # pragma: no cover
    """The force, resultants and tangent of element e from its configurations' r′ (rax … rby), cos and sin
    of θ_a, θ_b, θ_m = ½(θ_a + θ_b), half = ½(θ_b − θ_a), curvatures and strains (Γ − Γ₀ at a and b)."""
    wb = 0.5 + alpha
    wa = 0.5 - alpha
    wm = 0.5 * (1.0 + s)
    wd = 1.0 - s
    L = props[e, L_]
    EA = props[e, EA_]
    GA = props[e, GA_]
    EI = props[e, EI_]
    RTa0 = ca * rax + sa * ray
    RTa1 = -sa * rax + ca * ray
    RTb0 = cb * rbx + sb * rby
    RTb1 = -sb * rbx + cb * rby
    N0 = EA * (wb * gb0 + wa * ga0)
    N1 = GA * (wb * gb1 + wa * ga1)
    M = EI * (wb * kb + wa * ka)
    rmx = 0.5 * (rax + rbx)
    rmy = 0.5 * (ray + rby)
    z1 = np.cos(half)
    if abs(half) < 1e-2:
        x2 = half * half
        z2 = 1.0 - x2 / 6.0 + x2 * x2 / 120.0
        dz2 = half * (-1.0 / 3.0 + x2 / 30.0 - x2 * x2 / 840.0)
    else:
        z2 = np.sin(half) / half
        dz2 = (half * np.cos(half) - np.sin(half)) / (half * half)
    cm, sm = np.cos(thm), np.sin(thm)
    F0 = cm * N0 - sm * N1
    F1 = sm * N0 + cm * N1
    Jr0 = -rmy
    Jr1 = rmx
    h = F0 * Jr0 + F1 * Jr1
    f[o, 0] = -z1 * F0
    f[o, 1] = -z1 * F1
    f[o, 3] = z1 * F0
    f[o, 4] = z1 * F1
    shm = -0.5 * L * z2 * h
    f[o, 2] = shm - M
    f[o, 5] = shm + M
    stress[e, 0] = N0
    stress[e, 1] = N1
    stress[e, 2] = M
    dstrain[e, 0] = gb0 - ga0
    dstrain[e, 1] = gb1 - ga1
    dstrain[e, 2] = kb - ka
    if not tangent:
        return
    invL = 1.0 / L
    RmJN0 = -cm * N1 - sm * N0  # R_m J N
    RmJN1 = -sm * N1 + cm * N0
    dMw = EI * (wb + s * wa)
    dz1c = -0.5 * np.sin(half) * wd
    dz2c = 0.5 * dz2 * wd

    def column(dR0, dR1, gk):
        """(∂f_x1, ∂f_y1, ∂f_θ-shear) along a dof with ∂r′ = (dR0, dR1) and ∂θ_g = gk."""
        dgb0 = cb * dR0 + sb * dR1 + RTb1 * gk  # ∂Γ = Rᵀ ∂r′ − J Rᵀ r′ ∂θ_g at b (and a, for s ≠ 0)
        dgb1 = -sb * dR0 + cb * dR1 - RTb0 * gk
        dga0 = ca * dR0 + sa * dR1 + RTa1 * gk
        dga1 = -sa * dR0 + ca * dR1 - RTa0 * gk
        dN0 = EA * (wb * dgb0 + s * wa * dga0)
        dN1 = GA * (wb * dgb1 + s * wa * dga1)
        dF0 = wm * RmJN0 * gk + cm * dN0 - sm * dN1
        dF1 = wm * RmJN1 * gk + sm * dN0 + cm * dN1
        dh = Jr0 * dF0 + Jr1 * dF1 + wm * (F1 * dR0 - F0 * dR1)
        Kr0 = -(F0 * dz1c * gk + z1 * dF0)
        Kr1 = -(F1 * dz1c * gk + z1 * dF1)
        dsh = -0.5 * L * (h * dz2c * gk + z2 * dh)
        return Kr0, Kr1, dsh

    # Columns 3, 4 are exactly minus columns 0, 1 (∂r′ flips sign); columns 2 and 5 share ∂θ_g = ½ and
    # differ only in ∂κ = ∓1/L. Unrolled so: the loop over k with branches ran 30 % slower.
    for k, sgn in ((0, 1.0), (3, -1.0)):
        a0, a1, a2 = column(-sgn * invL, 0.0, 0.0)
        K[o, 0, k], K[o, 1, k], K[o, 3, k], K[o, 4, k], K[o, 2, k], K[o, 5, k] = a0, a1, -a0, -a1, a2, a2
    for k, sgn in ((1, 1.0), (4, -1.0)):
        a0, a1, a2 = column(0.0, -sgn * invL, 0.0)
        K[o, 0, k], K[o, 1, k], K[o, 3, k], K[o, 4, k], K[o, 2, k], K[o, 5, k] = a0, a1, -a0, -a1, a2, a2
    b0, b1, b2 = column(0.0, 0.0, 0.5)
    bm = dMw * invL
    for k, sgn in ((2, 1.0), (5, -1.0)):
        K[o, 0, k], K[o, 1, k], K[o, 3, k], K[o, 4, k] = b0, b1, -b0, -b1
        K[o, 2, k] = b2 + sgn * bm
        K[o, 5, k] = b2 - sgn * bm


@njit(cache=True, fastmath=False)
def algorithmic_force_kernel(props, qa, qb, alpha, s, tangent, f, K, stress, dstrain):  # pragma: no cover
    """Fill f [ne, 6], K [ne, 6, 6] (if tangent), stress [ne, 3] and dstrain [ne, 3] with
    :func:`element_kernel` for every element (props [ne, 7], qa, qb [ne, 6])."""
    for e in range(qa.shape[0]):
        element_kernel(props, e, qa, qb, e, alpha, s, tangent, f, K, stress, dstrain, e)


def algorithmic_force_compiled(props, qa, qb, alpha=0.0, s=0.0, tangent=True):
    """The algorithmic force of all elements (``qa``, ``qb`` [ne, 6]) on the property table
    ``props`` [ne, 7] of :func:`element_properties`; returns an ``AlgorithmicForce``."""
    from reissner.elements.linear import AlgorithmicForce

    ne = qa.shape[0]
    f = np.empty((ne, 6))
    K = np.empty((ne, 6, 6)) if tangent else np.empty((1, 6, 6))
    stress = np.empty((ne, 3))
    dstrain = np.empty((ne, 3))
    qa = np.ascontiguousarray(qa, dtype=float)
    qb = np.ascontiguousarray(qb, dtype=float)
    algorithmic_force_kernel(props, qa, qb, float(alpha), float(s), bool(tangent), f, K, stress, dstrain)
    return AlgorithmicForce(f, K if tangent else None, stress, dstrain)
