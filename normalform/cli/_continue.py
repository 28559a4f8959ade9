"""``normalform continue MODEL --to VALUE``: continue the periodic orbits born at the Hopf point.

Wiring (in :mod:`normalform.cli`)::

    from .continuation.cli import add_continue_command, run_continue
    _EXTENSIONS.append((add_continue_command, run_continue))

``run_continue(args)`` returns ``None`` for other commands.  For ``normalform report`` the
helpers :func:`add_report_arguments` (adds ``--continue-to``) and :func:`report_continuation`
(returns the branch summary with the folds, or ``None``) let the report include the fold.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_continue_command", "run_continue", "add_report_arguments", "report_continuation", "branch_summary",
           "cli_wrong_side"]

EXAMPLES = """\
examples:
  normalform continue models/flutter_rig.py --to 14 -o flutter_branch.csv --plot branch.png --state h
  normalform continue models/flutter_rig.py --window 14 20 --values 16.4 --progress
  normalform continue models/van_der_pol.toml --to 1 --values 0.1 0.5 --format json -o vdp.json
The run stops where the branch reaches either end of the parameter window (AUTO's RL0/RL1):
--to VALUE means the window between the Hopf value and VALUE, --window LO HI gives it.  A fold
of cycles inside the window is reported and passed (the subcritical rig: --to 14 goes down to
the fold at 14.68 m/s and back up to the flutter speed).  If the cycles are born on the other
side of the Hopf point the run stops at once with an error saying so.
The branch is written even if the run stops early (Newton failure, bracket left): the file
is then a partial branch (its "status" says why), the exit status is 2 and the error line
names the cause.
"""


def _values(items) -> dict[str, float]:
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


def add_continue_command(subparsers) -> Any:
    """Register ``continue`` on an argparse subparsers object."""
    import argparse

    p = subparsers.add_parser(
        "continue",
        help="continue periodic orbits (LCOs) from the Hopf point: branch, folds, stability",
        description="Continue the branch of periodic orbits born at the Hopf point of MODEL by orthogonal "
                    "collocation and pseudo-arclength continuation, until the parameter reaches either end of its "
                    "window.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EXAMPLES,
    )
    p.add_argument("model", help="model file (.py defining `model`, or .toml)")
    p.add_argument("--to", type=float, metavar="VALUE",
                   help="continue in the window between the Hopf value and VALUE; stop at either end")
    p.add_argument("--window", nargs=2, type=float, metavar=("LO", "HI"),
                   help="continue in the parameter window [LO, HI] (it must contain the Hopf value); "
                        "stop at either end")
    p.add_argument("--parameter", help="continuation parameter (default: the model's [hopf] parameter)")
    p.add_argument("--hopf", type=float, metavar="VALUE", help="start at the Hopf point near this parameter value")
    p.add_argument("--hopf-bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="interval in which to locate the Hopf point (default: the model's)")
    p.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="parameter region the branch must stay in (leaving it is an error; --window stops there "
                        "normally)")
    p.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter default (repeatable)")
    p.add_argument("--values", nargs="+", type=float, default=(), metavar="V",
                   help="also locate and label the orbits at these parameter values (UZ)")
    p.add_argument("--ntst", type=int, default=40, help="mesh intervals (default 40)")
    p.add_argument("--ncol", type=int, default=4, help="collocation points per interval (default 4)")
    p.add_argument("--ds", type=float, default=0.02, help="initial arclength step (default 0.02)")
    p.add_argument("--ds-max", type=float, default=0.5, help="largest arclength step (default 0.5)")
    p.add_argument("--max-steps", type=int, default=400, help="step budget (default 400)")
    p.add_argument("--no-adapt", action="store_true", help="keep the uniform mesh (no mesh adaptation)")
    p.add_argument("--format", choices=("csv", "json"), help="output format (default: from the --output suffix, "
                                                                "else csv)")
    p.add_argument("--output", "-o", help="write the branch to FILE (default: standard output)")
    p.add_argument("--plot", metavar="FILE", help="save the bifurcation diagram (png, pdf, svg)")
    p.add_argument("--state", help="state plotted (default: the first)")
    p.add_argument("--progress", action="store_true", help="print one line per point on stderr")
    from ._equilibria import add_equilibria_arguments

    add_equilibria_arguments(p)
    return p


def _branch_text(branch, fmt: str) -> str:
    if fmt == "json":
        return branch.to_json()
    import csv
    import io

    rows = branch.rows()
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rows[0].keys()), lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _write(branch, args) -> None:
    from ._support import save_figure, write_text

    fmt = args.format
    if fmt is None:
        fmt = "json" if args.output and args.output.lower().endswith(".json") else "csv"
    text = _branch_text(branch, fmt)
    if args.output:
        write_text(args.output, text)
        partial = "" if branch.status == "complete" else " - a PARTIAL branch"
        print(f"wrote {args.output} ({len(branch)} points, status {branch.status}{partial})", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    if args.plot:
        fig = branch.plot(args.state)
        if branch.status != "complete":
            fig.axes[0].set_title(f"partial branch (status {branch.status})", fontsize=9)
        save_figure(fig, args.plot, dpi=150, bbox_inches="tight")
        print(f"wrote {args.plot}", file=sys.stderr)
    print(str(branch), file=sys.stderr)


def _check_continue_options(args) -> None:
    from ..errors import OptionError

    for dest, lo in (("ntst", 2), ("ncol", 1), ("max_steps", 1)):
        v = getattr(args, dest, None)
        if v is not None and v < lo:
            raise OptionError(f"--{dest.replace('_', '-')} {v}: must be at least {lo}.")
    for dest in ("ds", "ds_max"):
        v = getattr(args, dest, None)
        if v is not None and not v > 0:
            raise OptionError(f"--{dest.replace('_', '-')} {v}: the arclength step must be positive.")


def run_continue(args) -> int | None:
    """Run ``normalform continue``; ``None`` if ``args`` is another command."""
    if getattr(args, "command", None) != "continue":
        return None
    if getattr(args, "equilibria", False):
        from ._equilibria import run_equilibria

        return run_equilibria(args)
    from ._support import check_arguments, check_model_options, check_state
    from ..errors import NotAHopfPointError, OptionError, WrongSideError

    if args.to is None and args.window is None:
        raise OptionError("continue: --to VALUE is required for periodic orbits (or --window LO HI; or use "
                          "--equilibria for the equilibrium branch)")
    if args.to is not None and args.window is not None:
        raise OptionError("continue: give --to VALUE or --window LO HI, not both (--to VALUE is the window between "
                          "the Hopf value and VALUE)")
    from ..model._system import load_model
    from ..continuation import ContinuationError, continue_from_hopf

    check_arguments(args)
    _check_continue_options(args)
    values = _values(args.set)  # checked before the model is loaded
    system = load_model(args.model)
    check_model_options(system, args, where=("hopf_bracket", "hopf"))
    check_state(system, args.state)
    try:
        branch = continue_from_hopf(
            system, args.hopf, parameter=args.parameter, to=args.to, window=args.window, bracket=args.bracket,
            parameter_values=values, hopf_bracket=args.hopf_bracket, values=args.values,
            ntst=args.ntst, ncol=args.ncol, ds=min(args.ds, args.ds_max), ds_max=args.ds_max,
            max_steps=args.max_steps, adapt=0 if args.no_adapt else 3, progress=args.progress,
        )
    except WrongSideError as exc:
        raise WrongSideError(cli_wrong_side(exc, "--to", "--window"), exc.branch) from None
    except NotAHopfPointError as exc:  # the API's advice, in command-line terms
        exc.args = (re.sub(r"Use normalform\.linear\.hopf_points\([^)]*\) to locate (the|a|one) Hopf point\.?",
                           "Leave out --hopf to start at the model's Hopf point, or give --hopf-bracket LO HI to "
                           "locate one.", str(exc)),)
        raise
    except ContinuationError as exc:
        if exc.branch is not None and len(exc.branch):
            _write(exc.branch, args)
            where = f" to {args.output}" if args.output else ""
            exc.args = (f"{exc.args[0]} (partial branch: the {len(exc.branch)} points computed were written{where})",)
        raise
    _write(branch, args)
    return 0


def cli_wrong_side(exc, to_flag: str, window_flag: str) -> str:
    """The wrong-side message of the API, with the advice in command-line terms."""
    from ..continuation.arclength import wrong_side_message

    info = getattr(exc, "info", None)
    if not info:
        return str(exc)
    return wrong_side_message(info, f"{to_flag} on that side, or {window_flag} LO HI reaching over it") + \
        " Nothing was written."


def branch_summary(branch) -> dict:
    """Hopf value, folds and end state of a branch, for reports."""
    return {
        "parameter": branch.parameter,
        "status": branch.status,
        "range": [float(branch.values.min()), float(branch.values.max())],
        "folds": [s.to_dict() for s in branch.folds],
        "special_points": [s.to_dict() for s in branch.special_points if s.kind != "HB"],
        "ntst": branch.ntst,
        "ncol": branch.ncol,
    }


def add_report_arguments(report_parser) -> None:
    """Add ``--continue-to VALUE`` to the ``report`` parser (the report then includes the fold)."""
    report_parser.add_argument("--continue-to", type=float, metavar="VALUE",
                               help="also continue the LCO branch in the window between the Hopf value and VALUE "
                                    "(stopping at either end) and report its folds")


def report_continuation(system, args) -> dict | None:
    """The branch summary for ``normalform report --continue-to VALUE`` (``None`` without it)."""
    to = getattr(args, "continue_to", None)
    if to is None:
        return None
    from ..errors import WrongSideError
    from ..continuation import ContinuationError, continue_from_hopf

    try:
        b = continue_from_hopf(system, parameter=getattr(args, "parameter", None), to=to,
                               hopf_bracket=getattr(args, "bracket", None),
                               parameter_values=_values(getattr(args, "set", None)))
    except WrongSideError as exc:
        raise WrongSideError(cli_wrong_side(exc, "--continue-to", "`normalform continue --window`"),
                             exc.branch) from None
    except ContinuationError as exc:
        if exc.branch is None:
            raise
        b = exc.branch
    return branch_summary(b)
