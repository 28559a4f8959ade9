"""Model structure as a choice: candidate nonlinear terms, and their comparison on LCO data.

A *structure* is the list of nonlinear coefficients that are fitted; every other parameter of
the model's nonlinear part ``N(q, q')`` (a parameter that appears in ``N`` and nowhere in
``M, D, K``) is held at zero, so ``["k_a3", "k_a5"]`` means ``N_alpha = k_a3 alpha^3 + k_a5 alpha^5``.

Candidate terms are named ``k_<q><n>`` (stiffness ``k q^n`` in the equation of coordinate
``q``) or ``c_<q><n>`` (damping ``c q'^n``), with ``<q>`` a coordinate's name or its first letter
(for the rig: ``a`` = ``alpha``, ``h``).  The rig's catalogue (:data:`CATALOGUE`) holds the
quadratic and cubic pitch stiffness of the paper (``k_a2``, ``k_a3``), a quintic pitch stiffness
``k_a5``, a cubic heave stiffness ``k_h3`` and a cubic pitch-rate damping ``c_a3`` (structural
or aerodynamic: the data cannot tell which).  A candidate that is not yet a parameter of the
model is *added by the identification* to the model's ``N`` with default 0
(:func:`augment_model`), so the model file stays the physical model and no existing number
changes; the identified model file (:func:`normalform.identify.write_identified_model`) then
carries the term with its fitted value.  Signs: ``N`` is on the left of
``M q'' + D q' + K q + N = 0``, so a positive stiffness term hardens and a positive damping term
dissipates.

:func:`compare_structures` fits each structure by continuation
(:func:`normalform.identify.fit_lco_branch`) and ranks them by the leave-one-out prediction
error over the LCO records and an information criterion (AICc; BIC alongside).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

import sympy as sp

from ..errors import ModelError, ParameterError
from ..model._system import System

__all__ = ["Term", "CATALOGUE", "parse_term", "nonlinear_parameters", "augment_model", "DEFAULT_STRUCTURES"]

#: The rig's candidate nonlinear terms (name -> description); others follow the naming rule.
CATALOGUE = {
    "k_a2": "quadratic pitch stiffness k_a2 alpha^2 (paper (5.2))",
    "k_a3": "cubic pitch stiffness k_a3 alpha^3 (paper (5.2))",
    "k_a5": "quintic pitch stiffness k_a5 alpha^5",
    "k_h3": "cubic heave stiffness k_h3 h^3",
    "c_a3": "cubic pitch-rate damping c_a3 alpha_dot^3 (structural or aerodynamic)",
}

#: Structures compared by default (the paper's first).
DEFAULT_STRUCTURES = (("k_a2", "k_a3"), ("k_a3", "k_a5"), ("k_a2", "k_a3", "k_a5"), ("k_a2", "k_a3", "c_a3"),
                      ("k_a2", "k_a3", "k_h3"))

_NAME = re.compile(r"^(k|c)_([A-Za-z][A-Za-z0-9]*?)(\d+)$")


@dataclass(frozen=True)
class Term:
    """One candidate nonlinear term ``name * variable**power`` in the equation of ``coordinate``.

    A term of the nonlinear part ``N(q, q')`` of ``M q'' + D q' + K q + N = 0`` (paper 001,
    (5.1)-(5.2): the rig's ``k_a2 alpha^2 + k_a3 alpha^3``).  Built by :func:`parse_term`.

    Parameters
    ----------
    name : str
        Parameter name (``"k_a5"``).
    coordinate : str
        The mechanical coordinate whose equation holds the term (``"alpha"``).
    variable : str
        The state in the monomial (the coordinate, or its velocity for damping).
    power : int
        The power (>= 2).
    kind : str
        ``"stiffness"`` or ``"damping"``.

    Examples
    --------
    >>> from normalform.identify._structure import Term
    >>> Term("k_a5", "alpha", "alpha", 5, "stiffness").description
    'quintic pitch stiffness k_a5 alpha^5'
    """

    name: str
    coordinate: str
    variable: str
    power: int
    kind: str

    @property
    def description(self) -> str:
        """The term in words (from :data:`CATALOGUE`, or built from the naming rule).

        Returns
        -------
        str
            The description.
        """
        return CATALOGUE.get(self.name, f"{self.kind} {self.name} {self.variable}^{self.power}")

    def expr(self, model) -> sp.Expr:
        """The monomial ``name * variable**power`` as a sympy expression.

        Parameters
        ----------
        model : System
            The model whose state symbol is used.

        Returns
        -------
        sympy.Expr
            The term.
        """
        return sp.Symbol(self.name, real=True) * model.state(self.variable) ** self.power


def parse_term(model, name: str) -> Term:
    """The :class:`Term` a candidate name stands for in ``model`` (a mechanical model).

    Names are ``k_<q><n>`` (stiffness ``k q^n`` in the equation of coordinate ``q``) or
    ``c_<q><n>`` (damping ``c q'^n``), with ``<q>`` a coordinate's name or its first letter.

    Parameters
    ----------
    model : System
        A model built by :meth:`~normalform.System.from_mechanical`.
    name : str
        The candidate name (``"k_a5"``, ``"c_a3"``, ``"k_h3"``).

    Returns
    -------
    Term
        The term.

    Raises
    ------
    ParameterError
        The name does not follow ``k_<q><n>`` / ``c_<q><n>``, names no coordinate, or has a
        power below 2.
    ModelError
        The model has no mechanical form (its ``N`` is not known).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify._structure import parse_term
    >>> parse_term(rig, "c_a3")
    Term(name='c_a3', coordinate='alpha', variable='alpha_dot', power=3, kind='damping')
    >>> parse_term(rig, "k_a5").expr(rig)
    alpha**5*k_a5
    """
    m = _NAME.match(name)
    if not m:
        raise ParameterError(f"{name!r} is neither a parameter of {model.name!r} nor a candidate term name "
                             f"(k_<coordinate><power> for stiffness, c_<coordinate><power> for damping, e.g. "
                             f"{', '.join(CATALOGUE)}).")
    if model.mechanical is None:
        raise ModelError(f"{name!r} is not a parameter of {model.name!r}, and candidate terms can only be added to "
                         f"a mechanical model (System.from_mechanical / a [mechanical] TOML table): define it in the model.")
    kind = "stiffness" if m.group(1) == "k" else "damping"
    alias, power = m.group(2), int(m.group(3))
    coords = [c.name for c in model.mechanical.coordinates]
    vels = [v.name for v in model.mechanical.velocities]
    match = [c for c in coords if c == alias] or [c for c in coords if c.startswith(alias)]
    if len(match) != 1:
        raise ParameterError(f"{name!r}: {alias!r} names {'no' if not match else 'more than one'} coordinate of "
                             f"{model.name!r} ({coords}).")
    if power < 2:
        raise ParameterError(f"{name!r}: a nonlinear term needs a power >= 2 (linear terms belong to K and D).")
    c = match[0]
    var = c if kind == "stiffness" else vels[coords.index(c)]
    return Term(name=name, coordinate=c, variable=var, power=power, kind=kind)


def nonlinear_parameters(model) -> tuple[str, ...]:
    """The parameters of a mechanical model that appear in ``N`` and not in ``M, D, K`` (its nonlinear coefficients).

    Parameters
    ----------
    model : System
        The model.

    Returns
    -------
    tuple of str
        The nonlinear coefficients (empty for a model without mechanical form).

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify._structure import nonlinear_parameters
    >>> nonlinear_parameters(rig)
    ('k_a2', 'k_a3')
    """
    mech = model.mechanical
    if mech is None:
        return ()
    lin = set().union(*(sp.ImmutableMatrix(X).free_symbols for X in (mech.M, mech.D, mech.K)))
    nl = sp.ImmutableMatrix(mech.N).free_symbols
    pars = set(model.parameters)
    return tuple(p.name for p in model.parameters if p in nl and p not in lin and p in pars)


def augment_model(model, structure: Sequence[str], *, zero_others: bool = True):
    """The model with every term of ``structure`` present (new ones added to ``N`` with default 0).

    With ``zero_others`` the nonlinear coefficients not in ``structure`` are set to 0 (the
    structure is the model's nonlinearity).

    Parameters
    ----------
    model : System
        A mechanical model.
    structure : sequence of str
        Nonlinear coefficients: parameters of the model or candidate names (:func:`parse_term`).
    zero_others : bool, default True
        Set the other nonlinear coefficients to 0.

    Returns
    -------
    system : System
        The augmented model.
    added : tuple of str
        Terms added to ``N``.
    zeroed : tuple of str
        Coefficients set to 0.

    Raises
    ------
    ParameterError
        An empty or repeating structure, or a name :func:`parse_term` refuses.
    ModelError
        A new term for a model without mechanical form.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> from normalform.identify._structure import augment_model  # internal: fit_lco_branch calls it
    >>> sys5, added, zeroed = augment_model(rig, ["k_a3", "k_a5"])
    >>> added, zeroed, float(sys5.defaults["k_a5"]), float(sys5.defaults["k_a2"])
    (('k_a5',), ('k_a2',), 0.0, 0.0)
    """
    structure = tuple(structure)
    if not structure:
        raise ParameterError("a structure needs at least one nonlinear parameter.")
    if len(set(structure)) != len(structure):
        raise ParameterError(f"structure {list(structure)} repeats a name.")
    new = [parse_term(model, s) for s in structure if s not in model.parameter_names]
    sysm = model
    if new:
        mech = model.mechanical
        coords = [c.name for c in mech.coordinates]
        N = list(mech.N)
        for t in new:
            i = coords.index(t.coordinate)
            N[i] = N[i] + t.expr(model)

        desc = model.description + ("; " if model.description else "") + "identification terms: " + \
            ", ".join(f"{t.name} {t.variable}^{t.power}" for t in new)
        sysm = System.from_mechanical(
            coords, mech.M, mech.D, mech.K, N, mech.F, {**dict(model.defaults), **{t.name: 0 for t in new}},
            ordering=mech.ordering, velocity_names=[v.name for v in mech.velocities], name=model.name,
            hopf=model.hopf, description=desc)
    zeroed = ()
    if zero_others:
        others = [p for p in nonlinear_parameters(sysm) if p not in structure and float(sysm.defaults[p]) != 0.0]
        if others:
            sysm = sysm.with_defaults(**{p: 0 for p in others})
        zeroed = tuple(others)
    for s in structure:
        if s not in nonlinear_parameters(sysm) and sysm.mechanical is not None:
            raise ParameterError(f"{s!r} is a parameter of the linear part of {model.name!r} (it appears in M, D or K), "
                                 f"not a nonlinear coefficient; the structure lists nonlinear terms only.")
    return sysm, tuple(t.name for t in new), zeroed


# ---------------------------------------------------------------------- comparison


