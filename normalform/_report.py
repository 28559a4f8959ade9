"""Run the analysis of a model and assemble its report document (:func:`build_report`).

The sections come from the modules that compute them (:mod:`normalform.forms`); the text is
rendered by the pure :mod:`normalform.reporting`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from . import config as _config
from .convention import CONVENTION
from .equilibria import DefectiveHopfPoint, hopf_points
from .errors import DegenerateError, NotAHopfPointError, OptionError, OptionTypeError
from .forms import normal_form
from .forms._simplest import snf_report_entries
from .model import System, latex_of
from .reporting import render

__all__ = ["Report", "build_report"]


@dataclass(frozen=True)
class Report:
    """A model's coefficient report; ``document`` is the JSON document."""

    document: Mapping[str, Any]

    def to_json(self, indent: int = 2) -> str:
        return json.dumps(self.document, indent=indent)

    def to_markdown(self) -> str:
        return render(self.document, "md")

    def to_latex(self) -> str:
        return render(self.document, "tex", typeset=latex_of)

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
    ``kind`` and diagnostics), ``hopf_points`` when there are several, and whatever the
    registered sections add (``options`` are passed to them).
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
