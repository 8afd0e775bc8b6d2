"""Scheme parameters are declared once per class (``PARAMETERS``, ``RHO_INF``); make_integrator, the model
file, the command line and the docs table are derived from the declarations, so the expectations here are
derived from them too."""

from __future__ import annotations

import inspect
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest

import reissner.io as rio
from reissner.cli import main as cli
from reissner.cli.spectral import parse_spec
from reissner.integrators import (
    INTEGRATORS,
    Parameter,
    accepted_parameters,
    make_integrator,
    parameter_names,
    parameter_table,
)
from reissner.io import schema as S
from reissner.sweeps import SweepFileError, parse_sweep

DOCS = Path(__file__).resolve().parents[1] / "docs"

MODEL = """
[sections.s]
EA = 1.0e4
GA = 1.0e4
EI = 100.0
rhoA = 1.0
rhoI = 1.0

[[members]]
name = "beam"
start = [0.0, 0.0]
end = [1.0, 0.0]
n_elements = 2
section = "s"

[[supports]]
node = "beam.start"
kind = "clamp"

[analysis]
integrator = "{integrator}"
{params}
dt = 0.01
t_end = 0.02
"""


def model_text(integrator: str, params: str = "") -> str:
    return MODEL.format(integrator=integrator, params=params)


def inside(p: Parameter) -> list[float]:
    """Values the declaration allows: the closed bounds and a value in between."""
    lo, hi = math.isfinite(p.lower), math.isfinite(p.upper)
    if lo and hi:
        values = [0.5 * (p.lower + p.upper)]
    elif lo:
        values = [p.lower + 0.25]
    elif hi:
        values = [p.upper - 0.25]
    else:
        values = [0.3]
    values += [b for b, finite, open_ in ((p.lower, lo, p.lower_open), (p.upper, hi, p.upper_open))
               if finite and not open_]  # fmt: skip
    return values


def outside(p: Parameter) -> list[float]:
    """Values the declaration refuses: an open bound itself, just beyond a closed one, and nan."""
    values = [math.nan]
    for bound, side, open_ in ((p.lower, -1.0, p.lower_open), (p.upper, 1.0, p.upper_open)):
        if math.isfinite(bound):
            values.append(bound if open_ else bound + side * 1e-3)
    return values


DECLARED = [(name, p) for name, cls in INTEGRATORS.items() for p in accepted_parameters(cls)]
ALL_NAMES = {p.name for _, p in DECLARED}


def _id(item) -> str:
    return f"{item[0]}:{item[1].name}"


# ------------------------------------------------------------------------------------ declarations
@pytest.mark.parametrize("name", list(INTEGRATORS))
def test_every_registry_class_declares_its_parameters(name):
    cls = INTEGRATORS[name]
    assert "PARAMETERS" in vars(cls), f"{cls.__name__} must declare PARAMETERS in its own class body"
    params = accepted_parameters(cls)
    assert all(isinstance(p, Parameter) for p in params)
    names = [p.name for p in params]
    assert len(names) == len(set(names))
    for p in params:
        assert p.doc and p.lower <= p.upper
        assert p.default is None or math.isfinite(p.default)
    signature = inspect.signature(cls)
    for p in cls.PARAMETERS:
        assert p.name in signature.parameters, f"{cls.__name__}() has no keyword {p.name}"
        default = signature.parameters[p.name].default
        if default is not None:
            assert default == p.default, f"{cls.__name__}({p.name}=...) default differs from its declaration"
        if p.default is not None:
            assert p.admits(p.default)
    # the instance reports exactly the declared parameters, with the declared defaults
    integ = cls()
    assert integ.parameters == {p.name: p.default for p in cls.PARAMETERS}
    if cls.RHO_INF is not None:
        assert "RHO_INF" in vars(cls) and callable(getattr(cls, "from_rho_inf", None))
        assert cls.RHO_INF.default is None  # an alternative: no default of its own


def test_hht_alpha_has_its_own_name():
    hht = INTEGRATORS["hht"]
    assert [p.name for p in hht.PARAMETERS] == ["hht_alpha"]
    assert "alpha" not in {p.name for p in accepted_parameters(hht)}
    assert make_integrator("hht", hht_alpha=-0.1).parameters == {"hht_alpha": -0.1}  # what results store
    assert set(S.INTEGRATOR_PARAMETERS) == ALL_NAMES


