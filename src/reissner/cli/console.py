"""Terminal output of the command line: progress bar, summary tables (rich). Only the CLI prints.

Every text that comes from the user (names, paths, messages quoting them) goes through :func:`show`: rich
markup in it is printed as written, and control characters are shown as escapes (``\\x1b``), so that a model
file cannot style, hide or rewrite what the terminal shows.
"""

from __future__ import annotations

import logging
import math
import re
import time

import numpy as np
from rich.console import Console
from rich.markup import escape
from rich.table import Column, Table

__all__ = [
    "RunProgress",
    "RunSummary",
    "run_summary",
    "static_summary",
    "model_summary",
    "show",
    "visible",
    "VisibleFormatter",
    "stdout",
    "stderr",
]

stdout = Console(highlight=False)
stderr = Console(stderr=True, highlight=False)

#: C0 controls except newline and tab, DEL, C1 controls; and the bidirectional overrides and isolates.
_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")


def visible(text) -> str:
    """``text`` with control characters written as escapes (ESC as ``\\x1b``, U+202E as ``\\u202e``)."""
    return _CONTROL.sub(lambda m: m[0].encode("unicode_escape").decode("ascii"), str(text))


def show(text) -> str:
    """``text`` to embed in rich markup: control characters visible, markup escaped (``[bold]`` prints as
    written)."""
    return escape(visible(text))


class VisibleFormatter(logging.Formatter):
    """A logging formatter whose lines show control characters as escapes (log lines quote names)."""

    def format(self, record: logging.LogRecord) -> str:
        return visible(super().format(record))


class RunProgress:
    """Progress bar of a dynamic run on stderr: time, step, Newton iterations, energy.

    Use as ``progress=`` callback of :func:`reissner.simulate` inside ``with RunProgress(...)``.
    """

    def __init__(self, n_steps: int, t_end: float, enabled: bool = True, unit_system: str = "SI"):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        from reissner.io.results_schema import quantity_units

        second, self._joule = (
            f" {quantity_units(q, unit_system) or ''}".rstrip() for q in ("time", "energy")
        )
        self.enabled = enabled and stderr.is_terminal
        self.t_end = t_end
        # the step count never shrinks: a narrow terminal takes it from the bar (80 columns fit 10⁶ steps)
        digits = len(str(int(n_steps)))
        self._progress = Progress(
            TextColumn("[bold]t[/] = {task.fields[t]:>9.4g} / {task.fields[t_end]:g}" + second),
            BarColumn(bar_width=None),
            MofNCompleteColumn(table_column=Column(min_width=2 * digits + 1, no_wrap=True)),
            TextColumn("steps · Newton {task.fields[its]:>2d} · E = {task.fields[energy]}"),
            TimeElapsedColumn(table_column=Column(min_width=7, no_wrap=True)),
            console=stderr,
            disable=not self.enabled,
            transient=False,
        )
        # until the first step reports: the first chunk of steps compiles the kernels on first use (numba
        # caches them; ≈ 15 s once after an install, 0.2 s after)
        starting = "– (compiling the step kernels on first use …)"
        self._task = self._progress.add_task("run", total=n_steps, t=0.0, t_end=t_end, its=0, energy=starting)
        self._energy = "–"
        self._last_energy: float | None = None  # the latest stored step's energy (J), not yet shown
        self._updated = -float("inf")  # when the bar was last updated (time.monotonic)

    def __enter__(self) -> RunProgress:
        self._progress.start()
        return self

    def __exit__(self, *exc) -> None:
        self._progress.stop()

    #: The bar is updated at most this often (s), and at the last step: the display refreshes at 10 Hz, and
    #: an update per step (≈ 10 µs) cost half the time of a step of the 10-element flying beam.
    UPDATE_EVERY = 0.05

    def __call__(self, step: int, n_steps: int, t: float, iterations: int, energy: float) -> None:
        if math.isfinite(energy):  # NaN: a step without a record
            self._last_energy = energy
        now = time.monotonic()
        if step < n_steps and now - self._updated < self.UPDATE_EVERY:
            return
        self._updated = now
        if self._last_energy is not None:
            self._energy = f"{self._last_energy:.6g}{self._joule}"
            self._last_energy = None
        self._progress.update(self._task, completed=step, t=t, its=int(iterations), energy=self._energy)


