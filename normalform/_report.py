"""Run the analysis of a model and assemble its report document (:func:`build_report`).

The sections come from the modules that compute them (:mod:`normalform.forms`); the text is
rendered by the pure :mod:`normalform.reporting`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ._frozen import FrozenResult, thaw
from . import config as _config
from .convention import CONVENTION
from .equilibria import DefectiveHopfPoint, hopf_points
from .errors import DegenerateError, NotAHopfPointError, OptionError, OptionTypeError
from .forms import normal_form
from .forms._simplest import snf_report_entries
from .model import System, latex_of
from .reporting import render

__all__ = ["Report", "build_report"]


@dataclass(repr=False, frozen=True)
class Report(FrozenResult):
    """A model's coefficient report; ``document`` is the JSON document.

    Attributes
    ----------
    document : mapping
        The report document (see :func:`build_report` for its keys).

    See Also
    --------
    build_report : assembles it.

    Examples
    --------
    >>> import normalform as nf
    >>> planar = nf.System.from_equations(
    ...     ["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
    ...     name="planar", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> report = nf.build_report(planar)
    >>> report.document["lyapunov"]["l1"]["value"], report.document["criticality"]
    (1.0, 'subcritical')
    >>> print(report.to_markdown().splitlines()[0])
    # normalform report: planar
    """

    document: Mapping[str, Any]

    def to_json(self, indent: int = 2) -> str:
        """The document as JSON text.

        Parameters
        ----------
        indent : int, default 2
            JSON indentation.

        Returns
        -------
        str
            The JSON text.
        """
        return json.dumps(self.to_dict(), indent=indent)

    def to_markdown(self) -> str:
        """The report as Markdown text."""
        return render(self.to_dict(), "md")

    def to_latex(self) -> str:
        """The report as a LaTeX document."""
        return render(self.to_dict(), "tex", typeset=latex_of)

    def to_dict(self) -> dict:
        """The JSON document (stable keys) as plain, writeable containers.

        Returns
        -------
        dict
            A deep copy of :attr:`document` with dicts in place of its read-only mappings.
        """
        return thaw(self.document)

    def _summary(self) -> dict:
        d = self.document
        h = d.get("hopf") or {}
        out = {"model": (d.get("model") or {}).get("name") if isinstance(d.get("model"), Mapping) else d.get("model")}
        if h:
            out.update({h.get("parameter", "value"): h.get("value"), "omega": h.get("omega")})
        ly = d.get("lyapunov")
        if isinstance(ly, Mapping):
            out.update({k: v.get("value") if isinstance(v, Mapping) else v for k, v in ly.items()})
        crit = d.get("criticality")
        if isinstance(crit, Mapping) and isinstance(crit.get("verdict", crit.get("criticality")), str):
            out["_criticality"] = crit.get("verdict", crit.get("criticality"))
        elif isinstance(crit, str):
            out["_criticality"] = crit
        return out

    def _repr_latex_(self) -> str:
        return self.to_latex()

    def _repr_markdown_(self) -> str:
        return self.to_markdown()

    def __str__(self) -> str:
        return self.to_markdown()


def build_report(
    system: System,
    *,
    parameter: str | None = None,
    bracket: Sequence[float] | None = None,
    parameter_values: Mapping[str, Any] | None = None,
    samples: int | None = None,
    **options: Any,
) -> Report:
    """Locate the model's Hopf point(s) and assemble the report document.

    Keys: ``model``, ``convention``, ``parameters`` (values used), ``hopf`` (the first Hopf
    point: ``parameter, value, omega, equilibrium, eigenvalues, transversality``, plus
    ``kind`` and diagnostics), ``hopf_points`` when there are several, and the entries of
    :meth:`NormalForm.to_dict` (``lyapunov``, ``criticality``, ``normal_form``, ``lco``,
    ``checks``, ...), or of the simplest normal form with ``normal_form="simplest"``.

    Parameters
    ----------
    system : System
        The model.
    parameter : str, optional
        The bifurcation parameter; default the model's ``hopf.parameter``.
    bracket : (float, float), optional
        Where to look for Hopf points; default the model's ``hopf.bracket``.
    parameter_values : mapping, optional
        Parameter values overriding the model's defaults.
    samples : int, default 201
        As :func:`hopf_points`.
    **options
        ``order`` (default 3; 0 for the Hopf point only), ``symbolic`` (parameters kept as
        symbols) and ``normal_form`` (``"classical"``, the default, or ``"simplest"``).

    Returns
    -------
    Report
        The document, with its renderers.

    Raises
    ------
    OptionError
        ``normal_form`` is neither ``"classical"`` nor ``"simplest"``.
    OptionTypeError
        An unknown option.
    HopfNotFoundError, ParameterError, ModelError
        As :func:`hopf_points`.

    Examples
    --------
    >>> import normalform as nf
    >>> planar = nf.System.from_equations(
    ...     ["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
    ...     name="planar", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> report = nf.build_report(planar)
    >>> doc = report.to_dict()  # plain dicts (report.document is read-only)
    >>> round(doc["hopf"]["value"], 9) + 0.0, round(doc["hopf"]["omega"], 9), doc["lyapunov"]["l1"]
    (0.0, 1.0, {'expr': '1', 'value': 1.0})
    """
    if parameter_values:
        system = system.with_defaults(**parameter_values)
    points = hopf_points(system, parameter, bracket, samples=_config.resolve(samples, "hopf.samples"))
    doc: dict[str, Any] = {
        "model": system.name,
        "description": system.description,
        "convention": CONVENTION,
        "states": list(system.state_names),
        "parameters": {k: (None if v is None else float(v)) for k, v in system.defaults.items()},
        "hopf": points[0].to_dict(),
    }
    if len(points) > 1:
        doc["hopf_points"] = [p.to_dict() for p in points]
    order = options.pop("order", 3)
    symbolic = options.pop("symbolic", None)
    kind = options.pop("normal_form", "classical")
    if kind not in ("classical", "simplest"):
        raise OptionError(f"normal_form must be 'classical' or 'simplest', got {kind!r}.")
    if order:
        doc.update(_normal_form_entries(system, points[0], int(order), symbolic))
        if kind == "simplest" and "status" not in doc["normal_form"]:
            classical = doc["normal_form"]
            try:
                doc.update(snf_report_entries(system, points[0], int(order), symbolic))
                doc["classical_normal_form"] = classical
            except DegenerateError as exc:  # l1 vanishes: no SNF; the classical verdict stands
                doc["simplest_normal_form"] = {"status": f"not computed: {exc}"}
    if options:
        raise OptionTypeError(f"unknown report option(s) {sorted(options)}.")
    return Report(doc)


def _normal_form_entries(system, point, order, symbolic) -> dict:
    """The normal-form part of the report; a status instead where the theory does not apply."""
    if isinstance(point, DefectiveHopfPoint):
        return {"normal_form": {"status": "not applicable: non-semi-simple (defective) imaginary pair; "
                                          "the simple-Hopf normal form does not exist here"}}
    try:
        nf = normal_form(system, order, symbolic=symbolic, hopf=point)
    except NotAHopfPointError as exc:  # resonance and the like: report the cause
        return {"normal_form": {"status": f"not computed: {exc}"}}
    return nf.to_dict()
