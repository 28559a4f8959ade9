"""Time per continuation step (NTST = 40, NCOL = 4) for the flutter rig and for chains of
n = 2, 6, 20 states.  Run: ``python benchmarks/bench_continuation.py``.

A step is one accepted point: predictor, Newton corrector (sparse LU per iteration),
tangent, Floquet multipliers from the collocation blocks, amplitudes, test functions and,
every third step, mesh adaptation.  Compile time of the kernels is excluded (warm-up run).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import normalform as nf  # noqa: E402
from normalform import System  # noqa: E402
from normalform.continuation import continue_from_hopf  # noqa: E402
from normalform.equilibria import hopf_points  # noqa: E402


def oscillator_chain(m: int) -> System:
    """m coupled modified van der Pol oscillators (n = 2m states); only the first loses damping."""
    states, rhs = [], []
    for i in range(m):
        states += [f"x{i}", f"v{i}"]
    for i in range(m):
        d = "0" if i == 0 else "1/5"
        om2 = f"{(1 + 0.1 * i) ** 2}"
        left = f"x{i - 1}" if i > 0 else "0"
        right = f"x{i + 1}" if i < m - 1 else "0"
        rhs += [f"v{i}", f"(mu - {d} - x{i}**2)*v{i} - {om2}*x{i} + k*({left} - 2*x{i} + {right})"]
    return System.from_equations(states, rhs, {"mu": 0, "k": "1/10"}, name=f"chain{m}")


def bench(system, hp, steps=30, **kw):
    kw.setdefault("ntst", 40)
    kw.setdefault("ncol", 4)
    continue_from_hopf(system, hp, max_steps=3, **kw)  # warm-up: compile kernels
    t0 = time.perf_counter()
    b = continue_from_hopf(system, hp, max_steps=steps, **kw)
    dt = time.perf_counter() - t0
    it = b.diagnostics["newton_iterations"][1:]
    return dt / (len(b) - 1), float(np.mean(it)), b.diagnostics["factorizations"], len(b) - 1


def main():
    rows = []
    fl = nf.load_model(ROOT / "models" / "flutter_rig.py")
    rows.append(("flutter rig", fl.n, *bench(fl, None)))
    for m in (1, 3, 10):
        s = oscillator_chain(m)
        hp = hopf_points(s, "mu", (-0.3, 0.3), guess=np.zeros(s.n))[0]
        rows.append(("oscillator chain", s.n, *bench(s, hp, ds_max=0.2)))
    print("time per continuation step, NTST = 40, NCOL = 4 (unknowns n*(40*4+1)+2)")
    print(f"{'system':18s} {'n':>3s} {'unknowns':>8s} {'ms/step':>9s} {'Newton it/step':>15s} {'LU total':>9s} {'steps':>6s}")
    for name, n, tps, it, nlu, steps in rows:
        print(f"{name:18s} {n:3d} {n * 161 + 2:8d} {tps * 1e3:9.2f} {it:15.2f} {nlu:9d} {steps:6d}")


if __name__ == "__main__":
    main()
