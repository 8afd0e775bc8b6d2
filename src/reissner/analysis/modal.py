"""Modal analysis about the reference or a static equilibrium (small vibrations of a deformed beam).

The motion ``q = q* + φ e^{iωt}`` about a configuration ``q*`` obeys ``K_t φ = ω² M φ`` on the free dofs, with
``K_t = ∂f_int/∂q (q*)`` the static tangent (material part plus the geometric part of the stresses at ``q*``,
so prestress counts) and ``M`` the constant consistent mass (plus point masses). Dead loads and gravity add
nothing to ``K_t``; follower loads add ``−∂f_ext/∂q``, which makes the problem non-symmetric (then a general
eigensolver is used and the real parts are reported). Fixed and prescribed dofs are held at zero; hinges
are part of the dof numbering.

The lowest ``count`` eigenpairs come from ARPACK in shift-invert mode (:func:`scipy.sparse.linalg.eigsh`)
about a small negative shift ``σ``, so that a singular ``K_t`` (a free-free beam: three rigid-body modes at
ω = 0) can be factorised; small problems (≤ ``DENSE_MAX_DOFS`` free dofs), and those where ARPACK fails
(a mass matrix singular on many dofs: massless rigid links), are solved densely (:func:`scipy.linalg.eig`,
infinite eigenvalues of massless dofs dropped). Eigenvalues are then refined by the Rayleigh quotient
``φᵀKφ/φᵀMφ``.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg

from reissner.assembly.assembler import Assembly
from reissner.model._validate import check_finite, check_int
from reissner.model.model import Model
from reissner.solvers.newton import NewtonOptions

__all__ = [
    "ModalResult",
    "modal_analysis",
    "free_matrix",
    "plot_modes",
    "modes_figure",
    "mode_title",
    "rigid_body_modes",
    "RIGID_BODY",
    "write_modes_csv",
    "modes_to_dataset",
]

log = logging.getLogger(__name__)


@dataclass
class ModalResult:
    """Lowest modes of a linearised model.

    eigenvalues [k] ω² (rad²/s²), ascending; omega [k] (rad/s), ``sign(ω²)·√|ω²|`` (negative: the
    configuration is unstable in that mode); frequency [k] = omega/2π (Hz); shapes [k, n_nodes, 3] mode
    shapes (x, y, θ per node) normalised to φᵀMφ = 1 (largest component positive), zero on constrained dofs;
    base [n_nodes, 3] the configuration linearised about; about "reference", "static" or "given";
    info: shift σ (rad²/s²), solver, residuals ‖Kφ − ω²Mφ‖∞/‖Kφ‖∞ per mode.
    """

    eigenvalues: np.ndarray
    omega: np.ndarray
    frequency: np.ndarray
    shapes: np.ndarray
    base: np.ndarray
    about: str
    info: dict = field(default_factory=dict)

    @property
    def count(self) -> int:
        return int(self.eigenvalues.size)


def free_matrix(asm: Assembly, Ke: np.ndarray) -> scipy.sparse.csr_matrix:
    """Sparse matrix [nf, nf] on the free dofs from element matrices Ke [ne, 6, 6] (or the flat layout of
    :meth:`Assembly.element_pairs` with higher-order elements; constrained rows and columns dropped)."""
    if getattr(asm, "grouped", False):
        rows, cols = (asm.free_index[d] for d in asm.element_pairs())
    else:
        fd = asm.free_index[asm.elements.dofs]
        rows = np.repeat(fd, 6, axis=1).ravel()
        cols = np.tile(fd, (1, 6)).ravel()
    keep = (rows >= 0) & (cols >= 0)
    n = asm.free.size
    return scipy.sparse.coo_matrix((Ke.reshape(-1)[keep], (rows[keep], cols[keep])), shape=(n, n)).tocsr()


def _follower_stiffness(asm: Assembly, q: np.ndarray, lam: float, time) -> scipy.sparse.csr_matrix:
    """Load stiffness −λ ∂F/∂θ of the follower forces on the free dofs [nf, nf]."""
    _, dF = asm.follower_force(time, q)
    fi = asm.free_index[asm._fol_dofs]
    rows, cols, vals = [], [], []
    for i in range(dF.shape[0]):
        for k in range(2):
            if fi[i, k] >= 0 and fi[i, 2] >= 0:
                rows.append(fi[i, k])
                cols.append(fi[i, 2])
                vals.append(-lam * dF[i, k])
    n = asm.free.size
    return scipy.sparse.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()


def _base_configuration(model, asm, about, static_steps, newton, time):
    q, _ = model.initial_state()
    q[asm.constrained] = asm.constrained_values(0.0 if time is None else time)
    if isinstance(about, str):
        if about == "reference":
            return q, "reference", 0.0
        if about == "static":
            from reissner.analysis.static import solve_static

            s = solve_static(model, n_steps=static_steps, newton=newton, time=time)
            q[asm.node_dofs] = s.final
            return q, "static", 1.0
        raise ValueError(f"about must be 'reference', 'static' or a configuration array, got {about!r}")
    qa = np.asarray(about, dtype=float)
    if qa.shape == (model.n_nodes, 3):
        q[asm.node_dofs] = qa
    elif qa.shape == (model.n_dofs,):
        q = qa.copy()
    else:
        raise ValueError(
            f"about as an array must have shape (n_nodes, 3) = ({model.n_nodes}, 3) or (n_dofs,) = "
            f"({model.n_dofs},), got {qa.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise ValueError("about: the configuration must be finite")
    return q, "given", 1.0


def modal_analysis(
    model: Model,
    count: int = 6,
    about: str | np.ndarray = "reference",
    static_steps: int = 10,
    newton: NewtonOptions | None = None,
    time: float | None = None,
    shift: float | None = None,
) -> ModalResult:
    """Compute the ``count`` lowest vibration modes of ``model`` linearised about a configuration.

    The modes solve ``K_t φ = ω² M φ`` on the free dofs, ``K_t`` the static tangent at the configuration
    (prestress included; follower loads add their load stiffness, which makes the problem non-symmetric)
    and ``M`` the consistent mass plus point masses. Fixed and prescribed dofs are held at zero.

    Parameters
    ----------
    model : Model
        The model; it needs mass on its free dofs.
    count : int, default 6
        Number of modes, 1 <= count < the number of free dofs.
    about : {"reference", "static"} or numpy.ndarray, default "reference"
        The configuration: "reference" (stress free), "static" (the equilibrium under the model's loads by
        :func:`solve_static` with ``static_steps``, ``newton`` and ``time``), or a configuration array of
        shape (n_nodes, 3) (nodal x, y, θ in m, m, rad) or (n_dofs,) (global dofs).
    static_steps : int, default 10
        Load steps of the static solution for ``about="static"``, >= 1.
    newton : NewtonOptions, optional
        Newton options of that static solution.
    time : float, optional
        Time (s) at which the loads and prescribed motion are evaluated for ``about="static"``.
    shift : float, optional
        The shift σ of the shift-invert iteration (rad²/s²), <= 0 for a stable configuration; by default
        ``−1e-6 · max diag(K)/max diag(M)``, a small negative value that keeps ``K − σM`` regular for free
        bodies.

    Returns
    -------
    reissner.analysis.modal.ModalResult
        ``eigenvalues`` (count,) ω² (rad²/s²) ascending; ``omega`` (count,) ``sign(ω²)·√|ω²|`` (rad/s,
        negative: unstable in that mode); ``frequency`` (count,) (Hz); ``shapes`` (count, n_nodes, 3) mode
        shapes normalised to φᵀMφ = 1; ``base`` (n_nodes, 3) the configuration; ``about``; ``info`` with the
        shift, the solver and the residual of each mode.

    Raises
    ------
    ValueError
        If ``count`` or ``static_steps`` is not a valid integer, ``count`` is not below the number of free
        dofs or above the number of finite modes, ``about`` is neither a known name nor a finite array of
        one of the two shapes, ``shift`` is not finite, the model has no mass on its free dofs, or the
        eigensolver fails on a large model.
    NewtonFailure
        If the static solution of ``about="static"`` fails.

    Examples
    --------
    A clamped, practically shear- and axially-rigid cantilever (EI = ρA = L = 1): its first circular
    frequency is 1.8751² = 3.516 rad/s in Euler–Bernoulli theory.

    >>> import reissner
    >>> m = reissner.Model("cantilever")
    >>> sec = reissner.Section(EA=1e8, GA=1e8, EI=1.0, rhoA=1.0, rhoI=1e-8)
    >>> beam = m.add_member((0, 0), (1, 0), n_elements=20, section=sec)
    >>> m.fix(beam.start)
    >>> modes = reissner.modal_analysis(m, count=3)
    >>> modes.shapes.shape
    (3, 21, 3)
    >>> round(float(modes.omega[0]), 3)
    3.517
    """
    check_int("count", count, minimum=1)
    check_int("static_steps", static_steps, minimum=1)
    asm = Assembly(model)
    nf = asm.free.size
    if count > nf - 1:
        raise ValueError(f"count must be < the number of free dofs ({nf}), got {count}")
    q, kind, lam = _base_configuration(model, asm, about, static_steps, newton, time)
    _, out = asm.internal(q, tangent=True)
    K = free_matrix(asm, out.tangent)
    symmetric = True
    if asm.has_follower_loads and lam != 0.0:
        K = K + _follower_stiffness(asm, q, lam, time)
        symmetric = False
        log.info("follower loads: the load stiffness makes K_t non-symmetric; using a general eigensolver")
    if symmetric:
        K = ((K + K.T) * 0.5).tocsr()
    M = asm.mass[asm.free][:, asm.free].tocsr()
    dk, dm = K.diagonal(), M.diagonal()
    if not np.any(dm > 0):
        raise ValueError("the model has no mass on its free dofs (all sections and point masses massless)")
    if shift is None:
        shift = -1e-6 * float(np.abs(dk).max()) / float(dm.max())
    check_finite("shift", shift)
    if nf <= DENSE_MAX_DOFS:
        vals, vecs = _dense_eigenpairs(K, M, count, shift)
    else:
        try:
            vals, vecs = _arpack_eigenpairs(K, M, count, shift, symmetric)
        except scipy.sparse.linalg.ArpackError as exc:
            # ARPACK cannot build its Krylov space when M is singular on many dofs (massless rigid links)
            if nf > DENSE_FALLBACK_MAX_DOFS:
                raise ValueError(
                    f"the eigensolver failed ({exc}); with {nf} free dofs the dense fallback (at most "
                    f"{DENSE_FALLBACK_MAX_DOFS}) is not tried: give massless members a little mass, or "
                    "pass a shift closer to the wanted eigenvalues"
                ) from None
            log.warning("ARPACK failed (%s); solving the %d-dof problem densely", exc, nf)
            vals, vecs = _dense_eigenpairs(K, M, count, shift)
    if np.abs(vals.imag).max() > 1e-8 * np.abs(vals).max():
        log.warning("complex eigenvalues (flutter under follower loads): reporting real parts")
    vals, vecs = vals.real, vecs.real
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    mm = np.einsum("ik,ik->k", vecs, M @ vecs)
    vecs = vecs / np.sqrt(np.where(mm > 0, mm, 1.0))
    Kv = K @ vecs
    if symmetric:  # Rayleigh quotient: exact to round-off for the computed vector
        vals = np.einsum("ik,ik->k", vecs, Kv) / np.einsum("ik,ik->k", vecs, M @ vecs)
    resid = np.abs(Kv - (M @ vecs) * vals).max(axis=0) / np.maximum(np.abs(Kv).max(axis=0), 1e-300)
    big = np.argmax(np.abs(vecs), axis=0)
    vecs = vecs * np.sign(vecs[big, np.arange(vecs.shape[1])])
    full = np.zeros((count, asm.n_dofs))
    full[:, asm.free] = vecs.T
    shapes = full[:, asm.node_dofs]
    omega = np.sign(vals) * np.sqrt(np.abs(vals))
    log.info("modal analysis about %s: omega = %s rad/s", kind, np.array2string(omega, precision=6))
    return ModalResult(
        eigenvalues=vals,
        omega=omega,
        frequency=omega / (2.0 * np.pi),
        shapes=shapes,
        base=asm.nodal(q),
        about=kind,
        info={"shift": float(shift), "symmetric": symmetric, "residuals": resid, "free_dofs": nf},
    )


#: Free-dof counts up to which the eigenproblem is solved densely (always / when ARPACK fails).
DENSE_MAX_DOFS = 60
DENSE_FALLBACK_MAX_DOFS = 4000


def _arpack_eigenpairs(K, M, count: int, shift: float, symmetric: bool):
    """The ``count`` eigenpairs nearest ``shift`` by ARPACK in shift-invert mode (complex arrays)."""
    v0 = np.random.default_rng(0).standard_normal(K.shape[0])  # a fixed start vector: reproducible
    if symmetric:
        vals, vecs = scipy.sparse.linalg.eigsh(
            K.tocsc(), k=count, M=M.tocsc(), sigma=shift, which="LM", v0=v0
        )
        return vals.astype(complex), vecs.astype(complex)
    return scipy.sparse.linalg.eigs(K.tocsc(), k=count, M=M.tocsc(), sigma=shift, which="LM", v0=v0)


def _dense_eigenpairs(K, M, count: int, shift: float):
    """The ``count`` finite eigenpairs nearest ``shift`` of the dense pencil (K, M), which may have a
    singular M (massless dofs give infinite eigenvalues, dropped here)."""
    vals, vecs = scipy.linalg.eig(K.toarray(), M.toarray())
    finite = np.isfinite(vals)
    vals, vecs = vals[finite], vecs[:, finite]
    if vals.size < count:
        raise ValueError(
            f"count = {count} but the model has only {vals.size} finite vibration modes (the other dofs "
            "carry no mass)"
        )
    pick = np.argsort(np.abs(vals - shift))[:count]
    return vals[pick], vecs[:, pick]


def write_modes_csv(result: ModalResult, path: str | Path) -> Path:
    """Table of the modes: mode, eigenvalue (rad²/s²), omega (rad/s), frequency (Hz). Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lines = ["mode,eigenvalue_rad2_per_s2,omega_rad_per_s,frequency_hz"]
    for k in range(result.count):
        lines.append(
            f"{k + 1},{result.eigenvalues[k]:.12e},{result.omega[k]:.12e},{result.frequency[k]:.12e}"
        )
    path.write_text("\n".join(lines) + "\n")
    log.info("wrote %s", path)
    return path


