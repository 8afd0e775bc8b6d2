"""Read a sweep file: validate it, expand its cases, and build the model and analysis of one case.

A parameter is named by its key path in the base model file (``analysis.alpha``, ``sections.beam.EI``,
``members[0].n_elements``, ``analysis.newton.rtol``) or, for a library base, ``model.ARGUMENT`` (a keyword
argument of the builder) and ``analysis.KEY``. A case's model is the base with its values put in at those
paths and then read by :func:`reissner.io.parse_model`, so every model-file rule (types, ranges, references,
which integrator takes which parameter) holds for every case, with the same messages.
"""

from __future__ import annotations

import copy
import hashlib
import inspect
import itertools
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from reissner.io.errors import ModelFileError
from reissner.sweeps import _schema as W

__all__ = [
    "SweepFileError",
    "Sweep",
    "Case",
    "load_sweep",
    "parse_sweep",
    "build_case",
    "parse_key_path",
    "RECORD_VERSION",
    "metric_names",
    "value_text",
]

#: Version of the per-case record (part of each case's hash: a new version re-runs every case).
RECORD_VERSION = 1

_OVERRIDE_NOTE = re.compile(r" \(given on the command line as --[\w-]+\)")
_CUSTOM_ERRORS = ("empty_range", "log_range", "base_kind", "base_file_extra", "base_needs_analysis",
                  "nothing_to_vary")  # fmt: skip
_SEGMENT = re.compile(r"^(?P<key>[A-Za-z0-9_\-]+)(?P<idx>(\[-?\d+\])*)$")
_INDEX = re.compile(r"\[(-?\d+)\]")

# A one-element model that carries a library base's [analysis] table through the model-file reader, so
# that the analysis of a library case is validated by exactly the rules (and messages) of a model file.
_CARRIER = {"members": [{"start": [0.0, 0.0], "end": [1.0, 0.0], "n_elements": 1,
                         "section": {"EA": 1.0, "GA": 1.0, "EI": 1.0}}]}  # fmt: skip


class SweepFileError(ModelFileError):
    """A sweep file that cannot be read or validated; a :class:`~reissner.io.ModelFileError`.

    Parameters
    ----------
    source : str
        The sweep file, or ``"<string>"`` for parsed text.
    issues : list of tuple of (str, str)
        ``(key_path, message)`` pairs in the sweep file's terms, e.g.
        ``('grid."analysis.alpah"', "unknown key path analysis.alpah (value 0.1): ...")``.
    """


@dataclass(frozen=True)
class Case:
    """One run of a sweep: its ``parameters`` (key path → value), a ``label`` for tables and legends, its
    ``id`` (a hash of the base, the parameters and the metrics: the name of its record on disk), its
    ``index`` in the sweep, its ``role`` ("case", or "reference" for the displacement-error reference) and
    its ``series``: the label of the ``[[cases]]`` entry it comes from ("" without a case list), which the
    figures use to group lines."""

    id: str
    index: int
    parameters: dict[str, Any]
    label: str
    role: str = "case"
    series: str = ""


