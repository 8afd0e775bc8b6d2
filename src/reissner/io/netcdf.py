"""Stream the results of a run to a netCDF file while it runs (crash-safe under SIGKILL).

Format: netCDF-3 64-bit offset (``NETCDF3_64BIT_OFFSET``) with an unlimited ``time`` dimension. A netCDF-3
file is a fixed header plus appended records; the header's record count is rewritten at each ``sync()``, so
a process killed at any moment leaves a file that holds every record synced before. (An HDF5-based
netCDF-4 file offers no such guarantee: its B-trees and free-space metadata can be left half-written.)
The writer syncs after every ``sync_every`` records and whenever ``sync_seconds`` of wall time have passed.

The file records its own completeness: the global attribute ``n_records`` is the number of valid records
(rewritten after the records at each sync, so it never counts a record not on disk) and ``status`` is
"running" until :meth:`NetCDFWriter.close` writes the final one. Readers
(:func:`reissner.io.dataset.open_results`, :func:`file_state`) read only the first ``n_records`` records and
refuse a file shorter than those need (a truncated copy).

A resumed run (``info["resumed_from_step"]``) never rewrites kept data: it opens the file in append mode,
sets ``n_records`` back to the record of the checkpoint's step (netCDF-3 cannot shrink its unlimited
dimension, so the records after it stay in the file, ignored, until overwritten) and writes on from there.
A kill at any instant leaves a file whose ``n_records`` first records are valid and hold the checkpoint's
step, which is all a further resume needs; memory does not grow with the records kept.

Static analyses stream through :class:`StaticWriter` by the same rules, over an unlimited ``step``
dimension.

netCDF-3 has no 64-bit integers; indices and iteration counts are stored as int32.
"""

from __future__ import annotations

import json
import logging
import math
import os
import signal
import struct
import time as _time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from reissner.analysis.result import RecordBlock, StepRecord
from reissner.io import results_schema as R

__all__ = [
    "NetCDFWriter",
    "StaticWriter",
    "FileState",
    "file_state",
    "package_version",
    "global_attributes",
    "STATUS_WIDTH",
    "MESSAGE_WIDTH",
]

log = logging.getLogger(__name__)

#: Widths reserved for the ``status`` and ``message`` attributes, so that updating them at the end does not
#: grow (and rewrite) the header; readers strip the padding.
STATUS_WIDTH = 16
MESSAGE_WIDTH = 480

FORMAT = "NETCDF3_64BIT_OFFSET"


def package_version() -> str:
    """``reissner.__version__``, or the installed distribution's version."""
    try:
        import reissner

        version = getattr(reissner, "__version__", None)
        if version:
            return str(version)
    except ImportError:  # pragma: no cover
        pass
    try:
        from importlib.metadata import version as _version

        return _version("reissner")
    except Exception:  # pragma: no cover - not installed as a distribution
        return "unknown"


def _attr_value(value: Any):
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, int | np.integer):
        return np.int32(value) if abs(int(value)) < 2**31 else float(value)
    if isinstance(value, float | str | np.floating):
        return value
    if (
        isinstance(value, list | tuple | np.ndarray)
        and len(value)
        and all(
            isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool) for v in value
        )
    ):
        arr = np.asarray(value)
        return arr.astype(np.int32) if arr.dtype.kind in "iu" else arr.astype(float)
    return json.dumps(value, default=str)


def global_attributes(info: dict, extra: dict | None = None) -> dict[str, Any]:
    """Global attributes of a results file from a run's ``info`` dict (see :func:`reissner.simulate`) and
    ``extra`` ones (model file, hash, plot choices). Parameters become ``integrator_<name>`` attributes and
    a JSON string ``integrator_parameters``."""
    params = dict(info.get("integrator_parameters") or {})
    attrs: dict[str, Any] = {
        "Conventions": "CF-1.10",
        "title": f"reissner results: {info.get('model_name', '')}",
        "source": f"reissner {package_version()}",
        "schema": R.SCHEMA_NAME,
        "schema_version": R.SCHEMA_VERSION,
        "reissner_version": package_version(),
        "created": _time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "model_name": str(info.get("model_name", "")),
        "analysis": str(info.get("analysis", "dynamic")),
    }
    if "integrator" in info:
        attrs["integrator"] = str(info["integrator"])
        attrs["integrator_parameters"] = json.dumps(params)
        for k, v in params.items():
            attrs[f"integrator_{k}"] = _attr_value(v)
    for key in ("dt", "t_start", "t_end", "n_steps", "save_every", "linear_solver"):
        if key in info and info[key] is not None:
            attrs[key] = _attr_value(info[key])
    for key, value in (extra or {}).items():
        if value is not None:
            attrs[key] = _attr_value(value)
    attrs["unit_system"] = R.check_unit_system(str(attrs.get("unit_system", "SI")))  # the variables' units
    return attrs