#: A mode with |ω| below this times the largest |ω| of the computed modes (ω² below 1e-8 of the largest)
#: is a rigid-body mode: its ω is round-off of zero (an unsupported direction, a mechanism).
RIGID_BODY = 1e-4


def rigid_body_modes(result: ModalResult, rtol: float = RIGID_BODY) -> np.ndarray:
    """Boolean mask [mode]: |ω| below ``rtol`` times the largest |ω| of the computed modes."""
    w = np.abs(np.asarray(result.omega, dtype=float))
    top = float(w.max()) if w.size else 0.0
    return w <= rtol * top if top > 0 else np.ones(w.shape, dtype=bool)


def mode_title(result: ModalResult, k: int, rtol: float = RIGID_BODY) -> str:
    """Title of mode ``k`` (from 0): ``mode 1: ω = 12.3 rad/s, f = 1.96 Hz``, or ``mode 1: rigid-body
    mode (|ω| ≤ 1e-3 rad/s)`` for a rigid-body one (:func:`rigid_body_modes`)."""
    if rigid_body_modes(result, rtol)[k]:
        return f"mode {k + 1}: rigid-body mode (|ω| ≤ {max(abs(float(result.omega[k])), 1e-300):.0e} rad/s)"
    return f"mode {k + 1}: ω = {result.omega[k]:.5g} rad/s, f = {result.frequency[k]:.5g} Hz"


