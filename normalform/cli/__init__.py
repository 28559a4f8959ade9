"""Command-line front end: ``normalform report MODEL ...`` (and the other subcommands).

Uses only the public API.  The error contract: a user error (every
:class:`~normalform.errors.NormalFormError`, bad options included) prints one line
``normalform: error: ...`` on stderr and exits with status 2; an internal error (a bug)
prints one line with a hint to rerun with ``--debug`` and exits with status 1; a traceback
is shown only with ``--debug``.  Options and output paths are checked before any
computation (:mod:`normalform.cli_support`).  A run whose requested result was not
computed (a normal form at a double Hopf point, a continuation stopped early) exits with
status 2 and says why, after writing what was computed (which says it is partial).  ``report`` exits with status 3 when a built-in check fails (the
certificate against the model's f, or the cross-check by the invariant formulas): the report
is still written, and stderr names the paths that disagree and by how much.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any, Sequence

from .. import __version__
from ._support import check_arguments, check_model_options, one_line, write_text
from ..errors import InternalError, NormalFormError, OptionError

EPILOG = """\
model files:
  a Python file defining a module-level `model` (a normalform.System), or a TOML file:
    name = "stuart_landau"
    states = ["u1", "u2"]
    [parameters]          # name -> default value ("3/2" strings are exact)
    r = 0.0
    [equations]           # state -> expression of d(state)/dt (parsed as data, never run)
    u1 = "r*u1 - u2 - (u1**2 + u2**2)*u1"
    u2 = "r*u2 + u1 - (u1**2 + u2**2)*u2"
    [hopf]                # optional
    parameter = "r"
    bracket = [-1.0, 1.0] # or: guess = 0.0
  TOML files and option values are data: they are parsed, never executed. A .py model
  file is executed as Python: run only files you trust.
examples:
  normalform report models/flutter_rig.py
  normalform report models/brusselator.toml --format json --output bruss.json
  normalform report models/flutter_rig.py --set k_a=54.1223 --format tex
