"""``normalform identify``: system identification from the rig's CSV measurements.

Wiring (in :mod:`normalform.cli`)::

    from .identify.cli import add_identify_command, run_identify
    _EXTENSIONS.append((add_identify_command, run_identify))

``run_identify(args)`` returns ``None`` for other commands.  Three steps:

* ``normalform identify run MODEL --free-decay FILE --lco FILE`` -- the whole chain
  (:func:`normalform.identify.identify_run`): free decay -> linear grey-box model -> flutter-speed
  calibration against CBC -> robust nonlinear fit -> predicted branch with 2-sigma bands
  (``--output-model`` writes the identified model file);
* ``normalform identify linear MODEL FREE_DECAY.csv`` -- grey-box fit (5.7)-(5.10) and the
  identified model's Hopf point (with ``--lco`` also the flutter speed from the LCOs, Fig. 8);
* ``normalform identify nonlinear MODEL LCO.csv`` -- k_a2, k_a3 from unstable-LCO amplitudes
  (5.12)-(5.14) with the normal form (``--order``) or ``--forward continuation``.
"""

from __future__ import annotations

import json
import math
import sys
from typing import Any

__all__ = ["add_identify_command", "run_identify"]

EXAMPLES = """\
examples:
  normalform identify run models/flutter_rig.py --free-decay normalform/datasets/flutter_rig/free_decay_model1.csv \\
      --lco normalform/datasets/flutter_rig/lco_unstable_model1.csv --predict-at 14.9,15.7,16.5,17.2 \\
      --output-model rig_identified.toml --format md
  normalform identify run rig_identified.toml --free-decay FD.csv --lco LCO.csv --configuration model2 \\
      --structure k_a2,k_a3,k_a5 --compare --plot branch.png -o run.json
  normalform identify linear models/flutter_rig.py normalform/datasets/flutter_rig/free_decay_model1.csv \\
      --parametrisation authors --w-a 17.718582566246432 --lco normalform/datasets/flutter_rig/lco_unstable_model1.csv
  normalform identify nonlinear models/flutter_rig.py normalform/datasets/flutter_rig/lco_unstable_model1.csv --order 3
  normalform identify nonlinear models/flutter_rig.py LCO.csv --forward continuation --branch -o fit.json
Column formats: free decay t_s, heave_m, pitch_rad[, in_id_segment][, rig_configuration]; LCOs wind_speed_m_s,
heave_amp_cbc_m, frequency_cbc_hz[, rig_configuration, branch] (SI units; other units are rejected).
"""


def _set(items) -> dict[str, float]:
    from ..errors import ModelFileError
    from ..model._expressions import parse_assignment  # data, never evaluated as Python

    out = {}
    for item in items or []:
        name, value = parse_assignment(item)
        try:
            out[name] = float(value)
        except (TypeError, OverflowError):
            raise ModelFileError(f"--set {name}: {value} is not a finite real number.") from None
    return out