def modes_figure(result: ModalResult, model: Model, scale: float = 0.1, max_modes: int = 8):
    """The figure of :func:`plot_modes` (a matplotlib ``Figure``, not saved)."""
    import matplotlib as mpl
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from reissner.plotting.figures import STYLE

    n = min(result.count, max_modes)
    ncols = 2 if n > 1 else 1
    nrows = (n + ncols - 1) // ncols
    with mpl.rc_context(STYLE):
        fig = Figure(figsize=(6.5, 2.1 * nrows + 0.5), layout="constrained")
        FigureCanvasAgg(fig)
        base = result.base[:, :2]
        conn = np.asarray(model.connectivity)
        extent = max(float(np.ptp(base, axis=0).max()), 1e-12)
        seg = np.full((3, len(conn)), np.nan)
        for k in range(n):
            ax = fig.add_subplot(nrows, ncols, k + 1)
            u = result.shapes[k, :, :2]
            amp = float(np.abs(u).max())
            shape = base + (scale * extent / amp if amp > 0 else 0.0) * u
            for data, style in ((base, {"color": "0.75", "lw": 1.0}), (shape, {"color": "C0", "lw": 1.5})):
                xs, ys = seg.copy(), seg.copy()
                xs[0], xs[1] = data[conn[:, 0], 0], data[conn[:, 1], 0]
                ys[0], ys[1] = data[conn[:, 0], 1], data[conn[:, 1], 1]
                ax.plot(xs, ys, **style)
            ax.set_title(mode_title(result, k), fontsize=8)
            ax.set_aspect("equal", adjustable="datalim")
            ax.tick_params(labelsize=7)
            ax.set_xlabel("$x$ (m)", fontsize=8)
            ax.set_ylabel("$y$ (m)", fontsize=8)
        fig.suptitle(
            f"{model.name}: modes about the {result.about} configuration (grey),\nshapes scaled to "
            f"{scale:g} of the model's size",
            fontsize=9,
        )
    return fig


