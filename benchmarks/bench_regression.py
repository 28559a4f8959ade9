"""Speed of the current tree against an earlier revision: the same workloads, interleaved, in one run.

Run:  ``python benchmarks/bench_regression.py [--base REV] [--repeat 5] [--only a_report,d_bruss]``

The base revision is checked out into a temporary ``git worktree`` (removed at the end).  Every
workload runs in a fresh interpreter (subprocess) with one tree first on ``PYTHONPATH``, base and
current interleaved (base, current, base, current, ... ``--repeat`` times each, after one untimed
round that writes both trees' bytecode caches and warms the file cache); the fastest run counts.
It prints, per workload, the fastest base time, the fastest current time and the ratio
current / base, with the spread of the current runs (median / fastest - 1) as a noise gauge.
Bytecode is cached for both trees in one temporary ``PYTHONPYCACHEPREFIX`` (``PYTHONDONTWRITEBYTECODE``
is dropped from the runs' environment: compiling every source on every start would be timed
otherwise), and BLAS runs single-threaded (``--blas-threads``; threaded BLAS on a loaded 2-core
machine makes the many small dense solves 5-10x slower at random).
The machine is shared and noisy: only the ratios of one run mean anything.  Every workload also
returns a check value (a coefficient, a point count, ...) and the two trees must agree on it, so
that both did the same work; a disagreement is printed.

Default base: ``6ff26ce`` (main just before ``ffe25df``, "Merge branch 'arch' (pipeline layout, ...)",
the first commit on main with the new layout; the layout move itself is ``78a860c``, the first
commit of that branch, and immutable results (``FrozenResult``) came after it in ``41b11fa``).
``6ff26ce`` is therefore the last state of main before the reshaping of the layout, the lazy
namespace and the immutable results, and it already has the speed work merged before it
(``8c9a2c4``, branch 'perf'), so the comparison isolates the reshaping.

The workloads (the inputs are the current tree's ``models/``, so both trees read the same files):

``a_report``   the main job, what ``normalform report models/flutter_rig.py`` computes, in-process:
               ``import normalform``, ``load_model``, ``build_report`` (Hopf search, order-3 normal
               form with its certificate and cross-check), ``to_dict`` and ``to_markdown``; import and
               compilation included (a report pays them), interpreter start-up excluded.
``a_cli``      the same as a command, ``normalform report models/flutter_rig.py``, wall time of the
               whole process (start-up included).
``a_nf3``      the rig's order-3 ``normal_form`` given its Hopf point, warm (kernels compiled by a
               warm-up call), fastest of 5 calls.
``b_nf5``      an order-5 ``normal_form`` of the Lorenz system (``models/lorenz.toml``, a small
               polynomial oracle), warm, fastest of 5.
``c_jets``     the core of ``bench_jets.py``: the Taylor expansion of f(x0 + y, p0 + mu) by jets
               (the centre manifold's ``_taylor``) of the rig at order 7 (k_a2, k_a3 symbolic) and of
               bench_jets' 4-state exp/log/tanh model at order 7, fastest of 5 (sum of the two).
``d_bruss``    a periodic-orbit branch of the Brusselator (``continue_from_hopf`` over B in (1, 3),
               NTST 40, NCOL 4, as ``bench_curves.py``), warm, fastest of 5.
``e_help``     ``normalform --help`` (``python -m normalform --help``), wall time of the process.
``e_numpy``    ``python -c "import numpy"``, the bare start-up reference (the same command in both
               trees: its ratio shows how far the noise alone moves a ratio).
``e_import``   ``python -c "import normalform"``.
``f_hopf``     result objects: 2000 HopfPoints of the rig built (``dataclasses.replace``, so every
               field goes through the constructor) and ``to_dict``-ed;
``f_to_dict``  ``to_dict`` of the Brusselator branch 50 times and of the rig's NormalForm 20 times.
``g_sweep``    the sweep's engine path, 20 samples over k_a on the rig (``sweep(..., quantities=
               "hopf,l1", scheduler="synchronous")``: Newton from the neighbour and an order-3 normal
               form per sample, so one HopfPoint and one NormalForm per sample), warm.

The workload code runs unchanged on both revisions: it uses the top-level ``normalform`` names
(``load_model``, ``hopf_point``, ``normal_form``, ``build_report``, ``System``, ``center_manifold``,
``continue_from_hopf``) and ``normalform.sweep.sweep``, which exist on both; the one private name
(``_taylor``) is imported with a try/except fallback (``normalform.manifold._center_manifold`` now,
``normalform.manifold`` before).  A workload a revision cannot run is shown as "failed" with the
error's last line.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_BASE = "6ff26ce"

# Runs in a fresh interpreter: ``worker.py WORKLOAD MODELS_DIR`` prints one JSON line
# {"seconds": ..., "check": ...}.  Written against names that exist on both revisions.
WORKER = r'''
import json, sys, time, warnings
warnings.simplefilter("ignore")
name, MODELS = sys.argv[1], sys.argv[2]


def best(fn, repeat):
    t_best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        t_best = min(t_best, time.perf_counter() - t)
    return t_best, out


def a_report():
    t = time.perf_counter()
    import normalform as nf
    rig = nf.load_model(MODELS + "/flutter_rig.py")
    rep = nf.build_report(rig)
    doc = json.loads(rep.to_json())  # Report.to_dict is new; to_json exists on both
    text = rep.to_markdown()
    dt = time.perf_counter() - t
    return dt, [round(doc["lyapunov"]["l1"]["value"], 9), len(text) > 0]


def a_nf3():
    import normalform as nf
    rig = nf.load_model(MODELS + "/flutter_rig.py")
    h = nf.hopf_point(rig)
    nf.normal_form(rig, 3, hopf=h)  # warm-up: compiles
    dt, res = best(lambda: nf.normal_form(rig, 3, hopf=h), 5)
    return dt, round(res.lyapunov_value(1), 9)


def b_nf5():
    import normalform as nf
    m = nf.load_model(MODELS + "/lorenz.toml")
    h = nf.hopf_point(m)
    nf.normal_form(m, 5, hopf=h)
    dt, res = best(lambda: nf.normal_form(m, 5, hopf=h), 5)
    return dt, [f"{res.lyapunov_value(1):.9g}", f"{res.lyapunov_value(2):.9g}"]


def _eight_terms(nf):
    import sympy as sp
    m = nf.System.from_equations(
        ["x1", "x2", "x3", "x4"],
        ["mu*x1 - 2*x2 + log(1 + x1*x3) + exp(x2*x4) - 1",
         "2*x1 + mu*x2 + tanh(x1 + x3)*x2 - log(1 + x2**2)",
         "-x3 + x1 + tanh(x1*x2) + exp(-x4)*x1*x3 + mu/3",
         "-2*x4 + x2 + log(1 + x3*x4)*exp(x1) + tanh(x2)**3"],
        {"mu": 0}, name="eight_terms", hopf={"parameter": "mu", "bracket": (-0.5, 0.5)})
    T = sp.Matrix([[2, 1, 0, 1], [1, 3, 1, 0], [0, 1, 2, 1], [1, 0, 1, 2]]) / 2
    return m.linear_transform(T, ["u1", "u2", "u3", "u4"])


def c_jets():
    import normalform as nf
    try:  # the layout since the reshaping
        import normalform.manifold._center_manifold as manifold
    except ImportError:  # before it: one module
        import normalform.manifold as manifold
    total, check = 0.0, []
    for system, order, symbolic in ((nf.load_model(MODELS + "/flutter_rig.py"), 7, "k_a2,k_a3"),
                                    (_eight_terms(nf), 7, None)):
        hopf = nf.hopf_point(system)
        seen, real = {}, manifold._taylor

        def spy(*args):
            seen["args"] = args
            return real(*args)

        manifold._taylor = spy
        try:
            nf.center_manifold(system, order, symbolic=symbolic, hopf=hopf, exact=False)
        finally:
            manifold._taylor = real
        args = seen["args"]
        dt, G = best(lambda: manifold._taylor(*args), 5)
        total += dt
        check.append(sum(len(s.terms) for g in G for s in g.values()))
    return total, check


def _bruss(nf):
    m = nf.load_model(MODELS + "/brusselator.toml")
    h = nf.hopf_point(m)
    nf.continue_from_hopf(m, h, window=(1.0, 3.0))  # warm-up: compiles
    return m, h


def d_bruss():
    import normalform as nf
    m, h = _bruss(nf)
    dt, b = best(lambda: nf.continue_from_hopf(m, h, window=(1.0, 3.0)), 5)
    return dt, [len(b), round(float(b.values[-1]), 9), round(float(b.periods[-1]), 6)]


def _results(nf):
    m, h = _bruss(nf)
    b = nf.continue_from_hopf(m, h, window=(1.0, 3.0))
    rig = nf.load_model(MODELS + "/flutter_rig.py")
    form = nf.normal_form(rig, 3)
    b.to_dict(), form.to_dict(), form.hopf.to_dict()  # warm-up
    return b, form


def f_hopf():
    import dataclasses
    import normalform as nf
    _, form = _results(nf)
    hr = form.hopf
    t = time.perf_counter()
    n = 0
    for k in range(2000):
        p = dataclasses.replace(hr, value=hr.value + 1e-9 * k)  # construction: every field frozen
        n += len(p.to_dict())
    return time.perf_counter() - t, n


def f_to_dict():
    import normalform as nf
    b, form = _results(nf)
    t = time.perf_counter()
    n = 0
    for _ in range(50):
        n += len(b.to_dict()["points"])
    for _ in range(20):
        n += len(form.to_dict())
    return time.perf_counter() - t, n


def g_sweep():
    import normalform as nf
    from normalform.sweep import sweep
    rig = MODELS + "/flutter_rig.py"
    sweep(rig, ["k_a=45:60:2"], quantities="hopf,l1", scheduler="synchronous")  # warm-up
    dt, df = best(lambda: sweep(rig, ["k_a=45:60:20"], quantities="hopf,l1", scheduler="synchronous"), 1)
    return dt, [round(float(v), 9) for v in df["l1"].iloc[[0, -1]]]


seconds, check = globals()[name]()
print("RESULT " + json.dumps({"seconds": seconds, "check": check}))
'''

# key, label, kind ("worker": timed inside the worker; "process": wall time of the command)
WORKLOADS = [
    ("a_report", "(a) rig report in-process (import+load+report)", "worker"),
    ("a_cli", "(a) normalform report models/flutter_rig.py", "process"),
    ("a_nf3", "(a) rig normal_form order 3, warm", "worker"),
    ("b_nf5", "(b) Lorenz normal_form order 5, warm", "worker"),
    ("c_jets", "(c) jet Taylor expansion (rig K=7 + 4-state K=7)", "worker"),
    ("d_bruss", "(d) Brusselator periodic-orbit branch, warm", "worker"),
    ("e_numpy", "(e) python -c 'import numpy' (reference)", "process"),
    ("e_import", "(e) python -c 'import normalform'", "process"),
    ("e_help", "(e) normalform --help", "process"),
    ("f_hopf", "(f) 2000 HopfPoints built and to_dict-ed", "worker"),
    ("f_to_dict", "(f) Branch.to_dict x50, NormalForm.to_dict x20", "worker"),
    ("g_sweep", "(g) sweep engine path, 20 samples, warm", "worker"),
]


def command(key: str, python: str, worker: Path, models: Path) -> list[str]:
    if key == "a_cli":
        return [python, "-m", "normalform", "report", str(models / "flutter_rig.py")]
    if key == "e_numpy":
        return [python, "-c", "import numpy"]
    if key == "e_import":
        return [python, "-c", "import normalform"]
    if key == "e_help":
        return [python, "-m", "normalform", "--help"]
    return [python, str(worker), key, str(models)]


def child_env(tree: Path, pycache: Path, blas_threads: int) -> dict:
    """The environment of a run: ``tree`` first on PYTHONPATH, bytecode cached (in ``pycache``, the same
    for both trees, so neither tree is written to and neither compiles its sources on every start),
    BLAS threads fixed."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(MPLBACKEND="Agg", PYTHONPATH=str(tree), PYTHONPYCACHEPREFIX=str(pycache))
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = str(blas_threads)
    return env