#: Records wait in memory until a sync or until they hold about this many bytes (NetCDFWriter.write).
_PENDING_BYTES = 16 * 2**20

#: The record variables the dynamic writer defines one after another (:class:`_RecordFile` writes each
#: group as one field), and the column of the Newton iterations among the scalars (int32 in the file).
_GROUPS = {
    "q": [n for n, (key, _) in R.NODE_VARIABLES.items() if key == "q"],
    "v": [n for n, (key, _) in R.NODE_VARIABLES.items() if key == "v"],
    "res": list(R.ELEMENT_VARIABLES),
    "scalars": [n for n in R.SCALARS if n != "newton_iterations"],
    "supports": list(R.SUPPORT_VARIABLES),
    "hinges": list(R.HINGE_VARIABLES),
}
_ITS = R.SCALARS.index("newton_iterations")


class NetCDFWriter:
    """A :class:`reissner.analysis.result.Sink` that writes ``path`` incrementally.

    ``attrs``: extra global attributes (e.g. ``model_file``, ``model_sha256``, ``plot_nodes``). ``model``: if
    given, member names and the element → member map are stored too. Variables: ``x, y, theta, vx, vy,
    omega`` [time, node]; ``N, Q, M`` [time, element]; every scalar series [time]; ``step`` [time];
    ``x0, y0`` [node]; ``connectivity`` [element, end]; the supports' and hinges' forces
    (:mod:`reissner.io.results_schema`). Every variable has a ``units`` attribute.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        attrs: dict | None = None,
        model=None,
        sync_every: int = 200,
        sync_seconds: float = 2.0,
    ):
        if int(sync_every) < 1:
            raise ValueError(f"sync_every must be an integer >= 1, got {sync_every!r}")
        self.path = Path(path)
        self.attrs = dict(attrs or {})
        self.model = model
        self.sync_every = int(sync_every)
        self.sync_seconds = float(sync_seconds)
        self._ds = None  # the library's dataset while the header is written (and a static file's)
        self._rec: _RecordFile | None = None  # the dynamic file's records
        self._fixed: dict[str, np.ndarray] = {}  # fixed variables' values waiting for _start_records
        self._n = 0
        self._pending: list = []  # records not yet written to the file (write)
        self._pending_bytes = 0
        self._since_sync = 0
        self._last_sync = 0.0
        self.n_synced = 0

    # ------------------------------------------------------------------------------------------ Sink
    def open(self, info: dict) -> None:
        """Create the file, its dimensions, variables and global attributes. A resumed run
        (``info["resumed_from_step"]`` = k) appends to the existing file after its record of step k."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        step = info.get("resumed_from_step")
        if step is None:
            self._create(info)
        else:
            self._append_after(int(step), info)
        self._start_records()
        self.n_synced = self._n
        self._last_sync = _time.monotonic()
        log.info("streaming results to %s", self.path)

    def _create(self, info: dict) -> None:
        import netCDF4

        ds = netCDF4.Dataset(self.path, "w", format=FORMAT)
        self._ds = ds
        nn, ne = int(info["n_nodes"]), int(info["n_elements"])
        ds.createDimension("time", None)
        ds.createDimension("node", nn)
        ds.createDimension("element", ne)
        ds.createDimension("end", 2)
        attrs = global_attributes(info, self.attrs)
        attrs["status"] = "running".ljust(STATUS_WIDTH)
        attrs["message"] = "".ljust(MESSAGE_WIDTH)
        attrs["n_records"] = np.int32(0)
        ds.setncatts(attrs)

        system = attrs["unit_system"]

        def var(name, dtype, dims):
            v = ds.createVariable(name, dtype, dims, fill_value=False if dtype == "i4" else np.nan)
            v.setncatts({**R.unit_attrs(name, system), "long_name": R.LONG_NAMES.get(name, name)})
            return v

        def keep(v, values) -> None:  # a fixed variable's values, written with the records' writer
            self._fixed[v.name] = np.asarray(values)

        t = var("time", "f8", ("time",))
        t.axis = "T"
        keep(var("node", "i4", ("node",)), np.arange(nn, dtype=np.int32))
        keep(var("element", "i4", ("element",)), np.arange(ne, dtype=np.int32))
        var("step", "i4", ("time",))
        for name in R.NODE_VARIABLES:
            var(name, "f8", ("time", "node"))
        for name in R.ELEMENT_VARIABLES:
            var(name, "f8", ("time", "element"))
        for name in R.SCALARS:
            var(name, "i4" if name == "newton_iterations" else "f8", ("time",))
        xy = np.asarray(info["reference_positions"], dtype=float).reshape(nn, 2)
        keep(var("x0", "f8", ("node",)), xy[:, 0])
        keep(var("y0", "f8", ("node",)), xy[:, 1])
        keep(var("connectivity", "i4", ("element", "end")), np.asarray(info["connectivity"]).reshape(ne, 2))
        if self.model is not None and self.model.members:
            member_of = np.zeros(ne, dtype=np.int32)
            for k, member in enumerate(self.model.members):
                member_of[list(member.elements)] = k
            v = var("element_member", "i4", ("element",))
            keep(v, member_of)
            v.members = json.dumps([m.name for m in self.model.members])
        supports, hinges = R.force_tables(info)
        if supports:
            ds.createDimension("support", len(supports))
            keep(var("support", "i4", ("support",)), np.arange(len(supports), dtype=np.int32))
            v = var("support_node", "i4", ("support",))
            keep(v, np.array([s["node"] for s in supports], dtype=np.int32))
            v.names = json.dumps([s["name"] for s in supports])
            v.dofs = json.dumps([s["dofs"] for s in supports])
            for name in R.SUPPORT_VARIABLES:
                var(name, "f8", ("time", "support"))
        if hinges:
            ds.createDimension("hinge", len(hinges))
            keep(var("hinge", "i4", ("hinge",)), np.arange(len(hinges), dtype=np.int32))
            nodes = np.array([h["nodes"] for h in hinges], dtype=np.int32).reshape(-1, 2)
            v = var("hinge_node", "i4", ("hinge",))
            keep(v, nodes[:, 0])
            v.names = json.dumps([h["name"] for h in hinges])
            keep(var("hinge_other", "i4", ("hinge",)), nodes[:, 1])
            for name in R.HINGE_VARIABLES:
                var(name, "f8", ("time", "hinge"))
        self._n = 0
        ds.sync()

    def _append_after(self, step: int, info: dict) -> None:
        """Open the existing file for appending after its record of ``step``: ``n_records`` is set back to
        that record's count (synced) before anything is written. Reads O(log n) values of ``step``."""
        import netCDF4

        if not self.path.exists():
            raise ValueError(f"{self.path}: no results file to resume (it was deleted or moved)")
        state = file_state(self.path)
        problem = state.problem()
        if problem:
            raise ValueError(f"cannot resume: {problem}")
        ds = netCDF4.Dataset(self.path, "a")
        try:
            for dim, key in (("node", "n_nodes"), ("element", "n_elements")):
                if dim not in ds.dimensions or len(ds.dimensions[dim]) != int(info[key]):
                    raise ValueError(f"{self.path}: its {dim} dimension does not match the model's {key}")
            if "step" not in ds.variables:
                raise ValueError(f"{self.path}: not a results file of a dynamic run (no step variable)")
            steps = ds["step"]
            lo, hi = 0, state.n_valid  # the first record with step > `step`, by bisection (steps increase)
            while lo < hi:
                mid = (lo + hi) // 2
                if int(steps[mid]) <= step:
                    lo = mid + 1
                else:
                    hi = mid
            if lo == 0 or int(steps[lo - 1]) != step:
                last = int(steps[state.n_valid - 1]) if state.n_valid else "none"
                raise ValueError(
                    f"{self.path}: holds no record of step {step} to resume from among its {state.n_valid} "
                    f"valid records (the last is step {last})"
                )
        except BaseException:
            ds.close()
            raise
        self._ds = ds
        _crash_point("resume-opened")
        self._n = lo
        ds.setncattr("status", "running".ljust(STATUS_WIDTH))
        ds.setncattr("n_records", np.int32(lo))
        ds.sync()
        _crash_point("resume-truncated")

    def _start_records(self) -> None:
        """Hand the file from the library to :class:`_RecordFile` for the records: the header and the
        fixed variables are written and synced; records are then appended by this process directly."""
        self._ds.sync()
        self._ds.close()
        self._ds = None
        self._rec = _RecordFile(self.path, _GROUPS)
        for name, values in self._fixed.items():  # one write each (the library's costs ≈ 1 ms)
            self._rec.write_fixed(name, values)
        self._fixed = {}

    def write(self, record: StepRecord) -> None:
        """Append one record (as :meth:`write_block` a block of one)."""
        if self._rec is None:
            raise RuntimeError("NetCDFWriter.write called before open()")
        tables = tuple(
            None if tab is None else np.array(tab, dtype=float)[None]
            for tab in (record.support_forces, record.hinge_forces)
        )
        sc = record.scalars
        self._add(
            np.array([record.time], dtype=float),
            np.array([record.step], dtype=np.int64),
            np.array(record.q, dtype=float)[None],
            np.array(record.v, dtype=float)[None],
            np.array(record.resultants, dtype=float)[None],
            np.array([[sc.get(name, np.nan) for name in R.SCALARS]], dtype=float),  # the file's order
            tables,
        )

    def write_block(self, block: RecordBlock) -> None:
        """Append the records of ``block`` (:class:`reissner.analysis.result.RecordBlock`), syncing as
        :meth:`write` would after each of them."""
        if self._rec is None:
            raise RuntimeError("NetCDFWriter.write_block called before open()")
        sc = block.scalars
        nan = np.full(len(block), np.nan)
        self._add(
            np.asarray(block.time, dtype=float),
            np.asarray(block.step, dtype=np.int64),
            np.asarray(block.q, dtype=float),
            np.asarray(block.v, dtype=float),
            np.asarray(block.resultants, dtype=float),
            np.stack([np.asarray(sc.get(name, nan), dtype=float) for name in R.SCALARS], axis=1),
            (block.support_forces, block.hinge_forces),
        )

    def _add(self, time, step, q, v, res, scalars, tables) -> None:
        """Records [n] to the pending ones; a sync after every ``sync_every`` records (the pending ones
        written as one block per sync) or ``sync_seconds``. Records wait in memory until the next sync (at
        most ``sync_every`` of them, or about 16 MB)."""
        n, i = len(time), 0
        while i < n:
            j = min(n, i + self.sync_every - self._since_sync)
            part = slice(i, j)
            tabs = tuple(None if t is None else t[part] for t in tables)
            self._pending.append((time[part], step[part], q[part], v[part], res[part], scalars[part], tabs))
            self._pending_bytes += q[part].nbytes + v[part].nbytes + res[part].nbytes
            if _CRASH_AT:
                for _ in range(j - i):
                    self._n += 1
                    _crash_point("write")
            else:
                self._n += j - i
            self._since_sync += j - i
            now = _time.monotonic()
            if self._since_sync >= self.sync_every or now - self._last_sync >= self.sync_seconds:
                self.sync()
            elif self._pending_bytes > _PENDING_BYTES:
                self._flush()
            i = j

    def _flush(self) -> None:
        """Write the records waiting in memory to the file (one write; not synced)."""
        if not self._pending:
            return
        rows = self._pending
        cat = [rows[0][k] if len(rows) == 1 else np.concatenate([r[k] for r in rows]) for k in range(6)]
        time, step, q, v, res, table = cat
        rec = self._rec
        its = table[:, _ITS]
        columns = {
            "time": time,
            "step": step,
            "q": q.transpose(0, 2, 1),  # [n, (x, y, θ), node]
            "v": v.transpose(0, 2, 1),
            "res": res.transpose(0, 2, 1),
            "scalars": np.delete(table, _ITS, axis=1),
            "newton_iterations": np.where(np.isfinite(its), np.round(its), -1).astype(np.int64),
        }
        for k, group in enumerate(("supports", "hinges")):
            if group in rec.groups or any(n in rec.dtype.names for n in _GROUPS[group]):
                width = rec.width(_GROUPS[group][0])
                parts = [
                    np.full((len(r[0]), len(_GROUPS[group]), width), np.nan)
                    if r[6][k] is None
                    else r[6][k].transpose(0, 2, 1)[:, : len(_GROUPS[group])]
                    for r in rows
                ]
                columns[group] = np.concatenate(parts)
        out = rec.pack(columns)
        rec.write(self._n - len(out), out)
        self._pending, self._pending_bytes = [], 0

    def sync(self) -> None:
        """Write buffered records, then the header's record count, then the count of valid records
        (``n_records``), to the file."""
        if self._rec is not None:
            self._flush()
            self._rec.set_count(self._n)  # the records and the header's record count
            _crash_point("sync-records")
            if self._n != self.n_synced:
                self._rec.set_valid(self._n)
            self._since_sync = 0
            self._last_sync = _time.monotonic()
            self.n_synced = self._n
        elif self._ds is not None:  # StaticWriter: written through the library
            self._ds.sync()
            _crash_point("sync-records")
            if self._n != self.n_synced:
                self._ds.setncattr("n_records", np.int32(self._n))
                self._ds.sync()
            self._since_sync = 0
            self._last_sync = _time.monotonic()
            self.n_synced = self._n

    def close(self, status: str, message: str = "") -> None:
        """Record the final ``status`` ("completed" or "failed") and ``message``, then close the file."""
        if self._ds is None and self._rec is None:
            return
        self.sync()
        _crash_point("close")
        text = {
            "message": str(message)[:MESSAGE_WIDTH].ljust(MESSAGE_WIDTH),
            "status": str(status)[:STATUS_WIDTH].ljust(STATUS_WIDTH),
        }
        if self._rec is not None:
            rec, self._rec = self._rec, None
            done = rec.set_text(text)  # in place when each has its reserved size in bytes
            rec.close()
            if not done:  # a longer UTF-8 text: the library rewrites the header
                import netCDF4

                self._ds = netCDF4.Dataset(self.path, "a")
        if self._ds is not None:
            ds = self._ds
            for key, value in text.items():
                ds.setncattr(key, value)
            ds.close()
        self._ds = None
        self.n_synced = self._n
        log.info("results file %s closed (%s, %d records)", self.path, status, self._n)

    @property
    def n_written(self) -> int:
        """Records written so far."""
        return self._n


