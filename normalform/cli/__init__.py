"""Command-line front end: ``normalform report MODEL ...`` (and the other subcommands).

Uses only the public API.  The error contract: a user error (every
:class:`~normalform.errors.NormalFormError`, bad options included) prints one line
``normalform: error: ...`` on stderr and exits with status 2; an internal error (a bug)
prints one line with a hint to rerun with ``--debug`` and exits with status 1; a traceback
is shown only with ``--debug``.  The line gives the error's advice in command-line terms
(:meth:`~normalform.errors.NormalFormError.render` with ``"cli"``: flags, not keywords), from the
:class:`~normalform.errors.Advice` the error carries; no message is rewritten.  Options and output paths are checked before any
computation (:mod:`normalform.cli._support`).  A run whose requested result was not
computed (a normal form at a double Hopf point, a continuation stopped early) exits with
status 2 and says why, after writing what was computed (which says it is partial).  ``report`` exits with status 3 when a built-in check fails (the
certificate against the model's f, or the cross-check by the invariant formulas): the report
is still written, and stderr names the paths that disagree and by how much.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from typing import Sequence

from .. import __version__
from ..errors import InternalError, NormalFormError, OptionError
from ._arguments import (EPILOG, add_continue_command, add_curve_command, add_identify_command, add_report_command,
                         add_sweep_command)

__all__ = ["main"]

#: subcommand -> "module:function" of its handler, imported when the subcommand runs (so that
#: ``--help`` and argument errors never import the mathematics)
HANDLERS = {
    "report": "normalform.cli._report:run_report",
    "continue": "normalform.cli._continue:run_continue",
    "identify": "normalform.cli._identify:run_identify",
    "sweep": "normalform.cli._sweep:run_sweep",
    "curve": "normalform.cli._curve:run_curve",
}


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
    """The argument parser of every subcommand (argparse only)."""
    parser = _Parser(
        prog="normalform",
        description="Exact, verified Hopf normal forms and fast numeric kernels for flutter models.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"normalform {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    for add in (add_report_command, add_continue_command, add_identify_command, add_sweep_command,
                add_curve_command):
        add(sub)
    _add_debug_everywhere(parser)
    return parser


def one_line(message) -> str:
    """A message on one line (newlines of nested messages folded into spaces)."""
    return " ".join(part.strip() for part in str(message).splitlines() if part.strip())


def _handler(command: str):
    """The handler of ``command`` from :data:`HANDLERS`."""
    module, _, function = HANDLERS[command].partition(":")
    return getattr(importlib.import_module(module), function)


DEBUG_HINT = "rerun with --debug for the traceback, and please report it"


def _format_warning(message, category, filename, lineno, line=None) -> str:
    """A warning on the command line: one line, its kind and text, no source path (``--debug`` shows it).

    Only the format changes (``warnings.formatwarning``): recording (``catch_warnings(record=True)``,
    ``pytest.warns``), filters and ``logging.captureWarnings`` work as usual around :func:`main`.
    """
    return f"normalform: warning ({category.__name__}): {one_line(message)}\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line (``normalform COMMAND ...``) and return its exit status.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status: 0 success, 2 user error (one line on stderr), 1 internal error,
        3 a failed built-in check of ``report`` (module docstring).

    Examples
    --------
    >>> from normalform.cli import main
    >>> main(["--no-such-option"])
    2
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 0
        if args.command not in HANDLERS:
            raise OptionError(f"unknown command {args.command!r} (see normalform --help)")
        with warnings.catch_warnings():
            if not debug:
                warnings.formatwarning = _format_warning
            return _handler(args.command)(args)
    except KeyboardInterrupt:
        if debug:
            raise
        print("normalform: interrupted", file=sys.stderr)
        return 130
    except InternalError as exc:
        if debug:
            raise
        print(f"normalform: internal error: {one_line(exc.render('cli'))}; {DEBUG_HINT}.", file=sys.stderr)
        return 1
    except NormalFormError as exc:
        if debug:
            raise
        print(f"normalform: error: {one_line(exc.render('cli'))}", file=sys.stderr)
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
