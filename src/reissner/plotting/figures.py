"""Paper-style figures of a results dataset: energies, momenta, node histories, resultants, shapes.

Dynamic datasets have the dimension ``time`` (s); static ones ``step`` with the coordinate ``load_factor``
(λ), which then takes the place of time on the horizontal axes.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = [
    "plot_all",
    "make_figures",
    "energy_figure",
    "momentum_figure",
    "displacements_figure",
    "resultants_figure",
    "shapes_figure",
    "node_names",
    "element_names",
    "ROUND_OFF",
    "plot_energy",
    "plot_momentum",
    "plot_displacements",
    "plot_resultants",
    "negligible_resultants",
    "plot_shapes",
    "STYLE",
]

log = logging.getLogger(__name__)

#: rcParams used for every figure: a 6.5 in wide column, 9 pt text.
STYLE = {
    "font.size": 9,
    "axes.titlesize": 9,
    "figure.titlesize": 10,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.2,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "savefig.dpi": 200,
    "axes.formatter.limits": (-3, 4),
    # plain-text tick labels: mathtext ones cost about a fifth of the figures' drawing time (parsing)
    "axes.formatter.use_mathtext": False,
}
WIDTH = 6.5  # in


def _figure(height: float, **kw) -> Figure:
    fig = Figure(figsize=(WIDTH, height), layout="constrained", **kw)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    import matplotlib as mpl

    with mpl.rc_context(STYLE):
        fig.savefig(path)
    log.info("wrote %s", path)
    return path


def _style(func):
    """Run a figure function under :data:`STYLE`."""

    def wrapper(*args, **kwargs):
        import matplotlib as mpl

        with mpl.rc_context(STYLE):
            return func(*args, **kwargs)

    wrapper.__name__, wrapper.__doc__ = func.__name__, func.__doc__
    return wrapper


def is_static(ds) -> bool:
    """True for a static (load-stepping) dataset."""
    return "load_factor" in ds.variables and "time" not in ds.dims


def _axis(ds) -> tuple[np.ndarray, str]:
    if is_static(ds):
        return np.asarray(ds["load_factor"].values), r"load factor $\lambda$"
    return np.asarray(ds["time"].values), with_unit("time $t$", unit_of(ds, "time"))


#: Default units of the variables the figures draw, used where a dataset's variable has no ``units``
#: attribute (the results file records one for every variable).
_DEFAULT_UNITS = {
    "time": "s",
    "x": "m",
    "theta": "rad",
    "N": "N",
    "Q": "N",
    "M": "N m",
    "energy_total": "J",
    "momentum_x": "kg m/s",
    "angular_momentum": "kg m^2/s",
}


def unit_of(ds, name: str) -> str:
    """The ``units`` attribute of variable ``name`` as the dataset records it (``""`` for dimensionless
    ``"1"``); if the variable has none, the default of :data:`_DEFAULT_UNITS` in a file of SI units (or of
    no declared system), and ``""`` in one whose ``unit_system`` is another (``"consistent"``: the model's
    units, unnamed, so the label names none)."""
    unit = ""
    if name in ds.variables:
        unit = str(ds[name].attrs.get("units", "") or "")
    if not unit and str(ds.attrs.get("unit_system", "SI")).strip() in ("SI", ""):
        unit = _DEFAULT_UNITS.get(name, "")
    return "" if unit == "1" else unit


def with_unit(quantity: str, unit: str) -> str:
    """Axis label ``quantity (unit)``, powers written as superscripts (``kg m^2/s`` → kg m²/s)."""
    if not unit:
        return quantity
    import re

    unit = re.sub(r"\^(-?\d+)", r"$^{\1}$", unit)
    return f"{quantity} ({unit})"


def _title(ds) -> str:
    """Model, scheme, its parameters and Δt, wrapped onto two lines when long."""
    text = _title_line(ds)
    if len(text) > 80 and " — " in text:
        name, rest = text.split(" — ", 1)
        return f"{name}\n{rest}"
    return text


def _title_line(ds) -> str:
    name = ds.attrs.get("model_name", "")
    integ = ds.attrs.get("integrator")
    if integ:
        params = json.loads(ds.attrs.get("integrator_parameters", "{}") or "{}")
        p = ", ".join(f"{_greek(k)} = {v:g}" for k, v in params.items())
        unit = unit_of(ds, "time") if "time" in ds.variables else "s"
        return (
            f"{name} — {integ}"
            + (f" ({p})" if p else "")
            + f", $\\Delta t$ = {ds.attrs.get('dt', 0):g}"
            + (f" {unit}" if unit else "")
        )
    return f"{name} — static"


def _greek(key: str) -> str:
    symbols = {
        "alpha": r"$\alpha$",
        "beta": r"$\beta$",
        "hht_alpha": r"$\alpha_H$",
        "rho_inf": r"$\rho_\infty$",
    }
    return symbols.get(key, key)


def _json_list(ds, attr: str, source=None) -> list | None:
    attrs = ds.attrs if source is None else source
    value = attrs.get(attr)
    if not isinstance(value, str):
        return None
    try:
        out = json.loads(value)
    except ValueError:
        return None
    return out if isinstance(out, list) else None


def _members(ds) -> tuple[np.ndarray, list[str]] | None:
    """The element → member map and the member names, if the dataset has them."""
    if "element_member" not in ds.variables:
        return None
    names = _json_list(ds, "members", ds["element_member"].attrs)
    if not names:
        return None
    return np.asarray(ds["element_member"].values, dtype=int), [str(n) for n in names]


def node_names(ds, nodes: Sequence[int]) -> list[str]:
    """Legend names of ``nodes``: the model's name of the node (``beam.end``: the ``plot_node_labels`` of
    the output nodes, else a member's start or end) with its index, else ``node i``."""
    names: dict[int, str] = {}
    members = _members(ds)
    if members is not None and "connectivity" in ds.variables:
        member_of, member_names = members
        conn = np.asarray(ds["connectivity"].values)
        for k in reversed(range(len(member_names))):  # the first member's name wins at a shared node
            elems = np.flatnonzero(member_of == k)
            if len(elems):
                names[int(conn[elems[-1], -1])] = f"{member_names[k]}.end"
                names[int(conn[elems[0], 0])] = f"{member_names[k]}.start"
    labels = _json_list(ds, "plot_node_labels")
    if labels and "plot_nodes" in ds.attrs:
        for n, label in zip(np.atleast_1d(ds.attrs["plot_nodes"]), labels, strict=False):
            if label and label != str(int(n)):
                names[int(n)] = str(label)
    return [f"{names[int(i)]} (node {int(i)})" if int(i) in names else f"node {int(i)}" for i in nodes]


