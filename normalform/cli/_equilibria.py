"""``normalform continue MODEL --equilibria [--to VALUE | --window LO HI]``: the branch of equilibria.

Hooked into the ``continue`` subcommand (:mod:`normalform.cli._continue`) by two calls::

    add_equilibria_arguments(parser)      # in add_continue_command
    if getattr(args, "equilibria", False):
        return run_equilibria(args)       # at the top of run_continue

The options shared with the periodic-orbit continuation (``--to``, ``--window``, ``--parameter``,
``--set``, ``--format``, ``--output``, ``--plot``, ``--state``, ``--progress``, ``--max-steps``)
keep their names and meaning; ``--window`` is added here only if the parser does not have it yet.
"""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import OptionError
from ..model._expressions import parse_assignment
from ..progress import print_event
from ..equilibria._hopf_point import _resolve_parameter, parameter_vector
from ..equilibria._branch import continue_equilibria
from ..model._system import load_model
from ._support import parameter_assignments

__all__ = ["run_equilibria"]


_PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def _pairs(items, flag) -> dict[str, float]:
    """``NAME=VALUE`` items parsed as data (never evaluated), as floats."""
    out = {}
    for item in items or []:
        name, value = parse_assignment(item, option=flag)
        out[name] = float(value)
    return out


def _check_path(path, flag, suffixes=None) -> None:
    p = Path(path)
    if str(p.parent) and not p.parent.exists():
        raise OptionError(f"{flag} {path}: the directory {str(p.parent)!r} does not exist; create it or choose "
                          "another path.")
    if p.is_dir():
        raise OptionError(f"{flag} {path} is a directory; give a file name.")
    if suffixes and p.suffix.lower() not in suffixes:
        raise OptionError(f"{flag} {path}: the file name must end in one of {', '.join(suffixes)}.")


def _validate(args, system):
    """Check the options before computing; returns (window, start, guess, parameter values)."""
    conflicts = [(flag, getattr(args, attr, None)) for flag, attr in
                 (("--hopf", "hopf"), ("--hopf-bracket", "hopf_bracket"), ("--bracket", "bracket"))]
    used = [flag for flag, v in conflicts if v not in (None, (), [])]
    if getattr(args, "values", ()):
        used.append("--values")
    if used:
        raise OptionError(f"{', '.join(used)} belong(s) to the periodic-orbit continuation; with --equilibria give "
                          "the range with --to VALUE or --window LO HI.")
    to, window = getattr(args, "to", None), getattr(args, "window", None)
    if to is not None and window is not None:
        raise OptionError("give --to VALUE or --window LO HI, not both.")
    values = parameter_assignments(getattr(args, "set", None))
    guess = _pairs(getattr(args, "guess", None), "--guess") or None
    if guess:
        bad = [k for k in guess if k not in system.state_names]
        if bad:
            raise OptionError(f"--guess names {bad}, which are not states of {system.name!r} "
                              f"({list(system.state_names)}).")

    parameter = _resolve_parameter(system, args.parameter)
    start = float(parameter_vector(system, values)[system.parameter_names.index(parameter)])
    if window is not None:
        lo, hi = window
        if not lo < hi:
            raise OptionError(f"--window LO HI needs LO < HI, got {lo:g} {hi:g}.")
    elif to is not None:
        if to == start:
            raise OptionError(f"--to {to:g} is the start value of {parameter}; give another value or --window LO HI.")
        lo, hi = min(start, to), max(start, to)
    elif system.hopf is not None and system.hopf.bracket is not None:
        lo, hi = system.hopf.bracket
    else:
        raise OptionError("give the range: --to VALUE or --window LO HI (the model has no [hopf] bracket).")
    if args.output:
        _check_path(args.output, "--output")
    if args.plot:
        _check_path(args.plot, "--plot", _PLOT_SUFFIXES)
    if args.format is None and args.output and not args.output.lower().endswith((".csv", ".json")):
        raise OptionError(f"--output {args.output}: say --format csv or --format json (or use a .csv / .json name).")
    if args.max_steps < 1:
        raise OptionError(f"--max-steps must be positive, got {args.max_steps}.")
    if args.state is not None and args.state not in system.state_names:
        raise OptionError(f"--state {args.state!r} is not a state of {system.name!r} ({list(system.state_names)}).")
    return parameter, (float(lo), float(hi)), start, guess, values


def run_equilibria(args) -> int:
    """Run ``normalform continue MODEL --equilibria ...``; returns the exit status."""
    system = load_model(args.model)
    parameter, window, start, guess, values = _validate(args, system)
    branch = continue_equilibria(system, parameter, window, start=start, guess=guess, parameter_values=values,
                                 progress=print_event if args.progress else None, max_steps=args.max_steps)
    fmt = args.format or ("json" if args.output and args.output.lower().endswith(".json") else "csv")
    text = branch.to_json() + "\n" if fmt == "json" else branch.to_csv()
    if args.output:
        Path(args.output).write_text(text)
        print(f"wrote {args.output} ({len(branch)} points)", file=sys.stderr)
    else:
        sys.stdout.write(text)
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        fig = branch.plot(args.state)
        fig.savefig(args.plot, dpi=150, bbox_inches="tight")
        print(f"wrote {args.plot}", file=sys.stderr)
    print(str(branch), file=sys.stderr)
    return 0
