"""Energy–momentum (EM) element kernel of docs/theory.md §3b: exact discrete gradient of the linear element's
strain energy under Cayley nodal rotation updates.

Element unknowns ``x_e = (Δr₁, w₁, Δr₂, w₂)`` [ne, 6] with ``w_i = 2 tan(Δθ_i/2)``, element configurations
``q_e`` [ne, 6] at step n (dof order ``x1, y1, θ1, x2, y2, θ2``); all arrays have the element axis first.

The element's strains are written through rotation invariants. With nodal directors
``t_i = (cos ψ_i, sin ψ_i)``, ``d = r₂ − r₁``, ``φ = ψ₂ − ψ₁``, ``s = 1/(2 cos(φ/2))``,
``N_a = d·(t₁ + t₂)`` and ``N_b = d·J(t₁ + t₂)``: ``s N_a = d·t(ψ̄)`` and ``s N_b = d·J t(ψ̄)`` (because
``t₁ + t₂ = 2 cos(φ/2) t(ψ̄)``).
The directors are offset per element and step so that both start the step at the Gauss-point orientation,
``ψ_iⁿ = θ_gⁿ = θ₀,e + (θ₁ⁿ + θ₂ⁿ)/2``, and turn by the nodal increments, ``ψ_iⁿ⁺¹ = θ_gⁿ + Δθ_i``. Then
``ψ̄ = θ_g`` at both states and

    Γ₁ = s N_a / L − Γ₀,₁ ,   Γ₂ = s N_b / L − Γ₀,₂ ,   κ = (θ₂ − θ₁)/L

are exactly the element's strains, for curved references and rigid corners too (only θ_g and θ₂ − θ₁ enter).
The choice ψ_i = θ_i is the same construction with a fixed offset; the per-step offset moves the
invariants' only singularity from a kink ``|θ₂ − θ₁| = π`` in one element (reached by a soft beam rolled
up by a large moment) to a relative rotation *increment* ``|Δθ₂ − Δθ₁| = π`` within one step
(docs/theory.md §3b).

The rows ``Da, Db, Dφ`` (docs/theory.md §3b) satisfy ``Da·x_e = Δa``, ``Db·x_e = Δb``, ``Dφ·x_e = Δφ``
exactly, so ``f_e·x_e = V_{n+1} − V_n``, and they annihilate translations and the mid-point rigid rotation
``(0, 1, J d_m, 1)``, so linear and angular momentum are exact. The tangent ``∂f_e/∂x_e`` is analytic; it is
checked against complex-step differentiation in ``tests/test_energy_momentum.py`` (the kernel accepts complex
input for that purpose). Measured cost of force + tangent on the 2-core development machine
(``tests/test_energy_momentum.py::test_kernel_cost``, slow): 10 elements 0.74 ms, 1 000 elements 6.5 ms —
about 2× the numpy EC kernel :func:`reissner.elements.linear.algorithmic_force` and 15–100× the compiled EC
kernel. A numba port would remove most of the gap; per step EM costs about 4× an EC step at 10 elements.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reissner.elements.linear import ElementData

__all__ = ["EMForce", "em_force", "cayley_angle"]

_SMALL = 1e-2  # below this |argument| the series of sinc and atan(u)/u are used


def cayley_angle(w: np.ndarray) -> np.ndarray:
    """Rotation increment Δθ = 2 arctan(w/2) (rad) of Cayley parameters w (same shape)."""
    return 2.0 * np.arctan(0.5 * w)


def _sinc(x):
    """sin(x)/x and its derivative (series below |x| < 1e-2; complex-step safe)."""
    small = np.abs(np.real(x)) < _SMALL
    xs = np.where(small, 1.0, x)
    x2 = x * x
    val = np.where(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, np.sin(xs) / xs)
    der = np.where(
        small, x * (-1.0 / 3.0 + x2 / 30.0 - x2 * x2 / 840.0), (xs * np.cos(xs) - np.sin(xs)) / (xs * xs)
    )
    return val, der


def _atanc(u):
    """arctan(u)/u and its derivative (series below |u| < 1e-2; complex-step safe)."""
    small = np.abs(np.real(u)) < _SMALL
    us = np.where(small, 1.0, u)
    u2 = u * u
    val = np.where(small, 1.0 - u2 / 3.0 + u2 * u2 / 5.0 - u2**3 / 7.0, np.arctan(us) / us)
    der = np.where(
        small,
        u * (-2.0 / 3.0 + 4.0 * u2 / 5.0 - 6.0 * u2 * u2 / 7.0),
        (us / (1.0 + us * us) - np.arctan(us)) / (us * us),
    )
    return val, der


def _divided_rotation(w1, w2, dth1, dth2):
    """g = (Δθ₂ − Δθ₁)/(w₂ − w₁) [ne] and its derivatives ∂g/∂w₁, ∂g/∂w₂, without cancellation.

    ``g = atanc(u)/c`` with ``c = 1 + w₁w₂/4``, ``u = (w₂ − w₁)/(2c)`` while c > ½; otherwise
    (|w₂ − w₁| > 2√2, no cancellation) the plain quotient."""
    c = 1.0 + 0.25 * w1 * w2
    near = np.real(c) > 0.5
    cs = np.where(near, c, 1.0)
    u = (w2 - w1) / (2.0 * cs)
    at, dat = _atanc(u)
    g_near = at / cs
    dg1_near = -dat * (1.0 + 0.25 * w2 * w2) / (2.0 * cs**3) - at * w2 / (4.0 * cs * cs)
    dg2_near = dat * (1.0 + 0.25 * w1 * w1) / (2.0 * cs**3) - at * w1 / (4.0 * cs * cs)
    dw = np.where(near, 1.0, w2 - w1)
    g_far = (dth2 - dth1) / dw
    e1 = 1.0 / (1.0 + 0.25 * w1 * w1)
    e2 = 1.0 / (1.0 + 0.25 * w2 * w2)
    g = np.where(near, g_near, g_far)
    dg1 = np.where(near, dg1_near, (g_far - e1) / dw)
    dg2 = np.where(near, dg2_near, (e2 - g_far) / dw)
    return g, dg1, dg2


def _divided_secant(phin, phi1):
    """s[φ] = (s(φ¹) − s(φⁿ))/(φ¹ − φⁿ) with s(φ) = 1/(2 cos(φ/2)), and ∂s[φ]/∂φ¹, without cancellation."""
    cn, c1 = np.cos(0.5 * phin), np.cos(0.5 * phi1)
    P = 0.25 * (phin + phi1)
    D = 0.25 * (phi1 - phin)
    sc, dsc = _sinc(D)
    den = 4.0 * cn * c1
    val = np.sin(P) * sc / den
    der = 0.25 * (np.cos(P) * sc + np.sin(P) * dsc) / den + val * 0.5 * np.tan(0.5 * phi1)
    return val, der


def _J(v):
    """J v for v [..., 2, ...] on axis 1 (a quarter turn)."""
    out = np.empty_like(v)
    out[:, 0] = -v[:, 1]
    out[:, 1] = v[:, 0]
    return out


@dataclass(frozen=True)
class EMForce:
    """Output of :func:`em_force`.

    force [ne, 6] (N, N m; the moment rows are conjugate to w); tangent [ne, 6, 6] ∂force/∂x_e or None;
    stress [ne, 3] the algorithmic resultants (N̄, Q̄, M̄) = (EA Γ̄₁, GA Γ̄₂, EI κ̄) (N, N, N m);
    dstrain [ne, 3] the strain increments (ΔΓ₁, ΔΓ₂, Δκ); phi_new [ne] the relative rotation increment
    Δθ₂ − Δθ₁ of the step (rad), the argument of the invariants' only singularity (±π).
    """

    force: np.ndarray
    tangent: np.ndarray | None
    stress: np.ndarray
    dstrain: np.ndarray
    phi_new: np.ndarray


def em_force(data: ElementData, qe: np.ndarray, xe: np.ndarray, tangent: bool = True) -> EMForce:
    """EM algorithmic element force for the step from configurations qe [ne, 6] with unknowns
    xe = (Δr₁, w₁, Δr₂, w₂) [ne, 6] (m, 1) and, if ``tangent``, its exact derivative ∂f/∂x_e [ne, 6, 6].

    ``xe`` may be complex (complex-step differentiation); ``qe`` must be real.
    """
    L = data.length
    ne = L.shape[0]
    dtype = np.result_type(xe, float)
    # ---- states n and n+1
    dn = qe[:, 3:5] - qe[:, 0:2]
    d1 = dn + xe[:, 3:5] - xe[:, 0:2]
    w1, w2 = xe[:, 2], xe[:, 5]
    dth1, dth2 = cayley_angle(w1), cayley_angle(w2)
    # both directors start the step at the Gauss-point orientation θ_g (offsets ±φⁿ/2): the invariants'
    # singularity is then at a relative rotation *increment* of ±π, not at a kink of ±π
    phi_ref = qe[:, 5] - qe[:, 2]
    psin = data.theta0 + 0.5 * (qe[:, 2] + qe[:, 5])
    t1n = np.stack([np.cos(psin), np.sin(psin)], axis=1)
    t2n = t1n
    psi11, psi21 = psin + dth1, psin + dth2
    t11 = np.stack([np.cos(psi11), np.sin(psi11)], axis=1)
    t21 = np.stack([np.cos(psi21), np.sin(psi21)], axis=1)
    phin = np.zeros_like(phi_ref)
    phi1 = dth2 - dth1
    sn = 0.5 / np.cos(0.5 * phin)
    s1 = 0.5 / np.cos(0.5 * phi1)
    Tn, T1 = t1n + t2n, t11 + t21
    dot = lambda a, b: np.einsum("ei,ei->e", a, b)  # noqa: E731
    Nan, Na1 = dot(dn, Tn), dot(d1, T1)
    Nbn, Nb1 = dot(dn, _J(Tn)), dot(d1, _J(T1))
    gam_n = np.stack([sn * Nan / L, sn * Nbn / L], axis=1) - data.gamma0
    gam_1 = np.stack([s1 * Na1 / L, s1 * Nb1 / L], axis=1) - data.gamma0
    kap_n, kap_1 = phi_ref / L, (phi_ref + phi1) / L
    # ---- mid-step quantities and exact divided differences
    sb = 0.5 * (sn + s1)
    Nab, Nbb = 0.5 * (Nan + Na1), 0.5 * (Nbn + Nb1)
    dm = 0.5 * (dn + d1)
    t1m, t2m = 0.5 * (t1n + t11), 0.5 * (t2n + t21)
    Tm = t1m + t2m
    sphi, dsphi = _divided_secant(phin, phi1)
    g, dg1, dg2 = _divided_rotation(w1, w2, dth1, dth2)
    sig = sphi * g
    Jt1m, Jt2m = _J(t1m), _J(t2m)
    A = sb[:, None] * Tm
    B = _J(A)
    A1 = sb * dot(dm, Jt1m) - Nab * sig
    A2 = sb * dot(dm, Jt2m) + Nab * sig
    B1 = -sb * dot(dm, t1m) - Nbb * sig
    B2 = -sb * dot(dm, t2m) + Nbb * sig
    Da = np.zeros((ne, 6), dtype=dtype)
    Db = np.zeros((ne, 6), dtype=dtype)
    Dp = np.zeros((ne, 6), dtype=dtype)
    Da[:, 0:2], Da[:, 2], Da[:, 3:5], Da[:, 5] = -A, A1, A, A2
    Db[:, 0:2], Db[:, 2], Db[:, 3:5], Db[:, 5] = -B, B1, B, B2
    Dp[:, 2], Dp[:, 5] = -g, g
    gbar = 0.5 * (gam_n + gam_1)
    Nbar = data.EA * gbar[:, 0]
    Qbar = data.GA * gbar[:, 1]
    Mbar = data.EI * 0.5 * (kap_n + kap_1)
    f = Nbar[:, None] * Da + Qbar[:, None] * Db + Mbar[:, None] * Dp
    stress = np.stack([Nbar, Qbar, Mbar], axis=1)
    dstrain = np.concatenate([gam_1 - gam_n, (kap_1 - kap_n)[:, None]], axis=1)
    if not tangent:
        return EMForce(f, None, stress, dstrain, phi1)

    # ---- derivatives with respect to x_e: scalars [ne, 6], 2-vectors [ne, 2, 6]
    e1 = 1.0 / (1.0 + 0.25 * w1 * w1)
    e2 = 1.0 / (1.0 + 0.25 * w2 * w2)
    dd1 = np.zeros((ne, 2, 6), dtype=dtype)  # ∂d¹
    dd1[:, 0, 0] = dd1[:, 1, 1] = -1.0
    dd1[:, 0, 3] = dd1[:, 1, 4] = 1.0
    dt11 = np.zeros((ne, 2, 6), dtype=dtype)  # ∂t₁¹
    dt11[:, :, 2] = _J(t11) * e1[:, None]
    dt21 = np.zeros((ne, 2, 6), dtype=dtype)
    dt21[:, :, 5] = _J(t21) * e2[:, None]
    dT1 = dt11 + dt21
    dphi1 = np.zeros((ne, 6), dtype=dtype)
    dphi1[:, 2], dphi1[:, 5] = -e1, e2
    ds1 = (s1 * 0.5 * np.tan(0.5 * phi1))[:, None] * dphi1
    vdot = lambda a, dv: np.einsum("ei,eik->ek", a, dv)  # noqa: E731
    dNa1 = vdot(T1, dd1) + vdot(d1, dT1)
    dNb1 = vdot(_J(T1), dd1) + vdot(d1, _J(dT1))
    dsb, dNab, dNbb = 0.5 * ds1, 0.5 * dNa1, 0.5 * dNb1
    ddm, dt1m, dt2m = 0.5 * dd1, 0.5 * dt11, 0.5 * dt21
    dg = np.zeros((ne, 6), dtype=dtype)
    dg[:, 2], dg[:, 5] = dg1, dg2
    dsig = (dsphi * g)[:, None] * dphi1 + sphi[:, None] * dg
    dA = Tm[:, :, None] * dsb[:, None, :] + sb[:, None, None] * (dt1m + dt2m)
    dB = _J(dA)
    dm_J = -_J(dm)  # d_m·J v = (Jᵀ d_m)·v = −(J d_m)·v

    def drow_rot(t_m, dt_m, along_J, sign_N, Nbar_, dNbar_):
        # ∂[ s̄ d_m·(J t_m or −t_m) ± N̄ σ ]
        if along_J:
            base, dbase = dot(dm, _J(t_m)), vdot(_J(t_m), ddm) + vdot(dm_J, dt_m)
        else:
            base, dbase = -dot(dm, t_m), -(vdot(t_m, ddm) + vdot(dm, dt_m))
        return (
            dsb * base[:, None]
            + sb[:, None] * dbase
            + sign_N * (dNbar_ * sig[:, None] + Nbar_[:, None] * dsig)
        )

    dDa = np.zeros((ne, 6, 6), dtype=dtype)
    dDb = np.zeros((ne, 6, 6), dtype=dtype)
    dDa[:, 0:2], dDa[:, 3:5] = -dA, dA
    dDa[:, 2] = drow_rot(t1m, dt1m, True, -1.0, Nab, dNab)
    dDa[:, 5] = drow_rot(t2m, dt2m, True, 1.0, Nab, dNab)
    dDb[:, 0:2], dDb[:, 3:5] = -dB, dB
    dDb[:, 2] = drow_rot(t1m, dt1m, False, -1.0, Nbb, dNbb)
    dDb[:, 5] = drow_rot(t2m, dt2m, False, 1.0, Nbb, dNbb)
    # material part: ∂Γ̄ = ½ ∂Γ¹, ∂κ̄ = ½ ∂κ¹
    dG1 = 0.5 * (ds1 * Na1[:, None] + s1[:, None] * dNa1) / L[:, None]
    dG2 = 0.5 * (ds1 * Nb1[:, None] + s1[:, None] * dNb1) / L[:, None]
    dk = 0.5 * dphi1 / L[:, None]
    K = (
        (data.EA[:, None, None] * Da[:, :, None]) * dG1[:, None, :]
        + (data.GA[:, None, None] * Db[:, :, None]) * dG2[:, None, :]
        + (data.EI[:, None, None] * Dp[:, :, None]) * dk[:, None, :]
        + Nbar[:, None, None] * dDa
        + Qbar[:, None, None] * dDb
    )
    K[:, 2] -= Mbar[:, None] * dg
    K[:, 5] += Mbar[:, None] * dg
    return EMForce(f, K, stress, dstrain, phi1)
