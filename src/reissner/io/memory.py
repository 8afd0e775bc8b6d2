"""Results held in numpy arrays with the variables, units and attributes of ``results.nc``, without
xarray: what ``reissner run`` makes its figures from.

- :class:`Results`: the few parts of the ``xarray.Dataset`` interface the figures use (``ds[name].values``,
  ``ds[name].attrs``, ``ds.attrs``, ``ds.sizes``, ``ds.variables``, ``name in ds``).
- :class:`Recorder`: a :class:`reissner.analysis.result.Sink` that keeps every stored record of a dynamic
  run, as the :class:`reissner.io.netcdf.NetCDFWriter` beside it writes them, and gives them as
  :class:`Results`.
- :func:`read_results`: a results file read with netCDF4 alone (its valid records).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from reissner.io import results_schema as R
from reissner.io.netcdf import global_attributes

__all__ = ["Variable", "Results", "Recorder", "read_results"]


@dataclass
class Variable:
    """One variable: its values, dimension names and attributes (``units``, ``long_name``, …)."""

    values: np.ndarray
    dims: tuple[str, ...]
    attrs: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return int(np.size(self.values))


class Results:
    """Variables by name and global attributes, with the dataset interface the figures read."""

    def __init__(self, variables: dict[str, Variable], attrs: dict):
        self.variables = dict(variables)
        self.attrs = dict(attrs)
        sizes: dict[str, int] = {}
        for var in self.variables.values():
            for dim, n in zip(var.dims, np.shape(var.values), strict=True):
                sizes.setdefault(dim, int(n))
        self.sizes = sizes
        self.dims = sizes

    def __getitem__(self, name: str) -> Variable:
        return self.variables[name]

    def __contains__(self, name: object) -> bool:
        return name in self.variables


def _var(values, dims, name: str, system: str = "SI", **attrs) -> Variable:
    return Variable(
        np.asarray(values),
        dims,
        {**R.unit_attrs(name, system), "long_name": R.LONG_NAMES.get(name, name), **attrs},
    )


class Recorder:
    """A sink keeping every stored record of a dynamic run in memory (``results`` after the run).

    ``attrs`` and ``model`` as for :class:`reissner.io.netcdf.NetCDFWriter`: the :class:`Results` hold the
    same variables, units and global attributes as the file that writer makes (``created`` aside).
    ``max_bytes``: above this many bytes of records the recorder stops keeping them and ``results`` is
    None (the figures then read the file)."""

    def __init__(self, *, attrs: dict | None = None, model=None, max_bytes: float = 256 * 2**20):
        self.attrs = dict(attrs or {})
        self.model = model
        self.max_bytes = float(max_bytes)
        self.info: dict = {}
        self.rows: list | None = []
        self._bytes = 0
        self.status, self.message = "running", ""

    def open(self, info: dict) -> None:
        self.info = dict(info)

    def write(self, record) -> None:
        if self.rows is None:
            return
        q, v = np.array(record.q, dtype=float), np.array(record.v, dtype=float)
        res = np.array(record.resultants, dtype=float)
        sc = np.array([record.scalars.get(name, np.nan) for name in R.SCALARS], dtype=float)  # compact
        self._bytes += q.nbytes + v.nbytes + res.nbytes + sc.nbytes + 200  # 200: the tuple and objects
        if self._bytes > self.max_bytes:
            self.rows = None  # too large to keep beside the file: the file is read instead
            return
        self.rows.append((record.time, record.step, q, v, res, sc))

    def write_block(self, block) -> None:
        """The records of a :class:`reissner.analysis.result.RecordBlock`, as :meth:`write` per record."""
        if self.rows is None:
            return
        n = len(block)
        nan = np.full(n, np.nan)
        sc = np.stack([np.asarray(block.scalars.get(name, nan), dtype=float) for name in R.SCALARS], axis=1)
        q, v = np.asarray(block.q, dtype=float), np.asarray(block.v, dtype=float)
        res = np.asarray(block.resultants, dtype=float)
        self._bytes += q.nbytes + v.nbytes + res.nbytes + sc.nbytes + 200 * n
        if self._bytes > self.max_bytes:
            self.rows = None
            return
        self.rows.extend(
            (float(block.time[i]), int(block.step[i]), q[i], v[i], res[i], sc[i]) for i in range(n)
        )

    def close(self, status: str, message: str = "") -> None:
        self.status, self.message = status, message

    @property
    def results(self) -> Results | None:
        """The records as :class:`Results` (dimension ``time``); None if they were too large to keep."""
        if self.rows is None or not self.info:
            return None
        info, rows = self.info, self.rows
        system = R.check_unit_system(str(self.attrs.get("unit_system", "SI")))

        def var(values, dims, name, **attrs):
            return _var(values, dims, name, system, **attrs)

        nn, ne = int(info["n_nodes"]), int(info["n_elements"])
        q = np.stack([r[2] for r in rows]) if rows else np.zeros((0, nn, 3))
        v = np.stack([r[3] for r in rows]) if rows else np.zeros((0, nn, 3))
        res = np.stack([r[4] for r in rows]) if rows else np.zeros((0, ne, 3))
        src = {"q": q, "v": v}
        variables = {
            "time": var(np.array([r[0] for r in rows], dtype=float), ("time",), "time"),
            "step": var(np.array([r[1] for r in rows], dtype=np.int32), ("time",), "step"),
            "node": var(np.arange(nn, dtype=np.int32), ("node",), "node"),
            "element": var(np.arange(ne, dtype=np.int32), ("element",), "element"),
        }
        for name, (key, col) in R.NODE_VARIABLES.items():
            variables[name] = var(src[key][:, :, col], ("time", "node"), name)
        for name, col in R.ELEMENT_VARIABLES.items():
            variables[name] = var(res[:, :, col], ("time", "element"), name)
        scalars = np.stack([r[5] for r in rows]) if rows else np.zeros((0, len(R.SCALARS)))
        for k, name in enumerate(R.SCALARS):
            values = scalars[:, k]
            if name == "newton_iterations":
                values = np.where(np.isfinite(values), np.round(values), -1).astype(np.int32)
            variables[name] = var(values, ("time",), name)
        xy = np.asarray(info["reference_positions"], dtype=float).reshape(nn, 2)
        variables["x0"] = var(xy[:, 0], ("node",), "x0")
        variables["y0"] = var(xy[:, 1], ("node",), "y0")
        conn = np.asarray(info["connectivity"]).reshape(ne, 2).astype(np.int32)
        variables["connectivity"] = var(conn, ("element", "end"), "connectivity")
        if self.model is not None and self.model.members:
            member_of = np.zeros(ne, dtype=np.int32)
            for k, member in enumerate(self.model.members):
                member_of[list(member.elements)] = k
            names = json.dumps([m.name for m in self.model.members])
            variables["element_member"] = var(member_of, ("element",), "element_member", members=names)
        attrs = global_attributes(info, self.attrs)
        attrs.update(status=self.status, message=self.message, n_records=len(rows))
        return Results(variables, attrs)


def read_results(path: str | Path) -> Results:
    """The valid records of a results file (``DIR/results.nc`` or the file) read with netCDF4 alone, as
    :class:`Results`; status and message without their padding. Raises
    :class:`reissner.io.errors.ResultsFileError` for a file whose records cannot be trusted."""
    import netCDF4

    from reissner.io.dataset import results_path
    from reissner.io.errors import ResultsFileError
    from reissner.io.netcdf import file_state

    file = results_path(path)
    state = file_state(file)
    problem = state.problem()
    if problem:
        raise ResultsFileError(f"{problem}; its records cannot be trusted")
    with netCDF4.Dataset(file, "r") as fh:
        fh.set_auto_mask(False)
        record_dim = "time" if "time" in fh.dimensions else "step"
        n = state.n_valid if state.n_valid >= 0 else len(fh.dimensions[record_dim])
        variables = {}
        for name, var in fh.variables.items():
            data = var[:n] if var.dimensions[:1] == (record_dim,) else var[:]
            variables[name] = Variable(np.asarray(data), tuple(var.dimensions), var.__dict__.copy())
        attrs = fh.__dict__.copy()
    for key in ("status", "message"):
        if isinstance(attrs.get(key), str):
            attrs[key] = attrs[key].rstrip()
    return Results(variables, attrs)
