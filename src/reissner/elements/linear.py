"""Two-node linear Reissner element: strains, energy, algorithmic force and its consistent tangent.

All kernels are vectorised over elements (element axis first); element dofs are ordered
``(x1, y1, θ1, x2, y2, θ2)``. One Gauss point (reduced integration, free of shear locking; exact for the
element-constant curvature). Notation follows docs/theory.md §2–§4: ``r′ = (r₂ − r₁)/L``,
``θ_g = θ₀,g + (θ₁ + θ₂)/2``,
``Γ = R(θ_g)ᵀ r′ − Γ₀``, ``κ = (θ₂ − θ₁)/L``.

The one kernel :func:`algorithmic_force` serves every scheme. Between two configurations ``a`` (q_n) and
``b`` (q_{n+1}) it returns the energy-consistent force

    f = L B_alg(a, b)ᵀ (C[(½+α)Γ_b + (½−α)Γ_a], EI[(½+α)κ_b + (½−α)κ_a])

with the exact strain-increment operator (factors Z₁ = cos(Δθ/2), Z₂ = sin(Δθ/2)/(Δθ/2)), so that
``f·(q_b − q_a) = V_b − V_a + α ∫ ΔΓᵀCΔΓ + EI Δκ²`` to round-off. With ``a = b`` it is the ordinary
internal force ``f_int(q)``. The tangent is the derivative along the direction ``(s δ, δ)``: ``s = 0`` gives
``∂f/∂q_b`` (the Newton tangent of the mid-point family), ``s = 1`` with ``a = b`` the static tangent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ElementData",
    "element_strains",
    "strain_energy",
    "algorithmic_force",
    "consistent_mass",
]

# Derivatives of the element kinematic quantities with respect to the 6 element dofs, per unit length.
_DR = np.array([[-1.0, 0, 0, 1.0, 0, 0], [0, -1.0, 0, 0, 1.0, 0]])  # L·∂r′/∂q_e   (2, 6)
_G = np.array([0, 0, 0.5, 0, 0, 0.5])  # ∂θ_g/∂q_e
_K = np.array([0, 0, -1.0, 0, 0, 1.0])  # L·∂κ/∂q_e


@dataclass(frozen=True)
class ElementData:
    """Struct of arrays for ``ne`` elements (shapes in brackets).

    dofs [ne, 6] global dof indices; length [ne] reference length (m); theta0 [ne] reference orientation at
    the Gauss point (rad); gamma0 [ne, 2] reference strains so that the reference state is stress free;
    EA, GA [ne] (N); EI [ne] (N m²); rhoA [ne] (kg/m); rhoI [ne] (kg m).
    """

    dofs: np.ndarray
    length: np.ndarray
    theta0: np.ndarray
    gamma0: np.ndarray
    EA: np.ndarray
    GA: np.ndarray
    EI: np.ndarray
    rhoA: np.ndarray
    rhoI: np.ndarray

    @property
    def n_elements(self) -> int:
        return self.length.shape[0]

    @classmethod
    def from_arrays(cls, xy0, conn, theta0_ends, EA, GA, EI, rhoA, rhoI, node_dofs=None) -> ElementData:
        """From reference node coordinates xy0 [nn, 2], connectivity conn [ne, 2], reference section
        orientations at the element ends theta0_ends [ne, 2] and per-element section values [ne].
        ``node_dofs`` [nn, 3] maps nodes to global dofs (default 3·node + k)."""
        conn = np.asarray(conn, dtype=np.int64)
        d0 = xy0[conn[:, 1]] - xy0[conn[:, 0]]
        length = np.hypot(d0[:, 0], d0[:, 1])
        th0 = 0.5 * (theta0_ends[:, 0] + theta0_ends[:, 1])
        c, s = np.cos(th0), np.sin(th0)
        rp0 = d0 / length[:, None]
        gamma0 = np.column_stack([c * rp0[:, 0] + s * rp0[:, 1], -s * rp0[:, 0] + c * rp0[:, 1]])
        if node_dofs is None:
            node_dofs = 3 * np.arange(xy0.shape[0])[:, None] + np.arange(3)
        dofs = np.asarray(node_dofs, dtype=np.int64)[conn].reshape(-1, 6)
        as_f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        return cls(dofs, length, th0, gamma0, as_f(EA), as_f(GA), as_f(EI), as_f(rhoA), as_f(rhoI))


def _kinematics(data: ElementData, qe: np.ndarray):
    """r′ [ne, 2], θ_g [ne], κ [ne] of element configurations qe [ne, 6]."""
    L = data.length
    rp = (qe[:, 3:5] - qe[:, 0:2]) / L[:, None]
    thg = data.theta0 + 0.5 * (qe[:, 2] + qe[:, 5])
    kappa = (qe[:, 5] - qe[:, 2]) / L
    return rp, thg, kappa


def _material_strain(data: ElementData, rp, thg):
    """Γ = R(θ_g)ᵀ r′ − Γ₀ [ne, 2], with cos θ_g and sin θ_g."""
    c, s = np.cos(thg), np.sin(thg)
    gam = np.column_stack([c * rp[:, 0] + s * rp[:, 1], -s * rp[:, 0] + c * rp[:, 1]]) - data.gamma0
    return gam, c, s


def element_strains(data: ElementData, qe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Material strains of configurations qe [ne, 6]: Γ = (ε, γ) [ne, 2] and κ [ne] (1/m)."""
    rp, thg, kappa = _kinematics(data, qe)
    gam, _, _ = _material_strain(data, rp, thg)
    return gam, kappa


def strain_energy(data: ElementData, qe: np.ndarray) -> np.ndarray:
    """Strain energy per element [ne] (J)."""
    gam, kappa = element_strains(data, qe)
    return 0.5 * data.length * (data.EA * gam[:, 0] ** 2 + data.GA * gam[:, 1] ** 2 + data.EI * kappa**2)


def _sinc_and_derivative(x):
    """sin(x)/x and its derivative, accurate near 0 (series below |x| < 1e-2)."""
    small = np.abs(x) < 1e-2
    xs = np.where(small, 1.0, x)
    x2 = x * x
    sinc = np.where(small, 1.0 - x2 / 6.0 + x2 * x2 / 120.0, np.sin(xs) / xs)
    dsinc = np.where(
        small, x * (-1.0 / 3.0 + x2 / 30.0 - x2 * x2 / 840.0), (xs * np.cos(xs) - np.sin(xs)) / (xs * xs)
    )
    return sinc, dsinc


@dataclass(frozen=True)
class AlgorithmicForce:
    """Output of :func:`algorithmic_force`.

    force [ne, 6] (N, N m); tangent [ne, 6, 6] or None; stress [ne, 3] the algorithmic resultants
    (N_alg, Q_alg, M_alg) used; dstrain [ne, 3] the strain increments (ΔΓ₁, ΔΓ₂, Δκ).
    """

    force: np.ndarray
    tangent: np.ndarray | None
    stress: np.ndarray
    dstrain: np.ndarray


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
    z2, dz2 = _sinc_and_derivative(half)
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


def consistent_mass(data: ElementData) -> np.ndarray:
    """Consistent element mass matrices [ne, 6, 6] for linear interpolation of r and θ."""
    base = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    Me = np.zeros((data.n_elements, 6, 6))
    for comp, rho in ((0, data.rhoA), (1, data.rhoA), (2, data.rhoI)):
        idx = np.array([comp, comp + 3])
        Me[:, idx[:, None], idx[None, :]] = (rho * data.length)[:, None, None] * base
    return Me