class StaticWriter(NetCDFWriter):
    """Stream the steps of a static analysis (load stepping, displacement control, arc length) to ``path``
    as they converge: pass :meth:`write_step` as the solver's ``on_step``.

    The file of :func:`reissner.io.dataset.static_to_dataset`, with ``step`` the unlimited dimension:
    ``step`` and ``load_factor`` [step]; ``x, y, theta`` [step, node]; ``N, Q, M`` [step, element];
    ``newton_iterations`` [step]; for a path ``arc_length`` [step] and, with a monitored dof,
    ``path_displacement`` [step]; the geometry as in the dynamic file. Created at the first step (the
    reference state), it follows the dynamic writer's rules: records synced every ``sync_every`` steps or
    ``sync_seconds``, then ``n_records``; ``status`` "running" until :meth:`close`. ``info``: global
    attributes of :func:`global_attributes` (``model_name``, ``analysis``, ``n_steps`` the planned steps;
    :meth:`close` sets it to the steps made)."""

    def __init__(self, path: str | Path, *, info: dict, attrs: dict | None = None, model=None, **kw):
        super().__init__(path, attrs=attrs, model=model, **kw)
        if model is None:
            raise ValueError("StaticWriter needs the model (its geometry is stored)")
        self.info = dict(info)

    def open(self, info: dict | None = None) -> None:  # noqa: ARG002 - created at the first step
        raise RuntimeError("StaticWriter creates its file at the first write_step")

    def _create_static(self, first) -> None:
        import netCDF4

        self.path.parent.mkdir(parents=True, exist_ok=True)
        model = self.model
        ds = netCDF4.Dataset(self.path, "w", format=FORMAT)
        self._ds = ds
        nn, ne = model.n_nodes, model.n_elements
        ds.createDimension("step", None)
        ds.createDimension("node", nn)
        ds.createDimension("element", ne)
        ds.createDimension("end", 2)
        attrs = global_attributes({"model_name": model.name, "analysis": "static", **self.info}, self.attrs)
        attrs["n_steps"] = np.int32(self.info.get("n_steps", 0))  # rewritten in place by close()
        if first.monitor is not None:  # the monitored (or controlled) dof of a path
            attrs["path_node"], attrs["path_dof"] = np.int32(first.monitor[0]), str(first.monitor[1])
        attrs["status"] = "running".ljust(STATUS_WIDTH)
        attrs["message"] = "".ljust(MESSAGE_WIDTH)
        attrs["n_records"] = np.int32(0)
        ds.setncatts(attrs)
        self._path_vars = first.arc is not None
        self._monitor = first.monitor

        system = attrs["unit_system"]

        def var(name, dtype, dims, data=True, units_of=None):
            v = ds.createVariable(name, dtype, dims, fill_value=False if dtype == "i4" else np.nan)
            v.setncatts({**R.unit_attrs(units_of or name, system), "long_name": R.LONG_NAMES.get(name, name)})
            if data:  # read back with load_factor as a coordinate, as xarray writes it
                v.coordinates = "load_factor"
            return v

        var("step", "i4", ("step",), data=False)
        var("load_factor", "f8", ("step",), data=False)
        var("node", "i4", ("node",), data=False)[:] = np.arange(nn, dtype=np.int32)
        var("element", "i4", ("element",), data=False)[:] = np.arange(ne, dtype=np.int32)
        for name, (key, _) in R.NODE_VARIABLES.items():
            if key == "q":
                var(name, "f8", ("step", "node"))
        for name in R.ELEMENT_VARIABLES:
            var(name, "f8", ("step", "element"))
        var("newton_iterations", "i4", ("step",))
        if self._path_vars:
            var("arc_length", "f8", ("step",))
        if self._monitor is not None:
            angle = self._monitor[1] == "theta"
            var("path_displacement", "f8", ("step",), units_of="theta" if angle else "x")
        xy = model.reference_positions
        var("x0", "f8", ("node",), data=False)[:] = xy[:, 0]
        var("y0", "f8", ("node",), data=False)[:] = xy[:, 1]
        var("connectivity", "i4", ("element", "end"), data=False)[:] = np.asarray(model.connectivity)
        if model.members:
            member_of = np.zeros(ne, dtype=np.int32)
            for k, member in enumerate(model.members):
                member_of[list(member.elements)] = k
            v = var("element_member", "i4", ("element",), data=False)
            v[:] = member_of
            v.members = json.dumps([m.name for m in model.members])
        self._n = 0
        ds.sync()
        self.n_synced = 0
        self._last_sync = _time.monotonic()
        log.info("streaming static results to %s", self.path)

    def write_step(self, step) -> None:
        """Append one converged :class:`reissner.analysis.static.StaticStep` (creating the file at the
        first); sync every ``sync_every`` steps or ``sync_seconds``."""
        if self._ds is None:
            if self._n:
                raise RuntimeError(f"{self.path} is closed")
            self._create_static(step)
        ds, i = self._ds, self._n
        ds["step"][i] = step.index
        ds["load_factor"][i] = step.lam
        q = np.asarray(step.q)
        for name, (key, col) in R.NODE_VARIABLES.items():
            if key == "q":
                ds[name][i, :] = q[:, col]
        res = np.asarray(step.resultants)
        for name, col in R.ELEMENT_VARIABLES.items():
            ds[name][i, :] = res[:, col]
        ds["newton_iterations"][i] = int(step.newton_iterations)
        if self._path_vars:
            ds["arc_length"][i] = step.arc
        if self._monitor is not None:
            ds["path_displacement"][i] = step.displacement
        self._n += 1
        _crash_point("write")
        self._since_sync += 1
        if self._since_sync >= self.sync_every or _time.monotonic() - self._last_sync >= self.sync_seconds:
            self.sync()

    def write(self, record: StepRecord) -> None:
        raise RuntimeError("StaticWriter takes static steps: write_step")

    def close(self, status: str, message: str = "") -> None:
        """Record the steps made (``n_steps``), the final ``status`` and ``message``, and close the file."""
        if self._ds is not None and self._n:
            self._ds.setncattr("n_steps", np.int32(self._n - 1))  # same type and size: no header growth
        super().close(status, message)


