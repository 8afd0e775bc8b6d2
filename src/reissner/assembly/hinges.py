"""The forces a hinge transmits and the forces at the supports, for the output.

A hinge (``Model.add_hinge(node, other)``) makes ``other`` share the translational dofs of ``node``; its
rotation stays its own, so no moment passes (a hinge has no moment output, by construction). The force
the hinge transmits is the force the pin exerts on the side of ``other``: the sum, at the shared x and y,
of the step residual contributions (inertia + internal − external, in the scheme's algorithmic sense, as
the scheme forms its support reactions) of everything attached to node ``other`` — its elements, and the
point masses, nodal, follower loads and springs given at that node. By the balance of the side, for a
side attached to the rest through the hinge alone it equals the side's discrete momentum change per step
over Δt minus the external forces on it.

It is computed on the **split model** (:class:`HingeSplit`): the model with its hinges removed, so that
node ``other`` has translational dofs of its own ("shadow" dofs), evaluated at the step's converged
state. Its dofs map to the original ones (``idx``); its free dofs are those whose original is free (the
shadows included), its constrained dofs those whose original is constrained plus every shadow, so that the
scheme's own reaction formula, which it applies to the constrained dofs, yields the side's residual at
the shadows. The Newton system is not touched: the compiled path re-evaluates the converged step with
the scheme's kernels on the split :class:`~reissner.assembly.compiled.CompiledModel`
(:func:`reissner.solvers.driver.hinge_pass`), the vectorised path with the scheme's vectorised residual
on the split :class:`~reissner.assembly.assembler.Assembly` (``Integrator.reactions_at``).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from reissner.assembly.assembler import Assembly
from reissner.model.model import DOF_NAMES

__all__ = ["HingeSplit", "hinge_split", "support_table", "support_forces"]


class _SplitAssembly(Assembly):
    """An :class:`Assembly` of the split model whose free and constrained dofs follow the original model
    (:class:`HingeSplit`); constrained values are the original's (shadows of free dofs: the reference)."""

    def _setup_split(self, original: Assembly, idx: np.ndarray, free: np.ndarray, constrained: np.ndarray):
        self._original = original
        self._idx = idx
        self.free = free
        self.constrained = constrained
        self.free_index = np.full(self.n_dofs, -1, dtype=np.int64)
        self.free_index[free] = np.arange(free.size)
        self.element_functions = _element_functions_like(original.element_functions, self)

    def constrained_values(self, t: float) -> np.ndarray:
        o = self._original
        q = o.q0.copy()
        q[o.constrained] = o.constrained_values(t)
        return q[self._idx[self.constrained]]


def _element_functions_like(ef, assembly: Assembly):
    """The element functions of ``assembly`` of the same kind as ``ef`` (the tests' numpy ones, or the
    compiled ones)."""
    try:
        return type(ef)(assembly)
    except TypeError:  # pragma: no cover - a kind that does not take an assembly
        return ef


@dataclass(frozen=True)
class HingeSplit:
    """The split model of an assembly with hinges (module docstring).

    assembly: the split :class:`Assembly` (n_s dofs); idx [n_s] the original dof of each split dof;
    shadow [n_hinges, 2] the split x, y dofs of each hinge's ``other`` node; free [nf_s], constrained
    [nc_s] the split free and constrained dofs (shadows in both when their original is free); cmap [nc_s]
    the position in the original ``constrained`` of each split constrained dof (−1: a shadow of a free dof);
    nodes [n_hinges, 2] (node, other) of each hinge."""

    assembly: Assembly
    idx: np.ndarray
    shadow: np.ndarray
    free: np.ndarray
    constrained: np.ndarray
    cmap: np.ndarray
    nodes: np.ndarray

    def expand(self, x: np.ndarray) -> np.ndarray:
        """A vector over the original dofs [n_dofs] as one over the split dofs [n_s]."""
        return np.asarray(x)[self.idx]

    def expand_unknowns(self, original: Assembly, x: np.ndarray) -> np.ndarray:
        """The vectorised step's unknowns x [k·nf] (k per free dof, interleaved) on the split free dofs."""
        nf = original.free.size
        k = x.size // nf
        return np.asarray(x).reshape(nf, k)[original.free_index[self.idx[self.free]]].ravel()


