"""Higher-order Lagrange Reissner elements (orders p = 1, 2, 3: 2, 3 and 4 nodes), reduced integration:
their data, shape functions, strains, strain energy, mass, and the definition of their algorithmic force.

An element of order ``p`` has ``p + 1`` equally spaced nodes on ξ ∈ [−1, 1] and interpolates ``r`` and ``θ``
with the Lagrange polynomials ``N_a(ξ)``; element dofs are ordered ``(x_a, y_a, θ_a)`` node by node
(``3(p+1)`` of them). Strains are sampled at the ``p`` Gauss–Legendre points (reduced integration, free of
shear and membrane locking); the mass matrix uses ``p + 1`` points (exact for straight elements). At each
Gauss point ``g`` (docs/theory.md §2–§3):

    r′_g = Σ_a N_a′(ξ_g) r_a / J_g,   θ_g = θ₀(ξ_g) + Σ_a N_a(ξ_g) θ_a,   κ_g = Σ_a N_a′(ξ_g) θ_a / J_g,
    Γ_g = R(θ_g)ᵀ r′_g − Γ₀,g ,

with ``J_g = |dr₀/dξ|`` and ``θ₀`` the interpolated reference orientation, so a curved reference is stress
free.
Because ``r′_g`` and ``θ_g`` are linear in the nodal dofs, the exact strain-increment identity of §3 holds at
each Gauss point with ``Z₁ = cos(Δθ_g/2)``, ``Z₂ = sin(Δθ_g/2)/(Δθ_g/2)``; the algorithmic force between two
configurations ``a`` and ``b``

    f = Σ_g w_g J_g B_alg,gᵀ (C[(½+α)Γ_b + (½−α)Γ_a], EI[(½+α)κ_b + (½−α)κ_a])

therefore satisfies ``f·(q_b − q_a) = V_b − V_a + α Σ_g w_g J_g (ΔΓᵀCΔΓ + EI Δκ²)`` to round-off, exactly as
the linear element (:mod:`reissner.elements.linear`, which this reproduces for p = 1).
So the energy-conserving (EC), energy-decaying (ED), Gams-type and plain mid-point/trapezoidal schemes carry
over; the energy–momentum scheme (§3b) does not (its closed-form invariants are those of the 2-node element).
The force and its tangent (conventions of the linear element: ``alpha`` the energy-decaying stress
parameter, ``s`` the tangent direction) have one implementation, compiled:
:func:`reissner.elements.lagrange_numba.lagrange_kernel` and its all-elements wrapper
:func:`~reissner.elements.lagrange_numba.algorithmic_force_ho_compiled`; the tests check it against a numpy
transcription, ``tests/oracle/higher_order.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "LagrangeElementData",
    "lagrange_basis",
    "line_mesh",
    "strain_energy_ho",
    "element_strains_ho",
    "consistent_mass_ho",
]

ORDERS = (1, 2, 3)


def lagrange_basis(order: int, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lagrange shape functions on equally spaced nodes ξ_a = −1 + 2a/p and their ξ-derivatives at points
    xi [m]: (N [m, p+1], dN/dξ [m, p+1])."""
    nodes = np.linspace(-1.0, 1.0, order + 1)
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    N = np.ones((xi.size, order + 1))
    dN = np.zeros((xi.size, order + 1))
    for a in range(order + 1):
        others = [b for b in range(order + 1) if b != a]
        denom = np.prod([nodes[a] - nodes[b] for b in others])
        N[:, a] = np.prod([xi - nodes[b] for b in others], axis=0) / denom
        for c in others:
            rest = [b for b in others if b != c]
            term = np.prod([xi - nodes[b] for b in rest], axis=0) if rest else np.ones_like(xi)
            dN[:, a] += term / denom
    return N, dN


