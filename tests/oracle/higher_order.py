"""Numpy reference of the Lagrange elements' algorithmic force and tangent (the test oracle).

The mathematics is in the module docstring of :mod:`reissner.elements.higher_order`; the library evaluates
it with the compiled :func:`reissner.elements.lagrange_numba.algorithmic_force_ho_compiled`, which the tests
check against :func:`algorithmic_force_ho` here (to 1e-12).
"""

from __future__ import annotations

import numpy as np

from oracle.linear import sinc_and_derivative

# the kinematic operators are the library's (numpy, used by its strains); the force below is the oracle
from reissner.elements.higher_order import LagrangeElementData, _kinematics, _operators
from reissner.elements.linear import AlgorithmicForce

__all__ = ["algorithmic_force_ho"]


def algorithmic_force_ho(
    data: LagrangeElementData,
    qa: np.ndarray,
    qb: np.ndarray,
    alpha: float = 0.0,
    s: float = 0.0,
    tangent: bool = True,
) -> AlgorithmicForce:
    """Energy-consistent element force between configurations qa, qb [ne, nd] (module docstring), with
    the same conventions as the linear kernel: ``alpha`` the energy-decaying stress parameter, ``s`` the
    tangent direction (0: ∂f/∂q_b; 1 with qa = qb: the static tangent). Returns an
    :class:`~reissner.elements.linear.AlgorithmicForce` with force [ne, nd], tangent [ne, nd, nd] or None,
    stress [ne, ng, 3] (N_alg, Q_alg, M_alg) and dstrain [ne, ng, 3] (ΔΓ₁, ΔΓ₂, Δκ)."""
    ne, nd = data.dofs.shape
    wb, wa = 0.5 + alpha, 0.5 - alpha
    wm, wd = 0.5 * (1.0 + s), 1.0 - s
    C = np.column_stack([data.EA, data.GA])
    f = np.zeros((ne, nd))
    Kt = np.zeros((ne, nd, nd)) if tangent else None
    stresses, dstrains = [], []
    for g in range(data.n_gauss):
        dR, G, K = _operators(data, g)
        w = data.weight[:, g]
        rpa, tha, ka, gam_a, ca, sa = _kinematics(data, g, dR, G, K, qa)
        rpb, thb, kb, gam_b, cb, sb = _kinematics(data, g, dR, G, K, qb)
        N = C * (wb * gam_b + wa * gam_a)
        M = data.EI * (wb * kb + wa * ka)
        rpm = 0.5 * (rpa + rpb)
        thm = 0.5 * (tha + thb)
        half = 0.5 * (thb - tha)
        z1 = np.cos(half)
        z2, dz2 = sinc_and_derivative(half)
        cm, sm = np.cos(thm), np.sin(thm)
        F = np.column_stack([cm * N[:, 0] - sm * N[:, 1], sm * N[:, 0] + cm * N[:, 1]])  # R(θ_m) N
        Jrpm = np.column_stack([-rpm[:, 1], rpm[:, 0]])
        h = np.einsum("ei,ei->e", F, Jrpm)
        f += w[:, None] * (
            z1[:, None] * np.einsum("eik,ei->ek", dR, F) - (z2 * h)[:, None] * G[None, :] + M[:, None] * K
        )
        stresses.append(np.column_stack([N, M]))
        dstrains.append(np.column_stack([gam_b - gam_a, kb - ka]))
        if not tangent:
            continue

        def dgamma(c, s_, rp, dR=dR, G=G):  # ∂Γ = Rᵀ ∂r′ − J Rᵀ r′ ∂θ_g   [ne, 2, nd]
            RT = np.stack([np.column_stack([c, s_]), np.column_stack([-s_, c])], axis=1)
            RTrp = np.einsum("eij,ej->ei", RT, rp)
            JRTrp = np.column_stack([-RTrp[:, 1], RTrp[:, 0]])
            return np.einsum("eij,ejk->eik", RT, dR) - JRTrp[:, :, None] * G[None, None, :]

        dgam = wb * dgamma(cb, sb, rpb)
        if s != 0.0:
            dgam = dgam + s * wa * dgamma(ca, sa, rpa)
        dN = C[:, :, None] * dgam
        dM = (data.EI * (wb + s * wa))[:, None] * K
        dz1 = (-0.5 * np.sin(half) * wd)[:, None] * G[None, :]
        dZ2 = (0.5 * dz2 * wd)[:, None] * G[None, :]
        JN = np.column_stack([-N[:, 1], N[:, 0]])
        RmJN = np.column_stack([cm * JN[:, 0] - sm * JN[:, 1], sm * JN[:, 0] + cm * JN[:, 1]])
        Rm = np.stack([np.column_stack([cm, -sm]), np.column_stack([sm, cm])], axis=1)
        dF = wm * RmJN[:, :, None] * G[None, None, :] + np.einsum("eij,ejk->eik", Rm, dN)
        JTF = np.column_stack([F[:, 1], -F[:, 0]])
        dh = np.einsum("ei,eik->ek", Jrpm, dF) + wm * np.einsum("ei,eik->ek", JTF, dR)
        inner = F[:, :, None] * dz1[:, None, :] + z1[:, None, None] * dF  # ∂(Z₁ F)  [ne, 2, nd]
        Kg = np.einsum("eij,eik->ejk", dR, inner)
        Kg -= G[None, :, None] * (h[:, None] * dZ2 + z2[:, None] * dh)[:, None, :]
        Kg += K[:, :, None] * dM[:, None, :]
        Kt += w[:, None, None] * Kg
    return AlgorithmicForce(f, Kt, np.stack(stresses, axis=1), np.stack(dstrains, axis=1))
