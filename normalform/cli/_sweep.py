"""``normalform sweep MODEL ...``: parameter sweeps and flutter-margin uncertainty on Dask.

Registered in :mod:`normalform.cli` through ``EXTENSION = (add_sweep_command, run_sweep)``;
``run_sweep(args)`` returns ``None`` for other commands.  Nothing heavy (pandas, dask) is
imported until the command runs.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..errors import OptionError
from ..sweep.spec import QUANTITY_HELP, Interface

__all__ = ["add_sweep_command", "run_sweep", "EXTENSION"]

EXAMPLES = """\
examples:
  normalform sweep models/flutter_rig.py --over k_a2=0:1500:61 k_a3=-2000:8000:51 \\
      --quantities l1,criticality --plot criticality.png
  normalform sweep models/flutter_rig.py --over k_a=45:60:16 x_a=0.2:0.3:11 --quantities hopf,omega \\
      --output flutter_map --plot boundary.png --speed 17
  normalform sweep models/flutter_rig.py --samples tolerances.csv --quantities hopf,l1,fold \\
      --scheduler tcp://10.0.0.5:8786 --output margins --resume
  normalform sweep identified.toml --distribution identified.toml --n 200 --seed 1 --quantities hopf,l1,fold
cluster: without --scheduler a local Dask cluster (one worker process per core, --workers N) runs the
engine work; start a shared one with `dask scheduler` and `dask worker tcp://HOST:8786` (see README).
"""


def add_sweep_command(subparsers) -> Any:
    """Register ``sweep`` on an argparse subparsers object."""
    p = subparsers.add_parser(
        "sweep", help="Hopf/normal-form/fold quantities over parameter grids, samples or an identification's "
                      "uncertainty (Dask)",
        description="Compute flutter speed, Lyapunov coefficients, criticality and fold-of-cycles speed for many "
                    "parameter samples, locally or on a Dask cluster.",
        epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("model", help="model file (.py defining `model`, or .toml)")
    src = p.add_argument_group("samples (exactly one)")
    src.add_argument("--over", action="extend", nargs="+", metavar="NAME=LO:HI:N",
                     help="grid axis: N values from LO to HI (repeatable; the grid is the Cartesian product)")
    src.add_argument("--samples", metavar="FILE", help="CSV/Parquet file: one column per parameter, one row per sample")
    src.add_argument("--distribution", metavar="FILE",
                     help="identified model file ([identification] with covariance): sample its parameters")
    src.add_argument("--n", type=int, help="number of samples drawn with --distribution")
    src.add_argument("--seed", type=int, help="random seed of --distribution (default 0)")
    p.add_argument("--quantities", default="hopf,omega,l1,criticality",
                   help=f"comma-separated: {QUANTITY_HELP} (default hopf,omega,l1,criticality; "
                        "with --distribution hopf,l1,fold)")
    p.add_argument("--order", type=int, help="normal-form order (default: 3, or 5 when l2 is asked)")
    p.add_argument("--state", help="state of amplitude@U (default: the first state)")
    p.add_argument("--parameter", help="bifurcation parameter (default: the model's [hopf] parameter)")
    p.add_argument("--bracket", nargs=2, type=float, metavar=("LO", "HI"),
                   help="interval scanned for the Hopf point and confining the fold continuation")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler, e.g. tcp://127.0.0.1:8786 (default: start a local cluster)")
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--chunk-size", type=int, help="samples per task and per output file")
    p.add_argument("--continuation", action="append", metavar="NAME=VALUE",
                   help="a ContinuationSettings field of the fold continuation, e.g. ntst=20 (repeatable)")
    p.add_argument("--output", "-o", metavar="DIR", help="write chunk files into DIR (default: CSV to stdout)")
    p.add_argument("--resume", action="store_true", help="keep the chunks already in --output DIR")
    p.add_argument("--format", choices=("parquet", "csv"), default="parquet",
                   help="chunk file format (default parquet)")
    p.add_argument("--plot", metavar="FILE", help="save a figure: criticality map (l1 over two parameters), "
                                                  "flutter-boundary map (hopf), or the margin histogram")
    p.add_argument("--speed", type=float, help="operating speed drawn as the flutter boundary in the --plot map")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")
    return p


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
    from ._support import check_plot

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
    from ..sweep.run import sweep

    ui = Interface("cli")
    _check_plot(args.plot, ui)
    common = dict(continuation=_settings(args.continuation), order=args.order, state=args.state,
                  parameter=args.parameter, bracket=args.bracket,
                  scheduler=args.scheduler, workers=args.workers, chunk_size=args.chunk_size, progress=args.progress,
                  _ui=ui)
    if args.distribution is not None:
        if args.over or args.samples:
            raise OptionError("give exactly one of --over, --samples or --distribution.")
        from ..sweep.uncertainty import margin_distribution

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
        from ..sweep.plots import criticality_map, flutter_boundary_map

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


EXTENSION = (add_sweep_command, run_sweep)
