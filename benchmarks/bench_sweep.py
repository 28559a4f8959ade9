"""Throughput of normalform.sweep: kernel quantities, fold speeds on 1 and 2 workers, Dask overhead.

Run: ``python benchmarks/bench_sweep.py`` (``--quick`` for smaller sizes).  Prints

1. kernel quantities on the flutter rig over (k_a2, k_a3): the compiled l1 kernel on 10^6
   random points beside the hand-written numpy closed form (the floor for any evaluator), and
   the whole ``sweep`` of a 1000 x 1000 grid (planning, kernels, DataFrame; with Parquet output);
2. fold speeds (one continuation per sample) on a local cluster of 1 and of 2 workers (warmed
   up; cluster start-up reported apart), their ratio, the same samples in one process, and in a
   plain process pool of 1 and 2 processes (what the machine gives two processes right now);
3. the overhead of the sweep/Dask layers against a plain loop of the same per-sample work
   (Newton from the neighbour + normal form) on 100 samples over k_a (the engine path).

The machine is shared and noisy: compare ratios measured in one run.  Dask workers run with
OMP/OPENBLAS_NUM_THREADS=1, which on a loaded 2-core machine makes the many small dense solves of
the engine path faster than in a process with threaded BLAS (seen in section 3).
"""

from __future__ import annotations

import argparse
import logging
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from normalform import hopf_point, load_model, normal_form  # noqa: E402
from normalform.equilibria import refine_hopf  # noqa: E402
from normalform.sweep import sweep  # noqa: E402

RIG = str(ROOT / "models" / "flutter_rig.py")
A2, B3 = 8.41498836514642e-7, 4.5500633998122e-5


def best(f, repeat=3):
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def kernels(n_side: int):
    rig = load_model(RIG)
    nf = normal_form(rig, 3, symbolic="k_a2,k_a3")
    k = nf.kernel("l1")
    rng = np.random.default_rng(0)
    N = n_side * n_side
    k2, k3 = rng.uniform(0, 1500, N), rng.uniform(-2000, 8000, N)
    k(k_a2=k2[:10], k_a3=k3[:10])
    t_k, v = best(lambda: k(k_a2=k2, k_a3=k3))
    t_np, w = best(lambda: A2 * k2**2 - B3 * k3)
    assert np.abs(v - w).max() < 1e-12
    grid = [f"k_a2=0:1500:{n_side}", f"k_a3=-2000:8000:{n_side}"]
    sweep(RIG, ["k_a2=0:1:2"], quantities="l1")  # warm-up (model load, Hopf point, compile)
    t_s1, df = best(lambda: sweep(RIG, grid, quantities="l1"), 2)
    t_s2, _ = best(lambda: sweep(RIG, grid, quantities="l1,criticality"), 2)
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        sweep(RIG, grid, quantities="l1,criticality", output=Path(d) / "o")
        t_s3 = time.perf_counter() - t0
    ker = df.attrs["normalform"]["seconds"]["kernels"]
    print(f"1. kernel quantities, flutter rig, {N:,} samples")
    print(f"   {'what':52s} {'seconds':>8s} {'samples/s':>12s}")
    for label, t in ((f"NormalForm.kernel('l1'), {N:,} random points", t_k),
                     ("hand-written numpy closed form (floor)", t_np),
                     (f"sweep {n_side}x{n_side} grid, l1 (DataFrame; kernels {ker:.3f} s)", t_s1),
                     ("sweep, l1 + criticality", t_s2),
                     ("sweep, l1 + criticality, Parquet chunks written", t_s3)):
        print(f"   {label:52s} {t:8.3f} {N / t:12.3g}")
    print(f"   kernel / numpy floor = {t_k / t_np:.2f};  target 10^6 l1 values < 1 s: "
          f"{'met' if t_k * 1e6 / N < 1 else 'NOT met'} (kernel), {'met' if t_s1 * 1e6 / N < 1 else 'NOT met'} (sweep)")


def _plain_fold(k23):
    """One fold continuation in a plain process (the reference for what two processes can gain)."""
    from normalform.continuation import ContinuationSettings
    from normalform.sweep._compute import fold_speed

    rig = _plain_fold.__dict__.setdefault("rig", load_model(RIG))
    hp = _plain_fold.__dict__.setdefault("hp", hopf_point(rig))
    hp = refine_hopf(rig, "U", hp.value, parameter_values={"k_a2": k23[0], "k_a3": k23[1]}, guess=hp.equilibrium,
                     omega=hp.omega)
    return fold_speed(rig, hp, window=max(0.02 * hp.value, 1e-3), lo=5.0, settings=ContinuationSettings())


