"""The sweep's table (Parquet, CSV), its netCDF (cases as a dimension) and the summary figures.

Columns, in order: ``case`` (the case id), ``index``, ``label``, ``role``, ``series``, one column per
parameter (named by its key path), ``status``, ``message``, the metrics
(:data:`reissner.sweeps._metrics.CORE_METRICS`, then the noise and displacement columns) and, with a
reference case, ``disp_error_NODE``: the largest distance between the node's displacement and the
reference's (interpolated to the case's times), over the largest displacement of the reference.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from reissner.sweeps._metrics import CORE_METRICS
from reissner.sweeps._spec import Sweep, value_text

__all__ = ["build_table", "write_outputs", "plot_sweep", "displacement_error", "column_label"]

log = logging.getLogger(__name__)


def displacement_error(history: dict, reference: dict) -> float:
    """max_t ‖u(t) − u_ref(t)‖ / max_t ‖u_ref(t)‖ over the times both runs reached; NaN without overlap."""
    t = np.asarray(history["t"])
    tr = np.asarray(reference["t"])
    if t.size == 0 or tr.size < 2:
        return math.nan
    inside = (t >= tr[0] - 1e-12) & (t <= tr[-1] + 1e-12)
    if not inside.any():
        return math.nan
    t = t[inside]
    dx = np.asarray(history["ux"])[inside] - np.interp(t, tr, reference["ux"])
    dy = np.asarray(history["uy"])[inside] - np.interp(t, tr, reference["uy"])
    size = float(np.max(np.hypot(reference["ux"], reference["uy"])))
    return float(np.max(np.hypot(dx, dy)) / size) if size > 0 else math.nan


def build_table(sweep: Sweep, records: dict[str, dict]):
    """A pandas DataFrame with one row per case of ``sweep`` (the reference first), from the ``records``."""
    import pandas as pd

    ref = records.get(sweep.reference.id) if sweep.reference else None
    rows = []
    for case in sweep.all_cases:
        rec = records.get(case.id, {})
        row: dict[str, Any] = {
            "case": case.id,
            "index": case.index,
            "label": case.label,
            "role": case.role,
            "series": case.series,
        }
        for key in sweep.parameters:
            row[key] = case.parameters.get(key)
        row["status"] = rec.get("status", "missing")
        row["message"] = rec.get("message", "")
        metrics = rec.get("metrics", {})
        for key in CORE_METRICS:
            row[key] = metrics.get(key, math.nan)
        for key, value in metrics.items():
            if key not in row:
                row[key] = value
        if sweep.reference is not None:
            for lab, hist in (rec.get("histories") or {}).items():
                ref_hist = (ref or {}).get("histories", {}).get(lab)
                row[f"disp_error_{lab}"] = displacement_error(hist, ref_hist) if ref_hist else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    for key in sweep.parameters:  # a column of numbers (ints with gaps become floats), else of strings
        col = table[key]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in col.dropna()):
            table[key] = col.map(_text)
    return table


def _text(v) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)


def write_outputs(table, sweep: Sweep, out: str | Path) -> list[Path]:
    """Write ``sweep.parquet``, ``sweep.csv``, ``sweep.nc`` and the figures into ``out``; returns paths."""
    out = Path(out)
    paths = [out / "sweep.parquet", out / "sweep.csv", out / "sweep.nc"]
    table.to_parquet(paths[0], index=False)
    table.to_csv(paths[1], index=False)
    to_dataset(table, sweep).to_netcdf(paths[2])
    try:
        paths += plot_sweep(table, sweep, out)
    except ImportError:  # matplotlib is an extra
        log.warning("matplotlib is not installed: no sweep figures")
    return paths


def to_dataset(table, sweep: Sweep):
    """The table as an ``xarray.Dataset`` with dimension ``case`` (coordinate: the case ids)."""
    import xarray as xr

    data = {}
    for col in table.columns:
        if col == "case":
            continue
        values = table[col].to_numpy()
        if values.dtype == object:
            values = values.astype(str)
        data[col] = ("case", values)
    ds = xr.Dataset(data, coords={"case": table["case"].to_numpy().astype(str)})
    ds.attrs.update(
        {
            "title": f"reissner sweep: {sweep.name}",
            "sweep_file": sweep.source,
            "parameters": json.dumps(sweep.parameters),
            "varied": json.dumps(sweep.varied),
            "unit_system": sweep_unit_system(sweep),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
    )
    return ds


# ================================================================================================ figures
#: Axis labels of the table's columns: scheme parameters and the core metrics, with ``{quantity}`` where
#: the unit of that quantity (:data:`reissner.io.results_schema.QUANTITIES`) in the model's unit system goes.
LABELS = {
    "dt": "time step $\\Delta t${time}",
    "t_end": "end time{time}",
    "alpha": "$\\alpha$",
    "beta": "$\\beta$",
    "gamma": "$\\gamma$",
    "hht_alpha": "$\\alpha_H$",
    "rho_inf": "$\\rho_\\infty$",
    "c": "$c$",
    "integrator": "integrator",
    "n_elements": "elements per member",
    "wall_time": "wall time (s)",
    "steps": "steps done",
    "n_steps": "steps",
    "newton_mean": "Newton iterations per step (mean)",
    "newton_max": "Newton iterations per step (max)",
    "energy_drift": "energy drift $E - E_0 - W$ at the end{energy}",
    "energy_drift_max": "largest |energy drift|{energy}",
    "energy_drift_rel": "largest |energy drift| / energy scale",
    "dissipation": "dissipation $D$ at the end{energy}",
    "balance_residual_max": "largest |balance residual|{energy}",
    "momentum_drift": "linear momentum drift{momentum}",
    "angular_momentum_drift": "angular momentum drift{angular_momentum}",
}
_RESULTANT_QUANTITY = {"N": "force", "Q": "force", "M": "moment"}


def sweep_unit_system(sweep: Sweep) -> str:
    """The unit system the sweep's base model file declares (``unit_system``; SI for a library model)."""
    return str(sweep.base.raw.get("unit_system", "SI")) if sweep.base.kind == "file" else "SI"


