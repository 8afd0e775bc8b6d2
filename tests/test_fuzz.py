"""Fuzzed model files, ``reissner check`` and API calls: every input either runs or is rejected with a clear
error (a ModelFileError naming the file and the key path of each problem; exit 2 in the CLI).

In CI a fixed draw: 300 documents through the parser and the solvers, 100 model files through
``reissner check`` (with the API and TOML-writer fuzz, about 15 s on one core); the ``slow`` variants
(``python -m pytest -m slow``) draw 2 500 and 1 000 fresh ones (about a minute)."""

import io
import json
import re
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import reissner
from reissner.cli.main import main
from reissner.io import ModelFileError
from reissner.io.modelfile import parse_model
from reissner.io.tomlwrite import dumps
from reissner.model.model import Model

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
BASES = [tomllib.loads(p.read_text()) for p in sorted(EXAMPLES.glob("*.toml"))]


def to_toml(doc: dict) -> str:
    return dumps(doc)


# TOML strings cannot hold lone surrogates: generated text without them reaches the validation
text = st.text(alphabet=st.characters(exclude_categories=("Cs",)), max_size=12)
keys = st.text(alphabet=st.characters(exclude_categories=("Cs",)), min_size=1, max_size=8)
REFERENCES = ["beam.start", "beam.end", "beam.node[3]", "beam.element[99]", "all", "energy-decaying"]
scalars = st.one_of(
    st.booleans(),
    st.integers(min_value=-(10**12), max_value=10**12),
    st.sampled_from([0, -1, 1, 10**9, 2**63 - 1]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e300, float("nan"), float("inf")]),
    text,
    st.sampled_from(REFERENCES),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.dictionaries(keys, inner, max_size=3)),
    max_leaves=8,
)


def paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from paths(v, (*prefix, i))


def strings(doc):
    """The strings of a document (member names, references, kinds): plausible values elsewhere in it."""
    if isinstance(doc, str):
        yield doc
    elif isinstance(doc, dict):
        for v in doc.values():
            yield from strings(v)
    elif isinstance(doc, list):
        for v in doc:
            yield from strings(v)


def near(draw, value, doc):
    """A value of the kind a user gets wrong: a number scaled, negated, zeroed, made non-finite or of the
    other numeric type; another string of the document or a reference into it; a list shortened,
    lengthened or one of its items perturbed."""
    if isinstance(value, bool):
        return draw(st.sampled_from([not value, 1, "yes"]))
    if isinstance(value, int | float):
        scale = draw(
            st.sampled_from([0.0, -1.0, 1e-12, 1e-3, 0.5, 2.0, 1e3, 1e12, float("inf"), float("nan")])
        )
        new = value * scale if np.isfinite(scale) or value else scale
        return draw(st.sampled_from([new, int(value) if np.isfinite(value) else 0, float(value) + 0.5]))
    if isinstance(value, str):
        names = sorted(set(strings(doc))) or ["beam"]
        name = draw(st.sampled_from(names))
        suffix = draw(
            st.sampled_from(["", ".start", ".end", ".node[1]", ".node[-1]", ".element[0]", ".node[10**9]"])
        )
        return name.split(".")[0] + suffix if suffix else name
    if isinstance(value, list):
        if value and draw(st.booleans()):
            i = draw(st.integers(0, len(value) - 1))
            return [*value[:i], near(draw, value[i], doc), *value[i + 1 :]]
        return draw(st.sampled_from([value[:-1], [*value, *value[-1:]], []]))
    return draw(values)


