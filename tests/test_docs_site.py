"""The documentation site (docs/conf.py) builds with every warning an error, gallery included.

The build runs on a copy of docs/ and examples/ in a temporary folder, so that what Sphinx generates
(docs/generated, docs/gallery) never lands in the checkout. It needs the ``docs`` extra (part of ``test``);
without Sphinx the test is skipped. A full build, gallery run included, takes about 20 s.
"""

from __future__ import annotations

import importlib.util
import inspect
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NEEDS = ("sphinx", "myst_parser", "numpydoc", "pydata_sphinx_theme", "sphinx_gallery")
MISSING = [name for name in NEEDS if importlib.util.find_spec(name) is None]
GENERATED = ("_build", "generated", "gallery", "sg_execution_times.rst")


@pytest.mark.skipif(bool(MISSING), reason=f"the docs extra is not installed (no {', '.join(MISSING)})")
def test_the_site_builds_without_warnings(tmp_path):
    shutil.copytree(ROOT / "docs", tmp_path / "docs", ignore=shutil.ignore_patterns(*GENERATED))
    shutil.copytree(ROOT / "examples", tmp_path / "examples", ignore=shutil.ignore_patterns("__pycache__"))
    env = dict(os.environ, MPLBACKEND="Agg")
    # The copy has no src/: document the reissner this test imports (the checkout's or the installed one).
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(__import__("reissner").__file__).parents[1]), env.get("PYTHONPATH", "")]
    )
    out = tmp_path / "html"
    done = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", "docs", str(out)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, f"sphinx-build failed:\n{done.stderr[-6000:]}"
    for page in ("index", "theory", "model-format", "api", "gallery/index", "gallery/plot_flying_beam"):
        assert (out / f"{page}.html").is_file(), page
    for name in ("reissner.simulate", "reissner.EnergyDecaying", "reissner.Model", "reissner.io.parse_model"):
        assert (out / "generated" / f"{name}.html").is_file(), name
    # the simulate page lists every parameter of the signature, with its type (numpydoc's rendering)
    page = (out / "generated" / "reissner.simulate.html").read_text(encoding="utf-8")
    for name in inspect.signature(__import__("reissner").simulate).parameters:
        assert f'<strong>{name}</strong><span class="classifier">' in page, name
    # the gallery ran: its figures are there
    assert list((out / "_images").glob("sphx_glr_plot_flying_beam_*.png"))
    # every figure of the pages is in the site
    for figure in (ROOT / "docs" / "figures").glob("*.png"):
        assert (out / "_images" / figure.name).is_file(), figure.name