def element_names(ds, elements: Sequence[int]) -> list[str]:
    """Legend names of ``elements``: ``beam element 5`` (the member's name and the element's place in
    the member, counted from 0 at its start), else ``element i``."""
    members = _members(ds)
    out = []
    for e in elements:
        e = int(e)
        if members is None:
            out.append(f"element {e}")
            continue
        member_of, member_names = members
        k = int(member_of[e])
        local = int(np.count_nonzero(member_of[:e] == k))
        out.append(f"{member_names[k]} element {local}")
    return out


#: A series whose peak |value| is below this times the figure's scale of that quantity is round-off: it is
#: drawn as zero on that scale and its bound is stated, not drawn as a signal.
ROUND_OFF = 1e-9


def _round_off(values: np.ndarray, scale: float) -> float | None:
    """The peak |values| if it is round-off on ``scale`` (below ROUND_OFF·scale, or exactly zero)."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    peak = float(np.max(np.abs(finite))) if finite.size else 0.0
    if peak == 0.0 or (scale > 0 and peak < ROUND_OFF * scale):
        return peak
    return None


def _unit_text(unit: str) -> str:
    return with_unit("", unit)[2:-1] if unit else ""


def _bound(peak: float, unit: str) -> str:
    u = f" {_unit_text(unit)}" if unit else ""
    return "≡ 0" if peak == 0.0 else f"round-off: peak {peak:.1e}{u}"


def _series(ax, t, values, label: str, scale: float, unit: str, **style) -> bool:
    """Draw one series; round-off on ``scale`` is drawn as zero with its bound in the legend. True if it
    was round-off."""
    peak = _round_off(values, scale)
    if peak is None:
        ax.plot(t, values, label=label, **style)
        return False
    ax.plot(
        t, np.zeros_like(np.asarray(values, dtype=float)), label=f"{label} ({_bound(peak, unit)})", **style
    )
    return True


def _zero_panel(ax, scale: float) -> None:
    """A panel whose every series is round-off: show the figure's scale, not the round-off's."""
    ax.set_ylim(-scale if scale > 0 else -1.0, scale if scale > 0 else 1.0)


def _legend(ax, ncols: int) -> None:
    """Legend in one row above the axes, out of the data."""
    ax.legend(
        loc="lower left",
        bbox_to_anchor=(0.0, 1.0),
        ncols=max(1, ncols),
        borderaxespad=0.2,
        handlelength=2.2,
        columnspacing=1.5,
    )


def default_nodes(ds) -> list[int]:
    """Nodes to plot: the ``plot_nodes`` attribute, else the first and last node."""
    if "plot_nodes" in ds.attrs:
        return [int(i) for i in np.atleast_1d(ds.attrs["plot_nodes"])]
    n = ds.sizes["node"]
    return sorted({0, n - 1})


def default_elements(ds) -> list[int]:
    """Elements to plot: the ``plot_elements`` attribute, else the first and the middle element."""
    if "plot_elements" in ds.attrs:
        return [int(i) for i in np.atleast_1d(ds.attrs["plot_elements"])]
    n = ds.sizes["element"]
    return sorted({0, n // 2})


# ---------------------------------------------------------------------------------------------- figures
def _energy_scale(ds) -> float:
    """The largest magnitude of the energy terms over the stored steps (J): the energy figure's scale."""
    names = (
        "energy_total",
        "energy_kinetic",
        "energy_strain",
        "energy_gravity",
        "work_external",
        "work_reactions",
        "dissipation",
    )
    peaks = [float(np.nanmax(np.abs(ds[n].values))) for n in names if n in ds.variables and ds[n].size]
    return max(peaks, default=0.0)


