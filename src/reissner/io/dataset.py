"""Results as ``xarray.Dataset`` objects with the schema of ``results.nc``
(:mod:`reissner.io.results_schema`).

- :func:`result_to_dataset`: an in-memory :class:`reissner.Result` of a dynamic run.
- :func:`static_to_dataset`: a :class:`reissner.StaticResult` (dimension ``step``, coordinate
  ``load_factor``): the contents of the file :class:`reissner.io.netcdf.StaticWriter` streams.
- :func:`open_results`: read a results directory or file back (loaded into memory, file closed).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np

from reissner.io import results_schema as R
from reissner.io.errors import ResultsFileError, optional_import
from reissner.io.netcdf import file_state, global_attributes
from reissner.io.runlock import writer_of

__all__ = [
    "result_to_dataset",
    "static_to_dataset",
    "open_results",
    "results_path",
    "integrator_parameters",
]

log = logging.getLogger(__name__)


def _var(data, dims, name):
    return (dims, data, {"units": R.units(name), "long_name": R.LONG_NAMES.get(name, name)})


def _geometry(xy: np.ndarray, conn: np.ndarray, model=None) -> dict:
    out = {
        "x0": _var(xy[:, 0], ("node",), "x0"),
        "y0": _var(xy[:, 1], ("node",), "y0"),
        "connectivity": _var(conn.astype(np.int32), ("element", "end"), "connectivity"),
    }
    if model is not None and model.members:
        member_of = np.zeros(len(conn), dtype=np.int32)
        for k, member in enumerate(model.members):
            member_of[list(member.elements)] = k
        dims, data, attrs = _var(member_of, ("element",), "element_member")
        attrs["members"] = json.dumps([m.name for m in model.members])
        out["element_member"] = (dims, data, attrs)
    return out


def result_to_dataset(result, attrs: dict | None = None, model=None):
    """Convert the :class:`reissner.Result` of a dynamic run to an ``xarray.Dataset``.

    The dataset has the variables, units and global attributes of ``results.nc``
    (:mod:`reissner.io.results_schema`): dimensions ``time`` (nt), ``node`` (n_nodes), ``element``
    (n_elements) and, where the model has them, ``support`` and ``hinge``; node variables ``x``, ``y`` (m),
    ``theta`` (rad), ``vx``, ``vy`` (m/s), ``omega`` (rad/s) of shape (nt, n_nodes); element variables
    ``N``, ``Q`` (N), ``M`` (N m) of shape (nt, n_elements); the per-step scalars of shape (nt,); the
    reference geometry ``x0``, ``y0`` (m) and ``connectivity`` (n_elements, 2). Needs the ``io`` extra.

    Parameters
    ----------
    result : reissner.Result
        The results of :func:`reissner.simulate`.
    attrs : dict, optional
        Further global attributes.
    model : reissner.Model, optional
        The model, whose members add the element-to-member map ``element_member``.

    Returns
    -------
    xarray.Dataset
        The results, in memory.

    Raises
    ------
    ModuleNotFoundError
        If xarray is not installed; the message names the extra that installs it.

    Examples
    --------
    >>> import reissner
    >>> from reissner.io import result_to_dataset
    >>> from reissner.model.library import flying_beam
    >>> model = flying_beam(n_elements=4)
    >>> ds = result_to_dataset(reissner.simulate(model, "energy-conserving", dt=0.1, t_end=0.5), model=model)
    >>> ds["x"].dims, ds["x"].attrs["units"], ds["M"].shape
    (('time', 'node'), 'm', (6, 4))
    """
    xr = optional_import("xarray", "xarray datasets")

    info = result.info
    q, v, res = result.q, result.v, result.resultants
    nn = int(info.get("n_nodes", q.shape[1] if q.ndim == 3 else 0))
    ne = int(info.get("n_elements", res.shape[1] if res.ndim == 3 else 0))
    nt = result.n_saved
    q = q.reshape(nt, nn, 3)
    v = v.reshape(nt, nn, 3)
    res = res.reshape(nt, ne, 3)
    data = {"step": _var(result.step.astype(np.int32), ("time",), "step")}
    arrays = {"q": q, "v": v}
    for name, (key, col) in R.NODE_VARIABLES.items():
        data[name] = _var(arrays[key][:, :, col], ("time", "node"), name)
    for name, col in R.ELEMENT_VARIABLES.items():
        data[name] = _var(res[:, :, col], ("time", "element"), name)
    for name in R.SCALARS:
        series = result.series(name) if nt else np.zeros(0)
        if name == "newton_iterations":
            series = np.round(series).astype(np.int32)
        data[name] = _var(series, ("time",), name)
    xy = np.asarray(info.get("reference_positions", np.zeros((nn, 2))), dtype=float).reshape(nn, 2)
    conn = np.asarray(info.get("connectivity", np.zeros((ne, 2), dtype=int))).reshape(ne, 2)
    data.update(_geometry(xy, conn, model))
    coords = {
        "time": _var(result.time, ("time",), "time"),
        "node": _var(np.arange(nn, dtype=np.int32), ("node",), "node"),
        "element": _var(np.arange(ne, dtype=np.int32), ("element",), "element"),
    }
    supports, hinges = R.force_tables(info)
    if supports:
        coords["support"] = _var(np.arange(len(supports), dtype=np.int32), ("support",), "support")
        dims, values, attrs_ = _var(
            np.array([s["node"] for s in supports], np.int32), ("support",), "support_node"
        )
        attrs_.update(
            names=json.dumps([s["name"] for s in supports]), dofs=json.dumps([s["dofs"] for s in supports])
        )
        data["support_node"] = (dims, values, attrs_)
        forces = result.support_forces.reshape(nt, len(supports), 3)
        for name, col in R.SUPPORT_VARIABLES.items():
            data[name] = _var(forces[:, :, col], ("time", "support"), name)
    if hinges:
        coords["hinge"] = _var(np.arange(len(hinges), dtype=np.int32), ("hinge",), "hinge")
        nodes = np.array([h["nodes"] for h in hinges], dtype=np.int32).reshape(-1, 2)
        dims, values, attrs_ = _var(nodes[:, 0], ("hinge",), "hinge_node")
        attrs_["names"] = json.dumps([h["name"] for h in hinges])
        data["hinge_node"] = (dims, values, attrs_)
        data["hinge_other"] = _var(nodes[:, 1], ("hinge",), "hinge_other")
        forces = result.hinge_forces.reshape(nt, len(hinges), 2)
        for name, col in R.HINGE_VARIABLES.items():
            data[name] = _var(forces[:, :, col], ("time", "hinge"), name)
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(global_attributes(info, attrs))
    ds.attrs["status"] = result.status
    ds.attrs["message"] = result.message
    ds.attrs["n_records"] = np.int32(nt)
    return ds


def static_to_dataset(static, model, attrs: dict | None = None, info: dict | None = None):
    """A :class:`reissner.StaticResult` as a dataset over the load steps: dimension ``step``, coordinate
    ``load_factor`` [step]; ``x, y, theta`` [step, node] (m, m, rad); ``N, Q, M`` [step, element];
    ``newton_iterations`` [step]; for a traced path also ``arc_length`` [step] (the step's arc length or
    controlled increment) and, with a monitored dof, ``path_displacement`` [step] (m or rad)."""
    xr = optional_import("xarray", "xarray datasets")

    q = np.asarray(static.q)
    res = np.asarray(static.resultants)
    ns = q.shape[0]
    data = {}
    for name, (key, col) in R.NODE_VARIABLES.items():
        if key == "q":
            data[name] = _var(q[:, :, col], ("step", "node"), name)
    for name, col in R.ELEMENT_VARIABLES.items():
        data[name] = _var(res[:, :, col], ("step", "element"), name)
    data["newton_iterations"] = _var(
        np.asarray(static.newton_iterations).astype(np.int32), ("step",), "newton_iterations"
    )
    arc = getattr(static, "arc", None)  # a traced path (arc length, displacement control)
    if arc is not None and len(arc) == ns:
        data["arc_length"] = _var(np.asarray(arc, dtype=float), ("step",), "arc_length")
    monitor = getattr(static, "monitor", None)
    if monitor is not None:
        u = _var(np.asarray(static.displacement, dtype=float), ("step",), "path_displacement")
        u[2]["units"] = "rad" if monitor[1] == "theta" else "m"
        data["path_displacement"] = u
    data.update(_geometry(model.reference_positions, model.connectivity, model))
    coords = {
        "step": _var(np.arange(ns, dtype=np.int32), ("step",), "step"),
        "load_factor": _var(np.asarray(static.lam, dtype=float), ("step",), "load_factor"),
        "node": _var(np.arange(model.n_nodes, dtype=np.int32), ("node",), "node"),
        "element": _var(np.arange(model.n_elements, dtype=np.int32), ("element",), "element"),
    }
    ds = xr.Dataset(data, coords=coords)
    base = {"model_name": model.name, "analysis": "static"}
    base.update(info or {})
    ds.attrs.update(global_attributes(base, attrs))
    ds.attrs["status"] = "completed"
    ds.attrs["message"] = f"{ns - 1} load steps to lambda = {float(static.lam[-1]):.6g}"
    ds.attrs["n_records"] = np.int32(ns)
    return ds


def results_path(path: str | Path) -> Path:
    """``path/results.nc`` for a directory, ``path`` for a file; raises :class:`ResultsFileError`."""
    path = Path(path)
    file = path / "results.nc" if path.is_dir() else path
    if not file.is_file():
        where = f"{path} holds no results.nc" if path.is_dir() else f"{path} does not exist"
        raise ResultsFileError(f"{where}; run `reissner run MODEL.toml --out DIR` first")
    return file


def open_results(path: str | Path):
    """Open a results directory (``DIR/results.nc``) or file as an in-memory ``xarray.Dataset``.

    The padding of the ``status`` and ``message`` attributes is removed. Only the file's valid records
    (its ``n_records`` attribute, :func:`reissner.io.netcdf.file_state`) are read: records after them (a
    run killed while writing, a resume under way) are dropped with a warning. A file of a run that is still
    running, or that was killed (``status`` still "running" and no live writer holds the directory's lock),
    is read up to its last synced record, with a warning. Needs the ``io`` extra.

    Parameters
    ----------
    path : str or pathlib.Path
        A results directory (holding ``results.nc``) or a results file.

    Returns
    -------
    xarray.Dataset
        The results with the variables and units of ``results.nc`` (see :func:`result_to_dataset`; a
        static run has the dimension ``step`` and the coordinate ``load_factor`` instead of ``time``),
        loaded into memory, the file closed.

    Raises
    ------
    ResultsFileError
        If the path holds no results file, the file cannot be read or is not netCDF, is not a reissner
        results file (no ``schema`` attribute), is truncated (shorter than its valid records need), or
        claims more valid records than it stores.
    ModuleNotFoundError
        If xarray is not installed; the message names the extra that installs it.

    Examples
    --------
    A run streamed to ``results.nc`` by :class:`reissner.io.NetCDFWriter`, read back:

    >>> import pathlib, tempfile
    >>> import reissner
    >>> from reissner.io import NetCDFWriter, open_results
    >>> from reissner.model.library import flying_beam
    >>> out = pathlib.Path(tempfile.mkdtemp())
    >>> model = flying_beam(n_elements=4)
    >>> sink = NetCDFWriter(out / "results.nc", model=model)
    >>> result = reissner.simulate(model, "energy-conserving", dt=0.1, t_end=0.5, sinks=[sink])
    >>> ds = open_results(out)
    >>> ds.attrs["status"], ds.sizes["time"], ds["theta"].attrs["units"]
    ('completed', 6, 'rad')
    """
    xr = optional_import("xarray", "xarray datasets")

    file = results_path(path)
    try:
        state = file_state(file)
    except OSError as exc:
        raise ResultsFileError(f"{file} cannot be read: {exc.strerror}") from None
    problem = state.problem()
    if problem:
        raise ResultsFileError(f"{problem}; its records cannot be trusted")
    try:
        with xr.open_dataset(file, engine="netcdf4") as ds:
            dim = "time" if "time" in ds.dims else "step"
            n_valid = state.n_valid if state.n_valid >= 0 else int(ds.attrs.get("n_records", ds.sizes[dim]))
            if dim in ds.dims and ds.sizes[dim] > n_valid:
                log.warning(
                    "%s: reading its %d valid records; the %d records after them were not completed by the "
                    "run that wrote them and are ignored",
                    file,
                    n_valid,
                    ds.sizes[dim] - n_valid,
                )
                ds = ds.isel({dim: slice(0, n_valid)})
            ds = ds.load()
    except (OSError, ValueError) as exc:
        raise ResultsFileError(f"{file} is not a readable netCDF file: {exc}") from None
    if ds.attrs.get("schema") != R.SCHEMA_NAME:
        raise ResultsFileError(
            f"{file} is not a reissner results file (no schema = {R.SCHEMA_NAME!r} attribute)"
        )
    for key in ("status", "message"):
        if isinstance(ds.attrs.get(key), str):
            ds.attrs[key] = ds.attrs[key].rstrip()
    if ds.attrs.get("status") == "running":
        writer = writer_of(file.parent)
        if writer is None:
            log.warning(
                "%s: the run that wrote it stopped without closing it (killed?); reading its %d records "
                "synced before; `reissner run MODEL.toml --resume %s` continues it",
                file,
                n_valid,
                file.parent,
            )
        else:
            log.warning(
                "%s is still being written (by %s); reading its %d records so far", file, writer, n_valid
            )
    return ds


def integrator_parameters(ds) -> dict:
    """The integrator parameters stored in a results dataset, as a dict."""
    text = ds.attrs.get("integrator_parameters", "{}")
    try:
        return dict(json.loads(text))
    except (TypeError, ValueError):
        return {}