# ====================================================================================== file completeness
@dataclass(frozen=True)
class FileState:
    """What a results file says of its own completeness, and whether the bytes are there.

    ``n_stored``: records of the unlimited dimension (the header's count); ``n_valid``: the ``n_records``
    attribute (``n_stored`` for files without it; -1 where unknown); ``status``: the ``status``
    attribute, padding removed; ``size`` and ``needed``: the file's bytes and those its ``n_valid``
    records and fixed variables need (None if the format is not netCDF-3)."""

    path: Path
    n_stored: int
    n_valid: int
    status: str
    size: int
    needed: int | None
    header_complete: bool = True

    def problem(self) -> str | None:
        """Why the file cannot be read as it says (truncated, more valid records than stored), or None."""
        if not self.header_complete:
            return f"{self.path} is truncated inside its header ({self.size} bytes)"
        if self.n_valid > self.n_stored:
            return (
                f"{self.path} says it holds {self.n_valid} valid records but stores only {self.n_stored}: "
                "the file is damaged"
            )
        if self.needed is not None and self.size < self.needed:
            return (
                f"{self.path} is truncated: it has {self.size} bytes, its {self.n_valid} records need "
                f"{self.needed} (an incomplete copy or download?)"
            )
        return None


_NC_SIZES = {1: 1, 2: 1, 3: 2, 4: 4, 5: 4, 6: 8}


