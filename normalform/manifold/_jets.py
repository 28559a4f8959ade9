"""Taylor-mode expansion: truncated multivariate series ("jets") of a model's right-hand side.

The center-manifold recursion needs the Taylor polynomial of ``f(x0 + y, p0 + mu)`` to a
weighted degree ``K`` (``deg y_i = 1``, ``deg mu = w``).  Instead of asking SymPy for a series
of the whole expression, the expression tree is folded bottom-up in a ring of truncated series:
every node becomes a :class:`Jet`, the list of its homogeneous components

    u(t) = u_0 + u_1 t + ... + u_K t^K,        (y, mu) -> (t y, t^w mu),

where ``u_k`` is a sparse polynomial of weighted degree ``k`` in ``(y, mu)`` (and of any degree
in the symbolic parameters carried along).  Sums and products are componentwise and
truncated at ``K``.  Elementary functions use the standard recurrences of automatic
differentiation in Taylor mode (Griewank and Walther, *Evaluating Derivatives*, 2nd ed.,
SIAM 2008, Sec. 13.2, Table 13.2; Moore, *Interval Analysis*, 1966), which follow from
``d/dt``: if ``v' = g u'`` then

    k v_k = sum_{j=1}^{k} j u_j g_{k-j}                                      (J1)

so ``log`` (``g = 1/u``), ``atan`` (``g = 1/(1 + u^2)``), ``asin``/``acos``
(``g = +-(1 - u^2)^(-1/2)``), ``asinh``, ``acosh``, ``atanh`` and ``erf``
(``g = 2/sqrt(pi) exp(-u^2)``) need only ``g``; the self-referential ones are

    exp:        k v_k = sum_j j u_j v_{k-j}                                        (J2)
    sin, cos:   k s_k = sum_j j u_j c_{k-j},   k c_k = -sum_j j u_j s_{k-j}        (J3)
    sinh, cosh: as (J3) with + in both                                             (J4)
    tan, tanh:  k v_k = sum_j j u_j w_{k-j},   w = 1 +- v^2                        (J5)
    u^a:        k u_0 v_k = sum_j ((a + 1) j - k) u_j v_{k-j}                      (J6)
    1/u:        u_0 v_k = -sum_{j>=1} u_j v_{k-j}                                  (J7)

(``j = 1..k`` throughout).  Non-negative integer powers are products (they stay exact and
allow ``u_0 = 0``).

Arithmetic is exact (SymPy's ``QQ``, or a rational-function field of symbolic parameters)
when the expansion point and every constant are rational and every function value at the
point is rational (``sin 0 = 0``, ``exp 0 = 1``, ...); otherwise it is floating point, and the
point is used as it is.  A node whose argument sits on a singularity of its function (``log 0``,
``sqrt 0``, ``1/0``, ``asin 1``, ...) raises :class:`~normalform.errors.NonSmoothError`; in
floating point "on" means within ``1e-12`` relative to the size of the argument, so that a
Newton residue of ``1e-33`` cannot turn a singular expansion into huge coefficients.

Functions outside :data:`SUPPORTED_FUNCTIONS` raise
:class:`~normalform.errors.UnsupportedFunctionError` naming them.

Examples
--------
>>> import sympy as sp
>>> from normalform.manifold._jets import JetRing, expand
>>> x, y = sp.symbols("x y")
>>> ring = JetRing(nvars=2, order=3)
>>> jets = expand([sp.log(1 + x * y) + sp.sin(x)], {x: ring.variable(0), y: ring.variable(1)})
>>> sorted(ring.terms(jets[0]).items())      # x - x^3/6 + x y
[((1, 0), 1.0), ((1, 1), 1.0), ((3, 0), -0.16666666666666666)]
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import sympy as sp
from sympy import QQ

from ..errors import ModelError, NonSmoothError, UnsupportedFunctionError

__all__ = ["JetRing", "Jet", "expand", "SUPPORTED_FUNCTIONS", "unsupported_functions", "NotExact",
           "ParameterNotPolynomial"]

#: Functions the jet arithmetic expands (besides +, -, *, / and powers).
SUPPORTED_FUNCTIONS = ("exp", "log", "sin", "cos", "tan", "cot", "sec", "csc", "sinh", "cosh", "tanh",
                       "coth", "sech", "csch", "asin", "acos", "atan", "acot", "asec", "acsc", "asinh", "acosh",
                       "atanh", "acoth", "asech", "acsch", "atan2", "erf", "erfc", "sqrt")

_BITS = 10  # bits per exponent in a packed monomial
_MASK = (1 << _BITS) - 1


class NotExact(Exception):
    """Exact arithmetic is impossible here (a float, pi, or an irrational function value)."""


class ParameterNotPolynomial(Exception):
    """A symbolic parameter enters non-polynomially (e.g. under exp, or in a denominator)."""


# ---------------------------------------------------------------------- arithmetic of coefficients
class _FloatOps:
    exact = False
    zero = 0.0
    one = 1.0

    def number(self, e) -> float:
        if isinstance(e, (int, float)):
            return float(e)
        v = complex(sp.N(e, 17))
        if v.imag != 0:
            raise ModelError(f"the constant {e} is not real; models must be real.")
        return v.real

    def ratio(self, k: int):
        return 1.0 / k

    def integer(self, k: int):
        return float(k)

    def to_sympy(self, c):
        return sp.Float(c, 17)


class _ExactOps:
    exact = True

    def __init__(self, domain=QQ):
        self.domain = domain
        self.zero = domain.zero
        self.one = domain.one

    def number(self, e):
        try:
            return self.domain.from_sympy(sp.sympify(e))
        except (sp.CoercionFailed, ValueError, TypeError, NotImplementedError):
            raise NotExact(str(e)) from None

    def ratio(self, k: int):
        return self.domain.one / self.domain(k)

    def integer(self, k: int):
        return self.domain(k)

    def to_sympy(self, c):
        return self.domain.to_sympy(c)


# ---------------------------------------------------------------------- the ring
class JetRing:
    """Truncated series in ``nvars`` graded variables and ``nparams`` untruncated parameters.

    Parameters
    ----------
    nvars : int
        Number of truncated variables (``y_1..y_n, mu``).
    order : int
        Components ``0..order`` are kept.
    weights : sequence of int, optional
        Weighted degree of each variable (default 1).
    nparams : int
        Symbolic parameters carried as polynomial variables (exponents not truncated).
    exact : bool
        Coefficients in ``domain`` (default ``QQ``) instead of Python floats.
    domain : SymPy domain, optional
        For exact arithmetic with rational functions of symbols (``QQ.frac_field(k)``).
    """

    def __init__(self, nvars: int, order: int, weights: Sequence[int] | None = None, nparams: int = 0,
                 exact: bool = False, domain=None):
        self.nvars = int(nvars)
        self.order = int(order)
        self.weights = tuple(int(w) for w in (weights or [1] * self.nvars))
        if len(self.weights) != self.nvars or any(w < 1 for w in self.weights):
            raise ValueError("weights must be positive, one per variable.")
        self.nparams = int(nparams)
        self.ops = _ExactOps(domain or QQ) if exact else _FloatOps()
        self.exact = bool(exact)

    # packing --------------------------------------------------------------------
    def unpack(self, key: int) -> tuple[int, ...]:
        out = []
        for _ in range(self.nvars + self.nparams):
            out.append(key & _MASK)
            key >>= _BITS
        return tuple(out)

    def _unit(self, i: int) -> int:
        return 1 << (_BITS * i)

    # constructors ------------------------------------------------------------------
    def zero(self) -> "Jet":
        return Jet(self, [{} for _ in range(self.order + 1)])

    def const(self, c) -> "Jet":
        j = self.zero()
        if c != self.ops.zero:
            j.c[0][0] = c
        return j

    def variable(self, i: int, value=None) -> "Jet":
        """``value + v_i`` (``v_i`` of weighted degree ``weights[i]``)."""
        j = self.const(self.ops.zero if value is None else value)
        w = self.weights[i]
        if w <= self.order:
            j.c[w][self._unit(i)] = self.ops.one
        return j

    def parameter(self, i: int) -> "Jet":
        j = self.zero()
        j.c[0][self._unit(self.nvars + i)] = self.ops.one
        return j

    def terms(self, jet: "Jet") -> dict:
        """``{exponents: coefficient}`` of a jet (exponents of the variables, then the parameters)."""
        out = {}
        for comp in jet.c:
            for k, v in comp.items():
                if v != self.ops.zero:
                    out[self.unpack(k)] = v
        return out


class Jet:
    """A truncated series: ``c[k]`` is the homogeneous component of weighted degree ``k``
    (a dict packed monomial -> coefficient)."""

    __slots__ = ("ring", "c")

    def __init__(self, ring: JetRing, comps: list):
        self.ring = ring
        self.c = comps

    def __repr__(self) -> str:
        return f"Jet({self.ring.terms(self)})"

    def scalar(self):
        """The constant term as a number (ParameterNotPolynomial if it depends on parameters)."""
        c0 = self.c[0]
        if not c0:
            return self.ring.ops.zero
        if len(c0) == 1 and 0 in c0:
            return c0[0]
        raise ParameterNotPolynomial()

    def size(self) -> float:
        """Largest |coefficient| of the non-constant part (floating point only)."""
        return max((abs(float(v)) for comp in self.c[1:] for v in comp.values()), default=0.0)

    def is_scalar(self) -> bool:
        return not any(self.c[1:]) and (not self.c[0] or set(self.c[0]) == {0})


# ---------------------------------------------------------------------- component helpers
def _hmul_into(a: dict, b: dict, out: dict, factor=None) -> None:
    """``out += factor * a * b`` for homogeneous components."""
    if len(a) > len(b):
        a, b = b, a
    get = out.get
    if factor is None:
        for ka, va in a.items():
            for kb, vb in b.items():
                k = ka + kb
                out[k] = get(k, 0) + va * vb
    else:
        for ka, va in a.items():
            fa = factor * va
            for kb, vb in b.items():
                k = ka + kb
                out[k] = get(k, 0) + fa * vb


def _scale_into(a: dict, s, out: dict) -> None:
    get = out.get
    for k, v in a.items():
        out[k] = get(k, 0) + s * v


def _scaled(a: dict, s) -> dict:
    return {k: s * v for k, v in a.items()}


def add(a: Jet, b: Jet) -> Jet:
    out = []
    for ca, cb in zip(a.c, b.c):
        d = dict(ca)
        get = d.get
        for k, v in cb.items():
            d[k] = get(k, 0) + v
        out.append(d)
    return Jet(a.ring, out)


def scale(a: Jet, s) -> Jet:
    return Jet(a.ring, [_scaled(c, s) for c in a.c])


def add_const(a: Jet, s) -> Jet:
    out = [dict(c) for c in a.c]
    out[0][0] = out[0].get(0, 0) + s
    return Jet(a.ring, out)


def mul(a: Jet, b: Jet) -> Jet:
    K = a.ring.order
    out = [{} for _ in range(K + 1)]
    na = [k for k in range(K + 1) if a.c[k]]
    nb = [k for k in range(K + 1) if b.c[k]]
    for i in na:
        for j in nb:
            if i + j > K:
                break
            _hmul_into(a.c[i], b.c[j], out[i + j])
    return Jet(a.ring, out)


def _square(a: Jet) -> Jet:
    return mul(a, a)


def int_power(a: Jet, n: int) -> Jet:
    """``a^n`` for an integer ``n >= 0`` by repeated squaring (exact; allows ``a_0 = 0``)."""
    result = None
    base = a
    while n:
        if n & 1:
            result = base if result is None else mul(result, base)
        n >>= 1
        if n:
            base = mul(base, base)
    return result if result is not None else a.ring.const(a.ring.ops.one)


def _scalar_or_param_error(a: Jet, what: str):
    try:
        return a.scalar()
    except ParameterNotPolynomial:
        raise ParameterNotPolynomial(what) from None


def _check_regular(a: Jet, singular: Sequence[float], what: str, expr) -> Any:
    """The constant term of ``a``; NonSmoothError if it sits on a singular point of the function."""
    u0 = _scalar_or_param_error(a, what)
    ring = a.ring
    for s in singular:
        if ring.exact:
            hit = u0 == ring.ops.number(s)
        else:
            hit = abs(float(u0) - s) <= 1e-12 * max(1.0, abs(s), a.size())
        if hit:
            raise NonSmoothError(
                f"{expr} is not smooth at the expansion point: the argument of {what} is {ring.ops.to_sympy(u0)} "
                f"there (a singular point of {what}). Normal forms need a right-hand side that is smooth at the "
                "equilibrium; rewrite the model or move the point."
            )
    return u0


def reciprocal(a: Jet, expr="1/u") -> Jet:
    """``1/a`` by (J7)."""
    ring = a.ring
    u0 = _check_regular(a, (0.0,), "1/u", expr)
    K = ring.order
    inv0 = ring.ops.one / u0
    out = [{} for _ in range(K + 1)]
    out[0] = {0: inv0}
    minv = -inv0
    for k in range(1, K + 1):
        acc: dict = {}
        for j in range(1, k + 1):
            if a.c[j] and out[k - j]:
                _hmul_into(a.c[j], out[k - j], acc)
        out[k] = _scaled(acc, minv) if acc else {}
    return Jet(ring, out)


def _integrate(u: Jet, g: Jet, v0) -> Jet:
    """``v`` with ``v' = g u'`` and ``v(0) = v0`` by (J1)."""
    ring = u.ring
    K = ring.order
    out = [{} for _ in range(K + 1)]
    if v0 != ring.ops.zero:
        out[0] = {0: v0}
    for k in range(1, K + 1):
        acc: dict = {}
        for j in range(1, k + 1):
            if u.c[j] and g.c[k - j]:
                _hmul_into(u.c[j], g.c[k - j], acc, ring.ops.integer(j))
        out[k] = _scaled(acc, ring.ops.ratio(k)) if acc else {}
    return Jet(ring, out)


def real_power(a: Jet, e, expr="u^a") -> Jet:
    """``a^e`` for a non-integer exponent by (J6) (needs ``a_0 > 0``)."""
    ring = a.ring
    ops = ring.ops
    u0 = _check_regular(a, (0.0,), "a non-integer power", expr)
    if _negative(ring, u0):
        raise ModelError(f"{expr}: a non-integer power of a negative number ({ring.ops.to_sympy(u0)}) at the "
                         "expansion point; the right-hand side is not real there.")
    if ring.exact:
        if ops.to_sympy(u0).free_symbols:
            raise ParameterNotPolynomial("a non-integer power")
        v0 = ops.number(sp.Pow(ops.to_sympy(u0), e))
    else:
        v0 = float(u0) ** float(e)
    e_ = ops.number(e) if ring.exact else float(e)
    K = ring.order
    out = [{} for _ in range(K + 1)]
    out[0] = {0: v0}
    inv0 = ops.one / u0
    for k in range(1, K + 1):
        acc: dict = {}
        for j in range(1, k + 1):
            if a.c[j] and out[k - j]:
                f = (e_ + ops.one) * ops.integer(j) - ops.integer(k)
                if f != ops.zero:
                    _hmul_into(a.c[j], out[k - j], acc, f)
        out[k] = _scaled(acc, inv0 * ops.ratio(k)) if acc else {}
    return Jet(ring, out)


def _negative(ring: JetRing, u0) -> bool:
    if not ring.exact:
        return float(u0) < 0
    e = ring.ops.to_sympy(u0)
    if e.free_symbols:
        raise ParameterNotPolynomial("a constant term that depends on a symbolic parameter")
    return bool(e < 0)


def _value(ring: JetRing, name: str, u0):
    """``name(u0)`` in the ring's arithmetic (exact: SymPy evaluates, NotExact if irrational)."""
    ops = ring.ops
    if ring.exact:
        e = ops.to_sympy(u0)
        if e.free_symbols:
            raise ParameterNotPolynomial(name)
        return ops.number(getattr(sp, name)(e))
    x = float(u0)
    if name == "erf":
        return math.erf(x)
    if name == "erfc":
        return math.erfc(x)
    if not hasattr(math, name):  # acot, acoth: SymPy's definition and branch
        return float(sp.N(getattr(sp, name)(sp.Float(x, 17)), 17))
    return getattr(math, name)(x)


