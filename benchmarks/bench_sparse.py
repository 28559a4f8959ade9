"""Benchmark: numeric l1 of the sparse 1-D Brusselator (finite differences), no SymPy at all.

    python benchmarks/bench_sparse.py                      # n = 1000, 2000, 5000, 10000, 20000
    python benchmarks/bench_sparse.py --sizes 1000 10000 --repeat 3

Model (n = 2N states: u and v at N grid points, mirror Neumann boundary conditions,
A = 2, B = B_c = 1 + A^2 = 5, Du = 1, Dv = 1/2, domain length 10, h = 10/(N - 1)):

    u_i' = A - (B + 1) u_i + u_i^2 v_i + Du (L u)_i,   v_i' = B u_i - u_i^2 v_i + Dv (L v)_i.

With Du >= Dv every non-uniform Fourier mode is damped at B_c, so the uniform mode is the
critical one, omega = A, and for q = q0 (x) 1/sqrt(N) the ODE value l1 = -(A^2+2)/(2A(2A^2+1))
= -1/6 becomes N l1 = -1/6 (c1 scales by 1/N).

The run uses ``numeric_lyapunov(model, x0=x0, omega_guess=1.9)`` (shift-invert ARPACK finds
omega): time split into the eigenvector stage (Jacobian, eigs, bordered LU), the forms
(evaluations of f on circles) and the solves (splu of 2 i omega - A and A, condition
estimates).  The best of ``--repeat`` runs is printed, with time/n.

BLAS threads: unless already set, OPENBLAS_NUM_THREADS / OMP_NUM_THREADS / MKL_NUM_THREADS
are set to 1 before NumPy is imported (``--blas-threads`` changes it).  On this shared
2-core machine multi-threaded BLAS inside ARPACK (``znaupd``) costs 5-20x in contention;
the sparse work itself is single-threaded SuperLU.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

if __name__ == "__main__":
    _threads = "1"
    if "--blas-threads" in sys.argv:
        _threads = sys.argv[sys.argv.index("--blas-threads") + 1]
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, _threads)

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import scipy.sparse as sps  # noqa: E402

from normalform.forms import numeric_lyapunov  # noqa: E402
from normalform.model import NumericModel  # noqa: E402


def brusselator_1d(N: int, A: float = 2.0, Du: float = 1.0, Dv: float = 0.5, length: float = 10.0):
    """A hand-written NumPy 1-D Brusselator: (model, x0 at B = B_c, omega)."""
    h = length / (N - 1)
    main = np.full(N, -2.0)
    upper = np.ones(N - 1)
    lower = np.ones(N - 1)
    upper[0] = 2.0  # mirror Neumann: ghost w_{-1} = w_1
    lower[-1] = 2.0  # ghost w_N = w_{N-2}
    L = sps.diags([lower, main, upper], [-1, 0, 1], format="csr") / h**2

    def f(x, p):
        a, b, du, dv = p
        u, v = x[:N], x[N:]
        u2v = u * u * v
        return np.concatenate([a - (b + 1) * u + u2v + du * (L @ u), b * u - u2v + dv * (L @ v)], axis=0)

    def jacobian(x, p):
        a, b, du, dv = p
        u, v = x[:N], x[N:]
        J11 = sps.diags(-(b + 1) + 2 * u * v) + du * L
        J12 = sps.diags(u * u)
        J21 = sps.diags(b - 2 * u * v)
        J22 = sps.diags(-u * u) + dv * L
        return sps.bmat([[J11, J12], [J21, J22]], format="csc")

    B = 1 + A**2
    model = NumericModel(f, jacobian, 2 * N, name=f"brusselator1d_{N}",
                         parameters={"A": A, "B": B, "Du": Du, "Dv": Dv})
    x0 = np.r_[np.full(N, A), np.full(N, B / A)]
    return model, x0, A


def run(n: int, repeat: int) -> dict[str, float]:
    N = n // 2
    model, x0, a = brusselator_1d(N)
    best = None
    for _ in range(repeat):
        res = numeric_lyapunov(model, x0=x0, omega_guess=0.95 * a)
        if best is None or res.timings["total"] < best.timings["total"]:
            best = res
    t = best.timings
    exact = -(a**2 + 2) / (2 * a * (2 * a**2 + 1))
    d = best.diagnostics
    print(f"n = {n:6d}  total {t['total']:7.3f} s  (eig {t['eigenvectors']:6.3f}, forms {t['forms']:6.3f}, "
          f"solves {t['solves']:6.3f})  time/n = {1e6 * t['total'] / n:6.2f} us   "
          f"N l1 = {best.l1 * N:.15f} (exact {exact:.15f}, rel. err {abs(best.l1 * N / exact - 1):.1e}; "
          f"c1_radius_error {d['c1_radius_error']:.1e}, |Re lambda| {d['re_lambda']:.1e}, cond(A) {d['cond_0']:.1e}, "
          f"{int(d['f_evaluations'])} f evals)")
    return dict(t)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 5000, 10000, 20000])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--blas-threads", default="1", help="BLAS threads (set before NumPy is imported)")
    args = ap.parse_args(argv)
    print("numeric l1 of the 1-D Brusselator (A = 2, B = B_c = 5), hand-written numpy f and sparse Jacobian; "
          f"OPENBLAS_NUM_THREADS = {os.environ.get('OPENBLAS_NUM_THREADS', 'unset')}")
    rows = {n: run(n, args.repeat) for n in args.sizes}
    ns = sorted(rows)
    if len(ns) > 1:
        slope = np.polyfit(np.log(ns), np.log([rows[k]["total"] for k in ns]), 1)[0]
        print(f"log-log slope of total time vs n: {slope:.2f} (1 = linear); target n = 10000 under 10 s")


if __name__ == "__main__":
    main()