@_style
def energy_figure(ds) -> Figure:
    """Energy components T, V, E = T + V, external work W (and of the supports W_r) against time; the
    cumulative dissipation D in its own panel when it is not zero (it is often orders of magnitude below
    E); below, the energy balance residual E − E₀ − W + D. Units are those of the dataset."""
    t, xlabel = _axis(ds)
    unit = unit_of(ds, "energy_total")
    damped = np.any(np.abs(ds["dissipation"].values) > 0)
    fig = _figure(5.4 if damped else 4.2)
    ratios = [2.2, 1, 1] if damped else [2.2, 1]
    axes = fig.subplots(len(ratios), 1, sharex=True, height_ratios=ratios)
    top, bottom = axes[0], axes[-1]
    scale = _energy_scale(ds)
    gravity = "energy_gravity" in ds and np.any(np.abs(ds["energy_gravity"].values) > 0)
    reactions = "work_reactions" in ds and np.any(np.abs(ds["work_reactions"].values) > 0)
    total = "total $E = T + V + V_g$" if gravity else "total $E = T + V$"
    series = [
        ("energy_total", total, {"color": "k"}),
        ("energy_kinetic", "kinetic $T$", {"color": "C0"}),
        ("energy_strain", "strain $V$", {"color": "C3"}),
    ]
    if gravity:
        series.append(("energy_gravity", "gravity $V_g$", {"color": "C5"}))
    series.append(("work_external", "external work $W$", {"color": "C2", "ls": "--"}))
    if reactions:
        series.append(("work_reactions", "work of supports $W_r$", {"color": "C7", "ls": "--"}))
    zero = [_series(top, t, ds[n].values, label, scale, unit, **style) for n, label, style in series]
    if all(zero):
        _zero_panel(top, scale)
    top.set_ylabel(with_unit("energy", unit))
    _legend(top, ncols=3 if gravity or reactions else 4)
    if damped:
        mid = axes[1]
        mid.plot(t, ds["dissipation"].values, color="C1", ls="-.")
        mid.set_ylabel(with_unit("dissipation $D$", unit))
        peak = float(np.nanmax(np.abs(ds["dissipation"].values)))
        if scale > 0:
            mid.text(
                0.01,
                0.95,
                f"peak D = {peak:.3g} {_unit_text(unit)} = {peak / scale:.2g} of the energy scale",
                transform=mid.transAxes,
                va="top",
                fontsize=7,
            )
    fig.suptitle(_title(ds))
    res = ds["energy_balance_residual"].values
    bottom.plot(t, res, color="C4")
    bottom.axhline(0.0, color="0.5", lw=0.6)
    name = "$E - E_0 - W - W_r + D$" if reactions else "$E - E_0 - W + D$"
    bottom.set_ylabel(with_unit(f"residual\n{name}", unit))
    peak = float(np.nanmax(np.abs(res))) if res.size else 0.0
    if scale > 0 and peak < 1e-6 * scale:  # the balance holds to round-off: say so in the panel
        bottom.text(
            0.01,
            0.95,
            f"round-off: |residual| ≤ {peak:.1e} {_unit_text(unit)} "
            f"({peak / scale:.1e} of the energy scale {scale:.3g} {_unit_text(unit)})",
            transform=bottom.transAxes,
            va="top",
            fontsize=7,
        )
    bottom.set_xlabel(xlabel)
    bottom.set_xlim(np.min(t), np.max(t))
    return fig


