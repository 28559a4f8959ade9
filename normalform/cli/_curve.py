"""``normalform curve hopf|fold-of-cycles MODEL --second P2 --to VALUE``: two-parameter curves.

Registered in :mod:`normalform.cli` through its extension list (``EXTENSION`` is the
``(add_parser, run)`` pair).  ``run_curve(args)`` returns ``None`` for other commands.
"""

from __future__ import annotations

import sys
from typing import Any

__all__ = ["add_curve_command", "run_curve", "EXTENSION"]

EXAMPLES = """\
examples:
  normalform curve hopf models/flutter_rig.py --second k_a --window 40 70 -o flutter_boundary.csv
  normalform curve hopf models/flutter_rig.py --second k_a3 --window 5000 12000 --order 5 --plot gh.png
  normalform curve hopf models/flutter_rig.py --second k_a3 --window 3000 12000 --fold-of-cycles --plot curves.png
  normalform curve fold-of-cycles models/flutter_rig.py --second k_a3 --to 12000 --format json -o lpc.json
  normalform curve fold-of-cycles models/flutter_rig.py --second k_a3 --to 3000 --start bautin \\
      --bautin-window 5000 12000 --plot lpc.png
The Hopf curve starts at the model's Hopf point (in --parameter, default the model's) and is
continued in (--parameter, --second) until --second reaches either end of its window (--to
VALUE: between its current value and VALUE; --window LO HI: followed both ways).  Along it:
omega and l1 (and l2 with --order 5) from the invariant normal-form formulas, Bautin (GH),
Bogdanov-Takens (BT, where the curve ends), zero-Hopf (ZH) and double-Hopf (HH) points.
The fold-of-cycles curve starts at the first fold of the cycles born at the Hopf point
(searched in --fold-window, default the model's Hopf bracket), or with --start bautin at the
first Bautin point of the Hopf curve in --bautin-window, from its normal form.
Output: CSV (default) or JSON {"curve", "parameters", "points", "special_points"}; --plot draws
the curves in the parameter plane (Hopf curve solid where supercritical, dashed where
subcritical; fold of cycles dash-dotted; special points marked).
"""


