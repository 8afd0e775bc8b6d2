"""What a simulation keeps: one :class:`StepRecord` per saved step, gathered into a :class:`Result`.

Sinks (the in-memory :class:`Result`, the netCDF writer of ``reissner.io``) receive the same records, so a
file written during the run and the returned object always agree.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

#: The series whose largest magnitude makes the energy scale: T, V, V_g, W, W_reactions, D.
ENERGY_SCALE_TERMS = (
    "energy_kinetic",
    "energy_strain",
    "energy_gravity",
    "work_external",
    "work_reactions",
    "dissipation",
)


_TINY = float(np.finfo(float).tiny)


def energy_scale(*magnitudes: float) -> float:
    """The energy scale (J) of relative energy measures — warnings, summaries, sweep metrics: the largest
    of the magnitudes of the energies that flow (kinetic, strain, gravity potential, external work,
    reaction work, dissipation), not |E|, which is ≈ 0 for a body released from rest under gravity (the
    potential is measured from the reference configuration). The smallest positive float when nothing
    moves (every relative measure is then 0/tiny = 0)."""
    return float(max(magnitudes + (_TINY,)))


__all__ = ["energy_scale", "ENERGY_SCALE_TERMS", "StepRecord", "Result", "Sink", "SCALAR_VARIABLES", "UNITS"]

#: Per-step scalar series, in output order.
SCALAR_VARIABLES = (
    "energy_kinetic",
    "energy_strain",
    "energy_gravity",
    "energy_total",
    "work_external",
    "work_reactions",
    "dissipation",
    "dissipation_alpha",
    "dissipation_beta",
    "energy_balance_residual",
    "momentum_x",
    "momentum_y",
    "angular_momentum",
    "newton_iterations",
)

#: Units of every output variable (consistent SI-like units: m, s, kg, N).
UNITS = {
    "time": "s",
    "x": "m",
    "y": "m",
    "theta": "rad",
    "vx": "m/s",
    "vy": "m/s",
    "omega": "rad/s",
    "N": "N",
    "Q": "N",
    "M": "N m",
    "energy_kinetic": "J",
    "energy_strain": "J",
    "energy_gravity": "J",
    "energy_total": "J",
    "work_external": "J",
    "work_reactions": "J",
    "reaction_x": "N",
    "reaction_y": "N",
    "reaction_moment": "N m",
    "support_fx": "N",
    "support_fy": "N",
    "support_moment": "N m",
    "hinge_fx": "N",
    "hinge_fy": "N",
    "dissipation": "J",
    "dissipation_alpha": "J",
    "dissipation_beta": "J",
    "energy_balance_residual": "J",
    "momentum_x": "kg m/s",
    "momentum_y": "kg m/s",
    "angular_momentum": "kg m^2/s",
    "newton_iterations": "1",
}


@dataclass(frozen=True)
class StepRecord:
    """State and accounting after one step (step 0 is the initial state).

    q, v [n_nodes, 3]: (x, y, θ) and (vx, vy, ω); resultants [n_elements, 3]: material (N, Q, M) of the state
    at its Gauss point; scalars: the names in :data:`SCALAR_VARIABLES`. ``energy_total`` is kinetic + strain
    + gravitational potential; ``dissipation`` is cumulative (D_α + D_β since t = 0), ``work_external`` the
    cumulative discrete work of the scheme's loads (gravity excluded: it is in the energy),
    ``work_reactions`` that of the constraint forces (prescribed motion), and
    ``energy_balance_residual = E − E₀ − W_ext − W_reactions + D``. reactions [n_nodes, 3]: constraint forces
    and moment of the last step on each node (zero where free). support_forces [n_supports, 3]: the force
    (x, y) (N) and moment (N m) each support (``info["supports"]``) exerts on the structure, NaN on a dof it
    leaves free (a pin has no moment); hinge_forces [n_hinges, 2]: the force (x, y) (N) the pin of each
    hinge (``info["hinges"]``) exerts on the side of its second node (:mod:`reissner.assembly.hinges`; a
    hinge transmits no moment, so there is none to report). Both are those of the step that ended at the
    record, in the scheme's algorithmic sense (its reactions), and NaN at step 0 (no step yet).
    """

    step: int
    time: float
    q: np.ndarray
    v: np.ndarray
    resultants: np.ndarray
    scalars: dict[str, float]
    reactions: np.ndarray | None = None
    support_forces: np.ndarray | None = None
    hinge_forces: np.ndarray | None = None


class Sink(Protocol):
    """Receives records during a run. ``open`` once, ``write`` per saved step, ``close`` at the end."""

    def open(self, info: dict) -> None: ...

    def write(self, record: StepRecord) -> None: ...

    def close(self, status: str, message: str = "") -> None: ...


@dataclass
class Result:
    """In-memory results of a run: numpy arrays over the saved steps (axis 0 is time).

    :func:`~reissner.simulate` returns one; it is also a sink (``open``, ``write``, ``close``) that receives
    the same :class:`StepRecord` objects as the netCDF writer. Every name of :data:`SCALAR_VARIABLES` is
    also an attribute: ``result.energy_total`` is ``result.series("energy_total")``, shape (nt,), in the
    unit of :data:`UNITS`.

    Parameters
    ----------
    info : dict, optional
        The run's description: model name, integrator and its parameters, dt (s), the time grid, the
        supports and hinges (``info["supports"]``, ``info["hinges"]``) and counters (wall time (s), Newton
        iterations, cut-backs, steps in the compiled loop). Filled by ``open``.
    status : str, default "running"
        "completed", "failed" or "interrupted" once the run has closed the result.
    message : str, default ""
        Why a run stopped early.
    keep : int or None, default None
        Keep only the last ``keep`` records in memory (long runs that stream to a file: memory stays
        constant); None keeps all.

    Attributes
    ----------
    n_saved : int
        Number of saved steps nt.
    step : numpy.ndarray of int, shape (nt,)
        Step index of each saved step (0 is the initial state).
    time : numpy.ndarray, shape (nt,)
        Time of each saved step (s).
    q : numpy.ndarray, shape (nt, n_nodes, 3)
        Nodal (x, y, θ) (m, m, rad).
    v : numpy.ndarray, shape (nt, n_nodes, 3)
        Nodal velocities (vx, vy, ω) (m/s, m/s, rad/s).
    resultants : numpy.ndarray, shape (nt, n_elements, 3)
        Material stress resultants (N, Q, M) (N, N, N m) of each element at its Gauss point.
    reactions : numpy.ndarray, shape (nt, n_nodes, 3)
        Constraint forces and moment on each node (N, N, N m); zero at step 0 and on free dofs.
    support_forces : numpy.ndarray, shape (nt, n_supports, 3)
        Force (x, y) (N) and moment (N m) of each support on the structure; NaN on a dof it leaves free.
    hinge_forces : numpy.ndarray, shape (nt, n_hinges, 2)
        Force (x, y) (N) the pin of each hinge exerts on the side of its second node.
    energy_scale : float
        The largest energy that flows over the saved steps (J), the scale of relative energy measures.

    See Also
    --------
    reissner.io.result_to_dataset : The same as an ``xarray.Dataset``.

    Examples
    --------
    >>> import numpy as np
    >>> import reissner
    >>> from reissner.model.library import flying_beam
    >>> result = reissner.simulate(flying_beam(n_elements=4), "energy-conserving", dt=0.1, t_end=0.5)
    >>> result.status, result.n_saved, result.q.shape, result.resultants.shape
    ('completed', 6, (6, 5, 3), (6, 4, 3))
    >>> result.time
    array([0. , 0.1, 0.2, 0.3, 0.4, 0.5])
    >>> bool(np.abs(result.energy_balance_residual).max() < 1e-9 * result.energy_scale)
    True
    """

    info: dict = field(default_factory=dict)
    status: str = "running"
    message: str = ""
    keep: int | None = None
    _records: list = field(default_factory=list, repr=False)

    # Sink protocol -------------------------------------------------------------------------------------
    def open(self, info: dict) -> None:
        self.info = dict(info)

    def write(self, record: StepRecord) -> None:
        self._records.append(record)
        if self.keep is not None and len(self._records) > self.keep:
            del self._records[0]

    def close(self, status: str, message: str = "") -> None:
        self.status, self.message = status, message

    # Arrays --------------------------------------------------------------------------------------------
    @property
    def n_saved(self) -> int:
        return len(self._records)

    @property
    def step(self) -> np.ndarray:
        return np.array([r.step for r in self._records], dtype=np.int64)

    @property
    def time(self) -> np.ndarray:
        return np.array([r.time for r in self._records])

    @property
    def q(self) -> np.ndarray:
        return np.array([r.q for r in self._records])

    @property
    def v(self) -> np.ndarray:
        return np.array([r.v for r in self._records])

    @property
    def resultants(self) -> np.ndarray:
        return np.array([r.resultants for r in self._records])

    @property
    def reactions(self) -> np.ndarray:
        """Constraint forces (nt, n_nodes, 3) (N, N, N m); zero at step 0 and on free dofs."""
        return np.array([np.zeros_like(r.q) if r.reactions is None else r.reactions for r in self._records])

    @property
    def support_forces(self) -> np.ndarray:
        """Force (x, y) (N) and moment (N m) of each support on the structure, (nt, n_supports, 3).

        See :class:`StepRecord`; the supports are ``info["supports"]`` (name, node, dofs).
        """
        return self._stack("support_forces", 3)

    @property
    def hinge_forces(self) -> np.ndarray:
        """Force (x, y) (N) the pin of each hinge exerts on the side of its second node, (nt, n_hinges, 2).

        See :class:`StepRecord`; the hinges are ``info["hinges"]`` (name, nodes). No moment: a hinge
        transmits none.
        """
        return self._stack("hinge_forces", 2)

    def _stack(self, name: str, width: int) -> np.ndarray:
        """[nt, n, width] of a per-record table (NaN for a record without it), n from ``info``."""
        key = {"support_forces": "supports", "hinge_forces": "hinges"}[name]
        rows = [getattr(r, name) for r in self._records]
        n = next((x.shape[0] for x in rows if x is not None), len(self.info.get(key) or []))
        out = np.full((len(rows), n, width), np.nan)
        for i, x in enumerate(rows):
            if x is not None:
                out[i] = x
        return out

    def series(self, name: str) -> np.ndarray:
        """A per-step scalar series.

        Parameters
        ----------
        name : str
            One of :data:`SCALAR_VARIABLES`, e.g. "energy_total"; its unit is in :data:`UNITS`.

        Returns
        -------
        numpy.ndarray, shape (nt,)
            The series over the saved steps.

        Raises
        ------
        ValueError
            If ``name`` is not a scalar series.
        """
        if name not in SCALAR_VARIABLES:
            raise ValueError(f"unknown series {name!r}; choose from {SCALAR_VARIABLES}")
        return np.array([r.scalars[name] for r in self._records])

    def __getattr__(self, name: str):
        if name in SCALAR_VARIABLES:
            return self.series(name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(SCALAR_VARIABLES))

    def to_dataframe(self):
        """The per-step scalars as a ``pandas.DataFrame``; needs pandas (the ``io`` extra).

        Returns
        -------
        pandas.DataFrame
            One column per name of :data:`SCALAR_VARIABLES`, indexed by ``time`` (s), nt rows; the units in
            ``df.attrs["units"]``.

        Raises
        ------
        ModuleNotFoundError
            If pandas is not installed; the message names the extra that installs it.
        """
        from reissner.io.errors import optional_import

        pd = optional_import("pandas", "Result.to_dataframe")
        df = pd.DataFrame(
            {k: self.series(k) for k in SCALAR_VARIABLES}, index=pd.Index(self.time, name="time")
        )
        df.attrs["units"] = {k: UNITS[k] for k in SCALAR_VARIABLES if k in UNITS}
        return df

    @property
    def energy_scale(self) -> float:
        """The energy scale of relative measures (J).

        The largest energy that flows over the saved steps (:func:`energy_scale`).
        """
        names = ENERGY_SCALE_TERMS
        return energy_scale(*(float(np.abs(self.series(k)).max()) if self.n_saved else 0.0 for k in names))

    def to_xarray(self, attrs: dict | None = None, model=None):
        """The results as an ``xarray.Dataset``, as :func:`reissner.io.result_to_dataset` makes it.

        Parameters
        ----------
        attrs : dict, optional
            Further global attributes.
        model : reissner.Model, optional
            The model, whose members add the element-to-member map.

        Returns
        -------
        xarray.Dataset
            The variables, units and attributes of ``results.nc``.

        Raises
        ------
        ModuleNotFoundError
            If xarray is not installed; the message names the extra that installs it.
        """
        from reissner.io.dataset import result_to_dataset

        return result_to_dataset(self, attrs, model)
