"""Benchmark: l1 of the uniform Hopf mode of the 1-D Brusselator with diffusion (sparse path).

    python benchmarks/bench_invariant.py                 # n = 1000 and n = 10000
    python benchmarks/bench_invariant.py --sizes 1000 --order 2

n = 2N states (u and v at N grid points, Neumann BCs, A = 2, B = B_c = 5, Du = 1, Dv = 1/2,
domain length 10).  The time is split into: building the SymPy model, compiling the kernels
(f, Jacobian and the derivative tensors, via normalform.model), and the numeric
invariant computation (sparse LU solves and contractions).  The expected value is the ODE's
l1 = -(A^2+2)/(2A(2A^2+1)) = -1/6 for the per-node eigenvector; with <q,q> = 1 it is -1/(6N).

The SymPy cache size matters for compiling (set SYMPY_CACHE_SIZE before Python starts;
the value in use is printed).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from normalform.forms import invariant_coefficients  # noqa: E402
from normalform.model import system_kernels  # noqa: E402
from normalform.oracles import brusselator_1d  # noqa: E402


def run(n: int, order: int) -> dict[str, float]:
    N = n // 2
    times = {}
    t = time.perf_counter()
    system, x0, omega = brusselator_1d(N)
    times["build model"] = time.perf_counter() - t
    t = time.perf_counter()
    kern = system_kernels(system)  # compiles f
    times["compile f"] = time.perf_counter() - t
    for k in range(1, 2 * order + 2):  # Jacobian, B, C (order 1); also D, E (order 2)
        t = time.perf_counter()
        tensor = kern.derivative(k)
        times[f"compile D{k}f ({tensor.nnz} entries)"] = time.perf_counter() - t
    t = time.perf_counter()
    res = invariant_coefficients(system, x0=x0, parameter_values={}, omega=omega, order=order, sparse=True)
    times["invariant solve"] = time.perf_counter() - t
    total = sum(times.values())
    exact = -(omega**2 + 2) / (2 * omega * (2 * omega**2 + 1))
    print(f"\nn = {n} (N = {N} nodes), order = {order}, SYMPY_CACHE_SIZE = {os.environ.get('SYMPY_CACHE_SIZE', '1000 (default)')}")
    for key, val in times.items():
        print(f"  {key:<34s} {val:9.3f} s")
    print(f"  {'total':<34s} {total:9.3f} s   (target for n = 10000: < 10 s)")
    print(f"  N l1 = {res.l1 * N:.15f}   exact {exact:.15f}   rel. error {abs(res.l1 * N / exact - 1):.2e}")
    if order == 2:
        print(f"  N^2 Re c2 = {res.c2.real * N**2:.15f}   exact {-16 / 81:.15f}")
    d = res.diagnostics
    print(f"  eig residuals {d['eig_residual_q']:.1e} {d['eig_residual_p']:.1e}; cond(2iw-A) {d['cond_2']:.2e}; "
          f"cond(A) {d['cond_0']:.2e}")
    return times


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000])
    ap.add_argument("--order", type=int, default=1, choices=(1, 2))
    args = ap.parse_args(argv)
    for n in args.sizes:
        run(n, args.order)


if __name__ == "__main__":
    main()