def exp(u: Jet, expr="exp") -> Jet:
    ring = u.ring
    u0 = _scalar_or_param_error(u, "exp")
    K = ring.order
    out = [{} for _ in range(K + 1)]
    out[0] = {0: _value(ring, "exp", u0)}
    for k in range(1, K + 1):
        acc: dict = {}
        for j in range(1, k + 1):
            if u.c[j] and out[k - j]:
                _hmul_into(u.c[j], out[k - j], acc, ring.ops.integer(j))
        out[k] = _scaled(acc, ring.ops.ratio(k)) if acc else {}
    return Jet(ring, out)


def _pair(u: Jet, first: str, second: str, sign: int):
    """(J3)/(J4): ``s = first(u)``, ``c = second(u)`` with ``s' = c u'``, ``c' = sign s u'``."""
    ring = u.ring
    u0 = _scalar_or_param_error(u, first)
    ops = ring.ops
    K = ring.order
    s = [{} for _ in range(K + 1)]
    c = [{} for _ in range(K + 1)]
    s0, c0 = _value(ring, first, u0), _value(ring, second, u0)
    if s0 != ops.zero:
        s[0] = {0: s0}
    if c0 != ops.zero:
        c[0] = {0: c0}
    for k in range(1, K + 1):
        acs: dict = {}
        acc: dict = {}
        for j in range(1, k + 1):
            if not u.c[j]:
                continue
            fj = ops.integer(j)
            if c[k - j]:
                _hmul_into(u.c[j], c[k - j], acs, fj)
            if s[k - j]:
                _hmul_into(u.c[j], s[k - j], acc, fj)
        r = ops.ratio(k)
        s[k] = _scaled(acs, r) if acs else {}
        c[k] = _scaled(acc, r if sign > 0 else -r) if acc else {}
    return Jet(ring, s), Jet(ring, c)