def plot_energy(ds, path: str | Path) -> Path:
    """:func:`energy_figure` saved to ``path`` (PNG)."""
    return _save(energy_figure(ds), Path(path))


def _length_scale(ds) -> float:
    """The model's size (m): the diagonal of its reference configuration."""
    if not {"x0", "y0"} <= set(ds.variables):
        return 0.0
    x0, y0 = np.asarray(ds["x0"].values), np.asarray(ds["y0"].values)
    return float(np.hypot(np.ptp(x0), np.ptp(y0))) if x0.size else 0.0


@_style
def momentum_figure(ds) -> Figure:
    """Linear momentum P_x, P_y and angular momentum H about the origin against time. A component at
    round-off (below :data:`ROUND_OFF` of the largest |P|, for H of |P| times the model's size) is drawn as
    zero with its bound in the legend."""
    t, xlabel = _axis(ds)
    fig = _figure(3.8)
    top, bottom = fig.subplots(2, 1, sharex=True)
    unit_p = unit_of(ds, "momentum_x")
    unit_h = unit_of(ds, "angular_momentum")
    px, py, h = (np.asarray(ds[n].values) for n in ("momentum_x", "momentum_y", "angular_momentum"))
    scale_p = float(np.nanmax(np.abs(np.concatenate([px, py])))) if px.size else 0.0
    scale_h = max(float(np.nanmax(np.abs(h))) if h.size else 0.0, scale_p * _length_scale(ds))
    zx = _series(top, t, px, "$P_x$", scale_p, unit_p, color="C0")
    zy = _series(top, t, py, "$P_y$", scale_p, unit_p, color="C3", ls="--")
    if zx and zy:
        _zero_panel(top, scale_p)
    top.set_ylabel(with_unit("linear momentum", unit_p))
    _legend(top, ncols=2)
    fig.suptitle(_title(ds))
    if _series(bottom, t, h, "$H$", scale_h, unit_h, color="k"):
        _zero_panel(bottom, scale_h)
        _legend(bottom, ncols=1)
    bottom.set_ylabel(with_unit("angular momentum\n$H$", unit_h))
    bottom.set_xlabel(xlabel)
    bottom.set_xlim(np.min(t), np.max(t))
    return fig


def plot_momentum(ds, path: str | Path) -> Path:
    """:func:`momentum_figure` saved to ``path`` (PNG)."""
    return _save(momentum_figure(ds), Path(path))


