"""The one bridge between the symbolic and the numeric layer.

Every SymPy expression the toolkit evaluates numerically is compiled here, once, by
:func:`sympy.lambdify` with common-subexpression elimination (``cse=True``).  Compiled
kernels are vectorised: any argument may carry trailing array axes, and every output
is broadcast to the common shape.

Derivative tensors are compiled sparsely (only entries that are not identically zero),
so that models with thousands of states and local coupling stay cheap.
"""

from __future__ import annotations

import itertools
import weakref
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import sympy as sp

from ..errors import OptionError

__all__ = ["compile_expressions", "numeric_constants", "Kernel", "SparseTensor", "SystemKernels", "system_kernels"]


def _flatten_args(args: Sequence[Any]) -> list[Any]:
    return [list(a) if isinstance(a, (list, tuple, sp.MatrixBase)) else a for a in args]


@dataclass(frozen=True)
class Kernel:
    """A compiled, vectorised function returning ``len(exprs)`` values.

    Calling it returns an array of shape ``(len(exprs),) + broadcast_shape`` (complex if
    any expression is complex, float otherwise).  Built by :func:`compile_expressions`.

    Attributes
    ----------
    exprs : tuple of sympy.Expr
        The compiled expressions.
    func : callable
        The lambdified function (returns one value per expression).
    name : str, default "kernel"
        Name used in messages and reprs.

    Examples
    --------
    >>> import sympy as sp
    >>> from normalform.model import compile_expressions
    >>> x, y = sp.symbols("x y")
    >>> kern = compile_expressions([x + y, x * y], [x, y], "sum_product")
    >>> kern(2.0, 3.0).tolist(), kern.name
    ([5.0, 6.0], 'sum_product')
    """

    exprs: tuple[sp.Expr, ...]
    func: Callable[..., Any]
    name: str = "kernel"

    def __call__(self, *args: Any) -> np.ndarray:
        if not self.exprs:
            return np.zeros((0,))
        out = self.func(*args)
        vals = [np.asarray(v) for v in out]
        shape = np.broadcast_shapes(*(v.shape for v in vals))
        dtype = np.result_type(*vals, np.float64)
        res = np.empty((len(vals),) + shape, dtype=dtype)
        for k, v in enumerate(vals):
            res[k] = v
        return res


_INT_EXACT = 2**53  # integers below this are exact in float64 (and stay integers: exponents)


def numeric_constants(e: sp.Expr) -> sp.Expr:
    """``e`` with the exact numbers numpy cannot take made floating point (17 digits).

    Integers of ``2**53`` or more, and rationals with such a numerator or denominator, become
    ``Float``; ``sqrt(n)`` and other powers of them then evaluate to floats.  Without this,
    lambdify prints a big rational's ``sqrt`` as ``numpy.sqrt(<Python int>)``, which numpy
    refuses (TypeError on object arrays).  Every other number is left alone (``3/2`` prints as
    Python's ``3/2``), so ordinary kernels are compiled exactly as before, to the last bit.
    """
    e = sp.sympify(e)
    reps = {a: sp.Float(a, 17) for a in e.atoms(sp.Rational)
            if abs(a.p) >= _INT_EXACT or a.q >= _INT_EXACT}
    return e.xreplace(reps) if reps else e


def compile_expressions(exprs: Sequence[sp.Expr], args: Sequence[Any], name: str = "kernel") -> Kernel:
    """Compile expressions of ``args`` (symbols or lists of symbols) into a :class:`Kernel`.

    This is the single place where the toolkit calls :func:`sympy.lambdify` (``cse=True``).
    Exact numbers are converted to floats first, so kernels of exact models with large
    rationals evaluate in float64.

    Parameters
    ----------
    exprs : sequence of sympy.Expr
        The expressions.
    args : sequence
        The arguments of the kernel, each a symbol or a list of symbols (then passed as one
        array).
    name : str, default "kernel"
        Name of the kernel.

    Returns
    -------
    Kernel
        Vectorised over broadcastable array arguments.

    Examples
    --------
    >>> import numpy as np
    >>> import sympy as sp
    >>> from normalform.model import compile_expressions
    >>> x, mu = sp.symbols("x mu")
    >>> kern = compile_expressions([mu * x - x**3], [[x], [mu]])
    >>> kern([np.array([0.0, 1.0, 2.0])], [1.0]).tolist()
    [[0.0, 0.0, -6.0]]
    """
    exprs = tuple(sp.sympify(e) for e in exprs)
    if not exprs:
        return Kernel((), lambda *a: [], name)
    numeric = [numeric_constants(e) for e in exprs]
    func = sp.lambdify(_flatten_args(args), numeric, modules=["numpy", "scipy"], cse=True, docstring_limit=0)
    return Kernel(exprs, func, name)


