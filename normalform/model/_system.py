"""Model definitions: states, parameters with defaults, and a SymPy right-hand side.

A :class:`System` is the symbolic statement of an autonomous ODE ``x' = f(x, p)``.  It is
built from first-order equations (:meth:`System.from_equations`), from the mechanical
form ``M q'' + D q' + K q + N(q, q') = F(t)`` (:meth:`System.from_mechanical`), or read
from a model file (:func:`load_model`: a Python file defining ``model`` or a TOML file).

Every symbol is created real (``sympy.Symbol(name, real=True)``) and looked up by name, so
expressions written with plain ``sympy.Symbol("x")`` are accepted and re-bound.
"""

from __future__ import annotations

import difflib
import math
import numbers
import runpy
import tomllib
import types
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Mapping, Sequence

import sympy as sp
from sympy.core.function import AppliedUndef

from ..errors import (
    ModelError,
    ModelFileError,
    NonSmoothError,
    ParameterError,
    UnknownSymbolError,
)
from ._expressions import parse_expression, parse_name, parse_number

__all__ = ["System", "HopfSpec", "MechanicalForm", "load_model", "TIME"]

#: The time symbol a forcing term F(t) may use.
TIME = sp.Symbol("t", real=True)

ORDERINGS = ("displacement_first", "velocity_first", "interleaved")

_NONSMOOTH = (sp.Abs, sp.sign, sp.Heaviside, sp.Piecewise, sp.Max, sp.Min, sp.floor, sp.ceiling)


