"""End-to-end identification of a rig configuration (paper 001, Section 5): one call, one command.

:func:`identify_run` (``normalform identify run MODEL --free-decay FILE --lco FILE``) goes

1. **free decay -> linear grey-box model**: the identification segment and zero reference from
   the data (:func:`~normalform.identify.load_free_decay`, ``segment="auto"``); the free set by name
   (default: stiffness and damping of both degrees of freedom, :func:`free_parametrisation`);
   prediction-error fit with the coloured-noise (Newey-West) covariance, which the propagation
   uses; the identified model's flutter speed with its delta-method uncertainty, the Hopf bracket
   widened until it is found;
2. **flutter-speed calibration** against the CBC flutter speed (Fig. 8) by one documented
   correction (:mod:`._calibration`; the methods compared);
3. **nonlinear fit** of the chosen structure by continuation, robust (:mod:`._branchfit`): the
   order-3 band, multi-start, homotopy, protected evaluations; delta-method and profile-likelihood
   intervals;
4. **predicted branch**: the fold and the unstable and stable first-harmonic heave amplitudes at
   exactly the requested speeds, with 2-sigma bands from the fit covariance and the
   calibration's variance;
5. optionally the **structure comparison** (:func:`~normalform.identify.compare_structures`) and the
   **identified model file** (:meth:`IdentificationRun.write_model`).

The JSON (:meth:`IdentificationRun.to_dict`) keeps the keys ``linear``, ``calibration``,
``nonlinear``, ``prediction`` (and ``structures`` when compared); amplitudes in metres of the
heave first harmonic (the quantity of the data's ``heave_amp_cbc_m``), bands at 2 sigma.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from .._frozen import FrozenResult
from ..errors import DataError, IdentifiabilityWarning, ParameterError
from ..convention import CONVENTION
from ._modelfile import write_identified_model
from ..model._system import load_model
from ._calibration import calibrate_flutter, joint_calibration
from ._branchfit import BranchForward, fit_lco_branch, predict_lco_branch
from ._data import load_free_decay, load_lco_measurements
from ._flutter import flutter_from_lcos
from ._freedecay import fit_free_decay, free_parametrisation
from ._comparison import compare_structures
from ._structure import DEFAULT_STRUCTURES
from ._lsq import scaled_gauss_newton
from ._progress import TaskReporter
from ..progress import Progress

__all__ = ["IdentificationRun", "identify_run"]

K_SIGMA = 2.0


def _fmt(x, spec: str = ".4f") -> str:
    return "unbounded" if x is None or not math.isfinite(float(x)) else format(float(x), spec)


def _f(x):
    return float(x) if x is not None and math.isfinite(float(x)) else None


@dataclass(frozen=True)
class IdentificationRun(FrozenResult):
    """Result of :func:`identify_run`; every stage's result is kept.

    The chain of paper 001, Section 5: the linear fit (5.7)-(5.10), the flutter speed from the
    LCOs (Fig. 8), the calibration, the nonlinear fit (5.13) and the predicted branch.

    Parameters
    ----------
    model : System
        The model given.
    linear : FreeDecayFit
        The free-decay fit.
    linear_hopf : LinearHopfEstimate
        Its flutter speed with uncertainty.
    flutter : FlutterEstimate
        The flutter speed from the LCOs.
    calibration : Calibration
        The flutter-speed calibration.
    fit : BranchFit
        The nonlinear fit.
    prediction : LCOPrediction
        The predicted branch.
    comparison : StructureComparison or None
        The structure comparison, when asked for.
    measurements : LCOMeasurements
        The unstable LCOs fitted.
    stable_measurements : LCOMeasurements or None
        Measured stable LCOs (not fitted; for comparison).
    record : FreeDecayRecord
        The free-decay segment.
    nonlinear_covariance : ndarray
        Covariance of the structure's coefficients including the calibration's part.
    identified_model : System
        The model with every identified value as its default.
    joint_names, joint_covariance : tuple, ndarray
        All identified parameters and their covariance (the model file's table).
    timings : mapping
        Seconds per stage.
    sources : tuple of str
        Provenance.
    fit_forward : str
        The nonlinear fit's forward model.

    Examples
    --------
    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, identify_run, simulate_free_decay
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> folder = pathlib.Path(tempfile.mkdtemp())  # synthetic measurements in the shipped CSV formats
    >>> rec = simulate_free_decay(soft, {}, {"h": 0.01, "alpha": 0.02}, N=2000, Ts=2e-3,
    ...                           noise=(1e-5, 1e-4), rng=0, method="expm")
    >>> np.savetxt(folder / "free_decay.csv", np.column_stack([rec.t, rec.y]), delimiter=",",
    ...            header="t_s,heave_m,pitch_rad", comments="")
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude * [1.01, 0.99, 1.005, 0.995]
    >>> np.savetxt(folder / "lco.csv", np.column_stack([U, A, [2.37, 2.375, 2.38, 2.385]]), delimiter=",",
    ...            header="wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz", comments="")
    >>> run = identify_run(soft, folder / "free_decay.csv", folder / "lco.csv", structure=["k_a3"],
    ...                    forward="normal-form", calibration="none", profile=False, predict_at=[11.0])
    >>> run.structure, run.calibration.method
    (('k_a3',), 'none')
    >>> sorted(run.to_dict())[:4]
    ['calibration', 'convention', 'data', 'linear']
    """

    model: Any = field(repr=False)
    linear: Any = field(repr=False)
    linear_hopf: Any = field(repr=False)
    flutter: Any = field(repr=False)
    calibration: Any = field(repr=False)
    fit: Any = field(repr=False)
    prediction: Any = field(repr=False)
    comparison: Any = field(repr=False)
    measurements: Any = field(repr=False)
    stable_measurements: Any = field(repr=False)
    record: Any = field(repr=False)
    nonlinear_covariance: np.ndarray = field(repr=False)
    identified_model: Any = field(repr=False)
    joint_names: tuple = field(repr=False)
    joint_covariance: np.ndarray = field(repr=False)
    timings: Mapping = field(repr=False, default_factory=dict)
    sources: tuple = field(repr=False, default=())
    fit_forward: str = field(repr=False, default="continuation")

    @property
    def structure(self) -> tuple:
        """The nonlinear coefficients (the fit's names without a jointly fitted calibration factor).

        Returns
        -------
        tuple of str
            The coefficient names.
        """
        return tuple(n for n in self.fit.names if n != self.calibration.parameter or self.calibration.joint_std is None)

    @property
    def nonlinear_stderr(self) -> np.ndarray:
        """Standard errors of the structure's coefficients, including the calibration's part.

        Returns
        -------
        ndarray
            Square roots of the diagonal of ``nonlinear_covariance``.
        """
        return np.sqrt(np.maximum(np.diag(self.nonlinear_covariance), 0.0))

    @property
    def not_identified(self) -> tuple:
        """Structure coefficients the data do not identify: standard error not finite or above ``|value|``.

        The one-sigma interval of such a coefficient contains zero, so neither its size nor its
        sign is fixed by the data (:class:`~normalform.errors.IdentifiabilityWarning`).

        Returns
        -------
        tuple of str
            The names, in :attr:`structure` order (empty when every coefficient is identified).
        """
        return tuple(n for n, s in zip(self.structure, self.nonlinear_stderr)
                     if not (math.isfinite(s) and s <= abs(float(self.fit.value(n)))))

    def nonlinear_value(self, name: str) -> tuple[float, float]:
        """``(value, stderr)`` of a structure coefficient (stderr including the calibration's part).

        Parameters
        ----------
        name : str
            One of :attr:`structure`.

        Returns
        -------
        tuple of float
            Value and standard error.
        """
        i = self.structure.index(name)
        return float(self.fit.value(name)), float(self.nonlinear_stderr[i])

    def __repr__(self) -> str:
        nl = ", ".join(f"{n} = {self.nonlinear_value(n)[0]:.5g} +- {self.nonlinear_value(n)[1]:.2g}"
                       for n in self.structure)
        return (f"IdentificationRun(linear U_f {self.linear_hopf.value:.4f} +- {self.linear_hopf.value_std_hac:.4f} m/s; "
                f"{self.calibration.method} -> {self.calibration.flutter_speed:.4f} m/s; {nl}; fold "
                f"{self.prediction.fold_speed:.4f} +- {self.prediction.fold_std:.4f} m/s; "
                f"{self.timings.get('total', math.nan):.1f} s)")

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict:
        """The run as plain data (JSON-serialisable; the ``normalform identify run --json`` document).

        Returns
        -------
        dict
            Keys ``linear``, ``calibration``, ``nonlinear``, ``prediction`` (and ``structures``
            when compared), with the convention and provenance.
        """
        lin, hp = self.linear, self.linear_hopf
        p = len(lin.greybox.par.free)
        lin_pars = {}
        for i, n in enumerate(lin.greybox.par.free):
            lin_pars[n] = {"value": float(lin.estimate[i]), "stderr": float(lin.stderr_hac[i]),
                           "stderr_white": float(lin.stderr[i])}
        init = {n: {"value": float(lin.estimate[p + k]), "stderr": float(lin.stderr_hac[p + k])}
                for k, n in enumerate(lin.names[p:])}
        rec = self.record
        linear = {
            "parameters": lin_pars,
            "flutter_speed": {"value": float(hp.value), "stderr": float(hp.value_std_hac), "stderr_white": float(hp.value_std)},
            "frequency_hz": {"value": float(hp.frequency_hz), "stderr": float(hp.frequency_std_hz)},
            "initial_state": init, "tied": {k: v for k, v in lin.model_values.items() if k not in lin_pars},
            "segment": dict(rec.selection), "samples": rec.n, "Ts": rec.Ts,
            "condition": _f(lin.condition), "singular_values": [float(x) for x in lin.jacobian_singular_values],
            "fit_percent": dict(zip(lin.greybox.outputs, map(float, lin.fit_percent))),
            "residual_white": {o: bool(w.white) for o, w in zip(lin.greybox.outputs, lin.whiteness)},
            "covariance": "Newey-West (coloured residual); stderr_white assumes white noise",
        }
        nl = self.fit.to_dict()
        sd = self.nonlinear_stderr
        structure = self.structure
        nl["structure"] = list(structure)
        nl["parameters"] = {n: nl["parameters"][n] for n in structure}
        unfixed = self.not_identified
        for i, n in enumerate(structure):
            nl["parameters"][n]["stderr_fit"] = nl["parameters"][n]["stderr"]
            nl["parameters"][n]["stderr"] = _f(sd[i])
            nl["parameters"][n]["identified"] = n not in unfixed
        nl["not_identified"] = list(unfixed)
        nl["covariance"] = self.nonlinear_covariance.tolist()
        nl["forward"] = self.fit_forward
        if len(structure) < len(self.fit.names):
            nl["fitted_with"] = [n for n in self.fit.names if n not in structure]
        pr = self.prediction
        fold = {"value": float(pr.fold_speed), "lower": float(pr.fold_speed - K_SIGMA * pr.fold_std),
                "upper": float(pr.fold_speed + K_SIGMA * pr.fold_std), "stderr": float(pr.fold_std),
                "amplitude": float(pr.fold_amplitude), "amplitude_stderr": _f(pr.fold_amplitude_std)}
        if pr.fold_profile is not None:
            fold["profile"] = {"lower": _f(pr.fold_profile[0]), "upper": _f(pr.fold_profile[1])}
        if self.fit.profile and self.calibration.joint_std is not None:
            nl["profile_note"] = f"profile-likelihood intervals conditional on the identified {self.calibration.parameter}"
        doc = {
            "linear": linear,
            "calibration": self.calibration.to_dict(),
            "nonlinear": nl,
            "prediction": {"fold": fold, "flutter_speed": float(pr.hopf_speed), "branch": pr.branch_rows(K_SIGMA),
                           "bands": f"delta method, +-{K_SIGMA:g} sigma (fit covariance and calibration)",
                           "amplitude": "first harmonic of heave (m), as heave_amp_cbc_m"},
            "data": {"free_decay": self.sources[0] if self.sources else "", "lco": self.sources[1:] if self.sources else [],
                     "lco_records": self.measurements.n,
                     "stable_records": 0 if self.stable_measurements is None else self.stable_measurements.n},
            "timings_s": dict(self.timings),
            "convention": CONVENTION,
        }
        if self.comparison is not None:
            doc["structures"] = self.comparison.to_dict()
        return doc

    # ------------------------------------------------------------------ Markdown
    def to_markdown(self) -> str:
        """The run as a Markdown report, one section per stage.

        Returns
        -------
        str
            The report.
        """
        d = self.to_dict()
        L = ["# Identification of the rig configuration", ""]
        lin = d["linear"]
        seg = lin["segment"]
        L += ["## 1. Linear model from the free decay", "",
              f"Segment: {seg.get('segment')} t = {seg.get('start', float('nan')):.4g}..{seg.get('end', float('nan')):.4g} s "
              f"({lin['samples']} samples); zero reference: {seg.get('zero_reference', {}).get('method', '')}; "
              f"condition number of the scaled Jacobian {lin['condition']:.3g}.", "",
              "| parameter | value | stderr (coloured) | stderr (white) |", "|---|---|---|---|"]
        for n, v in lin["parameters"].items():
            L.append(f"| {n} | {v['value']:.6g} | {v['stderr']:.3g} | {v['stderr_white']:.3g} |")
        fs = lin["flutter_speed"]
        L += ["", f"Flutter speed of the identified model: {fs['value']:.4f} +- {fs['stderr']:.4f} m/s; "
              f"{lin['frequency_hz']['value']:.4f} Hz.", "", "## 2. Flutter-speed calibration (CBC, Fig. 8)", "",
              f"CBC flutter speed {d['calibration']['flutter_speed_cbc']['value']:.4f} +- "
              f"{d['calibration']['flutter_speed_cbc']['stderr']:.4f} m/s; consistency z = "
              f"{d['calibration']['consistency_z']:+.2f}; method **{d['calibration']['method']}**.", "", "```",
              self.calibration.table(), "```", "", "## 3. Nonlinear fit", "", "```", self.fit.table(), "```", ""]
        L += ["| parameter | value | stderr (incl. calibration) | 2-sigma | profile |", "|---|---|---|---|---|"]
        for n, v in d["nonlinear"]["parameters"].items():
            s = v["stderr"] or math.inf
            pr = v.get("profile")
            ptxt = f"[{_fmt(pr[0], '.5g')}, {_fmt(pr[1], '.5g')}]" if pr else ""
            L.append(f"| {n} | {v['value']:.6g} | {s:.3g} | [{v['value'] - 2 * s:.5g}, {v['value'] + 2 * s:.5g}] | {ptxt} |")
        unfixed = d["nonlinear"]["not_identified"]
        if unfixed:
            L += ["", f"**Not identified by these data:** {', '.join(unfixed)} (standard error larger "
                  "than the value, so the one-sigma interval contains zero); the bands below that depend on "
                  "them mean little."]
        f = d["prediction"]["fold"]
        L += ["", "## 4. Predicted branch", "",
              f"Fold at {f['value']:.4f} m/s (2 sigma [{f['lower']:.4f}, {f['upper']:.4f}]"
              + (f"; profile [{_fmt(f['profile']['lower'])}, {_fmt(f['profile']['upper'])}]" if "profile" in f else "")
              + f"), heave {1e3 * f['amplitude']:.2f} mm.", "",
              "| U (m/s) | unstable (mm) | 2-sigma | stable (mm) | 2-sigma |", "|---|---|---|---|---|"]
        for r in d["prediction"]["branch"]:
            cells = [f"{r['U']:.3f}"]
            for kind in ("unstable", "stable"):
                x = r[kind]
                if x is None:
                    cells += ["-", "-"]
                else:
                    lo = "?" if x["lower"] is None else f"{1e3 * x['lower']:.2f}"
                    hi = "?" if x["upper"] is None else f"{1e3 * x['upper']:.2f}"
                    cells += [f"{1e3 * x['amplitude']:.2f}", f"[{lo}, {hi}]"]
            L.append("| " + " | ".join(cells) + " |")
        if self.comparison is not None:
            L += ["", "## 5. Model structure", "", "```", self.comparison.table(), "```", "", self.comparison.verdict]
        L += ["", f"Convention: {CONVENTION}", ""]
        return "\n".join(L)

    # ------------------------------------------------------------------ plot
    def plot(self, fig=None):
        """Bifurcation diagram: the identified branch with its 2-sigma band and the measured LCOs.

        Parameters
        ----------
        fig : matplotlib.figure.Figure, optional
            Figure to draw in (default a new one).

        Returns
        -------
        matplotlib.figure.Figure
            The figure (not shown).
        """
        import matplotlib.pyplot as plt

        fig = fig or plt.figure(figsize=(7, 4.5))
        ax = fig.add_subplot(111)
        pr = self.prediction
        br = pr.quantities.branch
        s = self.calibration.scale
        if br is not None:
            j = br.state_index(self.measurements.state)
            a = 1e3 * br.harmonics[:, j]
            st = np.asarray(br.stable)
            ax.plot(np.where(st, br.values / s, np.nan), np.where(st, a, np.nan), "k-", label="identified model: stable")
            ax.plot(np.where(~st, br.values / s, np.nan), np.where(~st, a, np.nan), "k--", label="identified model: unstable")
        for y, sd, col in ((pr.unstable, pr.unstable_std, "C0"), (pr.stable, pr.stable_std, "C2")):
            ok = np.isfinite(y) & np.isfinite(sd)
            if ok.sum() >= 2:
                ax.fill_between(pr.speeds[ok], 1e3 * (y - K_SIGMA * sd)[ok], 1e3 * (y + K_SIGMA * sd)[ok], color=col,
                                alpha=0.25, lw=0)
        m = self.measurements
        ax.plot(m.wind_speed, 1e3 * m.amplitude, "o", mfc="none", mec="C3", label="measured unstable (CBC, fitted)")
        if self.stable_measurements is not None:
            sm = self.stable_measurements
            ax.plot(sm.wind_speed, 1e3 * sm.amplitude, "o", color="C3", label="measured stable (not fitted)")
        ax.errorbar([pr.fold_speed], [1e3 * pr.fold_amplitude], xerr=[K_SIGMA * pr.fold_std], fmt="s", color="C1", ms=5,
                    label=f"fold {pr.fold_speed:.2f} $\\pm$ {K_SIGMA * pr.fold_std:.2f} m/s (2$\\sigma$)")
        ax.axvline(self.calibration.flutter_speed, color="0.5", ls=":", lw=0.8)
        ax.set_xlabel("wind speed U (m/s)")
        ax.set_ylabel("heave first-harmonic amplitude (mm)")
        ax.set_title(f"{'+'.join(self.fit.names)}; calibration {self.calibration.method}", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        return fig

    # ------------------------------------------------------------------ model file
    def write_model(self, path: str | Path) -> Path:
        """Write the identified model (TOML, :func:`~normalform.identify.write_identified_model`).

        Parameters
        ----------
        path : str or Path
            The ``.toml`` file.

        Returns
        -------
        Path
            The path written.

        Raises
        ------
        ModelFileError
            The path is not ``.toml`` or a covariance is not finite (a parameter not identifiable).
        """
        sysm = self.identified_model
        names = list(self.joint_names)
        vals = [float(sysm.defaults[n]) for n in names]
        cal = self.calibration
        lin = self.linear
        method = (f"free decay ({self.record.name}, {self.record.selection.get('segment')} segment): prediction-error "
                  f"fit of {', '.join(lin.greybox.par.free)} and the initial state, Newey-West covariance; "
                  f"flutter-speed calibration {cal.method}"
                  + (f" ({cal.parameter} x {cal.factor:.6g})" if cal.parameter else "")
                  + (", fitted with the nonlinear coefficients, the free-decay flutter speed a prior"
                     if cal.joint_std is not None else "")
                  + f" (CBC flutter speed, Fig. 8: {cal.flutter_cbc.speed:.5g} +- {cal.flutter_cbc.speed_std:.2g} m/s); "
                  f"{self.fit_forward} fit of {', '.join(self.fit.names)} to {self.measurements.n} unstable LCOs "
                  f"({self.measurements.column})"
                  + (f", {', '.join(self.fit.fixed)} held at 0" if self.fit.fixed else "")
                  + "; covariance by the delta method (linear, calibration and LCO noise independent)")
        data = [Path(s).name for s in self.sources]
        conf = self.record.selection.get("configuration")
        if conf:
            data.append(f"configuration={conf}")
        header = ("Identified by normalform identify run (normalform.identify.identify_run).\n"
                  f"Flutter speed {cal.flutter_speed:.6g} m/s; fold {self.prediction.fold_speed:.6g} m/s.")
        return write_identified_model(path, sysm, parameters=names, values=vals, covariance=self.joint_covariance,
                                      method=method, data=data, header=header)


def _default_speeds(meas, stable, U_f):
    pts = list(meas.wind_speed) + ([] if stable is None else list(stable.wind_speed))
    lo = math.floor(min(pts) - 1.0)
    grid = np.arange(lo, U_f + 1e-9, 0.5)
    return np.unique(np.round(np.concatenate([grid, pts]), 6))


def identify_run(model, free_decay, lco, *, configuration: str | None = None, free: Sequence[str] | None = None,
                 parametrisation=None, forward: str = "continuation", order: int = 5,
                 structure: Sequence[str] = ("k_a2", "k_a3"), compare: Sequence[Sequence[str]] | bool | None = None,
                 predict_at: Sequence[float] | None = None, calibration: str = "aero-factor", bracket=None,
                 branch: str | None = None, segment: str = "auto", records=None, profile: bool = True,
                 column: str = "heave_amp_cbc_m", max_nfev: int = 40, progress: Progress = False) -> IdentificationRun:
    """Free decay -> linear model -> flutter calibration -> nonlinear fit -> predicted branch.

    The whole identification of paper 001, Section 5, in one call (``normalform identify
    run``): the linear grey-box fit (5.7)-(5.10) of the free decay, the flutter speed of the
    identified model and of the LCOs (Fig. 8), the calibration, the fit (5.13) of the nonlinear
    coefficients to the unstable LCOs, and the predicted branch through the fold with 2-sigma
    bands.

    Parameters
    ----------
    model : System or str or Path
        The rig's structure (a System or a model file); its values start the fits.
    free_decay : str or Path
        Free-decay CSV (``t_s, heave_m, pitch_rad[, in_id_segment][, rig_configuration]``).
    lco : str or Path
        LCO CSV (``wind_speed_m_s, heave_amp_cbc_m, frequency_cbc_hz[, rig_configuration,
        branch]``).
    configuration : str, optional
        Keep the rows of this ``rig_configuration`` (both files).
    free : sequence of str, optional
        Identified linear parameters by name (default: stiffness and damping of both degrees
        of freedom).
    parametrisation : GreyBoxParametrisation, optional
        The linear unknowns instead of ``free``.
    forward : {"continuation", "normal-form", "simplest"}, default "continuation"
        The nonlinear fit's forward model (the branch is always predicted by continuation).
    order : int, default 5
        Order of a normal-form forward model.
    structure : sequence of str, default ("k_a2", "k_a3")
        The fitted nonlinear coefficients (the paper's).
    compare : sequence of sequence of str or bool, optional
        Structures to compare (``True``: :data:`~normalform.identify.DEFAULT_STRUCTURES`).
    predict_at : sequence of float, optional
        Wind speeds of the predicted branch (default: the measured speeds and a 0.5 m/s grid up
        to the flutter speed).
    calibration : {"aero-factor", "wind-speed", "none", "auto"}, default "aero-factor"
        ``"auto"``: the aero factor only when the free-decay model's flutter speed differs
        significantly from CBC's.
    bracket : sequence of two floats, optional
        Hopf bracket (default: the model's, widened until the flutter speed is found).
    branch : {"unstable", "stable"}, optional
        LCO branch filter (default ``unstable`` when the file has a ``branch`` column).
    segment : str, default "auto"
        Free-decay segment (see :func:`load_free_decay`).
    records : str or Path, optional
        The free-decay records file (see :func:`load_free_decay`).
    profile : bool, default True
        Compute the profile-likelihood intervals (coefficients and fold).
    column : str, default "heave_amp_cbc_m"
        Amplitude column of the LCO file.
    max_nfev : int, default 40
        Evaluation budget of the nonlinear fit per stage.
    progress : bool or callable, default False
        True prints the stages; a callable receives a :class:`~normalform.progress.ProgressEvent`
        per step: task ``"identify"`` for the chain's own stages (``done`` stages of ``total``;
        ``data["stage"]`` is ``"linear"``, ``"calibration"``, ``"nonlinear"``, ``"profile"``,
        ``"prediction"``, ``"structures"``, ``"done"``), and the events of the functions it calls
        (tasks ``"fit_free_decay"``, ``"fit_lco_branch"``, ``"profile"``, ``"predict_lco_branch"``,
        ``"compare_structures"``).

    Returns
    -------
    IdentificationRun
        Every stage's result, the identified model and the timings.

    Raises
    ------
    DataError
        Unreadable or inconsistent data (see :func:`load_free_decay`,
        :func:`load_lco_measurements`).
    FlutterSpeedMismatchError
        A measured unstable LCO lies at or above the (calibrated) model's flutter speed.
    InfeasibleStartError
        No start gives a computable unstable branch through the data.
    HopfNotFoundError
        The identified model has no Hopf point in the widened bracket.

    Warns
    -----
    IdentifiabilityWarning
        A nonlinear coefficient's standard error exceeds its value
        (:attr:`IdentificationRun.not_identified`; also in ``to_dict()["nonlinear"]``).

    See Also
    --------
    fit_free_decay, calibrate_flutter, fit_lco_branch, predict_lco_branch

    Examples
    --------
    A cheap run on synthetic measurements (normal-form forward model, one predicted speed, no
    profiles, a few seconds); the rig's shipped data (``datasets.path("flutter_rig", ...)``) with
    the rig model take a few minutes:

    >>> from normalform.oracles import typical_section
    >>> rig = typical_section()  # a two-dof typical section, quasi-steady aero: a stand-in for the rig
    >>> import pathlib, tempfile
    >>> import numpy as np
    >>> from normalform.identify import BranchForward, identify_run, simulate_free_decay
    >>> soft = rig.with_defaults(k_a2=0.0)  # a softening cubic pitch spring only
    >>> folder = pathlib.Path(tempfile.mkdtemp())  # synthetic measurements in the shipped CSV formats
    >>> rec = simulate_free_decay(soft, {}, {"h": 0.01, "alpha": 0.02}, N=2000, Ts=2e-3,
    ...                           noise=(1e-5, 1e-4), rng=0, method="expm")
    >>> np.savetxt(folder / "free_decay.csv", np.column_stack([rec.t, rec.y]), delimiter=",",
    ...            header="t_s,heave_m,pitch_rad", comments="")
    >>> U = np.array([11.0, 11.4, 11.8, 12.1])
    >>> A = BranchForward(soft, ["k_a3"]).unstable([-8000.0], U).amplitude * [1.01, 0.99, 1.005, 0.995]
    >>> np.savetxt(folder / "lco.csv", np.column_stack([U, A, [2.37, 2.375, 2.38, 2.385]]), delimiter=",",
    ...            header="wind_speed_m_s,heave_amp_cbc_m,frequency_cbc_hz", comments="")
    >>> run = identify_run(soft, folder / "free_decay.csv", folder / "lco.csv", structure=["k_a3"],
    ...                    forward="normal-form", calibration="none", profile=False, predict_at=[11.0])
    >>> run.linear_hopf.value > run.prediction.fold_speed
    True
    >>> value, std = run.nonlinear_value("k_a3")
    >>> abs(value + 8000.0) < 2 * std
    True
    """
    report = TaskReporter(progress, "identify", 5 + bool(profile) + bool(compare))
    progress = report.callback  # one printer for every stage
    times: dict = {}
    t0 = time.perf_counter()
    base = load_model(model)
    if branch not in (None, "unstable"):
        raise DataError(f"the nonlinear fit uses the unstable LCOs (branch 'unstable'), not {branch!r}; measured stable "
                        f"LCOs in the same file are read for comparison automatically.")
    if forward not in ("continuation", "normal-form", "normal_form", "simplest"):
        raise ParameterError(f"--forward must be continuation, normal-form or simplest, got {forward!r}.")
    rec = load_free_decay(free_decay, records, segment=segment, configuration=configuration)
    meas = load_lco_measurements(lco, column=column, configuration=configuration, branch=branch)
    stable = None
    try:
        stable = load_lco_measurements(lco, column=column, configuration=configuration, branch="stable", min_points=1)
    except DataError:
        stable = None
    times["load"] = time.perf_counter() - t0
    # 1. linear model
    t1 = time.perf_counter()
    report("linear", f"free decay {rec.name}: {rec.n} samples ({rec.selection.get('segment')})", done=0,
           samples=rec.n)
    par = parametrisation or free_parametrisation(base, free, outputs=rec.outputs)
    lin = fit_free_decay(base, rec, par, progress=progress)
    hpe = lin.hopf(bracket=bracket)
    report("linear", f"{', '.join(f'{k} = {v:.6g}' for k, v in lin.model_values.items())}; "
           f"flutter speed {hpe.value:.4f} +- {hpe.value_std_hac:.4f} m/s", values=dict(lin.model_values),
           flutter_speed=float(hpe.value), flutter_speed_std=float(hpe.value_std_hac))
    times["linear"] = time.perf_counter() - t1
    # 2. calibration
    t1 = time.perf_counter()
    fl = flutter_from_lcos(meas)
    free_model = [n for n in par.free if n in base.parameter_names]
    idx = [par.free.index(n) for n in free_model]
    lin_cov = lin.covariance_hac[np.ix_(idx, idx)]
    cal = calibrate_flutter(lin.identified_model(), fl, linear_speed=hpe.value, linear_std=hpe.value_std_hac,
                            linear_names=free_model, linear_covariance=lin_cov, method=calibration, hopf=hpe.hopf,
                            meas=meas)
    report("calibration", repr(cal), method=cal.method, flutter_speed=float(cal.flutter_speed))
    times["calibration"] = time.perf_counter() - t1
    # 3. nonlinear fit
    t1 = time.perf_counter()
    # the aero factor is fitted with the coefficients when the forward model is continuation; a
    # normal-form kernel would be rebuilt for every factor, so it keeps the Fig. 8 match
    joint = cal.method == "aero-factor" and forward == "continuation"
    fit = fit_lco_branch(cal.model, meas, tuple(structure), scale=cal.scale, hopf=cal.hopf, forward=forward, order=order,
                         max_nfev=max_nfev, calibrate=cal.parameter if joint else None,
                         prior=(hpe.value, hpe.value_std_hac) if joint else None, progress=progress)
    if joint:
        cal = joint_calibration(cal, fit)
        report("calibration", cal.decision, done=report.done, method=cal.method)
    fit_forward = fit.forward.kind
    if forward != "continuation":  # the branch is predicted by continuation: refit nothing, switch the forward
        from dataclasses import replace

        fit = replace(fit, forward=BranchForward(fit.model, fit.names, meas.state, hopf=fit.forward.hopf))
    times["nonlinear"] = time.perf_counter() - t1
    report("nonlinear", f"{'+'.join(fit.names)} = {np.round(fit.estimate, 4).tolist()}",
           estimate=dict(zip(fit.names, map(float, fit.estimate))))
    if profile:
        t1 = time.perf_counter()
        # conditional on a jointly fitted calibration factor: its uncertainty is the prior's, in the bands
        fit = fit.with_profile(K_SIGMA, names=tuple(structure), fixed=(cal.parameter,) if joint else (),
                               progress=progress)
        times["profile"] = time.perf_counter() - t1
        report("profile", f"{len(structure)} profile interval(s)")
    # 4. prediction
    t1 = time.perf_counter()
    speeds = np.asarray(predict_at, dtype=float) if predict_at is not None else _default_speeds(meas, stable, cal.flutter_speed)
    if speeds.ndim != 1 or speeds.size == 0 or np.any(speeds <= 0) or not np.all(np.isfinite(speeds)):
        raise DataError(f"--predict-at needs positive wind speeds, got {speeds.tolist()}.")
    pred = predict_lco_branch(fit, speeds, calibration=None if joint else cal, profile=profile, progress=progress)
    times["prediction"] = time.perf_counter() - t1
    report("prediction", repr(pred), fold_speed=pred.fold_speed, fold_std=pred.fold_std)
    # 5. structures
    comp = None
    if compare:
        t1 = time.perf_counter()
        sts = DEFAULT_STRUCTURES if compare is True else [tuple(s) for s in compare]
        comp = compare_structures(cal.model, meas, sts, fit_options=dict(scale=cal.scale, hopf=cal.hopf, forward=forward,
                                                                         order=order, max_nfev=max_nfev),
                                  fits={tuple(fit.names): fit} if forward == "continuation" and not joint else None,
                                  progress=progress)
        times["structures"] = time.perf_counter() - t1
        report("structures", comp.verdict)
    # covariance of the nonlinear coefficients with the calibration's variance, and the joint one
    p_nl = len(fit.names)
    sidx = [fit.names.index(n) for n in structure]
    if joint:
        cov_nl = fit.covariance[np.ix_(sidx, sidx)]
        joint_names, joint_cov = _joint_covariance_fitted(free_model, lin_cov, cal, fit)
    else:
        dth = np.asarray(pred.gradient.get("theta_per_factor", np.zeros(p_nl)), dtype=float)
        cov_nl = fit.covariance + np.outer(dth, dth) * cal.propagation_std**2
        joint_names, joint_cov = _joint_covariance(free_model, lin_cov, cal, fit, dth)
    ident = cal.apply_to(fit.model.with_defaults(**lin.model_values))
    ident = ident.with_defaults(**fit.values())
    if ident.hopf is not None and ident.hopf.bracket is not None:
        from dataclasses import replace

        Uf = cal.flutter_speed
        if not ident.hopf.bracket[0] < Uf < ident.hopf.bracket[1]:
            ident = replace(ident, hopf=replace(ident.hopf, bracket=(round(0.5 * Uf, 3), round(1.5 * Uf, 3))))
    sources = (str(free_decay), str(lco))
    times["total"] = time.perf_counter() - t0
    run = IdentificationRun(model=base, linear=lin, linear_hopf=hpe, flutter=fl, calibration=cal, fit=fit, prediction=pred,
                            comparison=comp, measurements=meas, stable_measurements=stable, record=rec,
                            nonlinear_covariance=cov_nl, identified_model=ident, joint_names=tuple(joint_names),
                            joint_covariance=joint_cov, timings={k: float(v) for k, v in times.items()}, sources=sources,
                            fit_forward=fit_forward)
    if run.not_identified:
        warnings.warn(
            f"{', '.join(run.not_identified)} not identified by these data (standard error larger than the value: "
            + ", ".join(f"{n} = {run.nonlinear_value(n)[0]:.4g} +- {run.nonlinear_value(n)[1]:.3g}"
                        for n in run.not_identified)
            + "); fit fewer coefficients, use the continuation forward model, or add LCO records further "
            "from the Hopf point", IdentifiabilityWarning, stacklevel=2)
    report("done", repr(run))
    return run


def _joint_covariance_fitted(lin_names, lin_cov, cal, fit):
    """Joint covariance when the calibration factor was fitted with the coefficients (a prior on U_f).

    ``u = (rho, theta)`` has the fit's covariance ``Sigma_u`` (the prior counted as an observation
    of variance ``sd_0^2``); it depends on the linear parameters only through the prior's
    ``U_0 = U_f(theta_lin)``: ``du/dU_0 = D = (J^T J)^+ J_0^T s_A / sd_0`` (``J_0`` the prior's row), so
    ``Cov(u, theta_lin) = D g Sigma_lin`` (``g = dU_f/dtheta_lin``) and ``C = T blockdiag(Sigma_lin,
    Sigma_u - D sd_0^2 D^T) T^T`` with ``T = [[I, 0], [D g, I]]`` (the second block made PSD).
    """
    pl, pu = len(lin_names), len(fit.names)
    names = list(lin_names) + list(fit.names)
    U0, sd0, sA = fit.prior
    J = np.asarray(fit.jacobian, dtype=float)
    D = scaled_gauss_newton(J).solve(J[-1]) * sA / sd0
    g = np.asarray(cal.linear_gradient if cal.linear_gradient is not None else np.zeros(pl), dtype=float)
    var0 = float(g @ lin_cov @ g) if pl else sd0**2
    A = fit.covariance - np.outer(D, D) * var0
    w, V = np.linalg.eigh(0.5 * (A + A.T))
    A = (V * np.maximum(w, 0.0)) @ V.T
    S = np.zeros((pl + pu, pl + pu))
    S[:pl, :pl] = lin_cov
    S[pl:, pl:] = A
    T = np.eye(pl + pu)
    T[pl:, :pl] = np.outer(D, g)
    C = T @ S @ T.T
    return names, 0.5 * (C + C.T)


def _joint_covariance(lin_names, lin_cov, cal, fit, dth):
    """Covariance of (linear parameters, calibrated parameter, nonlinear coefficients) by the delta method.

    Independent sources: the linear estimate (``Sigma_lin``), the CBC flutter speed (``var U_cbc``)
    and the LCO noise (``Sigma_nl``, conditional on the calibration).  The calibrated parameter
    ``b c`` (``rho = kappa rho0`` or ``U_scale = s``) depends on the first two (so sampled models keep
    the calibrated flutter speed); the coefficients depend on the calibrated flutter speed (CBC's,
    or the linear model's for ``"none"``) through ``dtheta/dc dc/dU_f``:
    ``C = T blockdiag(Sigma_lin, var U_cbc, Sigma_nl) T^T``.
    """
    pl, pn = len(lin_names), len(fit.names)
    calibrated = cal.method != "none"
    names = list(lin_names) + ([cal.parameter] if calibrated else []) + list(fit.names)
    nb = pl + 1 + pn
    S = np.zeros((nb, nb))
    S[:pl, :pl] = lin_cov
    S[pl, pl] = cal.flutter_cbc.speed_std ** 2
    S[pl + 1:, pl + 1:] = fit.covariance
    rows = []
    T_lin = np.zeros((pl, nb))
    T_lin[:, :pl] = np.eye(pl)
    rows.append(T_lin)
    if calibrated:
        dc = np.concatenate([np.asarray(cal.gradient["theta"], dtype=float), [float(cal.gradient["cbc"])], np.zeros(pn)])
        rows.append((cal.base_value * dc)[None, :])
    src = cal.flutter_sources
    dUf = np.concatenate([np.asarray(src.get("theta", np.zeros(pl)), dtype=float), [float(src.get("cbc", 0.0))],
                          np.zeros(pn)])
    T_nl = np.zeros((pn, nb))
    T_nl[:, pl + 1:] = np.eye(pn)
    T_nl += np.outer(dth * cal.dfactor_dflutter, dUf)
    rows.append(T_nl)
    T = np.vstack(rows)
    C = T @ S @ T.T
    return names, 0.5 * (C + C.T)