@dataclass(frozen=True)
class SparseTensor:
    """Sparse derivative tensor ``T[i, j1, ..., jk]`` of a vector function, entries compiled.

    ``index`` has shape ``(nnz, k + 1)``; ``values(x, p)`` returns the ``nnz`` entries.
    All index permutations of a symmetric derivative are stored explicitly.
    """

    shape: tuple[int, ...]
    index: np.ndarray
    values: Kernel

    @property
    def nnz(self) -> int:
        return int(self.index.shape[0])

    def dense(self, *args: Any) -> np.ndarray:
        vals = self.values(*args) if self.nnz else np.zeros(0)
        out = np.zeros(self.shape, dtype=np.result_type(vals, np.float64))
        if self.nnz:
            np.add.at(out, tuple(self.index.T), vals)
        return out

    def contract(self, vectors: Sequence[np.ndarray], *args: Any) -> np.ndarray:
        """``sum_{j1..jk} T[i, j1..jk] v1[j1] ... vk[jk]`` (a multilinear form), shape ``(shape[0],)``."""
        vals = self.values(*args) if self.nnz else np.zeros(0)
        terms = vals.astype(np.result_type(vals, *vectors, np.float64))
        for m, v in enumerate(vectors):
            terms = terms * np.asarray(v)[self.index[:, m + 1]]
        out = np.zeros(self.shape[0], dtype=terms.dtype)
        np.add.at(out, self.index[:, 0], terms)
        return out

    def to_scipy(self, *args: Any):
        """A ``scipy.sparse.csr_matrix`` (order-1 tensors only, i.e. Jacobians)."""
        import scipy.sparse as sps

        if len(self.shape) != 2:
            raise OptionError("to_scipy is for matrices (order-1 derivative tensors).")
        vals = self.values(*args) if self.nnz else np.zeros(0)
        return sps.csr_matrix((vals, (self.index[:, 0], self.index[:, 1])), shape=self.shape)


def derivative_entries(exprs: Sequence[sp.Expr], variables: Sequence[sp.Symbol], order: int):
    """All non-zero entries ``d^k f_i / dx_j1 ... dx_jk`` as ``(index tuple, expr)`` pairs.

    Only symbols that occur in ``f_i`` are differentiated, so the cost grows with the
    number of non-zeros, not with ``n^k``.
    """
    pos = {v: j for j, v in enumerate(variables)}
    entries = []
    for i, e in enumerate(exprs):
        # multiset of variables -> derivative, built incrementally
        layer = {(): sp.sympify(e)}
        for _ in range(order):
            nxt = {}
            for key, d in layer.items():
                start = key[-1] if key else -1
                for v in sorted((s for s in d.free_symbols if s in pos), key=pos.get):
                    j = pos[v]
                    if j < start:
                        continue
                    dd = sp.diff(d, v)
                    if dd != 0:
                        nxt[key + (j,)] = dd
            layer = nxt
        for key, d in layer.items():
            for perm in set(itertools.permutations(key)):
                entries.append(((i,) + perm, d))
    entries.sort(key=lambda t: t[0])
    return entries


def compile_derivative_tensor(
    exprs: Sequence[sp.Expr], variables: Sequence[sp.Symbol], order: int, args: Sequence[Any], name: str
) -> SparseTensor:
    entries = derivative_entries(exprs, variables, order)
    index = np.array([k for k, _ in entries], dtype=np.intp).reshape(len(entries), order + 1)
    kern = compile_expressions([d for _, d in entries], args, name)
    return SparseTensor((len(exprs),) + (len(variables),) * order, index, kern)


