"""Command-line front end: ``normalform report MODEL ...`` (and later subcommands).

Uses only the public API.  Errors of the toolkit are printed as one line on stderr with
exit status 2; a traceback is shown only with ``--debug``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Sequence

from . import __version__
from .errors import NormalFormError

EPILOG = """\
model files:
  a Python file defining a module-level `model` (a normalform.System), or a TOML file:
    name = "stuart_landau"
    states = ["u1", "u2"]
    [parameters]          # name -> default value ("3/2" strings are exact)
    r = 0.0
    [equations]           # state -> SymPy expression of d(state)/dt
    u1 = "r*u1 - u2 - (u1**2 + u2**2)*u1"
    u2 = "r*u2 + u1 - (u1**2 + u2**2)*u2"
    [hopf]                # optional
    parameter = "r"
    bracket = [-1.0, 1.0] # or: guess = 0.0
examples:
  normalform report models/flutter_rig.py
  normalform report models/brusselator.toml --format json --output bruss.json
  normalform report models/flutter_rig.py --set k_a=54.1223 --format tex
"""


def _parse_set(items: Sequence[str] | None) -> dict[str, str]:
    out = {}
    for item in items or []:
        if "=" not in item:
            raise SystemExit(f"normalform: --set expects NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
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
    rep.add_argument("--order", type=int, default=3,
                     help="order of the normal form (default 3; 5 gives l2, 7 gives l3; 0 skips it)")
    rep.add_argument("--symbolic", metavar="P1,P2",
                     help="parameters kept symbolic in the coefficients, e.g. k_a2,k_a3")
    rep.add_argument("--normal-form", choices=("classical", "simplest"), default="classical",
                     help="classical Hopf normal form (default), or also P. Yu's simplest normal form")
    from .continuation.cli import add_report_arguments

    add_report_arguments(rep)
    _add_extensions(sub)
    return parser


def _continuation_extension():
    from .continuation.cli import add_continue_command, run_continue

    return add_continue_command, run_continue


def _identify_extension():
    from .identify.cli import add_identify_command, run_identify

    return add_identify_command, run_identify


# (add_parser(sub), run(args)) pairs of further subcommands
_EXTENSIONS = [_continuation_extension(), _identify_extension()]
_EXTENSIONS.append(__import__("normalform.continuation.curve_cli", fromlist=["EXTENSION"]).EXTENSION)


def _add_extensions(sub) -> None:
    for add, _ in _EXTENSIONS:
        add(sub)


def _run_report(args) -> int:
    from .model import load_model
    from .report import build_report

    system = load_model(args.model)
    from .continuation.cli import report_continuation

    report = build_report(
        system, parameter=args.parameter, bracket=args.bracket, parameter_values=_parse_set(args.set),
        samples=args.samples, **_report_options(args),
    )
    branch = report_continuation(system.with_defaults(**_parse_set(args.set)), args)
    if branch is not None:
        report = type(report)({**report.document, "continuation": branch})
    text = {"md": report.to_markdown, "json": report.to_json, "tex": report.to_latex}[args.format]()
    if args.output:
        Path(args.output).write_text(text if text.endswith("\n") else text + "\n")
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    return 0


def _report_options(args) -> dict:
    return {"order": args.order, "symbolic": args.symbolic, "normal_form": args.normal_form}


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        if args.command == "report":
            return _run_report(args)
        for _, run in _EXTENSIONS:
            code = run(args)
            if code is not None:
                return code
        parser.error(f"unknown command {args.command!r}")
    except NormalFormError as exc:
        if args.debug:
            raise
        print(f"normalform: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
