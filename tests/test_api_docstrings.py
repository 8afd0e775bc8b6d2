"""The docstrings of the API reference (docs/api.md) are numpydoc docstrings whose examples run.

The objects are read from the autosummary lists of docs/api.md, so that this test follows the page. Each
docstring must pass a chosen set of :func:`numpydoc.validate.validate` checks (every parameter documented
with a type and a description, no unknown parameter, a Returns section for what returns something, a
summary line), have a Raises section unless it is a plain container or an error class, give its float
parameters a unit (or say they are dimensionless) and its arrays a shape; the main entry points must have
an Examples section, and every Examples section runs under :mod:`doctest`. The methods and properties that
the class pages show pass the same checks (a Raises section is asked of none). ``reissner.simulate`` must
list every parameter of its signature with a type, and its times with their unit.

Needs numpydoc (the ``docs`` extra, part of ``test``); without it the test is skipped. The examples run
small models for a few steps: a few seconds once numba's cache holds the kernels.
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import re
import tempfile
from pathlib import Path

import pytest

numpydoc_validate = pytest.importorskip(
    "numpydoc.validate", reason="numpydoc (the docs extra) is not installed"
)
from numpydoc.docscrape import get_doc_object  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
API_PAGE = ROOT / "docs" / "api.md"

#: The numpydoc checks every object of the page must pass.
CHECKS = {
    "GL08": "no docstring",
    "SS01": "no summary",
    "SS02": "summary does not start with a capital letter",
    "SS03": "summary does not end with a period",
    "SS06": "summary longer than one line",
    "GL02": "closing quotes not on their own line",
    "GL03": "double line break",
    "GL07": "sections in the wrong order",
    "PR01": "parameter not documented",
    "PR02": "unknown parameter documented",
    "PR03": "parameters in the wrong order",
    "PR04": "parameter without a type",
    "PR06": "parameter type with a non-standard name",
    "PR07": "parameter without a description",
    "PR10": "missing space before the colon of a parameter",
    "RT01": "no Returns section",
    "RT03": "Returns without a description",
    "SA04": "See Also entry without a description",
}

#: The main entry points: they must show how they are called, in an Examples section.
ENTRY_POINTS = {
    "reissner.Model",
    "reissner.Section",
    "reissner.load_model",
    "reissner.simulate",
    "reissner.Result",
    "reissner.make_integrator",
    "reissner.solve_static",
    "reissner.solve_displacement_control",
    "reissner.solve_arclength",
    "reissner.modal_analysis",
    "reissner.io.parse_model",
    "reissner.io.open_results",
    "reissner.io.result_to_dataset",
    "reissner.io.export_vtk",
    "reissner.sweeps.parse_sweep",
    "reissner.sweeps.run_sweep",
}

#: Objects without a Raises section: containers that check nothing, error classes, the abstract base, the
#: schemes without parameters and the Model (whose constructor takes only a name; its methods check).
NO_RAISES = {
    "reissner.Model",
    "reissner.Result",
    "reissner.StaticResult",
    "reissner.SimulationError",
    "reissner.NewtonFailure",
    "reissner.Integrator",
    "reissner.EnergyConserving",
    "reissner.EnergyMomentum",
    "reissner.Midpoint",
    "reissner.Trapezoidal",
    "reissner.io.ModelFileError",
    "reissner.io.ResultsFileError",
    "reissner.sweeps.Sweep",
    "reissner.sweeps.SweepRun",
    "reissner.sweeps.SweepFileError",
}

#: A unit in parentheses, as the docstrings write them: (s), (m), (N m²), (kg/m), (rad/s), (dimensionless), ...
UNIT = re.compile(
    r"\((?:dimensionless|s|m|rad|N|J|Hz|Pa|bytes|m or rad|kg[^()]*|N [^()]*|N/[^()]*|m[²³⁴]|m/s²?|rad/s|rad²/s²)"
    r"[);,]"
)


def api_objects(page: Path = API_PAGE) -> list[str]:
    """The dotted names of the autosummary entries of ``page``, in page order."""
    names = []
    for block in re.findall(r"```\{eval-rst\}\n(.*?)```", page.read_text(encoding="utf-8"), re.S):
        module = re.search(r"^\.\. currentmodule:: (\S+)", block, re.M)
        if module is None or ".. autosummary::" not in block:
            continue
        body = block.split(".. autosummary::", 1)[1]
        for line in body.splitlines():
            entry = line.strip()
            if entry and not entry.startswith(":"):
                names.append(f"{module.group(1)}.{entry}")
    return names


OBJECTS = api_objects()


def resolve(name: str):
    module, _, attr = name.rpartition(".")
    return getattr(importlib.import_module(module), attr)


def test_the_page_lists_the_api():
    assert len(OBJECTS) >= 40, OBJECTS
    assert len(MEMBERS) >= 80, MEMBERS
    for name in (
        "reissner.simulate",
        "reissner.Model",
        "reissner.io.open_results",
        "reissner.sweeps.run_sweep",
    ):
        assert name in OBJECTS
    for name in OBJECTS:
        resolve(name)  # every entry exists


def problems(obj, name: str) -> list[str]:
    """What is wrong with the docstring of ``obj`` (named ``name`` on the page), as messages."""
    doc = get_doc_object(obj, config={"show_class_members": False})
    report = numpydoc_validate.validate(doc)
    errors = []
    for code, message in report["errors"]:
        if code not in CHECKS:
            continue
        if code == "PR01":  # private constructor fields (a leading underscore) are not part of the API
            missing = [p for p in re.findall(r"'([^']+)'", message) if not p.lstrip("*").startswith("_")]
            if not missing:
                continue
        errors.append(f"{code} ({CHECKS[code]}): {message}")
    if name in ENTRY_POINTS and not doc["Examples"]:
        errors.append("EX01 (no Examples section): an entry point shows how it is called")
    if name not in NO_RAISES and not doc["Raises"]:
        errors.append("no Raises section: name the errors raised for bad input")
    for section in ("Parameters", "Attributes", "Returns"):
        for item in doc[section]:
            text = " ".join(item.desc)
            label = f"{section} {item.name or item.type!r}"
            if item.type.startswith("float") and not UNIT.search(text):
                errors.append(f"{label}: a float without a unit in parentheses (or '(dimensionless)')")
            if "ndarray" in item.type and "shape" not in item.type + text:
                errors.append(f"{label}: an array without its shape")
    return errors


def example_failures(obj, name: str) -> str:
    """The doctest report of the Examples of ``obj``; empty when they all pass."""
    tests = doctest.DocTestFinder(recurse=False).find(obj, name, globs={})
    if not any(t.examples for t in tests):
        return f"{name} has no examples"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    out: list[str] = []
    for test in tests:
        runner.run(test, out=out.append)
    return "".join(out) if runner.failures else ""


@pytest.mark.parametrize("name", OBJECTS)
def test_numpydoc_sections(name):
    errors = problems(resolve(name), name)
    assert not errors, f"{name}:\n  " + "\n  ".join(errors)


def class_members(names: list[str]) -> list[str]:
    """The public methods and properties the class pages show: the classes' own members with a docstring
    (their own or, as autodoc shows it, the one they inherit)."""
    members = []
    for name in names:
        cls = resolve(name)
        if not inspect.isclass(cls):
            continue
        for attr, value in vars(cls).items():
            if attr.startswith("_") or not (callable(value) or isinstance(value, property | classmethod)):
                continue
            if inspect.isclass(value) or not inspect.getdoc(getattr(cls, attr)):
                continue
            members.append(f"{name}.{attr}")
    return members


MEMBERS = class_members(OBJECTS)


def resolve_member(name: str):
    """The method (or property) whose docstring the page shows for ``name``: the member itself, or the one
    of a base class it inherits its docstring from."""
    owner, _, attr = name.rpartition(".")
    for cls in resolve(owner).__mro__:
        if attr not in vars(cls):
            continue
        value = inspect.getattr_static(cls, attr)
        member = value if isinstance(value, property) else getattr(cls, attr)
        if (member.fget if isinstance(member, property) else member).__doc__:
            return member
    raise AssertionError(f"{name} has no docstring")


@pytest.mark.parametrize("name", MEMBERS)
def test_member_docstrings(name):
    """The members follow the same checks, except that a Raises section is asked of none."""
    errors = [e for e in problems(resolve_member(name), name) if not e.startswith("no Raises")]
    assert not errors, f"{name}:\n  " + "\n  ".join(errors)


EXAMPLES = [n for n in OBJECTS if n in ENTRY_POINTS or ">>>" in (resolve(n).__doc__ or "")]


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_run(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # the examples' temporary folders land here
    failures = example_failures(resolve(name), name)
    assert not failures, failures


def test_simulate_lists_every_parameter_with_its_unit():
    import reissner

    doc = get_doc_object(reissner.simulate)
    documented = {p.name: p for p in doc["Parameters"]}
    signature = inspect.signature(reissner.simulate).parameters
    assert list(documented) == list(signature)
    for name, parameter in signature.items():
        item = documented[name]
        assert item.type and item.desc, name
        if parameter.annotation in (float, "float"):
            assert UNIT.search(" ".join(item.desc)), f"simulate's {name} has no unit"
    units = {
        "dt": "(s)",
        "t_end": "(s)",
        "t_start": "(s)",
        "output_warning_bytes": "(bytes)",
        "progress": "J",
    }
    for name, unit in units.items():
        assert unit in " ".join(documented[name].desc), (name, unit)
    assert "(s)" in " ".join(d for p in doc["Returns"] for d in p.desc)


def _broken(model, dt: float, t_end: float) -> int:
    """Integrate the model.

    Parameters
    ----------
    model : Model
        The model.
    dt : float
        Time step.
    t_start : float
        Start time (s).

    Examples
    --------
    >>> 1 + 1
    3
    """
    return 0


def test_the_checks_can_fail():
    """A docstring with a parameter missing, one unknown, no unit, no Returns and no Raises fails, and so
    does an example whose output is wrong."""
    errors = "\n".join(problems(_broken, "reissner.simulate"))
    for expected in ("PR01", "PR02", "RT01", "no Raises section", "'dt': a float without a unit"):
        assert expected in errors, (expected, errors)
    assert "Expected:\n    3\nGot:\n    2" in example_failures(_broken, "_broken")
    assert problems(_undocumented, "reissner.Result")[0].startswith("GL08")


def _undocumented():
    pass
