"""The compiled loop's struct arguments as numba struct references, not tuples.

The compiled model (:class:`~reissner.assembly.compiled.CompiledModel`, 28 arrays), the Newton work
arrays (:class:`~reissner.solvers.compiled_newton.Work`, 13) and the step data
(:class:`~reissner.solvers.driver.StepData`, 7) stay named tuples on the Python side; the compiled loop
receives each as a :mod:`numba.experimental.structref` holding the same arrays (no copy: Python's writes
to the arrays are the kernel's). Why: numba passes a tuple of k arrays as k array structs to every
function and through every inlined body, and types and lowers each one there; a struct reference is one
pointer. Measured on the 2-core machine: numba's compile of the energy-conserving entry kernel, empty
cache, under load, 18.8 s with tuples and 12.5 s with struct references; the whole first step on an empty
cache, quiet, about 1 s less (16.5 s without the banded LU's specialised copy); a call from Python 1.5 µs
instead of 6 µs for a tuple of 30 arrays. Kernel code is the same for both (attribute access).

The constructors are compiled and cached functions (the proxy classes' own constructors are compiled anew
in every process).
"""

from __future__ import annotations

from numba import njit, types
from numba.experimental import structref

__all__ = ["model_struct", "work_struct", "step_struct"]


class _Fields(types.StructRef):
    def preprocess_fields(self, fields):
        # the array types as they are: literal types would make one type per value
        return tuple((name, types.unliteral(t)) for name, t in fields)


@structref.register
class CompiledModelStruct(_Fields):
    """Numba type of the compiled model's struct reference."""


@structref.register
class WorkStruct(_Fields):
    """Numba type of the Newton work arrays' struct reference."""


@structref.register
class StepDataStruct(_Fields):
    """Numba type of the step data's struct reference."""


class CompiledModelRef(structref.StructRefProxy):
    """The compiled model as the compiled loop receives it."""


class WorkRef(structref.StructRefProxy):
    """The Newton work arrays as the compiled loop receives them."""


class StepDataRef(structref.StructRefProxy):
    """The step data as the compiled loop receives them."""


# fmt: off
_MODEL_FIELDS = (
    "props", "edofs", "emass", "pmass", "mabs", "sdofs", "sk", "sref", "band_of", "free", "constrained",
    "band", "table", "grav", "fdofs", "fF0", "ftf", "node_dofs", "pm", "pj", "q0", "is_rot", "hdofs",
    "hgauss", "hmass", "row_seg", "eband", "mblk",
)
_WORK_FIELDS = ("x", "rhs", "ab", "ipiv", "hist", "kl", "v", "el", "r6", "r7", "r3", "Ke", "Kb")
_STEP_FIELDS = ("state", "loads", "fol", "cvals", "par", "acc", "rows")
# fmt: on

structref.define_proxy(CompiledModelRef, CompiledModelStruct, list(_MODEL_FIELDS))
structref.define_proxy(WorkRef, WorkStruct, list(_WORK_FIELDS))
structref.define_proxy(StepDataRef, StepDataStruct, list(_STEP_FIELDS))


@njit(cache=True)
def _model(
    props, edofs, emass, pmass, mabs, sdofs, sk, sref, band_of, free, constrained, band, table, grav,
    fdofs, fF0, ftf, node_dofs, pm, pj, q0, is_rot, hdofs, hgauss, hmass, row_seg, eband, mblk,
):  # fmt: skip  # pragma: no cover
    return CompiledModelRef(
        props, edofs, emass, pmass, mabs, sdofs, sk, sref, band_of, free, constrained, band, table, grav,
        fdofs, fF0, ftf, node_dofs, pm, pj, q0, is_rot, hdofs, hgauss, hmass, row_seg, eband, mblk,
    )  # fmt: skip


@njit(cache=True)
def _work(x, rhs, ab, ipiv, hist, kl, v, el, r6, r7, r3, Ke, Kb):  # pragma: no cover
    return WorkRef(x, rhs, ab, ipiv, hist, kl, v, el, r6, r7, r3, Ke, Kb)


@njit(cache=True)
def _step(state, loads, fol, cvals, par, acc, rows):  # pragma: no cover
    return StepDataRef(state, loads, fol, cvals, par, acc, rows)


def _check(nt, fields: tuple) -> None:
    if nt._fields != fields:
        raise TypeError(f"{type(nt).__name__} fields {nt._fields} differ from the struct's {fields}")


def model_struct(m) -> CompiledModelRef:
    """The struct reference of a :class:`~reissner.assembly.compiled.CompiledModel` (its arrays, shared)."""
    _check(m, _MODEL_FIELDS)
    return _model(*m)


def work_struct(w) -> WorkRef:
    """The struct reference of a :class:`~reissner.solvers.compiled_newton.Work` (its arrays, shared)."""
    _check(w, _WORK_FIELDS)
    return _work(*w)


def step_struct(s) -> StepDataRef:
    """The struct reference of a :class:`~reissner.solvers.driver.StepData` (its arrays, shared)."""
    _check(s, _STEP_FIELDS)
    return _step(*s)


def is_struct_type(t) -> bool:
    """Whether the numba type ``t`` is one of these struct references (for overloads that read field
    types)."""
    return isinstance(t, _Fields)


def field_type(t, name: str):
    """The numba type of field ``name`` of a struct reference or named tuple type ``t``."""
    if isinstance(t, _Fields):
        return t.field_dict[name]
    return t.types[t.fields.index(name)]