@dataclass(frozen=True)
class _Var:
    """A variable of a netCDF-3 header: name, whether it is a record variable, its offset, vsize (bytes
    per record, padded to 4), external type code, shape (the record dimension left out) and bytes."""

    name: str
    record: bool
    begin: int
    vsize: int
    kind: int
    shape: tuple[int, ...]
    nbytes: int


def _header(fh):
    """Parse a netCDF-3 (CDF-1 or CDF-2) header: (the record count, [:class:`_Var`], the integer and text
    global attributes, {global attribute: (offset of its value, type code, count)}); None if not
    netCDF-3."""
    magic = fh.read(4)
    if len(magic) < 4 or magic[:3] != b"CDF" or magic[3] not in (1, 2):
        return None
    wide = magic[3] == 2

    def u32() -> int:
        b = fh.read(4)
        if len(b) < 4:
            raise EOFError
        return struct.unpack(">I", b)[0]

    def name() -> str:
        n = u32()
        text = fh.read(n)
        fh.read((-n) % 4)
        return text.decode("utf-8", "replace")

    def atts(where: dict | None = None) -> dict[str, object]:
        u32()
        out = {}
        for _ in range(u32()):
            key, kind, count = name(), u32(), u32()
            size = _NC_SIZES.get(kind, 1) * count
            if where is not None:
                where[key] = (fh.tell(), kind, count)
            raw = fh.read(size)
            fh.read((-size) % 4)
            if kind == 2:
                out[key] = raw.decode("utf-8", "replace")
            elif kind == 4 and count == 1:
                out[key] = struct.unpack(">i", raw)[0]
        return out

    numrecs = u32()
    u32()
    dims = [(name(), u32())[1] for _ in range(u32())]
    offsets: dict = {}
    gatts = atts(offsets)
    u32()
    variables = []
    for _ in range(u32()):
        vname = name()
        ids = [u32() for _ in range(u32())]
        atts()
        kind, vsize = u32(), u32()
        begin = struct.unpack(">Q", fh.read(8))[0] if wide else u32()
        record = bool(ids) and dims[ids[0]] == 0
        shape = tuple(dims[i] for i in ids[1 if record else 0 :])
        nbytes = _NC_SIZES.get(kind, 1) * math.prod(shape)
        variables.append(_Var(vname, record, begin, vsize, kind, shape, nbytes))
    return numrecs, variables, gatts, offsets


