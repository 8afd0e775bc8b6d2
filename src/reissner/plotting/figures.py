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
    "axes.formatter.use_mathtext": True,
}
WIDTH = 6.5  # in


def _figure(height: float, **kw) -> Figure:
    fig = Figure(figsize=(WIDTH, height), layout="constrained", **kw)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path) -> Path:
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
    return np.asarray(ds["time"].values), "time $t$ (s)"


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
        return f"{name} — {integ}" + (f" ({p})" if p else "") + f", $\\Delta t$ = {ds.attrs.get('dt', 0):g} s"
    return f"{name} — static"


def _greek(key: str) -> str:
    symbols = {
        "alpha": r"$\alpha$",
        "beta": r"$\beta$",
        "hht_alpha": r"$\alpha_H$",
        "rho_inf": r"$\rho_\infty$",
    }
    return symbols.get(key, key)


def _labels(ds, attr: str, indices: Sequence[int], kind: str) -> list[str]:
    try:
        names = json.loads(ds.attrs.get(attr, "")) if isinstance(ds.attrs.get(attr), str) else None
    except ValueError:
        names = None
    out = []
    for k, i in enumerate(indices):
        label = f"{kind} {i}"
        if names and k < len(names) and names[k] and names[k] != str(i):
            label += f" ({names[k]})"
        out.append(label)
    return out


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
@_style
def plot_energy(ds, path: str | Path) -> Path:
    """Energy components T, V, E = T + V, external work W and dissipation D (J) against time, and below
    the energy balance residual E − E₀ − W + D (J)."""
    t, xlabel = _axis(ds)
    fig = _figure(4.2)
    top, bottom = fig.subplots(2, 1, sharex=True, height_ratios=[2.2, 1])
    gravity = "energy_gravity" in ds and np.any(np.abs(ds["energy_gravity"].values) > 0)
    reactions = "work_reactions" in ds and np.any(np.abs(ds["work_reactions"].values) > 0)
    total = "total $E = T + V + V_g$" if gravity else "total $E = T + V$"
    top.plot(t, ds["energy_total"], color="k", label=total)
    top.plot(t, ds["energy_kinetic"], color="C0", label="kinetic $T$")
    top.plot(t, ds["energy_strain"], color="C3", label="strain $V$")
    if gravity:
        top.plot(t, ds["energy_gravity"], color="C5", label="gravity $V_g$")
    top.plot(t, ds["work_external"], color="C2", ls="--", label="external work $W$")
    if reactions:
        top.plot(t, ds["work_reactions"], color="C7", ls="--", label="work of supports $W_r$")
    if np.any(np.abs(ds["dissipation"].values) > 0):
        top.plot(t, ds["dissipation"], color="C1", ls="-.", label="dissipation $D$")
    top.set_ylabel("energy (J)")
    _legend(top, ncols=4)
    fig.suptitle(_title(ds))
    res = ds["energy_balance_residual"].values
    bottom.plot(t, res, color="C4")
    bottom.axhline(0.0, color="0.5", lw=0.6)
    bottom.set_ylabel("$E - E_0 - W - W_r + D$ (J)" if reactions else "$E - E_0 - W + D$ (J)")
    bottom.set_xlabel(xlabel)
    bottom.set_xlim(np.min(t), np.max(t))
    return _save(fig, Path(path))


@_style
def plot_momentum(ds, path: str | Path) -> Path:
    """Linear momentum P_x, P_y (kg m/s) and angular momentum H about the origin (kg m²/s) against time."""
    t, xlabel = _axis(ds)
    fig = _figure(3.8)
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(t, ds["momentum_x"], color="C0", label="$P_x$")
    top.plot(t, ds["momentum_y"], color="C3", ls="--", label="$P_y$")
    top.set_ylabel("linear momentum (kg m/s)")
    _legend(top, ncols=2)
    fig.suptitle(_title(ds))
    bottom.plot(t, ds["angular_momentum"], color="k", label="$H$")
    bottom.set_ylabel("angular momentum\n$H$ (kg m$^2$/s)")
    bottom.set_xlabel(xlabel)
    bottom.set_xlim(np.min(t), np.max(t))
    return _save(fig, Path(path))


@_style
def plot_displacements(ds, path: str | Path, nodes: Sequence[int] | None = None) -> Path:
    """Displacements u_x = x − x₀, u_y = y − y₀ (m) and rotation θ (rad) of ``nodes`` against time (or λ)."""
    t, _ = _axis(ds)
    nodes = default_nodes(ds) if nodes is None else [int(n) for n in nodes]
    labels = _labels(ds, "plot_node_labels", nodes, "node")
    fig = _figure(5.0)
    axes = fig.subplots(3, 1, sharex=True)
    x0, y0 = ds["x0"].values, ds["y0"].values
    for k, (n, label) in enumerate(zip(nodes, labels, strict=True)):
        style = {"color": f"C{k % 10}", "label": label, **_markers(ds)}
        axes[0].plot(t, ds["x"].values[:, n] - x0[n], **style)
        axes[1].plot(t, ds["y"].values[:, n] - y0[n], **style)
        axes[2].plot(t, ds["theta"].values[:, n], **style)
    return _finish_stack(fig, axes, ("$u_x$ (m)", "$u_y$ (m)", r"$\theta$ (rad)"), labels, ds, path)


