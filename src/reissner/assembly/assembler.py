"""Shared assembly: turns a :class:`~reissner.model.Model` into arrays every integrator works on.

Global dofs follow ``Model.node_dofs`` (node by node; hinged nodes share x and y). Integrators solve for the
free dofs only; constrained dofs — fixed ones and those with prescribed motion — take the values of
:meth:`Assembly.constrained_values`, and their reactions are reported. The consistent mass matrix is constant
in 2D. Gravity is a constant dead load whose potential is part of the total energy.

Higher-order elements (members of ``order`` 2 or 3) form extra element groups
(:class:`~reissner.elements.higher_order.LagrangeElementData`, one per order) beside the linear one
(``elements``, order-1 segments only). With them, element matrices — ``tangent`` of the force outputs and
``element_mass`` — are flat arrays, the concatenation of the groups' ``Ke.ravel()`` (linear group first) that
``system.assemble`` takes; ``stress``/``dstrain`` and ``resultants`` are per model segment [n_segments, 3]:
a segment of an order-p element reports the Gauss point it contains (p segments, p points). A model without
higher-order members takes exactly the linear path (same arrays, same compiled kernels).

Springs (``Model.add_spring``) are element groups too (:class:`~reissner.elements.spring.SpringData`,
grounded springs on one dof, then springs between two dofs), after the beam groups in the flat layout; they
carry no mass and no segment. ``grouped`` says whether the model takes the grouped path (higher-order
elements or springs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from reissner.elements.energy_decaying2_numba import ed2_element_block
from reissner.elements.energy_momentum import EMForce
from reissner.elements.energy_momentum_numba import em_force_compiled_full
from reissner.elements.higher_order import (
    LagrangeElementData,
    consistent_mass_ho,
    element_strains_ho,
    strain_energy_ho,
)
from reissner.elements.lagrange_numba import algorithmic_force_ho_compiled
from reissner.elements.linear import (
    AlgorithmicForce,
    ElementData,
    consistent_mass,
    element_strains,
    strain_energy,
)
from reissner.elements.linear_numba import algorithmic_force_compiled, element_properties
from reissner.elements.spring import SpringData, spring_dissipation, spring_energy, spring_force
from reissner.model.model import Model
from reissner.solvers.linear import LinearSystem

if TYPE_CHECKING:  # pragma: no cover
    import scipy.sparse

__all__ = ["Assembly", "ElementFunctions", "GroupedForce"]


class ElementFunctions:
    """The element forces and tangents the vectorised operators evaluate: the compiled kernels, all elements
    of a group per call. Every vectorised step (:meth:`Assembly.algorithmic`, :meth:`Assembly.internal`,
    the energy–momentum and second-order energy-decaying residuals) calls its elements through the
    assembly's ``element_functions``, one place, so that the tests can put their numpy transcriptions
    (``tests/oracle``) in its stead; ``compiled`` False then keeps such an assembly off the compiled loop.
    Element configurations qa, qb, qn [ne, k] have the element axis first."""

    #: True: the compiled loop evaluates the same elements (its kernels are compiled), so it may run instead
    compiled = True

    def __init__(self, assembly: Assembly):
        self.elements = assembly.elements
        self.props = assembly._props  # [ne, 7] (linear_numba.element_properties)

    def linear(
        self, qa: np.ndarray, qb: np.ndarray, alpha: float, s: float, tangent: bool
    ) -> AlgorithmicForce:
        """Algorithmic force of the linear elements between qa and qb [ne, 6], tangent along (s δ, δ)."""
        return algorithmic_force_compiled(self.props, qa, qb, alpha, s, tangent)

    def lagrange(
        self,
        group: LagrangeElementData,
        qa: np.ndarray,
        qb: np.ndarray,
        alpha: float,
        s: float,
        tangent: bool,
    ) -> AlgorithmicForce:
        """Algorithmic force of one higher-order group between qa and qb [ne, 3(p+1)]."""
        return algorithmic_force_ho_compiled(group, qa, qb, alpha, s, tangent)

    def energy_momentum(self, qe: np.ndarray, xe: np.ndarray, tangent: bool) -> EMForce:
        """Energy–momentum force of the linear elements from qe with the unknowns xe = (Δr₁, w₁, Δr₂, w₂)
        [ne, 6] and its tangent ∂f/∂x_e."""
        return em_force_compiled_full(self.props, qe, xe, tangent)

    def energy_decaying2(self, qn: np.ndarray, qa: np.ndarray, qb: np.ndarray, alpha: float, tangent: bool):
        """The second-order energy-decaying element block of the stages qn → qa → qb [ne, 6]: (fa, fb [ne, 6],
        K [ne, 12, 12] or None, stress_a, stress_b, δS [ne, 3])
        (:func:`~reissner.elements.energy_decaying2_numba.ed2_element_block`)."""
        return ed2_element_block(self.props, qn, qa, qb, alpha, tangent)


@dataclass
class GroupedForce:
    """Force output of a model with higher-order groups. tangent: flat element matrices (module docstring)
    or None; stress [n_segments, 3] (N_alg, Q_alg, M_alg) and dstrain [n_segments, 3] per segment; parts: the
    per-group :class:`AlgorithmicForce` outputs (linear group first); springs: the spring groups'
    :class:`~reissner.elements.spring.SpringForce` outputs."""

    tangent: np.ndarray | None
    stress: np.ndarray
    dstrain: np.ndarray
    parts: list
    springs: list


class Assembly:
    """Arrays and operators of one model.

    Attributes: elements (:class:`ElementData`); n_dofs; free [nf] and fixed global dof indices;
    mass (scipy CSR [n_dofs, n_dofs], kg and kg m²); system (:class:`LinearSystem` on the free dofs);
    length_scale (m) for convergence tests; element_functions
    (:class:`ElementFunctions`) the compiled element forces the vectorised operators call.
    """

    def __init__(self, model: Model, solver: str = "auto"):
        model.validate()
        self.model = model
        secs = model.element_sections
        get = lambda name: np.array([getattr(s, name) for s in secs])  # noqa: E731
        self.node_dofs = model.node_dofs
        self.has_higher_order = model.has_higher_order
        conn, th0 = model.connectivity, model.element_theta0
        #: model segment index of each linear element [ne_lin]
        self.linear_segments = np.flatnonzero(model.element_order == 1)
        if self.has_higher_order:
            conn, th0 = conn[self.linear_segments], th0[self.linear_segments]
            secs = [secs[e] for e in self.linear_segments]
        self.elements = ElementData.from_arrays(
            model.reference_positions,
            conn,
            th0,
            get("EA"),
            get("GA"),
            get("EI"),
            get("rhoA"),
            get("rhoI"),
            node_dofs=self.node_dofs,
        )
        self._lin_conn = conn
        #: higher-order groups (:class:`LagrangeElementData`, one per order) and their segments [ne_g, p]
        self.groups, self.group_segments = [], []
        for grp in model.higher_order_groups():
            gget = lambda name, g=grp: np.array([getattr(s, name) for s in g.sections])  # noqa: E731
            self.groups.append(
                LagrangeElementData.from_arrays(
                    grp.order,
                    model.reference_positions,
                    grp.conn,
                    grp.theta0,
                    gget("EA"),
                    gget("GA"),
                    gget("EI"),
                    gget("rhoA"),
                    gget("rhoI"),
                    node_dofs=self.node_dofs,
                )
            )
            self.group_segments.append(grp.segments)
        self.q0, _ = model.initial_state()
        #: spring groups (grounded, then between two dofs), without the empty ones
        self.spring_groups = [
            SpringData.from_table(d, k, self.q0) for d, k in model.spring_table() if d.shape[0]
        ]
        self.has_springs = bool(self.spring_groups)
        #: True when element matrices take the flat multi-group layout (higher-order elements or springs)
        self.grouped = self.has_higher_order or self.has_springs
        self._props = element_properties(self.elements)
        self.element_functions = ElementFunctions(self)
        self.n_nodes = model.n_nodes
        self.n_dofs = model.n_dofs
        self.fixed = model.fixed_dofs
        self.prescribed = model.prescribed_dofs
        self.constrained = np.union1d(self.fixed, self.prescribed)
        is_free = np.ones(self.n_dofs, dtype=bool)
        is_free[self.constrained] = False
        self.free = np.flatnonzero(is_free)
        self.free_index = np.full(self.n_dofs, -1, dtype=np.int64)
        self.free_index[self.free] = np.arange(self.free.size)
        if self.free.size == 0:
            raise ValueError("every degree of freedom is fixed: nothing to solve for")

        dofs = self.elements.dofs
        self.element_mass = consistent_mass(self.elements)
        self.point_mass = model.point_masses
        rows = np.repeat(dofs, 6, axis=1).ravel()
        cols = np.tile(dofs, (1, 6)).ravel()
        #: element mass matrices per group (linear first), each [ne_g, k, k]
        self.group_mass = [self.element_mass] + [consistent_mass_ho(g) for g in self.groups]
        if self.grouped:
            rows, cols = self.element_pairs()
            no_mass = [np.zeros(sp.stiffness_matrix.size) for sp in self.spring_groups]
            self.element_mass = np.concatenate([Me.ravel() for Me in self.group_mass] + no_mass)
        import scipy.sparse  # here, not at import: `reissner check` imports this module and needs no scipy

        self.mass = scipy.sparse.coo_matrix(
            (self.element_mass.ravel(), (rows, cols)), shape=(self.n_dofs, self.n_dofs)
        ).tocsr() + scipy.sparse.diags(self.point_mass)

        tables = [self.free_index[d] for d in self._group_dofs()]
        self.system = LinearSystem(tables if self.grouped else tables[0], self.free.size, method=solver)
        self.mass_storage = self.system.assemble(self.element_mass, self.point_mass[self.free])

        # Loads: a dense (n_loads, n_dofs) table of components, scaled by each load's time function.
        nd = self.node_dofs
        conn = model.connectivity
        rows, self._time_functions = [], []
        for load in model.loads:
            row = np.zeros(self.n_dofs)
            row[nd[load.node]] += load.components
            rows.append(row)
            self._time_functions.append(load.time_function)
        lin_of_seg = np.full(model.n_elements, -1, dtype=np.int64)
        lin_of_seg[self.linear_segments] = np.arange(self.linear_segments.size)
        conn = self._lin_conn
        for load in model.distributed_loads:
            row = np.zeros(self.n_dofs)
            segs = model.member(load.member).elements
            for e in lin_of_seg[list(segs)]:
                if e < 0:
                    continue
                half = 0.5 * self.elements.length[e] * np.asarray(load.components)
                for n in conn[e]:
                    row[nd[n, 0:2]] += half
            for g, gs in zip(self.groups, self.group_segments, strict=True):
                on = np.isin(gs[:, 0], segs)
                for k in range(2):  # consistent nodal forces q ∫N_a ds
                    np.add.at(row, g.dofs[on, k::3], self._shape_integrals(g)[on] * load.components[k])
            rows.append(row)
            self._time_functions.append(load.time_function)
        self._load_table = np.array(rows).reshape(len(rows), self.n_dofs)
        # Gravity: consistent nodal forces ρA L g/2 per element end, plus m g on point masses.
        g = np.asarray(model.gravity)
        self.gravity_force = np.zeros(self.n_dofs)
        if np.any(g != 0.0):
            e = self.elements
            half_mass = 0.5 * e.rhoA * e.length
            for k in range(2):
                for end in range(2):
                    np.add.at(self.gravity_force, nd[conn[:, end], k], half_mass * g[k])
                np.add.at(self.gravity_force, nd[:, k], model.point_mass_table[:, 0] * g[k])
                for grp in self.groups:  # ρA g ∫N_a ds
                    w = grp.rhoA[:, None] * self._shape_integrals(grp)
                    np.add.at(self.gravity_force, grp.dofs[:, k::3], w * g[k])
        self._prescribed_motion = [(p.value, p.time_function) for p in model.prescribed]
        # Follower loads: dofs (x, y, θ) of each loaded node, reference components, and the storage
        # positions of their tangent entries ∂(F_x, F_y)/∂θ in the free-dof matrix.
        fol = model.follower_loads
        self.has_follower_loads = bool(fol)
        self._fol_dofs = nd[[f.node for f in fol]].reshape(-1, 3)
        self._fol_F0 = np.array([f.components for f in fol], dtype=float).reshape(-1, 2)
        self._fol_tf = [f.time_function for f in fol]
        fi = self.free_index[self._fol_dofs]
        rows, cols, which = [], [], []
        for i in range(len(fol)):
            for k in range(2):
                if fi[i, k] >= 0 and fi[i, 2] >= 0:
                    rows.append(fi[i, k])
                    cols.append(fi[i, 2])
                    which.append((i, k))
        self._fol_which = np.array(which, dtype=np.int64).reshape(-1, 2)
        self._fol_pos = (
            self.system.positions(np.array(rows, dtype=np.int64), np.array(cols, dtype=np.int64))
            if rows
            else np.zeros(0, dtype=np.int64)
        )
        self._point_table = model.point_mass_table

        xy = model.reference_positions
        span = float(np.ptp(xy, axis=0).max()) if xy.shape[0] > 1 else 0.0
        e = self.elements if not self.has_higher_order else self._segment_properties()
        self.length_scale = max(span, float(e.length.max()))

    def _group_dofs(self) -> list[np.ndarray]:
        """Global dof tables of all element groups in the flat layout: linear, higher-order, springs
        [ne_g, k]."""
        return self._mass_group_dofs() + [sp.dofs for sp in self.spring_groups]

    def _mass_group_dofs(self) -> list[np.ndarray]:
        """Global dof tables of the beam element groups (those with mass, ``group_mass``), linear first."""
        return [self.elements.dofs] + [g.dofs for g in self.groups]

    def element_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """Global (row, column) dof of every entry of the element matrices, in the layout of ``tangent`` and
        ``element_mass`` (flattened)."""
        rows = [np.repeat(d, d.shape[1], axis=1).ravel() for d in self._group_dofs()]
        cols = [np.tile(d, (1, d.shape[1])).ravel() for d in self._group_dofs()]
        return np.concatenate(rows), np.concatenate(cols)

    def global_matrix(self, Ke: np.ndarray) -> scipy.sparse.csr_matrix:
        """Sparse [n_dofs, n_dofs] sum of element matrices in the layout of ``tangent``."""
        import scipy.sparse

        rows, cols = self.element_pairs()
        return scipy.sparse.coo_matrix((Ke.reshape(-1), (rows, cols)), shape=(self.n_dofs,) * 2).tocsr()

    @staticmethod
    def _shape_integrals(g: LagrangeElementData) -> np.ndarray:
        """∫ N_a ds per element node [ne, p+1] (m), with the mass rule."""
        return g.mass_weight @ g.mass_N

    def _segment_properties(self):
        """Per model segment: length (m), EA, GA (N), EI (N m²), as a namespace."""
        from types import SimpleNamespace

        m = self.model
        xy, conn = m.reference_positions, m.connectivity
        secs = m.element_sections
        arr = lambda name: np.array([getattr(s, name) for s in secs])  # noqa: E731
        length = np.hypot(*(xy[conn[:, 1]] - xy[conn[:, 0]]).T)
        return SimpleNamespace(length=length, EA=arr("EA"), GA=arr("GA"), EI=arr("EI"))

    def require_linear_elements(self, scheme: str) -> None:
        """Raise ValueError if the model has higher-order elements (schemes derived for 2-node beam
        elements only)."""
        if self.has_higher_order:
            orders = sorted({g.order for g in self.groups})
            raise ValueError(
                f"{scheme} is derived for 2-node (order 1) elements only, but the model has members of order "
                f"{orders}; use order = 1 members, or a scheme that supports higher-order elements "
                "(energy-conserving, energy-decaying, midpoint, trapezoidal, Newmark/HHT/generalized-alpha)"
            )

    def absolute_force(self, out, q: np.ndarray | None = None) -> np.ndarray:
        """Σ over the elements and springs of the absolute values of their force terms at each dof
        [n_dofs], for an element output of :meth:`algorithmic` or :meth:`internal`: the scale of the
        round-off of the force assembled from them (:func:`reissner.solvers.newton.round_off`). With the
        configuration q [n_dofs] of a step whose unknowns are the positions, the linear elements' strains'
        terms too: their strains come from positions resolved to ε|x|, (EA + GA)(|x_a| + |x_b|)/L on the
        forces, EI(|θ_a| + |θ_b|)/L plus ½L times that on the moments (the higher-order elements count
        their force terms only)."""
        if not isinstance(out, GroupedForce):
            a = np.bincount(
                self.elements.dofs.ravel(), weights=np.abs(out.force).ravel(), minlength=self.n_dofs
            )
        else:
            a = np.zeros(self.n_dofs)
            for d, o in zip(self._group_dofs(), out.parts + out.springs, strict=True):
                a += np.bincount(d.ravel(), weights=np.abs(o.force).ravel(), minlength=self.n_dofs)
        if q is not None:
            a += self.position_terms(q)
        return a

    def position_terms(self, q: np.ndarray) -> np.ndarray:
        """The linear elements' strain terms and the springs' displacement terms at each dof [n_dofs] in
        configuration q [n_dofs] when they are formed from the positions (:meth:`absolute_force`)."""
        e = self.elements
        x = np.abs(q[e.dofs])
        st = (e.EA + e.GA) * (x[:, 0] + x[:, 1] + x[:, 3] + x[:, 4]) / e.length
        sr = e.EI * (x[:, 2] + x[:, 5]) / e.length + 0.5 * e.length * st
        terms = np.stack([st, st, sr, st, st, sr], axis=1)
        a = np.bincount(e.dofs.ravel(), weights=terms.ravel(), minlength=self.n_dofs)
        for sp in self.spring_groups:  # a spring's u = q − reference from positions resolved to ε|q|
            k = np.abs(sp.stiffness_matrix[:, 0, 0])
            t = k * np.abs(q[sp.dofs]).sum(axis=1)
            a += np.bincount(sp.dofs.ravel(), weights=np.repeat(t, sp.dofs.shape[1]), minlength=self.n_dofs)
        return a

    @property
    def mass_abs(self) -> scipy.sparse.csr_matrix:
        """|M| entrywise [n_dofs, n_dofs]: ``mass_abs @ |v|`` sums the absolute values of the terms of M v."""
        m = self.__dict__.get("_mass_abs")
        if m is None:
            m = self._mass_abs = abs(self.mass).tocsr()
        return m

    # ---------------------------------------------------------------------------------- loads
    def external_force(self, t: float, side: int = 0) -> np.ndarray:
        """Dead loads at time t (s) [n_dofs] (N, N m): nodal, distributed and gravity; at a jump of a time
        function the mean of its one-sided limits (side 0), or the limit from the left (side −1) or the
        right (side +1) (:class:`~reissner.model.timefunctions.TimeFunction`)."""
        if not self._time_functions:
            return self.gravity_force.copy()
        factors = np.array([float(tf.limit(t, side)) for tf in self._time_functions])
        return factors @ self._load_table + self.gravity_force

    def follower_force(self, t: float | None, q: np.ndarray, side: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Follower forces at time t (None: time functions ignored; ``side`` as in :meth:`external_force`)
        in configuration q: (f [n_dofs], ∂F/∂θ [n_follower, 2])."""
        f = np.zeros(self.n_dofs)
        if not self.has_follower_loads:
            return f, np.zeros((0, 2))
        scale = np.array([1.0 if t is None else float(tf.limit(t, side)) for tf in self._fol_tf])
        th = q[self._fol_dofs[:, 2]]
        c, s = np.cos(th), np.sin(th)
        F0 = self._fol_F0 * scale[:, None]
        F = np.column_stack([c * F0[:, 0] - s * F0[:, 1], s * F0[:, 0] + c * F0[:, 1]])
        np.add.at(f, self._fol_dofs[:, 0], F[:, 0])
        np.add.at(f, self._fol_dofs[:, 1], F[:, 1])
        dF = np.column_stack([-F[:, 1], F[:, 0]])  # R(θ) J F0 = J F
        return f, dF

    def add_follower_tangent(self, storage: np.ndarray, dF: np.ndarray, weight: float) -> None:
        """Add −weight·∂F/∂θ to the matrix ``storage`` (the residual carries −f_ext)."""
        if self._fol_pos.size:  # subtract.at: several loads on one node share positions
            np.subtract.at(storage, self._fol_pos, weight * dF[self._fol_which[:, 0], self._fol_which[:, 1]])

    def reference_load(self) -> np.ndarray:
        """Sum of all loads with their time functions ignored, plus gravity [n_dofs] (static analysis)."""
        return self._load_table.sum(axis=0) + self.gravity_force

    def constrained_values(self, t: float) -> np.ndarray:
        """Values of the constrained dofs at time t [n_constrained] (order of ``constrained``)."""
        q = self.q0.copy()
        for dof, (value, tf) in zip(self.prescribed, self._prescribed_motion, strict=True):
            q[dof] += value * float(tf(t))
        return q[self.constrained]

    def gravity_potential(self, q: np.ndarray) -> float:
        """Potential energy of gravity relative to the reference configuration (J)."""
        return -float(self.gravity_force @ (q - self.q0))

    def nodal(self, q: np.ndarray) -> np.ndarray:
        """Nodal view [..., n_nodes, 3] (x, y, θ per node) of global vectors q [..., n_dofs]."""
        return q[..., self.node_dofs]

    def nodal_forces(self, f: np.ndarray) -> np.ndarray:
        """Nodal view [..., n_nodes, 3] of global force vectors f [..., n_dofs]: a dof shared by hinged
        nodes is reported at the first of them (so that the nodal values sum to the global ones)."""
        out = f[..., self.node_dofs]
        repeated = getattr(self, "_repeated_dofs", None)
        if repeated is None:  # built once: np.unique per call cost 5 µs of a 40 µs P1 step at N = 10
            first = np.zeros(self.node_dofs.shape, dtype=bool)
            _, idx = np.unique(self.node_dofs.ravel(), return_index=True)
            first.ravel()[idx] = True
            repeated = self._repeated_dofs = ~first
        out[..., repeated] = 0.0
        return out

    # ---------------------------------------------------------------------------------- forces
    def gather(self, q: np.ndarray) -> np.ndarray:
        """Element dof values [ne, 6] of a global vector q [n_dofs]."""
        return q[self.elements.dofs]

    def scatter(self, fe: np.ndarray) -> np.ndarray:
        """Global vector [n_dofs] from element vectors fe [ne, 6]."""
        return np.bincount(self.elements.dofs.ravel(), weights=fe.ravel(), minlength=self.n_dofs)

    def algorithmic(self, qa: np.ndarray, qb: np.ndarray, alpha: float = 0.0, tangent: bool = True):
        """Energy-consistent force between global configurations qa, qb [n_dofs] and its element tangent
        ∂f/∂q_b; returns (f [n_dofs], element output :class:`AlgorithmicForce`)."""
        out = self.element_functions.linear(self.gather(qa), self.gather(qb), alpha, 0.0, tangent)
        if self.grouped:
            return self._with_groups(out, qa, qb, alpha, 0.0, tangent)
        return self.scatter(out.force), out

    def internal(self, q: np.ndarray, tangent: bool = True) -> tuple[np.ndarray, AlgorithmicForce]:
        """Internal force f_int(q) [n_dofs] and the element output with the static tangent ∂f_int/∂q."""
        qe = self.gather(q)
        out = self.element_functions.linear(qe, qe, 0.0, 1.0, tangent)
        if self.grouped:
            return self._with_groups(out, q, q, 0.0, 1.0, tangent)
        return self.scatter(out.force), out

    def _with_groups(self, out_lin, qa, qb, alpha, s, tangent) -> tuple[np.ndarray, GroupedForce]:
        f = self.scatter(out_lin.force).astype(float)  # (bincount of no elements is an int array)
        parts = [out_lin]
        nseg = self.model.n_elements
        stress, dstrain = np.empty((nseg, 3)), np.empty((nseg, 3))
        stress[self.linear_segments] = out_lin.stress
        dstrain[self.linear_segments] = out_lin.dstrain
        for g, segs in zip(self.groups, self.group_segments, strict=True):
            o = self.element_functions.lagrange(g, qa[g.dofs], qb[g.dofs], alpha, s, tangent)
            f += np.bincount(g.dofs.ravel(), weights=o.force.ravel(), minlength=self.n_dofs)
            stress[segs.ravel()] = o.stress.reshape(-1, 3)
            dstrain[segs.ravel()] = o.dstrain.reshape(-1, 3)
            parts.append(o)
        springs = []
        for sp in self.spring_groups:
            o = spring_force(sp, qa[sp.dofs], qb[sp.dofs], alpha, s, tangent)
            f += np.bincount(sp.dofs.ravel(), weights=o.force.ravel(), minlength=self.n_dofs)
            springs.append(o)
        K = np.concatenate([o.tangent.ravel() for o in parts + springs]) if tangent else None
        return f, GroupedForce(K, stress, dstrain, parts, springs)

    # ---------------------------------------------------------------------------------- measures
    def strain_energy(self, q: np.ndarray) -> float:
        """Total strain energy (J) of the elements and the springs."""
        V = float(strain_energy(self.elements, self.gather(q)).sum())
        for g in self.groups:
            V += float(strain_energy_ho(g, q[g.dofs]).sum())
        for sp in self.spring_groups:
            V += float(spring_energy(sp, q[sp.dofs]).sum())
        return V

    def kinetic_energy(self, v: np.ndarray) -> float:
        """½ vᵀ M v (J)."""
        return 0.5 * float(v @ (self.mass @ v))

    def momenta(self, q: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
        """Linear momentum (Px, Py) (kg m/s) and angular momentum about the origin (kg m²/s), with the
        consistent mass: per element H_e = Σ_ab M_ab (r_a × v_b) + Σ_ab M^θ_ab ω_b, plus point masses."""
        px = py = H = 0.0
        for dofs, Me in zip(self._mass_group_dofs(), self.group_mass, strict=True):
            qe, ve = q[dofs], v[dofs]
            mt = Me[:, 0::3, 0::3]  # [ne, k/3, k/3] translational blocks (node a, node b)
            mr = Me[:, 2::3, 2::3]
            px_e = np.einsum("eab,eb->ea", mt, ve[:, 0::3])
            py_e = np.einsum("eab,eb->ea", mt, ve[:, 1::3])
            H += np.sum(qe[:, 0::3] * py_e - qe[:, 1::3] * px_e) + np.einsum("eab,eb->", mr, ve[:, 2::3])
            px += px_e.sum()
            py += py_e.sum()
        qn, vn = self.nodal(q), self.nodal(v)
        m, j = self._point_table[:, 0], self._point_table[:, 1]
        px = px + m @ vn[:, 0]
        py = py + m @ vn[:, 1]
        H += m @ (qn[:, 0] * vn[:, 1] - qn[:, 1] * vn[:, 0]) + j @ vn[:, 2]
        return float(px), float(py), float(H)

    def resultants(self, q: np.ndarray) -> np.ndarray:
        """Material stress resultants (N, Q, M) of configuration q at each segment's Gauss point
        [n_segments, 3] (a linear element's one point; for an order-p element, the Gauss point inside each
        of its p segments)."""
        gam, kappa = element_strains(self.elements, self.gather(q))
        e = self.elements
        lin = np.column_stack([e.EA * gam[:, 0], e.GA * gam[:, 1], e.EI * kappa])
        if not self.has_higher_order:
            return lin
        out = np.empty((self.model.n_elements, 3))
        out[self.linear_segments] = lin
        for g, segs in zip(self.groups, self.group_segments, strict=True):
            gam, kappa = element_strains_ho(g, q[g.dofs])
            C = (g.EA[:, None] * gam[..., 0], g.GA[:, None] * gam[..., 1], g.EI[:, None] * kappa)
            res = np.stack(C, axis=-1)
            out[segs.ravel()] = res.reshape(-1, 3)
        return out

    def dissipation_alpha(self, out: AlgorithmicForce, alpha: float) -> float:
        """α Σ_e L_e (ΔΓᵀ C ΔΓ + EI Δκ²) (+ α Σ ΔuᵀKΔu of the springs) from an algorithmic-force
        output (J)."""
        if alpha == 0.0:
            return 0.0
        if isinstance(out, GroupedForce):
            total = 0.0
            for g, o in zip([self.elements, *self.groups], out.parts, strict=True):
                w = g.length[:, None] if g is self.elements else g.weight  # [ne, ng] (m)
                d = o.dstrain.reshape(w.shape + (3,))
                dens = g.EA[:, None] * d[..., 0] ** 2 + g.GA[:, None] * d[..., 1] ** 2
                total += float(np.sum(w * (dens + g.EI[:, None] * d[..., 2] ** 2)))
            for sp, o in zip(self.spring_groups, out.springs, strict=True):
                total += spring_dissipation(sp, o.dstrain, 1.0)
            return alpha * total
        e, d = self.elements, out.dstrain
        return float(
            alpha * np.sum(e.length * (e.EA * d[:, 0] ** 2 + e.GA * d[:, 1] ** 2 + e.EI * d[:, 2] ** 2))
        )