def plot_modes(
    result: ModalResult, model: Model, path: str | Path, scale: float = 0.1, max_modes: int = 8
) -> Path:
    """Figure of the first ``max_modes`` mode shapes over the base configuration (grey), axes x, y (m).
    Each shape's largest nodal translation is drawn as ``scale`` times the model's extent; rigid-body
    modes (|ω| below :data:`RIGID_BODY` of the largest) are named so. Returns the path."""
    import matplotlib as mpl

    from reissner.plotting.figures import STYLE

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = modes_figure(result, model, scale, max_modes)
    with mpl.rc_context(STYLE):
        fig.savefig(path, dpi=120)
    log.info("wrote %s", path)
    return path


def modes_to_dataset(result: ModalResult, model: Model, attrs: dict | None = None):
    """An ``xarray.Dataset`` of the modes: eigenvalue, omega, frequency [mode]; shape [mode, node, dof];
    base [node, dof]; reference_xy [node, xy]; connectivity [element, end]. Needs the ``io`` extra."""
    import xarray as xr

    mode = np.arange(1, result.count + 1)
    ds = xr.Dataset(
        {
            "eigenvalue": (("mode",), result.eigenvalues, {"units": "rad2 s-2", "long_name": "omega^2"}),
            "omega": (("mode",), result.omega, {"units": "rad s-1"}),
            "frequency": (("mode",), result.frequency, {"units": "Hz"}),
            "shape": (("mode", "node", "dof"), result.shapes, {"normalisation": "phi^T M phi = 1"}),
            "base": (("node", "dof"), result.base, {"long_name": "configuration linearised about"}),
            "reference_xy": (("node", "xy"), model.reference_positions, {"units": "m"}),
            "connectivity": (("element", "end"), model.connectivity),
        },
        coords={"mode": mode, "dof": ["x", "y", "theta"]},
        attrs={"analysis": "modal", "about": result.about, "shift": result.info["shift"], **(attrs or {})},
    )
    return ds