def hinge_split(assembly: Assembly) -> HingeSplit | None:
    """The :class:`HingeSplit` of ``assembly`` (built once), or None for a model without hinges."""
    cached = assembly.__dict__.get("_hinge_split", False)
    if cached is not False:
        return cached
    model = assembly.model
    split = None
    if model.hinges:
        split = _build_split(assembly)
    assembly.__dict__["_hinge_split"] = split
    return split


def _build_split(assembly: Assembly) -> HingeSplit:
    model = assembly.model
    unhinged = copy.copy(model)
    unhinged._hinges = []
    unhinged._v0 = {}  # initial velocities play no part; hinged nodes' ones may not be copies
    nd_o = model.node_dofs
    nd_s = unhinged.node_dofs  # 3 per node
    n_s = unhinged.n_dofs
    idx = np.empty(n_s, dtype=np.int64)
    idx[nd_s.ravel()] = nd_o.ravel()
    nodes = np.array(model.hinges, dtype=np.int64).reshape(-1, 2)
    shadow = nd_s[nodes[:, 1], 0:2].copy()
    is_free = np.zeros(assembly.n_dofs, dtype=bool)
    is_free[assembly.free] = True
    free = np.flatnonzero(is_free[idx])
    con_o = np.full(assembly.n_dofs, -1, dtype=np.int64)
    con_o[assembly.constrained] = np.arange(assembly.constrained.size)
    constrained = np.union1d(np.flatnonzero(~is_free[idx]), shadow.ravel())
    cmap = con_o[idx[constrained]]
    asm = _SplitAssembly(unhinged, solver="sparse" if assembly.system.method != "banded" else "auto")
    asm._setup_split(assembly, idx, free, constrained)
    return HingeSplit(asm, idx, shadow, free, constrained, cmap, nodes)


# ------------------------------------------------------------------------------------------ supports
def support_table(model) -> list[dict]:
    """One entry per supported node (a node with a fixed or prescribed dof), in node order: ``name``
    (``Model.support_name``), ``node``, ``dofs`` (the constrained ones among "x", "y", "theta"),
    ``moment`` (True when θ is constrained: a clamp, which transmits a moment)."""
    dofs: dict[int, set[int]] = {}
    for n, ks in model._fixed.items():
        dofs.setdefault(int(n), set()).update(ks)
    for p in model.prescribed:
        dofs.setdefault(int(p.node), set()).add(DOF_NAMES.index(p.dof))
    return [
        {
            "name": model.support_name(n),
            "node": n,
            "dofs": [DOF_NAMES[k] for k in sorted(ks)],
            "moment": 2 in ks,
        }
        for n, ks in sorted(dofs.items())
    ]


def support_forces(assembly: Assembly, reactions: np.ndarray | None) -> np.ndarray:
    """The force (x, y) (N) and moment (N m) each support of :func:`support_table` exerts on the
    structure [..., n_supports, 3]: the scheme's reactions [..., n_dofs] on its constrained dofs; NaN on the
    dofs it does not constrain (a pin has no moment), and everywhere [n_supports, 3] when ``reactions`` is
    None."""
    table = _supports(assembly)
    if reactions is None:
        return np.full((len(table), 3), np.nan)
    out = np.full((*np.shape(reactions)[:-1], len(table), 3), np.nan)
    for i, (node, ks) in enumerate(table):
        for k in ks:
            out[..., i, k] = reactions[..., assembly.node_dofs[node, k]]
    return out


def _supports(assembly: Assembly) -> list[tuple[int, list[int]]]:
    cached = assembly.__dict__.get("_support_rows")
    if cached is None:
        cached = [(s["node"], [DOF_NAMES.index(d) for d in s["dofs"]]) for s in support_table(assembly.model)]
        assembly.__dict__["_support_rows"] = cached
    return cached