@_style
def plot_resultants(ds, path: str | Path, elements: Sequence[int] | None = None) -> Path:
    """Axial force N, shear force Q (N) and bending moment M (N m) of ``elements`` against time (or λ).

    A Q or M history whose peak is below :data:`NEGLIGIBLE` times the element's peak |N| (for M, times |N|
    and the element's length) is not drawn as a signal: it is either negligible against N or, as in a
    weightless hinged link (a two-force member), round-off of the stiff section (GA·ε·ℓ/L). Its panel
    states its peak instead."""
    t, _ = _axis(ds)
    elements = default_elements(ds) if elements is None else [int(e) for e in elements]
    labels = _labels(ds, "plot_element_labels", elements, "element")
    fig = _figure(5.0)
    axes = fig.subplots(3, 1, sharex=True)
    notes: dict[int, list[str]] = {1: [], 2: []}
    for k, (e, label) in enumerate(zip(elements, labels, strict=True)):
        style = {"color": f"C{k % 10}", "label": label, "lw": 1.0, **_markers(ds)}
        hidden = negligible_resultants(ds, e)
        for row, (ax, name) in enumerate(zip(axes, ("N", "Q", "M"), strict=True)):
            if name in hidden:
                unit = "N" if name == "Q" else "N m"
                notes[row].append(
                    f"{label}: |{name}| ≤ {hidden[name]:.1e} {unit} (< {NEGLIGIBLE:g}·|N|), not drawn"
                )
                ax.plot([], [], **style)  # keeps the colour order of the legend
                continue
            ax.plot(t, ds[name].values[:, e], **style)
    for row, lines in notes.items():
        if lines:
            axes[row].text(0.01, 0.97, "\n".join(lines), transform=axes[row].transAxes, va="top", fontsize=7)
    ylabels = ("axial force $N$ (N)", "shear force $Q$ (N)", "moment $M$ (N m)")
    return _finish_stack(fig, axes, ylabels, labels, ds, path)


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


def _finish_stack(fig, axes, ylabels, labels, ds, path) -> Path:
    """Labels, legend, title and limits of a stack of panels sharing the time (or λ) axis; save."""
    t, xlabel = _axis(ds)
    for ax, ylabel in zip(axes, ylabels, strict=True):
        ax.set_ylabel(ylabel)
    _legend(axes[0], ncols=min(len(labels), 4))
    fig.suptitle(_title(ds))
    axes[-1].set_xlabel(xlabel)
    axes[-1].set_xlim(np.min(t), np.max(t))
    return _save(fig, Path(path))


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
def plot_shapes(ds, path: str | Path, times: Sequence[float] | None = None, count: int = 9) -> Path:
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
    ax.set_xlabel("$x$ (m)")
    ax.set_ylabel("$y$ (m)")
    fig.suptitle(_title(ds))
    bar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax, shrink=0.9, pad=0.02, aspect=30)
    bar.set_label(xlabel)
    bar.ax.yaxis.set_major_locator(mpl.ticker.MaxNLocator(nbins=6))
    bar.ax.tick_params(labelsize=7)
    return _save(fig, Path(path))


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


def plot_all(
    ds,
    out_dir: str | Path,
    *,
    nodes: Sequence[int] | None = None,
    elements: Sequence[int] | None = None,
    snapshot_times: Sequence[float] | None = None,
    snapshots: int | None = None,
) -> list[Path]:
    """Write every figure for ``ds`` into ``out_dir`` and return their paths. Defaults come from the
    dataset's ``plot_nodes``, ``plot_elements``, ``snapshot_times`` and ``snapshots`` attributes."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if snapshot_times is None and "snapshot_times" in ds.attrs:
        snapshot_times = [float(s) for s in np.atleast_1d(ds.attrs["snapshot_times"])]
    count = int(snapshots if snapshots is not None else ds.attrs.get("snapshots", 9))
    paths = []
    n_steps = ds.sizes.get("time", ds.sizes.get("step", 0))
    if n_steps == 0:
        log.warning("no stored steps: no figures")
        return paths
    if is_static(ds):
        paths.append(plot_shapes(ds, out / "shapes.png", snapshot_times, count))
        paths.append(plot_displacements(ds, out / "displacements.png", nodes))
        paths.append(plot_resultants(ds, out / "resultants.png", elements))
        return paths
    paths.append(plot_energy(ds, out / "energy.png"))
    paths.append(plot_momentum(ds, out / "momentum.png"))
    paths.append(plot_displacements(ds, out / "displacements.png", nodes))
    paths.append(plot_resultants(ds, out / "resultants.png", elements))
    paths.append(plot_shapes(ds, out / "shapes.png", snapshot_times, count))
    return paths