@_style
def displacements_figure(ds, nodes: Sequence[int] | None = None) -> Figure:
    """Displacements u_x = x − x₀, u_y = y − y₀ and rotation θ of ``nodes`` against time (or λ), named by
    the model (``beam.end (node 10)``). A history at round-off (below :data:`ROUND_OFF` of the model's size,
    for θ of 1 rad) is drawn as zero with its bound in the legend."""
    t, _ = _axis(ds)
    nodes = default_nodes(ds) if nodes is None else [int(n) for n in nodes]
    labels = node_names(ds, nodes)
    fig = _figure(5.0)
    axes = fig.subplots(3, 1, sharex=True)
    x0, y0 = ds["x0"].values, ds["y0"].values
    x, y, th = ds["x"].values, ds["y"].values, ds["theta"].values
    ux, uy = x[:, nodes] - x0[nodes], y[:, nodes] - y0[nodes]
    ulen = unit_of(ds, "x")
    urot = unit_of(ds, "theta")
    scale_u = max(_length_scale(ds), float(np.nanmax(np.abs(np.concatenate([ux, uy], axis=1)))))
    scale_t = max(1.0, float(np.nanmax(np.abs(th[:, nodes]))))
    zero = {0: [], 1: [], 2: []}
    for k, label in enumerate(labels):
        style = {"color": f"C{k % 10}", **_markers(ds)}
        zero[0].append(_series(axes[0], t, ux[:, k], label, scale_u, ulen, **style))
        zero[1].append(_series(axes[1], t, uy[:, k], label, scale_u, ulen, **style))
        zero[2].append(_series(axes[2], t, th[:, nodes[k]], label, scale_t, urot, **style))
    for row, scale in ((0, scale_u), (1, scale_u), (2, scale_t)):
        if all(zero[row]):
            _zero_panel(axes[row], scale)
        if any(zero[row]) and row > 0:  # the panel's own legend states the round-off bounds
            _legend(axes[row], ncols=min(len(labels), 3))
    ylabels = (with_unit("$u_x$", ulen), with_unit("$u_y$", ulen), with_unit(r"$\theta$", urot))
    return _finish_stack(fig, axes, ylabels, labels, ds)


def plot_displacements(ds, path: str | Path, nodes: Sequence[int] | None = None) -> Path:
    """:func:`displacements_figure` saved to ``path`` (PNG)."""
    return _save(displacements_figure(ds, nodes), Path(path))


@_style
def resultants_figure(ds, elements: Sequence[int] | None = None) -> Figure:
    """Axial force N, shear force Q and bending moment M of ``elements`` against time (or λ), named by the
    model (``beam element 5``).

    A Q or M history whose peak is below :data:`NEGLIGIBLE` times the element's peak |N| (for M, times |N|
    and the element's length) is not drawn as a signal: it is either negligible against N or, as in a
    weightless hinged link (a two-force member), round-off of the stiff section (GA·ε·ℓ/L). Its panel
    states its peak instead."""
    t, _ = _axis(ds)
    elements = default_elements(ds) if elements is None else [int(e) for e in elements]
    labels = element_names(ds, elements)
    units = {name: unit_of(ds, name) for name in ("N", "Q", "M")}
    fig = _figure(5.0)
    axes = fig.subplots(3, 1, sharex=True)
    notes: dict[int, list[str]] = {1: [], 2: []}
    for k, (e, label) in enumerate(zip(elements, labels, strict=True)):
        style = {"color": f"C{k % 10}", "label": label, "lw": 1.0, **_markers(ds)}
        hidden = negligible_resultants(ds, e)
        for row, (ax, name) in enumerate(zip(axes, ("N", "Q", "M"), strict=True)):
            if name in hidden:
                notes[row].append(
                    f"{label}: |{name}| ≤ {hidden[name]:.1e} {_unit_text(units[name])} "
                    f"(< {NEGLIGIBLE:g}·|N|), not drawn"
                )
                ax.plot([], [], **style)  # keeps the colour order of the legend
                continue
            ax.plot(t, ds[name].values[:, e], **style)
    for row, lines in notes.items():
        if lines:
            axes[row].text(0.01, 0.97, "\n".join(lines), transform=axes[row].transAxes, va="top", fontsize=7)
    ylabels = (
        with_unit("axial force $N$", units["N"]),
        with_unit("shear force $Q$", units["Q"]),
        with_unit("moment $M$", units["M"]),
    )
    return _finish_stack(fig, axes, ylabels, labels, ds)