def _layout(fh) -> tuple[int, list[tuple[bool, int, int, int]], dict[str, object]] | None:
    """Parse a netCDF-3 (CDF-1 or CDF-2) header: (the record count, [(is a record variable, begin, vsize,
    bytes of one record or of the whole variable)], the integer and text global attributes)."""
    parsed = _header(fh)
    if parsed is None:
        return None
    numrecs, variables, gatts, _ = parsed
    return numrecs, [(v.record, v.begin, v.vsize, v.nbytes) for v in variables], gatts


#: numpy's big-endian types of the netCDF-3 external types (byte, char, short, int, float, double).
_NC_DTYPES = {1: ">i1", 2: "S1", 3: ">i2", 4: ">i4", 5: ">f4", 6: ">f8"}


class _RecordFile:
    """The records of a netCDF-3 file that the library created, appended with one write per block.

    The library writes a record variable one record at a time (≈ 2 µs per variable and record: 60 µs
    per record of the flying beam's 30 variables, 3× the step); a block of records is one contiguous
    run of bytes in the file's record section, so this writes it at once: a numpy structured array whose
    fields sit at the variables' offsets within a record (big-endian, as the format stores them). The
    header's record count (``numrecs``) and the ``n_records`` attribute are rewritten in place (same
    size); the library reads the file as its own."""

    def __init__(self, path: Path, groups: dict[str, Sequence[str]]):
        self.fh = open(path, "r+b")  # noqa: SIM115 - closed by close()
        try:
            parsed = _header(self.fh)
            if parsed is None:
                raise ValueError(f"{path}: not a netCDF-3 file")
            numrecs, variables, _, offsets = parsed
            records = [v for v in variables if v.record]
            self.fixed = {v.name: v for v in variables if not v.record}
            if not records:
                raise ValueError(f"{path}: has no record variables")
            self.begin = records[0].begin
            self.recsize = records[0].nbytes if len(records) == 1 else sum(v.vsize for v in records)
            self.groups_given = dict(groups)
            self.dtype = self._dtype(records, groups)
            where, kind, count = offsets["n_records"]
            if kind != 4 or count != 1:
                raise ValueError(f"{path}: its n_records attribute is not one int32")
            self._valid_at = where
            self._text = {k: (o, c) for k, (o, kind, c) in offsets.items() if kind == 2}  # text attributes
            self.numrecs = numrecs
        except BaseException:
            self.fh.close()
            raise

    def _dtype(self, records: list[_Var], groups: dict[str, Sequence[str]]) -> np.dtype:
        """The record as a structured dtype: a group of ``groups`` (variables of one type and shape that
        follow each other in the record, as the writer defines them) is one field [len(group), *shape];
        every other variable a field of its own."""
        by_name = {v.name: v for v in records}
        fields: dict[str, tuple] = {}  # name: (numpy type and shape, offset)
        grouped: set[str] = set()
        self.groups: dict[str, Sequence[str]] = {}
        for group, names in groups.items():
            vs = [by_name.get(n) for n in names]
            if not vs or any(v is None for v in vs):
                continue
            first = vs[0]
            if all(
                v.kind == first.kind and v.shape == first.shape and v.vsize == v.nbytes for v in vs
            ) and all(b.begin == a.begin + a.nbytes for a, b in zip(vs, vs[1:], strict=False)):
                fields[group] = ((_NC_DTYPES[first.kind], (len(vs), *first.shape)), first.begin - self.begin)
                grouped.update(names)
                self.groups[group] = tuple(names)
        for v in records:
            if v.name not in grouped:
                fmt = (_NC_DTYPES[v.kind], v.shape) if v.shape else _NC_DTYPES[v.kind]
                fields[v.name] = (fmt, v.begin - self.begin)
        order = sorted(fields, key=lambda name: fields[name][1])  # in the record's order: a buffer
        return np.dtype(
            {
                "names": order,
                "formats": [fields[name][0] for name in order],
                "offsets": [fields[name][1] for name in order],
                "itemsize": self.recsize,
            }
        )

    def pack(self, columns: dict[str, np.ndarray]) -> np.ndarray:
        """The records [n] of ``columns``: a group's values [n, len(group), *shape] (or its variables'
        by name), each other variable's [n, *shape]; a variable of the file not given stays 0."""
        n = len(next(iter(columns.values())))
        out = np.zeros(n, dtype=self.dtype)
        names = self.dtype.names
        for key, values in columns.items():
            if key in names:
                out[key] = values
            elif key in self.groups_given:
                for j, name in enumerate(self.groups_given[key]):
                    if name in names:
                        out[name] = values[:, j]
        return out

    def width(self, name: str) -> int:
        """The size of the (only) fixed dimension of record variable ``name``, read from its field."""
        for group, names in self.groups.items():
            if name in names:
                return int(self.dtype[group].shape[1])
        return int(self.dtype[name].shape[0])

    def write_fixed(self, name: str, values: np.ndarray) -> None:
        """The values of fixed (not record) variable ``name``, in its type and shape."""
        v = self.fixed[name]
        data = np.ascontiguousarray(np.asarray(values).astype(_NC_DTYPES[v.kind]).reshape(v.shape))
        if data.nbytes != v.nbytes or v.vsize != v.nbytes:
            raise ValueError(f"{name}: {data.nbytes} bytes of values for a variable of {v.nbytes}")
        os.pwrite(self.fh.fileno(), data.tobytes(), v.begin)

    def write(self, first: int, records: np.ndarray) -> None:
        """Records ``first`` … of the structured array ``records`` (dtype :attr:`dtype`)."""
        os.pwrite(self.fh.fileno(), memoryview(records).cast("B"), self.begin + first * self.recsize)

    def set_count(self, n: int) -> None:
        """The header's record count, n if it is more than the file holds (a resumed run's file keeps the
        records after its checkpoint until they are overwritten)."""
        if n > self.numrecs:
            os.pwrite(self.fh.fileno(), struct.pack(">I", n), 4)
            self.numrecs = n

    def set_valid(self, n: int) -> None:
        """The ``n_records`` attribute."""
        os.pwrite(self.fh.fileno(), struct.pack(">i", n), self._valid_at)

    def set_text(self, values: dict[str, str]) -> bool:
        """Text global attributes rewritten in place, if each encodes (UTF-8) to the bytes the header holds
        for it; False (nothing written) otherwise."""
        encoded = {key: text.encode("utf-8") for key, text in values.items()}
        for key, raw in encoded.items():
            where = self._text.get(key)
            if where is None or where[1] != len(raw):
                return False
        for key, raw in encoded.items():
            os.pwrite(self.fh.fileno(), raw, self._text[key][0])
        return True

    def close(self) -> None:
        self.fh.close()