def _unit(quantity: str, unit_system: str) -> str:
    """`` (unit)`` of ``quantity`` in ``unit_system``, ``kg m^2/s`` written ``kg m$^2$/s``; ``""`` where
    the system names none."""
    import re

    from reissner.io.results_schema import quantity_units

    unit = quantity_units(quantity, unit_system)
    if not unit:
        return ""
    return " (" + re.sub(r"\^(-?\d+)", r"$^{\1}$", unit) + ")"


def _place(lab: str) -> str:
    """A column's node or element label back in the model's words: ``beam_element_0`` → beam element 0,
    ``beam_end`` → beam.end, ``beam_node_3`` → beam node 3."""
    import re

    m = re.fullmatch(r"(.+)_(element|node)_(-?\d+)", lab)
    if m:
        return f"{m[1]} {m[2]} {m[3]}"
    m = re.fullmatch(r"(.+)_(start|end)", lab)
    if m:
        return f"{m[1]}.{m[2]}"
    return f"node {lab}" if lab.isdigit() else lab


def column_label(key: str, unit_system: str = "SI") -> str:
    """The axis label of a table column or parameter key path, with its unit in ``unit_system``
    (:data:`reissner.io.results_schema.UNIT_SYSTEMS`): ``analysis.beta`` → β,
    ``noise_Q_beam_element_0`` → high-frequency rms of Q, beam element 0 (N)."""
    import re

    units = {q: _unit(q, unit_system) for q in ("time", "energy", "momentum", "angular_momentum")}
    name = key.rsplit(".", 1)[-1]
    if name in LABELS:
        return LABELS[name].format(**units)
    m = re.fullmatch(r"noise_([NQM])_(.+)", key)
    if m:
        return (
            f"high-frequency rms of ${m[1]}$, {_place(m[2])}{_unit(_RESULTANT_QUANTITY[m[1]], unit_system)}"
        )
    m = re.fullmatch(r"u([xy])_(.+)_at_(.+)", key)
    if m:
        from reissner.io.results_schema import quantity_units

        second = quantity_units("time", unit_system)
        at = f"{m[3]} {second}" if second else m[3]
        return f"$u_{m[1]}$ of {_place(m[2])} at $t$ = {at}{_unit('length', unit_system)}"
    m = re.fullmatch(r"disp_error_(.+)", key)
    if m:
        return f"displacement error of {_place(m[1])} / reference's largest"
    return key


