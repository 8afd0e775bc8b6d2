"""Time integrators over the shared assembly, and the name → class registry."""

from __future__ import annotations

import difflib

from reissner.integrators.base import Integrator as Integrator
from reissner.integrators.base import Parameter as Parameter
from reissner.integrators.base import State as State
from reissner.integrators.base import StepInfo as StepInfo
from reissner.integrators.base import TwoPointScheme as TwoPointScheme
from reissner.integrators.base import check_parameter as check_parameter
from reissner.integrators.energy_decaying2 import EnergyDecaying2 as EnergyDecaying2
from reissner.integrators.energy_momentum import EnergyMomentum as EnergyMomentum
from reissner.integrators.gams import GamsViscous as GamsViscous
from reissner.integrators.midpoint import EnergyConserving as EnergyConserving
from reissner.integrators.midpoint import EnergyDecaying as EnergyDecaying
from reissner.integrators.midpoint import Midpoint as Midpoint
from reissner.integrators.midpoint import Trapezoidal as Trapezoidal
from reissner.integrators.newmark import HHT as HHT
from reissner.integrators.newmark import GeneralizedAlpha as GeneralizedAlpha
from reissner.integrators.newmark import Newmark as Newmark
from reissner.integrators.newmark import NewmarkFamily as NewmarkFamily

#: CLI and model-file names of the integrators.
INTEGRATORS: dict[str, type[Integrator]] = {
    cls.name: cls
    for cls in (
        EnergyConserving,
        EnergyDecaying,
        Midpoint,
        Trapezoidal,
        Newmark,
        HHT,
        GeneralizedAlpha,
        GamsViscous,
        EnergyMomentum,
        EnergyDecaying2,
    )
}


def accepted_parameters(cls: type[Integrator]) -> tuple[Parameter, ...]:
    """The parameters a scheme class takes by name: its ``PARAMETERS`` and then its ``RHO_INF``, if any."""
    return tuple(cls.PARAMETERS) + ((cls.RHO_INF,) if cls.RHO_INF is not None else ())


def parameter_names() -> tuple[str, ...]:
    """Every parameter name of the registry's schemes, once: the integrator keys of a model file's
    ``[analysis]`` and the scheme flags of ``reissner run`` (``--rho-inf`` for ``rho_inf``)."""
    primary = [p.name for cls in INTEGRATORS.values() for p in cls.PARAMETERS]
    alternative = [cls.RHO_INF.name for cls in INTEGRATORS.values() if cls.RHO_INF is not None]
    return tuple(dict.fromkeys(primary + alternative))


def _takes(cls: type[Integrator]) -> str:
    """``hht_alpha in [-1/3, 0], or rho_inf in [0.5, 1]``: what ``cls`` takes, for messages."""
    if not accepted_parameters(cls):
        return "no parameters"
    text = " and ".join(f"{p.name} {p.allowed}" for p in cls.PARAMETERS)
    if cls.RHO_INF is not None:
        text += f", or {cls.RHO_INF.name} {cls.RHO_INF.allowed}"
    return text


def make_integrator(name: str, **params) -> Integrator:
    """Build an integrator by its registry name from the parameters its class declares.

    The parameters are those of the class's ``PARAMETERS``, or ``RHO_INF`` instead of them through
    ``from_rho_inf`` (the table in ``docs/schemes.md``). Unused parameters (None) are ignored.

    Parameters
    ----------
    name : str
        A registry name (:data:`reissner.INTEGRATORS`): "energy-conserving", "energy-decaying",
        "energy-decaying-2", "energy-momentum", "midpoint", "trapezoidal", "newmark", "hht",
        "generalized-alpha" or "gams-viscous".
    **params : float or None
        The scheme's parameters by name (dimensionless), e.g. ``alpha=0.1, beta=0.1`` or
        ``rho_inf=0.8``; None values are ignored.

    Returns
    -------
    Integrator
        The scheme.

    Raises
    ------
    ValueError
        If ``name`` is not a registry name (with the closest name as a hint), a parameter is not one of
        the scheme's, a value is out of its range, or ``rho_inf`` is given together with the others; the
        message names the parameter, the value and what is allowed.

    Examples
    --------
    >>> import reissner
    >>> reissner.make_integrator("energy-decaying", rho_inf=0.5)
    EnergyDecaying(alpha=0.16666666666666666, beta=0.16666666666666666)
    >>> reissner.make_integrator("hht", hht_alpha=-0.1).parameters
    {'hht_alpha': -0.1}
    >>> try:
    ...     reissner.make_integrator("newmark", betta=0.3)
    ... except ValueError as error:
    ...     print(str(error).split("?")[0] + "?")
    betta is not a parameter of integrator 'newmark', got 0.3; did you mean 'beta'?
    """
    if name not in INTEGRATORS:
        close = difflib.get_close_matches(str(name), INTEGRATORS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"unknown integrator {name!r}{hint}; choose from {sorted(INTEGRATORS)}")
    params = {k: v for k, v in params.items() if v is not None}
    cls = INTEGRATORS[name]
    declared = {p.name: p for p in accepted_parameters(cls)}
    for key, value in params.items():
        if key not in declared:
            close = difflib.get_close_matches(str(key), declared, n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(
                f"{key} is not a parameter of integrator {name!r}, got {value!r}{hint} "
                f"({name} takes {_takes(cls)})"
            )
        check_parameter(declared[key], value)
    alternative = cls.RHO_INF
    if alternative is not None and alternative.name in params:
        others = [p.name for p in cls.PARAMETERS if p.name in params]
        if others:
            raise ValueError(
                f"give either {alternative.name} or {' and '.join(p.name for p in cls.PARAMETERS)} for "
                f"{name}, not both (got {', '.join(others)} and {alternative.name})"
            )
        return cls.from_rho_inf(params[alternative.name])
    return cls(**params)


def parameter_table() -> str:
    """The Markdown table of every registry scheme's parameters (in ``docs/schemes.md``)."""
    rows = [
        "| scheme | parameter | default | allowed | unit | meaning |",
        "|---|---|---|---|---|---|",
    ]
    for scheme, cls in INTEGRATORS.items():
        if not accepted_parameters(cls):
            rows.append(f"| `{scheme}` | — | | | | no parameters |")
        for k, p in enumerate(accepted_parameters(cls)):
            default = "—" if p.default is None else f"{p.default:g}"
            doc = p.doc
            if p is cls.RHO_INF:
                doc += f" (instead of {', '.join(f'`{q.name}`' for q in cls.PARAMETERS)})"
            label = f"`{scheme}`" if k == 0 else ""
            rows.append(f"| {label} | `{p.name}` | {default} | {p.allowed} | {p.unit or '—'} | {doc} |")
    return "\n".join(rows) + "\n"
