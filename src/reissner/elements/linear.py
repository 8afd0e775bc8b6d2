"""Two-node linear Reissner element: its data, strains, strain energy, mass, and the definition of its
algorithmic force.

The functions here are vectorised over elements (element axis first); element dofs are ordered
``(x1, y1, θ1, x2, y2, θ2)``. One Gauss point (reduced integration, free of shear locking; exact for the
element-constant curvature). Notation follows docs/theory.md §2–§4: ``r′ = (r₂ − r₁)/L``,
``θ_g = θ₀,g + (θ₁ + θ₂)/2``,
``Γ = R(θ_g)ᵀ r′ − Γ₀``, ``κ = (θ₂ − θ₁)/L``.

One algorithmic force serves every scheme. Between two configurations ``a`` (q_n) and ``b`` (q_{n+1}) it
is the energy-consistent force

    f = L B_alg(a, b)ᵀ (C[(½+α)Γ_b + (½−α)Γ_a], EI[(½+α)κ_b + (½−α)κ_a])

with the exact strain-increment operator (factors Z₁ = cos(Δθ/2), Z₂ = sin(Δθ/2)/(Δθ/2)), so that
``f·(q_b − q_a) = V_b − V_a + α ∫ ΔΓᵀCΔΓ + EI Δκ²`` to round-off. With ``a = b`` it is the ordinary
internal force ``f_int(q)``. The tangent is the derivative along the direction ``(s δ, δ)``: ``s = 0`` gives
``∂f/∂q_b`` (the Newton tangent of the mid-point family), ``s = 1`` with ``a = b`` the static tangent.
Its one implementation is compiled: :func:`reissner.elements.linear_numba.element_kernel` (per element,
inside the scheme kernels) and :func:`~reissner.elements.linear_numba.algorithmic_force_compiled` (all
elements, for the vectorised operators of :class:`~reissner.assembly.Assembly`); the tests check it
against a numpy transcription, ``tests/oracle/linear.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ElementData",
    "element_strains",
    "strain_energy",
    "AlgorithmicForce",
    "consistent_mass",
]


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


@dataclass(frozen=True)
class AlgorithmicForce:
    """Output of the algorithmic force of a group of elements (module docstring).

    force [ne, 6] (N, N m); tangent [ne, 6, 6] or None; stress [ne, 3] the algorithmic resultants
    (N_alg, Q_alg, M_alg) used; dstrain [ne, 3] the strain increments (ΔΓ₁, ΔΓ₂, Δκ).
    """

    force: np.ndarray
    tangent: np.ndarray | None
    stress: np.ndarray
    dstrain: np.ndarray


def consistent_mass(data: ElementData) -> np.ndarray:
    """Consistent element mass matrices [ne, 6, 6] for linear interpolation of r and θ."""
    base = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    Me = np.zeros((data.n_elements, 6, 6))
    for comp, rho in ((0, data.rhoA), (1, data.rhoA), (2, data.rhoI)):
        idx = np.array([comp, comp + 3])
        Me[:, idx[:, None], idx[None, :]] = (rho * data.length)[:, None, None] * base
    return Me
