"""Generators of test systems with known structure (used by the tests and benchmarks)."""

from __future__ import annotations

import random

import numpy as np
import sympy as sp

from .errors import OptionError
from .model import System

__all__ = ["random_hopf_system", "brusselator_1d"]


def random_hopf_system(n: int, seed: int, cubic: bool = True, terms_per_equation: int = 3) -> System:
    """A random exact polynomial system with a Hopf pair ``+-i omega`` at ``mu = 0`` by construction.

    ``x' = T J T^{-1} x + mu x + N(x)`` with ``J = [[0, -omega], [omega, 0]] (+) S``, ``S`` upper
    triangular with negative diagonal (a stable part), ``T`` a random integer matrix, rational
    ``omega``, and random rational quadratic (and cubic) terms.  The equilibrium is the origin,
    the Hopf point is ``mu = 0`` with ``d Re lambda / d mu = 1``.
    """
    if n < 2:
        raise OptionError(f"n must be >= 2 (a Hopf point needs two states), got {n}.")
    rnd = random.Random(seed)
    R = sp.Rational
    omega = R(rnd.randint(2, 7), rnd.randint(2, 4))
    J = sp.zeros(n, n)
    J[0, 1], J[1, 0] = -omega, omega
    for i in range(2, n):
        J[i, i] = -R(rnd.randint(1, 9), rnd.randint(1, 3))
        for j in range(i + 1, n):
            J[i, j] = R(rnd.randint(-3, 3), 2)
    while True:
        T = sp.Matrix(n, n, lambda i, j: rnd.randint(-2, 2) + (3 if i == j else 0))
        if T.det() != 0:
            break
    A = T * J * T.inv()
    xs = [sp.Symbol(f"x{i}", real=True) for i in range(n)]
    mu = sp.Symbol("mu", real=True)
    X = sp.Matrix(xs)
    rhs = list(A * X + mu * X)
    for i in range(n):
        for _ in range(terms_per_equation):
            a, b = rnd.randrange(n), rnd.randrange(n)
            rhs[i] += R(rnd.randint(-5, 5), rnd.randint(1, 4)) * xs[a] * xs[b]
            if cubic:
                c = rnd.randrange(n)
                rhs[i] += R(rnd.randint(-5, 5), rnd.randint(1, 4)) * xs[a] * xs[b] * xs[c]
    return System.from_equations([x.name for x in xs], rhs, {"mu": 0}, name=f"random{n}_{seed}",
                                 hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})


def brusselator_1d(N: int, a=2, du=1, dv=sp.Rational(1, 2), length=10):
    """1-D Brusselator with diffusion on N nodes at its uniform Hopf point ``B = 1 + a^2``.

    Neumann boundaries by ghost-node reflection; states ``[u_0..u_{N-1}, v_0..v_{N-1}]``.
    With ``du >= dv`` the non-uniform modes have trace < 0 and det > 0 at ``B_c``, so the
    uniform mode (frequency ``a``) is the only critical one.  Returns ``(system, x0, omega)``.
    """
    A, B, Du, Dv, h = sp.symbols("A B Du Dv h", real=True)
    u = sp.symbols(f"u0:{N}", real=True)
    v = sp.symbols(f"v0:{N}", real=True)

    def lap(w, i):
        left = w[i - 1] if i > 0 else w[1]
        right = w[i + 1] if i < N - 1 else w[N - 2]
        return (left - 2 * w[i] + right) / h**2

    rhs = [A - (B + 1) * u[i] + u[i] ** 2 * v[i] + Du * lap(u, i) for i in range(N)]
    rhs += [B * u[i] - u[i] ** 2 * v[i] + Dv * lap(v, i) for i in range(N)]
    a = sp.nsimplify(a)
    b = 1 + a**2
    system = System.from_equations([s.name for s in u + v], rhs,
                                   {"A": a, "B": b, "Du": du, "Dv": dv, "h": sp.Rational(length, N - 1)},
                                   name=f"brusselator1d_{N}")
    x0 = np.r_[np.full(N, float(a)), np.full(N, float(b / a))]
    return system, x0, float(a)