def add_curve_command(subparsers) -> Any:
    """Register ``curve`` (with the types ``hopf`` and ``fold-of-cycles``)."""
    import argparse

    p = subparsers.add_parser(
        "curve",
        help="two-parameter curves: Hopf (flutter) boundary with Bautin points, fold of cycles",
        description="Continue a curve of Hopf points or of folds of cycles in two parameters of MODEL.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EXAMPLES,
    )
    p.add_argument("type", choices=("hopf", "fold-of-cycles"), help="which curve")
    p.add_argument("model", help="model file (.py defining `model`, or .toml)")
    p.add_argument("--second", required=True, metavar="P2", help="the second free parameter")
    end = p.add_mutually_exclusive_group(required=True)
    end.add_argument("--to", type=float, metavar="VALUE",
                     help="continue until P2 reaches VALUE (or the other end of the window: P2's start value)")
    end.add_argument("--window", nargs=2, type=float, metavar=("LO", "HI"),
                     help="continue in LO <= P2 <= HI, both ways from the start")
    p.add_argument("--parameter", help="the first parameter (default: the model's [hopf] parameter)")
    p.add_argument("--first-window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="stop also where the first parameter leaves [LO, HI]")
    p.add_argument("--hopf", type=float, metavar="VALUE", help="start at the Hopf point near this value of the "
                                                               "first parameter")
    p.add_argument("--hopf-bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="interval of the first parameter in which to locate the Hopf point")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter default (repeatable)")
    p.add_argument("--values", nargs="+", type=float, default=(), metavar="V",
                   help="also label the points where P2 takes these values (UZ)")
    p.add_argument("--order", type=int, choices=(3, 5), default=3,
                   help="Hopf curve: 3 gives l1 along the curve, 5 also l2 (default 3; l2 is always given at GH)")
    p.add_argument("--fold-of-cycles", action="store_true",
                   help="Hopf curve: also continue the fold-of-cycles curve from each Bautin point found")
    p.add_argument("--start", choices=("fold", "bautin"), default="fold",
                   help="fold-of-cycles curve: start at a fold of the cycles from the Hopf point (default) or at a "
                        "Bautin point of the Hopf curve")
    p.add_argument("--fold-window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="window of the first parameter in which the cycles are continued to find the fold "
                        "(default: the model's Hopf bracket)")
    p.add_argument("--bautin-window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="window of P2 in which the Hopf curve is searched for a Bautin point (--start bautin)")
    p.add_argument("--ntst", type=int, default=40, help="fold of cycles: mesh intervals (default 40)")
    p.add_argument("--ncol", type=int, default=4, help="fold of cycles: collocation points per interval (default 4)")
    p.add_argument("--ds", type=float, help="initial step (scaled pseudo-arclength)")
    p.add_argument("--ds-max", type=float, help="largest step (scaled pseudo-arclength)")
    p.add_argument("--max-steps", type=int, help="step budget per direction")
    p.add_argument("--format", choices=("csv", "json"), help="output format (default: from the --output suffix, "
                                                                "else csv)")
    p.add_argument("--output", "-o", help="write the curve to FILE (default: standard output)")
    p.add_argument("--plot", metavar="FILE", help="save the curves in the parameter plane (png, pdf, svg)")
    p.add_argument("--progress", action="store_true", help="print one line per point on stderr")
    return p


def _fail(message: str):
    from ..errors import OptionError

    raise OptionError(message)


def _check(args) -> None:
    """Options and output paths, before anything is computed (the shared checks of
    :func:`normalform.cli_support.check_arguments`, then this command's own)."""
    from ._support import check_arguments

    check_arguments(args)
    for flag, v in (("--ntst", args.ntst), ("--ncol", args.ncol)):
        if v < (2 if flag == "--ntst" else 1):
            _fail(f"{flag} {v}: must be at least {2 if flag == '--ntst' else 1}.")
    for flag, v in (("--ds", args.ds), ("--ds-max", args.ds_max)):
        if v is not None and not v > 0:
            _fail(f"{flag} {v}: the step must be positive.")
    if args.max_steps is not None and args.max_steps < 1:
        _fail(f"--max-steps {args.max_steps}: must be at least 1.")
    if args.to is not None and not abs(args.to) < float("inf"):
        _fail(f"--to {args.to}: give a finite value.")
    for flag, w in (("--window", args.window), ("--first-window", args.first_window),
                    ("--fold-window", args.fold_window), ("--bautin-window", args.bautin_window)):
        if w is not None and not (abs(w[0]) < float("inf") and abs(w[1]) < float("inf") and w[0] < w[1]):
            _fail(f"{flag} {w[0]:g} {w[1]:g}: give two finite values LO < HI.")
    if args.type == "fold-of-cycles" and args.start == "bautin" and args.bautin_window is None:
        _fail("--start bautin needs --bautin-window LO HI: the range of the second parameter in which the Hopf "
              "curve is searched for a Bautin point.")
    if args.type == "hopf" and (args.start != "fold" or args.fold_window or args.bautin_window):
        _fail("--start, --fold-window and --bautin-window belong to `curve fold-of-cycles`.")


def _settings(args, kind):
    out = {}
    if args.ds is not None:
        out["ds"] = args.ds
    if args.ds_max is not None:
        out["ds_max"] = args.ds_max
    if args.ds is not None and args.ds_max is None:
        out["ds_max"] = max(args.ds, 0.2)
    if args.ds_max is not None and args.ds is None:
        out["ds"] = min(args.ds_max, 0.05 if kind == "hopf" else 0.02)
    if args.max_steps is not None:
        out["max_steps"] = args.max_steps
    if kind == "hopf":
        out["lyapunov_order"] = 2 if args.order == 5 else 1
    else:
        out["ntst"], out["ncol"] = args.ntst, args.ncol
    return out


def _write(curve, args, extra_curves=()) -> None:
    fmt = args.format or ("json" if args.output and args.output.lower().endswith(".json") else "csv")
    from ._support import save_figure, write_text

    text = curve.to_json() + "\n" if fmt == "json" else curve.csv_text()
    partial = curve.status not in ("complete", "bogdanov_takens", "bautin")
    if args.output:
        write_text(args.output, text)
        note = " - a PARTIAL curve" if partial else ""
        print(f"wrote {args.output} ({len(curve)} points, status {curve.status}{note})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    if args.plot:
        from ..continuation.curves import plot_curves

        fig = plot_curves([curve, *extra_curves],
                          title=f"partial curve (status {curve.status})" if partial else None)
        save_figure(fig, args.plot, dpi=150, bbox_inches="tight")
        print(f"wrote {args.plot}", file=sys.stderr)
    print(str(curve), file=sys.stderr)
    for c in extra_curves:
        print(str(c), file=sys.stderr)


def run_curve(args) -> int | None:
    """Run ``normalform curve``; ``None`` if ``args`` is another command."""
    if getattr(args, "command", None) != "curve":
        return None
    from ..errors import CurveError, WrongSideError
    from ..model._system import load_model
    from ._continue import _values
    from ..continuation.hopf_curve import continue_hopf_curve
    from ..continuation.lpc import continue_fold_of_cycles

    _check(args)
    system = load_model(args.model)
    values = _values(args.set)
    if values:
        system = system.with_defaults(**values)
    common = dict(parameter=args.parameter, hopf_bracket=args.hopf_bracket, progress=args.progress)
    try:
        if args.type == "hopf":
            curve = continue_hopf_curve(system, args.hopf, second=args.second, to=args.to, window=args.window,
                                        first_window=args.first_window, values=args.values, **common,
                                        **_settings(args, "hopf"))
            extra = []
            if args.fold_of_cycles:
                for gh in curve.special("GH"):
                    try:
                        extra.append(continue_fold_of_cycles(gh, window=args.window or _window(args, curve),
                                                             first_window=args.first_window,
                                                             progress=args.progress))
                    except WrongSideError as exc:
                        print(f"normalform: note: {exc}", file=sys.stderr)
            _write(curve, args, extra)
            return 0
        lpc_opts = _settings(args, "lpc")
        if args.start == "bautin":
            hc = continue_hopf_curve(system, args.hopf, second=args.second, window=args.bautin_window,
                                     first_window=args.first_window, **common)
            ghs = hc.special("GH")
            if not ghs:
                _fail(f"the Hopf curve has no Bautin point (l1 = 0) for {args.second} in [{args.bautin_window[0]:g}, "
                      f"{args.bautin_window[1]:g}] (l1 from {hc['l1'][0]:.4g} to {hc['l1'][-1]:.4g}); widen "
                      "--bautin-window or use --start fold.")
            curve = continue_fold_of_cycles(ghs[0], to=args.to, window=args.window, first_window=args.first_window,
                                            values=args.values, progress=args.progress, **lpc_opts)
        else:
            from ..equilibria._hopf_point import _resolve_parameter
            from ..continuation import continue_from_hopf

            par = _resolve_parameter(system, args.parameter)
            fw = args.fold_window
            if fw is None:
                if system.hopf is None or system.hopf.bracket is None:
                    _fail("give --fold-window LO HI: the window of the first parameter in which the cycles from the "
                          "Hopf point are continued to find their fold.")
                fw = system.hopf.bracket
            b = continue_from_hopf(system, args.hopf, parameter=par, window=fw, hopf_bracket=args.hopf_bracket,
                                   ntst=args.ntst, ncol=args.ncol)
            if not b.folds:
                _fail(f"the cycles born at the Hopf point {par} = {b.values[0]:.8g} have no fold for {par} in "
                      f"[{fw[0]:g}, {fw[1]:g}]; widen --fold-window or use --start bautin.")
            curve = continue_fold_of_cycles(b, second=args.second, to=args.to, window=args.window,
                                            first_window=args.first_window, values=args.values,
                                            progress=args.progress, **lpc_opts)
        extra = []
        if args.plot:  # the Hopf curve over the same range, for the picture
            try:
                extra.append(continue_hopf_curve(system, args.hopf, second=args.second, window=_window(args, curve),
                                                 first_window=args.first_window, parameter=args.parameter,
                                                 hopf_bracket=args.hopf_bracket))
            except (CurveError, WrongSideError) as exc:
                print(f"normalform: note: no Hopf curve in the plot ({exc})", file=sys.stderr)
        _write(curve, args, extra)
        return 0
    except WrongSideError as exc:
        raise WrongSideError(f"{exc} Give --to (or --window) on that side; nothing was written.", exc.branch) from None
    except CurveError as exc:
        if exc.curve is not None and len(exc.curve):
            _write(exc.curve, args)
            where = f" to {args.output}" if args.output else ""
            exc.args = (f"{exc.args[0]} (partial curve: the {len(exc.curve)} points computed were written{where})",)
        raise


def _window(args, curve):
    """The range of P2 covered by the request (for a companion curve in the plot)."""
    p2 = curve.parameters[1]
    lo, hi = float(curve[p2].min()), float(curve[p2].max())
    if args.window is not None:
        lo, hi = min(lo, args.window[0]), max(hi, args.window[1])
    elif args.to is not None:
        lo, hi = min(lo, args.to), max(hi, args.to)
    start = float(curve.system.defaults[p2]) if curve.system is not None and p2 in curve.system.defaults else None
    if start is not None:
        lo, hi = min(lo, start), max(hi, start)
    return lo, hi


#: The ``(add_parser, run)`` pair for :data:`normalform.cli._EXTENSIONS`.
EXTENSION = (add_curve_command, run_curve)