def _numeric(table, key: str) -> bool:
    col = table[key]
    return col.dtype.kind in "if"


def _axes(table, sweep: Sweep) -> tuple[str | None, str | None, list[str]]:
    """(x, y, group keys) of the figures: the numeric varied parameters give x (and y), the others group."""
    cases = table[table["role"] == "case"]
    varied = [k for k in sweep.varied if cases[k].nunique(dropna=False) > 1]
    numeric = [k for k in varied if _numeric(cases, k)]
    x = sweep.plot.x or (numeric[0] if numeric else None)
    y = sweep.plot.y or (next((k for k in numeric if k != x), None) if not sweep.plot.x else None)
    if y is not None and not _numeric(cases, y):
        y = None
    groups = [k for k in varied if k not in (x, y)]
    if (cases["series"] != "").any():
        groups = ["series"]
    return x, y, groups


def _group_labels(cases, groups: list[str]) -> np.ndarray:
    if not groups:
        return np.array([""] * len(cases))
    if groups == ["series"]:
        return cases["series"].to_numpy()
    return np.array([", ".join(value_text(k, row[k]) for k in groups) for _, row in cases.iterrows()])


def _metrics(table, sweep: Sweep) -> list[str]:
    wanted = sweep.plot.metrics or ["energy_drift_rel"]
    return [m for m in wanted if m in table.columns]