def file_state(path: str | Path) -> FileState:
    """The :class:`FileState` of a results file, from its header alone (no data is read)."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        try:
            parsed = _layout(fh)
        except (EOFError, struct.error, IndexError):
            return FileState(path, 0, 0, "", size, size + 1, header_complete=False)
    if parsed is None:  # not netCDF-3: nothing to check here (n_valid -1: unknown)
        return FileState(path, 0, -1, "", size, None)
    numrecs, variables, gatts = parsed
    n_valid = gatts.get("n_records")
    n_valid = numrecs if not isinstance(n_valid, int) else n_valid
    records = [v for v in variables if v[0]]
    if not records:  # no unlimited dimension (a static file): every record is a fixed variable's
        numrecs = max(n_valid, 0)
    recsize = records[0][3] if len(records) == 1 else sum(v[2] for v in records)
    ends = [begin + nbytes for rec, begin, _, nbytes in variables if not rec]
    if n_valid > 0:
        ends += [begin + (min(n_valid, numrecs) - 1) * recsize + nbytes for _, begin, _, nbytes in records]
    status = gatts.get("status", "")
    return FileState(path, numrecs, n_valid, str(status).rstrip(), size, max(ends, default=0))


#: Test hook: ``REISSNER_CRASH_AT=NAME`` or ``NAME:K`` SIGKILLs this process at the K-th (default first)
#: pass through the point NAME of the writer ("resume-opened", "resume-truncated", "write",
#: "sync-records", "close"), so that tests can kill a run at an exact phase; ``NAME:K:INT`` (or another
#: signal name) sends that signal instead, once.
_CRASH_COUNTS: dict[str, int] = {}


_CRASH_AT = os.environ.get("REISSNER_CRASH_AT", "")


def _crash_point(name: str) -> None:
    spec = _CRASH_AT
    if not spec:
        return
    target, _, rest = spec.partition(":")
    if target != name:
        return
    count, _, signame = rest.partition(":")
    _CRASH_COUNTS[name] = _CRASH_COUNTS.get(name, 0) + 1
    if signame:
        if _CRASH_COUNTS[name] == int(count or 1):
            os.kill(os.getpid(), getattr(signal, f"SIG{signame}"))
    elif _CRASH_COUNTS[name] >= int(count or 1):
        os.kill(os.getpid(), signal.SIGKILL)
