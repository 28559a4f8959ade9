"""``normalform report MODEL``: the handler (locate the Hopf point, build and write the report)."""

from __future__ import annotations

import sys
from typing import Any, Sequence

from .._report import build_report
from ..errors import OptionError
from ..model import load_model, parse_name
from ..reporting import check_failures
from ._continue import report_continuation
from ._support import check_arguments, check_model_options, parameter_assignments, write_text

__all__ = ["run_report"]


def _parse_set(items: Sequence[str] | None) -> dict[str, Any]:
    """``--set NAME=VALUE`` options: a plain name and a number, parsed as data (never evaluated)."""
    return parameter_assignments(items)


def _parse_symbolic(text: str | None) -> str | None:
    """``--symbolic P1,P2``: plain parameter names (checked against the model later)."""
    if text is None:
        return None
    names = [parse_name(n, where="--symbolic") for n in text.split(",") if n.strip()]
    return ",".join(names) or None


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


def run_report(args) -> int:
    """``normalform report MODEL``: the coefficient report (status 0, 2 when a result is missing, 3 when a check fails)."""
    check_arguments(args)
    _check_report_options(args)
    values = _parse_set(args.set)  # options first: nothing is computed before they are checked
    options = _report_options(args)
    system = load_model(args.model)
    check_model_options(system, args, where=("bracket",))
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
