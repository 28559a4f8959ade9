"""Truncated sparse multivariate polynomial algebra for the normal-form recursion.

A :class:`Series` is a sparse polynomial in the center-manifold variables
``(z, zbar, mu)`` and, optionally, in symbolic model parameters (``k_a2, k_a3``, ...),
with coefficients in a :class:`Field`:

* :class:`FloatField` -- Python ``complex`` numbers (floating models);
* :class:`DomainField` -- elements of a SymPy domain: ``QQ_I`` (exact Gaussian
  rationals) or a rational-function field over ``QQ_I`` when symbolic parameters enter
  the linear part (e.g. a symbolic frequency).

Every product is truncated at a weighted degree ``deg z = deg zbar = 1``,
``deg mu = mu_weight``; parameter exponents are not truncated.  Monomials are packed into
one Python int (``B = 64`` per exponent), so multiplying monomials is integer addition.

This is the only arithmetic the recursion uses; SymPy expressions are built only at the
edges (:meth:`Series.to_expr`).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Sequence

import sympy as sp

from ..errors import OptionError

__all__ = ["Field", "FloatField", "DomainField", "SeriesRing", "Series"]

_B = 64  # exponent base of the packed monomials (exponents must stay below 64)


class Field:
    """Coefficient arithmetic: zero, one, conjugation, conversion to and from SymPy."""

    exact: bool = False
    zero: Any = 0
    one: Any = 1

    def conj(self, c):  # pragma: no cover - interface
        raise NotImplementedError

    def is_zero(self, c) -> bool:
        return not c

    def from_sympy(self, e):  # pragma: no cover - interface
        raise NotImplementedError

    def to_sympy(self, c) -> sp.Expr:  # pragma: no cover - interface
        raise NotImplementedError

    def to_complex(self, c) -> complex:
        return complex(sp.N(self.to_sympy(c)))


class FloatField(Field):
    """Floating-point complex coefficients (Python ``complex``)."""

    exact = False
    zero = 0j
    one = 1 + 0j

    def conj(self, c):
        return c.conjugate()

    def from_sympy(self, e):
        return complex(sp.N(e))

    def to_sympy(self, c) -> sp.Expr:
        c = complex(c)
        if c.imag == 0:
            return sp.Float(c.real)
        return sp.Float(c.real) + sp.I * sp.Float(c.imag)

    def to_complex(self, c) -> complex:
        return complex(c)

    def __repr__(self):
        return "FloatField()"


class DomainField(Field):
    """Exact coefficients in a SymPy domain (``QQ_I`` or ``QQ_I.frac_field(symbols)``).

    All symbols of a fraction field must be real, so that conjugation acts on the
    Gaussian-rational coefficients only.
    """

    exact = True

    def __init__(self, domain):
        self.domain = domain
        self.zero = domain.zero
        self.one = domain.one
        self._frac = hasattr(domain, "field")
        if self._frac:
            self._base = domain.domain

    def _conj_gauss(self, c):
        return c.new(c.x, -c.y)

    def conj(self, c):
        if not self._frac:
            return self._conj_gauss(c)
        num, den = c.numer, c.denom
        ring = num.ring
        numc = ring.from_dict({m: self._conj_gauss(v) for m, v in num.items()})
        denc = ring.from_dict({m: self._conj_gauss(v) for m, v in den.items()})
        return c.new(numc, denc)

    def is_zero(self, c) -> bool:
        return not c

    def from_sympy(self, e):
        return self.domain.from_sympy(sp.nsimplify(e) if isinstance(e, sp.Float) else e)

    def to_sympy(self, c) -> sp.Expr:
        return self.domain.to_sympy(c)

    def __repr__(self):
        return f"DomainField({self.domain})"


@dataclass(frozen=True)
class SeriesRing:
    """Bookkeeping of a family of truncated series.

    Attributes
    ----------
    field : Field
    order : int
        Weighted degree kept by products.
    mu_weight : int
        Weight of ``mu`` in the degree (1: total degree; 2: ``mu ~ |z|^2``).
    params : tuple of sympy.Symbol
        Symbolic parameters carried as (untruncated) polynomial variables.
    """

    field: Field
    order: int
    mu_weight: int = 1
    params: tuple = ()

    # packing -----------------------------------------------------------------
    def key(self, j: int, k: int, l: int, pexp: Sequence[int] = ()) -> int:
        key = j + _B * k + _B * _B * l
        base = _B ** 3
        for e in pexp:
            key += e * base
            base *= _B
        return key

    def unpack(self, key: int) -> tuple[int, ...]:
        out = []
        for _ in range(3 + len(self.params)):
            key, r = divmod(key, _B)
            out.append(r)
        return tuple(out)

    def degree(self, key: int) -> int:
        j = key % _B
        k = (key // _B) % _B
        l = (key // (_B * _B)) % _B
        return j + k + self.mu_weight * l

    def jkl(self, key: int) -> tuple[int, int, int]:
        return key % _B, (key // _B) % _B, (key // (_B * _B)) % _B

    def cm_part(self, key: int) -> int:
        return key % (_B ** 3)

    def param_part(self, key: int) -> int:
        return key - key % (_B ** 3)

    def conj_key(self, key: int) -> int:
        j = key % _B
        k = (key // _B) % _B
        return key - j - _B * k + k + _B * j

    # constructors --------------------------------------------------------------
    def zero(self) -> "Series":
        return Series(self, {})

    def const(self, c) -> "Series":
        return Series(self, {} if self.field.is_zero(c) else {0: c})

    def monomial(self, j: int, k: int, l: int, c=None, pexp: Sequence[int] = ()) -> "Series":
        c = self.field.one if c is None else c
        return Series(self, {self.key(j, k, l, pexp): c})

    def param(self, i: int) -> "Series":
        e = [0] * len(self.params)
        e[i] = 1
        return self.monomial(0, 0, 0, None, e)


class Series:
    """A truncated sparse polynomial: ``{packed monomial: coefficient}``."""

    __slots__ = ("ring", "terms")

    def __init__(self, ring: SeriesRing, terms: dict):
        self.ring = ring
        self.terms = terms

    # arithmetic -------------------------------------------------------------------
    def copy(self) -> "Series":
        return Series(self.ring, dict(self.terms))

    def __freeze__(self) -> "Series":
        """A read-only copy, for series kept in frozen results (``copy()`` gives a writeable one).

        Returns
        -------
        Series
            The same terms, held in a ``MappingProxyType``.
        """
        if isinstance(self.terms, MappingProxyType):
            return self
        return Series(self.ring, MappingProxyType(dict(self.terms)))

    def __add__(self, other: "Series") -> "Series":
        out = dict(self.terms)
        zero = self.ring.field.zero
        for k, c in other.terms.items():
            out[k] = out.get(k, zero) + c
        return Series(self.ring, out)

    def __sub__(self, other: "Series") -> "Series":
        out = dict(self.terms)
        zero = self.ring.field.zero
        for k, c in other.terms.items():
            out[k] = out.get(k, zero) - c
        return Series(self.ring, out)

    def __neg__(self) -> "Series":
        return Series(self.ring, {k: -c for k, c in self.terms.items()})

    def iadd(self, other: "Series", factor=None) -> "Series":
        """In-place ``self += factor * other``."""
        t = self.terms
        zero = self.ring.field.zero
        if factor is None:
            for k, c in other.terms.items():
                t[k] = t.get(k, zero) + c
        else:
            for k, c in other.terms.items():
                t[k] = t.get(k, zero) + factor * c
        return self

    def scale(self, c) -> "Series":
        return Series(self.ring, {k: c * v for k, v in self.terms.items()})

    def _buckets(self, maxdeg: int):
        b = [[] for _ in range(maxdeg + 1)]
        deg = self.ring.degree
        for k, c in self.terms.items():
            d = deg(k)
            if d <= maxdeg:
                b[d].append((k, c))
        return b

    def mul(self, other: "Series", maxdeg: int | None = None) -> "Series":
        """Product truncated at weighted degree ``maxdeg`` (default: the ring's order)."""
        ring = self.ring
        maxdeg = ring.order if maxdeg is None else maxdeg
        if not self.terms or not other.terms:
            return Series(ring, {})
        a, b = (self, other) if len(self.terms) <= len(other.terms) else (other, self)
        bb = b._buckets(maxdeg)
        deg = ring.degree
        out: dict = {}
        get = out.get
        zero = ring.field.zero
        for ka, ca in a.terms.items():
            da = deg(ka)
            if da > maxdeg:
                continue
            for d in range(maxdeg - da + 1):
                for kb, cb in bb[d]:
                    k = ka + kb
                    out[k] = get(k, zero) + ca * cb
        return Series(ring, out)

    __mul__ = mul

    def conj(self) -> "Series":
        """The conjugate series: coefficients conjugated, z and zbar exponents swapped."""
        ck = self.ring.conj_key
        cf = self.ring.field.conj
        return Series(self.ring, {ck(k): cf(c) for k, c in self.terms.items()})

    def diff_z(self, which: int = 0) -> "Series":
        """Derivative with respect to z (``which=0``) or zbar (``which=1``)."""
        ring = self.ring
        out = {}
        unit = 1 if which == 0 else _B
        for k, c in self.terms.items():
            e = k % _B if which == 0 else (k // _B) % _B
            if e:
                out[k - unit] = c * e
        return Series(ring, out)

    def truncate(self, maxdeg: int) -> "Series":
        deg = self.ring.degree
        return Series(self.ring, {k: c for k, c in self.terms.items() if deg(k) <= maxdeg})

    def part(self, degree: int) -> "Series":
        """The terms of exactly this weighted degree."""
        deg = self.ring.degree
        return Series(self.ring, {k: c for k, c in self.terms.items() if deg(k) == degree})

    def prune(self) -> "Series":
        """Drop exact zeros."""
        isz = self.ring.field.is_zero
        self.terms = {k: c for k, c in self.terms.items() if not isz(c)}
        return self

    def coefficient(self, j: int, k: int, l: int) -> "Series":
        """The coefficient of ``z^j zbar^k mu^l`` as a series in the parameters only."""
        ring = self.ring
        target = ring.key(j, k, l)
        return Series(ring, {key - target: c for key, c in self.terms.items() if ring.cm_part(key) == target})

    def max_degree(self) -> int:
        return max((self.ring.degree(k) for k in self.terms), default=-1)

    # edges ------------------------------------------------------------------------
    def to_expr(self, z=None, zbar=None, mu=None) -> sp.Expr:
        """A SymPy expression (``z, zbar, mu`` default to the symbols of those names)."""
        z = sp.Symbol("z") if z is None else z
        zbar = sp.Symbol("zbar") if zbar is None else zbar
        mu = sp.Symbol("mu", real=True) if mu is None else mu
        ring = self.ring
        out = []
        for key in sorted(self.terms, key=lambda k: (ring.degree(k), ring.unpack(k))):
            c = self.terms[key]
            e = ring.unpack(key)
            mono = z ** e[0] * zbar ** e[1] * mu ** e[2]
            for s, pe in zip(ring.params, e[3:]):
                mono *= s ** pe
            out.append(ring.field.to_sympy(c) * mono)
        return sp.Add(*out)

    def param_expr(self) -> sp.Expr:
        """For a series in the parameters only: the coefficient polynomial as a SymPy expression."""
        ring = self.ring
        out = []
        for key, c in self.terms.items():
            e = ring.unpack(key)
            if any(e[:3]):
                raise OptionError("param_expr needs a series in the parameters only (use coefficient()).")
            mono = sp.Integer(1)
            for s, pe in zip(ring.params, e[3:]):
                mono *= s ** pe
            out.append(ring.field.to_sympy(c) * mono)
        return sp.Add(*out)

    def __len__(self) -> int:
        return len(self.terms)

    def __repr__(self) -> str:
        return f"Series({self.to_expr()})"
