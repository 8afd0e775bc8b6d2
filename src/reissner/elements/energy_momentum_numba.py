"""The energy–momentum element of :mod:`reissner.elements.energy_momentum`, compiled (numba).

Same mathematics and the same branches (series of sinc and atan(u)/u below 1e-2, the plain quotient of the
divided rotation difference for ``1 + w₁w₂/4 ≤ ½``), one element at a time with scalar arithmetic, writing
into preallocated outputs; definitions in the module docstring of :mod:`reissner.elements.energy_momentum`.
The trigonometric functions of the increments come from the Cayley parameters by exact identities
(``cos Δθ = 2e − 1``, ``sin Δθ = w e`` with ``e = 1/(1 + w²/4)``, ``cos(φ/2) = (1 + w₁w₂/4)√(e₁e₂)``,
``sin(φ/2) = (w₂ − w₁)√(e₁e₂)/2``, ``φ = Δθ₂ − Δθ₁ = 2 arctan u`` with the ``u`` of the divided rotation
difference), which leaves one sine and cosine, one arctangent (three for ``1 + w₁w₂/4 ≤ ½``) and two
square roots per element; the results therefore agree with the numpy version to round-off, not bit for
bit. The numpy transcription ``tests/oracle/energy_momentum.py`` is the tests' reference (it also takes
complex input, for complex-step checks); ``tests/test_em_kernel.py`` checks that both agree to 1e-12, the
tangent against central differences and the exact identity ``f·x = V_{n+1} − V_n``.

Element properties come from the table of :func:`reissner.elements.linear_numba.element_properties`
(columns L, θ₀,g, Γ₀x, Γ₀y, EA, GA, EI). Measured on the 2-core development machine (force and tangent,
random configurations, warm cache, best of repeated runs; :func:`em_force_compiled` with its allocations,
in parentheses the numpy transcription): 10 elements 5.5 µs
(numpy 0.62 ms), 1 000 elements 0.17 ms (numpy 2.4 ms), 10 000 elements 1.7 ms (numpy 30 ms): about
170 ns per element, 14–110× faster than numpy; the bare loop :func:`em_force_kernel` into preallocated
outputs takes 2.7 µs for 10 elements. In the same runs the compiled EC kernel
:func:`~reissner.elements.linear_numba.algorithmic_force_compiled` took 7.7 µs, 0.17 ms and 1.7 ms: an EM
element costs the same as an EC element.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from reissner.elements.energy_momentum import EMForce
from reissner.elements.linear_numba import EA_, EI_, G0X, G0Y, GA_, L_, TH0

__all__ = [
    "em_element_kernel",
    "em_element_kernel_dstrain",
    "em_force_kernel",
    "em_force_compiled",
    "em_force_compiled_full",
]

_SMALL = 1e-2  # below this |argument| the series of sinc and atan(u)/u are used (as in the numpy reference)


@njit(cache=True, fastmath=False, inline="always")
def _sinc(x, sx, cx):  # pragma: no cover
    """sin(x)/x and its derivative (series below |x| < 1e-2), given sx = sin x and cx = cos x."""
    if abs(x) < _SMALL:
        x2 = x * x
        return 1.0 - x2 / 6.0 + x2 * x2 / 120.0, x * (-1.0 / 3.0 + x2 / 30.0 - x2 * x2 / 840.0)
    return sx / x, (x * cx - sx) / (x * x)


@njit(cache=True, fastmath=False, inline="always")
def _atanc(u):  # pragma: no cover
    """arctan(u)/u and its derivative (series below |u| < 1e-2)."""
    if abs(u) < _SMALL:
        u2 = u * u
        return (
            1.0 - u2 / 3.0 + u2 * u2 / 5.0 - u2 * u2 * u2 / 7.0,
            u * (-2.0 / 3.0 + 4.0 * u2 / 5.0 - 6.0 * u2 * u2 / 7.0),
        )
    at = np.arctan(u)
    return at / u, (u / (1.0 + u * u) - at) / (u * u)


@njit(cache=True, fastmath=False, inline="always")
def _divided_rotation(w1, w2):  # pragma: no cover
    """φ = Δθ₂ − Δθ₁, g = φ/(w₂ − w₁) and ∂g/∂w₁, ∂g/∂w₂: ``g = atanc(u)/c`` with ``c = 1 + w₁w₂/4``,
    ``u = (w₂ − w₁)/(2c)`` and ``φ = 2 arctan u`` while c > ½, otherwise (|w₂ − w₁| > 2√2) φ from the two
    nodal angles and the plain quotient."""
    c = 1.0 + 0.25 * w1 * w2
    if c > 0.5:
        u = (w2 - w1) / (2.0 * c)
        at, dat = _atanc(u)
        c2 = c * c
        c3 = c2 * c
        g = at / c
        dg1 = -dat * (1.0 + 0.25 * w2 * w2) / (2.0 * c3) - at * w2 / (4.0 * c2)
        dg2 = dat * (1.0 + 0.25 * w1 * w1) / (2.0 * c3) - at * w1 / (4.0 * c2)
        return 2.0 * u * at, g, dg1, dg2
    phi = 2.0 * np.arctan(0.5 * w2) - 2.0 * np.arctan(0.5 * w1)
    dw = w2 - w1
    g = phi / dw
    e1 = 1.0 / (1.0 + 0.25 * w1 * w1)
    e2 = 1.0 / (1.0 + 0.25 * w2 * w2)
    return phi, g, (g - e1) / dw, (e2 - g) / dw


@njit(cache=True, fastmath=False, inline="always")
def _divided_secant(phi1, c1, h1):  # pragma: no cover
    """s[φ] = (s(φ¹) − s(0))/φ¹ with s(φ) = 1/(2 cos(φ/2)), and ∂s[φ]/∂φ¹ (φⁿ = 0: the directors start
    the step at the Gauss-point orientation); c1 = cos(φ¹/2), h1 = sin(φ¹/2)."""
    P = 0.25 * phi1
    cP = np.sqrt(0.5 * (1.0 + c1))  # cos(φ¹/4), |φ¹| < 2π
    sP = 0.5 * h1 / cP
    sc, dsc = _sinc(P, sP, cP)
    den = 4.0 * c1
    val = sP * sc / den
    der = 0.25 * (cP * sc + sP * dsc) / den + val * 0.5 * (h1 / c1)
    return val, der


@njit(cache=True, fastmath=False, inline="always")
def _em_kernel(props, e, qe, xe, i, tangent, f, K, stress, dstrain, o, want_dstrain):  # pragma: no cover
    """Body of :func:`em_element_kernel_dstrain`; writes dstrain[e] only if ``want_dstrain``."""
    L = props[e, L_]
    th0 = props[e, TH0]
    g0x = props[e, G0X]
    g0y = props[e, G0Y]
    EA = props[e, EA_]
    GA = props[e, GA_]
    EI = props[e, EI_]
    # ---- states n and n+1
    dnx = qe[i, 3] - qe[i, 0]
    dny = qe[i, 4] - qe[i, 1]
    d1x = dnx + xe[i, 3] - xe[i, 0]
    d1y = dny + xe[i, 4] - xe[i, 1]
    w1 = xe[i, 2]
    w2 = xe[i, 5]
    phi_ref = qe[i, 5] - qe[i, 2]
    psin = th0 + 0.5 * (qe[i, 2] + qe[i, 5])
    cn = np.cos(psin)
    sn = np.sin(psin)
    # trigonometric functions of the increments from the Cayley parameters: cos Δθ = 2e − 1, sin Δθ = w e
    e1 = 1.0 / (1.0 + 0.25 * w1 * w1)
    e2 = 1.0 / (1.0 + 0.25 * w2 * w2)
    cd1 = 2.0 * e1 - 1.0
    sd1 = w1 * e1
    cd2 = 2.0 * e2 - 1.0
    sd2 = w2 * e2
    c11 = cn * cd1 - sn * sd1
    s11 = sn * cd1 + cn * sd1
    c21 = cn * cd2 - sn * sd2
    s21 = sn * cd2 + cn * sd2
    phi1, g, dg1, dg2 = _divided_rotation(w1, w2)  # φ¹ = Δθ₂ − Δθ₁
    rt = np.sqrt(e1 * e2)
    ch1 = (1.0 + 0.25 * w1 * w2) * rt  # cos(φ¹/2)
    sh1 = 0.5 * (w2 - w1) * rt  # sin(φ¹/2)
    sec_n = 0.5  # 1/(2 cos(φⁿ/2)) at φⁿ = 0
    sec_1 = 0.5 / ch1
    Tnx = cn + cn
    Tny = sn + sn
    T1x = c11 + c21
    T1y = s11 + s21
    Nan = dnx * Tnx + dny * Tny
    Na1 = d1x * T1x + d1y * T1y
    Nbn = dnx * (-Tny) + dny * Tnx
    Nb1 = d1x * (-T1y) + d1y * T1x
    gn0 = sec_n * Nan / L - g0x
    gn1 = sec_n * Nbn / L - g0y
    g10 = sec_1 * Na1 / L - g0x
    g11 = sec_1 * Nb1 / L - g0y
    kn = phi_ref / L
    k1 = (phi_ref + phi1) / L
    # ---- mid-step quantities and exact divided differences
    sb = 0.5 * (sec_n + sec_1)
    Nab = 0.5 * (Nan + Na1)
    Nbb = 0.5 * (Nbn + Nb1)
    dmx = 0.5 * (dnx + d1x)
    dmy = 0.5 * (dny + d1y)
    t1mx = 0.5 * (cn + c11)
    t1my = 0.5 * (sn + s11)
    t2mx = 0.5 * (cn + c21)
    t2my = 0.5 * (sn + s21)
    Tmx = t1mx + t2mx
    Tmy = t1my + t2my
    sphi, dsphi = _divided_secant(phi1, ch1, sh1)
    sig = sphi * g
    dmJt1 = dmx * (-t1my) + dmy * t1mx  # d_m·J t₁ₘ
    dmJt2 = dmx * (-t2my) + dmy * t2mx
    dmt1 = dmx * t1mx + dmy * t1my  # d_m·t₁ₘ
    dmt2 = dmx * t2mx + dmy * t2my
    Ax = sb * Tmx  # A = s̄ Tₘ, B = J A
    Ay = sb * Tmy
    Ar1 = sb * dmJt1 - Nab * sig
    Ar2 = sb * dmJt2 + Nab * sig
    Br1 = -sb * dmt1 - Nbb * sig
    Br2 = -sb * dmt2 + Nbb * sig
    # rows: Da = (−A, A₁, A, A₂), Db = (−B, B₁, B, B₂), Dφ = (0, −g, 0, g)
    gb0 = 0.5 * (gn0 + g10)
    gb1 = 0.5 * (gn1 + g11)
    Nbar = EA * gb0
    Qbar = GA * gb1
    Mbar = EI * 0.5 * (kn + k1)
    f[o, 0] = Nbar * (-Ax) + Qbar * Ay
    f[o, 1] = Nbar * (-Ay) + Qbar * (-Ax)
    f[o, 2] = Nbar * Ar1 + Qbar * Br1 + Mbar * (-g)
    f[o, 3] = Nbar * Ax + Qbar * (-Ay)
    f[o, 4] = Nbar * Ay + Qbar * Ax
    f[o, 5] = Nbar * Ar2 + Qbar * Br2 + Mbar * g
    stress[e, 0] = Nbar
    stress[e, 1] = Qbar
    stress[e, 2] = Mbar
    if want_dstrain:
        dstrain[e, 0] = g10 - gn0
        dstrain[e, 1] = g11 - gn1
        dstrain[e, 2] = k1 - kn
    if not tangent:
        return phi1

    # ---- derivatives with respect to x_e, one column at a time
    ts = sec_1 * 0.5 * (sh1 / ch1)  # ∂s¹/∂φ¹
    # material factors of the rows: K += EA Da ⊗ ∂Γ̄₁ + GA Db ⊗ ∂Γ̄₂ + EI Dφ ⊗ ∂κ̄
    a0 = EA * (-Ax)
    a1 = EA * (-Ay)
    a2 = EA * Ar1
    a5 = EA * Ar2
    b0 = GA * Ay
    b1 = GA * (-Ax)
    b2 = GA * Br1
    b5 = GA * Br2
    p2 = EI * (-g)
    p5 = EI * g

    def translation(ax, ay):
        """Rows 0, 1, 2, 5 of the column with ∂d¹ = (ax, ay) (rows 3, 4 are minus rows 0, 1)."""
        dNa1 = T1x * ax + T1y * ay
        dNb1 = (-T1y) * ax + T1x * ay
        hx = 0.5 * ax  # ∂d_m
        hy = 0.5 * ay
        dNab = 0.5 * dNa1
        dNbb = 0.5 * dNb1
        dG1 = 0.5 * (sec_1 * dNa1) / L
        dG2 = 0.5 * (sec_1 * dNb1) / L
        dDa2 = sb * ((-t1my) * hx + t1mx * hy) - dNab * sig
        dDa5 = sb * ((-t2my) * hx + t2mx * hy) + dNab * sig
        dDb2 = sb * (-(t1mx * hx + t1my * hy)) - dNbb * sig
        dDb5 = sb * (-(t2mx * hx + t2my * hy)) + dNbb * sig
        return (
            a0 * dG1 + b0 * dG2,
            a1 * dG1 + b1 * dG2,
            a2 * dG1 + b2 * dG2 + Nbar * dDa2 + Qbar * dDb2,
            a5 * dG1 + b5 * dG2 + Nbar * dDa5 + Qbar * dDb5,
        )

    def rotation(vx, vy, dphi, dgk, h1x, h1y, h2x, h2y):
        """Column of a Cayley parameter: ∂T¹ = (vx, vy), ∂φ¹ = dphi, ∂g = dgk, ∂t₁ₘ = h1, ∂t₂ₘ = h2."""
        ds1 = ts * dphi
        dNa1 = d1x * vx + d1y * vy
        dNb1 = d1x * (-vy) + d1y * vx
        dsb = 0.5 * ds1
        dNab = 0.5 * dNa1
        dNbb = 0.5 * dNb1
        dsig = dsphi * g * dphi + sphi * dgk
        dAx = Tmx * dsb + sb * (h1x + h2x)
        dAy = Tmy * dsb + sb * (h1y + h2y)
        dDa2 = dsb * dmJt1 + sb * (dmy * h1x - dmx * h1y) - (dNab * sig + Nab * dsig)
        dDa5 = dsb * dmJt2 + sb * (dmy * h2x - dmx * h2y) + (dNab * sig + Nab * dsig)
        dDb2 = dsb * (-dmt1) + sb * (-(dmx * h1x + dmy * h1y)) - (dNbb * sig + Nbb * dsig)
        dDb5 = dsb * (-dmt2) + sb * (-(dmx * h2x + dmy * h2y)) + (dNbb * sig + Nbb * dsig)
        dG1 = 0.5 * (ds1 * Na1 + sec_1 * dNa1) / L
        dG2 = 0.5 * (ds1 * Nb1 + sec_1 * dNb1) / L
        dk = 0.5 * dphi / L
        # dDa rows 0, 1, 3, 4 = −dA, dA; dDb rows = −J dA, J dA
        r0 = a0 * dG1 + b0 * dG2 + Nbar * (-dAx) + Qbar * dAy
        r1 = a1 * dG1 + b1 * dG2 + Nbar * (-dAy) + Qbar * (-dAx)
        r2 = a2 * dG1 + b2 * dG2 + p2 * dk + Nbar * dDa2 + Qbar * dDb2 - Mbar * dgk
        r5 = a5 * dG1 + b5 * dG2 + p5 * dk + Nbar * dDa5 + Qbar * dDb5 + Mbar * dgk
        # rows 3, 4: −a0, −a1, −b0, −b1 with +dA, −J dA: exactly minus rows 0, 1
        return r0, r1, r2, r5

    for k, ax, ay in ((0, -1.0, 0.0), (1, 0.0, -1.0)):
        c0, c1, c2, c5 = translation(ax, ay)
        K[o, 0, k], K[o, 1, k], K[o, 2, k], K[o, 3, k], K[o, 4, k], K[o, 5, k] = c0, c1, c2, -c0, -c1, c5
        K[o, 0, k + 3], K[o, 1, k + 3], K[o, 3, k + 3], K[o, 4, k + 3] = -c0, -c1, c0, c1
        K[o, 2, k + 3], K[o, 5, k + 3] = -c2, -c5
    vx = -s11 * e1  # ∂t₁¹/∂w₁ = J t₁¹ e₁
    vy = c11 * e1
    c0, c1, c2, c5 = rotation(vx, vy, -e1, dg1, 0.5 * vx, 0.5 * vy, 0.0, 0.0)
    K[o, 0, 2], K[o, 1, 2], K[o, 2, 2], K[o, 3, 2], K[o, 4, 2], K[o, 5, 2] = c0, c1, c2, -c0, -c1, c5
    vx = -s21 * e2
    vy = c21 * e2
    c0, c1, c2, c5 = rotation(vx, vy, e2, dg2, 0.0, 0.0, 0.5 * vx, 0.5 * vy)
    K[o, 0, 5], K[o, 1, 5], K[o, 2, 5], K[o, 3, 5], K[o, 4, 5], K[o, 5, 5] = c0, c1, c2, -c0, -c1, c5
    return phi1


@njit(cache=True, fastmath=False, inline="always")
def em_element_kernel(props, e, qe, xe, i, tangent, f, K, stress, o):  # pragma: no cover
    """EM force of element ``e`` (row of props [ne, 7]) for the step from configuration qe[i] with unknowns
    xe[i] = (Δr₁, w₁, Δr₂, w₂) (rows of [m, 6] arrays); writes f[o] [6], K[o] [6, 6] = ∂f/∂x_e (if
    ``tangent``) and stress[e] = (N̄, Q̄, M̄); returns the relative rotation increment Δθ₂ − Δθ₁ (rad)
    (``phi_new`` of :class:`~reissner.elements.energy_momentum.EMForce`). Scalar arithmetic only."""
    return _em_kernel(props, e, qe, xe, i, tangent, f, K, stress, stress, o, False)


@njit(cache=True, fastmath=False, inline="always")
def em_element_kernel_dstrain(props, e, qe, xe, i, tangent, f, K, stress, dstrain, o):  # pragma: no cover
    """:func:`em_element_kernel` that also writes dstrain[e] = (ΔΓ₁, ΔΓ₂, Δκ), the strain increments of
    the step."""
    return _em_kernel(props, e, qe, xe, i, tangent, f, K, stress, dstrain, o, True)


@njit(cache=True, fastmath=False)
def em_force_kernel(props, qe, xe, tangent, f, K, stress, dstrain, phi_new):  # pragma: no cover
    """Fill f [ne, 6], K [ne, 6, 6] (if tangent), stress [ne, 3], dstrain [ne, 3] and phi_new [ne] with
    :func:`em_element_kernel_dstrain` for every element (props [ne, 7], qe, xe [ne, 6])."""
    for e in range(qe.shape[0]):
        phi_new[e] = em_element_kernel_dstrain(props, e, qe, xe, e, tangent, f, K, stress, dstrain, e)


def _run(props, qe, xe, tangent):
    ne = qe.shape[0]
    f = np.empty((ne, 6))
    K = np.empty((ne, 6, 6)) if tangent else np.empty((1, 6, 6))
    stress = np.empty((ne, 3))
    dstrain = np.empty((ne, 3))
    phi_new = np.empty(ne)
    qe = np.ascontiguousarray(qe, dtype=float)
    xe = np.ascontiguousarray(xe, dtype=float)
    em_force_kernel(props, qe, xe, bool(tangent), f, K, stress, dstrain, phi_new)
    return f, (K if tangent else None), stress, dstrain, phi_new


def em_force_compiled(props, qe, xe, tangent=True):
    """The EM force of all elements on the property table ``props`` [ne, 7]
    of :func:`~reissner.elements.linear_numba.element_properties`, for real qe, xe [ne, 6]; returns
    (force [ne, 6], tangent [ne, 6, 6] or None, stress [ne, 3], phi_new [ne])."""
    f, K, stress, _, phi_new = _run(props, qe, xe, tangent)
    return f, K, stress, phi_new


def em_force_compiled_full(props, qe, xe, tangent=True) -> EMForce:
    """The EM force of all elements (as :func:`em_force_compiled`) on the property table ``props`` [ne, 7];
    returns an :class:`~reissner.elements.energy_momentum.EMForce` (dstrain included)."""
    f, K, stress, dstrain, phi_new = _run(props, qe, xe, tangent)
    return EMForce(f, K, stress, dstrain, phi_new)
