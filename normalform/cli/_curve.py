"""``normalform curve hopf|fold-of-cycles MODEL --second P2 --to VALUE``: two-parameter curves.

The handler, dispatched through :data:`normalform.cli.HANDLERS` (the parser is in
:mod:`normalform.cli._arguments`).
"""

from __future__ import annotations

import sys
from ..errors import CurveError, OptionError, WrongSideError
from ..progress import print_event
from ._support import check_arguments, save_figure, write_text
from ..continuation._curves import plot_curves
from ..model._system import load_model
from ._continue import _values
from ..continuation._hopf_curve import continue_hopf_curve
from ..continuation._lpc import continue_fold_of_cycles
from ..equilibria._hopf_point import _resolve_parameter
from ..continuation import continue_from_hopf

__all__ = ["run_curve"]


def _fail(message: str):
    raise OptionError(message)


def _check(args) -> None:
    """Options and output paths, before anything is computed (the shared checks of
    :func:`normalform.cli._support.check_arguments`, then this command's own)."""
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

    text = curve.to_json() + "\n" if fmt == "json" else curve.csv_text()
    partial = curve.status not in ("complete", "bogdanov_takens", "bautin")
    if args.output:
        write_text(args.output, text)
        note = " - a PARTIAL curve" if partial else ""
        print(f"wrote {args.output} ({len(curve)} points, status {curve.status}{note})", file=sys.stderr)
    else:
        sys.stdout.write(text)
    if args.plot:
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

    _check(args)
    system = load_model(args.model)
    values = _values(args.set)
    if values:
        system = system.with_defaults(**values)
    common = dict(parameter=args.parameter, hopf_bracket=args.hopf_bracket, progress=print_event if args.progress else None)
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
                                                             progress=print_event if args.progress else None))
                    except WrongSideError as exc:
                        print(f"normalform: note: {exc.render('cli')}", file=sys.stderr)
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
                                            values=args.values, progress=print_event if args.progress else None, **lpc_opts)
        else:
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
                                            progress=print_event if args.progress else None, **lpc_opts)
        extra = []
        if args.plot:  # the Hopf curve over the same range, for the picture
            try:
                extra.append(continue_hopf_curve(system, args.hopf, second=args.second, window=_window(args, curve),
                                                 first_window=args.first_window, parameter=args.parameter,
                                                 hopf_bracket=args.hopf_bracket))
            except (CurveError, WrongSideError) as exc:
                print(f"normalform: note: no Hopf curve in the plot ({exc.render('cli')})", file=sys.stderr)
        _write(curve, args, extra)
        return 0
    except WrongSideError as exc:  # its advice has the command-line wording (--to, --window)
        exc.advice = exc.advice._replace(cli=f"{exc.advice.render('cli')} Nothing was written.")
        raise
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


