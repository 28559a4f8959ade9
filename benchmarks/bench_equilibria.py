"""Benchmark: locating Hopf points by equilibrium continuation (normalform.equilibria).

    python benchmarks/bench_equilibria.py                        # N = 100, 1000, 5000, 10000 nodes
    python benchmarks/bench_equilibria.py --nodes 100 1000 --repeat 3
    python benchmarks/bench_equilibria.py --auto-python /path/to/venv/bin/python   # AUTO-07p side by side

1. **Large numeric model.** The 1-D Brusselator on N nodes (``normalform.oracles.brusselator_1d_numeric``:
   NumPy f, sparse Jacobian, Neumann ends, A = 2, Du = 1, Dv = 1/2, length 10; n = 2N states) is
   continued in B from B = 4 (equilibrium guess u = v = 2, not the equilibrium) over [4, 5.1]: sparse LU
   in the corrector, shift-invert ARPACK (8 eigenvalues nearest 0) at every point, and Newton on the
   minimally augmented Hopf system at the crossing.  Nothing is handed over: the Hopf point
   B = 1 + A^2 = 5, omega = A = 2 is found, then ``numeric_lyapunov`` is called on it (N l1 = -1/6).
   Printed: total time (split into continuation, eigenvalues, location), points, sparse factorisations,
   the errors against the closed form, and the time of ``numeric_lyapunov`` on the result.
2. **The same model as a SymPy System** at N = 100 (``normalform.oracles.brusselator_1d``, dense path:
   exact derivative tensors, dense eig): compile time and continuation time.
3. **Small models**: the CSTR's S-shaped branch (two folds and a Hopf point, against closed forms) and
   the flutter rig's Hopf search (origin branch).
4. **AUTO-07p** (optional, not a dependency): with ``--auto-python`` pointing at a Python that has the
   PyPI package ``bifpy`` (needs ``gfortran``: ``apt-get install -y gfortran``, then ``pip install bifpy``
   in a separate venv), the same Brusselator (N = 100 by default) is continued in AUTO from the same
   start (dsmax 0.05) to its first HB label, in the same run; code generation, gfortran and the AUTO
   executable are timed separately (``_auto_script``); ``--auto-jacobian`` uses bifpy's analytic Jacobian.

BLAS threads: unless already set, OPENBLAS_NUM_THREADS / OMP_NUM_THREADS / MKL_NUM_THREADS are set to 1
before NumPy is imported (as in bench_sparse.py: ARPACK with threaded BLAS contends on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

if __name__ == "__main__":
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

import normalform as nf  # noqa: E402
from normalform.equilibria import continue_equilibria  # noqa: E402
from normalform.forms import numeric_lyapunov  # noqa: E402
from normalform.oracles import brusselator_1d, brusselator_1d_numeric  # noqa: E402


def bench_numeric(N: int, repeat: int) -> dict:
    model = brusselator_1d_numeric(N, b=4.0)
    guess = np.full(2 * N, 2.0)
    best = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        br = continue_equilibria(model, "B", (4.0, 5.1), guess=guess)
        t = time.perf_counter() - t0
        if best is None or t < best[0]:
            best = (t, br)
    t, br = best
    d = br.diagnostics
    (h,) = br.hopf_points
    t0 = time.perf_counter()
    ly = numeric_lyapunov(model, x0=h.state, parameter_values=h.parameter_values, omega=h.omega)
    t_ly = time.perf_counter() - t0
    print(f"N = {N:6d} (n = {2 * N:6d})  Hopf located in {t:7.3f} s  (continuation {d['time_continuation']:6.3f}, "
          f"eigenvalues {d['time_eigenvalues']:6.3f}, location {d['time_special_points']:6.3f})  "
          f"{len(br):3d} points, {d['factorisations']:4d} LU;  |B_H - 5| = {abs(h.value - 5):.1e}, "
          f"|omega - 2| = {abs(h.omega - 2):.1e};  numeric_lyapunov {t_ly:6.3f} s, N l1 = {ly.l1 * N:.12f} "
          f"(exact {-1 / 6:.12f})")
    return {"N": N, "time": t, "points": len(br), "lyapunov_time": t_ly}


def bench_system(N: int) -> None:
    t0 = time.perf_counter()
    system, _, _ = brusselator_1d(N)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    nf.equilibria._branch._DenseBackend(system, 1, nf.equilibria.parameter_vector(system)).fx(np.full(2 * N, 2.0), 4.0)
    nf.model.system_kernels(system).derivative(2)
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    br = continue_equilibria(system, "B", (4.0, 5.1), parameter_values={"B": 4}, guess=np.full(2 * N, 2.0))
    t = time.perf_counter() - t0
    (h,) = br.hopf_points
    print(f"System N = {N} (n = {2 * N}, dense path): build {t_build:.2f} s, compile {t_compile:.2f} s, "
          f"continuation + location {t:.2f} s ({len(br)} points), |B_H - 5| = {abs(h.value - 5):.1e}")


def bench_small(repeat: int) -> None:
    cstr = nf.load_model(ROOT / "models" / "cstr.toml")
    rig = nf.load_model(ROOT / "models" / "flutter_rig.py")
    continue_equilibria(cstr)  # compile
    nf.hopf_points(rig)
    c = 3 / 14
    da = lambda x2: c * x2 * math.exp(-x2) / (1 - c * x2)  # noqa: E731
    folds = [da((1 + s * math.sqrt(1 - 4 * c)) / (2 * c)) for s in (-1, 1)]
    for label, fn in (("CSTR branch (continue_equilibria, Da in [0.05, 0.2])", lambda: continue_equilibria(cstr)),
                      ("flutter rig Hopf search (hopf_points, U in the model's bracket)", lambda: nf.hopf_points(rig)),
                      ("flutter rig equilibrium branch (continue_equilibria)", lambda: continue_equilibria(rig))):
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            ts.append(time.perf_counter() - t0)
        extra = ""
        if label.startswith("CSTR"):
            lps = sorted(s.value for s in out.of_type("LP"))
            extra = (f"{len(out)} points, LP errors {abs(lps[0] - folds[1]):.1e} {abs(lps[1] - folds[0]):.1e}, "
                     f"{len(out.of_type('H'))} H")
        elif isinstance(out, list):
            extra = f"U_H = {out[0].value:.10f}"
        else:
            extra = f"{len(out)} points, {len(out.hopf_points)} H"
        print(f"{label}: best {min(ts) * 1e3:7.1f} ms of {repeat}; {extra}")


def _auto_script(N: int, analytic_jacobian: bool) -> str:
    """AUTO-07p through bifpy (transpiled to Fortran): the same N-node Brusselator, from B = 4, to its
    first HB label; the time of the generated code's compilation, linking and of the AUTO executable
    itself are reported separately (by timing bifpy's subprocess calls)."""
    jac = "1" if analytic_jacobian else "0"
    extra = ", jac=auto.AUTO_JACOBIAN" if analytic_jacobian else ""
    return textwrap.dedent(f"""
        import json, time
        from bifpy import auto
        import bifpy.auto._process as _proc
        phases = []
        _run = _proc.subprocess.run
        def timed(cmd, *a, **k):
            t0 = time.perf_counter()
            out = _run(cmd, *a, **k)
            phases.append(("gfortran" if cmd[0] == "gfortran" else "auto", time.perf_counter() - t0))
            return out
        _proc.subprocess.run = timed
        N = {N}
        h = 10.0 / (N - 1)
        def rhs(u, par):
            A, B, Du, Dv = par[0], par[1], par[2], par[3]
            out = [0.0] * (2 * N)
            for i in range(N):
                l = 1 if i == 0 else i - 1
                r = N - 2 if i == N - 1 else i + 1
                x, y = u[i], u[N + i]
                out[i] = A - (B + 1) * x + x * x * y + Du * (u[l] - 2 * x + u[r]) / h**2
                out[N + i] = B * x - x * x * y + Dv * (u[N + l] - 2 * y + u[N + r]) / h**2
            return out
        def stpnt(u, par, t):  # AUTO starts from a solution: the equilibrium u = 2, v = B/A = 2 at B = 4
            for i in range(N):
                u[i] = 2.0
                u[N + i] = 2.0
            par[0], par[1], par[2], par[3] = 2.0, 4.0, 1.0, 0.5
        settings = dict(ips=auto.IPS_EQUILIBRIUM, ndim=2 * N, npar=4, nmx=400, ilp=1, isp=1, ds=0.02,
                        dsmin=1e-6, dsmax=0.05, rl0=4.0, rl1=5.1, a0=-1e300, a1=1e300, epsl=1e-7, epsu=1e-7,
                        epss=1e-5, jac={jac})
        t0 = time.perf_counter()
        res = auto.run(rhs, stpnt, settings, icu=[2], stop=["HB1"], transpile=True{extra})
        t = time.perf_counter() - t0
        hb = [p.parameters[0] for b in res.branches for p in b.points if p.point_type.name == "HOPF_BIFURCATION"]
        print(json.dumps({{"time": t, "phases": phases, "hb": hb,
                          "points": sum(len(b.points) for b in res.branches)}}))
    """)


def bench_auto(python: str, N: int, analytic_jacobian: bool) -> None:
    """Run AUTO-07p (bifpy) in another interpreter; prints its times, or why it could not run."""
    try:
        out = subprocess.run([python, "-c", _auto_script(N, analytic_jacobian)], capture_output=True, text=True,
                             timeout=3600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        print(f"AUTO-07p (bifpy) did not run: {exc}")
        return
    if out.returncode != 0:
        print("AUTO-07p (bifpy) did not run:", (out.stderr or out.stdout).strip().splitlines()[-1:])
        return
    doc = json.loads(out.stdout.strip().splitlines()[-1])
    comp = sum(t for k, t in doc["phases"] if k == "gfortran")
    run = sum(t for k, t in doc["phases"] if k == "auto")
    jac = "analytic (AUTO_JACOBIAN)" if analytic_jacobian else "finite differences (JAC = 0)"
    print(f"AUTO-07p (bifpy, transpiled, Jacobian {jac}) N = {N}: HB at B = {doc['hb']} after {doc['points']} "
          f"points; total {doc['time']:.2f} s = code generation {doc['time'] - comp - run:.2f} + gfortran "
          f"{comp:.2f} + AUTO executable {run:.2f} s")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nodes", type=int, nargs="+", default=[100, 1000, 5000, 10000])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--system-nodes", type=int, default=100, help="N of the SymPy-System run (0 skips it)")
    ap.add_argument("--auto-python", help="a Python with bifpy installed: run AUTO-07p side by side")
    ap.add_argument("--auto-nodes", type=int, default=100)
    ap.add_argument("--auto-jacobian", action="store_true", help="AUTO with bifpy's analytic AUTO_JACOBIAN")
    args = ap.parse_args(argv)
    print("Hopf point of the 1-D Brusselator located by equilibrium continuation from B = 4 "
          f"(OPENBLAS_NUM_THREADS = {os.environ.get('OPENBLAS_NUM_THREADS', 'unset')})")
    rows = [bench_numeric(N, args.repeat) for N in args.nodes]
    if len(rows) > 1:
        slope = np.polyfit(np.log([r["N"] for r in rows]), np.log([r["time"] for r in rows]), 1)[0]
        print(f"log-log slope of the location time vs N: {slope:.2f} (1 = linear)")
    if args.system_nodes:
        bench_system(args.system_nodes)
    bench_small(max(args.repeat, 3))
    if args.auto_python:
        bench_auto(args.auto_python, args.auto_nodes, args.auto_jacobian)


if __name__ == "__main__":
    main()