def plot_resultants(ds, path: str | Path, elements: Sequence[int] | None = None) -> Path:
    """:func:`resultants_figure` saved to ``path`` (PNG)."""
    return _save(resultants_figure(ds, elements), Path(path))


#: Relative size below which plot_resultants does not draw Q (M) as a signal: peak |Q| (|M| / L_e) below
#: this times the element's peak |N|.
NEGLIGIBLE = 1e-5


def negligible_resultants(ds, e: int) -> dict[str, float]:
    """Of Q and M of element e, those :func:`plot_resultants` does not draw, with their peak (N, N m):
    peak |Q| < NEGLIGIBLE·peak |N|, peak |M| < NEGLIGIBLE·peak |N|·L_e."""
    if ds.sizes.get("time", ds.sizes.get("step", 0)) == 0:
        return {}
    peak = {name: float(np.nanmax(np.abs(ds[name].values[:, e]))) for name in ("N", "Q", "M")}
    limit = {"Q": NEGLIGIBLE * peak["N"], "M": NEGLIGIBLE * peak["N"] * _element_length(ds, e)}
    return {name: peak[name] for name in ("Q", "M") if peak[name] < limit[name]}


def _element_length(ds, e: int) -> float:
    """Reference length (m) of element e from the dataset's x0, y0 and connectivity; 1 without them."""
    if not {"x0", "y0", "connectivity"} <= set(ds.variables):
        return 1.0
    a, b = (int(i) for i in ds["connectivity"].values[e][[0, -1]])
    x0, y0 = ds["x0"].values, ds["y0"].values
    return float(np.hypot(x0[b] - x0[a], y0[b] - y0[a]))


def _markers(ds) -> dict:
    """Static load steps are few: mark them."""
    return {"marker": "o", "ms": 3} if is_static(ds) else {}


def _finish_stack(fig, axes, ylabels, labels, ds) -> Figure:
    """Labels, legend, title and limits of a stack of panels sharing the time (or λ) axis."""
    t, xlabel = _axis(ds)
    for ax, ylabel in zip(axes, ylabels, strict=True):
        ax.set_ylabel(ylabel)
    _legend(axes[0], ncols=min(len(labels), 4))
    fig.suptitle(_title(ds))
    axes[-1].set_xlabel(xlabel)
    axes[-1].set_xlim(np.min(t), np.max(t))
    return fig


def snapshot_indices(ds, times: Sequence[float] | None = None, count: int = 9) -> list[int]:
    """Indices of the stored steps nearest to ``times`` (s, or λ for static), else ``count`` evenly
    spaced ones from the first to the last."""
    t, _ = _axis(ds)
    if len(t) == 0:
        return []
    if times is None:
        times = np.linspace(t[0], t[-1], max(1, int(count)))
    idx = [int(np.argmin(np.abs(t - float(s)))) for s in times if t[0] - 1e-9 <= float(s) <= t[-1] + 1e-9]
    return list(dict.fromkeys(idx)) or [len(t) - 1]


