"""Numpy reference of the energy–momentum element force and tangent (the test oracle).

The mathematics is in the module docstring of :mod:`reissner.elements.energy_momentum`; the library
evaluates it with the compiled :func:`reissner.elements.energy_momentum_numba.em_force_compiled_full`,
which the tests check against :func:`em_force` here (to 1e-12). :func:`em_force` also takes complex
unknowns, for complex-step checks of its tangent.
"""

from __future__ import annotations

import numpy as np

from reissner.elements.energy_momentum import EMForce, _divided_rotation, cayley_angle
from reissner.elements.linear import ElementData

__all__ = ["em_force"]

_SMALL = 1e-2  # below this |argument| the series of sin(x)/x is used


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