@dataclass(frozen=True)
class BaseSpec:
    """The base model, resolved: ``kind`` "file" (``raw``: the model file's TOML as a dict, ``path``) or
    "library" (``library`` name, ``arguments``, ``analysis`` table); ``identity`` hashes what defines it."""

    kind: str
    identity: str
    raw: dict = field(default_factory=dict, repr=False)
    path: str = ""
    library: str = ""
    arguments: dict = field(default_factory=dict)
    analysis: dict = field(default_factory=dict)

    def payload(self) -> dict:
        """A plain, picklable description (what a dask task receives)."""
        return {
            "kind": self.kind,
            "raw": self.raw,
            "path": self.path,
            "library": self.library,
            "arguments": self.arguments,
            "analysis": self.analysis,
        }


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file: the cases to run, the metrics to collect and the figures to draw.

    :func:`load_sweep` and :func:`parse_sweep` build it; :func:`run_sweep` runs it.

    Parameters
    ----------
    name : str
        The sweep's name (default: the file stem).
    source : str
        The sweep file.
    base : reissner.sweeps._spec.BaseSpec
        The base model, resolved: a model file or a builder of :mod:`reissner.model.library`.
    cases : list of Case
        The cases in order: the product of the ``[[cases]]`` list, the ``[grid]`` and the ``[samples]``.
    reference : Case or None
        The reference case of the displacement errors, if the metrics name one.
    parameters : list of str
        The key paths that cases set, in file order.
    varied : list of str
        Those of ``parameters`` that take more than one value.
    metrics : reissner.sweeps._schema.Metrics
        The ``[metrics]`` table.
    plot : reissner.sweeps._schema.Plot
        The ``[plot]`` table.
    keep_results : bool
        Also write each case's full results (``OUT/cases/<id>.nc``).
    spec : reissner.sweeps._schema.SweepSpec
        The validated schema object.

    Attributes
    ----------
    all_cases : list of Case
        The cases and, first, the reference case if there is one.
    """

    name: str
    source: str
    base: BaseSpec
    cases: list[Case]
    reference: Case | None
    parameters: list[str]
    varied: list[str]
    metrics: W.Metrics
    plot: W.Plot
    keep_results: bool
    spec: W.SweepSpec = field(repr=False)

    @property
    def all_cases(self) -> list[Case]:
        """The cases and, first, the reference case if there is one."""
        return ([self.reference] if self.reference else []) + list(self.cases)


# ============================================================================================ key paths
def parse_key_path(path: str) -> list[str | int]:
    """``"members[0].section.EA"`` → ``["members", 0, "section", "EA"]``; raises ValueError."""
    if not isinstance(path, str) or not path:
        raise ValueError("must be a key path such as analysis.alpha or sections.beam.EI")
    parts: list[str | int] = []
    for seg in path.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            raise ValueError(
                f"is not a key path: segment {seg!r} must be a key of letters, digits, '_' and '-' with "
                "optional [K] indices (e.g. members[0].n_elements)"
            )
        parts.append(m["key"])
        parts.extend(int(k) for k in _INDEX.findall(m["idx"]))
    return parts


def _show_path(parts: list) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _walk(raw: Any, parts: list, what: str) -> None:
    """Check that every container on the way to the last part exists in ``raw``; raise ValueError."""
    node = raw
    for k, part in enumerate(parts[:-1]):
        here = _show_path(parts[: k + 1])
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ValueError(f"{_show_path(parts[:k])} is not an array in the {what}")
            if not -len(node) <= part < len(node):
                raise ValueError(f"{here} does not exist: the {what} has {len(node)} entries there")
            node = node[part]
        else:
            if not isinstance(node, dict):
                raise ValueError(f"{_show_path(parts[:k])} is not a table in the {what}")
            if part not in node:
                keys = ", ".join(map(str, node)) or "none"
                raise ValueError(f"{here} does not exist in the {what} (keys there: {keys})")
            node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not -len(node) <= last < len(node):
            raise ValueError(f"{_show_path(parts)} does not exist in the {what}")
    elif not isinstance(node, dict):
        raise ValueError(f"{_show_path(parts[:-1])} is not a table in the {what}")


def _put(raw: dict, parts: list, value: Any, path: str, what: str) -> None:
    try:
        _walk(raw, parts, what)
    except ValueError as exc:
        raise ValueError(f"unknown key path {path}: {exc}") from None
    _set(raw, parts, value)


def _set(raw: dict, parts: list, value: Any) -> None:
    node = raw
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = value


# ============================================================================================= TOML out
def dump_toml(data: dict) -> str:
    """TOML text of plain data (tables, arrays, strings, numbers, booleans), with inline tables; what
    :func:`tomllib.loads` reads back as ``data``."""
    from reissner.io.tomlwrite import dumps

    return dumps(data)


# ========================================================================================== build a case
def _analysis_top(parts: list) -> bool:
    return len(parts) == 2 and parts[0] == "analysis" and isinstance(parts[1], str)


def build_case(base: dict, parameters: dict[str, Any]):
    """The :class:`~reissner.Model` and :class:`~reissner.io.modelfile.AnalysisSettings` of one case:
    ``base`` as :meth:`BaseSpec.payload` returns it, ``parameters`` key path → value. Raises
    :class:`ModelFileError` (model-file rules) or ValueError (a key path that does not fit the base)."""
    from reissner.io.modelfile import parse_model

    overrides: dict[str, Any] = {}
    if base["kind"] == "file":
        raw = copy.deepcopy(base["raw"])
        for path, value in parameters.items():
            parts = parse_key_path(path)
            if _analysis_top(parts):
                overrides[parts[1]] = value
                continue
            if parts[:2] == ["analysis", "newton"]:
                raw.setdefault("analysis", {}).setdefault("newton", {})
            _put(raw, parts, value, path, "base model")
        mf = parse_model(dump_toml(raw), source=base["path"], overrides=overrides)
        return mf.model, mf.analysis
    arguments = dict(base["arguments"])
    table = copy.deepcopy(base["analysis"])
    for path, value in parameters.items():
        parts = parse_key_path(path)
        if parts[0] == "model":
            if len(parts) != 2 or not isinstance(parts[1], str):
                raise ValueError("a library model takes model.ARGUMENT, one keyword argument of its builder")
            arguments[parts[1]] = value
        elif parts[0] == "analysis":
            if _analysis_top(parts):
                overrides[parts[1]] = value
                continue
            if parts[:2] == ["analysis", "newton"]:
                table.setdefault("newton", {})
            _put({"analysis": table}, parts, value, path, "base analysis")
        else:
            raise ValueError(
                "a library base takes key paths model.ARGUMENT (an argument of the builder) and analysis.KEY"
            )
    mf = parse_model(
        dump_toml({**_CARRIER, "analysis": table}), source="[base.analysis]", overrides=overrides
    )
    builder = _library_builder(base["library"])
    _check_arguments(base["library"], builder, arguments)
    try:
        model = builder(**arguments)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"reissner.model.library.{base['library']}: {exc}") from None
    return model, mf.analysis


def _library_builder(name: str):
    from reissner.model import library

    names = list(getattr(library, "__all__", []))
    if name not in names:
        from reissner.io.schema import suggest

        raise ValueError(f"must be one of {', '.join(map(repr, names))}, got {name!r}{suggest(name, names)}")
    return getattr(library, name)


def _check_arguments(name: str, builder, arguments: dict) -> None:
    allowed = list(inspect.signature(builder).parameters)
    for key in arguments:
        if key not in allowed:
            from reissner.io.schema import suggest

            raise ValueError(
                f"model.{key} is not an argument of reissner.model.library.{name}{suggest(key, allowed)} "
                f"(allowed: {', '.join(allowed)})"
            )


# =========================================================================================== read a file
def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file.

    Validates its schema, every key path against the base model and every value (each grid value alone,
    each listed case, the bounds of each sampled range); the format is in ``docs/sweeps.md``.

    Parameters
    ----------
    path : str or pathlib.Path
        The sweep file (TOML); a base model file it names is found relative to it.

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    SweepFileError
        If the file cannot be read, is not valid TOML, or fails validation; the error names the file, the
        key path, the value and what is allowed.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SweepFileError(str(path), [("", "no such file")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SweepFileError(str(path), [("", f"cannot be read: {exc}")]) from None
    return parse_sweep(text, source=str(path), folder=path.parent, default_name=path.stem)


def parse_sweep(
    text: str, *, source: str = "<string>", folder: str | Path = ".", default_name: str = "sweep"
) -> Sweep:
    """Parse and validate sweep text; like :func:`load_sweep`, from a string.

    Parameters
    ----------
    text : str
        The TOML text of a sweep file.
    source : str, optional
        The name of the text in error messages; default ``"<string>"``.
    folder : str or pathlib.Path, default "."
        The folder a base model file is found relative to.
    default_name : str, default "sweep"
        The sweep's name when the text gives none.

    Returns
    -------
    Sweep
        The validated sweep.

    Raises
    ------
    SweepFileError
        If the text is not valid TOML or fails validation.

    Examples
    --------
    >>> from reissner.sweeps import SweepFileError, parse_sweep
    >>> text = '''
    ... [base]
    ... library = "flying_beam"
    ... arguments = { n_elements = 4 }
    ... analysis = { integrator = "energy-decaying", dt = 0.1, t_end = 0.5 }
    ... [grid]
    ... "analysis.alpha" = [0.0, 0.2]
    ... '''
    >>> [case.label for case in parse_sweep(text).cases]
    ['alpha=0', 'alpha=0.2']
    >>> try:
    ...     parse_sweep(text.replace("[0.0, 0.2]", "[0.0, -0.2]"))
    ... except SweepFileError as error:
    ...     print(error)
    <string>: grid."analysis.alpha": analysis.alpha must be >= 0, got -0.2
    """
    from reissner.io.modelfile import format_error

    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepFileError(source, [("", f"is not valid TOML: {exc}")]) from None
    issues = _precheck(raw)
    if issues:
        raise SweepFileError(source, issues)
    try:
        spec = W.SweepSpec.model_validate(raw)
    except ValidationError as exc:
        seen: dict[str, str] = {}
        for err in exc.errors():
            p, m = format_error(err)
            if err["type"] in _CUSTOM_ERRORS:
                m = err["msg"]
            seen.setdefault(p, m)  # a union reports one error per branch: keep the first
        raise SweepFileError(source, list(seen.items())) from None
    base = _resolve_base(spec.base, source, Path(folder))
    grid, sampled, listed = _expand(spec)
    combos = _combine(listed, grid, sampled)
    entries = _entries(listed, combos)
    reference_params = None if spec.metrics.reference is None else dict(spec.metrics.reference)
    _validate_cases(base, source, combos, entries, listed, grid, reference_params)
    names = list(dict.fromkeys(k for c in combos for k in c if k != "label"))
    varied = [k for k in names if len({_hashable(c.get(k)) for c in combos}) > 1]
    metrics_id = spec.metrics.model_dump(mode="json")
    cases = []
    for i, (combo, entry) in enumerate(zip(combos, entries, strict=True)):
        params = {k: v for k, v in combo.items() if k != "label"}
        series = ""
        if entry is not None:
            own = {k: v for k, v in entry.items() if k != "label"}
            series = str(entry.get("label") or _label(own, [k for k in varied if k in own]))
        rest = [value_text(k, params[k]) for k in varied if k in params and (entry is None or k not in entry)]
        label = ", ".join([series, *rest] if series else rest) or _label(params, [])
        cases.append(Case(_case_id(base, params, metrics_id), i, params, label, series=series))
    reference = None
    if reference_params is not None:
        reference = Case(_case_id(base, reference_params, metrics_id), -1, reference_params, "reference",
                         role="reference")  # fmt: skip
    _check_metrics(spec, base, cases[0].parameters if cases else {}, source)
    _check_plot(spec, names, source)
    return Sweep(
        name=spec.name or default_name,
        source=source,
        base=base,
        cases=cases,
        reference=reference,
        parameters=names,
        varied=varied,
        metrics=spec.metrics,
        plot=spec.plot,
        keep_results=spec.keep_results,
        spec=spec,
    )


def _q(key: str) -> str:
    return f'"{key}"'


def _hashable(v):
    return json.dumps(v, sort_keys=True)


def _unhash(s):
    return json.loads(s)


def _precheck(raw: dict) -> list[tuple[str, str]]:
    """Clear messages for the mistakes a union type would report twice: a grid entry that is neither an
    array nor a range table, an empty array, a key path that cannot be parsed."""
    issues = []
    grid = raw.get("grid")
    if isinstance(grid, dict):
        for key, values in grid.items():
            where = f"grid.{_q(key)}"
            if isinstance(values, list) and not values:
                issues.append((where, "is an empty range: give at least one value, e.g. [0.0, 0.1]"))
            elif not isinstance(values, list | dict):
                issues.append(
                    (where, f"must be an array of values or a range {{ start, stop, num }}, got {values!r}")
                )
    tables = [("grid", grid), ("metrics.reference", (raw.get("metrics") or {}).get("reference"))]
    samples = raw.get("samples")
    if isinstance(samples, dict):
        tables.append(("samples.ranges", samples.get("ranges")))
    cases = raw.get("cases")
    if isinstance(cases, list):
        tables += [(f"cases[{k}]", c) for k, c in enumerate(cases)]
    for where, table in tables:
        if isinstance(table, dict):
            for key in table:
                if key == "label" and where.startswith("cases"):
                    continue
                try:
                    parse_key_path(key)
                except ValueError as exc:
                    issues.append((f"{where}.{_q(key)}", str(exc)))
    return issues


def _resolve_base(b: W.Base, source: str, folder: Path) -> BaseSpec:
    if b.model is not None:
        path = (folder / b.model) if not Path(b.model).is_absolute() else Path(b.model)
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            reason = "no such file" if isinstance(exc, FileNotFoundError) else f"cannot be read: {exc}"
            raise SweepFileError(source, [("base.model", f"{reason}: {path} (paths are relative to the sweep "
                                                         "file)")]) from None  # fmt: skip
        try:
            raw = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SweepFileError(source, [("base.model", f"{path} is not valid TOML: {exc}")]) from None
        identity = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return BaseSpec("file", identity, raw=raw, path=str(path))
    try:
        builder = _library_builder(b.library)
    except ValueError as exc:
        raise SweepFileError(source, [("base.library", str(exc))]) from None
    try:
        _check_arguments(b.library, builder, b.arguments)
    except ValueError as exc:
        raise SweepFileError(source, [("base.arguments", str(exc).replace("model.", "", 1))]) from None
    ident = json.dumps(
        {"library": b.library, "arguments": b.arguments, "analysis": b.analysis}, sort_keys=True
    )
    return BaseSpec(
        "library",
        hashlib.sha256(ident.encode()).hexdigest(),
        library=b.library,
        arguments=dict(b.arguments),
        analysis=dict(b.analysis or {}),
    )


#: Up to this many cases every case is built once when the file is read; above, each value of each
#: parameter is tried in the context of the first case, and combinations are checked when they run.
FULL_CHECK_LIMIT = 2000
_MAX_ISSUES = 12


def _validate_cases(base, source, combos, entries, listed, grid, reference_params) -> None:
    """Build the base with each case's values; report problems at the sweep-file place of the parameter
    that causes them (``grid."analysis.alpha"``, ``cases[2]``, ``samples.ranges."..."``)."""
    payload = base.payload()

    def origin(key: str, entry: dict | None) -> str:
        if entry is not None and key in entry:
            return f"cases[{next(j for j, e in enumerate(listed) if e is entry)}]"
        if key in grid:
            return f"grid.{_q(key)}"
        return f"samples.ranges.{_q(key)}"

    if len(combos) <= FULL_CHECK_LIMIT:
        todo = list(zip(combos, entries, strict=True))
    else:
        todo = []
        keys = dict.fromkeys(k for c in combos for k in c if k != "label")
        for key in keys:
            values = list(dict.fromkeys(_hashable(c[key]) for c in combos if key in c))
            if len(values) > 50:
                nums = [_unhash(v) for v in values]
                values = [_hashable(min(nums)), _hashable(max(nums))]
            for v in values:
                todo.append(({**combos[0], key: _unhash(v)}, entries[0]))
    issues: dict[tuple[str, str, str], str] = {}

    def add(where: str, key: str, path: str, message: str, context: dict) -> None:
        ident = (where, path, message)
        if ident in issues:
            return
        problem = _join_message(path, message)
        shown = ", ".join(f"{k} = {v!r}" for k, v in context.items())
        if key:
            value = context[key]
            if "not a known key" in message:
                text = f"unknown key path {key} (value {value!r}): {problem}"
            elif message.startswith("unknown key path"):
                text = f"{message} (value {value!r})"
            elif path == key:
                text = problem
            else:
                text = f"{key} = {value!r}: {problem}"
            if len(context) > 1:
                text += f" (in the case {shown})"
        else:
            text = f"with {shown}, the base model is invalid: {problem}"
        issues[ident] = text

    checks = [(c, e, None) for c, e in todo]
    if reference_params is not None:
        checks.insert(0, (reference_params, None, "metrics.reference"))
    for combo, entry, fixed in checks:
        params = {k: v for k, v in combo.items() if k != "label"}
        try:
            build_case(payload, params)
            continue
        except ModelFileError as exc:
            found = exc.issues
        except ValueError as exc:
            found = [("", str(exc))]
        for path, message in found:
            message = _OVERRIDE_NOTE.sub("", message)
            key = next(
                (k for k in params if path and (path == k or path.startswith(k + "."))),
                next((k for k in params if k in message), ""),
            )
            where = fixed or (origin(key, entry) if key else "cases" if listed else "grid")
            add(where, key, path, message, params)
        if len(issues) >= _MAX_ISSUES:
            break
    if issues:
        out = list(issues.items())[:_MAX_ISSUES]
        raise SweepFileError(source, [(where, text) for (where, _, _), text in out])


def _join_message(path: str, message: str) -> str:
    if not path:
        return message
    if message.startswith(("must ", "is ", "has ", "may ")):
        return f"{path} {message}"
    return f"{path}: {message}"


def _grid_values(v) -> list:
    if isinstance(v, W.Range):
        if v.num == 1:
            return [v.start]
        if v.spacing == "log":
            return [float(x) for x in np.geomspace(v.start, v.stop, v.num)]
        return [float(x) for x in np.linspace(v.start, v.stop, v.num)]
    return list(v)


def _expand(spec: W.SweepSpec):
    grid = {k: _grid_values(v) for k, v in spec.grid.items()}
    sampled = []
    if spec.samples is not None:
        from scipy.stats import qmc

        s = spec.samples
        keys = list(s.ranges)
        unit = qmc.LatinHypercube(d=len(keys), seed=s.seed).random(s.n)
        for row in unit:
            point = {}
            for key, u in zip(keys, row, strict=True):
                r = s.ranges[key]
                if r.scale == "log":
                    value = float(math.exp(math.log(r.low) + u * (math.log(r.high) - math.log(r.low))))
                else:
                    value = float(r.low + u * (r.high - r.low))
                point[key] = int(round(value)) if r.integer else value
            sampled.append(point)
    return grid, sampled, [dict(c) for c in spec.cases]


def _combine(listed: list[dict], grid: dict[str, list], sampled: list[dict]) -> list[dict]:
    """Cases × grid × samples (each factor present only if given)."""
    factors = []
    if listed:
        factors.append(listed)
    if grid:
        keys = list(grid)
        factors.append([dict(zip(keys, vals, strict=True)) for vals in itertools.product(*grid.values())])
    if sampled:
        factors.append(sampled)
    out = []
    for combo in itertools.product(*factors):
        merged: dict[str, Any] = {}
        for part in combo:
            merged.update(part)
        out.append(merged)
    return out


def value_text(key: str, value: Any) -> str:
    """``alpha=0.1`` for ``analysis.alpha = 0.1``; an integrator's name alone."""
    if key.endswith("integrator"):
        return str(value)
    name = key.rsplit(".", 1)[-1]
    return f"{name}={value:g}" if isinstance(value, float) else f"{name}={value}"