def _tan_like(u: Jet, name: str, sign: int) -> Jet:
    """(J5): ``v' = (1 + sign v^2) u'``."""
    ring = u.ring
    ops = ring.ops
    u0 = _scalar_or_param_error(u, name)
    K = ring.order
    v = [{} for _ in range(K + 1)]
    w = [{} for _ in range(K + 1)]
    v0 = _value(ring, name, u0)
    if v0 != ops.zero:
        v[0] = {0: v0}
    w[0] = {0: ops.one + (v0 * v0 if sign > 0 else -(v0 * v0))}
    sg = ops.one if sign > 0 else -ops.one
    for k in range(1, K + 1):
        acc: dict = {}
        for j in range(1, k + 1):
            if u.c[j] and w[k - j]:
                _hmul_into(u.c[j], w[k - j], acc, ops.integer(j))
        v[k] = _scaled(acc, ops.ratio(k)) if acc else {}
        # w_k = sign * sum_{i=0}^{k} v_i v_{k-i}
        wk: dict = {}
        for i in range(0, k + 1):
            if v[i] and v[k - i]:
                _hmul_into(v[i], v[k - i], wk)
        w[k] = _scaled(wk, sg) if wk else {}
    return Jet(ring, v)


def _one_minus_square(u: Jet, sign_one: int, sign_sq: int) -> Jet:
    """``sign_one + sign_sq u^2``."""
    ops = u.ring.ops
    sq = _square(u)
    if sign_sq < 0:
        sq = scale(sq, -ops.one)
    return add_const(sq, ops.one if sign_one > 0 else -ops.one)


