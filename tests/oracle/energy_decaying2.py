"""Numpy reference of the second-order energy-decaying (ED2) element block (the test oracle).

The library evaluates the block with the compiled
:func:`reissner.elements.energy_decaying2_numba.ed2_element_block`; :func:`ed2_element_block` here builds it
from the numpy EC element of :mod:`oracle.linear` with shifted stresses, the way the scheme is derived
(docs/theory.md §4b), and the tests check both to 1e-12.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from oracle.linear import algorithmic_force
from reissner.elements.linear import AlgorithmicForce, ElementData, element_strains

__all__ = ["ed2_element_block", "increment_operator", "strains"]


def increment_operator(data: ElementData, qa: np.ndarray, qb: np.ndarray) -> np.ndarray:
    """L·B_alg(q_a, q_b) [ne, 3, 6]: the exact strain-increment operator of docs/theory.md §3 (rows Γ₁, Γ₂,
    κ), so that ``L·B_alg (q_b − q_a) = L (S_b − S_a)``; with q_a = q_b it is ``L ∂S/∂q``."""
    L = data.length
    rpm = 0.5 * ((qa[:, 3:5] - qa[:, 0:2]) + (qb[:, 3:5] - qb[:, 0:2])) / L[:, None]
    tha = data.theta0 + 0.5 * (qa[:, 2] + qa[:, 5])
    thb = data.theta0 + 0.5 * (qb[:, 2] + qb[:, 5])
    half = 0.5 * (thb - tha)
    small = np.abs(half) < 1e-2
    hs = np.where(small, 1.0, half)
    z2 = np.where(small, 1.0 - half * half / 6.0 + half**4 / 120.0, np.sin(hs) / hs)
    z1 = np.cos(half)
    thm = 0.5 * (tha + thb)
    c, s = np.cos(thm), np.sin(thm)
    RT = np.stack([np.stack([c, s], axis=1), np.stack([-s, c], axis=1)], axis=1)  # R(θ_m)ᵀ [ne, 2, 2]
    RTrp = np.einsum("eij,ej->ei", RT, rpm)
    JRTrp = np.stack([-RTrp[:, 1], RTrp[:, 0]], axis=1)
    B = np.zeros((L.shape[0], 3, 6))
    B[:, 0:2, 0:2] = -z1[:, None, None] * RT
    B[:, 0:2, 3:5] = z1[:, None, None] * RT
    B[:, 0:2, 2] = B[:, 0:2, 5] = -0.5 * (L * z2)[:, None] * JRTrp
    B[:, 2, 2], B[:, 2, 5] = -1.0, 1.0
    return B


def shifted_ec(data: ElementData, qa, qb, X, s: float, tangent: bool) -> AlgorithmicForce:
    """The EC force between two configurations (§3) with the stress ``C[½(S_a + S_b) − X]``: the Γ part of
    the shift X [ne, 3] enters as a shift of the reference strains Γ₀, the κ part directly on the moment
    rows (the κ row of B_alg is constant)."""
    shifted = dataclasses.replace(data, gamma0=data.gamma0 + X[:, :2])
    out = algorithmic_force(shifted, qa, qb, 0.0, s, tangent)
    dM = data.EI * X[:, 2]
    out.force[:, 2] += dM
    out.force[:, 5] -= dM
    out.stress[:, 2] -= dM
    return out


def strains(data: ElementData, qe: np.ndarray) -> np.ndarray:
    """S = (Γ₁, Γ₂, κ) [ne, 3] of configurations qe [ne, 6]."""
    gam, kap = element_strains(data, qe)
    return np.column_stack([gam, kap])


def ed2_element_block(data: ElementData, qn, qa, qb, alpha: float, tangent: bool = True):
    """The ED2 element block of the stages qn → qa → qb [ne, 6]: (fa, fb [ne, 6], K [ne, 12, 12] or None,
    stress_a, stress_b, δS [ne, 3]); K's rows are the two stage residuals, its columns (q_a, q_b)."""
    Sn, Sa, Sb = strains(data, qn), strains(data, qa), strains(data, qb)
    dS = Sb - 2.0 * Sa + Sn
    out_a = shifted_ec(data, qn, qa, alpha * dS, 0.0, tangent)
    out_b = shifted_ec(data, qa, qb, -alpha * dS, 0.0, tangent)
    if not tangent:
        return out_a.force, out_b.force, None, out_a.stress, out_b.stress, dS
    Kb1 = shifted_ec(data, qa, qb, -alpha * dS, 1.0, True).tangent  # ∂/∂q_a + ∂/∂q_b
    C = np.column_stack([data.EA, data.GA, data.EI])
    LBa, LBb = increment_operator(data, qn, qa), increment_operator(data, qa, qb)
    L = data.length[:, None, None]
    CdSa = C[:, :, None] * increment_operator(data, qa, qa) / L
    CdSb = C[:, :, None] * increment_operator(data, qb, qb) / L
    tA = lambda B, M: np.einsum("eki,ekj->eij", B, M)  # noqa: E731  Bᵀ M
    K = np.empty((data.n_elements, 12, 12))
    K[:, 0:6, 0:6] = out_a.tangent + 2.0 * alpha * tA(LBa, CdSa)
    K[:, 0:6, 6:12] = -alpha * tA(LBa, CdSb)
    K[:, 6:12, 0:6] = (Kb1 - out_b.tangent) - 2.0 * alpha * tA(LBb, CdSa)
    K[:, 6:12, 6:12] = out_b.tangent + alpha * tA(LBb, CdSb)
    return out_a.force, out_b.force, K, out_a.stress, out_b.stress, dS