@dataclass(frozen=True)
class LagrangeElementData:
    """Struct of arrays for ``ne`` elements of one order ``p`` with ``ng = p`` strain Gauss points.

    order p; dofs [ne, 3(p+1)] global dof indices; N [ng, p+1] and dN [ng, p+1] shape functions and
    ξ-derivatives at the Gauss points; jac [ne, ng] J_g = |dr₀/dξ| (m); weight [ne, ng] w_g J_g (m);
    theta0 [ne, ng] reference orientation at the Gauss points (rad); gamma0 [ne, ng, 2] reference strains;
    EA, GA [ne] (N); EI [ne] (N m²); rhoA [ne] (kg/m); rhoI [ne] (kg m); mass_N [nm, p+1] and
    mass_weight [ne, nm] (m) the p+1-point mass rule.
    """

    order: int
    dofs: np.ndarray
    N: np.ndarray
    dN: np.ndarray
    jac: np.ndarray
    weight: np.ndarray
    theta0: np.ndarray
    gamma0: np.ndarray
    EA: np.ndarray
    GA: np.ndarray
    EI: np.ndarray
    rhoA: np.ndarray
    rhoI: np.ndarray
    mass_N: np.ndarray
    mass_weight: np.ndarray

    @property
    def n_elements(self) -> int:
        return self.dofs.shape[0]

    @property
    def n_gauss(self) -> int:
        return self.N.shape[0]

    @classmethod
    def from_arrays(
        cls, order, xy0, conn, theta0_nodes, EA, GA, EI, rhoA, rhoI, node_dofs=None
    ) -> LagrangeElementData:
        """From reference node coordinates xy0 [nn, 2], connectivity conn [ne, p+1] (nodes in order along
        the element), reference section orientations at the element nodes theta0_nodes [ne, p+1] (rad) and
        per-element section values [ne]. ``node_dofs`` [nn, 3] maps nodes to global dofs (default 3·node + k).
        """
        if order not in ORDERS:
            raise ValueError(f"order must be one of {ORDERS}, got {order!r}")
        conn = np.asarray(conn, dtype=np.int64)
        if conn.ndim != 2 or conn.shape[1] != order + 1:
            raise ValueError(f"conn must have shape (ne, {order + 1}) for order {order}, got {conn.shape}")
        th_nodes = np.asarray(theta0_nodes, dtype=float).reshape(conn.shape)
        xg, wg = np.polynomial.legendre.leggauss(order)
        N, dN = lagrange_basis(order, xg)
        x = np.asarray(xy0, dtype=float)[conn]  # [ne, p+1, 2]
        dx = np.einsum("ga,eak->egk", dN, x)  # dr₀/dξ [ne, ng, 2]
        jac = np.hypot(dx[..., 0], dx[..., 1])
        if not np.all(jac > 0):
            raise ValueError("an element has a zero Jacobian (coincident nodes)")
        th0 = np.einsum("ga,ea->eg", N, th_nodes)
        rp0 = dx / jac[..., None]
        c, s = np.cos(th0), np.sin(th0)
        gamma0 = np.stack([c * rp0[..., 0] + s * rp0[..., 1], -s * rp0[..., 0] + c * rp0[..., 1]], axis=-1)
        xm, wm = np.polynomial.legendre.leggauss(order + 1)
        Nm, dNm = lagrange_basis(order, xm)
        dxm = np.einsum("ga,eak->egk", dNm, x)
        mass_weight = wm[None, :] * np.hypot(dxm[..., 0], dxm[..., 1])
        if node_dofs is None:
            node_dofs = 3 * np.arange(np.asarray(xy0).shape[0])[:, None] + np.arange(3)
        dofs = np.asarray(node_dofs, dtype=np.int64)[conn].reshape(conn.shape[0], -1)
        ne = conn.shape[0]
        as_f = lambda a: np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), (ne,)))  # noqa: E731
        return cls(
            order, dofs, N, dN, jac, wg[None, :] * jac, th0, gamma0,
            as_f(EA), as_f(GA), as_f(EI), as_f(rhoA), as_f(rhoI), Nm, mass_weight,
        )  # fmt: skip


def line_mesh(points, n_elements: int, order: int, theta0=None):
    """Nodes and connectivity of ``n_elements`` elements of ``order`` along the straight segment between
    points [2, 2] (m): (xy [n_elements·p + 1, 2], conn [n_elements, p+1], theta0_nodes [n_elements, p+1]);
    nodes are numbered along the line, interior nodes equally spaced."""
    p0, p1 = np.asarray(points, dtype=float)
    t = np.linspace(0.0, 1.0, n_elements * order + 1)
    xy = p0 + t[:, None] * (p1 - p0)
    conn = np.arange(n_elements)[:, None] * order + np.arange(order + 1)
    chord = float(np.arctan2(*(p1 - p0)[::-1])) if theta0 is None else float(theta0)
    return xy, conn, np.full(conn.shape, chord)


def _operators(data: LagrangeElementData, g: int):
    """At Gauss point g: dR [ne, 2, nd] = ∂r′/∂q_e, G [nd] = ∂θ_g/∂q_e, K [ne, nd] = ∂κ/∂q_e."""
    ne, nd = data.dofs.shape
    dNds = data.dN[g][None, :] / data.jac[:, g][:, None]  # [ne, p+1]
    dR = np.zeros((ne, 2, nd))
    dR[:, 0, 0::3] = dNds
    dR[:, 1, 1::3] = dNds
    G = np.zeros(nd)
    G[2::3] = data.N[g]
    K = np.zeros((ne, nd))
    K[:, 2::3] = dNds
    return dR, G, K


def _kinematics(data, g, dR, G, K, qe):
    rp = np.einsum("eik,ek->ei", dR, qe)
    th = data.theta0[:, g] + qe @ G
    kappa = np.einsum("ek,ek->e", K, qe)
    c, s = np.cos(th), np.sin(th)
    gam = np.column_stack([c * rp[:, 0] + s * rp[:, 1], -s * rp[:, 0] + c * rp[:, 1]]) - data.gamma0[:, g]
    return rp, th, kappa, gam, c, s


def element_strains_ho(data: LagrangeElementData, qe: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Strains of configurations qe [ne, nd] at the Gauss points: Γ [ne, ng, 2] and κ [ne, ng] (1/m)."""
    gams, kaps = [], []
    for g in range(data.n_gauss):
        dR, G, K = _operators(data, g)
        _, _, kappa, gam, _, _ = _kinematics(data, g, dR, G, K, qe)
        gams.append(gam)
        kaps.append(kappa)
    return np.stack(gams, axis=1), np.stack(kaps, axis=1)


def strain_energy_ho(data: LagrangeElementData, qe: np.ndarray) -> np.ndarray:
    """Strain energy per element [ne] (J)."""
    gam, kappa = element_strains_ho(data, qe)
    dens = data.EA[:, None] * gam[..., 0] ** 2 + data.GA[:, None] * gam[..., 1] ** 2
    dens = dens + data.EI[:, None] * kappa**2
    return 0.5 * np.sum(data.weight * dens, axis=1)


def consistent_mass_ho(data: LagrangeElementData) -> np.ndarray:
    """Consistent element mass matrices [ne, nd, nd] (p+1-point Gauss rule: exact for straight elements)."""
    ne, nd = data.dofs.shape
    base = np.einsum("eg,ga,gb->eab", data.mass_weight, data.mass_N, data.mass_N)  # ∫ N_a N_b ds
    Me = np.zeros((ne, nd, nd))
    for comp, rho in ((0, data.rhoA), (1, data.rhoA), (2, data.rhoI)):
        Me[:, comp::3, comp::3] = rho[:, None, None] * base
    return Me
