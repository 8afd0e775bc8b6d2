"""reissner: nonlinear dynamics of planar geometrically exact (Reissner) beams and flexible mechanisms.

The public names below are imported when first used (``reissner.simulate``, ``from reissner import
Model``), so that ``import reissner.io`` or a command that needs neither numba nor scipy (``reissner
check``) does not load the whole package.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

#: Each public name and the module it comes from.
_PUBLIC = {
    "Result": "reissner.analysis",
    "SimulationError": "reissner.analysis",
    "StaticResult": "reissner.analysis",
    "StepControl": "reissner.analysis",
    "modal_analysis": "reissner.analysis",
    "simulate": "reissner.analysis",
    "solve_arclength": "reissner.analysis",
    "solve_displacement_control": "reissner.analysis",
    "solve_static": "reissner.analysis",
    "HHT": "reissner.integrators",
    "INTEGRATORS": "reissner.integrators",
    "EnergyConserving": "reissner.integrators",
    "EnergyDecaying": "reissner.integrators",
    "EnergyDecaying2": "reissner.integrators",
    "EnergyMomentum": "reissner.integrators",
    "GamsViscous": "reissner.integrators",
    "GeneralizedAlpha": "reissner.integrators",
    "Integrator": "reissner.integrators",
    "Midpoint": "reissner.integrators",
    "Newmark": "reissner.integrators",
    "Trapezoidal": "reissner.integrators",
    "make_integrator": "reissner.integrators",
    "ModelFileError": "reissner.io",
    "load_model": "reissner.io",
    "Constant": "reissner.model",
    "Hat": "reissner.model",
    "Model": "reissner.model",
    "PiecewiseLinear": "reissner.model",
    "Ramp": "reissner.model",
    "RectangularPulse": "reissner.model",
    "Section": "reissner.model",
    "Sine": "reissner.model",
    "SpinUp": "reissner.model",
    "NewtonFailure": "reissner.solvers",
    "NewtonOptions": "reissner.solvers",
}

__all__ = [*_PUBLIC, "__version__"]

if TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs: the same names, eagerly
    from reissner.analysis import Result as Result
    from reissner.analysis import SimulationError as SimulationError
    from reissner.analysis import StaticResult as StaticResult
    from reissner.analysis import StepControl as StepControl
    from reissner.analysis import modal_analysis as modal_analysis
    from reissner.analysis import simulate as simulate
    from reissner.analysis import solve_arclength as solve_arclength
    from reissner.analysis import solve_displacement_control as solve_displacement_control
    from reissner.analysis import solve_static as solve_static
    from reissner.integrators import HHT as HHT
    from reissner.integrators import INTEGRATORS as INTEGRATORS
    from reissner.integrators import EnergyConserving as EnergyConserving
    from reissner.integrators import EnergyDecaying as EnergyDecaying
    from reissner.integrators import EnergyDecaying2 as EnergyDecaying2
    from reissner.integrators import EnergyMomentum as EnergyMomentum
    from reissner.integrators import GamsViscous as GamsViscous
    from reissner.integrators import GeneralizedAlpha as GeneralizedAlpha
    from reissner.integrators import Integrator as Integrator
    from reissner.integrators import Midpoint as Midpoint
    from reissner.integrators import Newmark as Newmark
    from reissner.integrators import Trapezoidal as Trapezoidal
    from reissner.integrators import make_integrator as make_integrator
    from reissner.io import ModelFileError as ModelFileError
    from reissner.io import load_model as load_model
    from reissner.model import Constant as Constant
    from reissner.model import Hat as Hat
    from reissner.model import Model as Model
    from reissner.model import PiecewiseLinear as PiecewiseLinear
    from reissner.model import Ramp as Ramp
    from reissner.model import RectangularPulse as RectangularPulse
    from reissner.model import Section as Section
    from reissner.model import Sine as Sine
    from reissner.model import SpinUp as SpinUp
    from reissner.solvers import NewtonFailure as NewtonFailure
    from reissner.solvers import NewtonOptions as NewtonOptions


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version  # ≈ 20 ms: only when asked

    try:
        return version("reissner")
    except PackageNotFoundError:  # running from a source tree without installation
        return "0+unknown"


#: The subpackages, importable as attributes (``reissner.analysis.result``) as before the names were lazy.
_SUBPACKAGES = (
    "analysis",
    "assembly",
    "cli",
    "elements",
    "integrators",
    "io",
    "model",
    "plotting",
    "solvers",
    "sweeps",
)


def __getattr__(name: str):
    if name == "__version__":  # read from the installed metadata when first asked (≈ 50 ms)
        value = globals()["__version__"] = _version()
        return value
    if name in _SUBPACKAGES:
        return importlib.import_module(f"reissner.{name}")
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'reissner' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later reads skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