# ---------------------------------------------------------------------------------- make_integrator
@pytest.mark.parametrize("item", DECLARED, ids=_id)
def test_make_integrator_accepts_declared_values(item):
    name, p = item
    cls = INTEGRATORS[name]
    for value in inside(p):
        integ = make_integrator(name, **{p.name: value})
        assert integ.name == name
        if p is cls.RHO_INF:
            assert integ.rho_inf == pytest.approx(value, abs=1e-12)
        else:
            assert integ.parameters[p.name] == value


@pytest.mark.parametrize("item", DECLARED, ids=_id)
def test_make_integrator_refuses_values_out_of_range(item):
    name, p = item
    for value in outside(p):
        with pytest.raises(ValueError) as info:
            make_integrator(name, **{p.name: value})
        text = str(info.value)
        assert text.startswith(f"{p.name} must be ") and p.allowed in text and repr(value) in text, text


@pytest.mark.parametrize("name", list(INTEGRATORS))
def test_make_integrator_refuses_undeclared_parameters(name):
    cls = INTEGRATORS[name]
    accepted = {p.name for p in accepted_parameters(cls)}
    for key in sorted((ALL_NAMES | {"omega"}) - accepted):
        with pytest.raises(ValueError) as info:
            make_integrator(name, **{key: 0.1})
        text = str(info.value)
        assert text.startswith(f"{key} is not a parameter of integrator {name!r}, got 0.1"), text
        for p in accepted_parameters(cls):
            assert f"{p.name} {p.allowed}" in text
        if not accepted:
            assert "takes no parameters" in text


@pytest.mark.parametrize("name", [n for n, c in INTEGRATORS.items() if c.RHO_INF is not None])
def test_rho_inf_replaces_the_other_parameters(name):
    cls = INTEGRATORS[name]
    first = cls.PARAMETERS[0]
    with pytest.raises(ValueError, match=f"give either rho_inf or .* for {name}, not both"):
        make_integrator(name, rho_inf=cls.RHO_INF.upper, **{first.name: inside(first)[0]})
    assert make_integrator(name, rho_inf=cls.RHO_INF.upper).parameters == cls.from_rho_inf(1.0).parameters


def test_hht_alpha_old_spelling_is_refused_with_a_hint():
    with pytest.raises(ValueError, match=r"alpha is not a parameter of integrator 'hht', got -0.1; did you mean "
                                         r"'hht_alpha'\?"):  # fmt: skip
        make_integrator("hht", alpha=-0.1)
    with pytest.raises(ValueError, match="did you mean 'hht_alpha'"):
        parse_spec("hht:alpha=-0.1")
    assert parse_spec("hht:hht-alpha=-0.1").parameters == {"hht_alpha": -0.1}


# ------------------------------------------------------------------------------------- model files
def test_the_schema_has_one_key_per_declared_name():
    fields = set(S.Analysis.model_fields)
    assert ALL_NAMES <= fields
    assert set(S.KIND_KEYS["dynamic"]) & ALL_NAMES == ALL_NAMES
    with pytest.raises(rio.ModelFileError, match=r"analysis.alpha_h is not a known key; did you mean"):
        rio.parse_model(model_text("hht", "alpha_h = -0.1"))


@pytest.mark.parametrize("name", list(INTEGRATORS))
def test_model_file_takes_exactly_the_declared_names(name):
    cls = INTEGRATORS[name]
    accepted = {p.name for p in accepted_parameters(cls)}
    for p in accepted_parameters(cls):
        value = inside(p)[0]
        mf = rio.parse_model(model_text(name, f"{p.name} = {value!r}"), source="m.toml")
        assert mf.analysis.integrator_parameters == {p.name: value}
        assert mf.analysis.make_integrator().name == name
        bad = outside(p)[-1]
        with pytest.raises(rio.ModelFileError) as info:
            rio.parse_model(model_text(name, f"{p.name} = {bad!r}"), source="m.toml")
        assert str(info.value) == f"m.toml: analysis.{p.name} must be {p.allowed}, got {bad!r}"
    for key in sorted(ALL_NAMES - accepted):
        with pytest.raises(rio.ModelFileError) as info:
            rio.parse_model(model_text(name, f"{key} = 0.1"), source="m.toml")
        assert info.value.issues[0][0] == f"analysis.{key}"
        assert f"is not a parameter of integrator {name!r}, got 0.1" in str(info.value)


def test_model_file_alpha_with_hht_names_file_key_value_and_hint():
    with pytest.raises(rio.ModelFileError) as info:
        rio.parse_model(model_text("hht", "alpha = -0.1"), source="pendulum.toml")
    text = str(info.value)
    assert text.startswith("pendulum.toml: analysis.alpha is not a parameter of integrator 'hht', got -0.1")
    assert "did you mean 'hht_alpha'?" in text and "hht_alpha in [-1/3, 0]" in text
    mf = rio.parse_model(model_text("hht", "hht_alpha = -0.1"))
    assert mf.analysis.make_integrator().hht_alpha == -0.1


