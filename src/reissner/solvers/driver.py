"""The compiled time loop: many steps of any scheme per compiled call.

A scheme's compiled form is three kernels over a :class:`~reissner.assembly.compiled.CompiledModel` m, the
Newton work arrays w (:class:`~reissner.solvers.compiled_newton.Work`), the step data s (:class:`StepData`)
and the control vector c (:data:`~reissner.solvers.compiled_newton.CONTROL`):

- ``predict(m, w, s, c)``: the Newton start ``w.x`` of the step from (q_n, v_n, a_n); anything per step
  the residual needs (for example f_int(q_n));
- ``evaluate(m, w, s, c, need_matrix) -> (‖R‖∞, F)``: the residual and tangent, the residual's round-off
  floor c[4] and the energy test's c[8], c[9] (see :mod:`reissner.solvers.compiled_newton`);
- ``finish(m, w, s, c)``: the new state (rows Q1, V1, A1 of s.state), the reactions (row REACT), s.acc =
  (work f·Δq of the scheme's loads with gravity, reaction work, D_α, D_β) (J) and the step's algorithmic
  resultants ``w.el[STRESS2]`` [n_rows, 3] (the compiled model's element rows) from the converged
  evaluation.

:func:`drive` is the only loop: per step the loads at the scheme's load times (``factors @ table +
gravity``), the constrained values, predict → Newton → finish, the running sums (gravity's work removed:
it is part of the energy as V_g), the Newton counters and, on saved steps, the record (q, v, reactions,
resultants, T, V, V_g, P, H and the sums) from :func:`~reissner.assembly.compiled.measures`. A scheme's
entry kernel is ``drive`` with its three kernels, compiled and cached per scheme
(:func:`reissner.integrators.base.chunk_entry` documents the three lines it takes). Nothing is allocated
per step and no BLAS is called.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from reissner.assembly.compiled import CompiledModel, follower_time_functions, measures
from reissner.model.timefunctions import Constant, Hat, PiecewiseLinear, Ramp, RectangularPulse
from reissner.solvers.compiled_newton import OK_INCREMENT, OK_RESIDUAL, make_work, newton
from reissner.solvers.kernel_args import model_struct, step_struct, work_struct
from reissner.solvers.newton import NewtonOptions

__all__ = [
    "StepData",
    "drive",
    "hinge_pass",
    "HINGE_ENTRIES",
    "ChunkRunner",
    "CompiledScheme",
    "RECORD_SCALARS",
    "two_sum",
]

#: Columns of the per-record scalar output.
RECORD_SCALARS = ("T", "V", "Vg", "px", "py", "H", "work", "work_reactions", "d_alpha", "d_beta")


#: Rows of ``StepData.state``.
QN, VN, AN, Q1, V1, A1, REACT, QLO, QLO1 = range(9)


class StepData(NamedTuple):
    """One step's input and output (nd dofs, nc constrained, nf load times of the scheme).

    state [9, nd]: rows :data:`QN`, :data:`VN`, :data:`AN` the state at t_n (AN: the accelerations of
    schemes that carry them, else unused), :data:`Q1`, :data:`V1`, :data:`A1` the new state, :data:`REACT`
    the constraint forces (zero on free dofs) (N, N m), :data:`QLO`, :data:`QLO1` the compensation of q_n
    and q_{n+1} (the rounding error of q = q_n + Δq, so that q + q_lo holds the configuration to ε|Δq|
    per step; zeros for the schemes that do not carry one) (m, rad); loads [nf, nd] the external
    force (gravity included) at the scheme's load times (N, N m); fol [nf, nfol] the follower loads'
    time-function factors at those times (:func:`~reissner.assembly.compiled.add_follower`); cvals [2, nc] the
    constrained dofs' values at t_n + Δt/2 and t_n + Δt; par the scheme's parameters; acc [4] the step's
    work, reaction work, D_α, D_β (J); rows [k, nd] int64 the row of each free dof's unknown(s) in x (−1
    constrained): row 0 the band row of the assembly's system, further rows those of a scheme with more
    unknowns per dof (:attr:`CompiledScheme.rows`)."""

    state: np.ndarray
    loads: np.ndarray
    fol: np.ndarray
    cvals: np.ndarray
    par: np.ndarray
    acc: np.ndarray
    rows: np.ndarray


@njit(cache=True, error_model="numpy", inline="always")
def two_sum(a, b):  # pragma: no cover
    """(s, e) with s = fl(a + b) and a + b = s + e exactly (Knuth's TwoSum, no branch; needs IEEE
    round-to-nearest arithmetic without reassociation, as numba compiles it without fastmath)."""
    s = a + b
    bb = s - a
    return s, (a - (s - bb)) + (b - bb)


@njit(cache=True, error_model="numpy", inline="always")
def drive(
    predict, evaluate, finish, m, w, s, c, hs, factors, cvtab, ipar, sums, counts, per_step, rec
):  # pragma: no cover
    """Steps k = 0 … len(hs) − 1 of lengths hs (s) from the state in rows QN, VN, AN of s.state (updated
    in place).

    factors [K, nf, nl + nfol] the time-function factors at each step's load times (the table's loads, then
    the follower loads', columns m.ftf); cvtab [K or 1, 2, nc] the constrained
    values at t_n + Δt/2 and t_n + Δt; ipar = (first step, save_every, n_steps, 1 if cvtab has a row per
    step (prescribed motion), 0 if s.cvals holds the constant values); sums [4] (work, reaction work,
    D_α, D_β) and counts [4] (steps, total, max, last Newton iterations) running, in place; per_step =
    (its [K], counts [K, 4], sums [K, 4], (number of residual norms in w.hist, Newton status) of the
    latest step [2]); rec = (q, v, a, reactions [R, nd], resultants [R, ne, 3], scalars [R, 10],
    q_lo [R, nd], and the inputs of :func:`hinge_pass`: the step's start (q_n, v_n, a_n, q_lo,n)
    [R, 4, nd], the converged unknowns w.x [R, nx] and the step's index k in the chunk [R] — kept only
    when the last has rows (a model with hinges)) per saved step. Returns (steps done, status of the step
    that stopped the chunk or −1, its Newton iterations)."""
    step0, save_every, n_steps, varying = ipar[0], ipar[1], ipar[2], ipar[3]
    its_out, cnt_out, sums_out, nhist = per_step
    rec_q, rec_v, rec_a, rec_r, rec_res, rec_sc, rec_lo, rec_s0, rec_x, rec_k = rec
    keep_inputs = rec_k.shape[0] > 0  # the hinge forces' re-evaluation needs each saved step's inputs
    st = s.state
    qn, vn, an, q1, v1, a1, react = st[QN], st[VN], st[AN], st[Q1], st[V1], st[A1], st[REACT]
    qlo, qlo1 = st[QLO], st[QLO1]
    nd = qn.shape[0]
    nl = m.table.shape[0]
    nfr = s.loads.shape[0]
    table, grav, ftf, loads, fol = m.table, m.grav, m.ftf, s.loads, s.fol  # read once (kernel_args)
    nrec = 0
    for k in range(hs.shape[0]):
        c[0] = hs[k]
        for f in range(nfr):
            for g in range(nd):
                t = 0.0
                for i in range(nl):
                    t += factors[k, f, i] * table[i, g]
                loads[f, g] = t + grav[g]
            for j in range(ftf.shape[0]):
                fol[f, j] = factors[k, f, ftf[j]]
        if varying:
            for r in range(2):
                for j in range(cvtab.shape[2]):
                    s.cvals[r, j] = cvtab[k, r, j]
        predict(m, w, s, c)
        status, its, nh, scale = newton(evaluate, m, w, s, c)
        nhist[0] = nh
        nhist[1] = status
        c[7] = scale
        if status != OK_RESIDUAL and status != OK_INCREMENT:
            return k, status, its
        finish(m, w, s, c)
        step = step0 + k
        if keep_inputs and (step % save_every == 0 or step == n_steps):
            for g in range(nd):  # the step's start (rows QN, VN, AN, QLO of s.state)
                rec_s0[nrec, 0, g] = qn[g]
                rec_s0[nrec, 1, g] = vn[g]
                rec_s0[nrec, 2, g] = an[g]
                rec_s0[nrec, 3, g] = qlo[g]
            for i in range(w.x.shape[0]):
                rec_x[nrec, i] = w.x[i]
            rec_k[nrec] = k
        wg = 0.0
        for g in range(nd):  # Δq from the compensated configurations (qlo zero for the other schemes)
            wg += m.grav[g] * ((q1[g] - qn[g]) + (qlo1[g] - qlo[g]))
        sums[0] += s.acc[0] - wg  # gravity's work is the change of its potential, part of the energy
        sums[1] += s.acc[1]
        sums[2] += s.acc[2]
        sums[3] += s.acc[3]
        for g in range(nd):
            qn[g] = q1[g]
            vn[g] = v1[g]
            an[g] = a1[g]
            qlo[g] = qlo1[g]
        counts[0] += 1
        counts[1] += its
        counts[2] = max(counts[2], its)
        counts[3] = its
        its_out[k] = its
        for i in range(4):
            cnt_out[k, i] = counts[i]
            sums_out[k, i] = sums[i]
        if step % save_every == 0 or step == n_steps:
            for g in range(nd):
                rec_q[nrec, g] = qn[g]
                rec_v[nrec, g] = vn[g]
                rec_a[nrec, g] = an[g]
                rec_r[nrec, g] = react[g]
                rec_lo[nrec, g] = qlo[g]
            sc = rec_sc[nrec]
            measures(m, qn, qlo, vn, rec_res[nrec], sc)
            for i in range(4):
                sc[6 + i] = sums[i]
            nrec += 1
    return hs.shape[0], -1, 0


@njit(cache=True, error_model="numpy", inline="always")
def hinge_pass(
    predict, evaluate, finish, m, w, s, c, hs, factors, cvtab, ipar, inputs, out
):  # pragma: no cover
    """The hinge forces of the saved steps of a chunk (:mod:`reissner.assembly.hinges`): each step's
    predict → evaluate at its converged unknowns → finish on the split model m (its own w, s and c), the
    reactions at the shadow dofs.

    hs, factors, cvtab, ipar those of the chunk's :func:`drive` (ipar[3]: cvtab per step);
    inputs = (rec_s0 [R, 4, nd], rec_x [R, nx], rec_k [R], n [1] the saved steps to do, idx [nd_s] the
    original dof of each split dof, cmap [nc_s] the original constrained index of each split constrained
    dof (−1: a shadow of a free dof), shadow [nh, 2]); out [R, nh, 2] the force the pin exerts on each
    hinge's side (N)."""
    rec_s0, rec_x, rec_k, nrec, idx, cmap, shadow = inputs
    st = s.state
    nd = idx.shape[0]
    nl = m.table.shape[0]
    nfr = s.loads.shape[0]
    no = nd < 0  # a runtime False: a literal would compile the kernels' helpers once more
    for r in range(nrec[0]):
        k = rec_k[r]
        c[0] = hs[k]
        for f in range(nfr):
            for g in range(nd):
                t = 0.0
                for i in range(nl):
                    t += factors[k, f, i] * m.table[i, g]
                s.loads[f, g] = t + m.grav[g]
            for j in range(m.ftf.shape[0]):
                s.fol[f, j] = factors[k, f, m.ftf[j]]
        kk = k if ipar[3] else 0
        for j in range(cmap.shape[0]):
            jo = cmap[j]
            for row in range(2):
                s.cvals[row, j] = cvtab[kk, row, jo] if jo >= 0 else m.q0[m.constrained[j]]
        for g in range(nd):
            o = idx[g]
            st[QN, g] = rec_s0[r, 0, o]
            st[VN, g] = rec_s0[r, 1, o]
            st[AN, g] = rec_s0[r, 2, o]
            st[QLO, g] = rec_s0[r, 3, o]
        predict(m, w, s, c)
        for i in range(w.x.shape[0]):
            w.x[i] = rec_x[r, i]
        evaluate(m, w, s, c, no)
        finish(m, w, s, c)
        for h in range(shadow.shape[0]):
            out[r, h, 0] = st[REACT, shadow[h, 0]]
            out[r, h, 1] = st[REACT, shadow[h, 1]]