def run_once(key: str, kind: str, env: dict, tree: Path, python: str, worker: Path, models: Path):
    """(seconds, check) of one run in a fresh interpreter with ``tree`` first on PYTHONPATH."""
    argv = command(key, python, worker, models)
    t = time.perf_counter()
    out = subprocess.run(argv, capture_output=True, text=True, cwd=tree, env=env)
    wall = time.perf_counter() - t
    if kind == "process":
        if out.returncode != 0:
            raise RuntimeError((out.stderr.strip().splitlines() or [f"exit status {out.returncode}"])[-1])
        return wall, None
    for line in out.stdout.splitlines():
        if line.startswith("RESULT "):
            res = json.loads(line[len("RESULT "):])
            return res["seconds"], res["check"]
    raise RuntimeError((out.stderr.strip().splitlines() or [f"exit status {out.returncode}"])[-1])


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default=DEFAULT_BASE, help=f"git revision to compare with (default {DEFAULT_BASE}, "
                                                         "main before the reshaping of issue 16)")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per workload and tree (default 5)")
    ap.add_argument("--only", help="comma-separated workload keys (default all: "
                                   + ",".join(k for k, _, _ in WORKLOADS) + ")")
    ap.add_argument("--python", default=sys.executable, help="interpreter for both trees (default this one)")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="OPENBLAS/OMP/MKL_NUM_THREADS of the runs (default 1: on a loaded 2-core machine "
                         "threaded BLAS makes the small dense solves 5-10x slower at random)")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be at least 1")
    keys = [k for k, _, _ in WORKLOADS]
    chosen = keys if not args.only else [k.strip() for k in args.only.split(",")]
    unknown = sorted(set(chosen) - set(keys))
    if unknown:
        ap.error(f"unknown workload(s) {unknown}; choose from {keys}")
    workloads = [w for w in WORKLOADS if w[0] in chosen]
    try:
        base_sha = git("rev-parse", "--verify", f"{args.base}^{{commit}}")
    except subprocess.CalledProcessError:
        ap.error(f"--base {args.base!r} is not a revision of this repository")
    head = git("rev-parse", "--short", "HEAD")
    dirty = " + uncommitted changes" if git("status", "--porcelain", "--untracked-files=no") else ""
    models = ROOT / "models"

    tmp = Path(tempfile.mkdtemp(prefix="nf_bench_regression_"))
    base_tree = tmp / "base"
    worker = tmp / "worker.py"
    worker.write_text(WORKER)
    git("worktree", "add", "--detach", str(base_tree), base_sha)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit("bench_regression: terminated"))  # still remove the worktree
    trees = {"base": base_tree, "current": ROOT}
    envs = {t: child_env(tree, tmp / "pycache", args.blas_threads) for t, tree in trees.items()}
    times = {(k, t): [] for k, _, _ in workloads for t in trees}
    checks: dict = {}
    errors: dict = {}
    try:
        print(f"base {base_sha[:10]} ({git('log', '-1', '--format=%s', base_sha)[:70]})")
        print(f"current {head}{dirty} ({ROOT})")
        print(f"python {args.python}; {args.repeat} timed runs per workload and tree, interleaved, fastest counts; "
              f"BLAS threads {args.blas_threads}")
        for r in range(args.repeat + 1):  # round 0: untimed (bytecode caches, file cache)
            for key, _, kind in workloads:
                for tname, tree in trees.items():
                    if (key, tname) in errors:
                        continue
                    try:
                        sec, check = run_once(key, kind, envs[tname], tree, args.python, worker, models)
                    except RuntimeError as exc:
                        errors[(key, tname)] = str(exc)
                        continue
                    checks.setdefault(key, {})[tname] = check
                    if r:
                        times[(key, tname)].append(sec)
            print(f"  round {r}/{args.repeat} done" + (" (untimed: bytecode and file caches)" if r == 0 else ""),
                  file=sys.stderr, flush=True)
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT, capture_output=True)
        shutil.rmtree(tmp, ignore_errors=True)
        subprocess.run(["git", "worktree", "prune"], cwd=ROOT, capture_output=True)

    print()
    print(f"{'workload':56s} {'base s':>8s} {'current s':>9s} {'cur/base':>8s} {'noise':>6s}  check")
    for key, label, kind in workloads:
        cells = []
        for tname in trees:
            if (key, tname) in errors:
                cells.append(None)
            else:
                cells.append(min(times[(key, tname)]))
        b, c = cells
        bs = f"{b:8.3f}" if b is not None else f"{'failed':>8s}"
        cs = f"{c:9.3f}" if c is not None else f"{'failed':>9s}"
        ratio = f"{c / b:8.2f}" if b and c else f"{'-':>8s}"
        cur = times[(key, "current")]
        noise = f"{statistics.median(cur) / min(cur) - 1:6.0%}" if cur else f"{'-':>6s}"
        ch = checks.get(key, {})
        if kind == "process":
            agree = ""
        elif len(ch) == 2:
            agree = "same" if ch["base"] == ch["current"] else f"DIFFER: base {ch['base']} current {ch['current']}"
        else:
            agree = ""
        print(f"{label:56s} {bs} {cs} {ratio} {noise}  {agree}")
    for (key, tname), msg in errors.items():
        print(f"  {key} failed on {tname}: {msg}")
    print("\nratio > 1: the current tree is slower. noise: median/fastest - 1 of the current runs.")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