def folds(n_samples: int, repeat: int):
    from distributed import Client, LocalCluster

    grid = ["k_a2=600:900:2", f"k_a3=4000:5500:{max(1, n_samples // 2)}"]
    n = 2 * max(1, n_samples // 2)
    kw = dict(quantities="fold", chunk_size=1)
    clients, start = {}, {}
    for w in (1, 2):
        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=w, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
        clients[w] = Client(cluster)
        start[w] = time.perf_counter() - t0
        sweep(RIG, ["k_a2=700:800:2"], scheduler=clients[w], **kw)  # warm-up: imports and kernels in each worker
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    samples = [(k2, k3) for k2 in (600.0, 900.0) for k3 in np.linspace(4000, 5500, n // 2)]
    pools = {w: ProcessPoolExecutor(max_workers=w, mp_context=multiprocessing.get_context("spawn")) for w in (1, 2)}
    for w, pool in pools.items():
        list(pool.map(_plain_fold, samples[:w]))  # warm-up
    runs = {"here": [], 1: [], 2: [], "p1": [], "p2": []}
    frames = {}
    for _ in range(repeat):  # interleaved, so that a change of the machine's load hits every executor
        for key in ("here", 1, 2, "p1", "p2"):
            t0 = time.perf_counter()
            if key in ("p1", "p2"):
                plain = list(pools[int(key[1])].map(_plain_fold, samples))
            else:
                frames[key] = sweep(RIG, grid, scheduler="synchronous" if key == "here" else clients[key], **kw)
            runs[key].append(time.perf_counter() - t0)
    for pool in pools.values():
        pool.shutdown()
    assert np.allclose(plain, frames["here"]["fold"], rtol=1e-12)
    for w in (1, 2):
        clients[w].close()
        clients[w].cluster.close()
    for key in (1, 2):
        assert np.allclose(frames[key]["fold"], frames["here"]["fold"], rtol=1e-12)
    busy = {k: sum(m["seconds"] for m in f.attrs["normalform"]["computed_by"].values()) for k, f in frames.items()}
    print(f"\n2. fold speeds by continuation (NTST 40), {n} samples, one task each (best of {repeat}, interleaved)")
    print(f"   {'executor':28s} {'seconds':>8s} {'samples/s':>10s} {'in tasks':>9s} {'cluster start-up':>17s}")
    t = min(runs["here"])
    print(f"   {'this process (loop)':28s} {t:8.2f} {n / t:10.3f} {busy['here']:8.2f}s {'-':>17s}")
    for w in (1, 2):
        t = min(runs[w])
        print(f"   {f'local cluster, {w} worker' + ('s' if w > 1 else ''):28s} {t:8.2f} {n / t:10.3f} "
              f"{busy[w]:8.2f}s {start[w]:16.2f}s")
    for w in (1, 2):
        t = min(runs[f"p{w}"])
        print(f"   {f'plain process pool, {w} proc.':28s} {t:8.2f} {n / t:10.3f} {'-':>9s} {'-':>17s}")
    print(f"   speed-up 2 workers / 1 worker = {min(runs[1]) / min(runs[2]):.2f}; the machine gave two plain "
          f"processes {min(runs['p1']) / min(runs['p2']):.2f} (ideal 2 on 2 idle cores)")


def overhead(n: int):
    from distributed import Client, LocalCluster

    rig = load_model(RIG)
    grid = [f"k_a=45:60:{n}"]
    kas = np.linspace(45, 60, n)
    hp0 = hopf_point(rig)

    def plain():
        prev, out = hp0, []
        for ka in kas:
            vals = {"k_a": float(ka)}
            hp = refine_hopf(rig, "U", prev.value, parameter_values=vals, guess=prev.equilibrium, omega=prev.omega)
            out.append((hp.value, normal_form(rig.with_defaults(**vals), 3, hopf=hp).lyapunov_value(1)))
            prev = hp
        return out

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    ref = plain()
    sweep(RIG, grid, quantities="hopf,l1", scheduler=client)  # warm-up
    cases = {"plain loop (same calls)": plain,
             "sweep in this process": lambda: sweep(RIG, grid, quantities="hopf,l1", scheduler="synchronous"),
             "sweep on Dask, 1 worker, default chunks":
                 lambda: sweep(RIG, grid, quantities="hopf,l1", scheduler=client),
             "sweep on Dask, 1 worker, 1 sample/task":
                 lambda: sweep(RIG, grid, quantities="hopf,l1", scheduler=client, chunk_size=1)}
    times = {k: [] for k in cases}
    for _ in range(3):  # interleaved best of 3
        for k, f in cases.items():
            t0 = time.perf_counter()
            out = f()
            times[k].append(time.perf_counter() - t0)
            if k == "sweep in this process":
                assert np.allclose(out["l1"], [r[1] for r in ref], rtol=1e-10)
    client.close()
    cluster.close()
    t_plain = min(times["plain loop (same calls)"])
    print(f"\n3. overhead on {n} samples over k_a (engine path: Newton from the neighbour + order-3 normal form)")
    print(f"   {'what':46s} {'seconds':>8s} {'ms/sample':>10s} {'overhead':>9s}")
    for label, ts in times.items():
        t = min(ts)
        print(f"   {label:46s} {t:8.3f} {1e3 * t / n:10.2f} {t / t_plain:8.2f}x")


def main():
    logging.getLogger("distributed").setLevel(logging.ERROR)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    a = ap.parse_args()
    kernels(300 if a.quick else 1000)
    folds(4 if a.quick else 8, 1 if a.quick else 2)
    overhead(30 if a.quick else 100)


if __name__ == "__main__":
    main()