@st.composite
def mutated_documents(draw):
    """An example model file with one to four edits: a value near the original (most often), a random value,
    a key deleted or a key (or list item) added."""
    doc = json.loads(json.dumps(draw(st.sampled_from(BASES))))
    for _ in range(draw(st.integers(1, 4))):
        all_paths = [p for p in paths(doc) if p]
        if not all_paths:
            break
        path = draw(st.sampled_from(all_paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        action = draw(st.sampled_from(["near", "near", "near", "replace", "delete", "add"]))
        if action == "near":
            parent[path[-1]] = near(draw, parent[path[-1]], doc)
        elif action == "replace":
            parent[path[-1]] = draw(values)
        elif action == "delete":
            del parent[path[-1]]
        elif isinstance(parent, dict):
            parent[draw(keys)] = draw(values)
        else:
            parent.append(draw(values))
    return doc


def check_document(doc) -> None:
    try:
        text = to_toml(doc)
    except TypeError:
        return
    try:
        mf = parse_model(text, source="fuzz.toml")
    except ModelFileError as exc:
        message = str(exc)
        assert message.startswith("fuzz.toml") and "Traceback" not in message
        for key, problem in exc.issues:  # each problem names its key path (a syntax error its line)
            assert problem and (key or "not valid TOML" in problem), exc.issues
        return
    model, a = mf.model, mf.analysis
    if model.n_elements > 200:
        return
    steps = []  # what the solvers stream (the CLI writes these to results.nc)
    try:
        if a.kind == "static":
            few = reissner.NewtonOptions(max_iterations=5)
            r = reissner.solve_static(model, n_steps=1, newton=few, on_step=steps.append)
            assert len(steps) == len(r.lam)
        elif a.kind == "static-arclength":
            path = {**a.path, "max_steps": 3}
            r = reissner.solve_arclength(
                model,
                newton=reissner.NewtonOptions(max_iterations=8),
                raise_on_failure=False,
                on_step=steps.append,
                **path,
            )
            assert r.status and len(steps) == len(r.lam)
        elif a.kind == "static-displacement":
            few = reissner.NewtonOptions(max_iterations=8)
            r = a.solve_static(model, n_steps=2, max_cutbacks=1, newton=few, on_step=steps.append)
            assert r.status == "completed" and len(steps) == len(r.lam)
        else:
            r = reissner.simulate(
                model,
                a.make_integrator(),
                dt=a.dt,
                t_end=min(a.t_end, 2 * a.dt),
                throw=False,
                newton=reissner.NewtonOptions(max_iterations=8),
            )
            assert r.status in ("completed", "failed")
    except (ValueError, reissner.NewtonFailure) as exc:
        assert str(exc)  # a clear error, not an uncaught one


def check_cli(doc, directory: Path) -> None:
    """``reissner check`` on the document written as a file, in-process: exit 0, or 2 with a message naming
    the file; never an internal error."""
    try:
        text = to_toml(doc)
    except TypeError:
        return
    path = directory / "fuzz.toml"
    path.write_text(text, encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = main(["check", str(path)])
    message = err.getvalue()
    assert code in (0, 2) and "internal error" not in message, message
    if code == 2:
        assert "fuzz.toml" in message, message
    else:
        assert "is a valid model file" in out.getvalue()


def fuzz(n: int, derandomize: bool = True):
    """CI runs a fixed set of examples (derandomized: the same ones every time, so a red CI is
    reproducible); the slow study draws fresh ones."""
    return settings(
        max_examples=n,
        deadline=None,
        suppress_health_check=[HealthCheck.too_slow],
        database=None,
        derandomize=derandomize,
    )


@fuzz(300)
@given(mutated_documents())
def test_fuzzed_model_files(doc):
    check_document(doc)


@pytest.mark.slow
@fuzz(2500, derandomize=False)
@given(mutated_documents())
def test_fuzzed_model_files_long(doc):
    check_document(doc)


@pytest.fixture(scope="module")
def cli_dir(tmp_path_factory) -> Path:
    """One directory for the file that every example rewrites."""
    return tmp_path_factory.mktemp("fuzz")


@fuzz(100)
@given(doc=mutated_documents())
def test_fuzzed_check_command(cli_dir, doc):
    check_cli(doc, cli_dir)


@pytest.mark.slow
@fuzz(1000, derandomize=False)
@given(doc=mutated_documents())
def test_fuzzed_check_command_long(cli_dir, doc):
    check_cli(doc, cli_dir)


@settings(max_examples=200, deadline=None, database=None, derandomize=True)
@given(
    EA=st.floats(allow_nan=True, allow_infinity=True),
    # element counts near the limits; models of 10^5..10^6 elements would take seconds each to build
    n=st.one_of(st.integers(-5, 60), st.sampled_from([10**4, Model.MAX_ELEMENTS + 1, 3 * 10**6])),
    dt=st.floats(allow_nan=True, allow_infinity=True),
    x=st.floats(allow_nan=True, allow_infinity=True),
)
def test_fuzzed_python_api(EA, n, dt, x):
    """Wrong numbers anywhere in the API: a ValueError that names the argument, or a run."""
    try:
        sec = reissner.Section(EA=EA, GA=1.0, EI=1.0, rhoA=1.0, rhoI=1.0)
        m = reissner.Model("fuzz")
        beam = m.add_member((0.0, 0.0), (x, 1.0), n, sec)
        m.add_nodal_load(beam.end, fx=1.0)
        if m.n_elements > 50:
            return
        reissner.simulate(
            m, "energy-conserving", dt=dt, t_end=3 * abs(dt) if np.isfinite(dt) else 1.0, throw=False
        )
    except ValueError as exc:
        assert re.search(r"EA|n_elements|dt|t_end|start|end|points|zero length|MAX_ELEMENTS", str(exc)), str(
            exc
        )


@settings(max_examples=100, deadline=None, database=None, derandomize=True)
@given(
    k=st.floats(allow_nan=True, allow_infinity=True),
    dof=st.sampled_from(["x", "y", "theta", "z", ""]),
    node=st.integers(-2, 6),
    other=st.one_of(st.none(), st.integers(-2, 6)),
    hinge=st.booleans(),
)
def test_fuzzed_springs(k, dof, node, other, hinge):
    """Springs with any stiffness, dof and nodes: a ValueError that names what is wrong, or a run whose
    energy balance closes."""
    sec = reissner.Section(EA=1e4, GA=1e4, EI=10.0, rhoA=1.0, rhoI=0.1)
    m = reissner.Model("fuzz springs")
    a = m.add_member((0.0, 0.0), (1.0, 0.0), 2, sec)
    start = m.add_hinge(a.end) if hinge else a.end
    m.add_member((1.0, 0.0), (2.0, 0.5), 2, sec, start_node=start)
    m.set_initial_velocity(a.start, vy=1.0)
    try:
        m.add_spring(node, dof, k, other=other)
    except ValueError as exc:
        assert re.search(r"node|other|dof|stiffness|two different nodes|share x and y", str(exc)), str(exc)
        return
    r = reissner.simulate(m, "energy-conserving", dt=0.01, t_end=0.05, throw=False)
    assert r.status == "completed", r.message
    if k <= 1e6:  # a spring 1e8× stiffer than the beam (EA/L_e = 2e4) costs digits, as rigid links do
        assert np.abs(r.energy_balance_residual).max() <= 1e-8 * r.energy_scale


@settings(max_examples=300, deadline=None, database=None, derandomize=True)
@given(doc=st.dictionaries(keys, values, max_size=4))
@example(doc={"name": "arm \U0001f600", "k\U0010ffff": ['\x00\x7f"\\\t\n', {"é": float("nan")}]})
def test_toml_writer_round_trips(doc):
    """dumps writes what tomllib reads back as the same data: any key or string (characters beyond U+FFFF
    and control characters included), nested tables and arrays; NaN compared as NaN."""
    assert json.dumps(tomllib.loads(to_toml(doc)), sort_keys=True) == json.dumps(doc, sort_keys=True)