def _entries(listed: list[dict], combos: list[dict]) -> list[dict | None]:
    """The [[cases]] entry each combination comes from (cases are the outer factor of the product)."""
    if not listed:
        return [None] * len(combos)
    per = len(combos) // len(listed)
    return [listed[i // per] for i in range(len(combos))]


def _label(params: dict, varied: list[str]) -> str:
    shown = [(k, params[k]) for k in varied if k in params] or list(params.items())
    return ", ".join(value_text(k, v) for k, v in shown)


def _case_id(base: BaseSpec, params: dict, metrics: dict) -> str:
    text = json.dumps(
        {"base": base.identity, "parameters": params, "metrics": metrics, "record": RECORD_VERSION},
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def metric_names(metrics: W.Metrics) -> list[str]:
    """The metric columns a sweep with this ``[metrics]`` table produces."""
    from reissner.sweeps._metrics import CORE_METRICS, ref_label

    out = list(CORE_METRICS)
    for ref in metrics.elements:
        out += [f"noise_{c}_{ref_label(ref)}" for c in "NQM"]
    for ref in metrics.nodes:
        for t in metrics.times:
            out += [f"ux_{ref_label(ref)}_at_{t:g}", f"uy_{ref_label(ref)}_at_{t:g}"]
        if metrics.reference is not None:
            out.append(f"disp_error_{ref_label(ref)}")
    return out


def _check_metrics(spec: W.SweepSpec, base: BaseSpec, params: dict, source: str) -> None:
    from reissner.sweeps._metrics import resolve_element, resolve_node

    issues = []
    if spec.metrics.nodes and spec.metrics.reference is None and not spec.metrics.times:
        issues.append(("metrics.nodes", "measure nothing without metrics.times or metrics.reference"))
    try:
        model, _ = build_case(base.payload(), params)
    except (ModelFileError, ValueError):
        model = None  # this combination fails at run time and is recorded there
    if model is not None:
        for key, resolve in (("elements", resolve_element), ("nodes", resolve_node)):
            for k, ref in enumerate(getattr(spec.metrics, key)):
                try:
                    resolve(model, ref)
                except ValueError as exc:
                    issues.append((f"metrics.{key}[{k}]", f"{exc}"))
    allowed = metric_names(spec.metrics)
    wanted = [("plot.metrics", m) for m in spec.plot.metrics]
    wanted += [("plot.scatter", m) for m in spec.plot.scatter or []]
    for where, m in wanted:
        if m not in allowed:
            from reissner.io.schema import suggest

            hint = suggest(m, allowed)
            issues.append((where, f"unknown metric {m!r}{hint} (this sweep has: {', '.join(allowed)})"))
    if issues:
        raise SweepFileError(source, issues)


def _check_plot(spec: W.SweepSpec, names: list[str], source: str) -> None:
    issues = []
    for key in ("x", "y"):
        value = getattr(spec.plot, key)
        if value is not None and value not in names:
            issues.append((f"plot.{key}", f"must be one of the sweep's key paths ({', '.join(names)}), "
                                          f"got {value!r}"))  # fmt: skip
    if issues:
        raise SweepFileError(source, issues)
