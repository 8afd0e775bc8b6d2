"""Linear springs: grounded (one dof) or between two dofs, as an element group of the assembly.

A spring group of ``ns`` springs on ``k`` dofs each (k = 1 grounded, k = 2 between two dofs) has the
element stiffness ``K_e = k_s [[1]]`` or ``k_s [[1, −1], [−1, 1]]`` and the energy ``½ u_eᵀ K_e u_e`` with
``u_e = q_e − q_e,ref`` (the spring is unstressed in the reference configuration). Its algorithmic force
between configurations a and b takes the same form as the beam element's (linear.py),

    f = K_e [(½+α) u_b + (½−α) u_a],   so   f·(u_b − u_a) = ½u_bᵀK u_b − ½u_aᵀK u_a + α Δuᵀ K Δu

exactly (the energy is quadratic): α = 0 is energy conserving, α > 0 dissipates ``α ΔuᵀKΔu``. With a = b it
is the static force ``K u``. The tangent along the direction (sδ, δ) is ``[(½+α) + s(½−α)] K_e``.

Two schemes have forces of their own (same energy, derivations in the functions' docstrings):
:func:`em_spring_force` for the energy–momentum scheme (unknowns w = 2 tan(Δθ/2) on rotations) and
:func:`ed2_spring_force` for the two half-steps of the second-order energy-decaying scheme. Their compiled
versions are in :mod:`reissner.elements.spring_numba`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reissner.elements.energy_momentum import _divided_rotation, cayley_angle

__all__ = [
    "SpringData",
    "SpringForce",
    "spring_force",
    "spring_energy",
    "spring_dissipation",
    "em_spring_force",
    "ed2_spring_force",
]


@dataclass(frozen=True)
class SpringData:
    """dofs [ns, k] global dof indices; stiffness_matrix [ns, k, k] (N/m or N m/rad);
    reference [ns, k] the dofs' values in the unstressed configuration (m or rad)."""

    dofs: np.ndarray
    stiffness_matrix: np.ndarray
    reference: np.ndarray

    @classmethod
    def from_table(cls, dofs: np.ndarray, stiffness: np.ndarray, q_ref: np.ndarray) -> SpringData:
        """From dofs [ns, k] (k = 1 or 2), stiffness [ns] and the reference configuration q_ref [n_dofs]."""
        dofs = np.asarray(dofs, dtype=np.int64)
        k = dofs.shape[1]
        pattern = np.ones((1, 1)) if k == 1 else np.array([[1.0, -1.0], [-1.0, 1.0]])
        K = np.asarray(stiffness, dtype=float)[:, None, None] * pattern
        return cls(dofs, K, q_ref[dofs])


@dataclass
class SpringForce:
    """force [ns, k] (N or N m); tangent [ns, k, k] or None; dstrain [ns, k] = u_b − u_a."""

    force: np.ndarray
    tangent: np.ndarray | None
    dstrain: np.ndarray


def spring_force(
    data: SpringData, qa_e: np.ndarray, qb_e: np.ndarray, alpha: float, s: float, tangent: bool
) -> SpringForce:
    """Algorithmic force between element dof values qa_e, qb_e [ns, k] (module docstring)."""
    ua, ub = qa_e - data.reference, qb_e - data.reference
    u = (0.5 + alpha) * ub + (0.5 - alpha) * ua
    f = np.einsum("eij,ej->ei", data.stiffness_matrix, u)
    Kt = ((0.5 + alpha) + s * (0.5 - alpha)) * data.stiffness_matrix if tangent else None
    return SpringForce(f, Kt, ub - ua)


def spring_energy(data: SpringData, q_e: np.ndarray) -> np.ndarray:
    """Energy of each spring [ns] (J) at element dof values q_e [ns, k]."""
    u = q_e - data.reference
    return 0.5 * np.einsum("ei,eij,ej->e", u, data.stiffness_matrix, u)


def spring_dissipation(data: SpringData, dstrain: np.ndarray, alpha: float) -> float:
    """α Σ Δuᵀ K Δu (J) of a step with increments dstrain [ns, k]."""
    return float(alpha * np.einsum("ei,eij,ej->", dstrain, data.stiffness_matrix, dstrain))


def _pattern(data: SpringData) -> np.ndarray:
    """p [k]: u = p·(q_e − reference), (1) grounded, (1, −1) between two dofs."""
    return np.array([1.0]) if data.dofs.shape[1] == 1 else np.array([1.0, -1.0])


