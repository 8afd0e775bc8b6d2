"""Errors of the input layer (no third-party imports, so ``except ModelFileError`` is always cheap)."""

from __future__ import annotations

__all__ = ["ModelFileError", "ResultsFileError", "EXTRAS", "missing_extra", "optional_import"]

#: The optional packages and the extra of the package that installs each (``pip install 'reissner[plot]'``).
EXTRAS = {
    "matplotlib": "plot",
    "xarray": "io",
    "pandas": "io",
    "meshio": "io",
    "dask": "sweep",
    "distributed": "sweep",
    "pyarrow": "sweep",
}


def missing_extra(exc: ImportError) -> str | None:
    """What to install for an optional package that is missing (None: ``exc`` is not about one of
    :data:`EXTRAS`)."""
    top = (getattr(exc, "name", None) or "").split(".")[0]
    if top not in EXTRAS:
        return None
    return f"{top} is not installed; it comes with pip install 'reissner[{EXTRAS[top]}]'"


def optional_import(module: str, what: str):
    """``import module`` for ``what`` (a phrase: "reading results"), or a ModuleNotFoundError whose message
    says which extra to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        hint = missing_extra(exc)
        if hint is None:
            raise
        raise ModuleNotFoundError(f"{what} needs {hint}", name=exc.name) from None


class ModelFileError(ValueError):
    """A model file that cannot be read, parsed, validated or built.

    A subclass of ValueError; ``str(error)`` is the text the command line prints: one line per issue,
    each prefixed by its key path.

    Parameters
    ----------
    source : str
        The file name, or ``"<string>"`` for parsed text.
    issues : list of tuple of (str, str)
        ``(key_path, message)`` pairs, e.g. ``("members[2].section.EA", "must be > 0, got -1.0")``; an
        empty key path for an issue of the whole file.

    Attributes
    ----------
    source : str
        As given.
    issues : list of tuple of (str, str)
        As given.

    Examples
    --------
    >>> from reissner.io import ModelFileError
    >>> print(ModelFileError("beam.toml", [("sections.beam.EA", "must be > 0, got -1.0")]))
    beam.toml: sections.beam.EA must be > 0, got -1.0
    """

    def __init__(self, source: str, issues: list[tuple[str, str]]):
        self.source = str(source)
        self.issues = list(issues)
        super().__init__(self._text())

    def _text(self) -> str:
        lines = [_line(path, msg) for path, msg in self.issues]
        if len(lines) == 1:
            return f"{self.source}: {lines[0]}"
        return f"{self.source}: {len(lines)} problems\n" + "\n".join(f"  {line}" for line in lines)


_CONTINUATIONS = ("must ", "is ", "has ", "may ", "refers ", "belongs ", "repeats ")


def _line(path: str, message: str) -> str:
    if not path:
        return message
    sep = " " if message.startswith(_CONTINUATIONS) else ": "
    return f"{path}{sep}{message}"


class ResultsFileError(ValueError):
    """A results directory or file that is missing or not a reissner results file.

    A subclass of ValueError, raised by the readers (:func:`open_results`) with a message naming the
    path and what is wrong.
    """