def function(name: str, u: Jet, expr=None) -> Jet:
    """``name(u)`` for a name in :data:`SUPPORTED_FUNCTIONS`."""
    ring = u.ring
    ops = ring.ops
    expr = expr if expr is not None else f"{name}(...)"
    if name == "exp":
        return exp(u, expr)
    if name in ("sin", "cos"):
        s, c = _pair(u, "sin", "cos", -1)
        return s if name == "sin" else c
    if name in ("sinh", "cosh"):
        s, c = _pair(u, "sinh", "cosh", +1)
        return s if name == "sinh" else c
    if name == "tan":
        _check_regular(_cos_of(u), (0.0,), "tan (cos u = 0)", expr)
        return _tan_like(u, "tan", +1)
    if name == "tanh":
        return _tan_like(u, "tanh", -1)
    if name == "cot":
        s, c = _pair(u, "sin", "cos", -1)
        return mul(c, reciprocal(s, expr))
    if name == "sec":
        return reciprocal(_pair(u, "sin", "cos", -1)[1], expr)
    if name == "csc":
        return reciprocal(_pair(u, "sin", "cos", -1)[0], expr)
    if name == "sqrt":
        return real_power(u, sp.Rational(1, 2), expr)
    if name in ("coth", "sech", "csch"):  # reciprocals of tanh, cosh, sinh
        base = {"coth": lambda: _tan_like(u, "tanh", -1), "sech": lambda: _pair(u, "sinh", "cosh", +1)[1],
                "csch": lambda: _pair(u, "sinh", "cosh", +1)[0]}[name]()
        return reciprocal(base, expr)
    if name in ("asec", "acsc", "asech", "acsch"):  # asec u = acos(1/u), acsc u = asin(1/u), ...
        inner = {"asec": "acos", "acsc": "asin", "asech": "acosh", "acsch": "asinh"}[name]
        return function(inner, reciprocal(u, expr), expr)
    if name == "acot":  # acot u = atan(1/u) (SymPy's branch: acot(0) = pi/2 is singular in 1/u)
        u0 = _check_regular(u, (0.0,), "acot (its real branch jumps at 0)", expr)
        g = scale(reciprocal(_one_minus_square(u, +1, +1), expr), -ops.one)
        return _integrate(u, g, _value(ring, name, u0))
    if name == "acoth":
        _check_domain(u, "acoth", expr, lambda v: abs(v) > 1, "outside [-1, 1]")
        g = reciprocal(_one_minus_square(u, +1, -1), expr)
        return _integrate(u, g, _value(ring, name, _scalar_or_param_error(u, name)))
    u0 = None
    if name == "log":
        u0 = _check_regular(u, (0.0,), "log", expr)
        if _negative(ring, u0):
            raise ModelError(f"{expr}: log of a negative number at the expansion point; the model is not real there.")
        g = reciprocal(u, expr)
    elif name == "atan":
        g = reciprocal(_one_minus_square(u, +1, +1), expr)
    elif name in ("asin", "acos"):
        _check_domain(u, name, expr, lambda v: -1 < v < 1, "in (-1, 1)")
        g = real_power(_one_minus_square(u, +1, -1), sp.Rational(-1, 2), expr)
        if name == "acos":
            g = scale(g, -ops.one)
    elif name == "asinh":
        g = real_power(_one_minus_square(u, +1, +1), sp.Rational(-1, 2), expr)
    elif name == "acosh":
        _check_domain(u, name, expr, lambda v: v > 1, "above 1")
        g = real_power(_one_minus_square(u, -1, +1), sp.Rational(-1, 2), expr)
    elif name == "atanh":
        _check_domain(u, name, expr, lambda v: -1 < v < 1, "in (-1, 1)")
        g = reciprocal(_one_minus_square(u, +1, -1), expr)
    elif name in ("erf", "erfc"):
        e = exp(scale(_square(u), -ops.one))
        c = 2 / sp.sqrt(sp.pi)
        g = scale(e, ops.number(c if name == "erf" else -c))
    else:  # pragma: no cover - guarded by unsupported_functions
        raise UnsupportedFunctionError(f"{name} is not supported by the jet expansion.")
    if u0 is None:
        u0 = _scalar_or_param_error(u, name)
    return _integrate(u, g, _value(ring, name, u0))


