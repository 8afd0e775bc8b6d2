"""The tests' oracle: numpy transcriptions of the element forces and tangents, which the library evaluates
with compiled kernels only (``reissner.elements.*_numba``). Imported by tests alone.

- :mod:`oracle.linear`: the two-node element's algorithmic force and tangent (EC, ED, Gams, static).
- :mod:`oracle.higher_order`: the Lagrange elements' (orders 1–3).
- :mod:`oracle.energy_momentum`: the energy–momentum element's (takes complex unknowns: complex steps).
- :mod:`oracle.energy_decaying2`: the second-order energy-decaying element block.

:func:`reference_assembly` gives an :class:`~reissner.assembly.Assembly` whose vectorised operators and
steps run these numpy elements: the compiled-against-reference tests compare a compiled step with the
vectorised step on it.
"""

from __future__ import annotations

from oracle.energy_decaying2 import ed2_element_block
from oracle.energy_momentum import em_force
from oracle.higher_order import algorithmic_force_ho
from oracle.linear import algorithmic_force
from reissner.assembly import Assembly
from reissner.assembly.assembler import ElementFunctions
from reissner.model import Model

__all__ = ["OracleElements", "reference_assembly"]


class OracleElements(ElementFunctions):
    """:class:`~reissner.assembly.assembler.ElementFunctions` with the numpy elements of this package.
    ``compiled`` is False: the compiled loop (which has the compiled elements built in) does not run on an
    assembly that carries these, so its steps are the vectorised ones."""

    compiled = False

    def linear(self, qa, qb, alpha, s, tangent):
        return algorithmic_force(self.elements, qa, qb, alpha, s, tangent)

    def lagrange(self, group, qa, qb, alpha, s, tangent):
        return algorithmic_force_ho(group, qa, qb, alpha, s, tangent)

    def energy_momentum(self, qe, xe, tangent):
        return em_force(self.elements, qe, xe, tangent)

    def energy_decaying2(self, qn, qa, qb, alpha, tangent):
        return ed2_element_block(self.elements, qn, qa, qb, alpha, tangent)


def reference_assembly(model: Model, **kwargs) -> Assembly:
    """``Assembly(model, **kwargs)`` whose element functions are the numpy ones (:class:`OracleElements`):
    the one test-only substitution of the reference path."""
    asm = Assembly(model, **kwargs)
    asm.element_functions = OracleElements(asm)
    return asm