#: chunk entry → its hinge entry (``hinge_pass`` with the scheme's kernels), registered beside each entry
HINGE_ENTRIES: dict = {}


# Time functions whose call on an array of times is elementwise their call on each time (arithmetic, clip,
# where and interp only): tabulated in one call. Others (sin, cos, user callables) are called per time.
_VECTORISED = (Constant, Ramp, RectangularPulse, Hat, PiecewiseLinear)


def load_factors(time_functions, times: np.ndarray, sides: np.ndarray, out: np.ndarray) -> None:
    """out[k, f, i] = time_functions[i].limit(times[k, f], sides[f]) (the factors of
    ``Assembly.external_force``) for times [K, nf] and sides [nf]."""
    for i, tf in enumerate(time_functions):
        for f, side in enumerate(sides):
            if type(tf) in _VECTORISED:
                out[:, f, i] = tf.limit(times[:, f], int(side))
            else:
                out[:, f, i] = [float(tf.limit(t, int(side))) for t in times[:, f]]


@dataclass(frozen=True)
class CompiledScheme:
    """A scheme's compiled form: its chunk entry kernel (``drive`` with its predict, evaluate and finish),
    its parameter vector, its load times as fractions of the step (t_n + f Δt), and, for a scheme whose
    unknowns are not q_{n+1} on the free dofs, ``system`` the :class:`~reissner.solvers.linear.LinearSystem`
    of its unknowns (None: the assembly's) and ``rows`` [k, nd] int64 the row in x of each free dof's
    unknowns (None: the assembly's band rows)."""

    entry: object
    par: tuple
    load_fractions: tuple
    system: object = None
    rows: object = None


