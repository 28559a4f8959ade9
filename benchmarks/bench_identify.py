"""Benchmark and synthetic validation of normalform.identify (paper 001, Section 5).

Run from the repository root:
    python benchmarks/bench_identify.py [--replicates 100] [--quick] [--seeds 1 2 3] [--linear-only]

1. Linear free-decay fit: 100 noisy synthetic replicates (per seed) from the linearised rig model with
   known (I_a, c_a, c_h, h(0), h'(0), alpha(0), alpha'(0)); the data are integrated by solve_ivp
   (independent of the fit's discrete propagation; its error against exp(J Ts) is printed); white
   Gaussian noise 0.5 mm (heave) and 1 mrad (pitch).  Prints, per parameter, the number of replicates
   whose 2-sigma interval contains the true value and the spread of the standardised errors, next to the
   same numbers for the exact reference estimator on the same noise draws (linearised weighted least
   squares with the true noise levels and an independent finite-difference Jacobian: exactly N(0, 1)), so
   a count below 95 can be told apart as the draws' chance (reference low too) or the fit's fault (fit
   differs from the reference); plus stderr / true sd and the summed Mahalanobis distances vs chi-square.
2. Nonlinear fit: 100 replicates of LCO amplitudes from the order-3 normal-form kernel at the authors'
   (k_a2, k_a3) with 0.3 mm noise (coverage of l1), and noise-free continuation data recovered by the
   continuation-based fit.
3. Timing: normal-form-kernel fit vs continuation-based fit of (k_a2, k_a3) on the real LCO data.
4. The robust continuation-based fit of issue 13 (``fit_lco_branch``: order-3 band multi-start,
   protected evaluations, the aero factor fitted with k_a2, k_a3 under the free-decay flutter-speed
   prior) on 5 LCOs (model 1, shipped) and 6 LCOs (the simulated second configuration,
   tests/data/flutter_config2): wall time, continuation runs and time per run, against the old
   continuation fit from the same linear model (which does not start: the issue's failure); and the
   whole pipeline ``identify_run`` with and without the profile-likelihood intervals.
   ``--fit-only`` runs only this section.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from normalform import datasets, load_model  # noqa: E402
from normalform.identify import (ContinuationForward, NormalFormForward, fit_free_decay, fit_lco_amplitudes,  # noqa: E402
                                 lco_measurements, load_lco_measurements, paper_parametrisation,
                                 simulate_free_decay)

DATA = datasets.path("flutter_rig")
TRUE_LIN = {"I_a": 0.1724, "c_a": 0.5628, "c_h": 14.5756}
TRUE_INIT = {"h": 0.02, "h_dot": -0.5, "alpha": 0.01, "alpha_dot": -0.8}
NOISE = (5e-4, 1e-3)


def _reference_jacobian(model, par, N, Ts):
    """d y / d (I_a, c_a, c_h, h(0), h'(0), alpha(0), alpha'(0)) at the truth, independently of the fit.

    Central differences (relative step 1e-4) of the solve_ivp generator for the parameters (``k_a =
    I_a w_a^2`` moves with ``I_a``), and the response to a scaled unit initial state (the model is
    linear in the initial state) for the initial-state columns.
    """
    w_a = par.constants["w_a"]

    def sim(lin, init):
        return simulate_free_decay(model, dict(lin, k_a=lin["I_a"] * w_a**2), init, N=N, Ts=Ts, noise=(0, 0)).y

    cols = []
    for k, v in TRUE_LIN.items():
        h = 1e-4 * v
        cols.append((sim({**TRUE_LIN, k: v + h}, TRUE_INIT) - sim({**TRUE_LIN, k: v - h}, TRUE_INIT)) / (2 * h))
    for k in TRUE_INIT:
        cols.append(sim(TRUE_LIN, {k: 0.01}) / 0.01)
    return np.stack(cols, axis=-1)  # (N, 2, 7)


def linear_coverage(model, reps: int, N: int, Ts: float, seed: int = 1):
    """Standardised errors of the fit and, for the same noise draws, of the exact reference estimator.

    The reference is the linearised weighted least-squares estimator with the true noise levels,
    ``G e`` with ``G = (J^T W J)^-1 J^T W`` from :func:`_reference_jacobian`: its standardised errors are
    exactly N(0, 1), so comparing the fit with it replicate by replicate separates the chance in the
    noise draws from a bias or a wrong interval width of the fit.
    """
    # the paper's theta plus h(0), alpha(0): fixing those at noisy first samples biases the fit
    # (an error the Jacobian intervals cannot know about), so they are estimated too
    par = replace(paper_parametrisation(model), initial_state=("h", "h_dot", "alpha", "alpha_dot"))
    w_a = par.constants["w_a"]
    vals = dict(TRUE_LIN, k_a=TRUE_LIN["I_a"] * w_a**2)
    clean = simulate_free_decay(model, vals, TRUE_INIT, N=N, Ts=Ts, noise=(0, 0))
    exact = simulate_free_decay(model, vals, TRUE_INIT, N=N, Ts=Ts, noise=(0, 0), method="expm")
    gen_err = np.max(np.abs(clean.y - exact.y), axis=0)
    truth = np.array([TRUE_LIN["I_a"], TRUE_LIN["c_a"], TRUE_LIN["c_h"], TRUE_INIT["h"], TRUE_INIT["h_dot"],
                      TRUE_INIT["alpha"], TRUE_INIT["alpha_dot"]])
    Jw = (_reference_jacobian(model, par, N, Ts) / np.array(NOISE)[None, :, None]).reshape(2 * N, -1)
    cov_ref = np.linalg.inv(Jw.T @ Jw)
    sd_ref = np.sqrt(np.diag(cov_ref))
    G = (cov_ref @ Jw.T) / sd_ref[:, None]
    rng = np.random.default_rng(seed)
    z, zref, ratio, maha = [], [], [], []
    t0 = time.perf_counter()
    from normalform.identify import free_decay_record

    for _ in range(reps):
        u = rng.standard_normal(clean.y.shape)
        rec = free_decay_record(clean.t, clean.y + u * np.array(NOISE), Ts=Ts)
        fit = fit_free_decay(model, rec, par, start={"I_a": 0.19, "c_a": 0.5, "c_h": 13.0})
        d = fit.estimate - truth
        z.append(d / fit.stderr)
        zref.append(G @ u.ravel())
        ratio.append(fit.stderr / sd_ref)
        maha.append(float(d @ np.linalg.solve(fit.covariance, d)))
    el = time.perf_counter() - t0
    corr_ref = cov_ref / np.outer(sd_ref, sd_ref)
    zr = np.array(zref)
    maha_ref = np.einsum("ri,ri->r", zr, np.linalg.solve(corr_ref, zr.T).T)
    return dict(z=np.array(z), zref=zr, ratio=np.array(ratio), maha=np.array(maha), maha_ref=maha_ref, gen_err=gen_err,
                sd_ref=sd_ref, elapsed=el)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--replicates", type=int, default=100)
    ap.add_argument("--quick", action="store_true", help="fewer, shorter replicates")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1], help="noise seeds of the linear coverage study")
    ap.add_argument("--linear-only", action="store_true", help="only section 1")
    ap.add_argument("--fit-only", action="store_true", help="only section 4 (the issue-13 fit and pipeline)")
    args = ap.parse_args(argv)
    if args.fit_only:
        return robust_fit_timing()
    model = load_model(ROOT / "models" / "flutter_rig.py")
    reps = 20 if args.quick else args.replicates

    print("== 1. linear free-decay fit, synthetic (I_a, c_a, c_h, k_a = I_a w_a^2, full initial state; noise 0.5 mm / 1 mrad)")
    N, Ts = (3000, 1e-3) if args.quick else (15001, 2e-4)
    names = ["I_a", "c_a", "c_h", "h(0)", "h_dot(0)", "alpha(0)", "alpha_dot(0)"]
    import scipy.stats as sst

    spreads, spreads_ref, counts, counts_ref, maha_sums = [], [], [], [], []
    for seed in args.seeds:
        r = linear_coverage(model, reps, N, Ts, seed=seed)
        z, zr = r["z"], r["zref"]
        inside, inside_ref = (np.abs(z) <= 2).sum(axis=0), (np.abs(zr) <= 2).sum(axis=0)
        spreads.append(z.std(axis=0))
        spreads_ref.append(zr.std(axis=0))
        counts.append(inside)
        counts_ref.append(inside_ref)
        print(f"  seed {seed}: generator (solve_ivp rtol 1e-11) vs exp(J Ts): max error {r['gen_err'][0]:.1e} m, "
              f"{r['gen_err'][1]:.1e} rad (noise {NOISE[0]:.0e}, {NOISE[1]:.0e})")
        print(f"  {'':>13}  {'inside 2sd':>10} {'(exact ref)':>11} {'spread z':>9} {'(exact ref)':>11} "
              f"{'max|z-zref|':>11} {'stderr/sd_true':>14}")
        for i, n in enumerate(names):
            print(f"  {n:>13}: {inside[i]:>6}/{reps} {inside_ref[i]:>7}/{reps} {z[:, i].std():9.3f} {zr[:, i].std():11.3f} "
                  f"{np.max(np.abs(z[:, i] - zr[:, i])):11.3f} {r['ratio'][:, i].mean():14.4f}")
        S, dof = float(r["maha"].sum()), 7 * reps
        maha_sums.append(S)
        print(f"  all parameters inside simultaneously: {(np.abs(z) <= 2).all(axis=1).sum()}/{reps}; "
              f"sum of Mahalanobis distances {S:.1f} (exact reference {r['maha_ref'].sum():.1f}; chi2({dof}): mean {dof}, 99 % band "
              f"[{sst.chi2.ppf(0.005, dof):.0f}, {sst.chi2.ppf(0.995, dof):.0f}]); {r['elapsed'] / reps:.3f} s per fit ({N} samples)")
    spreads, spreads_ref = np.array(spreads), np.array(spreads_ref)
    tot = sum(float(x) for x in maha_sums)
    dof_all = 7 * reps * len(args.seeds)
    print(f"  over {len(args.seeds)} seed(s) x {reps} replicates: mean spread of standardised errors {spreads.mean():.3f} "
          f"(exact reference on the same draws {spreads_ref.mean():.3f}; largest |fit - reference| "
          f"{np.max(np.abs(spreads - spreads_ref)):.3f}); mean count inside 2 sd {np.mean(counts):.2f} (exact reference "
          f"{np.mean(counts_ref):.2f}; nominal {95.45 * reps / 100:.2f}); pooled Mahalanobis sum {tot:.1f} "
          f"(chi2({dof_all}) 99 % band [{sst.chi2.ppf(0.005, dof_all):.0f}, {sst.chi2.ppf(0.995, dof_all):.0f}])")
    print("  (binomial: with exact 2-sigma coverage 95.45 %, a count of 100 has sd 2.1 and P(at least 95) = 0.63 "
          "per parameter; the exact reference shows which shortfalls are the noise draws)")

    if args.linear_only:
        return
    print("== 2a. nonlinear fit, synthetic normal-form data (order 3, 0.3 mm noise): coverage of l1")
    fwd3 = NormalFormForward(model, 3)
    U = np.array([14.9, 15.7, 15.8, 16.5, 17.2])
    clean = fwd3(U, 750.67, 5007.38)
    l1_true = fwd3.l1(750.67, 5007.38)
    rng = np.random.default_rng(2)
    zl = []
    for _ in range(reps):
        meas = lco_measurements(U, clean + 3e-4 * rng.standard_normal(U.size))
        f = fit_lco_amplitudes(model, meas, fwd3, k2_reference=750.67)
        zl.append((f.l1 - l1_true) / f.l1_std)
    zl = np.array(zl)
    import scipy.stats as sst

    tq = sst.t.ppf(0.975, U.size - 1)
    print(f"  l1 inside 2-sigma: {(np.abs(zl) <= 2).sum()}/{reps}; inside the t(4) 95 % interval: "
          f"{(np.abs(zl) <= tq).sum()}/{reps} (4 residual dof: 2 sigma is a 88 % interval)")

    print("== 2b. continuation data (noise-free, authors' k_a2, k_a3) recovered by the continuation fit")
    cf = ContinuationForward(model, hopf=fwd3.hopf, l1_map=fwd3._l1)
    data = cf(U, 750.67, 5007.38)
    meas = lco_measurements(U, data * (1 + 1e-9 * np.arange(U.size)))
    t0 = time.perf_counter()
    f0 = fit_lco_amplitudes(model, meas, fwd3, k2_reference=700.0)  # the pipeline: order 3 first, k_a2 off by 7 %
    f = fit_lco_amplitudes(model, meas, cf, start={"k_a2": 700.0, "k_a3": float(f0.estimate[1])})
    print(f"  recovered k_a2 = {f.estimate[0]:.4f} (true 750.67), k_a3 = {f.estimate[1]:.4f} (true 5007.38) "
          f"in {time.perf_counter() - t0:.1f} s, {f.nfev} continuation runs")

    print("== 3. timing on the real LCO data (heave_amp_cbc_m)")
    real = load_lco_measurements(DATA / "lco_unstable_model1.csv")
    t0 = time.perf_counter()
    NormalFormForward(model, 3)
    build = time.perf_counter() - t0
    ts = []
    for _ in range(20):
        t0 = time.perf_counter()
        f3 = fit_lco_amplitudes(model, real, fwd3, k2_reference=750.67)
        ts.append(time.perf_counter() - t0)
    t_nf = float(np.median(ts))
    cf2 = ContinuationForward(model, hopf=fwd3.hopf, l1_map=fwd3._l1)
    t0 = time.perf_counter()
    fc = fit_lco_amplitudes(model, real, cf2, start={"k_a2": 750.67, "k_a3": float(f3.estimate[1])})
    t_c = time.perf_counter() - t0
    print(f"  normal-form kernel fit (order 3): {1e3 * t_nf:.2f} ms (median of 20; kernel build {build:.2f} s once)")
    print(f"  continuation-based fit: {t_c:.1f} s ({fc.nfev} continuation runs)")
    print(f"  ratio continuation / normal form: {t_c / t_nf:.0f}x")
    print(f"  normal form: {f3.table()}")
    print(f"  continuation: {fc.table()}")
    robust_fit_timing()


def robust_fit_timing():
    """Section 4: the robust continuation fit and the pipeline (module docstring)."""
    from normalform.errors import NormalFormError
    from normalform.identify import (calibrate_flutter, fit_free_decay, fit_lco_branch, flutter_from_lcos,
                                     identify_run, load_free_decay)

    print("== 4. robust continuation-based fit (issue 13): aero factor + k_a2 + k_a3, free-decay prior")
    model = load_model(ROOT / "models" / "flutter_rig.py")
    c2 = ROOT / "tests" / "data" / "flutter_config2"
    cases = [("model 1 (shipped)", DATA / "free_decay_model1.csv", DATA / "lco_unstable_model1.csv", None)]
    if (c2 / "lco_config2.csv").exists():
        cases.append(("config 2 (simulated)", c2 / "free_decay_config2.csv", c2 / "lco_config2.csv",
                      "config2_synthetic"))
    for label, fd, lco, conf in cases:
        rec = load_free_decay(fd, segment="auto", configuration=conf)
        meas = load_lco_measurements(lco, configuration=conf)
        lin = fit_free_decay(model, rec)
        hp = lin.hopf()
        cal = calibrate_flutter(lin.identified_model(), flutter_from_lcos(meas), linear_speed=hp.value,
                                linear_std=hp.value_std_hac, meas=meas, hopf=hp.hopf)
        t0 = time.perf_counter()
        f = fit_lco_branch(cal.model, meas, ("k_a2", "k_a3"), hopf=cal.hopf, calibrate="rho",
                           prior=(hp.value, hp.value_std_hac))
        el = time.perf_counter() - t0
        fw = f.forward
        print(f"  {label}, {meas.n} LCOs: fit in {el:.1f} s ({'under' if el < 30 else 'OVER'} 30 s), {fw.calls} continuation runs, "
              f"{fw.time / max(fw.calls, 1):.2f} s per run; start {f.start_method}")
        print("    " + f.table().replace("\n", "\n    "))
        t0 = time.perf_counter()
        try:  # the pre-issue-13 continuation fit from the same (uncalibrated) linear model, authors' start
            nf3 = NormalFormForward(lin.identified_model(), 3, hopf=hp.hopf)
            f3 = fit_lco_amplitudes(lin.identified_model(), meas, nf3, k2_reference=750.67)
            old = fit_lco_amplitudes(lin.identified_model(), meas, ContinuationForward(lin.identified_model(),
                                     hopf=hp.hopf, l1_map=nf3._l1), start={"k_a2": 750.67, "k_a3": float(f3.estimate[1])})
            print(f"    old continuation fit: {old.estimate.round(2).tolist()} in {time.perf_counter() - t0:.1f} s")
        except NormalFormError as exc:
            print(f"    old continuation fit from the order-3 band: fails after {time.perf_counter() - t0:.1f} s "
                  f"({type(exc).__name__}: {str(exc)[:90]}...)")
    for prof in (False, True):
        t0 = time.perf_counter()
        run = identify_run(model, DATA / "free_decay_model1.csv", DATA / "lco_unstable_model1.csv",
                           predict_at=[14.9, 15.7, 16.5, 17.2], profile=prof)
        tm = run.timings
        print(f"  pipeline on model 1, profile {'on ' if prof else 'off'}: {time.perf_counter() - t0:.1f} s (linear "
              f"{tm['linear']:.1f}, calibration {tm['calibration']:.1f}, fit {tm['nonlinear']:.1f}, profile "
              f"{tm.get('profile', 0.0):.1f}, prediction {tm['prediction']:.1f}); fold {run.prediction.fold_speed:.3f} m/s")


if __name__ == "__main__":
    main()
