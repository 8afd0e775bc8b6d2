"""Numpy reference of the two-node linear element's algorithmic force and tangent (the test oracle).

The mathematics is in the module docstring of :mod:`reissner.elements.linear`; the library evaluates it with
the compiled :func:`reissner.elements.linear_numba.algorithmic_force_compiled`, which the tests check
against :func:`algorithmic_force` here (vectorised over elements, element axis first, to 1e-12).
"""

from __future__ import annotations

import numpy as np

# the kinematics and strains are the library's (numpy, used by its energies); the force below is the oracle
from reissner.elements.linear import AlgorithmicForce, ElementData, _kinematics, _material_strain

__all__ = ["algorithmic_force", "sinc_and_derivative"]

# Derivatives of the element kinematic quantities with respect to the 6 element dofs, per unit length.
_DR = np.array([[-1.0, 0, 0, 1.0, 0, 0], [0, -1.0, 0, 0, 1.0, 0]])  # L·∂r′/∂q_e   (2, 6)
_G = np.array([0, 0, 0.5, 0, 0, 0.5])  # ∂θ_g/∂q_e
_K = np.array([0, 0, -1.0, 0, 0, 1.0])  # L·∂κ/∂q_e


def sinc_and_derivative(x):
    """sin(x)/x and its derivative, accurate near 0 (series below |x| < 1e-2)."""
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    x2 = x * x
    sinc = np.where(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, np.sin(xs) / xs)
    dsinc = np.where(
        small, x * (-1.0 / 3.0 + x2 / 30.0 - x2 * x2 / 840.0), (xs * np.cos(xs) - np.sin(xs)) / (xs * xs)
    )
    return sinc, dsinc


def algorithmic_force(
    data: ElementData,
    qa: np.ndarray,
    qb: np.ndarray,
    alpha: float = 0.0,
    s: float = 0.0,
    tangent: bool = True,
) -> AlgorithmicForce:
    """Energy-consistent element force between configurations qa, qb [ne, 6] (module docstring).

    ``alpha`` is the energy-decaying stress parameter (0 for energy conserving); ``s`` sets the tangent
    direction (0: ∂/∂q_b; 1 with qa = qb: static tangent).
    """
    L = data.length
    rpa, tha, ka = _kinematics(data, qa)
    rpb, thb, kb = _kinematics(data, qb)
    gam_a, ca, sa = _material_strain(data, rpa, tha)
    gam_b, cb, sb = _material_strain(data, rpb, thb)
    wb, wa = 0.5 + alpha, 0.5 - alpha
    C = np.column_stack([data.EA, data.GA])
    N = C * (wb * gam_b + wa * gam_a)  # [ne, 2] algorithmic material force
    M = data.EI * (wb * kb + wa * ka)

    rpm = 0.5 * (rpa + rpb)
    thm = 0.5 * (tha + thb)
    half = 0.5 * (thb - tha)  # Δθ/2 at the Gauss point
    z1 = np.cos(half)
    z2, dz2 = sinc_and_derivative(half)
    cm, sm = np.cos(thm), np.sin(thm)
    F = np.column_stack([cm * N[:, 0] - sm * N[:, 1], sm * N[:, 0] + cm * N[:, 1]])  # R(θ_m) N
    Jrpm = np.column_stack([-rpm[:, 1], rpm[:, 0]])
    h = np.einsum("ei,ei->e", F, Jrpm)  # N · J R_mᵀ r′_m

    f = np.empty((L.shape[0], 6))
    f[:, 0:2] = -z1[:, None] * F
    f[:, 3:5] = z1[:, None] * F
    shear_moment = -0.5 * L * z2 * h
    f[:, 2] = shear_moment - M
    f[:, 5] = shear_moment + M
    dstrain = np.column_stack([gam_b - gam_a, kb - ka])
    stress = np.column_stack([N, M])
    if not tangent:
        return AlgorithmicForce(f, None, stress, dstrain)

    # Derivatives along (s δ, δ), each [ne, ·, 6].
    dR = _DR[None, :, :] / L[:, None, None]  # ∂r′_b
    g = _G[None, :]
    k = _K[None, :] / L[:, None]

    def dgamma(c, s_, rp):  # ∂Γ = Rᵀ ∂r′ − J Rᵀ r′ ∂θ_g
        RT = np.stack([np.column_stack([c, s_]), np.column_stack([-s_, c])], axis=1)  # [ne, 2, 2]
        RTrp = np.einsum("eij,ej->ei", RT, rp)
        JRTrp = np.column_stack([-RTrp[:, 1], RTrp[:, 0]])
        return np.einsum("eij,ejk->eik", RT, dR) - JRTrp[:, :, None] * g[:, None, :]

    dgam = wb * dgamma(cb, sb, rpb)
    if s != 0.0:
        dgam = dgam + s * wa * dgamma(ca, sa, rpa)
    dN = C[:, :, None] * dgam
    dM = (data.EI * (wb + s * wa))[:, None] * k
    wm = 0.5 * (1.0 + s)  # ∂(mid-point)/∂δ
    wd = 1.0 - s  # ∂(increment)/∂δ
    dz1 = (-0.5 * np.sin(half) * wd)[:, None] * g  # ∂Z₁ = −½ sin(Δθ/2) ∂Δθ
    dZ2 = (0.5 * dz2 * wd)[:, None] * g
    JN = np.column_stack([-N[:, 1], N[:, 0]])
    RmJN = np.column_stack([cm * JN[:, 0] - sm * JN[:, 1], sm * JN[:, 0] + cm * JN[:, 1]])
    Rm = np.stack([np.column_stack([cm, -sm]), np.column_stack([sm, cm])], axis=1)
    dF = wm * RmJN[:, :, None] * g[:, None, :] + np.einsum("eij,ejk->eik", Rm, dN)
    JTF = np.column_stack([F[:, 1], -F[:, 0]])
    dh = np.einsum("ei,eik->ek", Jrpm, dF) + wm * np.einsum("ei,eik->ek", JTF, dR)

    K = np.empty((L.shape[0], 6, 6))
    Kr1 = -(F[:, :, None] * dz1[:, None, :] + z1[:, None, None] * dF)
    K[:, 0:2] = Kr1
    K[:, 3:5] = -Kr1
    dshear = -0.5 * L[:, None] * (h[:, None] * dZ2 + z2[:, None] * dh)
    K[:, 2] = dshear - dM
    K[:, 5] = dshear + dM
    return AlgorithmicForce(f, K, stress, dstrain)