def em_spring_force(
    data: SpringData, qn_e: np.ndarray, x_e: np.ndarray, rot_e: np.ndarray, tangent: bool
) -> SpringForce:
    """Energy–momentum (EM) spring force for the step from q_n with unknowns x_e [ns, k] (Δq on
    translations, w = 2 tan(Δθ/2) on rotations, rot_e [ns, k] bool), conjugate to x, and its tangent
    ∂f/∂x_e [ns, k, k] (if ``tangent``); dstrain [ns, k] the increments Δq_e.

    With u = p·(q − ref) (p = (1) or (1, −1)), ū = u_n + Δu/2 and Δu = p·Δq the energy change is exactly
    ``ΔV = k ū Δu``. Translations: ``f = k ū p`` (the mid-point force), ``f·x = ΔV``. Rotations (Δθ_i =
    2 arctan(w_i/2)): ``f = k ū g[w] p`` with the divided difference ``g[w] = (Δθ_a − Δθ_b)/(w_a − w_b)``
    (w_b = Δθ_b = 0 for a grounded spring: g = atanc(w_a/2)), the element's Dφ row of
    EM element (:mod:`reissner.elements.energy_momentum`); then ``f·x = k ū g (w_a − w_b) = k ū Δu = ΔV``
    exactly, and the two moments of a spring between two rotations cancel (f_a + f_b = 0): it is invariant
    under a rigid rotation and keeps H. A grounded or translational spring exerts a net moment or force and
    changes H (and P) as an external one would. Tangent: ``K_ij = k p_i (½ p_j e_j g + ū ∂g/∂x_j)``
    with e_j = dΔθ_j/dw_j = 1/(1 + w_j²/4) (1, and g = 1, ∂g = 0, on translations)."""
    p = _pattern(data)
    k = data.stiffness_matrix[:, 0, 0]
    rot = rot_e[:, 0]
    ns, width = x_e.shape
    dq = np.where(rot_e, cayley_angle(x_e), x_e)
    e = np.where(rot_e, 1.0 / (1.0 + 0.25 * x_e * x_e), 1.0)
    ubar = (qn_e - data.reference) @ p + 0.5 * (dq @ p)
    wa = x_e[:, 0]
    wb = x_e[:, 1] if width == 2 else np.zeros(ns)
    dtb = dq[:, 1] if width == 2 else np.zeros(ns)
    g, dgb, dga = _divided_rotation(wb, wa, dtb, dq[:, 0])  # (Δθ_a − Δθ_b)/(w_a − w_b)
    g = np.where(rot, g, 1.0)
    dg = np.zeros((ns, width))
    dg[:, 0] = np.where(rot, dga, 0.0)
    if width == 2:
        dg[:, 1] = np.where(rot, dgb, 0.0)
    f = (k * ubar * g)[:, None] * p
    Kt = None
    if tangent:
        col = 0.5 * (p * e) * g[:, None] + ubar[:, None] * dg  # ∂(ū g)/∂x_j [ns, k]
        Kt = k[:, None, None] * p[None, :, None] * col[:, None, :]
    return SpringForce(f, Kt, dq)


def ed2_spring_force(
    data: SpringData, qn_e: np.ndarray, qa_e: np.ndarray, qb_e: np.ndarray, alpha: float, tangent: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray]:
    """The two stage forces of the second-order energy-decaying scheme (ED2) for the springs, with the
    stage configurations q_n, q_a, q_b [ns, k]: (f_a, f_b [ns, k], the tangent [ns, 2k, 2k] or None with
    rows (f_a, f_b) and columns (q_a, q_b), δu [ns, k] = u_b − 2u_a + u_n (u = q_e − reference)).

    The spring's strain is u = p·(q − ref) with a constant operator p, so the EC force between two
    configurations with the stress of the beams' stages (δu = u_b − 2u_a + u_n in place of δS) is

        f_a = K[½(u_n + u_a) − α δu],   f_b = K[½(u_a + u_b) + α δu],

    and ``f_a·(q_a − q_n) + f_b·(q_b − q_a) = ΔV + α δuᵀKδu`` exactly: the springs' share of D_α is
    ``α δuᵀKδu`` (:func:`spring_dissipation` of δu). Tangent blocks (½ + 2α)K, −αK, (½ − 2α)K, (½ + α)K."""
    K = data.stiffness_matrix
    un, ua, ub = qn_e - data.reference, qa_e - data.reference, qb_e - data.reference
    du = ub - 2.0 * ua + un
    Kv = lambda u: np.einsum("eij,ej->ei", K, u)  # noqa: E731
    fa = Kv(0.5 * (un + ua) - alpha * du)
    fb = Kv(0.5 * (ua + ub) + alpha * du)
    Kt = None
    if tangent:
        c = np.array([[0.5 + 2.0 * alpha, -alpha], [0.5 - 2.0 * alpha, 0.5 + alpha]])
        Kt = np.einsum("rc,eij->ericj", c, K).reshape(K.shape[0], 2 * K.shape[1], 2 * K.shape[2])
    return fa, fb, Kt, du