def test_overrides_of_rho_inf_and_its_alternatives():
    text = model_text("hht", "rho_inf = 0.8")
    assert rio.parse_model(text, overrides={"hht_alpha": -0.2}).analysis.integrator_parameters == {
        "hht_alpha": -0.2
    }
    text = model_text("hht", "hht_alpha = -0.2")
    assert rio.parse_model(text, overrides={"rho_inf": 0.9}).analysis.integrator_parameters == {
        "rho_inf": 0.9
    }
    with pytest.raises(rio.ModelFileError, match=r"given on the command line as --hht-alpha"):
        rio.parse_model(text, overrides={"hht_alpha": 0.5})


def test_sweep_key_path_analysis_alpha_with_hht_is_refused():
    sweep = (
        '[base]\nlibrary = "swinging_pendulum"\narguments = { n_elements = 2 }\n'
        '[base.analysis]\nintegrator = "hht"\ndt = 1e-3\nt_end = 0.002\n'
    )
    with pytest.raises(SweepFileError) as info:
        parse_sweep(sweep + '[grid]\n"analysis.alpha" = [-0.1, -0.2]\n', source="s.toml")
    text = str(info.value)
    assert 'grid."analysis.alpha"' in text and "did you mean 'hht_alpha'" in text and "-0.1" in text, text
    ok = parse_sweep(sweep + '[grid]\n"analysis.hht_alpha" = [-0.1, -0.2]\n', source="s.toml")
    assert [c.parameters for c in ok.cases] == [{"analysis.hht_alpha": -0.1}, {"analysis.hht_alpha": -0.2}]


# --------------------------------------------------------------------------------------- the CLI
def _run_parser():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    return sub.choices["run"]


def test_run_has_one_flag_per_declared_name():
    run = _run_parser()
    floats = {s for a in run._actions if a.type is float for s in a.option_strings}
    flags = {p.flag for _, p in DECLARED}
    assert floats == flags | {"--dt", "--t-end"}
    assert "--hht-alpha" in flags and "--rho-inf" in flags
    for _, p in DECLARED:
        action = next(a for a in run._actions if p.flag in a.option_strings)
        assert action.dest == p.name
        assert p.allowed in action.help
    args = cli.build_parser().parse_args(["run", "m.toml", "--integrator", "hht", "--hht-alpha", "-0.1"])
    assert cli._overrides(args) == {"integrator": "hht", "hht_alpha": -0.1}
    assert set(parameter_names()) == ALL_NAMES


def test_run_hht_alpha_end_to_end(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(model_text("hht", "rho_inf = 0.9"))
    out = tmp_path / "out"
    code = cli.main(["run", str(path), "--hht-alpha", "-0.1", "--out", str(out), "--quiet", "--no-plots"])
    assert code == 0
    ds = rio.open_results(out)
    assert json.loads(ds.attrs["integrator_parameters"]) == {"hht_alpha": -0.1}
    ds.close()


def test_run_alpha_with_hht_is_bad_input(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(model_text("hht"))
    proc = subprocess.run(
        [sys.executable, "-m", "reissner.cli.main", "run", str(path), "--alpha", "-0.1", "--out",
         str(tmp_path / "out"), "--quiet"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    text = " ".join(proc.stderr.split())
    assert proc.returncode == 2, proc.stderr
    assert f"{path.name}: analysis.alpha is not a parameter of integrator 'hht', got -0.1" in text, text
    assert "did you mean 'hht_alpha'?" in text and "(given on the command line as --alpha)" in text


# -------------------------------------------------------------------------------------------- docs
def test_docs_parameters_table_is_the_generated_one():
    text = (DOCS / "schemes.md").read_text(encoding="utf-8")
    match = re.search(r"<!-- parameters table:[^\n]*-->\n(.*?)<!-- end of parameters table -->", text, re.S)
    assert match, "docs/schemes.md has no parameters table between its marker comments"
    assert match[1] == parameter_table(), (
        "docs/schemes.md: the parameters table differs from the declarations; replace it by "
        "reissner.integrators.parameter_table()"
    )


def test_docs_name_every_parameter_and_flag():
    model_format = (DOCS / "model-format.md").read_text(encoding="utf-8")
    cli_doc = (DOCS / "cli.md").read_text(encoding="utf-8")
    for _, p in DECLARED:
        assert f"`{p.name}`" in model_format
        assert f"`{p.flag}`" in cli_doc
