"""Simplest normal form (paper 001 (3.5)-(3.10)): time vs order, and the amplitude error of
SNF orders 3, 5, 7, 9 on the flutter rig's unstable branch (U_f down to the fold) against
periodic-orbit continuation.  Run: ``python benchmarks/bench_simplest.py``.

Times include the center manifold (style "graph", mu_weight 2, two orders beyond the SNF
order for the closure), the Poincare and orbital recursions and the certificate.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from normalform import continue_from_hopf, hopf_point, load_model  # noqa: E402
from normalform.forms import simplest_normal_form  # noqa: E402

MODELS = ROOT / "models"


def timed(system, K, **kw):
    t = time.perf_counter()
    snf = simplest_normal_form(system, K, **kw)
    return snf, time.perf_counter() - t


def main():
    flutter = load_model(MODELS / "flutter_rig.py")
    bruss = load_model(MODELS / "brusselator.toml")
    hp_b = hopf_point(bruss)
    hp_f = hopf_point(flutter)
    print("SNF time vs order (s): total | core (poincare + orbital + certificate) | certificate residual")
    for name, system, hp, orders in (("flutter rig (6 states, float)", flutter, hp_f, (3, 5, 7, 9, 11)),
                                     ("brusselator (planar, exact)", bruss, hp_b, (3, 5, 7, 9, 11, 13))):
        print(f"  {name}")
        for K in orders:
            snf, dt = timed(system, K, hopf=hp)
            core = sum(snf.core.timings.values())
            print(f"    order {K:2d}: {dt:7.3f} | {core:7.3f} | {snf.residual:.2g}")
    snf, dt = timed(flutter, 3, hopf=hp_f, symbolic="k_a2,k_a3")
    print(f"  flutter rig, order 3, symbolic k_a2, k_a3: {dt:.3f} s; {snf.polar_form()[0]}")

    print("\nFlutter rig: heave amplitude error |A_SNF / A_cont - 1| on the unstable branch")
    t = time.perf_counter()
    br = continue_from_hopf(flutter, hp_f, window=(14.0, 20.0))
    print(f"  (continuation: {time.perf_counter() - t:.2f} s, fold at {br.folds[0].value:.4f} m/s)")
    ifold = br.folds[0].index
    idx = np.unique(np.linspace(1, ifold, 14).astype(int))
    snfs = {K: simplest_normal_form(flutter, K, hopf=hp_f) for K in (3, 5, 7, 9)}
    print("    U [m/s]  heave [mm] " + "".join(f"   order {K:<2d}" for K in snfs))
    for i in idx:
        U, ref = br.values[i], br.amplitudes[i, 0]
        errs = [abs(s.lco([U])["amplitudes"]["h"][0] / ref - 1) for s in snfs.values()]
        print(f"    {U:7.3f}  {1e3 * ref:9.3f} " + "".join(f"  {e:10.2e}" for e in errs))


if __name__ == "__main__":
    main()
