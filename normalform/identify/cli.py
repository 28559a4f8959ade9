"""``normalform identify``: system identification from the rig's CSV measurements.

Wiring (in :mod:`normalform.cli`)::

    from .identify.cli import add_identify_command, run_identify
    _EXTENSIONS.append((add_identify_command, run_identify))

``run_identify(args)`` returns ``None`` for other commands.  Two steps:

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
  normalform identify linear models/flutter_rig.py normalform/datasets/flutter_rig/free_decay_model1.csv \\
      --parametrisation authors --w-a 17.718582566246432 --lco normalform/datasets/flutter_rig/lco_unstable_model1.csv
  normalform identify nonlinear models/flutter_rig.py normalform/datasets/flutter_rig/lco_unstable_model1.csv --order 3
  normalform identify nonlinear models/flutter_rig.py LCO.csv --forward continuation --branch -o fit.json
Column formats: free decay t_s, heave_m, pitch_rad[, in_id_segment]; LCOs wind_speed_m_s, heave_amp_cbc_m,
frequency_cbc_hz (SI units; other units are rejected).
"""


def _set(items) -> dict[str, float]:
    from ..errors import ModelFileError
    from ..expressions import parse_assignment  # data, never evaluated as Python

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
    lin = sub.add_parser("linear", help="grey-box prediction-error fit of a zero-wind free decay (5.7)-(5.10)",
                         epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    lin.add_argument("model")
    lin.add_argument("free_decay", help="free-decay CSV (t_s, heave_m, pitch_rad[, in_id_segment])")
    lin.add_argument("--records", help="free_decay_records.csv (default: next to the CSV, if present)")
    lin.add_argument("--all-rows", action="store_true", help="fit all rows, not only in_id_segment == 1")
    lin.add_argument("--parametrisation", choices=("paper", "authors"), default="authors",
                     help="paper: I_a, c_a, c_h, h'(0), alpha'(0); authors: r_a, c_a, c_h, full x0 (default)")
    lin.add_argument("--w-a", type=float, help="measured pitch frequency (rad/s); k_a = I_a w_a^2")
    lin.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a model default")
    lin.add_argument("--lco", help="also estimate the flutter speed/frequency from this LCO CSV (Fig. 8)")
    lin.add_argument("--plot", metavar="FILE", help="save the free-decay fit figure")
    lin.add_argument("--output", "-o", help="write the JSON result to FILE (default: stdout)")
    non = sub.add_parser("nonlinear", help="fit k_a2, k_a3 to unstable-LCO amplitudes (5.12)-(5.14)",
                         epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    non.add_argument("model")
    non.add_argument("lco", help="LCO CSV (wind_speed_m_s, heave_amp_cbc_m, ...)")
    non.add_argument("--column", default="heave_amp_cbc_m", help="amplitude column (default heave_amp_cbc_m)")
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
    from ..cli_support import write_text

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
    from ..model import load_model
    from . import (authors_parametrisation, fit_free_decay, fit_lco_amplitudes, flutter_from_lcos, load_free_decay,
                   load_lco_measurements, paper_parametrisation, predict_branch)

    from ..cli_support import check_arguments, check_assignments, save_figure

    check_arguments(args)
    if getattr(args, "w_a", None) is not None and not args.w_a > 0:
        raise OptionError(f"--w-a {args.w_a}: the pitch frequency must be positive (rad/s).")
    if getattr(args, "order", None) is not None and args.order < 3:
        raise OptionError(f"--order {args.order}: the normal form starts at order 3; give --order 3, 5, ...")
    if getattr(args, "plot", None) and args.identify_step == "nonlinear" and not args.branch:
        raise OptionError("--plot draws the identified branch: add --branch.")
    over = _set(args.set)  # checked before the model is loaded
    model = load_model(args.model)
    for name in check_assignments(args.set):
        if name not in model.parameter_names:
            raise ParameterError(str(model._unknown_parameter(name, "--set")))
    if args.identify_step == "linear":
        if over:
            model = model.with_defaults(**over)
        rec = load_free_decay(args.free_decay, args.records, segment=None if args.all_rows else "id")
        par = (authors_parametrisation if args.parametrisation == "authors" else paper_parametrisation)(model, args.w_a)
        fit = fit_free_decay(model, rec, par)
        hp = fit.hopf()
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
    meas = load_lco_measurements(args.lco, column=args.column)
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