def _g(value: float, digits: int = 4) -> str:
    return f"{value:.{digits}g}"


class RunSummary:
    """A sink (:class:`reissner.analysis.result.Sink`) that keeps what the run summary shows, in constant
    memory: the first and last stored steps' time and scalars, the largest |energy balance residual| and
    the energy scale (the largest magnitude of the energy terms over the stored steps, as
    :attr:`reissner.analysis.result.Result.energy_scale`)."""

    def __init__(self):
        self.info: dict = {}
        self.n_saved = 0
        self.first: dict[str, float] = {}
        self.last: dict[str, float] = {}
        self.time = float("nan")
        self.max_residual = 0.0
        self._scale_terms = 0.0
        self.status, self.message = "running", ""

    def open(self, info: dict) -> None:
        self.info = dict(info)

    def write(self, record) -> None:
        from reissner.analysis.result import ENERGY_SCALE_TERMS

        sc = record.scalars
        if not self.n_saved:
            self.first = dict(sc)
        self.last = dict(sc)
        self.time = float(record.time)
        self.n_saved += 1
        self.max_residual = max(self.max_residual, abs(sc["energy_balance_residual"]))
        self._scale_terms = max(self._scale_terms, *(abs(sc[k]) for k in ENERGY_SCALE_TERMS))

    def write_block(self, block) -> None:
        """The records of a :class:`reissner.analysis.result.RecordBlock`, as :meth:`write` per record."""
        from reissner.analysis.result import ENERGY_SCALE_TERMS

        n = len(block)
        if not n:
            return
        sc = block.scalars
        if not self.n_saved:
            self.first = {k: float(x[0]) for k, x in sc.items()}
        self.last = {k: float(x[-1]) for k, x in sc.items()}
        self.time = float(block.time[-1])
        self.n_saved += n
        self.max_residual = max(self.max_residual, float(np.max(np.abs(sc["energy_balance_residual"]))))
        terms = max(float(np.max(np.abs(sc[k]))) for k in ENERGY_SCALE_TERMS)
        self._scale_terms = max(self._scale_terms, terms)

    def close(self, status: str, message: str = "") -> None:
        self.status, self.message = status, message

    @property
    def energy_scale(self) -> float:
        from reissner.analysis.result import energy_scale

        return energy_scale(self._scale_terms)


