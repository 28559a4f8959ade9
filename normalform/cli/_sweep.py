"""``normalform sweep MODEL ...``: parameter sweeps and flutter-margin uncertainty on Dask.

The handler, dispatched through :data:`normalform.cli.HANDLERS` (the parser is in
:mod:`normalform.cli._arguments`); it is imported only when the command runs.
"""

from __future__ import annotations

import sys

from ..errors import OptionError
from ..sweep._spec import Interface
from ._support import check_plot
from ..sweep._run import sweep
from ..sweep._uncertainty import margin_distribution
from ..sweep._plots import criticality_map, flutter_boundary_map

__all__ = ["run_sweep"]


def _settings(items) -> dict[str, float | int]:
    """``NAME=VALUE`` pairs with numeric values (``int`` when written as one, else ``float``)."""
    import re

    out: dict[str, float | int] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
            raise OptionError(f"--continuation expects NAME=VALUE (e.g. ntst=20), got {item!r}.")
        try:
            out[name] = int(value) if re.fullmatch(r"[+-]?[0-9]+", value) else float(value)
        except ValueError:
            raise OptionError(f"--continuation {item!r}: {value!r} is not a number.") from None
    return out


def _check_plot(path: str | None, ui: Interface) -> None:
    """``--plot FILE``: matplotlib installed, a known format, a writable place (the CLI's one check)."""
    if path is None:
        return

    check_plot(path, "--plot")


def run_sweep(args) -> int | None:
    if getattr(args, "command", None) != "sweep":
        return None
    try:
        return _run(args)
    except KeyboardInterrupt:
        where = (f"the chunks finished so far are in {args.output}; run the same command with --resume to "
                 "compute only the missing ones") if args.output else "nothing was written (no --output)"
        print(f"normalform sweep: interrupted; {where}.", file=sys.stderr)
        return 130


def _run(args) -> int:
    ui = Interface("cli")
    _check_plot(args.plot, ui)
    common = dict(continuation=_settings(args.continuation), order=args.order, state=args.state,
                  parameter=args.parameter, bracket=args.bracket,
                  scheduler=args.scheduler, workers=args.workers, chunk_size=args.chunk_size, progress=args.progress,
                  _ui=ui)
    if args.distribution is not None:
        if args.over or args.samples:
            raise OptionError("give exactly one of --over, --samples or --distribution.")

        if args.n is None:
            raise OptionError("--distribution needs the number of samples --n (an integer >= 1).")
        quantities = args.quantities if args.quantities != "hopf,omega,l1,criticality" else "hopf,l1,fold"
        md = margin_distribution(args.model, args.distribution, args.n, seed=args.seed or 0, quantities=quantities,
                                 output=args.output, resume=args.resume, format=args.format, **common)
        sys.stdout.write(str(md) + "\n")
        _summary(md.samples, args)
        if args.plot:
            q = "fold" if "fold" in md.stats else next(iter(md.stats))
            md.plot(q).savefig(args.plot, dpi=120, bbox_inches="tight")
            print(f"wrote {args.plot}", file=sys.stderr)
        return 0
    if args.plot and args.over is not None and len(args.over) != 2:
        raise OptionError("--plot draws a map over two parameters: give exactly two --over axes.")
    if args.plot and args.samples is not None:
        raise OptionError("--plot draws a map of a grid: use two --over axes (not --samples).")
    if args.n is not None or args.seed is not None:
        raise OptionError("--n and --seed apply to --distribution only.")
    df = sweep(args.model, args.over, samples=args.samples, quantities=args.quantities, output=args.output,
               resume=args.resume, format=args.format, **common)
    if args.output is None:
        df.to_csv(sys.stdout, float_format="%.17g")
        sys.stdout.flush()
    _summary(df, args)
    if args.plot:
        if "l1" in df.columns:
            fig = criticality_map(df)
        elif "hopf" in df.columns:
            fig = flutter_boundary_map(df, speed=args.speed)
        else:
            raise OptionError("--plot needs l1 (criticality map) or hopf (flutter-boundary map) in --quantities.")
        fig.savefig(args.plot, dpi=120, bbox_inches="tight")
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


def _summary(df, args) -> None:
    meta = df.attrs.get("normalform", {})
    failed = int((df["error"] != "").sum())
    where = f" to {args.output}" if args.output else ""
    print(f"normalform sweep: {len(df)} samples, {failed} failed; {meta.get('chunks_computed', 0)} of "
          f"{meta.get('chunks', 0)} chunks computed, {meta.get('chunks_skipped', 0)} already written{where} "
          f"({meta.get('executor', '')}, {meta.get('seconds', {}).get('total', 0.0):.1f} s)", file=sys.stderr)
    if meta.get("chunks_failed"):
        print(f"normalform sweep: chunks {meta['chunks_failed']} failed as tasks and were not written; "
              "run again with --resume to retry them", file=sys.stderr)


