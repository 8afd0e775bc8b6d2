"""Input and output: TOML model files, the streamed netCDF results file, datasets and VTK export.

Heavy dependencies (pydantic, netCDF4, xarray, meshio) are imported only when a function needs them, so
``import reissner`` stays light. The public entry points:

- :func:`load_model` / :func:`parse_model` → :class:`~reissner.io.modelfile.ModelFile` (``.model``,
  ``.analysis``, ``.output``); errors are :class:`ModelFileError`.
- :class:`~reissner.io.netcdf.NetCDFWriter`, a :class:`reissner.analysis.result.Sink` that streams
  ``results.nc`` during a run.
- :func:`result_to_dataset`, :func:`open_results`, :func:`export_vtk`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from reissner.io.errors import ModelFileError as ModelFileError
from reissner.io.errors import ResultsFileError as ResultsFileError

if TYPE_CHECKING:  # pragma: no cover
    from pathlib import Path

    from reissner.io.modelfile import ModelFile

__all__ = [
    "ModelFileError",
    "ResultsFileError",
    "load_model",
    "parse_model",
    "NetCDFWriter",
    "result_to_dataset",
    "open_results",
    "export_vtk",
]


def load_model(path: str | Path, *, overrides: dict[str, Any] | None = None) -> ModelFile:
    """Read, validate and build a TOML model file.

    The format is described in ``docs/model-format.md``; the full reader with the command line's
    ``--set`` pairs is :func:`reissner.io.modelfile.load_model`.

    Parameters
    ----------
    path : str or pathlib.Path
        The model file.
    overrides : dict, optional
        Keys of the ``[analysis]`` table that replace the file's before validation (the command line's
        ``--dt``, ``--integrator``, ...), e.g. ``{"dt": 0.05}`` (s). A changed ``integrator`` drops the
        file's integrator parameters unless they are overridden too.

    Returns
    -------
    reissner.io.modelfile.ModelFile
        ``.model`` (a :class:`reissner.Model`, the same object the Python API builds), ``.analysis`` (the
        validated ``[analysis]`` table: kind, integrator, dt and t_end (s), ...), ``.output``, ``.source``,
        ``.sha256`` of the file's bytes and its ``.text``.

    Raises
    ------
    ModelFileError
        If the file is missing, too large, not UTF-8, not valid TOML, or fails validation or building;
        the error names the file and the key path of each problem.

    See Also
    --------
    parse_model : The same from a string.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import reissner
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "beam.toml"
    >>> _ = path.write_text('''
    ... sections.beam = { EA = 1e4, GA = 1e4, EI = 100.0, rhoA = 1.0, rhoI = 10.0 }
    ... members = [{ name = "beam", start = [6.0, 0.0], end = [0.0, 8.0], n_elements = 4, section = "beam" }]
    ... analysis = { kind = "dynamic", integrator = "energy-conserving", dt = 0.1, t_end = 0.5 }
    ... ''')
    >>> model_file = reissner.load_model(path, overrides={"dt": 0.25})
    >>> model_file.model.n_elements, model_file.analysis.integrator, model_file.analysis.dt
    (4, 'energy-conserving', 0.25)
    >>> a = model_file.analysis
    >>> reissner.simulate(model_file.model, a.integrator, dt=a.dt, t_end=a.t_end).time
    array([0.  , 0.25, 0.5 ])
    """
    from reissner.io.modelfile import load_model as _load

    return _load(path, overrides=overrides)


def parse_model(text: str, *, source: str = "<string>", overrides: dict[str, Any] | None = None) -> ModelFile:
    """Parse, validate and build TOML model text.

    Like :func:`load_model`, from a string; the full parser with the command line's ``--set`` pairs is
    :func:`reissner.io.modelfile.parse_model`.

    Parameters
    ----------
    text : str
        The TOML text of a model file.
    source : str, optional
        The name of the text in error messages; default ``"<string>"``.
    overrides : dict, optional
        Keys of the ``[analysis]`` table that replace the text's before validation, as in
        :func:`load_model`.

    Returns
    -------
    reissner.io.modelfile.ModelFile
        The model, its analysis and output settings, as :func:`load_model` returns them.

    Raises
    ------
    ModelFileError
        If the text is not valid TOML or fails validation or building; the error names ``source`` and the
        key path of each problem.

    Examples
    --------
    >>> from reissner.io import ModelFileError, parse_model
    >>> text = '''
    ... sections.beam = { EA = 1e4, GA = 1e4, EI = 100.0 }
    ... members = [{ name = "beam", start = [0.0, 0.0], end = [1.0, 0.0], n_elements = 2, section = "beam" }]
    ... supports = [{ node = "beam.start", kind = "clamp" }]
    ... loads = [{ node = "beam.end", fy = -1.0 }]
    ... analysis = { kind = "static", n_steps = 2 }
    ... '''
    >>> parse_model(text).model.n_nodes
    3
    >>> try:
    ...     parse_model(text.replace("EI = 100.0", "EI = -1.0"), source="beam.toml")
    ... except ModelFileError as error:
    ...     print(error)
    beam.toml: sections.beam.EI must be > 0, got -1.0
    """
    from reissner.io.modelfile import parse_model as _parse

    return _parse(text, source=source, overrides=overrides)


def __getattr__(name: str):
    if name == "NetCDFWriter":
        from reissner.io.netcdf import NetCDFWriter

        return NetCDFWriter
    if name in ("result_to_dataset", "open_results", "static_to_dataset"):
        from reissner.io import dataset

        return getattr(dataset, name)
    if name == "export_vtk":
        from reissner.io.vtk import export_vtk

        return export_vtk
    raise AttributeError(f"module 'reissner.io' has no attribute {name!r}")