def run_summary(
    summary: RunSummary, info: dict, wall_time: float, out_dir, status: str, unit_system: str = "SI"
) -> Table:
    """Summary table of a dynamic run from the :class:`RunSummary` sink and ``Result.info`` (counters):
    steps, wall time, energy change/decay, balance residual, momentum change, Newton iterations; the
    model's quantities in the units of ``unit_system`` (:data:`reissner.io.results_schema.UNIT_SYSTEMS`;
    none named for "consistent"), wall times in s."""

    def unit(quantity: str) -> str:
        return unit_label(quantity, unit_system)

    s_, J, P, H = unit("time"), unit("energy"), unit("momentum"), unit("angular_momentum")
    info = {**summary.info, **info}
    table = Table(
        title=f"{show(info.get('model_name', ''))} — {show(info.get('integrator', ''))}", show_header=False
    )
    table.add_column("quantity", style="bold")
    table.add_column("value")
    steps = int(info.get("steps_done", max(summary.n_saved - 1, 0)))
    table.add_row("status", show(status))
    table.add_row(
        "steps", f"{steps} of {info.get('n_steps', '?')}, dt = {_g(info.get('dt', float('nan')))}{s_}"
    )
    if summary.n_saved:
        table.add_row("time reached", f"{_g(summary.time, 6)}{s_}")
    stepping = float(info.get("wall_time", wall_time))  # the steps alone: compiling is left out
    table.add_row(
        "wall time", f"{wall_time:.2f} s" + (f" ({1e3 * stepping / steps:.3g} ms/step)" if steps else "")
    )
    if info.get("compiled"):
        table.add_row(
            "compiling", f"{float(info['compile_time']):.1f} s, once: numba caches the step kernels"
        )
    if summary.n_saved:
        first, last = summary.first, summary.last
        E0, E, W = first["energy_total"], last["energy_total"], last["work_external"]
        Wr, D, R = last["work_reactions"], last["dissipation"], summary.max_residual
        scale = summary.energy_scale
        table.add_row("energy E", f"{_g(E0)} → {_g(E)}{J} (external work W = {_g(W)}{J})")
        if Wr != 0 or first["work_reactions"] != 0:
            table.add_row("work of supports and prescribed motion W_r", f"{_g(Wr)}{J}")
        drift = E - E0 - W - Wr
        table.add_row(
            "energy drift E − E₀ − W − W_r",
            f"{_g(drift)}{J} ({_g(drift / scale, 3)} relative to the energy scale {_g(scale)}{J})",
        )
        if D != 0:
            table.add_row(
                "algorithmic dissipation D", f"{_g(D)}{J} ({100 * D / scale:.3g} % of the energy scale)"
            )
        table.add_row("largest |balance residual|", f"{_g(R, 3)}{J} ({_g(R / scale, 3)} relative)")
        px0, py0, h0 = first["momentum_x"], first["momentum_y"], first["angular_momentum"]
        px, py, h = last["momentum_x"], last["momentum_y"], last["angular_momentum"]
        table.add_row("momentum P", f"({_g(px0)}, {_g(py0)}) → ({_g(px)}, {_g(py)}){P}")
        table.add_row("angular momentum H", f"{_g(h0)} → {_g(h)}{H} (change {_g(h - h0, 3)})")
    if "newton_iterations_mean" in info:
        table.add_row(
            "Newton iterations",
            f"mean {info['newton_iterations_mean']:.2f}, max {info['newton_iterations_max']}, "
            f"total {info['newton_iterations_total']}",
        )
    table.add_row("output", show(out_dir))
    return table


def static_summary(static, model, wall_time: float, out_dir, nodes) -> Table:
    """Summary table of a static load stepping: load steps, Newton iterations, final displacements."""
    table = Table(title=f"{show(model.name)} — static", show_header=False)
    table.add_column("quantity", style="bold")
    table.add_column("value")
    its = np.asarray(static.newton_iterations[1:], dtype=float)
    table.add_row(
        "load steps",
        f"{len(static.lam) - 1} to λ = {static.lam[-1]:g} ({static.info.get('cutbacks', 0)} cut-backs)",
    )
    table.add_row("wall time", f"{wall_time:.2f} s")
    if its.size:
        table.add_row("Newton iterations", f"mean {its.mean():.2f}, max {int(its.max())}")
    xy0 = model.reference_positions
    for n in nodes:
        q = static.q[-1, n]
        table.add_row(
            f"node {n} at λ = {static.lam[-1]:g}",
            f"u = ({_g(q[0] - xy0[n, 0], 6)}, {_g(q[1] - xy0[n, 1], 6)}) m, θ = {_g(q[2], 6)} rad",
        )
    table.add_row("output", show(out_dir))
    return table


#: A time function's array (a table's times and values) longer than this is shown by its ends and length.
MAX_SHOWN_ENTRIES = 8


def _tf(time_function) -> str:
    """``kind(parameters)`` of a time function, a long array abbreviated to its first and last entries."""
    d = time_function.to_dict()
    kind = d.pop("kind")
    return show(f"{kind}({', '.join(f'{k} = {_entries(v)}' for k, v in d.items())})")


def _entries(value) -> str:
    if isinstance(value, list | tuple | np.ndarray) and len(value) > MAX_SHOWN_ENTRIES:
        head = ", ".join(f"{v:g}" for v in value[:3])
        tail = ", ".join(f"{v:g}" for v in value[-2:])
        return f"[{head}, …, {tail}] ({len(value)} entries)"
    return str(value)