def _symbol(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def _check_name(name: Any, what: str) -> str:
    if isinstance(name, sp.Symbol):
        name = name.name
    if not isinstance(name, str) or not name.isidentifier():
        raise ModelError(f"{what} name {name!r} is not a valid identifier (letters, digits, '_').")
    if name == TIME.name:
        raise ModelError(f"{what} name 't' is reserved for time in forcing terms; rename it.")
    return name


def _to_expr(value: Any, symbols: Mapping[str, sp.Symbol], where: str) -> sp.Expr:
    """Parse a string (never evaluated as Python) or re-bind a SymPy expression onto the model's symbols."""
    if isinstance(value, str):
        expr = parse_expression(value, symbols, where=where)
    else:
        try:  # strict: no fall-back to parsing str(value) (sympify would evaluate it)
            expr = sp.sympify(value, strict=True)
        except (sp.SympifyError, TypeError) as exc:
            raise ModelError(f"{where}: {value!r} is not a SymPy expression ({exc}).") from exc
    if not isinstance(expr, sp.Basic):
        raise ModelError(f"{where}: {value!r} is not a scalar expression.")
    rebind = {s: symbols[s.name] for s in expr.free_symbols if isinstance(s, sp.Symbol) and s.name in symbols}
    if rebind:
        expr = expr.xreplace(rebind)
    return expr


def _validate_expr(expr: sp.Expr, known: set, where: str) -> None:
    if isinstance(expr, sp.MatrixBase):
        raise ModelError(f"{where}: expected a scalar expression, got a matrix of shape {expr.shape}.")
    unknown = sorted(s.name for s in expr.free_symbols - known)
    undef = sorted({str(f.func) for f in expr.atoms(AppliedUndef)})
    if undef:
        raise UnknownSymbolError(
            f"{where} calls {', '.join(repr(n) for n in undef)}, which {'is' if len(undef) == 1 else 'are'} not "
            f"{'a known function' if len(undef) == 1 else 'known functions'}; use SymPy's names (sin, cos, exp, log, sqrt, tanh, Abs, ...) or fix the spelling."
        )
    if unknown or undef:
        names = ", ".join(repr(n) for n in unknown + undef)
        hint = ""
        for n in unknown:
            close = difflib.get_close_matches(n, [s.name for s in known], n=1)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
                break
        raise UnknownSymbolError(
            f"{where} uses {names}, which {'is' if len(unknown + undef) == 1 else 'are'} neither a state "
            f"nor a parameter of the model{hint}. Declare it under [parameters] or fix the spelling."
        )
    if expr.has(sp.I):
        raise ModelError(
            f"{where} is complex (contains the imaginary unit I). Models must be real; note that 'I' "
            "means sqrt(-1) in SymPy, so name a parameter differently (e.g. 'I_a')."
        )
    if expr.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ModelError(f"{where} contains nan or infinity: {expr}.")
    huge = [a for a in expr.atoms(sp.Number) if not math.isfinite(float(a))]
    if huge:
        raise ModelError(f"{where} contains the number {sp.Float(huge[0], 4)}, beyond double precision (about 1.8e308); "
                         "rescale the model.")


@dataclass(frozen=True)
class HopfSpec:
    """Where to look for the Hopf point: the bifurcation parameter and a bracket or a guess.

    Attributes
    ----------
    parameter : str
        Name of the bifurcation parameter.
    bracket : tuple of float, optional
        Interval ``(lo, hi)`` to scan for Hopf points.
    guess : float, optional
        A starting value (used when no bracket is given).
    equilibrium : mapping, optional
        Starting guess ``{state: value}`` for the equilibrium (default: the origin).

    Raises
    ------
    ModelError
        The bracket is not two numbers ``lo < hi``, or neither a bracket nor a guess is given.

    See Also
    --------
    System.from_equations : takes a ``HopfSpec`` (or a mapping of its fields) as ``hopf=``.
    hopf_point : uses it to find the Hopf point.

    Examples
    --------
    >>> import normalform as nf
    >>> nf.HopfSpec("mu", bracket=(-1, 1))
    HopfSpec(parameter='mu', bracket=(-1.0, 1.0), guess=None, equilibrium=None)
    >>> nf.HopfSpec("mu")
    Traceback (most recent call last):
    ...
    normalform.errors.ModelError: hopf: give a bracket = [lo, hi] or a guess = value for the bifurcation parameter.
    """

    parameter: str
    bracket: tuple[float, float] | None = None
    guess: float | None = None
    equilibrium: Mapping[str, float] | None = None

    def __post_init__(self):
        if self.bracket is not None:
            if isinstance(self.bracket, str) or not all(isinstance(v, numbers.Real) for v in self.bracket):
                raise ModelError(f"bracket must be a list of two numbers [lo, hi] (e.g. bracket = [-1.0, 1.0]), "
                                 f"got {self.bracket!r}.")
            b = tuple(float(v) for v in self.bracket)
            if len(b) != 2 or not b[0] < b[1]:
                raise ModelError(f"hopf bracket must be [lo, hi] with lo < hi, got {list(self.bracket)}.")
            object.__setattr__(self, "bracket", b)
        if self.bracket is None and self.guess is None:
            raise ModelError("hopf: give a bracket = [lo, hi] or a guess = value for the bifurcation parameter.")
        if self.equilibrium is not None:
            object.__setattr__(self, "equilibrium", types.MappingProxyType({str(k): float(v) for k, v in self.equilibrium.items()}))


@dataclass(frozen=True)
class MechanicalForm:
    """The second-order form ``M q'' + D q' + K q + N(q, q') = F(t)`` a system was built from.

    Kept in :attr:`System.mechanical` by :meth:`System.from_mechanical`.

    Attributes
    ----------
    coordinates : tuple of sympy.Symbol
        The coordinates ``q``.
    velocities : tuple of sympy.Symbol
        Their velocities ``q'`` (named ``<coordinate>_dot``).
    M, D, K : sympy.ImmutableMatrix
        Mass, damping and stiffness matrices.
    N : sympy.ImmutableMatrix
        Column of the nonlinear forces ``N(q, q')``.
    F : sympy.ImmutableMatrix
        Column of the forcing ``F(t)``.
    ordering : str
        Order of the first-order state vector (``"displacement_first"``, ``"velocity_first"``
        or ``"interleaved"``).

    Examples
    --------
    The van der Pol oscillator ``x'' - (mu - x^2) x' + x = 0``:

    >>> import normalform as nf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0.5}, name="vdp")
    >>> m = vdp.mechanical
    >>> m.coordinates, m.velocities, m.D, m.ordering
    ((x,), (x_dot,), Matrix([[-mu]]), 'displacement_first')
    """

    coordinates: tuple[sp.Symbol, ...]
    velocities: tuple[sp.Symbol, ...]
    M: sp.ImmutableMatrix
    D: sp.ImmutableMatrix
    K: sp.ImmutableMatrix
    N: sp.ImmutableMatrix
    F: sp.ImmutableMatrix
    ordering: str


@dataclass(frozen=True, eq=False)
class System:
    """An autonomous (or forced) ODE ``x' = f(x, p)`` stated symbolically.

    Build it with :meth:`from_equations`, :meth:`from_mechanical` or :func:`load_model`
    rather than directly.  The system is the ``x' = f(x, mu)`` of Kuznetsov (2004), Sec. 3.5,
    with all parameters (``mu`` among them) kept as symbols and a default value for each.

    Attributes
    ----------
    name : str
        Name used in reports.
    states : tuple of sympy.Symbol
        State variables in the order of the state vector.
    rhs : sympy.ImmutableMatrix
        Column of ``d(state)/dt`` expressions.
    parameters : tuple of sympy.Symbol
        Parameters, in the order of the parameter vector of the compiled kernels.
    defaults : mapping str -> sympy.Expr
        Default value of every parameter (exact numbers stay exact).
    hopf : HopfSpec or None
        Where to look for the Hopf point (used by the CLI and :func:`normalform.hopf_point`).
    mechanical : MechanicalForm or None
        The mechanical matrices, when built from them.
    description : str
        One line describing the model (printed in reports), default ``""``.

    See Also
    --------
    load_model : a system from a ``.toml`` or ``.py`` model file.
    hopf_point : the next step of the pipeline.

    Examples
    --------
    The planar oracle ``x' = mu x - y + x y^2``, ``y' = x + mu y + y^3`` (Hopf point at
    ``mu = 0`` with ``omega = 1``):

    >>> import normalform as nf
    >>> model = nf.System.from_equations(
    ...     ["x", "y"], ["mu*x - y + x*y**2", "x + mu*y + y**3"], {"mu": 0},
    ...     name="planar", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    >>> model
    System('planar', states=['x', 'y'], parameters={'mu': '0'})
    >>> model.n, model.state_names, model.parameter_names
    (2, ('x', 'y'), ('mu',))
    >>> model.jacobian
    Matrix([
    [mu + y**2, 2*x*y - 1],
    [        1, mu + 3*y**2]])
    """

    name: str
    states: tuple[sp.Symbol, ...]
    rhs: sp.ImmutableMatrix
    parameters: tuple[sp.Symbol, ...]
    defaults: Mapping[str, sp.Expr]
    hopf: HopfSpec | None = None
    mechanical: MechanicalForm | None = None
    description: str = ""

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_equations(
        cls,
        states: Sequence[str | sp.Symbol],
        rhs: Sequence[Any] | Mapping[str, Any],
        parameters: Mapping[str | sp.Symbol, Any] | None = None,
        *,
        name: str = "model",
        hopf: HopfSpec | Mapping[str, Any] | None = None,
        description: str = "",
    ) -> "System":
        """Build a system from first-order equations ``d(state)/dt = rhs``.

        Parameters
        ----------
        states : sequence of str or Symbol
            Names of the states, in the order of the state vector.
        rhs : sequence of expressions (or strings), or mapping state name -> expression
            The right-hand sides; strings are parsed with SymPy.
        parameters : mapping name -> default value, optional
            A number, a string such as ``"3/2"`` (parsed exactly), or a SymPy number.  A
            default may be ``None`` only if the caller always supplies the value.  Default: no
            parameters.
        name : str, default "model"
            Name of the model.
        hopf : HopfSpec or mapping with its fields, optional
            Where to look for the Hopf point.
        description : str, default ""
            One line describing the model.

        Returns
        -------
        System
            The checked system.

        Raises
        ------
        ModelError
            A right-hand side is missing, complex, non-finite or uses an unknown symbol; a
            name is duplicated or invalid (:class:`~normalform.errors.UnknownSymbolError`
            for unknown symbols, :class:`~normalform.errors.ParameterError` when
            ``hopf.parameter`` is not a parameter).

        Examples
        --------
        >>> import normalform as nf
        >>> m = nf.System.from_equations(["x", "y"], {"y": "x + mu*y", "x": "mu*x - y"}, {"mu": "1/2"})
        >>> m.rhs.T, m.defaults["mu"]
        (Matrix([[mu*x - y, mu*y + x]]), 1/2)
        """
        state_names = [_check_name(s, "state") for s in states]
        par_names = [_check_name(p, "parameter") for p in (parameters or {})]
        _no_duplicates(state_names, par_names)
        symbols = {n: _symbol(n) for n in state_names + par_names}
        if isinstance(rhs, Mapping):
            keys = [k.name if isinstance(k, sp.Symbol) else str(k) for k in rhs]
            missing = [s for s in state_names if s not in keys]
            extra = [k for k in keys if k not in state_names]
            if extra:
                raise ModelError(f"equations given for {extra}, which are not states {state_names}.")
            if missing:
                raise ModelError(f"no equation for state(s) {missing}; every state needs d(state)/dt.")
            by_name = {(k.name if isinstance(k, sp.Symbol) else str(k)): v for k, v in rhs.items()}
            rhs_list = [by_name[s] for s in state_names]
        else:
            rhs_list = list(rhs)
            if isinstance(rhs, sp.MatrixBase):
                rhs_list = list(rhs)
            if len(rhs_list) != len(state_names):
                raise ModelError(
                    f"{len(state_names)} states but {len(rhs_list)} right-hand sides; give one equation per state."
                )
        known = set(symbols.values())
        exprs = []
        for s, e in zip(state_names, rhs_list):
            where = f"equation for {s}'"
            expr = _to_expr(e, symbols, where)
            _validate_expr(expr, known, where)
            exprs.append(expr)
        defaults = _parse_defaults(parameters or {}, symbols)
        if isinstance(hopf, Mapping):
            hopf = HopfSpec(**hopf)
        return cls(
            name=name,
            states=tuple(symbols[s] for s in state_names),
            rhs=sp.ImmutableMatrix(exprs),
            parameters=tuple(symbols[p] for p in par_names),
            defaults=types.MappingProxyType(defaults),
            hopf=hopf,
            description=description,
        )._checked()

    @classmethod
    def from_mechanical(
        cls,
        coordinates: Sequence[str | sp.Symbol],
        M: Any,
        D: Any,
        K: Any,
        N: Any = None,
        F: Any = None,
        parameters: Mapping[str | sp.Symbol, Any] | None = None,
        *,
        ordering: str = "displacement_first",
        velocity_names: Sequence[str] | None = None,
        name: str = "model",
        hopf: HopfSpec | Mapping[str, Any] | None = None,
        description: str = "",
    ) -> "System":
        """Build a first-order system from ``M q'' + D q' + K q + N(q, q') = F(t)``.

        The state is ``x = [q, q']`` rearranged by ``ordering``:
        ``"displacement_first"`` gives ``[q1..qn, q1'..qn']``, ``"velocity_first"`` gives
        ``[q1'..qn', q1..qn]`` (paper 000, (89)), ``"interleaved"`` gives
        ``[q1, q1', q2, q2', ...]`` (paper 001, ``[h, h', alpha, alpha', w, w']``).
        Then ``q'' = M^{-1} (F - D q' - K q - N)``.

        Parameters
        ----------
        coordinates : sequence of str
            Generalised coordinates ``q``.
        M, D, K : n x n matrices (nested lists, SymPy matrices or strings as entries)
            Mass, damping and stiffness matrices; functions of the parameters only.
        N : length-n sequence, optional
            Nonlinear restoring and damping terms, functions of ``q`` and ``q'``.
        F : length-n sequence, optional
            Forcing, a function of the time symbol ``t`` (makes the system non-autonomous).
        parameters : mapping name -> default value, optional
            As in :meth:`from_equations`.
        ordering : {"displacement_first", "velocity_first", "interleaved"}
            Order of the state vector (see above), default ``"displacement_first"``.
        velocity_names : sequence of str, optional
            Names of ``q'``; default ``<q>_dot``.
        name : str, default "model"
            Name of the model.
        hopf : HopfSpec or mapping with its fields, optional
            Where to look for the Hopf point.
        description : str, default ""
            One line describing the model.

        Returns
        -------
        System
            The first-order system, with the matrices kept in :attr:`mechanical`.

        Raises
        ------
        ModelError
            Unknown ordering, wrong matrix shapes, a singular mass matrix, or an invalid
            expression.

        Examples
        --------
        The van der Pol oscillator ``x'' - (mu - x^2) x' + x = 0``:

        >>> import normalform as nf
        >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
        ...                                 parameters={"mu": 0}, name="vdp")
        >>> vdp.state_names, vdp.rhs.T
        (('x', 'x_dot'), Matrix([[x_dot, mu*x_dot - x**2*x_dot - x]]))
        """
        if ordering not in ORDERINGS:
            raise ModelError(f"ordering must be one of {ORDERINGS}, got {ordering!r}.")
        qn = [_check_name(q, "coordinate") for q in coordinates]
        n = len(qn)
        if n == 0:
            raise ModelError("a mechanical model needs at least one coordinate.")
        vn = [f"{q}_dot" for q in qn] if velocity_names is None else [_check_name(v, "velocity") for v in velocity_names]
        if len(vn) != n:
            raise ModelError(f"{n} coordinates but {len(vn)} velocity names.")
        par_names = [_check_name(p, "parameter") for p in (parameters or {})]
        _no_duplicates(qn + vn, par_names)
        symbols = {s: _symbol(s) for s in qn + vn + par_names}
        known_pars = {symbols[p] for p in par_names}
        known_all = set(symbols.values())

        def matrix(value, label, known, allow_time=False):
            if value is None:
                return sp.zeros(n, n)
            try:
                rows = value.tolist() if isinstance(value, sp.MatrixBase) else [list(r) for r in value]
            except TypeError:
                raise ModelError(f"{label} must be a {n}x{n} matrix, got {value!r}.") from None
            if len(rows) != n or any(len(r) != n for r in rows):
                shape = (len(rows), sorted({len(r) for r in rows}))
                raise ModelError(f"{label} must be {n}x{n} for {n} coordinates, got rows x cols {shape}.")
            out = sp.zeros(n, n)
            for i in range(n):
                for j in range(n):
                    where = f"{label}[{i},{j}]"
                    e = _to_expr(rows[i][j], symbols, where)
                    _validate_expr(e, known | ({TIME} if allow_time else set()), where)
                    out[i, j] = e
            return out

        def vector(value, label, known, allow_time=False):
            if value is None:
                return sp.zeros(n, 1)
            items = list(value) if not isinstance(value, sp.MatrixBase) else list(value)
            if len(items) != n:
                raise ModelError(f"{label} must have {n} entries (one per coordinate), got {len(items)}.")
            out = sp.zeros(n, 1)
            for i, v in enumerate(items):
                where = f"{label}[{i}]"
                e = _to_expr(v, symbols | ({"t": TIME} if allow_time else {}), where)
                _validate_expr(e, known | ({TIME} if allow_time else set()), where)
                out[i] = e
            return out

        Mm = matrix(M, "M", known_pars)
        Dm = matrix(D, "D", known_pars)
        Km = matrix(K, "K", known_pars)
        Nv = vector(N, "N", known_all)
        Fv = vector(F, "F", known_all, allow_time=True)
        detM = sp.simplify(Mm.det()) if n <= 3 else Mm.det(method="berkowitz")
        if detM == 0:
            raise ModelError("the mass matrix M is singular (det M = 0), so q'' cannot be solved for.")
        defaults = _parse_defaults(parameters or {}, symbols)
        if all(v is not None for v in defaults.values()):
            val = complex(sp.N(detM.subs({symbols[k]: v for k, v in defaults.items()})))
            scale = max(1.0, float(max(abs(complex(sp.N(e.subs({symbols[k]: v for k, v in defaults.items()})))) for e in Mm)) ** n)
            if abs(val) <= 1e-13 * scale:
                raise ModelError(f"the mass matrix M is singular at the default parameter values (det M = {val.real:.3g}).")
        q = sp.Matrix([symbols[s] for s in qn])
        v = sp.Matrix([symbols[s] for s in vn])
        acc = Mm.LUsolve(Fv - Dm * v - Km * q - Nv)
        acc = acc.applyfunc(lambda e: e)  # keep as produced; simplification is the caller's choice
        if ordering == "displacement_first":
            states, rhs = qn + vn, list(v) + list(acc)
        elif ordering == "velocity_first":
            states, rhs = vn + qn, list(acc) + list(v)
        else:
            states, rhs = [], []
            for i in range(n):
                states += [qn[i], vn[i]]
                rhs += [v[i], acc[i]]
        if isinstance(hopf, Mapping):
            hopf = HopfSpec(**hopf)
        mech = MechanicalForm(
            coordinates=tuple(q), velocities=tuple(v), M=sp.ImmutableMatrix(Mm), D=sp.ImmutableMatrix(Dm),
            K=sp.ImmutableMatrix(Km), N=sp.ImmutableMatrix(Nv), F=sp.ImmutableMatrix(Fv), ordering=ordering,
        )
        return cls(
            name=name,
            states=tuple(symbols[s] for s in states),
            rhs=sp.ImmutableMatrix(rhs),
            parameters=tuple(symbols[p] for p in par_names),
            defaults=types.MappingProxyType(defaults),
            hopf=hopf,
            mechanical=mech,
            description=description,
        )._checked()

    def _checked(self) -> "System":
        if self.hopf is not None and self.hopf.parameter not in self.defaults:
            raise self._unknown_parameter(self.hopf.parameter, "hopf.parameter")
        if self.hopf is not None and self.hopf.equilibrium is not None:
            bad = [k for k in self.hopf.equilibrium if k not in self.state_names]
            if bad:
                raise ModelError(f"hopf.equilibrium names {bad}, which are not states {list(self.state_names)}.")
        return self

    # ------------------------------------------------------------------ lookups
    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states, in order."""
        return tuple(s.name for s in self.states)

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Names of the parameters, in order."""
        return tuple(p.name for p in self.parameters)

    def _unknown_parameter(self, name: str, where: str = "parameter") -> ParameterError:
        close = difflib.get_close_matches(str(name), self.parameter_names, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        return ParameterError(
            f"{where} {name!r} is not a parameter of model {self.name!r}; its parameters are "
            f"{list(self.parameter_names)}.{hint}"
        )

    def parameter(self, name: str | sp.Symbol) -> sp.Symbol:
        """The symbol of parameter ``name``.

        Parameters
        ----------
        name : str or sympy.Symbol
            The parameter.

        Returns
        -------
        sympy.Symbol
            Its (real) symbol.

        Raises
        ------
        ParameterError
            ``name`` is not a parameter (the message suggests the closest name).
        """
        key = name.name if isinstance(name, sp.Symbol) else name
        for p in self.parameters:
            if p.name == key:
                return p
        raise self._unknown_parameter(key)

    def state(self, name: str | sp.Symbol) -> sp.Symbol:
        """The symbol of state ``name``.

        Parameters
        ----------
        name : str or sympy.Symbol
            The state.

        Returns
        -------
        sympy.Symbol
            Its (real) symbol.

        Raises
        ------
        ModelError
            ``name`` is not a state.
        """
        key = name.name if isinstance(name, sp.Symbol) else name
        for s in self.states:
            if s.name == key:
                return s
        raise ModelError(f"{key!r} is not a state of model {self.name!r}; its states are {list(self.state_names)}.")

    def parameter_values(self, overrides: Mapping[str, Any] | None = None) -> dict[str, sp.Expr]:
        """Default parameter values with ``overrides`` applied (names checked).

        Parameters
        ----------
        overrides : mapping name -> value, optional
            Values replacing the defaults (numbers, exact strings such as ``"1/3"``).

        Returns
        -------
        dict of str -> sympy.Expr
            Every parameter's value.

        Raises
        ------
        ParameterError
            An override names no parameter.
        """
        values = dict(self.defaults)
        for k, v in (overrides or {}).items():
            key = k.name if isinstance(k, sp.Symbol) else k
            if key not in values:
                raise self._unknown_parameter(key)
            values[key] = _parse_value(key, v)
        return values

    def with_defaults(self, **values: Any) -> "System":
        """A copy with some default parameter values changed.

        Parameters
        ----------
        **values
            New defaults, ``name=value``.

        Returns
        -------
        System
            The copy (this system is unchanged).
        """
        return replace(self, defaults=types.MappingProxyType(self.parameter_values(values)))

    # ------------------------------------------------------------------ properties
    @cached_property
    def is_autonomous(self) -> bool:
        """True if the right-hand side does not depend on the time ``t``."""
        return not self.rhs.has(TIME)

    @cached_property
    def origin_is_equilibrium(self) -> bool:
        """True if ``f(0, p) = 0`` identically in the parameters."""
        zero = {s: 0 for s in self.states}
        return all(sp.simplify(e.xreplace(zero)) == 0 for e in self.rhs)

    @cached_property
    def jacobian(self) -> sp.ImmutableMatrix:
        """Symbolic Jacobian ``df/dx``."""
        return sp.ImmutableMatrix(self.rhs.jacobian(sp.Matrix(self.states)))

    def check_smooth(self) -> None:
        """Raise :class:`NonSmoothError` if the right-hand side has non-smooth terms in the states."""
        states = set(self.states)
        for i, e in enumerate(self.rhs):
            for f in e.atoms(*_NONSMOOTH):
                if f.free_symbols & states:
                    raise NonSmoothError(
                        f"equation for {self.states[i].name}' contains {f}, which is not smooth in the states; "
                        "normal forms need a C^k right-hand side (replace it by a smooth approximation)."
                    )

    def __repr__(self) -> str:
        return (
            f"System({self.name!r}, states={list(self.state_names)}, "
            f"parameters={ {k: _short(v) for k, v in self.defaults.items()} })"
        )

    def _repr_markdown_(self) -> str:
        lines = [f"**{self.name}**" + (f": {self.description}" if self.description else ""), ""]
        for s, e in zip(self.states, self.rhs):
            lines.append(f"- $\\dot{{{sp.latex(s)}}} = {sp.latex(e)}$")
        pars = ", ".join(f"${sp.latex(sp.Symbol(k))} = {_short(v)}$" for k, v in self.defaults.items())
        lines += ["", f"parameters: {pars}"]
        return "\n".join(lines)

    # ------------------------------------------------------------------ transforms
    def linear_transform(self, T: Any, names: Sequence[str] | None = None) -> "System":
        """The same system in coordinates ``y`` with ``x = T y`` (T invertible, constant).

        Useful to check that coefficients and predictions are coordinate invariant.

        Parameters
        ----------
        T : n x n matrix
            Constant invertible matrix (nested lists or a SymPy matrix).
        names : sequence of str, optional
            Names of the new states; default ``y1..yn``.

        Returns
        -------
        System
            ``y' = T^{-1} f(T y, p)``, named ``<name>_transformed``.

        Raises
        ------
        ModelError
            ``T`` has the wrong shape or is singular.
        """
        T = sp.Matrix(T)
        if T.shape != (self.n, self.n):
            raise ModelError(f"T must be {self.n}x{self.n}, got {T.shape}.")
        if T.det() == 0:
            raise ModelError("T is singular; a change of coordinates must be invertible.")
        names = list(names) if names is not None else [f"y{i + 1}" for i in range(self.n)]
        ys = [_symbol(nm) for nm in names]
        sub = dict(zip(self.states, T * sp.Matrix(ys)))
        new_rhs = T.inv() * self.rhs.xreplace(sub)
        hopf = self.hopf
        if hopf is not None and hopf.equilibrium is not None:
            xg = sp.Matrix([hopf.equilibrium.get(s, 0.0) for s in self.state_names])
            yg = T.inv() * xg
            hopf = replace(hopf, equilibrium={nm: float(v) for nm, v in zip(names, yg)})
        return System.from_equations(
            names, list(new_rhs), {k: v for k, v in self.defaults.items()}, name=f"{self.name}_transformed",
            hopf=hopf,
        )


def _short(v: Any) -> str:
    if v is None:
        return "None"
    return str(v) if not isinstance(v, sp.Float) else f"{float(v):.10g}"


def _no_duplicates(state_names: list[str], par_names: list[str]) -> None:
    seen: dict[str, str] = {}
    for kind, names in (("state", state_names), ("parameter", par_names)):
        for nm in names:
            if nm in seen:
                raise ModelError(f"the name {nm!r} is used twice (as {seen[nm]} and as {kind}); names must be unique.")
            seen[nm] = kind


def _parse_value(name: str, v: Any) -> sp.Expr | None:
    """A parameter value: a number, or a string read exactly ("0.15" -> 3/20, "sqrt(2)"), never evaluated."""
    if v is None:
        return None
    if isinstance(v, bool):
        raise ModelError(f"parameter {name!r}: {v!r} is not a number.")
    if isinstance(v, float) and v != v:
        raise ModelError(f"parameter {name!r} has value NaN; give a number.")
    if isinstance(v, str):  # decimal and fraction strings are read exactly: "0.15" -> 3/20
        e = parse_number(v, where=f"value of parameter {name!r}")
    else:
        try:  # strict: no fall-back to parsing str(v), nor into the items of a list
            e = sp.sympify(v, strict=True)
        except (sp.SympifyError, TypeError):
            raise ModelError(f"parameter {name!r}: {v!r} is not a number.") from None
        if not isinstance(e, sp.Expr):
            raise ModelError(f"parameter {name!r}: {v!r} is not a number.")
    if e.free_symbols:
        raise ModelError(f"the value of parameter {name!r} must be a number, got {v!r}.")
    if not e.is_number or e.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ModelError(f"the value of parameter {name!r} must be a finite number, got {v!r}.")
    if e.has(sp.I) or e.is_extended_real is False:
        raise ModelError(f"the value of parameter {name!r} must be a real number, got {v!r}.")
    return e


def _parse_defaults(parameters: Mapping[Any, Any], symbols: Mapping[str, sp.Symbol]) -> dict[str, sp.Expr]:
    return {(k.name if isinstance(k, sp.Symbol) else str(k)): _parse_value(str(k), v) for k, v in parameters.items()}


# ---------------------------------------------------------------------- files
def load_model(source: str | Path | System) -> System:
    """Load a model from a Python file (defining ``model``), a TOML file, or pass a System through.

    A ``.py`` model file is **executed** as Python (it is code by nature): load only files
    you trust, as you would run any script.  A ``.toml`` model file is **data**: its
    expressions and values are parsed by :mod:`normalform.model`, which never
    evaluates Python, so loading a TOML file from anywhere runs no code; at worst it is
    refused with a :class:`ModelFileError` that names the construct.

    Parameters
    ----------
    source : str, pathlib.Path or System
        Path of a ``.py`` or ``.toml`` model file, or a :class:`System` (returned unchanged).

    Returns
    -------
    System
        The model.

    Raises
    ------
    ModelFileError
        The file does not exist, does not parse, or lacks required keys.

    See Also
    --------
    System.from_equations : the same model built in Python.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import normalform as nf
    >>> text = '''
    ... name = "planar"
    ... states = ["x", "y"]
    ... [parameters]
    ... mu = 0
    ... [equations]
    ... x = "mu*x - y + x*y**2"
    ... y = "x + mu*y + y**3"
    ... [hopf]
    ... parameter = "mu"
    ... bracket = [-0.5, 0.5]
    ... '''
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = pathlib.Path(tmp) / "planar.toml"
    ...     _ = path.write_text(text)
    ...     model = nf.load_model(path)
    >>> model, model.hopf.bracket
    (System('planar', states=['x', 'y'], parameters={'mu': '0'}), (-0.5, 0.5))
    """
    if isinstance(source, System):
        return source
    path = Path(source)
    if not path.exists():
        raise ModelFileError(f"model file {str(path)!r} does not exist.")
    if path.suffix == ".py":
        try:
            namespace = runpy.run_path(str(path))
        except Exception as exc:
            if isinstance(exc, ModelError):
                raise
            raise ModelFileError(f"running {path} failed: {type(exc).__name__}: {exc}") from exc
        model = namespace.get("model")
        if not isinstance(model, System):
            raise ModelFileError(f"{path} must define a module-level `model = normalform.System...(...)`.")
        return model
    if path.suffix == ".toml":
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ModelFileError(f"{path} is not valid TOML: {exc}") from exc
        return system_from_dict(data, where=str(path))
    raise ModelFileError(f"{path}: model files are .py (defining `model`) or .toml, not {path.suffix!r}.")


def system_from_dict(data: Mapping[str, Any], where: str = "model") -> System:
    """Build a :class:`System` from the TOML schema (see the README).

    Every expression and value is parsed without evaluating Python.  An optional
    ``[identification]`` table (written with identified models: method, parameters,
    values, stderr, covariance, data) is accepted and not interpreted here.
    """
    if "mechanical" in data:  # the mechanical form (M, D, K, N) instead of states/[equations]
        return _system_from_mechanical_dict({k: v for k, v in data.items() if k != "identification"}, where)
    allowed = {"name", "description", "states", "parameters", "equations", "hopf", "identification"}
    extra = sorted(set(data) - allowed)
    if extra:
        raise ModelFileError(f"{where}: unknown key(s) {extra}; allowed: {sorted(allowed)}.")
    if "identification" in data and not isinstance(data["identification"], Mapping):
        raise ModelFileError(f"{where}: [identification] must be a table.")
    for key in ("states", "equations"):
        if key not in data:
            raise ModelFileError(f"{where}: missing required key {key!r}.")
    states = data["states"]
    if not isinstance(states, list) or not all(isinstance(s, str) for s in states) or not states:
        raise ModelFileError(f"{where}: 'states' must be a non-empty list of names, got {states!r}.")
    eqs = data["equations"]
    if not isinstance(eqs, Mapping):
        raise ModelFileError(f"{where}: [equations] must be a table state = \"expression\".")
    for k, v in eqs.items():
        if not isinstance(v, str):
            raise ModelFileError(f"{where}: equation for {k!r} must be a string expression, got {v!r}.")
    pars = data.get("parameters", {})
    if not isinstance(pars, Mapping):
        raise ModelFileError(f"{where}: [parameters] must be a table name = value.")
    hopf = data.get("hopf")
    spec = None
    if hopf is not None:
        if not isinstance(hopf, Mapping) or "parameter" not in hopf:
            raise ModelFileError(f"{where}: [hopf] needs parameter = \"name\".")
        bad = sorted(set(hopf) - {"parameter", "bracket", "guess", "equilibrium"})
        if bad:
            raise ModelFileError(f"{where}: unknown key(s) {bad} in [hopf].")
        bracket, equilibrium = hopf.get("bracket"), hopf.get("equilibrium")
        if bracket is not None and not isinstance(bracket, list):
            raise ModelFileError(f"{where}: [hopf] bracket must be [lo, hi], got {bracket!r}.")
        if equilibrium is not None and not isinstance(equilibrium, Mapping):
            raise ModelFileError(f"{where}: [hopf] equilibrium must be a table {{ state = value }}, got {equilibrium!r}.")
        parameter = parse_name(hopf["parameter"], where=f"{where}: [hopf] parameter")
        if bracket is not None:
            bracket = tuple(_hopf_number(v, f"{where}: [hopf] bracket") for v in bracket)
        guess = _hopf_number(hopf["guess"], f"{where}: [hopf] guess") if "guess" in hopf else None
        if equilibrium is not None:
            equilibrium = {str(k): _hopf_number(v, f"{where}: [hopf] equilibrium {k}") for k, v in equilibrium.items()}
        try:
            spec = HopfSpec(parameter=parameter, bracket=bracket, guess=guess, equilibrium=equilibrium)
        except (ModelError, TypeError, ValueError) as exc:
            raise ModelFileError(f"{where}: [hopf]: {exc}") from None
    try:
        return System.from_equations(
            states, eqs, pars, name=str(data.get("name", Path(where).stem)), hopf=spec,
            description=str(data.get("description", "")),
        )
    except ModelError as exc:
        if isinstance(exc, (ModelFileError, ParameterError, UnknownSymbolError)):
            raise type(exc)(f"{where}: {exc}") from None
        raise ModelFileError(f"{where}: {exc}") from None


def _system_from_mechanical_dict(data: Mapping[str, Any], where: str) -> System:
    """A :class:`System` from the TOML schema's ``[mechanical]`` form (instead of ``states``/``[equations]``).

    ``M q'' + D q' + K q + N(q, q') = F(t)`` as :meth:`System.from_mechanical`, so the mechanical
    matrices that CBC, control and identification need survive a round trip through a file::

        [mechanical]
        coordinates = ["h", "alpha"]
        velocities = ["h_dot", "alpha_dot"]     # optional (default <q>_dot)
        ordering = "interleaved"                # optional (default displacement_first)
        M = [["m", "0"], ["0", "I_a"]]          # n x n, strings (SymPy syntax) or numbers
        D = [["c_h", "0"], ["0", "c_a"]]
        K = [["k_h", "0"], ["0", "k_a - U**2"]]
        N = ["0", "k_a3*alpha**3"]              # optional; F optional (may use t)
    """
    allowed = {"name", "description", "parameters", "mechanical", "hopf"}
    extra = sorted(set(data) - allowed)
    if extra:
        hint = " (give either states/[equations] or [mechanical], not both)" if {"states", "equations"} & set(extra) else ""
        raise ModelFileError(f"{where}: unknown key(s) {extra} next to [mechanical]{hint}; allowed: {sorted(allowed)}.")
    mech = data["mechanical"]
    if not isinstance(mech, Mapping):
        raise ModelFileError(f"{where}: [mechanical] must be a table with coordinates, M, D, K (and N, F).")
    bad = sorted(set(mech) - {"coordinates", "velocities", "ordering", "M", "D", "K", "N", "F"})
    if bad:
        raise ModelFileError(f"{where}: unknown key(s) {bad} in [mechanical].")
    for key in ("coordinates", "M", "D", "K"):
        if key not in mech:
            raise ModelFileError(f"{where}: [mechanical] needs {key!r}.")
    coords = mech["coordinates"]
    if not isinstance(coords, list) or not coords or not all(isinstance(c, str) for c in coords):
        raise ModelFileError(f"{where}: [mechanical] coordinates must be a non-empty list of names, got {coords!r}.")
    pars = data.get("parameters", {})
    if not isinstance(pars, Mapping):
        raise ModelFileError(f"{where}: [parameters] must be a table name = value.")
    hopf = data.get("hopf")
    if hopf is not None:
        if not isinstance(hopf, Mapping) or "parameter" not in hopf:
            raise ModelFileError(f"{where}: [hopf] needs parameter = \"name\".")
        if set(hopf) - {"parameter", "bracket", "guess", "equilibrium"}:
            raise ModelFileError(f"{where}: unknown key(s) {sorted(set(hopf) - {'parameter', 'bracket', 'guess', 'equilibrium'})} in [hopf].")
    try:
        return System.from_mechanical(
            coords, mech["M"], mech["D"], mech["K"], mech.get("N"), mech.get("F"), pars,
            ordering=str(mech.get("ordering", "displacement_first")), velocity_names=mech.get("velocities"),
            name=str(data.get("name", Path(where).stem)), hopf=dict(hopf) if hopf is not None else None,
            description=str(data.get("description", "")),
        )
    except (TypeError, ValueError) as exc:
        if isinstance(exc, (ModelFileError, ParameterError, UnknownSymbolError)):
            raise type(exc)(f"{where}: {exc}") from None
        raise ModelFileError(f"{where}: {exc}") from None


def _hopf_number(v: Any, where: str) -> float:
    """A finite real number of the [hopf] table: a TOML number, or a string parsed as data."""
    if isinstance(v, bool) or not isinstance(v, (int, float, str)):
        raise ModelFileError(f"{where}: {v!r} is not a number.")
    try:
        x = float(parse_number(v, where=where) if isinstance(v, str) else v)
    except TypeError:
        raise ModelFileError(f"{where}: {v!r} is not a real number.") from None
    except OverflowError:
        raise ModelFileError(f"{where}: {v!r} is not a finite number.") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise ModelFileError(f"{where}: {v!r} is not a finite number.")
    return x