@_style
def shapes_figure(ds, times: Sequence[float] | None = None, count: int = 9) -> Figure:
    """Deformed shapes at several times (or load factors), coloured by time, with the reference shape
    dashed: the classic flying-beam snapshot picture."""
    import matplotlib as mpl

    t, xlabel = _axis(ds)
    idx = snapshot_indices(ds, times, count)
    conn = ds["connectivity"].values
    x, y = ds["x"].values, ds["y"].values
    xs, ys = x[idx], y[idx]
    span_x = max(float(np.nanmax(xs) - np.nanmin(xs)), 1e-9)
    span_y = max(float(np.nanmax(ys) - np.nanmin(ys)), 1e-9)
    height = float(np.clip(0.85 * WIDTH * span_y / span_x + 0.9, 2.6, 6.5))
    fig = _figure(height)
    ax = fig.subplots()
    cmap = mpl.colormaps["viridis"]
    lo, hi = (t[idx[0]], t[idx[-1]]) if len(idx) > 1 else (t[0], t[0] + 1.0)
    norm = mpl.colors.Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1.0)
    ax.plot(_segments(ds["x0"].values, conn), _segments(ds["y0"].values, conn), color="0.6", ls="--", lw=0.8)
    for i in idx:
        color = cmap(norm(t[i]))
        ax.plot(_segments(x[i], conn), _segments(y[i], conn), color=color, lw=1.4, solid_capstyle="round")
        ax.plot(x[i], y[i], ls="none", marker="o", ms=1.2 if len(idx) > 10 else 1.8, color=color)
    for n in _marked_nodes(ds):
        ax.plot(x[idx, n], y[idx, n], ls="none", marker="o", ms=3.5, mfc="white", mec="k", mew=0.7, zorder=5)
    ax.set_aspect("equal", adjustable="datalim")
    ulen = unit_of(ds, "x")
    ax.set_xlabel(with_unit("$x$", ulen))
    ax.set_ylabel(with_unit("$y$", ulen))
    fig.suptitle(_title(ds))
    bar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.9, pad=0.02, aspect=30)
    bar.set_label(xlabel)
    bar.ax.yaxis.set_major_locator(mpl.ticker.MaxNLocator(nbins=6))
    bar.ax.tick_params(labelsize=7)
    return fig


def plot_shapes(ds, path: str | Path, times: Sequence[float] | None = None, count: int = 9) -> Path:
    """:func:`shapes_figure` saved to ``path`` (PNG)."""
    return _save(shapes_figure(ds, times, count), Path(path))


def _marked_nodes(ds) -> list[int]:
    """Nodes drawn as open circles on the shapes: the loaded nodes (``loaded_nodes`` attribute)."""
    if "loaded_nodes" in ds.attrs:
        return [int(i) for i in np.atleast_1d(ds.attrs["loaded_nodes"])]
    return []


def _segments(values: np.ndarray, conn: np.ndarray) -> np.ndarray:
    """(3, ne) array: element start, end, NaN — one polyline per element, gaps between members."""
    out = np.full((3, len(conn)), np.nan)
    out[0] = values[conn[:, 0]]
    out[1] = values[conn[:, 1]]
    return out


def make_figures(
    ds,
    *,
    nodes: Sequence[int] | None = None,
    elements: Sequence[int] | None = None,
    snapshot_times: Sequence[float] | None = None,
    snapshots: int | None = None,
) -> dict[str, Figure]:
    """Every figure for ``ds``, unsaved, by file name (``energy.png``, …): what :func:`plot_all` writes.
    Defaults come from the dataset's ``plot_nodes``, ``plot_elements``, ``snapshot_times`` and
    ``snapshots`` attributes. Empty without stored steps."""
    if snapshot_times is None and "snapshot_times" in ds.attrs:
        snapshot_times = [float(s) for s in np.atleast_1d(ds.attrs["snapshot_times"])]
    count = int(snapshots if snapshots is not None else ds.attrs.get("snapshots", 9))
    if ds.sizes.get("time", ds.sizes.get("step", 0)) == 0:
        return {}
    figs: dict[str, Figure] = {}
    if not is_static(ds):
        figs["energy.png"] = energy_figure(ds)
        figs["momentum.png"] = momentum_figure(ds)
    figs["displacements.png"] = displacements_figure(ds, nodes)
    figs["resultants.png"] = resultants_figure(ds, elements)
    figs["shapes.png"] = shapes_figure(ds, snapshot_times, count)
    return figs


def plot_all(
    ds,
    out_dir: str | Path,
    *,
    nodes: Sequence[int] | None = None,
    elements: Sequence[int] | None = None,
    snapshot_times: Sequence[float] | None = None,
    snapshots: int | None = None,
) -> list[Path]:
    """Write every figure of :func:`make_figures` for ``ds`` into ``out_dir`` and return their paths.
    ``ds`` is an ``xarray.Dataset`` of ``results.nc`` or the in-memory :class:`reissner.io.memory.Results`
    of a run (the same variables and attributes)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = make_figures(
        ds, nodes=nodes, elements=elements, snapshot_times=snapshot_times, snapshots=snapshots
    )
    if not figs:
        log.warning("no stored steps: no figures")
    return [_save(fig, out / name) for name, fig in figs.items()]