_DOF = {"x": "x", "y": "y", "theta": "θ"}
_SPRING_QUANTITY = {"x": "stiffness", "y": "stiffness", "theta": "rotational_stiffness"}


def _node_ranges(nodes) -> str:
    """``0..8, 10, 12..13`` for sorted node indices."""
    runs: list[list[int]] = []
    for n in sorted(nodes):
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    return ", ".join(f"{a}" if a == b else f"{a}..{b}" for a, b in runs)


def unit_label(quantity: str, system: str) -> str:
    """ " <unit>" of ``quantity`` (:data:`reissner.io.results_schema.QUANTITIES` values) in the unit system
    ``system`` as the console shows it (m², not m^2), or "" where the system names none ("consistent")."""
    from reissner.io.results_schema import quantity_units

    text = quantity_units(quantity, system)
    return "" if text is None else " " + text.replace("^2", "²")


#: at most this many rows of initial velocities (one per distinct velocity) in ``reissner check``
MAX_VELOCITY_ROWS = 20


def model_summary(model_file, estimate=None) -> Table:
    """Table for ``reissner check``: nodes, elements, dofs, mass, members, supports, prescribed motion,
    hinges, springs, point masses, gravity, loads (nodal, follower, distributed), initial velocities, the
    analysis and, given a :class:`reissner.io.modelfile.RunEstimate`, what the run takes."""
    model, a = model_file.model, model_file.analysis
    s = model.summary()
    system = model_file.spec.unit_system

    def u(quantity: str) -> str:
        return unit_label(quantity, system)

    table = Table(title=f"{show(s['name'])}  ({show(model_file.source)})", show_header=False)
    table.add_column("item", style="bold")
    table.add_column("value")
    table.add_row("nodes / elements", f"{s['nodes']} / {s['elements']}")
    table.add_row("dofs", f"{s['dofs']} ({s['free_dofs']} free)")
    table.add_row(
        "total mass",
        f"{_g(s['total_mass'], 6)}{u('mass')} (members {_g(s['member_mass'], 6)}{u('mass')}, point masses "
        f"{_g(s['point_mass'], 6)}{u('mass')})",
    )
    for m in model.members:
        sec = m.section
        table.add_row(
            f"member {show(m.name)}",
            f"{len(m.elements)} elements, nodes {m.start}..{m.end}; EA = {_g(sec.EA)}{u('force')}, "
            f"GA = {_g(sec.GA)}{u('force')}, EI = {_g(sec.EI)}{u('bending_stiffness')}, "
            f"ρA = {_g(sec.rhoA)}{u('mass_per_length')}, ρI = {_g(sec.rhoI)}{u('rotary_inertia_per_length')}",
        )
    supports = s["supports"]
    table.add_row(
        "supports",
        "; ".join(f"node {n}: {', '.join(d)}" for n, d in supports.items()) if supports else "none (free)",
    )
    for p in model.prescribed:
        unit = u("angle" if p.dof == "theta" else "length")
        table.add_row(
            f"prescribed {_DOF[p.dof]} at node {p.node}",
            f"reference + {_g(p.value, 6)}{unit} × {_tf(p.time_function)}",
        )
    for k, (n1, n2) in enumerate(model.hinges):  # named as the results name them (info["hinges"])
        table.add_row(
            f"hinge {show(model.hinge_name(k))}",
            f"nodes {n1} and {n2} (shared x, y; each its own θ); its force on node {n2}'s side is in the "
            "results (hinge_fx, hinge_fy)",
        )
    for sp in model.springs:
        to = "to the ground" if sp.other is None else f"to node {sp.other}"
        table.add_row(
            f"spring at node {sp.node}",
            f"on {_DOF[sp.dof]}, k = {_g(sp.stiffness, 6)}{u(_SPRING_QUANTITY[sp.dof])}, {to}",
        )
    pm = model.point_mass_table
    for n in np.flatnonzero(pm.any(axis=1)):
        table.add_row(
            f"point mass at node {n}",
            f"m = {_g(pm[n, 0], 6)}{u('mass')}, J = {_g(pm[n, 1], 6)}{u('rotary_inertia')}",
        )
    if s["point_mass_nodes"]:
        k = s["point_mass_nodes"]
        table.add_row(
            "point masses", f"{_g(s['point_mass'], 6)}{u('mass')} at {k} node{'s' if k != 1 else ''}"
        )
    gx, gy = model.gravity
    table.add_row("gravity", f"g = ({_g(gx, 6)}, {_g(gy, 6)}){u('acceleration')}" if gx or gy else "none")
    for load in model.loads:
        fx, fy, mz = load.components
        table.add_row(
            f"load at node {load.node}",
            f"F = ({_g(fx, 6)}, {_g(fy, 6)}){u('force')}, M = {_g(mz, 6)}{u('moment')} × "
            f"{_tf(load.time_function)}",
        )
    for load in model.follower_loads:
        fx, fy = load.components
        table.add_row(
            f"follower load at node {load.node}",
            f"F₀ = ({_g(fx, 6)}, {_g(fy, 6)}){u('force')}, turning with the section × "
            f"{_tf(load.time_function)}",
        )
    for load in model.distributed_loads:
        qx, qy = load.components
        table.add_row(
            f"distributed load on {show(load.member)}",
            f"q = ({_g(qx, 6)}, {_g(qy, 6)}){u('line_load')} × {_tf(load.time_function)}",
        )
    if not (model.loads or model.follower_loads or model.distributed_loads):
        table.add_row("loads", "none")
    groups: dict[tuple[float, float, float], list[int]] = {}
    for n, v in sorted(model.initial_velocities.items()):
        groups.setdefault(v, []).append(n)
    for k, ((vx, vy, w), nodes) in enumerate(groups.items()):
        if k == MAX_VELOCITY_ROWS:
            rest = sum(len(ns) for ns in list(groups.values())[k:])
            table.add_row("initial velocity", f"… and {rest} more nodes with other velocities")
            break
        label = f"node {nodes[0]}" if len(nodes) == 1 else f"nodes {_node_ranges(nodes)}"
        table.add_row(
            f"initial velocity at {label}",
            f"v = ({_g(vx, 6)}, {_g(vy, 6)}){u('velocity')}, ω = {_g(w, 6)}{u('angular_velocity')}",
        )
    if not groups:
        table.add_row("initial velocities", "none (at rest)")
    if a.kind == "dynamic":
        params = ", ".join(f"{k} = {v:g}" for k, v in a.integrator_parameters.items())
        table.add_row(
            "analysis",
            f"dynamic, {a.integrator}"
            + (f" ({params})" if params else "")
            + f", dt = {a.dt:g}{u('time')}, t_end = {a.t_end:g}{u('time')}, save every {a.save_every}",
        )
    elif a.kind == "static-arclength":
        p = a.path
        if p.get("lam_end") is not None:
            end = f"to lambda = {p['lam_end']:g}"
        else:
            end = f"until |u| = {p.get('max_displacement', float('nan')):g} at the monitored dof"
        steps = p.get("max_steps", 200)
        table.add_row("analysis", f"static path by arc length, {end}, at most {steps} steps")
    elif a.kind == "static-displacement":
        p = a.path
        table.add_row(
            "analysis",
            f"static path by displacement control of {p['dof']} of node {p['node']} to {p['target']:g} "
            f"in {p['n_steps']} steps",
        )
    else:
        table.add_row("analysis", f"static, {a.n_steps} load steps")
    if estimate is not None:
        table.add_row("estimate", estimate.describe())
    return table


def help_text(doc: str) -> str:
    """The first paragraph of a module docstring as plain text for ``--help``: reStructuredText literals
    and roles (````x````, ``:func:`x```) shown as their text."""
    first = doc.strip().split("\n\n")[0]
    first = re.sub(r":\w+:`~?([^`]+)`", r"\1", first)
    return first.replace("``", "")