def _check_domain(u: Jet, name: str, expr, inside, where: str) -> None:
    """Singular end points -> NonSmoothError; outside the real domain -> ModelError."""
    sing = {"asin": (-1.0, 1.0), "acos": (-1.0, 1.0), "atanh": (-1.0, 1.0), "acoth": (-1.0, 1.0), "acosh": (1.0,)}[name]
    u0 = _check_regular(u, sing, name, expr)
    ring = u.ring
    e = ring.ops.to_sympy(u0)
    if e.free_symbols:
        raise ParameterNotPolynomial(name)
    if not inside(float(e)):
        raise ModelError(f"{expr}: the argument of {name} is {float(e):.6g} at the expansion point, not {where}; "
                         "the right-hand side is not real there.")


def atan2(y: Jet, x: Jet, expr="atan2") -> Jet:
    """``atan2(y, x)``: ``v' = (x y' - y x') / (x^2 + y^2)`` integrated by (J1) in both inputs."""
    ring = y.ring
    y0, x0 = _scalar_or_param_error(y, "atan2"), _scalar_or_param_error(x, "atan2")
    r2 = add(_square(x), _square(y))
    _check_regular(r2, (0.0,), "atan2 (x = y = 0)", expr)
    inv = reciprocal(r2, expr)
    if ring.exact:
        e = sp.atan2(ring.ops.to_sympy(y0), ring.ops.to_sympy(x0))
        if e.free_symbols:
            raise ParameterNotPolynomial("atan2")
        v0 = ring.ops.number(e)
    else:
        v0 = math.atan2(float(y0), float(x0))
    v = _integrate(y, mul(x, inv), v0)
    w = _integrate(x, scale(mul(y, inv), -ring.ops.one), ring.ops.zero)
    return add(v, w)