"""


def _parse_set(items: Sequence[str] | None) -> dict[str, Any]:
    """``--set NAME=VALUE`` options: a plain name and a number, parsed as data (never evaluated)."""
    from ..model._expressions import parse_assignment

    return dict(parse_assignment(item) for item in items or [])


def _parse_symbolic(text: str | None) -> str | None:
    """``--symbolic P1,P2``: plain parameter names (checked against the model later)."""
    from ..model._expressions import parse_name

    if text is None:
        return None
    names = [parse_name(n, where="--symbolic") for n in text.split(",") if n.strip()]
    return ",".join(names) or None


class _Parser(argparse.ArgumentParser):
    """argparse with the error contract: a usage error raises OptionError (one line, status 2)."""

    def error(self, message):
        raise OptionError(f"{message} (see {self.prog} --help)")


def _add_debug_everywhere(parser: argparse.ArgumentParser) -> None:
    """Accept ``--debug`` after the subcommand as well (``normalform report M --debug``)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sp in action.choices.values():
                if "--debug" not in sp._option_string_actions:
                    sp.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                                    help="show tracebacks on errors")
                _add_debug_everywhere(sp)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="normalform",
        description="Exact, verified Hopf normal forms and fast numeric kernels for flutter models.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"normalform {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    rep = sub.add_parser(
        "report",
        help="Hopf point, linear data and normal-form coefficients of a model",
        description="Locate the Hopf point of MODEL and print its coefficient report.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=EPILOG,
    )
    rep.add_argument("model", help="model file (.py defining `model`, or .toml)")
    rep.add_argument("--format", choices=("md", "json", "tex"), default="md", help="output format (default md)")
    rep.add_argument("--output", "-o", help="write to FILE instead of standard output")
    rep.add_argument("--parameter", help="bifurcation parameter (default: the model's [hopf] parameter)")
    rep.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"), help="parameter interval to scan")
    rep.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter default (repeatable)")
    rep.add_argument("--samples", type=int, default=201, help="points of the coarse eigenvalue sweep (default 201)")
    rep.add_argument("--order", type=int, default=None,
                     help="order of the normal form (default 3; 5 gives l2, 7 gives l3; 0 skips it)")
    rep.add_argument("--symbolic", metavar="P1,P2",
                     help="parameters kept symbolic in the coefficients, e.g. k_a2,k_a3")
    rep.add_argument("--normal-form", choices=("classical", "simplest"), default="classical",
                     help="classical Hopf normal form (default), or also P. Yu's simplest normal form")
    from ._continue import add_report_arguments

    add_report_arguments(rep)
    _add_extensions(sub)
    _add_debug_everywhere(parser)
    return parser


def _continuation_extension():
    from ._continue import add_continue_command, run_continue

    return add_continue_command, run_continue


def _identify_extension():
    from ._identify import add_identify_command, run_identify

    return add_identify_command, run_identify


# (add_parser(sub), run(args)) pairs of further subcommands
_EXTENSIONS = [_continuation_extension(), _identify_extension()]
_EXTENSIONS.append(__import__("normalform.cli._sweep", fromlist=["EXTENSION"]).EXTENSION)  # normalform sweep
_EXTENSIONS.append(__import__("normalform.cli._curve", fromlist=["EXTENSION"]).EXTENSION)


def _add_extensions(sub) -> None:
    for add, _ in _EXTENSIONS:
        add(sub)


def _check_report_options(args) -> None:
    if args.order is not None and (args.order < 0 or 0 < args.order < 3):
        raise OptionError(f"--order {args.order}: the normal form starts at order 3 (c1 is cubic); give --order 3, "
                          "5 (adds l2), 7 (adds l3), ..., or --order 0 to skip it.")
    if args.samples < 3:
        raise OptionError(f"--samples {args.samples}: the eigenvalue sweep needs at least 3 points (default 201).")
    if args.order == 0 and (args.symbolic or args.normal_form != "classical"):
        raise OptionError("--order 0 skips the normal form; --symbolic and --normal-form need --order 3 or more.")


def _missing_results(doc, args) -> list[str]:
    """What was asked for and is not in the report, with the reason (empty: all computed)."""
    missing = []
    nf = doc.get("normal_form")
    if nf is not None and "status" in nf:
        explicit = args.order is not None or args.symbolic or args.normal_form != "classical"
        if not nf["status"].startswith("not applicable") or explicit:
            status = nf["status"]
            missing.append(f"the normal form does not apply here ({status.removeprefix('not applicable: ')})"
                           if status.startswith("not applicable") else
                           f"the normal form was not computed: {status.removeprefix('not computed: ')}")
    cont = doc.get("continuation")
    if cont is not None and cont.get("status") != "complete":
        missing.append(f"the continuation stopped early (status {cont.get('status')}; the report shows the partial "
                       "branch)")
    return missing


def _run_report(args) -> int:
    from ..model._system import load_model
    from .._report import build_report

    check_arguments(args)
    _check_report_options(args)
    values = _parse_set(args.set)  # options first: nothing is computed before they are checked
    options = _report_options(args)
    system = load_model(args.model)
    check_model_options(system, args, where=("bracket",))
    from ._continue import report_continuation

    report = build_report(
        system, parameter=args.parameter, bracket=args.bracket, parameter_values=values,
        samples=args.samples, **options,
    )
    branch = report_continuation(system.with_defaults(**values), args)
    if branch is not None:
        report = type(report)({**report.document, "continuation": branch})
    text = {"md": report.to_markdown, "json": report.to_json, "tex": report.to_latex}[args.format]()
    if args.output:
        write_text(args.output, text)
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    missing = _missing_results(report.document, args)
    if missing:
        where = f" (the report in {args.output} says so too)" if args.output else ""
        print(f"normalform: error: {'; '.join(missing)}{where}", file=sys.stderr)
    from ..reporting import check_failures

    failures = check_failures(report.document)
    for msg in failures:
        print(f"normalform: error: {msg}; the coefficients above cannot be trusted (see 'checks' in --format json)",
              file=sys.stderr)
    if missing:
        return 2
    return 3 if failures else 0


def _report_options(args) -> dict:
    return {"order": 3 if args.order is None else args.order, "symbolic": _parse_symbolic(args.symbolic),
            "normal_form": args.normal_form}


DEBUG_HINT = "rerun with --debug for the traceback, and please report it"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 success, 2 user error, 1 internal error)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        if args.command == "report":
            return _run_report(args)
        for _, run in _EXTENSIONS:
            code = run(args)
            if code is not None:
                return code
        raise OptionError(f"unknown command {args.command!r} (see normalform --help)")
    except KeyboardInterrupt:
        if debug:
            raise
        print("normalform: interrupted", file=sys.stderr)
        return 130
    except InternalError as exc:
        if debug:
            raise
        print(f"normalform: internal error: {one_line(exc)}; {DEBUG_HINT}.", file=sys.stderr)
        return 1
    except NormalFormError as exc:
        if debug:
            raise
        print(f"normalform: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except SystemExit as exc:
        if not isinstance(exc.code, str):  # --help, --version
            raise
        if debug:
            raise
        msg = exc.code.removeprefix("normalform: ").removeprefix("error: ")
        print(f"normalform: error: {one_line(msg)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - the contract: no traceback without --debug
        if debug:
            raise
        detail = one_line(exc)
        detail = detail if len(detail) <= 200 else detail[:197] + "..."
        print(f"normalform: internal error: {type(exc).__name__}{': ' + detail if detail else ''}; {DEBUG_HINT}.",
              file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
