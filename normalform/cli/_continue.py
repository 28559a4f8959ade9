"""``normalform continue MODEL --to VALUE``: continue the periodic orbits born at the Hopf point.

The handler, dispatched through :data:`normalform.cli.HANDLERS` (the parser is in
:mod:`normalform.cli._arguments`).  For ``normalform report`` the helpers
:func:`~normalform.cli._arguments.add_report_arguments` (adds ``--continue-to``) and :func:`report_continuation`
(returns the branch summary with the folds, or ``None``) let the report include the fold.
"""

from __future__ import annotations

import sys
from typing import Any

from ..errors import OptionError, WrongSideError
from ..progress import print_event
from ._support import check_arguments, check_model_options, check_state, parameter_assignments, save_figure, write_text
from ._equilibria import run_equilibria
from ..model._system import load_model
from ..continuation import ContinuationError, continue_from_hopf

__all__ = ["run_continue", "report_continuation", "branch_summary"]


def _values(items) -> dict[str, Any]:
    """``--set`` items as exact values (:func:`~normalform.cli._support.parameter_assignments`)."""
    return parameter_assignments(items)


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
        return run_equilibria(args)

    if args.to is None and args.window is None:
        raise OptionError("continue: --to VALUE is required for periodic orbits (or --window LO HI; or use "
                          "--equilibria for the equilibrium branch)")
    if args.to is not None and args.window is not None:
        raise OptionError("continue: give --to VALUE or --window LO HI, not both (--to VALUE is the window between "
                          "the Hopf value and VALUE)")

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
            max_steps=args.max_steps, adapt=0 if args.no_adapt else 3, progress=print_event if args.progress else None,
        )
    except WrongSideError as exc:  # its advice has the command-line wording (--to, --window)
        exc.advice = exc.advice._replace(cli=f"{exc.advice.render('cli')} Nothing was written.")
        raise
    except ContinuationError as exc:
        if exc.branch is not None and len(exc.branch):
            _write(exc.branch, args)
            where = f" to {args.output}" if args.output else ""
            exc.args = (f"{exc.args[0]} (partial branch: the {len(exc.branch)} points computed were written{where})",)
        raise
    _write(branch, args)
    return 0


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


def report_continuation(system, args) -> dict | None:
    """The branch summary for ``normalform report --continue-to VALUE`` (``None`` without it)."""
    to = getattr(args, "continue_to", None)
    if to is None:
        return None

    try:
        b = continue_from_hopf(system, parameter=getattr(args, "parameter", None), to=to,
                               hopf_bracket=getattr(args, "bracket", None),
                               parameter_values=_values(getattr(args, "set", None)))
    except WrongSideError as exc:  # this command's flag is --continue-to
        exc.advice = exc.advice._replace(cli="Give --continue-to on that side, or run `normalform continue MODEL "
                                             "--window LO HI` with a window reaching over it. Nothing was written.")
        raise
    except ContinuationError as exc:
        if exc.branch is None:
            raise
        b = exc.branch
    return branch_summary(b)