def _cos_of(u: Jet) -> Jet:
    return _pair(u, "sin", "cos", -1)[1]


# ---------------------------------------------------------------------- expression folding
_FUNCS = {getattr(sp, n): n for n in SUPPORTED_FUNCTIONS if n != "sqrt"}


def unsupported_functions(exprs: Sequence[sp.Expr], variables) -> list[str]:
    """Names of the functions of ``variables`` in ``exprs`` that the jets cannot expand.

    Parameters
    ----------
    exprs : sequence of sympy.Expr
        The expressions (a model's right-hand side).
    variables : iterable of sympy.Symbol
        The symbols expanded in (states and the bifurcation parameter); functions of other
        symbols only are constants and fine.

    Returns
    -------
    list of str
        Sorted names; empty when every function is in :data:`SUPPORTED_FUNCTIONS`.

    Examples
    --------
    >>> import sympy as sp
    >>> from normalform.manifold import unsupported_functions
    >>> x, k = sp.symbols("x k")
    >>> unsupported_functions([sp.sin(x) + sp.besselj(0, x) + sp.gamma(k)], [x])
    ['besselj']
    """
    variables = set(variables)
    bad = set()
    for e in exprs:
        for node in sp.preorder_traversal(sp.sympify(e)):
            if isinstance(node, sp.Function) and node.func not in _FUNCS and node.free_symbols & variables:
                bad.add(str(node.func))
            elif isinstance(node, (sp.Derivative, sp.Integral, sp.Subs)) and node.free_symbols & variables:
                bad.add(type(node).__name__)
    return sorted(bad)