class ChunkRunner:
    """Buffers of the compiled loop for one run of one scheme on one assembly: the time grid t_k = t_start
    + k·dt, k < n_steps, and t_{n_steps} = t_end (computed from k, never summed), save_every, chunks of up
    to ``capacity`` steps. :meth:`run` allocates nothing per step."""

    def __init__(
        self,
        assembly,
        m: CompiledModel,
        scheme: CompiledScheme,
        newton: NewtonOptions,
        t_start: float,
        dt: float,
        t_end: float,
        n_steps: int,
        save_every: int,
        capacity: int,
    ):
        self.asm, self.m, self.scheme = assembly, m, scheme
        self.t_start, self.dt, self.t_end = float(t_start), float(dt), float(t_end)
        self.n_steps = int(n_steps)
        self.capacity = k = int(capacity)
        nd, ne = assembly.n_dofs, m.row_seg.shape[0]  # element rows: one per model segment
        system = assembly.system if scheme.system is None else scheme.system
        self.work = make_work(system.n, system.bandwidth, nd, ne, newton.max_iterations)
        nfr = len(scheme.load_fractions)
        self.fractions = np.array(scheme.load_fractions, dtype=float)
        # a step's end-point loads are the limits from inside the step (TimeFunction.limit)
        self.sides = np.where(self.fractions == 0.0, 1, np.where(self.fractions == 1.0, -1, 0))
        nc = m.constrained.size
        z = np.zeros
        self.data = StepData(
            state=z((9, nd)),
            loads=z((nfr, nd)),
            fol=z((nfr, m.ftf.shape[0])),
            cvals=z((2, nc)),
            par=np.array(scheme.par, dtype=float),
            acc=z(4),
            rows=np.ascontiguousarray(m.band_of[None] if scheme.rows is None else scheme.rows, np.int64),
        )
        self.c = np.array(  # CONTROL; the scheme and energy entries start at zero
            [dt, newton.rtol, newton.xtol, assembly.length_scale, 0.0, newton.max_iterations] + [0.0] * 4
        )
        self.time_functions = follower_time_functions(assembly)
        self.prescribed = assembly.prescribed.size > 0
        if self.prescribed:
            self.cvtab = z((k, 2, nc))
        else:
            cv = assembly.constrained_values(0.0)
            self.cvtab = np.stack([cv, cv])[None].copy()
            self.data.cvals[:] = self.cvtab[0]
        self.hs, self.times = z(k), z(k + 1)
        self.factors = z((k, nfr, len(self.time_functions)))
        self.ipar = np.array([0, save_every, n_steps, int(self.prescribed)], dtype=np.int64)
        r = k // save_every + 2
        self.its = z(k, dtype=np.int64)
        self.cnt = z((k, 4), dtype=np.int64)
        self.sums_out = z((k, 4))
        self.nhist = z(2, dtype=np.int64)
        self.rec_q, self.rec_v, self.rec_a, self.rec_r = z((r, nd)), z((r, nd)), z((r, nd)), z((r, nd))
        self.rec_lo = z((r, nd))
        self.rec_res = z((r, ne, 3))
        self.rec_sc = z((r, len(RECORD_SCALARS)))
        # what the compiled loop receives: the same arrays (kernel_args: why)
        self.structs = (model_struct(m), work_struct(self.work), step_struct(self.data))
        self._init_hinges(assembly, system, scheme, newton, r, nfr)

    def _arguments(self, count: int, sums, counts) -> tuple:
        """The entry kernel's arguments for a chunk of ``count`` steps (the buffers' leading rows)."""
        cvtab = self.cvtab[:count] if self.prescribed else self.cvtab
        return (
            *self.structs,
            self.c,
            self.hs[:count],
            self.factors[:count],
            cvtab,
            self.ipar,
            sums,
            counts,
            (self.its, self.cnt, self.sums_out, self.nhist),
            (
                self.rec_q, self.rec_v, self.rec_a, self.rec_r, self.rec_res, self.rec_sc, self.rec_lo,
                self.rec_s0, self.rec_x, self.rec_k,
            ),
        )  # fmt: skip

    def compile(self) -> tuple[float, bool]:
        """Compile the scheme's entry kernel for this run's argument types, or load it from numba's cache,
        before the first chunk, so that step timings leave it out. Returns (seconds, whether it was
        compiled rather than loaded or already in memory)."""
        import numba

        entry = self.scheme.entry
        sig = tuple(numba.typeof(x) for x in self._arguments(1, np.zeros(4), np.zeros(4, dtype=np.int64)))
        misses = sum(entry.stats.cache_misses.values())
        t0 = time.perf_counter()
        entry.compile(sig)
        return time.perf_counter() - t0, sum(entry.stats.cache_misses.values()) > misses

    def _init_hinges(self, assembly, system, scheme, newton, r, nfr) -> None:
        """The split model and buffers of the hinge forces (:func:`hinge_pass`) for a model with hinges
        whose scheme has a hinge entry; ``rec_h`` [R, n_hinges, 2] (N), NaN where not computed."""
        from reissner.assembly.compiled import split_compiled_model
        from reissner.assembly.hinges import hinge_split

        z = np.zeros
        nd = assembly.n_dofs
        split = hinge_split(assembly)
        nh = 0 if split is None else split.nodes.shape[0]
        self.hinge_entry = HINGE_ENTRIES.get(self.scheme.entry) if nh else None
        self.rec_h = np.full((r, nh, 2), np.nan)
        if self.hinge_entry is None:
            self.rec_s0, self.rec_x, self.rec_k = z((0, 4, nd)), z((0, system.n)), z(0, dtype=np.int64)
            return
        ms = split_compiled_model(assembly, split)
        nds = split.idx.size
        self.hinge_model = ms
        self.hinge_work = make_work(
            system.n, system.bandwidth, nds, ms.row_seg.shape[0], newton.max_iterations
        )
        d = self.data
        self.hinge_data = StepData(
            state=z((9, nds)),
            loads=z((nfr, nds)),
            fol=z((nfr, ms.ftf.shape[0])),
            cvals=z((2, ms.constrained.size)),
            par=d.par,
            acc=z(4),
            rows=np.ascontiguousarray(d.rows[:, split.idx]),
        )
        self.hinge_c = self.c.copy()
        self.rec_s0, self.rec_x, self.rec_k = z((r, 4, nd)), z((r, system.n)), z(r, dtype=np.int64)
        self.hinge_n = z(1, dtype=np.int64)
        self.hinge_maps = (split.idx, np.ascontiguousarray(split.cmap), np.ascontiguousarray(split.shadow))
        self.hinge_structs = (model_struct(ms), work_struct(self.hinge_work), step_struct(self.hinge_data))

    def run(self, q, v, a, t, first, count, sums, counts, h=None, q_lo=None):
        """Steps first … first + count − 1 (count ≤ capacity) from (q, v, a) at time t (s) (and the
        compensation q_lo of q, :class:`StepData`, for the schemes that carry it; None: zeros); q, v, a,
        q_lo, sums
        [4] (work, reaction work, D_α, D_β) and counts [4] (steps, total, max, last Newton iterations) are
        updated in place; t (s) is the state's time, the grid's node first − 1 unless ``h`` gives the length
        of a single step from t. Returns (steps done, status
        of the failed step or −1, its Newton iterations). Per step k done: ``its[k]``, ``cnt[k]``,
        ``sums_out[k]``, the end time ``times[k + 1]``; per saved step, in order, the ``rec_*`` rows;
        ``data.state[REACT]`` the last step's reactions; per saved step ``rec_h`` [R, n_hinges, 2] the
        hinge forces (N) of a model with hinges (NaN where the scheme has no hinge entry)."""
        asm = self.asm
        times = self.times[: count + 1]
        if h is not None:
            times[0], times[1] = t, t + h
        else:  # the grid: t_k from k, the last node exactly t_end
            times[:] = self.t_start + np.arange(first - 1, first + count) * self.dt
            if first + count - 1 == self.n_steps:
                times[-1] = self.t_end
        hs = self.hs[:count]
        np.subtract(times[1:], times[:-1], out=hs)
        factors = self.factors[:count]
        if self.time_functions:
            at = times[:-1, None] + self.fractions[None, :] * hs[:, None]
            load_factors(self.time_functions, at, self.sides, factors)
        cvtab = self.cvtab
        if self.prescribed:
            cvtab = self.cvtab[:count]
            for k in range(count):
                cvtab[k, 0] = asm.constrained_values(float(times[k]) + 0.5 * float(hs[k]))
                cvtab[k, 1] = asm.constrained_values(float(times[k + 1]))
        s = self.data
        s.state[QN], s.state[VN], s.state[AN] = q, v, a
        s.state[QLO] = 0.0 if q_lo is None else q_lo
        self.ipar[0] = first
        done, status, its = self.scheme.entry(*self._arguments(count, sums, counts))
        if self.hinge_entry is not None and done:
            save_every, n_steps = int(self.ipar[1]), int(self.ipar[2])
            steps = np.arange(first, first + done)
            self.hinge_n[0] = np.count_nonzero((steps % save_every == 0) | (steps == n_steps))
            self.hinge_c[1:] = self.c[1:]
            self.hinge_entry(
                *self.hinge_structs,
                self.hinge_c,
                hs,
                factors,
                cvtab,
                self.ipar,
                (self.rec_s0, self.rec_x, self.rec_k, self.hinge_n, *self.hinge_maps),
                self.rec_h,
            )
        q[:], v[:], a[:] = s.state[QN], s.state[VN], s.state[AN]
        if q_lo is not None:
            q_lo[:] = s.state[QLO]
        return int(done), int(status), int(its)
