"""``normalform identify``: system identification from the rig's CSV measurements.

The handler, dispatched through :data:`normalform.cli.HANDLERS` (the parser is in
:mod:`normalform.cli._arguments`).  Three steps:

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
from ..errors import OptionError, ParameterError
from ._support import check_arguments, check_assignments, check_output, parameter_assignments, save_figure, write_text
from ..model._system import load_model
from ..identify import authors_parametrisation, fit_free_decay, fit_lco_amplitudes, flutter_from_lcos, free_parametrisation, load_free_decay, load_lco_measurements, paper_parametrisation, predict_branch
from ..identify._pipeline import identify_run
from ..progress import print_event

__all__ = ["run_identify"]


def _set(items) -> dict[str, Any]:
    """``--set`` items as exact values (:func:`~normalform.cli._support.parameter_assignments`)."""
    return parameter_assignments(items)


def _emit(doc, args):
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
    start = {k: float(over.pop(k)) for k in ("k_a2", "k_a3") if k in over}
    if over:
        model = model.with_defaults(**over)
    fit = fit_lco_amplitudes(model, meas, args.forward, order=args.order, start=start or None,
                             k2_reference=args.k2_reference,
                             progress=print_event if args.progress else None)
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
    if text is None:
        return None
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise OptionError(f"{flag} expects comma-separated names, got {text!r}.")
    return names


def _run_pipeline(args) -> int:
    """``normalform identify run``: options validated before anything is computed (``--output`` and
    ``--plot`` by :func:`~normalform.cli._support.check_arguments` already)."""
    from pathlib import Path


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
    progress = None if args.quiet else print_event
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