class SystemKernels:
    """Compiled numeric evaluators of a :class:`~normalform.model.System`.

    All take ``(x, p)``: the state vector and the vector of *all* parameter values in
    ``system.parameters`` order.  Tensors are compiled on first use and cached.  Get them
    with :func:`system_kernels` (cached per system).  The attribute ``f`` is the compiled
    right-hand side (a :class:`Kernel` of ``(x, p)``), ``system`` the model.

    Parameters
    ----------
    system : System
        The model.

    Examples
    --------
    The van der Pol oscillator ``x'' - (mu - x^2) x' + x = 0`` at ``mu = 0.5``:

    >>> import normalform as nf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0.5}, name="vdp")
    >>> from normalform.model import system_kernels
    >>> k = system_kernels(vdp)
    >>> k.f([1.0, 2.0], [0.5]).tolist()  # (x_dot, mu x_dot - x^2 x_dot - x)
    [2.0, -2.0]
    >>> k.jacobian([0.0, 0.0], [0.5]).tolist()
    [[0.0, 1.0], [-1.0, 0.5]]
    """

    def __init__(self, system):
        self.system = system
        self._args = [list(system.states), list(system.parameters)]
        self._cache: dict[Any, Any] = {}
        self.f = compile_expressions(list(system.rhs), self._args, f"{system.name}.f")

    def _get(self, key, build):
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    def derivative(self, order: int) -> SparseTensor:
        """``d^order f / dx^order`` as a sparse tensor (order 1: the Jacobian).

        Parameters
        ----------
        order : int
            The order of the derivative (``>= 1``).

        Returns
        -------
        SparseTensor
            Shape ``(n,) * (order + 1)``; its nonzero entries are compiled kernels of ``(x, p)``.
        """
        return self._get(("dx", order), lambda: compile_derivative_tensor(
            list(self.system.rhs), list(self.system.states), order, self._args, f"{self.system.name}.D{order}f"))

    @property
    def jac(self) -> SparseTensor:
        """The Jacobian ``df/dx`` as a sparse tensor (``derivative(1)``)."""
        return self.derivative(1)

    def jacobian(self, x, p) -> np.ndarray:
        """Dense Jacobian at ``(x, p)``.

        Parameters
        ----------
        x : array_like
            The state.
        p : array_like
            All parameter values, in ``system.parameters`` order.

        Returns
        -------
        ndarray
            The ``n x n`` matrix ``df/dx``.
        """
        return self.jac.dense(x, p)

    def dfdp(self, k: int) -> Kernel:
        """``df/dp_k`` for parameter index ``k``.

        Parameters
        ----------
        k : int
            Index into ``system.parameters``.

        Returns
        -------
        Kernel
            ``df/dp_k`` as a function of ``(x, p)``.
        """
        par = self.system.parameters[k]
        return self._get(("dp", k), lambda: compile_expressions(
            [sp.diff(e, par) for e in self.system.rhs], self._args, f"{self.system.name}.df/d{par}"))

    def djac_dp(self, k: int) -> SparseTensor:
        """``d(df/dx)/dp_k`` as a sparse matrix tensor.

        Parameters
        ----------
        k : int
            Index into ``system.parameters``.

        Returns
        -------
        SparseTensor
            Shape ``(n, n)``, the nonzero entries compiled.
        """
        par = self.system.parameters[k]

        def build():
            entries = derivative_entries(list(self.system.rhs), list(self.system.states), 1)
            keep = [(idx, sp.diff(d, par)) for idx, d in entries]
            keep = [(idx, d) for idx, d in keep if d != 0]
            index = np.array([i for i, _ in keep], dtype=np.intp).reshape(len(keep), 2)
            kern = compile_expressions([d for _, d in keep], self._args, f"{self.system.name}.dJ/d{par}")
            return SparseTensor((self.system.n, self.system.n), index, kern)

        return self._get(("dJdp", k), build)


_KERNELS: "weakref.WeakKeyDictionary[Any, SystemKernels]" = weakref.WeakKeyDictionary()


def system_kernels(system) -> SystemKernels:
    """The (cached) compiled kernels of ``system``.

    Parameters
    ----------
    system : System
        The model.

    Returns
    -------
    SystemKernels
        The same object on every call for the same system (compiled once).

    Examples
    --------
    >>> import normalform as nf
    >>> vdp = nf.System.from_mechanical(["x"], [[1]], [["-mu"]], [[1]], N=["x**2*x_dot"],
    ...                                 parameters={"mu": 0.5}, name="vdp")
    >>> from normalform.model import system_kernels
    >>> system_kernels(vdp) is system_kernels(vdp)
    True
    """
    k = _KERNELS.get(system)
    if k is None:
        k = SystemKernels(system)
        _KERNELS[system] = k
    return k
