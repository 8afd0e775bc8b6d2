"""VTK time series for ParaView: one ``.vtu`` per stored step (via meshio) and a ``.pvd`` collection.

Each ``.vtu`` holds the centre line in its reference configuration as line cells (z = 0) with point fields
``displacement`` (m, 3 components; ParaView's Warp By Vector with it, scale 1, draws the deformed line),
``velocity`` (m/s, 3 components), ``theta`` (rad) and ``omega`` (rad/s), and cell fields ``N``, ``Q`` (N)
and ``M`` (N m). Static results use the load factor as the time value. The ``.pvd`` writes each time to 15
significant digits (t = k·Δt as stored, 0.30000000000000004 shown as 0.3).
"""

from __future__ import annotations

import logging
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["export_vtk"]

log = logging.getLogger(__name__)


def export_vtk(ds, out_dir: str | Path, *, every: int = 1, name: str = "results") -> Path:
    """Write a results dataset as a VTK time series for ParaView.

    One ``out_dir/vtk/name_NNNNNN.vtu`` per written step (NNNNNN the stored step index) and the
    collection ``out_dir/name.pvd``. Each ``.vtu`` holds the centre line in its reference configuration
    (z = 0) with point fields ``displacement`` (m, 3 components), ``velocity`` (m/s, 3 components),
    ``theta`` (rad) and ``omega`` (rad/s), and cell fields ``N``, ``Q`` (N) and ``M`` (N m). A static
    dataset uses the load factor as the time value. Needs the ``io`` extra (meshio).

    Parameters
    ----------
    ds : xarray.Dataset
        Results with the variables of ``results.nc`` (:func:`open_results`, :func:`result_to_dataset`).
    out_dir : str or pathlib.Path
        Folder to write into; created if missing.
    every : int, default 1
        Write every ``every``-th stored step (and the last), >= 1.
    name : str, default "results"
        Base name of the files.

    Returns
    -------
    pathlib.Path
        The path of the ``.pvd`` collection.

    Raises
    ------
    ValueError
        If ``every`` is < 1.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import reissner
    >>> from reissner.io import export_vtk, result_to_dataset
    >>> from reissner.model.library import flying_beam
    >>> ds = result_to_dataset(reissner.simulate(flying_beam(4), "energy-conserving", dt=0.1, t_end=0.5))
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> export_vtk(ds, out, every=2).name
    'results.pvd'
    >>> sorted(p.name for p in (out / "vtk").iterdir())
    ['results_000000.vtu', 'results_000002.vtu', 'results_000004.vtu', 'results_000005.vtu']
    """
    import meshio

    if int(every) < 1:
        raise ValueError(f"every must be an integer >= 1, got {every!r}")
    out = Path(out_dir)
    sub = out / "vtk"
    sub.mkdir(parents=True, exist_ok=True)
    static = "time" not in ds.dims
    times = ds["load_factor"].values if static else ds["time"].values
    n = len(times)
    steps = sorted(set(range(0, n, int(every))) | ({n - 1} if n else set()))
    conn = ds["connectivity"].values.astype(np.int64)
    x0, y0 = ds["x0"].values, ds["y0"].values
    zeros = np.zeros_like(x0)
    has_v = "vx" in ds
    entries = []
    points = np.column_stack([x0, y0, zeros])  # the reference: displacement warps it to the deformed line
    for i in steps:
        x, y = ds["x"].values[i], ds["y"].values[i]
        point_data = {
            "displacement": np.column_stack([x - x0, y - y0, zeros]),
            "theta": ds["theta"].values[i].astype(float),
        }
        if has_v:
            point_data["velocity"] = np.column_stack([ds["vx"].values[i], ds["vy"].values[i], zeros])
            point_data["omega"] = ds["omega"].values[i].astype(float)
        cell_data = {k: [ds[k].values[i].astype(float)] for k in ("N", "Q", "M")}
        mesh = meshio.Mesh(points, [("line", conn)], point_data=point_data, cell_data=cell_data)
        file = sub / f"{name}_{i:06d}.vtu"
        meshio.write(file, mesh, file_format="vtu")
        entries.append((float(times[i]), file.relative_to(out).as_posix()))
    pvd = out / f"{name}.pvd"
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    lines += [f'    <DataSet timestep="{t:.15g}" group="" part="0" file={quoteattr(f)}/>' for t, f in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    pvd.write_text("\n".join(lines), encoding="utf-8")
    log.info("wrote %s with %d steps", pvd, len(entries))
    return pvd