def add_identify_command(subparsers) -> Any:
    """Register ``identify`` (sub-steps ``linear`` and ``nonlinear``) on an argparse subparsers object."""
    import argparse

    p = subparsers.add_parser("identify", help="identify the linear model from a free decay, or the nonlinear "
                                               "stiffness from measured LCOs (paper 001, Section 5)",
                              description=__doc__.split("\n\n")[0], epilog=EXAMPLES,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="identify_step", required=True, metavar="STEP")
    run = sub.add_parser("run", help="free decay -> linear model -> flutter calibration -> nonlinear fit -> branch",
                         description="End-to-end identification of a rig configuration (paper 001, Section 5).",
                         epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    run.add_argument("model", help="model file (.py defining `model`, or .toml, e.g. an identified model)")
    run.add_argument("--free-decay", required=True, metavar="FILE",
                     help="zero-wind free decay CSV (t_s, heave_m, pitch_rad[, in_id_segment])")
    run.add_argument("--lco", required=True, metavar="FILE", help="CBC LCO CSV (wind_speed_m_s, heave_amp_cbc_m, ...)")
    run.add_argument("--configuration", metavar="NAME", help="keep the rows with rig_configuration == NAME")
    run.add_argument("--branch", choices=("unstable",), help="LCO branch fitted (default: unstable rows when the file "
                                                             "has a branch column)")
    run.add_argument("--free", metavar="NAMES", help="identified linear parameters, e.g. k_a,c_a,k_h,c_h (default: "
                                                     "stiffness and damping of both degrees of freedom)")
    run.add_argument("--calibration", choices=("aero-factor", "wind-speed", "none", "auto"), default="aero-factor",
                     help="make the model's flutter speed agree with CBC's: an aerodynamic factor on rho (default), "
                          "the authors' wind-speed normalisation, none, or auto (the aero factor only when the two "
                          "differ by 2 sigma or more)")
    run.add_argument("--forward", choices=("continuation", "normal-form", "simplest"), default="continuation",
                     help="forward model of the nonlinear fit (the branch is always predicted by continuation)")
    run.add_argument("--order", type=int, default=5, help="normal-form order for --forward normal-form/simplest (5)")
    run.add_argument("--structure", metavar="NAMES", default="k_a2,k_a3",
                     help="fitted nonlinear coefficients (default k_a2,k_a3; candidates k_a5, k_h3, c_a3, ...)")
    run.add_argument("--compare", nargs="?", const="default", metavar="S1;S2",
                     help="compare structures (leave-one-out, AICc): ';'-separated lists, or the default set")
    run.add_argument("--predict-at", metavar="U1,U2,...", help="wind speeds (m/s) of the predicted branch")
    run.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                     help="Hopf bracket (default: the model's, widened until the flutter speed is found)")
    run.add_argument("--records", metavar="FILE", help="free_decay_records.csv (default: next to the free decay)")
    run.add_argument("--no-profile", action="store_true", help="skip the profile-likelihood intervals")
    run.add_argument("--output-model", metavar="FILE", help="write the identified model (TOML) to FILE")
    run.add_argument("--format", choices=("json", "md"), default="json")
    run.add_argument("--plot", metavar="FILE", help="save the bifurcation diagram with the bands")
    run.add_argument("--output", "-o", help="write the result to FILE (default: stdout)")
    run.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    lin = sub.add_parser("linear", help="grey-box prediction-error fit of a zero-wind free decay (5.7)-(5.10)",
                         epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    lin.add_argument("model")
    lin.add_argument("free_decay", help="free-decay CSV (t_s, heave_m, pitch_rad[, in_id_segment])")
    lin.add_argument("--records", help="free_decay_records.csv (default: next to the CSV, if present)")
    lin.add_argument("--all-rows", action="store_true", help="fit all rows (same as --segment all)")
    lin.add_argument("--parametrisation", choices=("free", "paper", "authors"), default="free",
                     help="free: the --free parameters and the full x0 (default: stiffness and damping of both "
                          "degrees of freedom); paper: I_a, c_a, c_h, h'(0), alpha'(0); authors: r_a, c_a, c_h, full x0")
    lin.add_argument("--free", metavar="NAMES", help="identified parameters for --parametrisation free, e.g. k_a,c_a")
    lin.add_argument("--w-a", type=float, help="measured pitch frequency (rad/s); k_a = I_a w_a^2 (paper, authors)")
    lin.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"), help="Hopf bracket (default: widened)")
    lin.add_argument("--segment", choices=("id", "auto", "all"), default="id",
                     help="in_id_segment rows (default), auto (those, or detected after the release), all rows")
    lin.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a model default")
    lin.add_argument("--lco", help="also estimate the flutter speed/frequency from this LCO CSV (Fig. 8)")
    lin.add_argument("--plot", metavar="FILE", help="save the free-decay fit figure")
    lin.add_argument("--output", "-o", help="write the JSON result to FILE (default: stdout)")
    non = sub.add_parser("nonlinear", help="fit k_a2, k_a3 to unstable-LCO amplitudes (5.12)-(5.14)",
                         epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    non.add_argument("model")
    non.add_argument("lco", help="LCO CSV (wind_speed_m_s, heave_amp_cbc_m, ...)")
    non.add_argument("--column", default="heave_amp_cbc_m", help="amplitude column (default heave_amp_cbc_m)")
    non.add_argument("--configuration", metavar="NAME", help="keep the rows with rig_configuration == NAME")
    non.add_argument("--lco-branch", choices=("unstable",), help="LCO branch filter (default: the unstable rows when "
                                                                 "the file has a branch column)")
    non.add_argument("--forward", choices=("normal_form", "simplest", "continuation"), default="normal_form")
    non.add_argument("--order", type=int, default=3, help="normal-form order (3, 5, ...)")
    non.add_argument("--k2-reference", type=float, help="k_a2 held here when only l1 is identifiable")
    non.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a model default (e.g. start)")
    non.add_argument("--branch", action="store_true", help="continue the identified model: fold and stable branch")
    non.add_argument("--plot", metavar="FILE", help="save the bifurcation diagram (needs --branch)")
    non.add_argument("--progress", action="store_true")
    non.add_argument("--output", "-o", help="write the JSON result to FILE (default: stdout)")
    return p


def _emit(doc, args):
    from ._support import write_text

    text = json.dumps(doc, indent=2, default=lambda o: None if isinstance(o, float) and not math.isfinite(o) else str(o))
    if args.output:
        write_text(args.output, text)
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text + "\n")


def _finite(x):
    return float(x) if math.isfinite(x) else None


def run_identify(args) -> int | None:
    """Run ``normalform identify``; ``None`` if ``args`` is another command."""
    if getattr(args, "command", None) != "identify":
        return None
    from ..errors import OptionError, ParameterError
    from ..model._system import load_model
    from ..identify import (authors_parametrisation, fit_free_decay, fit_lco_amplitudes, flutter_from_lcos, load_free_decay,
                   load_lco_measurements, paper_parametrisation, predict_branch)

    from ._support import check_arguments, check_assignments, save_figure

    check_arguments(args)
    if getattr(args, "w_a", None) is not None and not args.w_a > 0:
        raise OptionError(f"--w-a {args.w_a}: the pitch frequency must be positive (rad/s).")
    if getattr(args, "order", None) is not None and args.order < 3:
        raise OptionError(f"--order {args.order}: the normal form starts at order 3; give --order 3, 5, ...")
    if getattr(args, "plot", None) and args.identify_step == "nonlinear" and not args.branch:
        raise OptionError("--plot draws the identified branch: add --branch.")
    if args.identify_step == "run":
        return _run_pipeline(args)
    over = _set(args.set)  # checked before the model is loaded
    model = load_model(args.model)
    for name in check_assignments(args.set):
        if name not in model.parameter_names:
            raise ParameterError(str(model._unknown_parameter(name, "--set")))
    if args.identify_step == "linear":
        if over:
            model = model.with_defaults(**over)
        seg = None if args.all_rows or args.segment == "all" else args.segment
        rec = load_free_decay(args.free_decay, args.records, segment=seg)
        if args.parametrisation == "free":
            from ..identify import free_parametrisation

            par = free_parametrisation(model, _names(args.free, "--free"), outputs=rec.outputs)
        else:
            par = (authors_parametrisation if args.parametrisation == "authors" else paper_parametrisation)(model, args.w_a)
        fit = fit_free_decay(model, rec, par)
        hp = fit.hopf(bracket=args.bracket)
        doc = {"linear": fit.to_dict(), "hopf": {"value": hp.value, "std": hp.value_std, "std_hac": hp.value_std_hac,
                                                 "omega": hp.omega, "frequency_hz": hp.frequency_hz,
                                                 "frequency_std_hz": hp.frequency_std_hz}}
        print(repr(fit), file=sys.stderr)
        print(repr(hp), file=sys.stderr)
        if args.lco:
            fl = flutter_from_lcos(load_lco_measurements(args.lco))
            doc["flutter_from_lcos"] = {"speed": fl.speed, "speed_std": fl.speed_std, "frequency_hz": fl.frequency_hz,
                                        "frequency_std_hz": fl.frequency_std_hz,
                                        "compare": fl.compare(hp.value, hp.value_std_hac, hp.frequency_hz,
                                                              hp.frequency_std_hz)}
            print(repr(fl), file=sys.stderr)
        if args.plot:
            save_figure(fit.plot(), args.plot, dpi=120, bbox_inches="tight")
        _emit(doc, args)
        return 0
    meas = load_lco_measurements(args.lco, column=args.column, configuration=args.configuration,
                                 branch=args.lco_branch)
    start = {k: over.pop(k) for k in ("k_a2", "k_a3") if k in over}
    if over:
        model = model.with_defaults(**over)
    fit = fit_lco_amplitudes(model, meas, args.forward, order=args.order, start=start or None,
                             k2_reference=args.k2_reference, progress=args.progress)
    print(repr(fit), file=sys.stderr)
    doc = {"nonlinear": fit.to_dict()}
    doc["nonlinear"]["parameters"] = {k: {kk: _finite(vv) for kk, vv in v.items()}
                                      for k, v in doc["nonlinear"]["parameters"].items()}
    doc["nonlinear"]["correlation"] = _finite(fit.correlation)
    doc["nonlinear"]["condition"] = _finite(fit.condition)
    if args.branch:
        if not fit.identifiable:
            print("normalform: only l1 is identifiable at this order; the fold depends on k_a2 separately, "
                  "so the branch is computed at the reference k_a2 without a band.", file=sys.stderr)
        bp = predict_branch(fit)
        doc["branch"] = {"fold_speed": bp.fold_speed, "fold_speed_std": _finite(bp.fold_speed_std),
                         "fold_amplitude": bp.fold_amplitude, "fold_amplitude_std": _finite(bp.fold_amplitude_std),
                         "grid": bp.grid.tolist(), "unstable": [_finite(v) for v in bp.unstable],
                         "stable": [_finite(v) for v in bp.stable]}
        print(repr(bp), file=sys.stderr)
        if args.plot:
            save_figure(bp.plot(), args.plot, dpi=120, bbox_inches="tight")
    _emit(doc, args)
    return 0


def _names(text, flag):
    from ..errors import OptionError

    if text is None:
        return None
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise OptionError(f"{flag} expects comma-separated names, got {text!r}.")
    return names


def _run_pipeline(args) -> int:
    """``normalform identify run``: options validated before anything is computed (``--output`` and
    ``--plot`` by :func:`~normalform.cli_support.check_arguments` already)."""
    from pathlib import Path

    from ._support import check_output, save_figure, write_text
    from ..errors import OptionError, ParameterError
    from ..model._system import load_model
    from ..identify.pipeline import identify_run

    for flag, path in (("--free-decay", args.free_decay), ("--lco", args.lco), ("--records", args.records)):
        if path is not None and not Path(path).is_file():
            raise OptionError(f"{flag} {path!r}: no such file.")
    if args.output_model is not None:
        if Path(args.output_model).suffix != ".toml":
            raise OptionError(f"--output-model {args.output_model!r}: identified models are TOML files; give a name "
                              f"ending in .toml.")
        check_output(args.output_model, "--output-model", inputs=[args.model, args.free_decay, args.lco])
        outs = [str(x) for x in (args.output, args.plot) if x]
        if str(args.output_model) in outs:
            raise OptionError(f"--output-model and --output/--plot name the same file {args.output_model!r}.")
    speeds = None
    if args.predict_at:
        try:
            speeds = [float(x) for x in args.predict_at.split(",") if x.strip()]
        except ValueError:
            raise OptionError(f"--predict-at expects comma-separated speeds in m/s, got {args.predict_at!r}.") from None
        if not speeds or any(not (u > 0) or u != u or u == float("inf") for u in speeds):
            raise OptionError(f"--predict-at needs positive finite speeds (m/s), got {args.predict_at!r}.")
    if args.order % 2 == 0:
        raise OptionError(f"--order {args.order}: the normal form's orders are odd (3, 5, 7, ...).")
    structure = _names(args.structure, "--structure")
    compare = None
    if args.compare:
        compare = True if args.compare == "default" else [_names(x, "--compare") for x in args.compare.split(";")
                                                          if x.strip()]
    model = load_model(args.model)
    free = _names(args.free, "--free")
    for n in free or []:
        if n not in model.parameter_names:
            raise ParameterError(str(model._unknown_parameter(n, "--free")))
    progress = None if args.quiet else (lambda d: print(f"[identify] {d.get('stage', '')}: {d['message']}",
                                                       file=sys.stderr, flush=True))
    run = identify_run(model, args.free_decay, args.lco, configuration=args.configuration, free=free,
                       forward=args.forward, order=args.order, structure=structure, compare=compare,
                       predict_at=speeds, calibration=args.calibration, bracket=args.bracket, branch=args.branch,
                       records=args.records, profile=not args.no_profile, progress=progress)
    if args.output_model:
        run.write_model(args.output_model)
        print(f"wrote {args.output_model}", file=sys.stderr)
    if args.plot:
        save_figure(run.plot(), args.plot, dpi=120, bbox_inches="tight")
        print(f"wrote {args.plot}", file=sys.stderr)
    if args.format == "md":
        text = run.to_markdown()
        if args.output:
            write_text(args.output, text)
            print(f"wrote {args.output}", file=sys.stderr)
        else:
            sys.stdout.write(text)
    else:
        _emit(run.to_dict(), args)
    return 0