def plot_sweep(table, sweep: Sweep, out: str | Path) -> list[Path]:
    """Summary figures: for two numeric varied parameters ``heatmap.png`` (one panel per metric and group),
    for one ``lines.png`` (the metric against it, one line per integrator or other group), with
    ``plot.scatter`` also ``scatter.png``. Returns the paths written."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    out = Path(out)
    units = sweep_unit_system(sweep)
    cases = table[table["role"] == "case"].copy()
    x, y, groups = _axes(table, sweep)
    metrics = _metrics(table, sweep)
    cases["_group"] = _group_labels(cases, groups)
    paths = []
    if x is not None and y is not None and metrics:
        glist = list(dict.fromkeys(cases["_group"]))
        fig, axes = plt.subplots(
            len(metrics),
            len(glist),
            figsize=(4.8 * len(glist), 3.9 * len(metrics)),
            squeeze=False,
            layout="constrained",
        )
        for i, metric in enumerate(metrics):
            for j, g in enumerate(glist):
                ax = axes[i, j]
                sub = cases[cases["_group"] == g]
                grid = sub.pivot_table(index=y, columns=x, values=metric, aggfunc="first", dropna=False)
                z = grid.to_numpy(dtype=float)
                finite = z[np.isfinite(z)]
                norm = None
                if finite.size and finite.min() > 0 and finite.max() / finite.min() > 20:
                    norm = LogNorm(finite.min(), finite.max())
                im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis", norm=norm)
                ax.set_xticks(range(z.shape[1]), [f"{v:g}" for v in grid.columns])
                ax.set_yticks(range(z.shape[0]), [f"{v:g}" for v in grid.index])
                for (r, c), v in np.ndenumerate(z):
                    text = "failed" if not np.isfinite(v) else f"{v:.2g}"
                    ax.text(c, r, text, ha="center", va="center", fontsize=7, color="w")
                ax.set(xlabel=column_label(x, units), ylabel=column_label(y, units))
                ax.set_title(column_label(metric, units) + (f"\n{g}" if g else ""), fontsize=9)
                fig.colorbar(im, ax=ax, shrink=0.85).set_label(column_label(metric, units), fontsize=8)
        fig.suptitle(sweep.name)
        paths.append(out / "heatmap.png")
        fig.savefig(paths[-1], dpi=130)
        plt.close(fig)
    elif x is not None and metrics:
        fig, axes = plt.subplots(
            1, len(metrics), figsize=(5.6 * len(metrics), 4.2), squeeze=False, layout="constrained"
        )
        for ax, metric in zip(axes[0], metrics, strict=True):
            positive = True
            for g in dict.fromkeys(cases["_group"]):
                sub = cases[cases["_group"] == g].sort_values(x)
                v = sub[metric].to_numpy(dtype=float)
                positive &= bool(np.all(v[np.isfinite(v)] > 0))
                ax.plot(sub[x], v, "o-", ms=4, lw=1.2, label=g or column_label(metric, units))
            xs = cases[x].to_numpy(dtype=float)
            if xs.min() > 0 and xs.max() / xs.min() >= 10:
                ax.set_xscale("log")
            ticks = np.unique(xs)
            if ticks.size <= 12:
                ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
                ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            v = cases[metric].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            if positive and v.size and v.max() / v.min() >= 100:
                ax.set_yscale("log")
            ax.set(xlabel=column_label(x, units), ylabel=column_label(metric, units), title=sweep.name)
            ax.grid(alpha=0.3, which="both")
            if groups:
                ax.legend(frameon=False, fontsize=7)
        paths.append(out / "lines.png")
        fig.savefig(paths[-1], dpi=130)
        plt.close(fig)
    scatter = sweep.plot.scatter
    if scatter and all(m in table.columns for m in scatter):
        fig, ax = plt.subplots(figsize=(6.0, 4.6), layout="constrained")
        a, b = scatter
        ok = cases[np.isfinite(cases[a].astype(float)) & np.isfinite(cases[b].astype(float))]
        line_key = y if y is not None else None
        if line_key is not None and x is not None:  # one line per value of y, through the values of x
            for value, sub in ok.groupby(line_key, sort=True):
                sub = sub.sort_values(x)
                ax.plot(sub[a], sub[b], "o-", ms=4, lw=1, label=value_text(line_key, value))
                first = sub.iloc[0]
                ax.annotate(value_text(x, first[x]), (first[a], first[b]), fontsize=6, xytext=(3, 2),
                            textcoords="offset points")  # fmt: skip
        else:
            ax.scatter(ok[a], ok[b], s=18, c="C0")
            if len(ok) <= 16:
                for _, row in ok.iterrows():
                    ax.annotate(row["label"], (row[a], row[b]), fontsize=6, xytext=(3, 2),
                                textcoords="offset points")  # fmt: skip
        if sweep.reference is not None:
            ref = table[table["role"] == "reference"]
            if not ref.empty and np.isfinite(float(ref[b].iloc[0])):
                ax.axhline(float(ref[b].iloc[0]), color="0.5", ls="--", lw=1, label="reference")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(frameon=False, fontsize=7)
        for axis, key in (("x", a), ("y", b)):
            vals = ok[key].to_numpy(dtype=float)
            if vals.size and vals.min() > 0 and vals.max() / vals.min() > 20:
                getattr(ax, f"set_{axis}scale")("log")
        ax.set(xlabel=column_label(a, units), ylabel=column_label(b, units), title=sweep.name)
        ax.grid(alpha=0.3, which="both")
        paths.append(out / "scatter.png")
        fig.savefig(paths[-1], dpi=130)
        plt.close(fig)
    return paths
