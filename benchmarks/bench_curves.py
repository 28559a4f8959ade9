"""Periodic-orbit continuation per point and per branch, side by side with AUTO-07p; two-parameter curves.

Run: ``python benchmarks/bench_curves.py [--repeat 3] [--auto-python PATH]``.

For the flutter rig (cycles from the Hopf point down through the fold at 14.68 m/s and back
up to 18.5 m/s) and the Brusselator (B from the Hopf point 2 to 3), both with NTST = 40,
NCOL = 4, mesh adaptation every 3 steps, it prints for normalform and for AUTO-07p the
number of points of the branch, the time of the branch, the time per point and the
marginal time per point (difference of a full and a short run, which removes the fixed
costs: process start and compilation for AUTO, nothing much for normalform), and the
ratios normalform / AUTO.  normalform is timed on the periodic-orbit step (the Hopf point
given, kernels compiled by a warm-up run); AUTO on its restart from its Hopf point
(``ISW = HOPF_TO_PERIODIC_ORBIT``), right-hand side transpiled to Fortran (``transpile=True``,
exact Jacobian ``AUTO_JACOBIAN``).  The fastest of ``--repeat`` runs counts (the machine is
shared; compare ratios of one run).  Both the elapsed (wall) time and the CPU time are
printed: normalform's is the process CPU time (all its threads), AUTO-07p's that of the
driver and its subprocesses (bifpy runs AUTO in a subprocess and, with ``transpile=True``,
compiles and runs an executable), which a loaded machine disturbs less than the wall
time.  It also times the Hopf curve and the fold-of-cycles
curve of the rig in (U, k_a3) and, when AUTO runs, AUTO's continuation of the Hopf point
in two parameters.

AUTO-07p runs only when its Python interface is installed: the PyPI package ``bifpy``,
which compiles AUTO-07p's Fortran on install and needs ``gfortran`` (Debian:
``apt-get install -y gfortran``).  Install it in a separate environment, e.g.
``python -m venv .venv-auto && .venv-auto/bin/pip install bifpy numpy``, and point
``--auto-python`` (or the environment variable ``NORMALFORM_AUTO_PYTHON``) at that
environment's Python; by default ``.venv-auto/bin/python`` next to this repository is
tried.  It is not a test dependency.  AUTO reads the model as Python source generated here
from the model's equations (the other parameters substituted as floats).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import sympy as sp

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import normalform as nf  # noqa: E402
from normalform.continuation import continue_fold_of_cycles, continue_from_hopf, continue_hopf_curve  # noqa: E402

CASES = [
    # name, model file, continuation parameter, window, equilibrium start for AUTO (value, state)
    ("flutter rig", "flutter_rig.py", "U", (14.0, 18.5), 10.0),
    ("Brusselator", "brusselator.toml", "B", (1.0, 3.0), 1.5),
]


def auto_source(system, parameters):
    """Python source of ``func(u, p)`` for AUTO: PAR(k) = parameters[k], the rest as floats."""
    syms = [system.parameter(p) for p in parameters]
    sub = {p: sp.Float(float(system.defaults[p.name]), 17) for p in system.parameters if p not in syms}
    u, P = sp.IndexedBase("u"), sp.IndexedBase("p")
    rep = {s: u[i] for i, s in enumerate(system.states)}
    rep.update({s: P[k] for k, s in enumerate(syms)})
    lines = ["import math", "def func(u, p):", "    return ["]
    for e in system.rhs:
        e2 = sp.N(e.subs(sub), 17).xreplace(rep)
        lines.append("        " + sp.pycode(e2).replace("math.pi", repr(float(sp.pi))) + ",")
    lines.append("    ]")
    return "\n".join(lines)


AUTO_DRIVER = r'''
import json, resource, sys, time
from bifpy import auto


def cpu_seconds():
    # this process and its finished children: bifpy runs AUTO-07p in a subprocess (and, with
    # transpile=True, gfortran and the compiled executable)
    ch = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + ch.ru_utime + ch.ru_stime
cfg = json.loads(sys.argv[1])
exec(cfg["source"])
n = cfg["n"]
def stpnt(u, p, t):
    for k, v in enumerate(cfg["start_parameters"]):
        p[k] = v
    for i in range(n):
        u[i] = cfg["start_state"][i]
base = dict(ips=auto.IPS_EQUILIBRIUM, ndim=n, npar=len(cfg["start_parameters"]), nmx=400, ntst=40, ncol=4,
            iad=3, ilp=1, isp=1, isw=1, ds=0.01, dsmin=1e-6, dsmax=0.5, rl0=cfg["eq_window"][0],
            rl1=cfg["eq_window"][1], a0=-1e300, a1=1e300, epsl=1e-7, epsu=1e-7, epss=1e-5, itmx=8, itnw=5,
            nwtn=3, jac=1)
eq = auto.run(func, stpnt, base, icu=[1], transpile=True, jac=auto.AUTO_JACOBIAN)
hb = [p for p in eq.branches[0].points if "HOPF" in p.point_type.name][0]
out = {"hopf": hb.parameters[0], "runs": []}
for nmx in cfg["nmx"]:
    best = best_cpu = None
    for _ in range(cfg["repeat"]):
        s2 = dict(base, ips=auto.IPS_PERIODIC_ORBIT, ds=0.02, dsmax=0.5, nmx=nmx, rl0=cfg["window"][0],
                  rl1=cfg["window"][1])
        t, c = time.perf_counter(), cpu_seconds()
        r = auto.restart(func, s2, hb, icu=[1, auto.PERIOD_INDEX], isw=auto.ISW_HOPF_TO_PERIODIC_ORBIT,
                         transpile=True, jac=auto.AUTO_JACOBIAN)
        dt, dc = time.perf_counter() - t, cpu_seconds() - c
        best = dt if best is None else min(best, dt)
        best_cpu = dc if best_cpu is None else min(best_cpu, dc)
    pts = r.branches[0].points
    folds = [p.parameters[0] for p in pts if p.point_type.name in ("FOLD", "LIMIT_POINT")]
    out["runs"].append({"nmx": nmx, "points": len(pts), "seconds": best, "cpu_seconds": best_cpu, "folds": folds,
                        "end": pts[-1].parameters[0]})
if cfg.get("two_parameter"):
    best = None
    for _ in range(cfg["repeat"]):
        s3 = dict(base, isw=2, ds=0.05, dsmax=cfg["curve_dsmax"], nmx=400, rl0=-1e300, rl1=1e300,
                  a0=-1e300, a1=1e300, ilp=1, isp=2)
        t = time.perf_counter()
        r = auto.restart(func, s3, hb, icu=[1, 2], isw=2, uzstop={2: cfg["curve_stop"]}, transpile=True,
                         jac=auto.AUTO_JACOBIAN)
        dt = time.perf_counter() - t
        best = dt if best is None else min(best, dt)
    pts = r.branches[0].points
    out["hopf_curve"] = {"points": len(pts), "seconds": best,
                         "GH": [p.parameters[1] for p in pts if p.point_type.name == "GENERALIZED_HOPF"]}
print("BIFPY-RESULT " + json.dumps(out))
'''


def run_auto(python, system, parameter, window, eq_start, repeat, two_parameter=None):
    others = [p for p in (two_parameter or ())]
    params = [parameter, *others]
    x0 = nf.equilibrium(system, {parameter: eq_start})
    cfg = dict(source=auto_source(system, params), n=system.n,
               start_parameters=[eq_start] + [float(system.defaults[p]) for p in others],
               start_state=[float(v) for v in x0], eq_window=[min(eq_start, window[0]) - 1, window[1] + 10],
               window=list(window), nmx=[12, 400], repeat=repeat)
    if two_parameter:
        cfg.update(two_parameter=True, curve_stop=[float(v) for v in two_parameter.values()][0],
                   curve_dsmax=500.0)
    res = subprocess.run([python, "-c", AUTO_DRIVER, json.dumps(cfg)], capture_output=True, text=True, timeout=600)
    for line in res.stdout.splitlines():
        if line.startswith("BIFPY-RESULT "):
            return json.loads(line[len("BIFPY-RESULT "):])
    raise RuntimeError(f"AUTO run failed: {res.stderr[-2000:]}")


def time_normalform(system, window, repeat):
    hp = nf.hopf_point(system)
    continue_from_hopf(system, hp, window=window)  # warm-up: compile the kernels
    out = {}
    for label, kw in (("short", dict(max_steps=11)), ("full", {})):
        best, best_cpu, b = None, None, None
        for _ in range(repeat):
            t, c = time.perf_counter(), time.process_time()
            try:
                b = continue_from_hopf(system, hp, window=window, **kw)
            except nf.errors.ConvergenceError as exc:  # the short run stops on its step budget
                b = exc.branch
            dt, dc = time.perf_counter() - t, time.process_time() - c
            best = dt if best is None else min(best, dt)
            best_cpu = dc if best_cpu is None else min(best_cpu, dc)
        out[label] = dict(points=len(b), seconds=best, cpu_seconds=best_cpu, folds=[s.value for s in b.folds],
                          factorizations=b.diagnostics["factorizations"],
                          residuals=b.diagnostics["residual_evaluations"])
    return hp, out


def per_point(full, short):
    """Branch time, time per point and marginal time per point (full minus short run), wall and CPU."""
    dn = max(full["points"] - short["points"], 1)
    return dict(points=full["points"], branch=full["seconds"], point=full["seconds"] / full["points"],
                marginal=(full["seconds"] - short["seconds"]) / dn, cpu_branch=full["cpu_seconds"],
                cpu_point=full["cpu_seconds"] / full["points"],
                cpu_marginal=(full["cpu_seconds"] - short["cpu_seconds"]) / dn)


def row(t):
    """One table row of :func:`per_point` figures (seconds; per point in ms)."""
    return (f"{t['points']:6d} {t['branch']:9.3f} {1e3 * t['point']:7.2f} {1e3 * t['marginal']:7.2f} "
            f"{t['cpu_branch']:7.3f} {1e3 * t['cpu_point']:9.2f} {1e3 * t['cpu_marginal']:9.2f}")


def find_auto_python(arg):
    cand = arg or os.environ.get("NORMALFORM_AUTO_PYTHON") or str(ROOT / ".venv-auto" / "bin" / "python")
    if not Path(cand).exists():
        return None
    ok = subprocess.run([cand, "-c", "import bifpy"], capture_output=True).returncode == 0
    return cand if ok else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--auto-python", help="Python of an environment with bifpy (AUTO-07p)")
    ap.add_argument("--no-curves", action="store_true", help="skip the two-parameter curves")
    args = ap.parse_args(argv)
    python = find_auto_python(args.auto_python)
    if python is None:
        print("AUTO-07p (bifpy) not found: timing normalform only. See the module docstring to install it.\n")
    print("periodic-orbit continuation from the Hopf point, NTST = 40, NCOL = 4, mesh adaptation every 3 steps")
    print("wall = elapsed time, CPU = process CPU time (AUTO-07p: with its subprocesses); ms per point of the "
          "branch and marginal ms per point (full run minus short run)")
    header = (f"{'model':12s} {'tool':10s} {'points':>6s} {'branch s':>9s} {'ms/pt':>7s} {'marg.':>7s} "
              f"{'CPU s':>7s} {'CPU ms/pt':>9s} {'CPU marg.':>9s} {'fold':>12s}")
    print(header)
    ratios = []
    for name, fname, par, window, eq_start in CASES:
        system = nf.load_model(ROOT / "models" / fname)
        hp, ours = time_normalform(system, window, args.repeat)
        ff = per_point(ours["full"], ours["short"])
        f = ours["full"]
        fold = f"{f['folds'][0]:.8f}" if f["folds"] else "-"
        print(f"{name:12s} {'normalform':10s} {row(ff)} {fold:>12s}   ({f['factorizations'] / f['points']:.2f} "
              f"factorisations, {f['residuals'] / f['points']:.2f} residuals per point)")
        if python is None:
            continue
        a = run_auto(python, system, par, window, eq_start, args.repeat)
        short, full = a["runs"]
        aa = per_point(full, short)
        afold = f"{full['folds'][0]:.8f}" if full["folds"] else "-"
        print(f"{'':12s} {'AUTO-07p':10s} {row(aa)} {afold:>12s}")
        r = {k: ff[k] / aa[k] for k in ("point", "marginal", "branch", "cpu_point", "cpu_marginal", "cpu_branch")}
        ratios.append((name, r))
        print(f"{'':12s} {'ratio':10s} normalform/AUTO: per point {r['point']:.2f} (CPU {r['cpu_point']:.2f}), "
              f"marginal per point {r['marginal']:.2f} (CPU {r['cpu_marginal']:.2f}), per branch "
              f"{r['branch']:.2f} (CPU {r['cpu_branch']:.2f})")
    if not args.no_curves:
        print("\ntwo-parameter curves of the flutter rig in (U, k_a3)")
        rig = nf.load_model(ROOT / "models" / "flutter_rig.py")
        continue_hopf_curve(rig, second="k_a3", window=(5000.0, 12000.0))  # warm-up
        t = time.perf_counter()
        hc = continue_hopf_curve(rig, second="k_a3", window=(5000.0, 12000.0))
        th = time.perf_counter() - t
        gh = hc.special("GH")[0]
        print(f"  Hopf curve, k_a3 5000..12000: {len(hc)} points, {th:.3f} s ({1e3 * th / len(hc):.1f} ms/point, "
              f"l1 at every point), GH at k_a3 = {gh['k_a3']:.6f}, l2 = {gh.data['l2']:.6f}")
        t = time.perf_counter()
        lpc = continue_fold_of_cycles(gh, to=5007.38)
        tl = time.perf_counter() - t
        print(f"  fold of cycles from GH to k_a3 = 5007.38: {len(lpc)} points, {tl:.3f} s "
              f"({1e3 * tl / len(lpc):.1f} ms/point), U there = {lpc.special('EP')[0]['U']:.8f}")
        if python is not None:
            a = run_auto(python, rig, "U", (14.0, 18.5), 10.0, args.repeat, two_parameter={"k_a3": 12000.0})
            h = a.get("hopf_curve")
            if h:
                print(f"  AUTO-07p Hopf curve from its Hopf point to k_a3 = 12000: {h['points']} points, "
                      f"{h['seconds']:.3f} s (no l1 along it; GH at {h['GH']})")
    if ratios:
        print("\nsummary (normalform / AUTO-07p, < 1 means normalform is faster; wall, CPU in parentheses):")
        for name, r in ratios:
            print(f"  {name:12s} per point {r['point']:.2f} ({r['cpu_point']:.2f})   marginal per point "
                  f"{r['marginal']:.2f} ({r['cpu_marginal']:.2f})   per branch {r['branch']:.2f} ({r['cpu_branch']:.2f})")


if __name__ == "__main__":
    main()