def expand(exprs: Sequence[sp.Expr], leaves: Mapping[sp.Symbol, Any], ring: JetRing | None = None) -> list[Jet]:
    """Fold expressions into jets.

    ``leaves`` maps every free symbol to a :class:`Jet` (a state ``x0_i + y_i``, the
    parameter ``p0 + mu``, a carried parameter) or to a constant (a SymPy number in exact
    arithmetic, a number otherwise).  Shared subexpressions are expanded once.

    Raises
    ------
    NotExact
        Exact arithmetic was asked for but a constant or function value is irrational.
    ParameterNotPolynomial
        A carried parameter enters non-polynomially.
    NonSmoothError, UnsupportedFunctionError, ModelError
    """
    if ring is None:
        ring = next(v.ring for v in leaves.values() if isinstance(v, Jet))
    ops = ring.ops
    memo: dict = {}
    exact = ring.exact

    def const_of(e):
        """A constant node: exact SymPy number (exact) or float."""
        return e if exact else ops.number(e)

    def to_jet(v):
        if isinstance(v, Jet):
            return v
        return ring.const(ops.number(v) if exact else v)

    def fold(e):
        r = memo.get(e)
        if r is not None:
            return r
        if e.is_Symbol:
            if e not in leaves:
                raise ModelError(f"no value for the symbol {e} in the expansion.")
            r = leaves[e]
            if not isinstance(r, Jet):
                r = const_of(r)
        elif e.is_Number or e.is_NumberSymbol or e is sp.I:
            r = const_of(e)
        elif e.is_Add:
            cs, js = [], []
            for a in e.args:
                (js if isinstance(v := fold(a), Jet) else cs).append(v)
            c = _csum(cs)
            if not js:
                r = c
            else:
                r = js[0]
                for j in js[1:]:
                    r = add(r, j)
                if cs and c != 0:
                    r = add_const(r, ops.number(c) if exact else c)
        elif e.is_Mul:
            cs, js = [], []
            for a in e.args:
                (js if isinstance(v := fold(a), Jet) else cs).append(v)
            c = _cprod(cs)
            if not js:
                r = c
            else:
                js.sort(key=lambda j: sum(len(x) for x in j.c))
                r = js[0]
                for j in js[1:]:
                    r = mul(r, j)
                if cs:
                    r = scale(r, ops.number(c) if exact else c)
        elif e.is_Pow:
            b, x = fold(e.base), fold(e.exp)
            if not isinstance(b, Jet) and not isinstance(x, Jet):
                r = sp.Pow(b, x) if exact else _fpow(b, x, e)
            elif isinstance(x, Jet):
                # b^x = exp(x log b)
                lb = function("log", to_jet(b), e)
                r = function("exp", mul(x, lb), e)
            else:
                xe = sp.sympify(x) if exact else x
                if (exact and xe.is_Integer) or (not exact and float(x).is_integer()):
                    n = int(xe)
                    if n >= 0:
                        r = int_power(b, n)
                    else:
                        r = int_power(reciprocal(b, e), -n)
                else:
                    r = real_power(b, xe if exact else x, e)
        elif isinstance(e, sp.Function):
            name = _FUNCS.get(e.func)
            args = [fold(a) for a in e.args]
            if all(not isinstance(a, Jet) for a in args):
                r = e.func(*args) if exact else _fconst(e, args)
            elif name == "atan2" and len(args) == 2:
                r = atan2(to_jet(args[0]), to_jet(args[1]), e)
            elif name is None or len(args) != 1:
                raise UnsupportedFunctionError(
                    f"the function {e.func} (in {e}) is not supported by the jet expansion; supported: "
                    f"{', '.join(SUPPORTED_FUNCTIONS)} and + - * / powers. Rewrite the model with these.")
            else:
                r = function(name, args[0], e)
        else:
            raise UnsupportedFunctionError(
                f"{type(e).__name__} ({e}) cannot be expanded; supported: {', '.join(SUPPORTED_FUNCTIONS)} and "
                "+ - * / powers.")
        memo[e] = r
        return r

    def _csum(cs):
        if exact:
            return sp.Add(*cs)
        return math.fsum(cs) if cs else 0.0

    def _cprod(cs):
        if exact:
            return sp.Mul(*cs)
        return math.prod(cs) if cs else 1.0

    out = []
    for e in exprs:
        v = fold(sp.sympify(e))
        out.append(to_jet(v))
    for j in out:
        for comp in j.c:
            zeros = [k for k, v in comp.items() if v == 0]
            for k in zeros:
                del comp[k]
    return out


def _fpow(b: float, x: float, e) -> float:
    try:
        v = b ** x
    except ZeroDivisionError:
        raise NonSmoothError(f"{e} divides by zero at the expansion point.") from None
    if isinstance(v, complex):
        raise ModelError(f"{e} is not real at the expansion point.")
    return float(v)


def _fconst(e, args) -> float:
    name = _FUNCS.get(e.func)
    try:
        if name in ("erf", "erfc"):
            return getattr(math, name)(args[0])
        if name is not None and hasattr(math, name):
            return getattr(math, name)(*args)
        v = complex(sp.N(e.func(*[sp.Float(a, 17) for a in args]), 17))
    except (ValueError, OverflowError) as exc:
        raise ModelError(f"{e} cannot be evaluated at the expansion point ({exc}).") from None
    if v.imag != 0:
        raise ModelError(f"{e} is not real at the expansion point.")
    return v.real
